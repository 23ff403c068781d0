"""Pairing identified modes with identified modes: subspace angles for close pairs, tags, tables (no rendering).

The truths are closed forms: shapes built at known angles, so MAC and the
principal angles between their spans are known exactly.
"""
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from hybridfbsm.correlate import close_groups, mac, pair_mode_groups, subspace_mac
from hybridfbsm.modal import ModalModel
from hybridfbsm.modal_id import ModalEstimate
from hybridfbsm.peaks import PeakTable
from hybridfbsm.pipeline.result import JobResult
from hybridfbsm.pipeline.stages.correlate import correlate
from hybridfbsm.pipeline.stages.modal import ModalResult, modal_settings, mode_tags, nearest_tags
from hybridfbsm.pipeline.stages.peaks import PeakResult


def _unit(*v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def _plane_pair(t):
    """Two orthonormal vectors of the x-y plane, rotated by t inside it (a 'mixed' close pair)."""
    return np.column_stack([[np.cos(t), np.sin(t), 0, 0], [-np.sin(t), np.cos(t), 0, 0]])


def test_subspace_mac_of_a_rotated_pair_is_one_while_single_macs_are_mixed():
    a = _plane_pair(0.0)
    b = _plane_pair(np.deg2rad(40))
    assert subspace_mac(a, b) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(np.diag(mac(a, b)), np.cos(np.deg2rad(40)) ** 2, atol=1e-12)


def test_subspace_mac_is_cos2_of_the_largest_principal_angle():
    t = np.deg2rad(25)
    a = _plane_pair(0.0)
    b = np.column_stack([[1, 0, 0, 0], [0, np.cos(t), np.sin(t), 0]])  # second direction tilted out by t
    assert subspace_mac(a, b) == pytest.approx(np.cos(t) ** 2, abs=1e-12)
    # one vector against a plane: the cos^2 of its angle to the plane
    v = np.array([np.cos(t), 0, np.sin(t), 0])
    assert subspace_mac(v, a) == pytest.approx(np.cos(t) ** 2, abs=1e-12)
    # complex factors do not matter
    assert subspace_mac(a * (1 + 2j), b * np.exp(0.3j)) == pytest.approx(np.cos(t) ** 2, abs=1e-12)


def test_close_groups_chain_by_relative_gap():
    assert close_groups([100.0, 24.3, 24.31, 24.4, 50.0], close=0.005) == [[1, 2, 3], [4], [0]]
    assert close_groups([10.0, 10.2], close=0.01) == [[0], [1]]


def test_close_pair_pairs_as_a_group_where_single_vectors_would_fail():
    """Test and model pairs span the same plane, mixed by 45 degrees: single MAC 0.5 < mac_min, group MAC 1."""
    phi_t = np.vstack([_plane_pair(0.0), np.zeros((1, 2))])
    phi_m = np.vstack([_plane_pair(np.pi / 4), np.zeros((1, 2))])
    f_t, f_m = np.array([50.0, 50.1]), np.array([49.0, 49.2])
    pairs, score = pair_mode_groups(f_t, phi_t, f_m, phi_m, mac_min=0.8, freq_window=0.1, close=0.01)
    np.testing.assert_array_equal(pairs, [[0, 0], [1, 1]])  # inside the group: frequency order
    np.testing.assert_allclose(score, 1.0, atol=1e-12)
    alone, _ = pair_mode_groups(f_t, phi_t, f_m, phi_m, mac_min=0.8, freq_window=0.1, close=1e-6)
    assert len(alone) == 0  # as single modes, no MAC reaches 0.8


def test_one_test_mode_against_a_predicted_pair_takes_the_closer_shape():
    t = np.deg2rad(20)
    phi_m = np.column_stack([[1, 0, 0], [0, 1, 0]]).astype(float)
    phi_t = np.array([np.cos(t), np.sin(t), 0.0])  # in the plane, nearer model mode 0
    pairs, score = pair_mode_groups([30.0], phi_t, [29.9, 30.0], phi_m, mac_min=0.9, freq_window=0.1)
    np.testing.assert_array_equal(pairs, [[0, 0]])
    assert score[0] == pytest.approx(1.0, abs=1e-12)


def test_pairing_respects_the_window_and_mac_min_and_is_one_to_one():
    phi = np.eye(3)
    f_t = np.array([10.0, 20.0, 30.0])
    f_m = np.array([10.5, 26.0, 30.2])  # 26 Hz is 30 % from 20 Hz
    pairs, score = pair_mode_groups(f_t, phi, f_m, phi, mac_min=0.6, freq_window=0.1)
    np.testing.assert_array_equal(pairs, [[0, 0], [2, 2]])
    np.testing.assert_allclose(score, 1.0)
    swapped = np.eye(3)[:, [1, 0, 2]]  # model mode 0 has test mode 1's shape
    pairs, _ = pair_mode_groups(f_t, phi, [10.5, 19.0, 30.2], swapped, mac_min=0.6, freq_window=0.1)
    np.testing.assert_array_equal(pairs, [[2, 2]])


def test_tags_and_nearest_tags():
    assert mode_tags(3, "T") == ["T1", "T2", "T3"]
    assert nearest_tags([10.05, 15.0], [10.0, 20.0], ["P1", "P2"]) == ["P1", ""]


# ----------------------------------------------------------------------------- stage objects
def _estimate(freq, shapes, outputs, inputs=("1:+X",), damping=0.01):
    freq = np.asarray(freq, float)
    n = len(freq)
    w = 2 * np.pi * freq
    poles = -damping * w + 1j * w * np.sqrt(1 - damping ** 2)
    shapes = np.asarray(shapes, complex).reshape(len(outputs), n)
    est = ModalEstimate(frequency_hz=freq, damping=np.full(n, damping), poles=poles, shapes=shapes,
                        participation=np.ones((len(inputs), n), complex), mpc=np.ones(n), mpd=np.zeros(n),
                        residues=np.zeros((n, len(outputs), len(inputs)), complex),
                        upper_residual=np.zeros((len(outputs), len(inputs))),
                        lower_residual=np.zeros((len(outputs), len(inputs))), cluster_size=np.full(n, 5))
    return est.with_dofs(list(outputs), list(inputs), "accelerance")


class _Job:
    def __init__(self, spec):
        self.spec, self.path = spec, Path("stub.toml")

    def table(self, key, default=None):
        return self.spec.get(key, {} if default is None else default)

    @property
    def settings(self):
        from hybridfbsm.pipeline.settings import parse_settings

        return parse_settings(self.path, self.spec)


def _result(test_est, pred_est, modal_file=None):
    res = JobResult(_Job({"peaks": {"mac_min": 0.6, "freq_window": 0.1}}))
    outs = test_est.outputs
    res.inputs = SimpleNamespace(test_modal=modal_file, test_frf=SimpleNamespace(outputs=outs),
                                 files={"test_modal": Path("fit.uff"), "test": Path("test.uff")})
    res.peaks = PeakResult(PeakTable(np.array([49.1, 70.2]), np.full(2, np.nan), np.ones(2)),
                           PeakTable(np.array([50.05, 71.0]), np.array([0.01, 0.02]), np.ones(2)))
    res.modes = ModalResult(test_est, pred_est, (40.0, 90.0))
    return res


def _sample_sets():
    outs = ["1:+X", "2:+X", "3:+X", "4:+X"]
    t = np.deg2rad(30)
    phi_t = np.column_stack([_plane_pair(0.0), [0, 0, 1, 0]])
    phi_p = np.column_stack([_plane_pair(np.pi / 4), [0, 0, np.cos(t), np.sin(t)], [0, 0, 0, 1]])
    test = _estimate([50.0, 50.1, 71.0], phi_t, outs)
    pred = _estimate([49.0, 49.2, 70.0, 80.0], phi_p, outs)
    return test, pred, t, outs


def test_correlate_stage_pairs_groups_and_tags_every_table():
    test, pred, t, outs = _sample_sets()
    cor = correlate(_result(test, pred))
    np.testing.assert_array_equal(cor.mode_pairs, [[0, 0], [1, 1], [2, 2]])
    np.testing.assert_allclose(cor.pair_score, [1.0, 1.0, np.cos(t) ** 2], atol=1e-12)
    table = cor.to_frame()
    assert table["tag"].tolist() == ["T1", "T2", "T3"] and table["model_tag"].tolist() == ["P1", "P2", "P3"]
    assert table["error_percent"].tolist() == pytest.approx([-2.0, 100 * (49.2 - 50.1) / 50.1, 100 * (70 - 71) / 71])
    np.testing.assert_allclose(table["mac"], [0.5, 0.5, np.cos(t) ** 2], atol=1e-12)
    np.testing.assert_allclose(cor.automac_test, np.eye(3), atol=1e-12)
    assert cor.mac_labels()[0][0] == "T1 50.0" and cor.mac_labels()[1][3] == "P4 80.0"
    peaks = cor.frf_frame()  # test peak 50.05 Hz lies on T1/T2 (nearest T1), 71 Hz on T3
    assert peaks["tag"].tolist() == ["T1", "T3"] and peaks["model_tag"].tolist() == ["P1", "P3"]
    s = cor.summary()
    assert s["n_test_modes"] == 3 and s["n_predicted_modes"] == 4 and s["n_paired"] == 3
    assert s["max_abs_error_percent"] == pytest.approx(2.0)
    assert "modal_file_pairs" not in s


def test_correlate_stage_compares_the_modal_file_with_the_identified_test_modes():
    test, pred, _, outs = _sample_sets()
    phi = np.column_stack([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    modal = ModalModel([50.2, 50.3, 71.5, 300.0], [0.01] * 4, phi, outs)  # the 300 Hz mode is out of the band
    cor = correlate(_result(test, pred, modal))
    files = cor.file_frame()
    assert files["tag"].tolist() == ["F1", "F2", "F3"] and files["test_tag"].tolist() == ["T1", "T2", "T3"]
    np.testing.assert_allclose(files["mac"], 1.0)
    assert cor.summary()["n_modal_file_modes"] == 3


def test_correlate_stage_without_modes_keeps_the_peak_pairs():
    test, pred, _, _ = _sample_sets()
    res = _result(test, pred)
    res.modes = None
    cor = correlate(res)
    assert cor.mode_pairs is None and cor.to_frame() is None
    assert list(cor.summary()) == ["frf_peak_pairs"]


def test_nearly_collinear_shapes_span_one_direction_only():
    """Two poles of one mode (shapes 1e-3 apart) must not lend a plane to a vector at 80 degrees."""
    e1, e2 = np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    pair = np.column_stack([e1, e1 + 1e-3 * e2])
    v = np.cos(np.deg2rad(80)) * e1 + np.sin(np.deg2rad(80)) * e2
    assert subspace_mac(v, pair) == pytest.approx(np.cos(np.deg2rad(80)) ** 2, abs=1e-3)
    assert subspace_mac(v, pair, rtol=0.0) == pytest.approx(1.0)  # the raw span would take it


@pytest.mark.parametrize("modal, words", [
    ({"weighting": "coherent"}, "[modal] weighting = 'coherent'"),
    ({"max_order": 1}, "[modal] max_order = 1"),
    ({"close": 0.5}, "[modal] close = 0.5"),
])
def test_bad_modal_settings_name_the_job_and_key(modal, words):
    from hybridfbsm.errors import ConfigError

    with pytest.raises(ConfigError) as err:
        modal_settings(_Job({"modal": modal}))
    assert "stub.toml" in str(err.value) and words in str(err.value)


def test_modal_table_is_part_of_the_job_schema(tmp_path):
    from hybridfbsm.errors import ConfigError
    from hybridfbsm.pipeline.job import check_job

    spec = {"band": {"f_min": 1, "f_max": 2}, "hull": {"file": "h.uff"}, "shaft": {"config": "s.toml"},
            "connection": [{"bearing": "b", "hull_node": 1}], "test": {"frf": "t.uff"}}
    check_job(tmp_path / "j.toml", {**spec, "modal": {"max_order": 30, "weighting": "rms", "close": 0.01}})
    with pytest.raises(ConfigError, match="max_order"):
        check_job(tmp_path / "j.toml", {**spec, "modal": {"max_order": 30.5}})
