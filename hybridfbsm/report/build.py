"""A job's validation report built from its stage results, drawn from a :class:`~hybridfbsm.pipeline.result.JobResult`.

:func:`build_report` turns the stage results into a
:class:`hybridfbsm.report.Report` (figures, tables, text); it computes
nothing but a few driving-point curves for display, and the summary comes
from :meth:`JobResult.summary`.

The sections live in :mod:`hybridfbsm.report.sections`, one module per stage
named as the stage's module in :mod:`hybridfbsm.pipeline.stages`.
"""
from __future__ import annotations

import os
from pathlib import Path

from ..pipeline.result import JobResult
from .document import Report
from .sections.campbell import _campbell_section
from .sections.export import export_section
from .sections.identify import _identify_section
from .sections.inputs import _inputs_section
from .sections.load_paths import _bearing_section
from .sections.operate import _operate_section
from .sections.power import _power_section
from .sections.predict import _condition_section, _coupled_section
from .sections.reliability import vp_reliability_section
from .sections.setup import _substructure_section, _vp_section
from .sections.sweeps import _sweep_section
from .sections.tpa import _tpa_section
from .sections.uncertainty import _uncertainty_section


def build_report(res: JobResult) -> Report:
    """The report of a job run from its stage results (see :func:`hybridfbsm.report.render`)."""
    rep = Report(res.job.settings.title)
    _inputs_section(rep, res)
    _vp_section(rep, res)
    _substructure_section(rep, res)
    if res.inputs.test_frf is not None:
        _coupled_section(rep, res)
    else:
        rep.heading("Coupled prediction")
        rep.text("A prediction-only job, without a test: no comparison. Predicted peaks (Hz): "
                 + ", ".join(f"{f:.2f}" for f in res.peaks.predicted.frequency_hz) + ".")
    for note in res.setup.notes:
        rep.text(note, "warn")
    _bearing_section(rep, res)
    _power_section(rep, res)
    _sweep_section(rep, res)
    _condition_section(rep, res)
    vp_reliability_section(rep, res)
    export_section(rep, res)
    _uncertainty_section(rep, res)
    _identify_section(rep, res)
    _tpa_section(rep, res)
    _campbell_section(rep, res)
    _operate_section(rep, res)
    rep.summary = res.summary()
    return rep


def render(result, out_dir: str | os.PathLike, workers: int | None = None) -> Path:
    """Draw a job's results and write the report folder.

    Parameters
    ----------
    result : JobResult
        Every stage run (see :func:`hybridfbsm.pipeline.runner.run_stages`).
    out_dir : str or Path
        Report folder; checked with :func:`check_target`.
    workers : int, optional
        Processes drawing the figures (default up to 2; 1 draws in this process).

    Returns
    -------
    Path of ``report.html``.
    """
    return build_report(result).write(out_dir, workers)
