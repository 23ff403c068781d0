"""The old import paths (kept for one release, CHANGELOG.md) give the very objects of the new ones."""
import importlib

import pytest

#: old module -> {name: new module}
MOVED = {
    "jobs": {"Job": "pipeline.job", "load_job": "pipeline.job", "check_job": "pipeline.job", "run": "pipeline.runner",
             "run_job": "pipeline.runner", "read_inputs": "pipeline.stages.inputs", "setup": "pipeline.stages.setup",
             "to_global": "pipeline.stages.setup", "bearing_forces": "pipeline.stages.load_paths",
             "sha256": "pipeline.stages.inputs", "Inputs": "pipeline.result", "Setup": "pipeline.result",
             "JobResult": "pipeline.result", "track_peaks": "peaks"},
    "stages": {"STAGES": "pipeline.runner", "Stage": "pipeline.runner", "run_stages": "pipeline.runner",
               "read_inputs": "pipeline.stages.inputs", "setup": "pipeline.stages.setup",
               "predict": "pipeline.stages.predict", "find_peaks": "pipeline.stages.peaks",
               "identify_modes_stage": "pipeline.stages.modal", "modal_settings": "pipeline.stages.modal",
               "reference_dofs": "pipeline.stages.modal", "correlate": "pipeline.stages.correlate",
               "svd_shapes": "pipeline.stages.correlate", "load_paths": "pipeline.stages.load_paths",
               "bearing_forces": "pipeline.stages.load_paths", "sweeps": "pipeline.stages.sweeps",
               "sweep_study": "pipeline.stages.sweeps", "reliability": "pipeline.stages.reliability",
               "export": "pipeline.stages.export", "to_global": "pipeline.stages.setup",
               "neglected_by_translations_only": "pipeline.stages.bearings", "sha256": "pipeline.stages.inputs",
               "_bearing_connector": "pipeline.stages.bearings", "_shaft_dof": "pipeline.stages.setup"},
    "stage_inputs": {"read_inputs": "pipeline.stages.inputs", "check_shaft_positions": "pipeline.stages.inputs",
                     "unconnected_bearings": "pipeline.stages.inputs"},
    "stage_uncertainty": {"uncertainty": "pipeline.stages.uncertainty", "settings": "pipeline.stages.uncertainty",
                          "start": "pipeline.stages.uncertainty", "finish": "pipeline.stages.uncertainty",
                          "measured_variance": "pipeline.stages.uncertainty",
                          "N_FIRST_ORDER": "pipeline.stages.uncertainty"},
    "stage_bearings": {"reliability": "pipeline.stages.reliability", "_points": "pipeline.stages.bearings",
                       "_bearing_connector": "pipeline.stages.bearings",
                       "neglected_by_translations_only": "pipeline.stages.bearings"},
    "results": {"JobResult": "pipeline.result", "Inputs": "pipeline.result", "Setup": "pipeline.result",
                "Prediction": "pipeline.stages.predict", "PeakResult": "pipeline.stages.peaks",
                "ModalResult": "pipeline.stages.modal", "CorrelationResult": "pipeline.stages.correlate",
                "LoadPaths": "pipeline.stages.load_paths", "SweepStudy": "pipeline.stages.sweeps",
                "SweepTrack": "pipeline.stages.sweeps", "mode_tags": "pipeline.stages.modal",
                "nearest_tags": "pipeline.stages.modal", "draw_sweep": "pipeline.stages.sweeps",
                "is_decade": "pipeline.stages.sweeps", "sweeps_summary": "pipeline.result"},
    "results_uncertainty": {"UncertaintyResult": "pipeline.stages.uncertainty",
                            "plot_band": "pipeline.stages.uncertainty"},
    "job_checks": {"check_stage_settings": "pipeline.job"},
    "validation": {"build_report": "report.build", "_shaft_driving_points": "report.sections.setup",
                   "_sweep_section": "report.sections.sweeps", "_decade": "pipeline.stages.sweeps"},
}


@pytest.mark.parametrize("old, name, new", [(o, n, m) for o, names in MOVED.items() for n, m in names.items()])
def test_an_old_path_gives_the_same_object(old, name, new):
    got = getattr(importlib.import_module(f"hybridfbsm.{old}"), name)
    want = getattr(importlib.import_module(f"hybridfbsm.{new}"), "is_decade" if name == "_decade" else name)
    assert got is want


@pytest.mark.parametrize("module, name", [("bearing_id", "identify"), ("bearing_id", "identify_job"),
                                          ("export", "prediction_export")])
def test_a_stage_adapter_left_its_domain_package_with_a_pointer(module, name):
    """bearing_id and export import no job code, so these names are not shimmed: the error says where they went."""
    mod = importlib.import_module(f"hybridfbsm.{module}")
    with pytest.raises(AttributeError, match=r"moved to hybridfbsm\.pipeline\.stages\.(identify|export)\."):
        getattr(mod, name)
    new = importlib.import_module("hybridfbsm.pipeline.stages." + ("export" if module == "export" else "identify"))
    assert callable(getattr(new, name))
