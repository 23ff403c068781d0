"""Old import path of the uncertainty stage, kept for one release (CHANGELOG.md).

Use :mod:`hybridfbsm.pipeline.stages.uncertainty`."""
from .pipeline.stages.uncertainty import *  # noqa: F401,F403
from .pipeline.stages.uncertainty import (  # noqa: F401
    LEVEL,
    N_FIRST_ORDER,
    PEAK_WINDOW,
    Z95,
    _coherence_from,
    _first_order_part,
    _worker,
)
