"""The hull stand-in (hybridfbsm.hull) against the study's table 5 and basic physics."""
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from job_stub import sample_generator

from hybridfbsm import hull
from hybridfbsm.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "sample_data" / "hull_standin.toml"
TABLE5 = ROOT / "tests" / "data" / "reference" / "table5_hull_modes.csv"
# table 5 of Chen, Chen & Hua (2018), the four modes the stand-in is tuned to (Hz)
TABLE5_TARGETS = {"a": 24.8, "b": 56.4, "c": 78.2, "e": 105.1}


@pytest.fixture(scope="module")
def model():
    return hull.build(CONFIG)


def test_table5_values_are_the_published_ones():
    assert TABLE5.exists(), f"reference table missing: {TABLE5} (tests/data/reference/)"
    t = pd.read_csv(TABLE5).set_index("tag")["frequency_hz"]
    for tag, f in TABLE5_TARGETS.items():
        assert t[tag] == pytest.approx(f)


@pytest.mark.parametrize("tag,name", [("a", "1st bending"), ("b", "2nd bending"), ("c", "1st torsion"),
                                      ("e", "1st longitudinal")])
def test_modes_within_10_percent_of_table5(model, tag, name):
    f = hull.table5_pairs(model)[tag]
    target = TABLE5_TARGETS[tag]
    assert abs(f - target) / target < 0.10, f"{name}: model {f:.2f} Hz vs table 5 {target} Hz"


def test_mode_families_in_order(model):
    fams = [m["family"] for m in hull.classify_modes(model, n=8)]
    # two planes of 1st bending, two of 2nd, then torsion, 3rd bending pair, longitudinal
    assert fams[:5] == ["bending"] * 4 + ["torsion"]
    assert "axial" in fams


def test_six_rigid_body_modes_free_free(model):
    e = model.eigen()
    assert e.n_rigid == 6
    assert e.freq_hz[6] > 20.0
    R = model.rigid_body_modes()
    # the rigid-body fields carry no strain energy
    assert np.abs(model.K @ R).max() < 1e-9 * abs(model.K).max()


def test_total_mass_is_sum_of_parts(model):
    budget = hull.mass_budget(CONFIG)
    R = model.rigid_body_modes()
    Mrb = R.T @ (model.M @ R)
    for a in range(3):
        assert Mrb[a, a] == pytest.approx(budget["total"], rel=1e-9)
    parts = sum(v for k, v in budget.items() if k != "total")
    assert budget["total"] == pytest.approx(parts)
    # and the parts are what the configuration says
    cfg = hull.load_config(CONFIG)
    assert budget["bearing_house"] == pytest.approx(sum(s["mass"] for s in cfg["seat"]))
    assert budget["mass"] == pytest.approx(sum(m["mass"] for m in cfg["mass"]))
    L = sum(s["length"] for s in cfg["segment"])
    assert budget["equipment"] == pytest.approx(cfg["equipment"]["mass_per_length"] * L)
    assert 8000 < budget["total"] < 14000


def test_longitudinal_force_at_thrust_seat_drives_lateral_response(model):
    f = np.arange(10.0, 200.0, 0.5)
    H = model.frf(f, outputs=["93:+Z", "93:+Y", "bow_end:+X", "bow_end:+Y"], inputs=["93:+Z"], kind="accelerance")
    a = np.abs(H.data[:, :, 0]).max(axis=0)
    assert a[0] > 0
    for k in range(1, 4):
        assert 1e-3 * a[0] < a[k] < a[0]   # weaker, but clearly present


def test_named_nodes_and_geometry(model):
    nn = model.named_nodes
    assert nn["stern_seat"] == 91 and nn["intermediate_seat"] == 92 and nn["thrust_seat"] == 93
    assert nn["stern_end"] == 1
    zs = hull.node_positions(model.config)
    assert zs[0] == 0.0 and zs[-1] == pytest.approx(18.58)
    assert nn["bow_end"] == len(zs)
    for node, z in ((91, 0.83), (92, 2.93), (93, 3.94)):
        np.testing.assert_allclose(model.nodes[node], [0.0, -0.25, z])
        np.testing.assert_allclose(hull.shaft_to_hull([z - 0.5, 0, 0], model.config), [0.0, -0.25, z])
    # shaft y -> hull x, shaft z -> hull y
    np.testing.assert_allclose(hull.R_SHAFT_TO_HULL @ [0, 1, 0], [1, 0, 0])
    np.testing.assert_allclose(hull.R_SHAFT_TO_HULL @ [0, 0, 1], [0, 1, 0])
    assert model.dof("thrust_seat:+Z").node == 93


def test_seat_moves_rigidly_with_hull_beam(model):
    """The seat link is stiff: a seat force gives the rigid-offset motion of the beam node."""
    from hybridfbsm.fe.lumped import offset_transform
    f = np.array([30.0, 120.0])
    bn = model.named_nodes["thrust_beam"]
    seat = [f"93:+{a}" for a in ("X", "Y", "Z", "RX", "RY", "RZ")]
    beam = [f"{bn}:+{a}" for a in ("X", "Y", "Z", "RX", "RY", "RZ")]
    H = model.frf(f, outputs=seat + beam, inputs=["93:+Z"])
    T = offset_transform(model.nodes[93] - model.nodes[bn])
    for k in range(2):
        seat_u, beam_u = H.data[k, :6, 0], H.data[k, 6:, 0]
        np.testing.assert_allclose(seat_u, T @ beam_u, rtol=0, atol=1e-3 * np.abs(seat_u).max())


def test_mesh_too_fine_for_seat_ids_is_refused():
    cfg = hull.load_config(CONFIG)
    cfg["mesh"]["element_length"] = 0.1
    with pytest.raises(ConfigError, match="collide"):
        hull.build(cfg)


# ----------------------------------------------------------------------------- the sample-data generator
def _generator():
    return sample_generator()


def test_monolithic_test_model_equals_elastic_coupling_of_the_substructures(model):
    """The 'assembly test' truth: hull + free shaft + bearings, checked against
    Y_c = Y - Y B^T (I + Z B Y B^T)^-1 Z B Y of the two substructures' FRFs."""
    from hybridfbsm import shaftline
    from hybridfbsm.dofs import Dof
    g = _generator()
    shaft = shaftline.build(g.SHAFT_TOML, bearings="free")
    mono, info = g.monolithic(model, shaft)
    f = np.array([13.0, 66.25, 140.0])
    axes = ("X", "Y", "Z", "RX", "RY", "RZ")
    hd = [f"{n}:+{a}" for n in (91, 92, 93) for a in axes] + ["46:+Y"]
    cons = shaftline.connectors(g.SHAFT_TOML)
    sd = [f"{c.node_id}:+{a}" for c in cons for a in axes] + ["1:+X", "1:+Y"]
    YA, YB = model.frf(f, hd, hd).data, shaft.frf(f, sd, sd).data
    nA, nB = len(hd), len(sd)
    R6 = np.kron(np.eye(2), hull.R_SHAFT_TO_HULL)
    rows, z = [], []
    for c in cons:
        seat = g.SEAT_OF_BEARING[c.name]
        for d, a in zip(c.directions, c.axes, strict=True):
            k = c.stiffness[a, a].real
            b = np.zeros(nA + nB)
            b[nA + sd.index(f"{c.node_id}:+{d}")] = 1.0
            for h in range(6):
                b[hd.index(f"{seat}:+{axes[h]}")] -= R6[h, a]
            rows.append(b)
            z.append(k * g.BEARING_FACTORS[c.name])
    B, Z = np.array(rows), np.diag(z)
    oi, _ = mono.dofs.locate([Dof.parse("46:+Y", "hull"), Dof.parse("1:+X", "shaft"), Dof.parse("1:+Y", "shaft")])
    ii, _ = mono.dofs.locate([Dof.parse("1:+X", "shaft"), Dof.parse("1:+Y", "shaft")])
    M, K, C = mono.M.toarray(), mono.K.toarray(), mono.C.toarray()
    sel_o = [hd.index("46:+Y"), nA + sd.index("1:+X"), nA + sd.index("1:+Y")]
    sel_i = [nA + sd.index("1:+X"), nA + sd.index("1:+Y")]
    for k, fk in enumerate(f):
        Y = np.zeros((nA + nB, nA + nB), complex)
        Y[:nA, :nA], Y[nA:, nA:] = YA[k], YB[k]
        Yc = Y - Y @ B.T @ np.linalg.solve(np.eye(len(z)) + Z @ B @ Y @ B.T, Z @ B @ Y)
        w = 2 * np.pi * fk
        X = np.linalg.solve(K - w * w * M + 1j * w * C, np.eye(mono.n_dof)[:, ii])[oi]
        np.testing.assert_allclose(Yc[np.ix_(sel_o, sel_i)], X, rtol=0, atol=1e-8 * np.abs(X).max())
    used = {c["bearing"]: [s["used"] / s["nominal"] for s in c["stiffness"]] for c in info}
    assert used["stern_bearing"] == pytest.approx([1.08, 1.08])
    assert used["thrust_bearing"] == pytest.approx([1.05] * 3)


def test_sample_files_read_back():
    from hybridfbsm import importers

    d = ROOT / "sample_data"
    assert (d / "hull_measured.uff").exists(), "sample data missing: run python sample_data/make_sample_data.py"
    s = importers.summary(d / "hull_measured.uff")
    assert s["n_freq"] == 1001 and s["f_max_hz"] == 250.0 and s["kind"] == "accelerance"
    assert len(s["inputs"]) == 18 and len(s["outputs"]) >= 27 + 20
    uff = importers.read(d / "hull_measured.uff")
    h5 = importers.read(d / "hull_measured.h5")
    assert h5.coherence is not None
    same = h5.sel(outputs=uff.outputs, inputs=uff.inputs)
    assert np.abs(same.data - uff.data).max() <= 1e-6 * np.abs(uff.data).max()


# ----------------------------------------------------------------------------- configuration errors
@pytest.mark.parametrize("edit, key", [
    (lambda c: c["segment"][1].pop("thickness"), r"segment\[1\]\.thickness"),
    (lambda c: c["segment"][0].update(d_start=-1.0), r"segment\[0\]\.d_start"),
    (lambda c: c["material"].update(E="steel"), r"material\.E"),
    (lambda c: c["stiffeners"].pop("longitudinal_spacing"), r"stiffeners\.longitudinal_spacing"),
    (lambda c: (c["seat"][0].pop("node"), c["seat"][0].update(name="aft")), r"seat\[0\]\.node"),
    (lambda c: c["damping"].update(kind="viscous") if "damping" in c else c.update(damping={"kind": "viscous"}),
     r"damping\.kind"),
])
def test_config_errors_name_file_and_key(tmp_path, edit, key):
    cfg = hull.load_config(CONFIG)
    edit(cfg)
    with pytest.raises(ConfigError, match=r"hull_standin\.toml: key '" + key):
        hull.build(cfg)


def test_missing_or_malformed_file_is_named(tmp_path):
    with pytest.raises(ConfigError, match=r"nowhere\.toml.*not found"):
        hull.build(tmp_path / "nowhere.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[material\nE = 1")
    with pytest.raises(ConfigError, match=r"bad\.toml.*not valid TOML"):
        hull.build(bad)


def test_shell_mass_is_pi_d_t_per_length():
    """Thin-walled tube of mid-surface diameter D and plate t: A = pi D t exactly (no stiffeners)."""
    cfg = hull.load_config(CONFIG)
    cfg["stiffeners"]["longitudinal_area"] = 0.0
    rho = cfg["material"]["rho"]
    for s in hull.stations(cfg):
        sec, nonstructural = hull.section(s, cfg)
        assert sec.A * sec.rho == pytest.approx(rho * np.pi * s.diameter * s.thickness, rel=1e-12)
        assert nonstructural == 0.0
