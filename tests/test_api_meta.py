"""Meta-checks of the public API: every public function, class and method has a docstring; every
error and warning class lives in hybridfbsm/errors.py under one of its two bases."""
import ast
import builtins
import importlib
import inspect
import pkgutil
import subprocess
import sys
import tomllib
import warnings
from pathlib import Path

import pytest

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


# ----------------------------------------------------------------------------- the error and warning hierarchy
ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "hybridfbsm"
#: old homes of the classes that moved into errors.py: module -> names it must still give (the same objects)
OLD_HOMES = {"hybridfbsm.coupling.kernels": ["SingularInterfaceError"], "hybridfbsm.correlate": ["CorrelationError"],
             "hybridfbsm.peaks.table": ["PeakError"], "hybridfbsm.peaks": ["PeakError"],
             "hybridfbsm.coupling": ["SingularInterfaceError"], "hybridfbsm.uncertainty.montecarlo": ["SchedulerError"],
             "hybridfbsm.uncertainty": ["SchedulerError"], "hybridfbsm.bearing_id.estimate": ["ConvergenceWarning"],
             "hybridfbsm.bearing_id": ["ConvergenceWarning"]}
#: modules allowed a warnings.warn with a bare UserWarning (none: every warning is a HybridFBSMWarning)
_BARE_USERWARNING: set = set()


def _package_modules():
    for info in pkgutil.walk_packages(hybridfbsm.__path__, "hybridfbsm."):
        if not info.name.endswith("__main__"):
            yield importlib.import_module(info.name)


def test_every_class_in_errors_all_is_under_one_of_the_two_bases():
    from hybridfbsm import errors

    names = set(errors.__all__)
    defined = {n for n in (*vars(errors), "SingularInterfaceError")
               if inspect.isclass(getattr(errors, n)) and issubclass(getattr(errors, n), Warning | BaseException)}
    assert names == defined, f"errors.__all__ differs from the classes defined there: {names ^ defined}"
    assert len(names) == 17
    for n in names:
        cls = getattr(errors, n)
        assert cls.__module__ == "hybridfbsm.errors", n
        if issubclass(cls, Warning):
            assert issubclass(cls, errors.HybridFBSMWarning) and issubclass(cls, UserWarning), n
            assert not issubclass(cls, errors.HybridFBSMError), n
        else:
            assert issubclass(cls, errors.HybridFBSMError), n
        assert getattr(hybridfbsm, n) is cls, f"hybridfbsm.{n} is not exported from the package top level"
    assert names <= set(hybridfbsm.__all__)


def test_errors_keep_their_builtin_bases():
    import numpy as np

    from hybridfbsm import errors

    bases = {"FormatError": ValueError, "DofMismatchError": KeyError, "GridError": ValueError,
             "KindError": ValueError, "ConfigError": ValueError, "CorrelationError": ValueError,
             "PeakError": ValueError, "SingularInterfaceError": np.linalg.LinAlgError,
             "SchedulerError": ConnectionError}
    for n in errors.__all__:
        cls = getattr(errors, n)
        if issubclass(cls, errors.HybridFBSMError) and cls is not errors.HybridFBSMError:
            assert issubclass(cls, bases.pop(n)), n
    assert not bases, f"classes gone from errors: {bases}"
    try:  # code written against the builtin keeps working
        raise errors.SingularInterfaceError("the interface matrix is singular at 3 Hz")
    except np.linalg.LinAlgError as exc:
        assert str(exc) == "the interface matrix is singular at 3 Hz"
    import pickle  # worker processes send errors back pickled

    err = pickle.loads(pickle.dumps(errors.SingularInterfaceError("x")))
    assert type(err) is errors.SingularInterfaceError


def test_the_old_homes_give_the_same_objects():
    from hybridfbsm import errors

    for mod, names in OLD_HOMES.items():
        for n in names:
            assert getattr(importlib.import_module(mod), n) is getattr(errors, n), f"{mod}.{n}"


def test_importing_errors_loads_no_numpy():
    code = "import sys, hybridfbsm.errors, hybridfbsm; print('numpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.split() == ["False"]


def test_no_error_or_warning_class_is_defined_outside_errors_py():
    """Two scans: every exception class reachable in an imported module was made in errors.py, and no
    ``class`` statement elsewhere (also inside functions, private ones too) derives from an exception."""
    from hybridfbsm import errors

    found = [f"{mod.__name__}.{n}" for mod in _package_modules() for n, obj in vars(mod).items()
             if inspect.isclass(obj) and issubclass(obj, BaseException) and obj.__module__ != "hybridfbsm.errors"]
    assert not found, f"exception classes made outside hybridfbsm/errors.py: {found}"

    exception_names = {n for n, obj in vars(builtins).items()
                       if inspect.isclass(obj) and issubclass(obj, BaseException)}
    exception_names |= set(errors.__all__) | {"LinAlgError", "LinAlgWarning"}
    bad = []
    for path in sorted(PKG.rglob("*.py")):
        if path == PKG / "errors.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ClassDef):
                for base in node.bases:
                    name = base.attr if isinstance(base, ast.Attribute) else getattr(base, "id", "")
                    if name in exception_names or name.endswith(("Error", "Warning", "Exception", "Note")):
                        bad.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name}({name})")
    assert not bad, f"exception classes defined outside hybridfbsm/errors.py: {bad}"


def test_every_warning_the_package_gives_is_a_hybridfbsm_warning():
    """Each ``warnings.warn`` call names its category, and the category is a class of errors.py (or the
    category of a warning caught and given again)."""
    from hybridfbsm import errors

    bad = []
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "warn":
                cat = node.args[1] if len(node.args) > 1 else next(
                    (k.value for k in node.keywords if k.arg == "category"), None)
                name = getattr(cat, "id", None)
                ok = name in errors.__all__ and issubclass(getattr(errors, name), errors.HybridFBSMWarning)
                if not ok and name != "category" and rel not in _BARE_USERWARNING:
                    bad.append(f"{rel}:{node.lineno} {ast.unparse(cat) if cat is not None else 'UserWarning'}")
    assert not bad, f"warnings outside the hybridfbsm hierarchy: {bad}"


@pytest.mark.parametrize("name", ["DroppedDataNote", "IllConditionedWarning", "UnreliableDofWarning",
                                  "PoorlyPosedWarning", "KeptFilesWarning", "ConvergenceWarning",
                                  "HybridFBSMWarning"])
def test_the_cli_prints_each_warning_as_one_line(name, capsys):
    """main() shows every warning as one line without its source location; a dropped-data note as ``note:``."""
    from hybridfbsm import cli, errors

    cli._SHOWN.clear()
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        shown, warnings.showwarning = warnings.showwarning, cli._show_warning
        try:
            warnings.warn(f"x.uff: record 3\n  repeats {name}", getattr(errors, name), stacklevel=1)
        finally:
            warnings.showwarning = shown
    head = "note" if name == "DroppedDataNote" else "hybridfbsm: warning"
    assert capsys.readouterr().err == f"{head}: x.uff: record 3 repeats {name}\n"


def test_the_filterwarnings_of_pyproject_name_classes_that_exist():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]
    for entry in cfg["filterwarnings"]:
        parts = entry.split(":")
        category = parts[2] if len(parts) > 2 else ""
        if category:
            mod, _, name = category.rpartition(".")
            obj = getattr(importlib.import_module(mod) if mod else builtins, name)
            assert issubclass(obj, Warning), entry


# ----------------------------------------------------------------------------- numpydoc Parameters vs signatures
#: packages whose ``__all__`` is the documented API (README's worked example, docs/coupling.md "this page is
#: the API", docs/formats.md): every function and class there, and every public method of those classes, that
#: takes parameters has a Parameters section
API_PACKAGES = ("hybridfbsm", "hybridfbsm.importers", "hybridfbsm.coupling", "hybridfbsm.peaks")
#: further callables the README's worked example calls: "module:qualified name"
README_CALLS = ("hybridfbsm.interface:Frame.from_axes", "hybridfbsm.interface:VirtualPoint",
                "hybridfbsm.interface:VirtualPoint.from_nodes", "hybridfbsm.interface:apply_virtual_points",
                "hybridfbsm.shaftline:load_config", "hybridfbsm.shaftline:connectors", "hybridfbsm.shaftline:build")


def _sections(doc: str) -> dict:
    """numpydoc sections of ``doc``: title -> its lines (a title is an unindented line over a dashed line)."""
    lines = inspect.cleandoc(doc or "").splitlines()
    out, cur, i = {}, None, 0
    while i < len(lines):
        if (i + 1 < len(lines) and lines[i].strip() and not lines[i][0].isspace()
                and set(lines[i + 1].strip()) == {"-"} and len(lines[i + 1].strip()) >= 3):
            cur = lines[i].strip()
            out[cur] = []
            i += 2
            continue
        if cur is not None:
            out[cur].append(lines[i])
        i += 1
    return out


def _documented_parameters(doc: str) -> list | None:
    """Names of the Parameters (and Other Parameters) entries, ``a, b : type`` split on commas; None: no section."""
    sec = _sections(doc)
    if "Parameters" not in sec:
        return None
    names = []
    for title in ("Parameters", "Other Parameters"):
        for line in sec.get(title, []):
            if line.strip() and not line[0].isspace():
                head = line.split(" : ")[0] if " : " in line else line.rstrip(": ")
                names += [n.strip() for n in head.split(",") if n.strip()]
    return names


def _signature_parameters(obj, bound: bool) -> list | None:
    """The parameters a caller passes: minus self/cls (``bound``) and private ``_x``; ``*args``, ``**kwargs``."""
    try:
        params = list(inspect.signature(obj).parameters.values())
    except (TypeError, ValueError):
        return None
    if bound and params:
        params = params[1:]
    star = {inspect.Parameter.VAR_POSITIONAL: "*", inspect.Parameter.VAR_KEYWORD: "**"}
    return [star.get(p.kind, "") + p.name for p in params if not p.name.startswith("_")]


def _callables():
    """(name, object, bound) of every public function, class and public method (and ``__init__``/``__call__``)."""
    seen = set()
    for mod in _package_modules():
        for name, obj in vars(mod).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != mod.__name__ or id(obj) in seen:
                continue
            seen.add(id(obj))
            if inspect.isfunction(obj):
                yield f"{mod.__name__}.{name}", obj, False
            elif inspect.isclass(obj):
                yield f"{mod.__name__}.{name}", obj, False
                yield from _methods(f"{mod.__name__}.{name}", obj, ("__init__", "__call__"))


def _methods(prefix: str, cls, dunders=()):
    for mname, meth in vars(cls).items():
        if mname.startswith("_") and mname not in dunders:
            continue
        if isinstance(meth, staticmethod):
            yield f"{prefix}.{mname}", meth.__func__, False
        elif isinstance(meth, classmethod):
            yield f"{prefix}.{mname}", meth.__func__, True
        elif inspect.isfunction(meth):
            yield f"{prefix}.{mname}", meth, True


def _mismatch(obj, bound: bool) -> str | None:
    documented = _documented_parameters(obj.__doc__)
    actual = _signature_parameters(obj, bound)
    if documented is None or actual is None:
        return None
    twice = sorted({n for n in documented if documented.count(n) > 1})
    missing, extra = [n for n in actual if n not in documented], [n for n in documented if n not in actual]
    if missing or extra or twice:
        return f"undocumented {missing}, not parameters {extra}" + (f", twice {twice}" if twice else "")
    return None


def test_the_parameters_parser_sees_a_mismatch():
    def f(a, b, *args, c=1, _private=None, **kwargs):
        """F.

        Parameters
        ----------
        a, b : float
            Two numbers (m).
        *args : float
        d : int
            Not a parameter.
        **kwargs
            Options.

        Returns
        -------
        c : float
        """

    assert _documented_parameters(f.__doc__) == ["a", "b", "*args", "d", "**kwargs"]
    assert _signature_parameters(f, False) == ["a", "b", "*args", "c", "**kwargs"]
    assert _mismatch(f, False) == "undocumented ['c'], not parameters ['d']"
    assert _documented_parameters("No section.\n\n    Returns\n    -------\n    x : int\n") is None


def test_numpydoc_parameters_match_the_signatures():
    """Every public function, class (its ``__init__`` signature, i.e. a dataclass's init fields) and public
    method with a numpydoc Parameters section documents exactly the parameters of its signature (minus
    self/cls and private ``_x`` ones; ``a, b : type`` entries split on commas; ``*args``/``**kwargs`` with
    their stars); the order is free (``d_out, d_in`` may share an entry).

    A Parameters section is not required everywhere (hundreds of small helpers and result dataclasses
    document their fields in prose); it is required for the documented API, see
    :func:`test_the_documented_api_has_parameters_sections`."""
    checked, bad = 0, []
    for name, obj, bound in _callables():
        if _documented_parameters(obj.__doc__) is not None:
            checked += 1
            why = _mismatch(obj, bound)
            if why:
                bad.append(f"{name}: {why}")
    assert checked > 150, checked  # the scan found the sections
    assert not bad, f"{len(bad)} of {checked} Parameters sections differ from their signatures:\n" + "\n".join(bad)


def _api_callables():
    seen = set()
    for pkg in API_PACKAGES:
        mod = importlib.import_module(pkg)
        for name in mod.__all__:
            obj = getattr(mod, name)
            if id(obj) in seen or not (inspect.isfunction(obj) or inspect.isclass(obj)):
                continue
            seen.add(id(obj))
            if inspect.isclass(obj) and issubclass(obj, BaseException | Warning):
                continue
            yield f"{pkg}.{name}", obj, False
            if inspect.isclass(obj):
                yield from _methods(f"{pkg}.{name}", obj)
    for entry in README_CALLS:
        mod, _, qual = entry.partition(":")
        obj = importlib.import_module(mod)
        for part in qual.split("."):
            owner, obj = obj, getattr(obj, part)
        bound = inspect.isclass(owner) and not isinstance(inspect.getattr_static(owner, part), staticmethod)
        yield f"{mod}.{qual}", obj, bound


def test_the_documented_api_has_parameters_sections():
    """Rule: every function and class in the ``__all__`` of the API packages (API_PACKAGES) and every public
    method of those classes, and the further calls of the README's worked example (README_CALLS), has a
    Parameters section when it takes parameters (the comparison with the signature is the test above)."""
    missing = [name for name, obj, bound in _api_callables()
               if _signature_parameters(obj, bound) and _documented_parameters(obj.__doc__) is None]
    assert not missing, f"{len(missing)} documented API callables without a Parameters section: {missing}"
