"""Rotational virtual-point DOFs: hand-computed interface modes and weighted inverses, noise figures, warnings."""
import warnings

import numpy as np
import pytest

from hybridfbsm.dofs import Dof, DofTable
from hybridfbsm.errors import UnreliableDofWarning
from hybridfbsm.frf import FRF
from hybridfbsm.interface import Channel, VirtualPoint, _weighted_pinv, interface_modes
from hybridfbsm.pipeline.runner import run
from hybridfbsm.reliability import noise_weights, seat_reliability


def test_interface_modes_of_a_perpendicular_offset_by_hand():
    """Sensor at r = (0, 0.2, 0) from the centre reading +X: y = u_x + (r x e) . theta = u_x - 0.2 theta_z.

    theta_z about +Z moves the point at +Y towards -X (v = theta x r = (-0.2 theta_z, 0, 0)), so the
    RZ entry is -0.2; np.cross(e, r) would give +0.2 and fail here.
    """
    chans = [Channel(Dof(1, 0, 1), (0.0, 0.2, 0.0), (1.0, 0.0, 0.0)),     # +X at +Y
             Channel(Dof(2, 1, 1), (0.0, 0.0, 0.3), (0.0, 1.0, 0.0)),     # +Y at +Z: -0.3 theta_x
             Channel(Dof(3, 2, 1), (0.5, 0.0, 0.0), (0.0, 0.0, 1.0))]     # +Z at +X: -0.5 theta_y
    R = interface_modes(chans, (0.0, 0.0, 0.0))
    want = np.array([[1, 0, 0, 0, 0, -0.2],
                     [0, 1, 0, -0.3, 0, 0],
                     [0, 0, 1, 0, -0.5, 0]])
    np.testing.assert_array_equal(R, want)
    # the same rigid motion seen directly: theta = (0, 0, 1) moves the first sensor by theta x r
    v = np.cross([0, 0, 1.0], [0, 0.2, 0])
    assert R[0, 5] == pytest.approx(v @ [1, 0, 0])


def test_weighted_pseudo_inverse_against_a_hand_computation():
    """Two sensors measure one DOF (R = [1, 1]^T); weights 1 and 3 give T = [1/4, 3/4]."""
    R = np.array([[1.0], [1.0]])
    np.testing.assert_allclose(_weighted_pinv(R, [1.0, 3.0]), [[0.25, 0.75]])
    np.testing.assert_allclose(_weighted_pinv(R, None), [[0.5, 0.5]])
    # a 2-DOF case: (R^T W R)^-1 R^T W computed by hand
    R = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    w = np.array([1.0, 2.0, 4.0])
    A = np.array([[5.0, 4.0], [4.0, 6.0]])        # R^T W R
    B = np.array([[1.0, 0.0, 4.0], [0.0, 2.0, 4.0]])  # R^T W
    np.testing.assert_allclose(_weighted_pinv(R, w), np.linalg.inv(A) @ B)


def _seat(noise_rot: float, seed=0):
    """6-DOF VP from 4 triaxial sensors and a synthetic FRF: rigid motion plus noise on the sensors."""
    rng = np.random.default_rng(seed)
    pos = np.array([[0.1, 0, 0], [-0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]])
    outs = [Dof(100 + i, a, 1, "hull", tuple(p)) for i, p in enumerate(pos) for a in range(3)]
    chans = [(d, d.coord, np.eye(3)[d.axis]) for d in outs]
    vp = VirtualPoint("seat", 9, (0, 0, 0), sensors=chans)
    n_f = 40
    x = np.ones((n_f, 6, 2), complex)
    x[:, 3:] *= 1e-3                      # small rotations: noise dominates them
    y = vp.R_u[None] @ x + noise_rot * (rng.standard_normal((n_f, 12, 2)) + 1j * rng.standard_normal((n_f, 12, 2)))
    frf = FRF(np.linspace(5, 100, n_f), y, DofTable(outs), DofTable([Dof(1, 0, 1, "shaft"), Dof(1, 1, 1, "shaft")]),
              "receptance", units="SI")
    return frf, vp


def test_nsr_flags_noisy_rotations_and_not_translations():
    frf, vp = _seat(1e-3)
    rel = seat_reliability(frf, vp)
    nsr = rel.nsr_median
    assert np.all(nsr[:3] < 0.05) and np.all(nsr[3:] > 0.3)
    assert rel.flagged() == ["9:+RX", "9:+RY", "9:+RZ"]
    # the estimate tracks the true noise (std 1e-3 sqrt(2) per channel, through T); the signal is the
    # measured reduced motion (true motion + noise), so the figure is true / sqrt(1 + true^2)
    true = np.sqrt(2) * 1e-3 * np.sqrt((vp.T_u ** 2).sum(axis=1)) / np.abs([1, 1, 1, 1e-3, 1e-3, 1e-3])
    np.testing.assert_allclose(nsr, true / np.sqrt(1 + true ** 2), rtol=0.2)
    clean = seat_reliability(*_seat(1e-9))
    assert clean.flagged() == []


def test_noise_weights_downweight_the_noisy_sensor():
    frf, vp = _seat(1e-5)
    frf.data[:, 0] += 5e-3 * np.random.default_rng(1).standard_normal((frf.data.shape[0], 2))
    w = noise_weights(frf, vp).sensor_weights
    assert w[0] < 0.05 * np.median(w)


def test_sample_tilt_job_warns_on_the_noisy_thrust_seat_dofs():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = run("sample_data/shaft_hull_tilt_job.toml")
    msgs = [str(w.message) for w in caught if issubclass(w.category, UnreliableDofWarning)]
    assert msgs and all("thrust_bearing" in m and "thrust seat" in m for m in msgs)
    assert any("93:+RY" in m or "93:+RZ" in m or "93:+RX" in m for m in msgs)
    flagged = {f["dof"] for f in res.reliability.flagged}
    assert flagged and all(d.startswith("93:+R") for d in flagged)
