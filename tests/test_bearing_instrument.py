"""The instrument-tolerance bootstrap of the bearing identification (hybridfbsm.bearing_id.instrument).

Independent truths: rotation matrices (orthonormal, the drawn angle); a rigid motion read by a
misplaced, misaligned sensor (u + theta x dp, read along the turned direction); a seat that moves
rigidly, measured by turned and moved sensors and hits (the exact re-measurement R_u' A R_f'^T,
against the first-order change the bootstrap forms after the virtual points); on the sample job,
the first-order maps of a hull draw through the coupling against recoupling the changed hull.
"""
from pathlib import Path

import numpy as np
import pytest

from hybridfbsm.bearing_id.instrument import (
    InstrumentBootstrap,
    Tolerances,
    _hits,
    _idm,
    _right,
    _sensors,
    rotations,
)
from hybridfbsm.dofs import Dof
from hybridfbsm.frf import FRF
from hybridfbsm.interface import VirtualPoint
from hybridfbsm.uncertainty import HybridModel

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data"


def test_rotations_are_orthonormal_with_the_drawn_angle():
    rng = np.random.default_rng(3)
    rv = rng.standard_normal((50, 3)) * 0.3
    Q = rotations(rv)
    assert np.allclose(Q @ np.swapaxes(Q, 1, 2), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(Q), 1.0)
    angle = np.arccos(np.clip((np.trace(Q, axis1=1, axis2=2) - 1) / 2, -1, 1))
    assert np.allclose(angle, np.linalg.norm(rv, axis=1), atol=1e-10)
    assert np.allclose(np.einsum("nij,nj->ni", Q, rv), rv, atol=1e-12)  # the axis stays put


def test_draws_have_the_stated_rms():
    rng = np.random.default_rng(0)
    e = np.tile(np.eye(3)[0], (20000, 1))
    tol = Tolerances(orientation_deg=2.0, position_mm=1.5, tilt_deg=3.0, impact_position_mm=2.5)
    n, dp = _sensors(rng, e, tol)
    assert np.degrees(np.sqrt(np.mean(np.arccos(np.clip(n @ e[0], -1, 1)) ** 2))) == pytest.approx(
        2.0 * np.sqrt(2 / 3), rel=0.03)  # of a rotation with rms angle 2 deg, a third is about the axis itself
    assert np.std(dp) * 1e3 == pytest.approx(1.5, rel=0.03)
    n, dp = _hits(rng, e, tol)
    assert np.degrees(np.sqrt(np.mean(np.arccos(np.clip(n @ e[0], -1, 1)) ** 2))) == pytest.approx(3.0, rel=0.03)
    assert np.std(dp) * 1e3 == pytest.approx(2.5, rel=0.03)


def test_test_channels_read_a_rigid_motion_through_their_true_position_and_direction():
    """A shaft node moving rigidly (u, theta): a sensor off by dp and turned reads n' . (u + theta x dp)."""
    boot = InstrumentBootstrap.__new__(InstrumentBootstrap)
    boot.tol = Tolerances(orientation_deg=4.0, position_mm=5.0)
    outs = [Dof(7, 0, 1, "shaft"), Dof(7, 1, -1, "shaft"), Dof(9, 2, 1, "shaft"), Dof(1003, 1, 1, "hull")]
    ext = InstrumentBootstrap._extended(outs, type("M", (), {"dofs": [Dof(n, a, 1, "shaft") for n in (7, 9)
                                                                       for a in range(6)]})())
    assert len(ext) == 13 and ext[-1] == outs[-1]
    M = boot._test_mixing(np.random.default_rng(5), outs, ext, hits=False)
    rng = np.random.default_rng(5)  # the same draws, made again
    e = np.array([np.eye(3)[0], -np.eye(3)[1], np.eye(3)[2]])
    n, dp = _sensors(rng, e, boot.tol, np.array([0, 0, 1]))
    motion = np.random.default_rng(1).standard_normal(13)           # u, theta of nodes 7 and 9, then the hull DOF
    for c in range(3):
        u, theta = motion[6 * (c // 2):6 * (c // 2) + 3], motion[6 * (c // 2) + 3:6 * (c // 2) + 6]
        assert M[c] @ motion == pytest.approx(n[c] @ (u + np.cross(theta, dp[c])), rel=1e-12)
    assert M[3] @ motion == motion[12]                                # a hull channel: read as it is
    assert np.allclose(dp[0], dp[1]) and not np.allclose(dp[0], dp[2])  # one sensor per node


def _rigid_seat(n_f=5, seed=0):
    """A seat moving rigidly: 4 triaxial sensors and 8 hits around its centre, measured without error."""
    rng = np.random.default_rng(seed)
    centre = np.array([0.1, -0.2, 0.3])
    sens = [(Dof(100 + s, a, 1, "hull"), centre + rng.uniform(-0.2, 0.2, 3), np.eye(3)[a])
            for s in range(4) for a in range(3)]
    hits = [(Dof(200 + h, h % 3, -1 if h % 2 else 1, "hull"), centre + rng.uniform(-0.2, 0.2, 3),
             (-1 if h % 2 else 1) * np.eye(3)[h % 3]) for h in range(8)]
    vp = VirtualPoint("seat", 91, centre, sens, hits)
    A = rng.standard_normal((n_f, 6, 6)) + 1j * rng.standard_normal((n_f, 6, 6))  # seat motion per seat load
    Ru = _idm(np.array([s[2] for s in sens]), np.array([s[1] for s in sens]), centre)
    Rf = _idm(np.array([h[2] for h in hits]), np.array([h[1] for h in hits]), centre)
    # the FRF's column of "201:-Y" is the response to a hit along -Y: the channel's direction
    H = Ru @ A @ Rf.T
    frf = FRF(np.linspace(1, 5, n_f), H, [s[0] for s in sens], [h[0] for h in hits], "receptance")
    return HybridModel(frf, "hull", [vp]), vp, A, (sens, hits)


def test_hull_error_is_the_first_order_change_of_a_rigid_seat_remeasured():
    hybrid, vp, A, (sens, hits) = _rigid_seat()
    assert np.allclose(hybrid.reduced().data, A)  # the virtual point sees the seat's motion exactly
    boot = InstrumentBootstrap.__new__(InstrumentBootstrap)
    boot.hybrid, boot.tol = hybrid, Tolerances(orientation_deg=0.01, position_mm=0.01, tilt_deg=0.01,
                                               impact_position_mm=0.01)
    boot._terms = boot._hull_terms()
    red = hybrid.reduced()
    d = boot._hull_error(np.random.default_rng(11), red.data.shape)
    rng = np.random.default_rng(11)  # the same draws, made again: sensors (one per node), then hits
    e_s, p_s = np.array([s[2] for s in sens]), np.array([s[1] for s in sens])
    n_s, dp_s = _sensors(rng, e_s, boot.tol, np.repeat(np.arange(4), 3))
    e_h, p_h = np.array([h[2] for h in hits]), np.array([h[1] for h in hits])
    n_h, dp_h = _hits(rng, e_h, boot.tol)
    Ru2, Rf2 = _idm(n_s, p_s + dp_s, vp.centre), _idm(n_h, p_h + dp_h, vp.centre)
    H2 = Ru2 @ A @ Rf2.T                                             # the seat measured with the errors
    exact = hybrid.reduced(hybrid.with_data(H2)).data - red.data
    assert np.abs(exact).max() > 1e-6 * np.abs(red.data).max()       # the errors do change the reading
    assert np.abs(d - exact).max() < 1e-3 * np.abs(exact).max()      # first order: the rest is O(error^2)


def test_zero_tolerances_add_nothing():
    boot = InstrumentBootstrap.__new__(InstrumentBootstrap)
    boot.tol, boot.n_draws = Tolerances(0.0, 0.0, 0.0, 0.0), 10
    assert not boot.tol.any
    assert np.array_equal(boot.covariance(None, [], np.zeros(2), [0, 1]), np.zeros((2, 2)))


def test_hull_draw_through_the_coupling_equals_recoupling_to_first_order():
    """On the sample job: the first-order maps of a hull draw against coupling the changed hull FRFs."""
    from dataclasses import replace

    from hybridfbsm.coupling import Assembly, Substructure
    from hybridfbsm.pipeline.job import load_job
    from hybridfbsm.pipeline.stages.inputs import read_inputs
    from hybridfbsm.pipeline.stages.setup import setup
    from hybridfbsm.uncertainty.linear import _sensitivities

    job = load_job(SAMPLE / "shaft_hull_identify_job.toml")
    inp = read_inputs(job)
    st = setup(inp)
    boot = InstrumentBootstrap.__new__(InstrumentBootstrap)
    boot.hybrid = HybridModel.from_setup(inp, st)
    boot._terms = boot._hull_terms()
    assert len(boot._terms) == 6  # three seats, sensors and impacts
    freq, left, right = _sensitivities(boot.hybrid, st.test_outputs, st.test_inputs)
    maps = boot._hull_maps(left * boot.hybrid.kind_factor(freq)[:, None, None], right)
    red = boot.hybrid.reduced()

    def couple(hull):
        asm = Assembly([Substructure("hull", hull, frame=boot.hybrid.frame), *boot.hybrid.others], st.connectors)
        return asm.couple(st.test_outputs, st.test_inputs, freq=freq, diagnostics=False).data

    nominal, rel = couple(red), []
    for t in (0.02, 0.002):  # deg and mm
        boot.tol = Tolerances(orientation_deg=t, position_mm=t, tilt_deg=t, impact_position_mm=t)
        linear = sum(_right(L, dR if side == "sensors" else dR.T) @ R for (side, *_), (L, R), dR
                     in zip(boot._terms, maps, boot._hull_draw(np.random.default_rng(4)), strict=True))
        changed = replace(red, data=red.data + boot._hull_error(np.random.default_rng(4), red.data.shape))
        exact = couple(changed) - nominal
        rel.append(np.abs(linear - exact).max() / np.abs(exact).max())
    assert rel[1] < 1e-3 and rel[1] < rel[0] / 5, rel  # what is left is of second order in the errors
