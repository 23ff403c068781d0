"""The correlation stage's level check: a test read with the wrong units is told, not paired silently.

Truth: a units slip scales every test value by one factor, so the level offset moves by exactly
20 log10 of it (the medians of the log ratios shift by that constant).
"""
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from hybridfbsm.errors import HybridFBSMWarning
from hybridfbsm.pipeline.job import load_job
from hybridfbsm.pipeline.runner import STAGES, run_stages
from hybridfbsm.pipeline.stages.correlate import LEVEL_WARN_DB, CorrelationResult, _level_check, level_offset_db

SAMPLE = Path(__file__).resolve().parents[2] / "sample_data"
G = 9.80665  # m/s^2 per g


@pytest.fixture(scope="module")
def predicted():
    job = load_job(SAMPLE / "shaft_hull_job.toml")
    return run_stages(job, [s for s in STAGES if s.field in ("inputs", "setup", "prediction")])


def _empty():
    return CorrelationResult(np.array([]), np.array([]), np.array([]), np.zeros((0, 2), int))


def test_the_sample_test_is_at_the_predictions_level_and_gives_no_warning(predicted):
    out = _empty()
    _level_check(out, predicted)  # warnings are errors in this suite
    assert abs(out.level_offset_db) < 1.0 and out.level_note == ""


def test_a_test_in_g_per_newton_read_as_si_is_warned_with_its_offset(predicted):
    base = level_offset_db(predicted.inputs.test_frf, predicted.prediction.frf)
    test = predicted.inputs.test_frf
    predicted.inputs.test_frf = replace(test, data=test.data * G)
    try:
        out = _empty()
        with pytest.warns(HybridFBSMWarning, match=r"assembly_test\.uff: the test's FRFs are \+\d+\.\d dB from the "
                                                    r"prediction's .*check the test file's units"):
            _level_check(out, predicted)
    finally:
        predicted.inputs.test_frf = test
    assert out.level_offset_db - base == pytest.approx(20 * np.log10(G), abs=1e-9)
    assert out.level_offset_db > LEVEL_WARN_DB


def test_lines_where_a_side_is_zero_are_left_out():
    from hybridfbsm.dofs import DofTable
    from hybridfbsm.frf import FRF

    f = np.linspace(1, 10, 5)
    dofs = DofTable(["1:+X"])
    a = FRF(f, np.full((5, 1, 1), 2.0 + 0j), dofs, dofs, "receptance")
    b = replace(a, data=np.array([1.0, 1.0, 0.0, 1.0, 1.0])[:, None, None] + 0j)
    assert level_offset_db(a, b) == pytest.approx(20 * np.log10(2.0), abs=1e-12)
