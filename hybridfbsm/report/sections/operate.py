"""Report section of the operate stage (drawn by :func:`hybridfbsm.pipeline.stages.operate.report_section`)."""
from __future__ import annotations

from ...pipeline.result import JobResult
from ..document import Report


def _operate_section(rep: Report, res: JobResult):
    from ...pipeline.stages import operate

    operate.report_section(rep, res)
