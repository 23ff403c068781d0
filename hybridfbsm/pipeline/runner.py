"""The stages of a job in order, and running them.

:class:`Stage`, :data:`STAGES`, :func:`run_stages`, :func:`run`, :func:`run_job`.


inputs -> setup -> prediction -> peaks -> modes -> correlation -> load paths -> ... -> operate.
Each stage is a function of the :class:`~hybridfbsm.pipeline.result.JobResult`
built so far and returns its own result; :data:`STAGES` lists them in
order and :func:`run_stages` runs them. A notebook user may run them one
by one::

    job = load_job("job.toml")
    res = JobResult(job)
    res.inputs = read_inputs(job)
    res.setup = setup(res.inputs)
    res.prediction = predict(res)
    ...

:func:`run_job` checks the report folder, runs the stages (the uncertainty
stage's first-order part in a worker of the figure pool, beside the stages
in between) and hands the :class:`JobResult` to
:func:`hybridfbsm.report.render`. Every input is read and checked before any
output is written; the report folder appears whole or not at all.

To add a stage: write ``hybridfbsm/pipeline/stages/my_stage.py`` with ``run(res: JobResult) -> MyResult``,
add a field ``my_stage`` to :class:`~hybridfbsm.pipeline.result.JobResult` and an entry
to :data:`STAGES` (docs/architecture.md).
"""
from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from ..errors import ConfigError, HybridFBSMError
from .job import Job, load_job
from .result import JobResult
from .stages.correlate import correlate
from .stages.export import export
from .stages.inputs import read_inputs
from .stages.load_paths import load_paths
from .stages.modal import identify_modes_stage
from .stages.peaks import find_peaks
from .stages.predict import predict
from .stages.reliability import reliability
from .stages.setup import setup
from .stages.sweeps import sweeps


# ----------------------------------------------------------------------------- the sequence
@dataclass(frozen=True)
class Stage:
    """One step of a job: ``run(result_so_far)`` returns the value stored in ``JobResult.<field>``.

    ``skipped(job)``, when given, returns why the stage has nothing to do for that job (for the
    progress line), or None.
    """

    field: str
    run: Callable[[JobResult], object]
    progress: str
    skipped: Callable[[object], str | None] | None = None

    def progress_line(self, job) -> str:
        """The progress text of this stage for ``job`` (says when the stage is skipped, and why)."""
        why = self.skipped(job) if self.skipped is not None else None
        return self.progress if why is None else f"{self.progress}: skipped, {why}"


def _without(key: str, label: str) -> Callable[[object], str | None]:
    return lambda job: None if job.spec.get(key) else f"the job has no {label}"


STAGES: list[Stage] = [
    Stage("inputs", lambda r: read_inputs(r.job), "reading the hull FRFs, the shaft model and the test data"),
    Stage("setup", lambda r: setup(r.inputs), "virtual points and substructures"),
    Stage("prediction", predict, "coupling the hull and the shaft through the bearings"),
    Stage("peaks", find_peaks, "peaks of the prediction and the test"),
    Stage("modes", lambda r: identify_modes_stage(r) if r.inputs.test_frf is not None else None,
          "modal identification of the test and the prediction", _without("test", "[test]")),
    Stage("correlation", lambda r: correlate(r) if r.inputs.test_frf is not None else None,
          "pairing with the test", _without("test", "[test]")),
    Stage("load_paths", load_paths, "bearing load paths"),
    Stage("power", lambda r: _power(r), "power flow through the bearings into the hull"),
    Stage("sweeps", sweeps, "stiffness sweeps", _without("sweep", "[[sweep]]")),
    Stage("reliability", reliability, "reliability of the virtual-point DOFs"),
    Stage("export", export, "predictions for export"),
    Stage("uncertainty", lambda r: _uncertainty(r), "measurement uncertainty through the coupling",
          _without("uncertainty", "[uncertainty]")),
    Stage("identify", lambda r: _identify(r), "bearing identification", _without("identify", "[[identify]]")),
    Stage("tpa", lambda r: _tpa(r), "transfer path analysis of the operational data", _without("tpa", "[tpa]")),
    Stage("campbell", lambda r: _campbell(r), "interference diagram of the coupled system at speed",
          lambda job: _without("operation", "[operation]")(job) or (
              "[operation] diagram = false" if not job.settings.campbell.diagram else None)),
    Stage("operate", lambda r: _operate(r), "operating response across the speed range",
          lambda job: None if job.spec.get("operation") is not None and job.spec.get("excitation")
          else "the job has no [operation] with [[excitation]]"),
]


def _tpa(res: JobResult):
    from .stages.tpa import run

    return run(res) if res.job.spec.get("tpa") else None


def _campbell(res: JobResult):
    from .stages import campbell

    return campbell.run(res)


def _power(res: JobResult):
    from .stages import power

    return power.run(res)


def _operate(res: JobResult):
    from .stages import operate

    return operate.run(res)


def _uncertainty(res: JobResult):
    from .stages.uncertainty import uncertainty

    return uncertainty(res)


def _identify(res: JobResult):
    from .stages.identify import identify

    return identify(res)


def run_stages(job, stages: list[Stage] | None = None, result: JobResult | None = None,
               on_stage: Callable[[Stage], None] | None = None) -> JobResult:
    """Run ``stages`` (default :data:`STAGES`) in order on ``job``; returns the :class:`JobResult`.

    ``result`` continues an earlier partial run; ``on_stage`` is called before
    each stage (e.g. to print progress). Seconds per stage go to ``result.timings``.
    """
    from .. import __version__

    res = result if result is not None else JobResult(job, __version__)
    for stage in STAGES if stages is None else stages:
        if on_stage is not None:
            on_stage(stage)
        t0 = time.perf_counter()
        setattr(res, stage.field, stage.run(res))
        res.timings[stage.field] = time.perf_counter() - t0
    return res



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


def _run(job: Job, prog: _Progress, pool=None) -> JobResult:
    """The stages in order; with a running ``pool``, the uncertainty stage's first-order part runs in
    a worker from the moment the prediction exists, beside the stages in between."""
    from .stages import uncertainty as stage_uncertainty

    ahead = {}

    def on_stage(stage: Stage):
        prog.step(stage.progress_line(job))
        if pool is not None and res.prediction is not None and "uncertainty" not in ahead:
            ahead["uncertainty"] = stage_uncertainty.start(res, pool)

    def collect_uncertainty(r: JobResult):
        future = ahead.get("uncertainty")
        if future is not None and not future.done():
            _warm_report()  # while the worker finishes
        return stage_uncertainty.finish(r, future)

    stages = [replace(s, run=collect_uncertainty) if s.field == "uncertainty" else s for s in STAGES]
    res = JobResult(job, _version())
    try:
        return run_stages(job, stages, result=res, on_stage=on_stage)
    except HybridFBSMError as exc:
        if str(job.path) in str(exc):
            raise
        raise type(exc)(f"{job.path}: {exc}") from None


def _warm_report():
    """Import what writing the report needs here (pandas, matplotlib's figure and Agg canvas: ~1 s)."""
    import pandas  # noqa: F401

    from ..report import _warm, build  # noqa: F401

    _warm()


def _version() -> str:
    from .. import __version__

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
        Report folder, relative to the current directory (default: ``[output]
        folder`` of the job, else ``report``, relative to the job file).
    progress : bool
        Print progress lines on stderr.

    Returns
    -------
    Path of ``report.html``.
    """
    from ..report import check_target, close_pool, figure_pool, render

    prog = _Progress(progress, len(STAGES) + 1)
    job = load_job(path)
    protect = job.input_paths()  # a missing input is the input's fault, not the report folder's
    try:
        out = check_target(job.report_folder(out_dir), protect=protect, writable=True)
    except HybridFBSMError as exc:
        key = "--out" if out_dir is not None else "[output] folder"
        raise type(exc)(f"{job.path}: {key}: {exc}") from None
    pool = None
    try:
        pool = figure_pool()  # its workers get ready while the stages compute
        res = _run(job, prog, pool)
        prog.step(f"figures and tables, written to {out}")
        try:
            return render(res, out, workers=pool)
        except OSError as exc:
            raise ConfigError(f"{job.path}: cannot write the report folder {out}: {exc.strerror or exc}") from None
    finally:
        if pool is not None:  # after an error or Ctrl-C its workers are stopped at once
            close_pool(pool, abort=sys.exc_info()[0] is not None)




__all__ = ["STAGES", "Stage", "run_stages", "run", "run_job"]
