"""The job pipeline: stage adapters between the job and the domain packages.

New stages live in ``hybridfbsm.pipeline.stages.<name>``, one module per stage holding
its ``run(res)`` and its result class (``docs/architecture.md``). The older stages
still live in the flat modules (``stages.py``, ``stage_*.py``) until they move here.
"""
