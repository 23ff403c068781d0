"""Report section of the power stage (drawn by :func:`hybridfbsm.pipeline.stages.power.report_section`)."""
from __future__ import annotations

from ...pipeline.result import JobResult
from ..document import Report


def _power_section(rep: Report, res: JobResult):
    from ...pipeline.stages import power

    power.report_section(rep, res)
