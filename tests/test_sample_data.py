"""The sample data: reproduced by its generator, and its truth is what docs/sample_data.md says.

Independent truths used: the stored files themselves (regenerating part of
them), Maxwell-Betti reciprocity, the FE layer's own direct solve
(``FEModel.frf``), a rigidified seat (consistency back to 1) and the
documented error table.
"""
import json
from pathlib import Path

import numpy as np
import pytest
from job_stub import sample_generator

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"
DOC = (ROOT / "docs" / "sample_data.md").read_text()


@pytest.fixture(scope="module")
def gen():
    return sample_generator()


@pytest.fixture(scope="module")
def ctx(gen):
    return gen.setup()


@pytest.fixture(scope="module")
def truth_json():
    return json.loads((SAMPLE / "assembly_truth.json").read_text())


def _modules():
    from samplegen import lab, truth
    return lab, truth


def _virtual_points(frf, hull_model):
    from hybridfbsm.interface import VirtualPoint
    seats = (("stern seat", 91), ("intermediate seat", 92), ("thrust seat", 93))
    return [VirtualPoint.from_nodes(name, c, hull_model.nodes[c], frf, [100 * k + j for j in (1, 2, 3)],
                                    [100 * k + j for j in range(11, 17)]) for k, (name, c) in enumerate(seats, 1)]


# ----------------------------------------------------------------------------- reproducible
def test_assembly_test_file_is_regenerated_exactly_by_the_generator(gen, ctx):
    """The stored assembly test equals a fresh run of the generator's assembly part (own random stream)."""
    from hybridfbsm import importers
    from hybridfbsm.frf import G0
    lab, tr = _modules()
    t = ctx["assembly"]
    A = tr.accelerance(t["model"], t["So"], t["Si"], gen.FREQ, lab.window_sigma())
    H1, coh = lab.h1_estimate(A, gen.FREQ, ctx["rngs"]["assembly_test_h1"], t["cal_out"], t["cal_in"])
    stored = importers.read(SAMPLE / "assembly_test.uff")
    expect = (H1 / G0).astype(np.complex64).astype(complex) * G0
    np.testing.assert_allclose(stored.data, expect, rtol=0, atol=1e-6 * np.abs(expect).max())
    np.testing.assert_allclose(stored.coherence, np.round(coh, 4), atol=1e-6)


def test_truth_json_records_the_drawn_instrument_errors(gen, ctx, truth_json):
    for test in ("hull", "assembly"):
        rec = json.loads(json.dumps(gen._test_record(ctx[test])))
        assert truth_json[f"{test}_test"] == rec


# ----------------------------------------------------------------------------- the truth model
def test_truth_solver_equals_the_fe_layers_direct_solve():
    """Without seats and sensors the truth is the hull with a loss factor: FEModel.frf must agree."""
    from hybridfbsm import hull
    from hybridfbsm.fe import Damping
    _, tr = _modules()
    eta = tr.LOSS["hull"]
    H = hull.build(SAMPLE / "hull_standin.toml")
    model = tr.build_truth(H, {}, [])
    outs, ins = ["46:+Y", "91:+Z", "3:+X"], ["91:+Y", "93:+X"]

    def row(lbl):
        node = int(lbl.split(":")[0])
        return model.point_row("hull", node, H.nodes[node], np.eye(3)["XYZ".index(lbl[-1])])

    f = np.array([3.0, 24.75, 77.5, 140.0, 240.0])
    got = tr.accelerance(model, np.array([row(o) for o in outs]), np.array([row(i) for i in ins]), f)
    ref = hull.build(SAMPLE / "hull_standin.toml", damping=Damping(kind="hysteretic", eta=eta)).frf(
        f, outs, ins, kind="accelerance", method="direct").data
    np.testing.assert_allclose(got, ref, rtol=1e-6, atol=1e-9 * np.abs(ref).max())


def test_clean_hull_truth_is_reciprocal(ctx):
    """Maxwell-Betti: reading at the impact points for forces at the sensors = the transpose."""
    lab, tr = _modules()
    t = ctx["hull"]
    f = np.array([11.0, 56.0, 131.25, 249.0])
    sensors, impacts = t["So"][[0, 4, 13, 26, 30]], t["Si"][[0, 7, 17]]
    for sigma in (0.0, lab.window_sigma()):
        fwd = tr.accelerance(t["model"], sensors, impacts, f, sigma)
        back = tr.accelerance(t["model"], impacts, sensors, f, sigma)
        np.testing.assert_allclose(fwd, np.transpose(back, (0, 2, 1)), rtol=1e-7, atol=1e-10 * np.abs(fwd).max())


def test_flexible_seat_makes_clean_consistency_below_one_and_a_rigid_seat_restores_it(gen):
    """Clean data, no instrument errors: the seat frame alone lowers the sensor consistency."""
    from hybridfbsm.interface import apply_virtual_points
    _, tr = _modules()
    f = np.linspace(120.0, 250.0, 14)
    flex = gen.setup(errors=gen.ZERO_ERRORS)
    stiff = gen.setup(errors=gen.ZERO_ERRORS, seat=dict(tr.SEAT, E_pa=tr.SEAT["E_pa"] * 1e4))
    out = {}
    for name, c in (("flexible", flex), ("rigid", stiff)):
        frf = gen.clean_frf(c, "hull", f)
        vp = apply_virtual_points(frf, _virtual_points(frf, c["hull_model"]))
        out[name] = np.array([vp.sensor[k].mean for k in sorted(vp.sensor)])
    assert np.all(out["flexible"] < 0.995) and np.all(out["flexible"] > 0.9)
    assert np.all(out["rigid"] > 0.99999)


def test_truth_has_modal_content_beyond_the_band(gen, ctx):
    """Summing only the in-band modes misses the residual of the modes above 250 Hz."""
    _, tr = _modules()
    t = ctx["hull"]
    lam, phi, zeta = tr.undamped_modes(t["model"])
    wn = np.sqrt(lam)
    assert (wn / (2 * np.pi) > 250.0).sum() > 100
    f = np.array([40.0, 90.0, 160.0])
    w = 2 * np.pi * f
    A = tr.accelerance(t["model"], t["So"], t["Si"], f)
    band = wn <= 2 * np.pi * 250.0
    po, pi = t["So"] @ phi[:, band], t["Si"] @ phi[:, band]
    g = -w[:, None] ** 2 / (lam[band][None] - w[:, None] ** 2 + 2j * zeta[band][None] * wn[band][None] * w[:, None])
    g[:, lam[band] == 0] = 1.0
    A_band = np.einsum("om,fm,im->foi", po, g, pi)
    rel = np.abs(A - A_band) / np.abs(A).max(axis=0, keepdims=True)
    assert rel.max() > 0.02                 # the truncation is visible, so a test can see it


def test_seat_frame_local_modes_are_above_the_band(ctx):
    _, tr = _modules()
    m = ctx["hull"]["model"]
    lam, phi, _ = tr.undamped_modes(m)
    seat = np.array([k[1] >= 100 and k[1] < 400 for k in m.keys])
    Mphi = m.M @ phi
    share = np.sum(phi[seat] * Mphi[seat], axis=0)           # kinetic-energy share in the seat frames
    f = np.sqrt(lam) / (2 * np.pi)
    assert f[share > 0.5].min() > 250.0


# ----------------------------------------------------------------------------- the hidden truth
def test_truth_json_holds_every_documented_error_source(truth_json):
    _, tr = _modules()
    j = truth_json
    assert j["seed"] == 2018_1153 and len(j["random_streams"]) == 4  # the modal fit draws nothing now
    for b, dirs in tr.BEARINGS.items():
        for d, spec in dirs.items():
            assert j["bearing_factors"][b][d] == spec["factor"] != 1.0
            assert 0.01 <= j["bearing_loss_factors"][b][d] <= 0.05
    assert j["seat_structure"]["bar_diameter_m"] > 0 and len(j["seat_structure"]["bars"]) == 3
    h, a = j["hull_test"], j["assembly_test"]
    assert h["n_sensors"] == 9 + 20 and a["n_sensors"] == 8 + 20
    for rec in (h, a):
        masses = np.array([s["mass_g"] for s in rec["sensors"]])
        assert masses.min() >= 15.0 and masses.max() <= 40.0
        pos = np.array([s["position_error_mm"] for s in rec["sensors"]])
        assert np.abs(pos).max() <= 6.0 and np.abs(pos).max() > 1.0
        ang = np.array([s["orientation_error_deg"] for s in rec["sensors"]])
        assert ang.min() >= 1.0 and ang.max() <= 4.0
        cal = np.array(list(rec["calibration"].values()))
        assert np.abs(cal - 1).max() <= 0.02 and np.abs(cal - 1).max() > 0.005
        tilt = np.array([i["tilt_deg"] for i in rec["impacts"]])
        assert tilt.min() >= 1.0 and tilt.max() <= 5.0
        assert abs(rec["hammer_calibration"] - 1) <= 0.02
    # the same hull point carries a different accelerometer in the two tests
    mh = {s["node"]: s["mass_g"] for s in h["sensors"] if s["node"] > 1000}
    ma = {s["node"]: s["mass_g"] for s in a["sensors"] if s["node"] > 1000 and s["group"] == "hull"}
    assert mh.keys() == ma.keys() and all(mh[n] != ma[n] for n in mh)
    assert j["h1"]["n_averages"] >= 3 and j["window_sigma_per_s"] > 0
    assert j["damping"]["loss_factors"] == tr.LOSS


def test_docs_table_names_every_error_source_and_setting():
    lab, tr = _modules()
    for key in list(lab.ERRORS) + list(lab.H1) + list(tr.LOSS) + ["bar_diameter_m", "point_mass_kg"]:
        assert f"`{key}`" in DOC, f"docs/sample_data.md does not document {key}"
    for dirs in tr.BEARINGS.values():
        for spec in dirs.values():
            assert f"{spec['factor']:.2f}" in DOC and f"{100 * spec['loss']:g} %" in DOC


def test_modal_identification_finds_every_mode_the_monolithic_truth_excites(gen, ctx):
    """Independent truth: the monolithic FE model of the sample assembly and its modes (samplegen).

    The assembly test's channels are read from the truth without noise. A mode counts as one the test
    excites when its own resonant response ``||S_o phi|| ||S_i phi|| / (2 zeta)`` is at least the
    estimator's documented weak-mode share of the response at its frequency (docs/modal_id.md, step 6).
    Each has an identified mode within 0.2 %, or, inside a close pair, within the pair's span.
    """
    from samplegen import truth as tr

    from hybridfbsm.modal_id import SelectionRules, identify_modes

    freq = np.arange(2.0, 250.01, 0.25)
    frf = gen.clean_frf(ctx, "assembly", freq)                      # accelerance, SI, the test's channels
    est = identify_modes(frf, band=(2.0, 250.0))
    t = ctx["assembly"]
    lam, phi, zeta = tr.undamped_modes(t["model"])
    f = np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi)
    band = np.flatnonzero((f >= 2.0) & (f <= 250.0))
    lines = np.abs(freq[:, None] - f[band][None, :]).argmin(axis=0)
    own = np.linalg.norm(t["So"] @ phi[:, band], axis=0) * np.linalg.norm(t["Si"] @ phi[:, band], axis=0)
    share = own / (2 * zeta[band]) / np.linalg.norm(frf.data[lines], axis=(1, 2))
    excited = band[share >= SelectionRules().min_contribution]
    assert len(excited) >= 11, np.round(f[excited], 2)
    for m in excited:
        others = np.delete(f[band], np.flatnonzero(band == m))
        pair = np.abs(others - f[m]).min() / f[m]
        tol = max(2e-3, 1.05 * pair) if pair < 5e-3 else 2e-3
        err = np.abs(est.frequency_hz - f[m]).min() / f[m]
        assert err <= tol, (round(float(f[m]), 3), round(float(err), 5), np.round(est.frequency_hz, 2))
