"""A validation report: one self-contained HTML file plus PNG, CSV and JSON.

:func:`render` draws a job's results (a :class:`~hybridfbsm.pipeline.result.JobResult`)
and writes them; it computes nothing. The report is assembled in memory from
sections and written in one go to a temporary folder beside the target,
which is then renamed into place: a failed run never leaves a half-written
report. Figures are recorded as drawing functions with their data and drawn
when the report is written, in a small process pool when there are several.

The package: :mod:`.document` (the :class:`Report` and its writing),
:mod:`.files` (the target check, the manifest, the swap into place),
:mod:`.build` (:func:`build_report`, :func:`render`) and
:mod:`.sections` (one module per stage, named as the stage's module).
"""
from __future__ import annotations

from ..pools import close_pool
from .build import build_report, render
from .document import DPI, PNG_COMPRESSION, Report, _plain, _png, _strict, _warm, figure_pool  # noqa: F401
from .files import (  # noqa: F401
    MANIFEST,
    _check_manifest,
    _check_writable,
    _delete_listed,
    _read_manifest,
    _swap,
    check_target,
)

__all__ = ["Report", "render", "build_report", "check_target", "figure_pool", "close_pool", "MANIFEST", "DPI",
           "PNG_COMPRESSION"]
