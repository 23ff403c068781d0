"""One module per stage, named as the stage's module in :mod:`hybridfbsm.pipeline.stages`: its report section."""
