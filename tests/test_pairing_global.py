"""Global one-to-one pairing on a case of our own: a hull measured in a frame rotated 180 degrees, close pairs.

The truth is built here: 14 modes of a shaft on a hull, with shapes on six
shaft channels and six hull channels. The test's hull channels are written
in the hull's own frame, turned 180 degrees about the vertical against the
global one (hull x = global -X, hull y = global -Y), and reach the global
rows through :func:`hybridfbsm.stages.to_global`, as a job's do. The
prediction's modes lie within 0.3 % of the test's, its shapes differ from the
test's by a few percent, and its close pairs are mixed differently:

- 10.200 / 10.290 Hz in the test (0.88 % apart: a close group there) against
  10.205 / 10.310 Hz in the prediction (1.03 %: two single modes);
- 38.0 / 38.4 Hz (0.4 Hz, 1.05 %: two single modes) in the test against
  38.05 / 38.40 Hz (0.92 %: a close group) in the prediction, mixed 40 degrees.

Every mode is present on both sides within the window and is the same mode
(the truth is the pairing by construction), so all 14 must pair, each with
its own partner.
"""
from types import SimpleNamespace

import numpy as np
import pytest
from job_stub import JobStub

from hybridfbsm.correlate import CLAIMED, MAC_LOW, NO_PARTNER, pair_modes_global
from hybridfbsm.dofs import Dof
from hybridfbsm.interface import Frame
from hybridfbsm.modal_id import ModalEstimate
from hybridfbsm.peaks import PeakTable
from hybridfbsm.pipeline.result import JobResult
from hybridfbsm.pipeline.stages.correlate import correlate
from hybridfbsm.pipeline.stages.modal import ModalResult
from hybridfbsm.pipeline.stages.peaks import PeakResult
from hybridfbsm.pipeline.stages.setup import to_global

F_TEST = np.array([6.1, 10.2, 10.29, 17.3, 24.8, 31.5, 38.0, 38.4, 52.0, 61.7, 75.3, 88.0, 103.0, 120.5])
F_PRED = np.array([6.11, 10.205, 10.31, 17.31, 24.86, 31.45, 38.05, 38.40, 52.1, 61.6, 75.5, 88.2, 102.8, 120.7])
HULL_FRAME = Frame.from_axes(x="-X", y="-Y")  # 180 degrees about the vertical
SHAFT_ROWS = [f"{n}:+{a}" for n in (1, 2) for a in "XYZ"]
HULL_ROWS = [f"{n}:+{a}" for n in (1001, 1002) for a in "XYZ"]


def _truth_shapes(seed=3):
    """Global shapes of the 14 modes on the 12 rows (shaft then hull), orthonormal columns."""
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.standard_normal((12, 14))[:, :12])
    return np.column_stack([q, rng.standard_normal((12, 2))])  # 12 rows hold at most 12 orthogonal shapes


def _mix(phi, i, j, angle):
    """Columns i and j turned by ``angle`` inside their plane (how a close pair's shapes come out)."""
    out = phi.copy()
    c, s = np.cos(angle), np.sin(angle)
    out[:, i], out[:, j] = c * phi[:, i] + s * phi[:, j], -s * phi[:, i] + c * phi[:, j]
    return out


def _estimate(freq, shapes, outputs, damping=0.01):
    n = len(freq)
    w = 2 * np.pi * freq
    poles = -damping * w + 1j * w * np.sqrt(1 - damping ** 2)
    est = ModalEstimate(frequency_hz=freq, damping=np.full(n, damping), poles=poles, shapes=shapes.astype(complex),
                        participation=np.ones((1, n), complex), mpc=np.ones(n), mpd=np.zeros(n),
                        residues=np.zeros((n, len(outputs), 1), complex),
                        upper_residual=np.zeros((len(outputs), 1)), lower_residual=np.zeros((len(outputs), 1)),
                        cluster_size=np.full(n, 5))
    return est.with_dofs(list(outputs), ["1:+X"], "accelerance")


def rotated_frame_case():
    """Test and predicted modal estimates of the case and the global output DOFs of the test rows."""
    phi = _truth_shapes()
    rng = np.random.default_rng(11)
    test_global = phi + 0.01 * np.abs(phi).max() * rng.standard_normal(phi.shape)
    pred = _mix(phi + 0.01 * np.abs(phi).max() * rng.standard_normal(phi.shape), 6, 7, np.deg2rad(40))
    hull_local = [Dof.parse(x, "hull") for x in HULL_ROWS]
    hull_global = [to_global(HULL_FRAME, d, "hull") for d in hull_local]
    # a local reading is the global motion along the signed global DOF that to_global gives; the prediction
    # is computed at those signed DOFs, so both sides carry the sign
    sign = np.array([1.0] * 6 + [d.sign for d in hull_global])
    outs_test = SHAFT_ROWS + [f"hull/{x}" for x in HULL_ROWS]
    outs_pred = SHAFT_ROWS + [f"hull/{d.label}" for d in hull_global]
    return (_estimate(F_TEST, test_global * sign[:, None], outs_test),
            _estimate(F_PRED, pred * sign[:, None], outs_pred), hull_global)


def _result(test_est, pred_est):
    res = JobResult(JobStub({"peaks": {"mac_min": 0.6, "freq_window": 0.1}}))
    res.inputs = SimpleNamespace(test_modal=None, files={})
    res.peaks = PeakResult(PeakTable(F_PRED, np.full(14, 0.01), np.ones(14)),
                           PeakTable(F_TEST, np.full(14, 0.01), np.ones(14)))
    res.modes = ModalResult(test_est, pred_est, (5.0, 130.0))
    return res


def test_the_rotated_frame_flips_the_hull_x_and_y_rows():
    _, _, hull_global = rotated_frame_case()
    assert [(d.axis, d.sign) for d in hull_global] == [(0, -1), (1, -1), (2, 1)] * 2


def test_every_mode_of_the_rotated_frame_case_pairs_with_its_own_partner():
    test, pred, _ = rotated_frame_case()
    cor = correlate(_result(test, pred))
    np.testing.assert_array_equal(cor.mode_pairs, np.column_stack([np.arange(14), np.arange(14)]))
    table = cor.to_frame()
    assert table["subspace_mac"].min() >= 0.9
    # the 10.2 Hz mode, within 0.05 % on both sides, and both members of both close pairs
    assert set(table["tag"]) >= {"T2", "T3", "T7", "T8"}
    assert cor.summary()["unpaired_modes"] == []


def test_unpaired_modes_say_why():
    """Three reasons, each built in: no model mode in the window, a shape of another mode, a partner taken."""
    e = np.eye(4)
    f_t = np.array([10.0, 20.0, 30.0, 30.3])
    phi_t = e[:, [0, 1, 2, 2]]  # test modes 2 and 3: one shape, both want model mode 2
    f_m = np.array([14.0, 20.1, 30.1])  # 14 Hz: 40 % from 10 Hz
    phi_m = e[:, [0, 3, 2]]  # 20.1 Hz has another shape than the 20 Hz test mode
    p = pair_modes_global(f_t, phi_t, f_m, phi_m, mac_min=0.6, freq_window=0.1, close=0.001)
    np.testing.assert_array_equal(p.pairs, [[2, 2]])
    assert p.test_reason[0] == NO_PARTNER
    assert p.test_reason[1].startswith(MAC_LOW) and "P2" in p.test_reason[1]
    assert p.test_reason[2] == "" and p.test_reason[3] == f"{CLAIMED} (P3 paired with T3)"
    assert p.model_reason == [NO_PARTNER, p.model_reason[1], ""] and p.model_reason[1].startswith(MAC_LOW)


@pytest.mark.parametrize("swap", [False, True])
def test_a_close_pair_present_on_both_sides_pairs_both_members_whatever_the_grouping(swap):
    """0.4 Hz apart: a close group on one side only (gap 0.92 % against 1.05 %); both members pair, in order."""
    f_a, f_b = np.array([38.0, 38.4]), np.array([38.05, 38.40])
    phi = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
    mixed = _mix(phi, 0, 1, np.deg2rad(40))
    args = (f_b, mixed, f_a, phi) if swap else (f_a, phi, f_b, mixed)
    p = pair_modes_global(*args, mac_min=0.6, freq_window=0.1, close=0.01)
    np.testing.assert_array_equal(p.pairs, [[0, 0], [1, 1]])
    np.testing.assert_allclose(p.score, 1.0, atol=1e-12)


def _modal_sum(freq, fr, phi, part, zeta=0.005, noise=0.0, seed=0):
    """Accelerance of real modes (shapes ``phi``, participations ``part``), plus complex noise of ``noise`` x mean."""
    rng = np.random.default_rng(seed)
    s = 2j * np.pi * freq
    h = np.zeros((len(freq), phi.shape[0], part.shape[0]), complex)
    for k, f in enumerate(fr):
        w = 2 * np.pi * f
        lam = complex(-zeta * w, w * np.sqrt(1 - zeta ** 2))
        a = np.outer(phi[:, k], part[:, k]) / (2j * w)
        h += s[:, None, None] ** 2 * (a / (s - lam)[:, None, None] + a.conj() / (s - np.conj(lam))[:, None, None])
    return h + noise * np.abs(h).mean() * (rng.standard_normal(h.shape) + 1j * rng.standard_normal(h.shape))


def test_modes_identified_from_the_frfs_of_the_case_all_pair():
    """The same case through the FRFs: the test's (1 % noise, hull rows read in the turned frame) and the
    prediction's, two references; every mode is identified on both sides and all 14 pair (before: 12, the
    10.29 Hz and the 38.0 Hz modes left out)."""
    from hybridfbsm import FRF
    from hybridfbsm.modal_id import identify_modes

    phi = _truth_shapes()
    rng = np.random.default_rng(5)
    part = np.abs(rng.standard_normal((2, 14))) + 0.3
    part[:, 1], part[:, 2], part[:, 6], part[:, 7] = [1.0, 0.2], [0.2, 1.0], [1.0, 0.3], [0.3, 1.0]
    hull_global = [to_global(HULL_FRAME, Dof.parse(x, "hull"), "hull") for x in HULL_ROWS]
    sign = np.array([1.0] * 6 + [d.sign for d in hull_global])[:, None]
    freq = np.arange(1, 6001) * 0.025
    pred_phi = _mix(phi + 0.01 * rng.standard_normal(phi.shape), 6, 7, np.deg2rad(40))
    ins = ["1:+X", "1:+Y"]
    test = FRF(freq, _modal_sum(freq, F_TEST, phi * sign, part, noise=0.01), SHAFT_ROWS +
               [f"hull/{x}" for x in HULL_ROWS], ins, kind="accelerance")
    pred = FRF(freq, _modal_sum(freq, F_PRED, pred_phi * sign, part), SHAFT_ROWS +
               [f"hull/{d.label}" for d in hull_global], ins, kind="accelerance")
    t_est = identify_modes(test, band=(4, 130), weighting="rms")
    p_est = identify_modes(pred, band=(4, 130), weighting="rms")
    np.testing.assert_allclose(t_est.frequency_hz, F_TEST, rtol=5e-4)
    np.testing.assert_allclose(p_est.frequency_hz, F_PRED, rtol=5e-4)
    cor = correlate(_result(t_est, p_est))
    np.testing.assert_array_equal(cor.mode_pairs, np.column_stack([np.arange(14), np.arange(14)]))
    assert cor.to_frame()["subspace_mac"].min() > 0.99 and cor.unpaired == []
