"""Old import path of the stage results, kept for one release (CHANGELOG.md).

Use :mod:`hybridfbsm.pipeline.result` (:class:`JobResult`, :class:`Inputs`, :class:`Setup`) and the stage
modules of :mod:`hybridfbsm.pipeline.stages`, each holding its result class.
"""
from .pipeline.result import Inputs, JobResult, Setup  # noqa: F401
from .pipeline.stages.correlate import CorrelationResult, _pair_table, _score_column  # noqa: F401
from .pipeline.stages.load_paths import LoadPaths  # noqa: F401
from .pipeline.stages.modal import ModalResult, _found_by, _mode_records, mode_tags, nearest_tags  # noqa: F401
from .pipeline.stages.peaks import PeakResult  # noqa: F401
from .pipeline.stages.predict import Prediction  # noqa: F401
from .pipeline.stages.sweeps import (  # noqa: F401
    TRACK_MIN_SHARE,
    SweepStudy,
    SweepTrack,
    draw_sweep,
    is_decade,
    sweeps_summary,
)
