"""Noise-weighted virtual points reach every stage that reduces the hull again (issue 20).

``setup`` applies the job's ``weights = "noise"``; the uncertainty model (and through it
the identification bootstrap) must reduce the hull with the same weighted points, not
the plain ones. The truth is a weighted least-squares reduction written out here from
the channels' positions and directions, ``T = (R^T W R)^-1 R^T W``.
"""
from pathlib import Path

import numpy as np
import pytest

from hybridfbsm import uncertainty as unc
from hybridfbsm.pipeline.job import load_job
from hybridfbsm.pipeline.result import JobResult
from hybridfbsm.pipeline.stages.inputs import read_inputs
from hybridfbsm.pipeline.stages.predict import predict
from hybridfbsm.pipeline.stages.setup import setup
from hybridfbsm.reliability import noise_weights

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "sample_data"


@pytest.fixture(scope="module")
def weighted(tmp_path_factory):
    text = (SAMPLE / "shaft_hull_job.toml").read_text()
    for name in ("hull_measured.uff", "hull_measured.h5", "propeller_shaft.toml", "assembly_test.uff",
                 "assembly_modal.uff"):
        text = text.replace(f'"{name}"', f'"{(SAMPLE / name).as_posix()}"')
    text = text.replace("impacts = [111,", 'weights = "noise"\nimpacts = [111,')
    text = text.replace("impacts = [311,", 'weights = "noise"\nimpacts = [311,')
    path = tmp_path_factory.mktemp("noise") / "job.toml"
    path.write_text(text)
    job = load_job(path)
    inp = read_inputs(job)
    return inp, setup(inp)


def _hand_pinv(channels, centre, w):
    """Weighted pseudo-inverse of the rigid-body interface modes, from first principles."""
    rows = []
    for c in channels:
        e, r = np.asarray(c.direction, float), np.asarray(c.position, float) - np.asarray(centre, float)
        rows.append(np.concatenate([e, np.cross(r, e)]))  # e . (u + theta x r) = e . u + theta . (r x e)
    R, W = np.array(rows), np.diag(w)
    return np.linalg.solve(R.T @ W @ R, R.T @ W)


def test_uncertainty_model_reduces_the_hull_with_the_weighted_points(weighted):
    inp, st = weighted
    stern = next(p for p in inp.points if p.name == "stern seat")
    wp = noise_weights(inp.hull_frf, stern)
    assert wp.sensor_weights is not None and np.ptp(wp.sensor_weights) > 0.05  # the weights do differ
    T_u = _hand_pinv(stern.sensors, stern.centre, wp.sensor_weights)
    T_f = _hand_pinv(stern.impacts, stern.centre, wp.impact_weights or np.ones(len(stern.impacts)))
    H = inp.hull_frf
    io, so = H.outputs.locate([c.dof for c in stern.sensors])
    ii, si = H.inputs.locate([c.dof for c in stern.impacts])
    block = H.data[:, io][:, :, ii] * so[None, :, None] * si[None, None, :]
    hand = T_u[None] @ block @ T_f.T[None]

    red = unc.HybridModel.from_setup(inp, st).reduced()
    labels = [f"91:+{a}" for a in ("X", "Y", "Z", "RX", "RY", "RZ")]
    ro, _ = red.outputs.locate(labels)
    ri, _ = red.inputs.locate(labels)
    got = red.data[:, ro][:, :, ri]
    assert np.max(np.abs(got - hand)) <= 1e-9 * np.max(np.abs(hand))


def test_uncertainty_nominal_equals_the_prediction_with_noise_weights(weighted):
    inp, st = weighted
    res = JobResult(inp.job)
    res.inputs, res.setup = inp, st
    pred = predict(res).frf
    model = unc.HybridModel.from_setup(inp, st)
    nominal = model.couple([d.full_label for d in pred.outputs], [d.full_label for d in pred.inputs],
                           kind=pred.kind)
    assert np.max(np.abs(nominal.data - pred.data)) <= 1e-10 * np.max(np.abs(pred.data))


def test_setup_holds_the_hybrid_model_the_later_stages_start_from(weighted):
    """One source: ``Setup.hybrid`` has the weighted points, and reduces the hull as the assembly's hull is."""
    inp, st = weighted
    assert unc.HybridModel.from_setup(inp, st) is st.hybrid
    assert st.hybrid.points == st.points and st.hybrid.connectors == tuple(st.connectors)
    red = st.hybrid.reduced()  # the transforms probed once, against apply_virtual_points' own reduction
    hull = st.vp_result.frf
    ro, so = red.outputs.locate([d.label for d in hull.outputs])
    ri, si = red.inputs.locate([d.label for d in hull.inputs])
    got = red.data[:, ro][:, :, ri] * so[None, :, None] * si[None, None, :]
    assert np.max(np.abs(got - hull.data)) <= 1e-12 * np.max(np.abs(hull.data))
