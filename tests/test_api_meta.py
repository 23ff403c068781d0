"""Meta-checks of the public API: every public function, class and method has a docstring."""
import importlib
import inspect
import pkgutil

import hybridfbsm
from hybridfbsm import importers


def _public_objects():
    for pkg in (hybridfbsm, importers):
        for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
            if info.name.endswith("__main__"):
                continue
            mod = importlib.import_module(info.name)
            for name, obj in vars(mod).items():
                if name.startswith("_") or getattr(obj, "__module__", None) != info.name:
                    continue
                if inspect.isfunction(obj) or inspect.isclass(obj):
                    yield f"{info.name}.{name}", obj
                if inspect.isclass(obj):
                    for mname, meth in vars(obj).items():
                        if not mname.startswith("_") and inspect.isfunction(meth):
                            yield f"{info.name}.{name}.{mname}", meth


def test_every_public_callable_has_a_docstring():
    missing = [name for name, obj in _public_objects() if not (obj.__doc__ or "").strip()]
    assert not missing, f"public callables without a docstring: {missing}"


def test_errors_subclass_builtins():
    from hybridfbsm import errors

    assert issubclass(errors.FormatError, ValueError) and issubclass(errors.DofMismatchError, KeyError)
    assert str(errors.DofMismatchError("node 7 missing")) == "node 7 missing"
