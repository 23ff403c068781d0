"""Old import path of the job file and its run, kept for one release (CHANGELOG.md).

Use :mod:`hybridfbsm.pipeline.job` (:class:`Job`, :func:`load_job`) and :mod:`hybridfbsm.pipeline.runner`
(:func:`run`, :func:`run_job`).
"""
from .peaks import track_peaks  # noqa: F401
from .pipeline.job import _SCHEMA, Job, check_job, check_values, load_job  # noqa: F401
from .pipeline.result import Inputs, JobResult, Setup  # noqa: F401
from .pipeline.runner import STAGES, Stage, _Progress, _run, run, run_job, run_stages  # noqa: F401
from .pipeline.stages.inputs import read_inputs, sha256  # noqa: F401
from .pipeline.stages.load_paths import bearing_forces  # noqa: F401
from .pipeline.stages.setup import setup, to_global  # noqa: F401

__all__ = ["Job", "load_job", "check_job", "run", "run_job", "read_inputs", "setup", "to_global", "track_peaks",
           "bearing_forces", "sha256", "Inputs", "Setup", "JobResult"]
