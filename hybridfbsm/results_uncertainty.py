"""Old import path of the uncertainty result, kept for one release (CHANGELOG.md).

Use :mod:`hybridfbsm.pipeline.stages.uncertainty`."""
from .pipeline.stages.uncertainty import UncertaintyResult, plot_band  # noqa: F401
