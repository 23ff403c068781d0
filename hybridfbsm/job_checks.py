"""Old import path of the job setting checks, kept for one release (CHANGELOG.md).

Use :mod:`hybridfbsm.pipeline.job`."""
from .pipeline.job import check_stage_settings  # noqa: F401
