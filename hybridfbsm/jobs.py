"""A job file (TOML) run end to end: measured hull + modelled shaft -> report.

This module owns the job file (schema, :class:`Job`, :func:`load_job`) and
:func:`run_job`, which checks the report folder, runs the stages of
:mod:`hybridfbsm.stages` (each returns a typed result of
:mod:`hybridfbsm.results`) and hands the :class:`JobResult` to
:func:`hybridfbsm.report.render`. Every input is read and checked before any
output is written; the report folder appears whole or not at all. The job
format is documented in ``docs/job.md``; the stages in ``docs/architecture.md``.
"""
from __future__ import annotations

import sys
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .errors import ConfigError, HybridFBSMError
from .frf import KINDS
from .peaks import track_peaks
from .results import Inputs, JobResult, Setup
from .stages import STAGES, Stage, bearing_forces, read_inputs, run_stages, setup, sha256, to_global

#: every table of a job: key -> (type, required); arrays of tables are lists of such tables
_NUM, _STR, _LIST, _TABLE, _INT = (int, float), str, list, dict, int
_SCHEMA = {
    "title": _STR,
    "output": {"folder": (_STR, False), "kind": (_STR, False)},
    "band": {"f_min": (_NUM, True), "f_max": (_NUM, True)},
    "hull": {"file": (_STR, True), "units": (_STR, False), "frame": (_TABLE, False),
             "virtual_points": (_LIST, False)},
    "hull.virtual_points": {"name": (_STR, True), "node": (_INT, True), "centre": (_LIST, True),
                            "sensors": (_LIST, True), "impacts": (_LIST, True), "n_dof": (_INT, False)},
    "shaft": {"config": (_STR, True), "extra_dofs": (_LIST, False)},
    "connection": {"bearing": (_STR, True), "hull_node": (_INT, True)},
    "test": {"frf": (_STR, True), "modal": (_STR, False), "hull_nodes": (_LIST, False),
             "input_names": (_TABLE, False)},
    "peaks": {"prominence": (_NUM, False), "freq_window": (_NUM, False), "mac_min": (_NUM, False)},
    "modal": {"max_order": (_INT, False), "weighting": (_STR, False), "close": (_NUM, False)},
    "sweep": {"name": (_STR, False), "bearing": (_STR, True), "directions": (_LIST, True), "range": (_LIST, True),
              "n": (_INT, False), "also": (_LIST, False), "input": (_STR, False), "outputs": (_LIST, False)},
}
_ARRAYS = {"connection", "sweep", "hull.virtual_points"}
_REQUIRED = ("band", "hull", "shaft", "connection", "test")


def _check_table(path: Path, name: str, table, where: str):
    """Keys and value types of one job table against :data:`_SCHEMA`."""
    schema = _SCHEMA[name]
    if not isinstance(table, dict):
        raise ConfigError(f"{path}: {where} must be a table")
    unknown = set(table) - set(schema)
    if unknown:
        raise ConfigError(f"{path}: {where}: unknown keys {sorted(unknown)}; expected {sorted(schema)} "
                          "(see docs/job.md)")
    for key, (kind, required) in schema.items():
        if key not in table:
            if required:
                raise ConfigError(f"{path}: {where}: '{key}' is required (see docs/job.md)")
            continue
        value = table[key]
        if isinstance(value, bool) or not isinstance(value, kind):
            raise ConfigError(f"{path}: {where}: '{key}' = {value!r} has the wrong type (see docs/job.md)")


def check_job(path: Path, spec: dict):
    """Every table, key and value type of a job file; a ConfigError names the table and key."""
    unknown = set(spec) - set(_SCHEMA)
    if unknown:
        raise ConfigError(f"{path}: unknown top-level keys {sorted(unknown)}; expected {sorted(_SCHEMA)}")
    for key in _REQUIRED:
        if key not in spec:
            raise ConfigError(f"{path}: the job has no [{key}] table (see docs/job.md)")
    for name, value in spec.items():
        if name == "title":
            continue
        items = value if name in _ARRAYS else [value]
        if name in _ARRAYS and not isinstance(value, list):
            raise ConfigError(f"{path}: {name} must be an array of tables, written [[{name}]]")
        for k, table in enumerate(items):
            where = f"[[{name}]] #{k + 1}" if name in _ARRAYS else f"[{name}]"
            _check_table(path, name, table, where)
            for j, sub in enumerate(table.get("virtual_points", []) if name == "hull" else []):
                _check_table(path, "hull.virtual_points", sub, f"[[hull.virtual_points]] #{j + 1}")
        if name == "output" and value.get("kind", "accelerance") not in KINDS:
            raise ConfigError(f"{path}: [output] kind = {value['kind']!r}: expected one of {', '.join(KINDS)}")
        if name == "sweep":
            for k, sw in enumerate(value):
                _check_sweep_values(path, k, sw)
        if name == "test" and len(value.get("hull_nodes", [0, 0])) != 2:
            raise ConfigError(f"{path}: [test] hull_nodes = {value['hull_nodes']!r}: expected [lo, hi]")


def _check_sweep_values(path: Path, k: int, sw: dict):
    """Range, count and extra values of one [[sweep]]: stiffnesses (N/m) must be numbers > 0."""
    values = [*sw["range"], *sw.get("also", [])]
    numbers = all(isinstance(v, _NUM) and not isinstance(v, bool) for v in values)
    if len(sw["range"]) != 2 or sw.get("n", 13) < 1 or not numbers or min(values) <= 0:
        raise ConfigError(f"{path}: [[sweep]] #{k + 1}: range = [low, high] and also = [...] must be "
                          "stiffnesses > 0 (N/m), and n >= 1")


# ----------------------------------------------------------------------------- job file
@dataclass
class Job:
    """A parsed, path-resolved job file (see ``docs/job.md``)."""

    path: Path
    spec: dict
    base: Path = field(init=False)

    def __post_init__(self):
        self.base = self.path.parent
        check_job(self.path, self.spec)

    def table(self, key: str, default=None) -> dict:
        """A table of the job (``{}`` or ``default`` when absent)."""
        return self.spec.get(key, {} if default is None else default)

    def file(self, table: str, key: str, required: bool = True) -> Path | None:
        """Path of a file named in the job, relative to the job file; checked to exist."""
        name = self.table(table).get(key)
        if name is None:
            if required:
                raise ConfigError(f"{self.path}: [{table}] needs '{key}' (a file name)")
            return None
        p = (self.base / name).resolve()
        if not p.is_file():
            raise ConfigError(f"{self.path}: [{table}] {key} = {name!r}: no such file ({p})")
        return p

    def input_paths(self) -> list[Path]:
        """The job file and every input file it names (checked to exist; none is read)."""
        named = [("hull", "file"), ("shaft", "config"), ("test", "frf"), ("test", "modal")]
        return [self.path] + [p for t, k in named if (p := self.file(t, k, required=False)) is not None]


def load_job(path: str | Path) -> Job:
    """Read a job file; a ConfigError names the file and the fault."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: job file not found")
    path = path.resolve()
    try:
        spec = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    return Job(path, spec)


# ----------------------------------------------------------------------------- progress
class _Progress:
    def __init__(self, enabled: bool, n_steps: int):
        self.enabled, self.n, self.k, self.t0 = enabled, n_steps, 0, time.perf_counter()

    def step(self, text: str):
        self.k += 1
        if self.enabled:
            print(f"[{self.k}/{self.n}] {time.perf_counter() - self.t0:6.1f} s  {text}", file=sys.stderr, flush=True)


# ----------------------------------------------------------------------------- main entry
def run(path: str | Path, progress: bool = False) -> JobResult:
    """Run every stage of a job file; nothing is written.

    Parameters
    ----------
    path : str or Path
        Job file (TOML), see ``docs/job.md``.
    progress : bool
        Print progress lines on stderr.

    Returns
    -------
    JobResult
    """
    return _run(load_job(path), _Progress(progress, len(STAGES)))


def _run(job: Job, prog: "_Progress") -> JobResult:
    def on_stage(stage: Stage):
        prog.step(stage.progress)

    res = JobResult(job, _version())
    try:
        return run_stages(job, result=res, on_stage=on_stage)
    except HybridFBSMError as exc:
        if str(job.path) in str(exc):
            raise
        raise type(exc)(f"{job.path}: {exc}") from None


def _version() -> str:
    from . import __version__

    return __version__


def run_job(path: str | Path, out_dir: str | Path | None = None, progress: bool = True) -> Path:
    """Run a job file end to end and write its report.

    The report folder is checked first (:func:`hybridfbsm.report.check_target`),
    before any input is read.

    Parameters
    ----------
    path : str or Path
        Job file (TOML), see ``docs/job.md``.
    out_dir : str or Path, optional
        Report folder (default: ``[output] folder`` of the job, else ``report``),
        relative to the current directory.
    progress : bool
        Print progress lines on stderr.

    Returns
    -------
    Path of ``report.html``.
    """
    from .report import check_target, render

    prog = _Progress(progress, len(STAGES) + 1)
    job = load_job(path)
    out = check_target(out_dir or job.table("output").get("folder", "report"), protect=job.input_paths())
    res = _run(job, prog)
    prog.step(f"figures and tables, written to {out}")
    return render(res, out)


__all__ = ["Job", "load_job", "check_job", "run", "run_job", "read_inputs", "setup", "to_global", "track_peaks",
           "bearing_forces", "sha256", "Inputs", "Setup", "JobResult"]

