"""A stand-in for :class:`hybridfbsm.jobs.Job` over a plain dict, for stage tests that need no job file."""
from pathlib import Path


class JobStub:
    """The members of a Job the stages use: ``path``, ``table(key, default)`` and ``settings``."""

    def __init__(self, spec: dict):
        self.spec, self.path = spec, Path("stub.toml")

    def table(self, key, default=None):
        """The job's table ``key`` (``default``, else an empty dict, when absent)."""
        return self.spec.get(key, {} if default is None else default)

    @property
    def settings(self):
        """The typed settings of the spec as it is now (a Job parses them once, when it is read)."""
        from hybridfbsm.pipeline.settings import parse_settings

        return parse_settings(self.path, self.spec)


#: the 2-DOF sweep case: grounded hull oscillator (m1 on k1, loss eta) and a free shaft mass m2
TWO_DOF = {"m1": 50.0, "k1": 2e6, "m2": 10.0, "eta": 0.01}


def two_dof_setup(freq):
    """A stage ``Setup`` of the 2-DOF case joined by connector "b" (5e5 N/m); returns (setup, shaft input DOF)."""
    import numpy as np

    from hybridfbsm import FRF
    from hybridfbsm.coupling import Assembly, Connector, Substructure
    from hybridfbsm.dofs import Dof
    from hybridfbsm.pipeline.result import Setup

    w2 = (2 * np.pi * freq) ** 2
    m1, k1, m2, eta = (TWO_DOF[k] for k in ("m1", "k1", "m2", "eta"))
    hull = FRF(freq, (1.0 / (k1 * (1 + 1j * eta) - w2 * m1))[:, None, None], ["1:+X"], ["1:+X"])
    shaft = FRF(freq, (-1.0 / (w2 * m2))[:, None, None], ["2:+X"], ["2:+X"])
    con = Connector("b", ["hull/1:+X"], ["shaft/2:+X"], stiffness=[5e5])
    d_in = Dof.parse("shaft/2:+X")
    st = Setup(Assembly([Substructure("hull", hull), Substructure("shaft", shaft)], [con]), [con], None, [],
               [d_in], {"b": ["X"]})
    return st, d_in


def write_job(path: Path, spec: dict):
    """A TOML writer for the few types a job holds (tomllib reads only)."""
    import json
    import math

    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, float):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        if isinstance(v, int):
            return str(v)
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{" + ", ".join(f"{json.dumps(str(k))} = {val(x)}" for k, x in v.items()) + "}"
        raise TypeError(type(v))

    path.write_text("\n".join(f"{json.dumps(str(k))} = {val(v)}" for k, v in spec.items()) + "\n")


SAMPLE = Path(__file__).resolve().parents[1] / "sample_data"
#: the sample job's input files, which a variant written elsewhere names by absolute paths
SAMPLE_FILES = ("hull_measured.uff", "hull_measured.h5", "propeller_shaft.toml", "assembly_test.uff",
                "assembly_modal.uff")


def sample_variant(tmp_path, old="", new="", job=SAMPLE / "shaft_hull_job.toml", name="job.toml") -> Path:
    """The sample job with ``old`` replaced by ``new`` (once), its files named by absolute paths, in ``tmp_path``."""
    text = Path(job).read_text()
    assert old in text
    text = text.replace(old, new, 1)
    for f in SAMPLE_FILES:
        text = text.replace(f'"{f}"', f'"{(SAMPLE / f).as_posix()}"')
    path = tmp_path / name
    path.write_text(text)
    return path


def sample_generator():
    """A fresh import of ``sample_data/make_sample_data.py`` (it puts sample_data/ on sys.path for samplegen)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_sample_data", SAMPLE / "make_sample_data.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
