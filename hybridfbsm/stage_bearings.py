"""Old import path of the bearing connectors and the reliability stage, kept for one release (CHANGELOG.md).

Use :mod:`hybridfbsm.pipeline.stages.bearings` and :mod:`hybridfbsm.pipeline.stages.reliability`.
"""
from .pipeline.stages.bearings import (  # noqa: F401
    _bearing_connector,
    _points,
    _row_stiffness,
    _translations_of,
    _with_row_stiffness,
    neglected_by_translations_only,
)
from .pipeline.stages.reliability import reliability  # noqa: F401
