"""Passivity check of the power flow (hybridfbsm.passivity; stages operate and power; docs/operating.md).

Truth: a hull that is passive by construction (the hull stand-in's mass, stiffness and modal damping
matrices, as FRFs at the bearing seats) gives no warning and the shares of every line; the same FRFs
time-reversed (the receptance's complex conjugate: the Hermitian part of the mobility negated) at two
known lines make the hull give out power there for any seat force: exactly those two lines are flagged and left out.
"""
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from job_stub import sample_generator

from hybridfbsm import hull, passivity
from hybridfbsm.coupling import Connector, Substructure
from hybridfbsm.dofs import Dof
from hybridfbsm.errors import HybridFBSMWarning
from hybridfbsm.excitation import parse_excitations
from hybridfbsm.frf import FRF
from hybridfbsm.pipeline.job import load_job
from hybridfbsm.pipeline.stages import operate
from hybridfbsm.pipeline.stages.inputs import read_inputs

ROOT = Path(__file__).resolve().parents[1]
SEATS = {"stern_bearing": 91, "intermediate_bearing": 92, "thrust_bearing": 93}
EXCITATION = [
    {"name": "blade rate", "kind": "orders", "orders": [5, 10], "amplitude_N": {"X": [40.0, 8.0], "Y": [15.0, 3.0]},
     "phase_deg": {"Y": [90.0, 30.0]}, "law": "speed2", "reference_rpm": 200.0},
    {"name": "unbalance", "kind": "unbalance", "mass_kg": 0.02, "eccentricity_m": 0.25},
]


def test_lumped_mass_spring_damper_is_passive_and_its_time_reversal_is_not():
    f = np.linspace(0.5, 50, 200)
    w = 2 * np.pi * f
    M, K, C = np.diag([2.0, 1.0]), np.array([[3e3, -1e3], [-1e3, 1e3]]), np.array([[4.0, -1.0], [-1.0, 1.0]])
    jw = 1j * w[:, None, None]
    Y = jw * np.linalg.inv(K[None] + jw ** 2 * M[None] + jw * C[None])
    r = passivity.hull_passivity(Y)
    assert (r > -passivity.RTOL).all() and r.max() <= 1
    bad = [17, 120]
    Y[bad] = -np.conj(Y[bad])  # the receptance's conjugate: the mobility's Hermitian part negated
    r = passivity.hull_passivity(Y)
    assert list(np.flatnonzero(r < -passivity.RTOL)) == bad
    dofs = [Dof(1, 0, 1), Dof(2, 0, 1)]  # the stage turns the hull FRFs into this mobility with FRF.to_kind
    np.testing.assert_allclose(FRF(f, Y / jw, dofs, dofs, "receptance").to_kind("mobility").data, Y)
    assert list(passivity.negative_power([1.0, -1e-9, -1e-3, np.nan], [1.0, 1.0, 1.0, 1.0])) == [False, False,
                                                                                                 True, False]


@pytest.fixture(scope="module")
def model():
    """The sample's shaft and bearings on the stand-in hull's FRFs (passive) at the seats and two outputs."""
    gen = sample_generator()
    inp = read_inputs(load_job(ROOT / "sample_data" / "shaft_hull_job.toml"))
    H = hull.build(ROOT / "sample_data" / "hull_standin.toml")
    mats = Substructure.from_matrices("hull", H.M.toarray(), H.K.toarray(), H.dofs, C=gen.modal_C(H),
                                      frame=inp.hull_frame)
    cons = [Connector.from_bearing(inp.bearings[b], inp.bearings[b].dofs_at(n, "hull")) for b, n in SEATS.items()]
    exc = parse_excitations(EXCITATION, "test.toml")
    exc_dofs, index = operate.excitation_dofs(inp.shaft_model, exc)
    outs = [Dof.parse(x) for x in ("shaft/1:+X", "hull/93:+X", "hull/91:+Y")]
    seats = [d for c in cons for s in "ab" for row in c.terms(s) for d, _ in row if d.group == "hull"]
    local = list(dict.fromkeys(Dof(x.node, x.axis, 1) for x in mats.local_dofs(seats)))
    rows = local + [d for d in dict.fromkeys(Dof(x.node, x.axis, 1) for x in mats.local_dofs(outs[1:]))
                    if d not in local]
    speeds = np.linspace(60.0, 200.0, 8)
    om0 = operate.OperatingModel(mats, None, [], exc_dofs, outs, tuple(exc), (0.5, 250.0), index)
    lines = np.unique(np.round(np.concatenate([om0.lines(s) for s in speeds]), 12))
    data = mats._source.block(lines, None, [d.with_group("hull") for d in rows], [d.with_group("hull") for d in local])
    frf = FRF(lines, data, rows, local, kind="receptance")
    return SimpleNamespace(inp=inp, cons=cons, exc=exc, exc_dofs=exc_dofs, index=index, outs=outs, speeds=speeds,
                           frf=frf, local=local)


class _Fixed:
    def __init__(self, model, cons):
        self.model, self.cons = model, cons

    def __call__(self, rpm, freq):
        return self.model, self.cons


def _run(m, frf):
    hull_sub = Substructure("hull", frf, frame=m.inp.hull_frame)
    om = operate.OperatingModel(hull_sub, _Fixed(m.inp.shaft_model, m.cons),
                                operate.shaft_labels(m.cons, m.exc_dofs, m.outs), m.exc_dofs, m.outs, tuple(m.exc),
                                (0.5, 250.0), m.index)
    op = operate.result_from(om, m.speeds, operate.evaluate_speeds(om, m.speeds), "acceleration")
    setup = SimpleNamespace(assembly=SimpleNamespace(subs={"hull": hull_sub}, connectors=m.cons),
                            vp_result=SimpleNamespace(frf=frf))
    return op, setup


def _shares(op, keep):
    pb = op.bearing_power()
    return {(float(order), b): pb[keep[:, o], o, i].sum() / pb[keep[:, o], o].sum()
            for o, order in enumerate(op.orders) for i, b in enumerate(op.bearings)}


def test_a_passive_hull_gives_no_warning_and_the_shares_of_every_line(model):
    op, setup = _run(model, model.frf)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        operate.passivity_check(op, setup)
    assert not op.nonpassive.any() and op.passivity_summary()["excluded_lines"] == 0
    assert op.passivity_summary()["hull_nonpassive_lines"] == 0
    assert (op.injected > 0).all()
    truth = _shares(op, np.isfinite(op.freq))
    t = op.path_summary_frame()
    for _, r in t.iterrows():
        assert r["share_of_power"] == pytest.approx(truth[(r["order"], r["bearing"])], rel=1e-12)
        assert r["excluded_lines"] == 0
    assert all(p["dominant_power_path"] in SEATS for p in op.peaks())


def test_a_hull_non_passive_at_two_known_lines_warns_naming_them_and_leaves_out_exactly_them(model):
    op0, _ = _run(model, model.frf)
    f = np.round(op0.freq, 12)
    once = [x for x in np.unique(f) if (f == x).sum() == 1]
    chosen = [once[3], once[-4]]
    data = model.frf.data.copy()
    at = np.flatnonzero(np.isin(np.round(model.frf.freq, 12), chosen))
    data[at] = np.conj(data[at])
    frf = FRF(model.frf.freq, data, model.frf.outputs, model.frf.inputs, kind="receptance")
    op, setup = _run(model, frf)
    with pytest.warns(HybridFBSMWarning, match=r"non-passive power flow \(operate\): at 2 of 24 lines") as rec:
        operate.passivity_check(op, setup)
    assert len(rec) == 1
    expect = np.isin(f, chosen)
    np.testing.assert_array_equal(op.nonpassive, expect)
    p = op.passivity_summary()
    assert p["excluded_lines"] == 2 and p["hull_nonpassive_lines"] == 2 and p["hull_nonpassive_at_excluded"] == 2
    msg = str(rec[0].message)
    for k, o in zip(*np.nonzero(expect), strict=True):
        assert f"order {op.orders[o]:g}" in msg and f"{op.speeds_rpm[k]:g}" in msg and f"{op.freq[k, o]:.5g}" in msg
    assert "measured hull FRFs" in msg and op.notes == [msg]
    truth = _shares(op, np.isfinite(op.freq) & ~expect)
    for _, r in op.path_summary_frame().iterrows():
        assert r["share_of_power"] == pytest.approx(truth[(r["order"], r["bearing"])], rel=1e-12)
        assert r["excluded_lines"] == expect[:, list(op.orders).index(r["order"])].sum()
    rk = op.ranking_frame()
    assert rk[~rk["passive"]]["share"].isna().all() and (~rk["passive"]).sum() == 2 * len(op.bearings)


def test_per_output_path_contributions_sum_to_the_coupled_response(model):
    """y_o = sum_b H_hull(o, seat_b) f_b at every hull output, speed and order (the stand-in hull's FRFs)."""
    hull_sub = Substructure("hull", model.frf, frame=model.inp.hull_frame)
    om = operate.OperatingModel(hull_sub, _Fixed(model.inp.shaft_model, model.cons),
                                operate.shaft_labels(model.cons, model.exc_dofs, model.outs), model.exc_dofs,
                                model.outs, tuple(model.exc), (0.5, 250.0), model.index)
    op = operate.result_from(om, model.speeds, operate.evaluate_speeds(om, model.speeds), "acceleration")
    op.contribution = operate.output_contributions(om, op)
    hj = [j for j, o in enumerate(op.outputs) if o.startswith("hull/")]
    assert hj == [1, 2] and np.isnan(op.contribution[:, :, 0]).all()        # shaft/1:+X: no hull path split
    total = op.contribution[:, :, hj].sum(axis=3)
    np.testing.assert_allclose(total, op.response[:, :, hj], rtol=0, atol=1e-10 * np.abs(op.response[:, :, hj]).max())
    # every bearing carries a part, none alone the response (the split is not trivial)
    part = np.abs(op.contribution[:, :, hj])
    assert (part.max(axis=3) < 0.999 * part.sum(axis=3)).all()
    peaks = op.peaks()
    assert {p["dominant_path_to_output"] for p in peaks if p["output"].startswith("hull/")} <= set(SEATS)
    assert all(p["dominant_path_to_output"] is None for p in peaks if p["output"].startswith("shaft/"))
