"""Power flow through the bearings (stage ``power``, docs/operating.md).

Independent truths: the shaft's own dissipation ``1/2 w^2 u^H C u`` from its
FE matrices (a direct solve of the shaft under the input and the bearing forces), an
undamped shaft (all injected power reaches the hull), and the monolithic FE
model of hull + shaft + bearings (``sample_data/make_sample_data.py``), solved
here from its matrices.
"""
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla
from job_stub import sample_generator

from hybridfbsm import shaftline
from hybridfbsm.coupling import Assembly, Connector, Substructure
from hybridfbsm.coupling.forces import connector_forces
from hybridfbsm.dofs import Dof
from hybridfbsm.pipeline.job import load_job
from hybridfbsm.pipeline.stages.inputs import read_inputs
from hybridfbsm.pipeline.stages.power import PowerFlow, power_flow
from hybridfbsm.pipeline.stages.setup import setup

ROOT = Path(__file__).resolve().parents[2]
JOB = ROOT / "sample_data" / "shaft_hull_job.toml"
SEATS = {"stern_bearing": 91, "intermediate_bearing": 92, "thrust_bearing": 93}
AXES = ("X", "Y", "Z", "RX", "RY", "RZ")


@pytest.fixture(scope="module")
def sample():
    job = load_job(JOB)
    inp = read_inputs(job)
    st = setup(inp)
    return inp, st


@pytest.fixture(scope="module")
def sample_power(sample):
    inp, st = sample
    return connector_forces(st.assembly, st.test_inputs), power_flow(st.assembly, st.test_inputs)


def _shaft_loads(model, cf, connectors) -> np.ndarray:
    """Generalised forces on every shaft DOF: each unit input and the bearing forces on the shaft, (n_f, n, n_in)."""
    loads = np.zeros((len(cf.freq), model.n_dof, len(cf.inputs)), complex)
    for j, d in enumerate(cf.inputs):
        i, s = model.dofs.locate([Dof(d.node, d.axis, 1, model.group)])
        loads[:, i[0], j] += s[0] * d.sign
    r0 = 0
    for c in connectors:
        for r, terms in enumerate(c.terms("b")):
            for dd, wt in terms:
                i, s = model.dofs.locate([Dof(dd.node, dd.axis, 1, model.group)])
                loads[:, i[0], :] += s[0] * dd.sign * wt * cf.force[:, r0 + r, :]   # the force on the shaft side
        r0 += c.size
    return loads


def _dissipation_modal(model, cf, connectors) -> np.ndarray:
    """1/2 w^2 sum_m 2 zeta_m w_m |q_m|^2 from the shaft's modes and modal damping, (n_f, n_in) W/N^2."""
    e = model.eigen()
    wn = 2 * np.pi * e.freq_hz
    z = model.damping.ratios(wn)
    w = 2 * np.pi * cf.freq[:, None, None]
    q = np.einsum("im,fij->fmj", e.shapes, _shaft_loads(model, cf, connectors))
    q /= wn[None, :, None] ** 2 - w ** 2 + 2j * (z * wn)[None, :, None] * w
    return 0.5 * w[:, :, 0] ** 2 * np.einsum("m,fmj->fj", 2 * z * wn, np.abs(q) ** 2)


def _dissipation_direct(model, C, cf, connectors) -> np.ndarray:
    """1/2 w^2 u^H C u with u from a direct solve of the shaft's matrices, (n_f, n_in) W/N^2."""
    M, K = model.M.toarray(), model.K.toarray()
    loads = _shaft_loads(model, cf, connectors)
    out = np.empty((len(cf.freq), len(cf.inputs)))
    for k, f in enumerate(cf.freq):
        w = 2 * np.pi * f
        u = np.linalg.solve(K - w * w * M + 1j * w * C, loads[k])
        out[k] = 0.5 * w * w * np.real(np.einsum("ij,ik,kj->j", u.conj(), C, u))
    return out


# ----------------------------------------------------------------------------- balance
def test_power_balance_on_the_sample_with_the_shafts_own_dissipation(sample, sample_power):
    """Injected = into the hull + dissipated in the shaft, at every line.

    The shaft's dissipation is computed here from its response to the input and the
    bearing forces: in its modes (the representation its FRFs use), and by a direct
    solve of its matrices with the FE layer's viscous C of the 1 % modal damping.
    """
    inp, st = sample
    cf, pf = sample_power
    model = inp.shaft_model
    assert model.damping.kind == "modal"
    peak = np.abs(pf.injected).max(axis=0)
    # to 1e-10 of the injected power at every line where it is above 1e-3 of its peak (and of the peak below:
    # the measured hull's noise makes the longitudinal input's injected power cross zero at 46 lines)
    err = np.abs(pf.injected - pf.into_hull.sum(axis=1) - _dissipation_modal(model, cf, st.assembly.connectors))
    assert np.all(err <= 1e-10 * np.maximum(np.abs(pf.injected), 1e-3 * peak)), (err / np.abs(pf.injected)).max()
    assert np.all(err <= 1e-13 * peak)
    # the direct solve agrees with the modal FRFs to ~1e-10 (their own difference), so to 1e-10 of the peak
    diss = _dissipation_direct(model, model._damping_C()[0].toarray(), cf, st.assembly.connectors)
    np.testing.assert_allclose(pf.dissipated, diss, rtol=0, atol=1e-10 * peak.max())
    assert diss.min() >= 0


def test_an_undamped_shaft_passes_all_injected_power_to_the_hull(sample):
    inp, st0 = sample
    cfg = dict(inp.shaft_cfg, damping={"kind": "none"})
    undamped = replace(inp, shaft_model=shaftline.build(cfg, bearings="free"))
    st = setup(undamped)
    pf = power_flow(st.assembly, st.test_inputs)
    scale = np.abs(pf.injected).max(axis=0)
    assert np.all(np.abs(pf.dissipated) <= 1e-10 * scale), (np.abs(pf.dissipated) / scale).max()
    # the damped shaft does dissipate (so the check above can fail): a twentieth of the injected power or more
    damped = power_flow(st0.assembly, st0.test_inputs)
    share = np.trapezoid(damped.dissipated, damped.freq, axis=0) / np.trapezoid(damped.injected, damped.freq, axis=0)
    assert share.min() > 0.05, share


# ----------------------------------------------------------------------------- monolithic
@pytest.fixture(scope="module")
def gen():
    return sample_generator()


@pytest.fixture(scope="module")
def clean(gen, sample):
    """Hybrid model on the clean truth: the hull FE model's FRFs at the seat centres + the job's shaft and bearings."""
    from hybridfbsm import hull

    inp, st = sample
    H = hull.build(ROOT / "sample_data" / "hull_standin.toml")
    seat = [f"{n}:+{a}" for n in SEATS.values() for a in AXES]
    freq = inp.freq
    hull_frf = H.frf(freq, seat, seat)
    shaft_labels = list(dict.fromkeys([d.label for d in st.assembly.subs["shaft"].outputs]))
    shaft_frf = inp.shaft_model.frf(freq, shaft_labels, shaft_labels)
    cons = [Connector.from_bearing(inp.bearings[b], inp.bearings[b].dofs_at(n, "hull"), freq=freq)
            for b, n in SEATS.items()]
    asm = Assembly([Substructure("hull", hull_frf, frame=inp.hull_frame), Substructure("shaft", shaft_frf)], cons)
    return H, asm


def test_hybrid_power_per_bearing_row_equals_the_monolithic_models(gen, sample, clean):
    inp, st = sample
    H, asm = clean
    mono, _ = gen.monolithic(H, inp.shaft_model, factors=dict.fromkeys(SEATS, 1.0))
    M, K, C = mono.M.toarray(), mono.K.toarray(), mono.C.toarray()
    lines = np.arange(0, len(inp.freq), 41)
    freq = inp.freq[lines]
    pf = power_flow(asm, st.test_inputs, freq=freq)
    R6 = sla.block_diag(*[np.asarray([[0.0, 1, 0], [0, 0, 1], [1, 0, 0]])] * 2)  # hull = R @ shaft
    ii, _ = mono.dofs.locate([Dof(d.node, d.axis, 1, "shaft") for d in st.test_inputs])
    for k, f in enumerate(freq):
        w = 2 * np.pi * f
        X = np.linalg.solve(K - w * w * M + 1j * w * C, np.eye(mono.n_dof)[:, ii])
        P_in = 0.5 * np.real(np.conj(1j * w * X[ii, np.arange(len(ii))]))
        np.testing.assert_allclose(pf.injected[k], P_in, rtol=1e-8)
        for r, (b, d) in enumerate(zip(pf.bearing, pf.direction, strict=True)):
            a = AXES.index(d)
            i_s, _ = mono.dofs.locate([Dof(inp.bearings[b].node[a].node, a, 1, "shaft")])
            i_h, _ = mono.dofs.locate([Dof(SEATS[b], h, 1, "hull") for h in range(6)])
            k_row = float(np.real(inp.bearings[b].matrices()[0][a, a]))
            u_seat = R6[:, a] @ X[i_h]                     # seat motion along the row's direction
            F_seat = k_row * (X[i_s[0]] - u_seat)          # the spring's pull on the seat
            P = 0.5 * np.real(F_seat * np.conj(1j * w * u_seat))
            np.testing.assert_allclose(pf.into_hull[k, r], P, rtol=0, atol=1e-8 * np.abs(P_in).max())


def test_noisy_sample_shares_are_within_002_of_the_clean_truths(sample_power, sample, clean):
    _, st = sample
    _, asm = clean
    _, noisy = sample_power
    truth = power_flow(asm, st.test_inputs)
    for label, by_bearing in noisy.shares().items():
        for b, s in by_bearing.items():
            assert abs(s - truth.shares()[label][b]) < 0.02, (label, b, s, truth.shares()[label][b])


def test_paths_as_the_study_found_them(sample_power):
    """Thrust bearing for the longitudinal input, stern bearing for the lateral one (Chen, Chen & Hua 2018)."""
    _, pf = sample_power
    dom = PowerFlow.dominant(replace(pf, names=["longitudinal", "lateral"]))
    assert dom == {"longitudinal": "thrust_bearing", "lateral": "stern_bearing"}


# ----------------------------------------------------------------------------- table
def test_bearing_power_table_columns_and_values(sample_power):
    _, pf = sample_power
    t = pf.to_frame()
    assert list(t.columns) == ["frequency_hz", "input", "bearing", "direction", "power_W"]
    assert set(t["input"]) == {"1:+X", "1:+Y"} and set(t["direction"]) <= set(AXES)
    j, r, k = 1, pf.rows.index("stern_bearing:Y"), 123
    row = t[(t["input"] == pf.inputs[j]) & (t["bearing"] == "stern_bearing") & (t["direction"] == "Y")]
    assert row["power_W"].iloc[k] == pf.into_hull[k, r, j] and row["frequency_hz"].iloc[k] == pf.freq[k]
