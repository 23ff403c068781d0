"""Old import path of the job stages, kept for one release (CHANGELOG.md).

Use :mod:`hybridfbsm.pipeline.runner` and :mod:`hybridfbsm.pipeline.stages`."""
from .pipeline.runner import (  # noqa: F401
    STAGES,
    Stage,
    _campbell,
    _identify,
    _operate,
    _power,
    _tpa,
    _uncertainty,
    _without,
    run_stages,
)
from .pipeline.stages.bearings import (  # noqa: F401
    _bearing_connector,
    _points,
    _row_stiffness,
    _with_row_stiffness,
    neglected_by_translations_only,
)
from .pipeline.stages.correlate import _file_shapes, _pair_file, _unpaired_rows, correlate, svd_shapes  # noqa: F401
from .pipeline.stages.export import export  # noqa: F401
from .pipeline.stages.inputs import (  # noqa: F401
    _group_of,
    _in_band,
    _Key,
    check_shaft_positions,
    read_inputs,
    sha256,
    unconnected_bearings,
)
from .pipeline.stages.load_paths import bearing_forces, load_paths  # noqa: F401
from .pipeline.stages.modal import MODAL_DEFAULTS, identify_modes_stage, modal_settings, reference_dofs  # noqa: F401
from .pipeline.stages.peaks import _cmif_peaks, find_peaks  # noqa: F401
from .pipeline.stages.predict import predict  # noqa: F401
from .pipeline.stages.reliability import reliability  # noqa: F401
from .pipeline.stages.setup import (  # noqa: F401
    _input_names,
    _prediction_dofs,
    _shaft_dof,
    _test_dofs,
    setup,
    to_global,
)
from .pipeline.stages.sweeps import sweep_study, sweeps  # noqa: F401

__all__ = ["STAGES", "Stage", "run_stages", "read_inputs", "setup", "predict", "find_peaks", "identify_modes_stage",
           "modal_settings", "reference_dofs", "correlate", "load_paths", "sweeps", "sweep_study", "bearing_forces",
           "reliability", "export", "neglected_by_translations_only", "svd_shapes", "to_global", "sha256"]
