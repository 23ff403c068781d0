"""Report section of the campbell stage (drawn by :func:`hybridfbsm.pipeline.stages.campbell.report_section`)."""
from __future__ import annotations

from ...pipeline.result import JobResult
from ..document import Report


def _campbell_section(rep: Report, res: JobResult):
    if getattr(res, "campbell", None) is not None:
        from ...pipeline.stages.campbell import report_section

        report_section(rep, res)
