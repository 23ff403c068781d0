"""The coupled system at speed: the job's prediction (hull at standstill, shaft at [shaft] speed_rpm) against a
monolithic model (the sample generator's hull FE + the shaft at speed with its gyroscopic matrix), issue 22."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla
from job_stub import sample_generator

from hybridfbsm import hull, importers, shaftline
from hybridfbsm.dofs import Dof
from hybridfbsm.fe.lumped import offset_transform
from hybridfbsm.pipeline.job import load_job
from hybridfbsm.pipeline.result import JobResult
from hybridfbsm.pipeline.stages.inputs import read_inputs
from hybridfbsm.pipeline.stages.predict import predict
from hybridfbsm.pipeline.stages.setup import setup

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"
FREQ = np.arange(2.0, 120.5, 0.5)
SEATS = {"stern_bearing": 91, "intermediate_bearing": 92, "thrust_bearing": 93}
AXES = ("X", "Y", "Z", "RX", "RY", "RZ")
SHAFT_OUT = ["propeller:+Y", "propeller:+Z", "propeller:+X", "stern_bearing:+Y", "stern_bearing:+Z"]
HULL_OUT = [46, 10]


def _generator():
    return sample_generator()


@pytest.fixture(scope="module")
def hull_model():
    return hull.build(SAMPLE / "hull_standin.toml")


def write_job(tmp_path, hull_model, speed_rpm) -> Path:
    """A prediction-only job on the hull FE's FRFs at the seats (hull frame), shaft at ``speed_rpm``."""
    seat_dofs = [f"{n}:+{a}" for n in SEATS.values() for a in AXES]
    outs = seat_dofs + [f"{n}:+{a}" for n in HULL_OUT for a in ("X", "Y", "Z")]
    frf = hull_model.frf(FREQ, outs, seat_dofs)
    importers.write(frf.replace(outputs=frf.outputs.with_group(""), inputs=frf.inputs.with_group(""))
                    if hasattr(frf.outputs, "with_group") else frf, tmp_path / "hull.h5")
    (tmp_path / "shaft.toml").write_text((SAMPLE / "propeller_shaft.toml").read_text())
    cons = "\n".join(f'[[connection]]\nbearing = "{b}"\nhull_node = {n}\n' for b, n in SEATS.items())
    outputs = ", ".join(f'"shaft/{x}"' for x in SHAFT_OUT) + ", " + ", ".join(
        f'"hull/{n}:+{a}"' for n in HULL_OUT for a in ("X", "Y", "Z"))
    (tmp_path / "job.toml").write_text(f'''title = "at speed"
[output]
kind = "receptance"
[band]
f_min = {FREQ[0]}
f_max = {FREQ[-1]}
[hull]
file = "hull.h5"
frame = {{ x = "+Y", y = "+Z" }}
[shaft]
config = "shaft.toml"
speed_rpm = {speed_rpm}
{cons}
[prediction]
inputs = ["propeller:+Y", "propeller:+Z", "propeller:+X"]
outputs = [{outputs}]
''')
    return tmp_path / "job.toml"


def monolithic_receptance(hull_model, speed_rpm, outs, ins):
    """(K - w^2 M + j w (C + Omega G))^-1 of hull + shaft at speed + nominal bearings, solved on each line.

    The shaft's modal damping C is that of its standstill model (the sample generator's ``modal_C`` of the
    standstill build's M and K): damping is the structure's, the same at every speed."""
    g = _generator()
    shaft = shaftline.build(SAMPLE / "propeller_shaft.toml", bearings="free", speed_rpm=speed_rpm)
    standstill = shaftline.build(SAMPLE / "propeller_shaft.toml", bearings="free", speed_rpm=0.0)
    R6 = sla.block_diag(hull.R_SHAFT_TO_HULL, hull.R_SHAFT_TO_HULL)
    nh, ns = hull_model.n_dof, shaft.n_dof
    n = nh + ns
    M = sla.block_diag(hull_model.M.toarray(), shaft.M.toarray())
    K = sla.block_diag(hull_model.K.toarray(), shaft.K.toarray())
    C = sla.block_diag(g.modal_C(hull_model), g.modal_C(standstill) + shaft.spin * shaft.G.toarray())
    dofs = list(hull_model.dofs) + list(shaft.dofs)
    idx = {(d.group, d.node, d.axis): i for i, d in enumerate(dofs)}
    for con in shaftline.connectors(shaft.config):
        Ts = offset_transform(con.offset)
        i_s = [idx[("shaft", con.node_id, a)] for a in range(6)]
        i_h = [idx[("hull", SEATS[con.name], a)] for a in range(6)]
        for a in con.axes:
            b = np.zeros(n)
            b[i_s] += Ts[a]
            b[i_h] -= R6[:, a]
            K += float(con.stiffness[a, a].real) * np.outer(b, b)
    ro = [idx[(d.group, d.node, d.axis)] for d in outs]
    ci = [idx[(d.group, d.node, d.axis)] for d in ins]
    sign_o = np.array([d.sign for d in outs])
    sign_i = np.array([d.sign for d in ins])
    out = np.empty((len(FREQ), len(ro), len(ci)), complex)
    for j, f in enumerate(FREQ):
        w = 2 * np.pi * f
        out[j] = np.linalg.solve(K - w * w * M + 1j * w * C, np.eye(n)[:, ci])[ro]
    return out * sign_o[None, :, None] * sign_i[None, None, :]


def _hull_to_global(d: Dof) -> Dof:
    """A hull-frame DOF as the global one it is (hull = R shaft)."""
    k = int(np.argmax(np.abs(hull.R_SHAFT_TO_HULL[d.axis % 3])))
    return Dof(d.node, k + 3 * (d.axis >= 3), 1, "hull")


def _global_to_hull(d: Dof) -> Dof:
    a = int(np.argmax(np.abs(hull.R_SHAFT_TO_HULL[:, d.axis % 3])))
    return Dof(d.node, a + 3 * (d.axis >= 3), d.sign, "hull")


@pytest.mark.parametrize("speed_rpm", [0.0, 3000.0])
def test_coupled_prediction_at_speed_equals_the_monolithic_model(tmp_path, hull_model, speed_rpm):
    job = load_job(write_job(tmp_path, hull_model, speed_rpm))
    res = JobResult(job)
    res.inputs = read_inputs(job)
    assert res.inputs.shaft_model.speed_rpm == pytest.approx(speed_rpm)
    res.setup = setup(res.inputs)
    pred = predict(res).frf
    outs = [d if d.group == "shaft" else _global_to_hull(d) for d in pred.outputs]
    truth = monolithic_receptance(hull_model, speed_rpm, outs, list(pred.inputs))
    err = np.linalg.norm(pred.data - truth, axis=(1, 2)) / np.linalg.norm(truth, axis=(1, 2))
    assert err.max() < 1e-8, err.max()
    i_y, i_z = [d.label for d in pred.inputs].index("1:+Y"), [d.label for d in pred.inputs].index("1:+Z")
    o_y, o_z = [d.label for d in pred.outputs].index("1:+Y"), [d.label for d in pred.outputs].index("1:+Z")
    yz, zy = pred.data[:, o_y, i_z], pred.data[:, o_z, i_y]
    t_yz, t_zy = truth[:, o_y, i_z], truth[:, o_z, i_y]
    if speed_rpm:
        # non-reciprocal: H_yz != H_zy, each with the monolithic model's sign (nearly opposite to each other)
        assert np.abs(yz - zy).max() > 0.5 * np.abs(yz).max()
        np.testing.assert_allclose(yz, t_yz, rtol=1e-7, atol=1e-8 * np.abs(t_yz).max())
        np.testing.assert_allclose(zy, t_zy, rtol=1e-7, atol=1e-8 * np.abs(t_zy).max())
        assert np.sign((yz * np.conj(t_yz)).real).min() > 0 and np.sign((zy * np.conj(t_zy)).real).min() > 0
    else:
        np.testing.assert_allclose(yz, zy, rtol=1e-8, atol=1e-10 * np.abs(pred.data).max())


def test_sample_job_prediction_at_speed_zero_is_the_standstill_one(tmp_path):
    """[shaft] speed_rpm = 0 gives the standstill job bit for bit (the stored summary stays valid)."""
    text = (SAMPLE / "shaft_hull_job.toml").read_text()
    a = text.replace('config = "propeller_shaft.toml"', f'config = "{SAMPLE / "propeller_shaft.toml"}"')
    a = a.replace('file = "hull_measured.uff"', f'file = "{SAMPLE / "hull_measured.uff"}"')
    a = a.replace('frf = "assembly_test.uff"', f'frf = "{SAMPLE / "assembly_test.uff"}"')
    a = a.replace('modal = "assembly_modal.uff"', f'modal = "{SAMPLE / "assembly_modal.uff"}"')
    a = a.replace('coherence_file = "hull_measured.h5"', f'coherence_file = "{SAMPLE / "hull_measured.h5"}"')
    b = a.replace("[shaft]\n", "[shaft]\nspeed_rpm = 0.0\n", 1)
    preds = []
    for name, body in (("a.toml", a), ("b.toml", b)):
        (tmp_path / name).write_text(body)
        job = load_job(tmp_path / name)
        res = JobResult(job)
        res.inputs = read_inputs(job)
        res.setup = setup(res.inputs)
        preds.append(predict(res).frf.data)
    assert "speed_rpm = 0.0" in b
    np.testing.assert_array_equal(preds[0], preds[1])
