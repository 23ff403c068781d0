"""One module per stage: ``run(res: JobResult) -> <Result>`` and the result class."""
