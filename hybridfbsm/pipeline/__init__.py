"""The job pipeline: the job file, the stages in order, and the stage adapters between the job and the domain packages.

``job.py`` reads and checks the job file, ``runner.py`` runs :data:`~hybridfbsm.pipeline.runner.STAGES`,
``result.py`` holds :class:`~hybridfbsm.pipeline.result.JobResult`. Every stage lives in
``hybridfbsm.pipeline.stages.<name>``, one module per stage holding its ``run(res)`` and its
result class; its report section is ``hybridfbsm.report.sections.<name>`` and its tests
``tests/pipeline/test_<name>.py`` (``docs/architecture.md``). A new stage goes there too.
"""
