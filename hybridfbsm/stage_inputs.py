"""Old import path of the inputs stage, kept for one release (CHANGELOG.md).

Use :mod:`hybridfbsm.pipeline.stages.inputs`."""
from .pipeline.stages.inputs import (  # noqa: F401
    _check_centre,
    _check_connections,
    _group_of,
    _in_band,
    _Key,
    _read_test,
    check_shaft_positions,
    read_inputs,
    sha256,
    unconnected_bearings,
)
