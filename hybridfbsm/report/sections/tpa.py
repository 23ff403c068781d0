"""Report section of the tpa stage (drawn by :func:`hybridfbsm.pipeline.stages.tpa.report_section`)."""
from __future__ import annotations

from ...pipeline.result import JobResult
from ..document import Report


def _tpa_section(rep: Report, res: JobResult):
    if getattr(res, "tpa", None) is not None:
        from ...pipeline.stages.tpa import report_section

        report_section(rep, res)
