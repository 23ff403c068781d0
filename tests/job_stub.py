"""A stand-in for :class:`hybridfbsm.jobs.Job` over a plain dict, for stage tests that need no job file."""
from pathlib import Path


class JobStub:
    """The two members of a Job the stages use: ``path`` and ``table(key, default)``."""

    def __init__(self, spec: dict):
        self.spec, self.path = spec, Path("stub.toml")

    def table(self, key, default=None):
        """The job's table ``key`` (``default``, else an empty dict, when absent)."""
        return self.spec.get(key, {} if default is None else default)
