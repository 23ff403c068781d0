"""The study's propeller-shaft configuration and model.

Truths: the printed values of the study's Tables 1 and 3 (typed in here
from the paper), rigid-body mass/inertia sums of those values, spring
assembly by hand, and FRF physics (peaks at natural frequencies,
axisymmetric decoupling).
"""
import io
import json
import math
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np
import pytest

from hybridfbsm import shaftline
from hybridfbsm.errors import ConfigError, DofMismatchError
from hybridfbsm.fe.lumped import skew

CONFIG = Path(__file__).resolve().parents[1] / "sample_data" / "propeller_shaft.toml"

TABLE1 = {  # Chen, Chen & Hua (2018), Table 1, as printed
    "rho_s": 7800, "rho_p": 7590, "nu": 0.3, "E_s": 2.06e11, "E_p": 1.86e11, "L": 4.09, "D": 0.07,
    "L1": 0.33, "L2": 2.10, "L3": 1.01, "m0": 85, "m1": 5.51, "J1": (0.067, 0.033, 0.033), "m2": 11.2,
    "J2": (0.183, 0.092, 0.092), "m3": 34, "J3": (0.25, 0.12, 0.12), "k1": (3.0e5, 3.2e5, 3.2e5),
    "k2": (3.3e6, 5.5e6, 3.3e6), "ks": (1.1e7, 1.1e7), "ki": (8.2e6, 8.2e6), "kt": (1.2e8, 2.5e7, 2.5e7),
}
TABLE3 = {"Z": 5, "r_hub": 0.07, "R": 0.279, "EAR": 0.72, "twist": 20, "spacing": 0.221, "mass": 37.8,
          "J": (0.257, 0.152, 0.143)}
TABLE4 = {"1st bending": 49.6, "2nd bending": 55.9, "3rd bending": 75.6, "1st longitudinal": 139.9,
          "1st blade": 217.9, "2nd blade": 426.1, "3rd blade": 608.4}


@pytest.fixture(scope="module")
def cfg():
    return shaftline.load_config(CONFIG)


@pytest.fixture(scope="module")
def model(cfg):
    return shaftline.build(cfg)


@pytest.fixture(scope="module")
def rows():
    return shaftline.modes_rows(CONFIG)


def test_config_holds_every_table_value_as_printed(cfg):
    sh, p, lay = cfg["shaft"], cfg["propeller"], cfg["layout"]
    assert (sh["density"], sh["youngs_modulus"], sh["poisson_ratio"], sh["length"], sh["diameter"]) == \
        (TABLE1["rho_s"], TABLE1["E_s"], TABLE1["nu"], TABLE1["L"], TABLE1["D"])
    assert (p["density"], p["youngs_modulus"], p["poisson_ratio"]) == (TABLE1["rho_p"], TABLE1["E_p"], TABLE1["nu"])
    assert (lay["propeller_to_stern"], lay["stern_to_intermediate"], lay["intermediate_to_thrust"]) == \
        (TABLE1["L1"], TABLE1["L2"], TABLE1["L3"])
    lumped = {x["name"]: x for x in cfg["lumped"]}
    for name, m, J in (("rigid_coupling", "m1", "J1"), ("thrust_plate", "m2", "J2"), ("driven_coupling", "m3", "J3")):
        assert lumped[name]["mass"] == TABLE1[m] and tuple(lumped[name]["inertia"]) == TABLE1[J]
    mo = cfg["motor"]
    assert mo["mass"] == TABLE1["m0"]
    assert tuple(mo["coupling_stiffness"][d] for d in "xyz") == TABLE1["k1"]
    assert tuple(mo["mount_stiffness"][d] for d in "xyz") == TABLE1["k2"]
    b = {x["name"]: x["stiffness"] for x in cfg["bearing"]}
    assert (b["stern_bearing"]["y"], b["stern_bearing"]["z"]) == TABLE1["ks"]
    assert (b["intermediate_bearing"]["y"], b["intermediate_bearing"]["z"]) == TABLE1["ki"]
    assert tuple(b["thrust_bearing"][d] for d in "xyz") == TABLE1["kt"]
    assert (p["n_blades"], p["hub_radius"], p["tip_radius"], p["expanded_area_ratio"], p["pre_twist_deg"],
            p["pitch"], p["mass"], tuple(p["inertia"])) == \
        (TABLE3["Z"], TABLE3["r_hub"], TABLE3["R"], TABLE3["EAR"], TABLE3["twist"], TABLE3["spacing"],
         TABLE3["mass"], TABLE3["J"])
    t4 = {r["mode"]: r["harmonic_hz"] for r in cfg["reference"]["table4"]}
    assert t4 == TABLE4


def test_default_layout_and_mesh(model):
    x = {name: model.nodes[n][0] for name, n in model.named_nodes.items()}
    expect = {"propeller": 0.0, "stern_bearing": 0.33, "intermediate_bearing": 2.43, "rigid_coupling": 2.935,
              "thrust_bearing": 3.44, "driven_coupling": 4.09}
    for k, v in expect.items():
        assert math.isclose(x[k], v, abs_tol=1e-12), k
    assert len(model.shaft_nodes) == 18      # 17 elements, as in the study
    assert model.named_nodes["motor"] not in model.shaft_nodes
    assert all(d.group == "shaft" for d in model.dofs)


def _analytic_rigid_mass(ref_x=0.0):
    L, D, rho = TABLE1["L"], TABLE1["D"], TABLE1["rho_s"]
    A, I_sec = np.pi * D**2 / 4, np.pi * D**4 / 64
    jd_prop = (TABLE3["J"][1] + TABLE3["J"][2]) / 2      # the config's "mean" choice
    bodies = [(rho * A * L, L / 2, np.diag([rho * 2 * I_sec * L, rho * I_sec * L + rho * A * L**3 / 12,
                                            rho * I_sec * L + rho * A * L**3 / 12])),
              (TABLE1["m1"], 2.935, np.diag(TABLE1["J1"])), (TABLE1["m2"], 3.44, np.diag(TABLE1["J2"])),
              (TABLE1["m3"], 4.09, np.diag(TABLE1["J3"])), (TABLE1["m0"], 4.09, np.zeros((3, 3))),
              (TABLE3["mass"], 0.0, np.diag([TABLE3["J"][0], jd_prop, jd_prop]))]
    out = np.zeros((6, 6))
    for m, x, J in bodies:
        r = np.array([x - ref_x, 0, 0])
        out[:3, :3] += m * np.eye(3)
        out[:3, 3:] += -m * skew(r)
        out[3:, :3] += m * skew(r)
        out[3:, 3:] += J + m * (r @ r * np.eye(3) - np.outer(r, r))
    return out


@pytest.mark.parametrize("propeller", ["harmonic", "rigid"])
def test_mass_bookkeeping_nothing_counted_twice(cfg, propeller):
    c = dict(cfg, propeller=dict(cfg["propeller"], model=propeller))
    m = shaftline.build(c)
    R = m.rigid_body_modes((1.0, 0, 0))
    Mr = R.T @ (m.M @ R)
    assert np.allclose(Mr, _analytic_rigid_mass(1.0), rtol=1e-9, atol=1e-9)
    if propeller == "harmonic":
        split = m.propeller
        assert math.isclose(split["hub"]["mass"] + split["blades"]["mass"], TABLE3["mass"])
        assert math.isclose(split["hub"]["Jx"] + split["blades"]["Jx"], TABLE3["J"][0])
        assert 0 < split["blades"]["mass"] < TABLE3["mass"]


def test_matrices_symmetric_and_only_torsion_free(model):
    M, K = model.dense()
    assert np.allclose(M, M.T, atol=0) and np.allclose(K, K.T, atol=0)
    e = model.eigen()
    assert e.n_rigid == 1          # k1 and k2 are translational: the shaft line is free in torsion
    rows = shaftline.mode_table(model, n=1)
    assert rows[0]["label"] == "torsion" and rows[0]["rigid"]


def _diag(spec):
    """Per-direction stiffness of a bearing spec (N/m), in its direction order."""
    return [float(spec.stiffness[a, a].real) for a in spec.axes]


def test_connectors_and_free_model(cfg, model):
    con = {c.name: c for c in shaftline.connectors(cfg)}
    assert set(con) == {"stern_bearing", "intermediate_bearing", "thrust_bearing"}
    assert con["stern_bearing"].directions == ("Y", "Z") and _diag(con["stern_bearing"]) == list(TABLE1["ks"])
    assert con["thrust_bearing"].directions == ("X", "Y", "Z")
    assert _diag(con["thrust_bearing"]) == list(TABLE1["kt"])
    node = model.named_nodes["intermediate_bearing"]
    assert con["intermediate_bearing"].node_id == node
    assert [d.full_label for d in con["intermediate_bearing"].node[:3]] == [f"shaft/{node}:+{a}" for a in "XYZ"]
    assert all(not np.any(c.offset) for c in con.values())
    free = shaftline.build(cfg, bearings="free")
    assert free.dofs == model.dofs
    dK = (model.K - free.K).toarray()
    ref = np.zeros_like(dK)
    for c in con.values():
        idx, _ = model.dofs.locate(c.dofs_at(c.node_id, model.group))
        ref[idx, idx] += _diag(c)
    assert np.allclose(dK, ref, rtol=1e-12, atol=1e-3)
    assert free.eigen().n_rigid == 3   # torsion, and pitch/yaw about the translational k1 joint


def test_bearing_position_and_matrix_reach_the_spec():
    """A spring point off its node and a full 6x6 come out of connectors() as given (nothing dropped)."""
    cfg = shaftline.small_shaft_example(offset=0.07, cross=2e6)
    stern = shaftline.connectors(cfg)[0]
    assert np.allclose(stern.offset, [0, 0.07, 0]) and np.allclose(stern.position, [0.5, 0.07, 0])
    assert stern.stiffness[1, 2] == stern.stiffness[2, 1] == 2e6 and stern.damping[1, 1] == 200.0
    assert stern.transform().shape == (2, 6)
    # the grounded build uses the same spring: K_grounded - K_free = T^T K T at the node
    g, f = shaftline.build(cfg, "grounded"), shaftline.build(cfg, "free")
    idx, _ = g.dofs.locate(list(stern.node))
    T = np.eye(6)[stern.axes]
    want = stern.transform().T @ (T @ stern.stiffness.real @ T.T) @ stern.transform()
    assert np.allclose((g.K - f.K).toarray()[np.ix_(idx, idx)], want, rtol=1e-12, atol=1e-6)


def test_motor_mount_as_connector(cfg):
    c = dict(cfg, motor=dict(cfg["motor"], mount="connector"))
    con = shaftline.connectors(c)
    mount = [x for x in con if x.name == "motor_mount"][0]
    assert _diag(mount) == list(TABLE1["k2"])
    free = shaftline.build(c, "free")
    assert free.eigen().n_rigid == 6


def test_first_blade_mode_within_six_percent_and_table4_rows(rows):
    by = {r["table4_mode"]: r for r in rows if "table4_mode" in r}
    assert set(by) == set(TABLE4)
    b1 = by["1st blade"]
    assert b1["label"] == "blade" and b1["harmonic_order"] == 0
    assert abs(b1["frequency_hz"] / 217.9 - 1) < 0.06
    for r in rows:
        assert {"index", "frequency_hz", "label", "energy"} <= set(r)
        assert r["label"] in ("bending", "longitudinal", "torsion", "blade")
        if "table4_hz" in r:
            assert math.isclose(r["diff_percent"], 100 * (r["frequency_hz"] - r["table4_hz"]) / r["table4_hz"])
    assert by["1st longitudinal"]["label"] == "longitudinal" and by["1st longitudinal"]["body"] == "shaft"
    # the honest gap: bending near half of Table 4, first longitudinal about 20 % low
    assert -60 < by["1st bending"]["diff_percent"] < -35
    assert -25 < by["1st longitudinal"]["diff_percent"] < -15
    freqs = [r["frequency_hz"] for r in rows if not r.get("beyond_fmax")]
    assert max(freqs) <= 650.0


def test_energy_fractions_sum_to_one(model):
    e = model.eigen(fmax=700.0)
    fr = model.energy_fractions(e.shapes[:, 1:])
    tot = sum(fr.values())
    assert np.allclose(tot, 1.0)


def _peaks(f, h):
    a = np.abs(h)
    k = np.flatnonzero((a[1:-1] > a[:-2]) & (a[1:-1] > a[2:])) + 1
    return f[k], a[k]


def test_frf_peaks_sit_at_natural_frequencies_and_axial_lateral_uncoupled(model):
    freq = np.arange(2.0, 700.0, 0.05)
    frf = model.frf(freq, ["propeller:+X", "propeller:+Y", "thrust_bearing:+X"], ["propeller:+X", "propeller:+Y"],
                    method="modal")
    fn = model.eigen(fmax=720.0).freq_hz
    for out, inp in ((0, 0), (1, 1), (2, 0)):
        fp, ap = _peaks(freq, frf.data[:, out, inp])
        strong = fp[ap > 1e-3 * ap.max()]
        assert len(strong) >= 3
        for f0 in strong:   # within the grid step plus the half-power half-bandwidth (zeta f, zeta = 1 %)
            assert np.min(np.abs(fn - f0)) <= 0.05 + 0.01 * f0, f0
    ax_lat = np.abs(frf.data[:, 0, 1]).max() + np.abs(frf.data[:, 1, 0]).max()
    assert ax_lat < 1e-12 * np.abs(frf.data[:, 0, 0]).max()


def test_blade_modes_in_shaft_frfs(model, rows):
    """Order-0 blade modes show in the longitudinal FRF; order-1 ones couple through the hub tilt."""
    b0 = [r for r in rows if r["label"] == "blade" and r["harmonic_order"] == 0][0]
    b1 = [r for r in rows if r["label"] == "blade" and r["harmonic_order"] == 1]
    assert len(b1) >= 2
    e = model.eigen(fmax=700.0)
    hub = model.named_nodes["propeller"]
    # participation factors phi^T M r for rigid motions about the hub: x, y, z, rx, ry, rz
    gam = e.shapes.T @ (model.M @ model.rigid_body_modes(model.nodes[hub]))
    k0 = b0["index"] - 1
    blade_mass = model.propeller["blades"]["mass"]
    # order 0: axial participation (effective mass > 1 % of the blades), none lateral or in tilt
    assert gam[k0, 0] ** 2 > 0.01 * blade_mass
    assert np.abs(gam[k0, [1, 2, 4, 5]]).max() < 1e-9 * abs(gam[k0, 0])
    # peak in the longitudinal FRF at the order-0 blade mode
    f0 = b0["frequency_hz"]
    freq = np.linspace(f0 - 5, f0 + 5, 401)
    h = model.frf(freq, ["propeller:+X"], ["propeller:+X"]).data[:, 0, 0]
    fp, _ = _peaks(freq, h)
    assert len(fp) == 1 and abs(fp[0] - f0) < 0.01 * f0     # within the half-power half-bandwidth
    # order 1: lateral/tilt participation (they couple through the hub tilt), none axial
    for r in b1:
        k = r["index"] - 1
        lat = np.abs(gam[k, [1, 2, 4, 5]]).max()
        assert lat**2 > 1e-4 * blade_mass
        assert abs(gam[k, 0]) < 1e-9 * lat


def test_direct_and_modal_frf_agree_on_the_shaft(model):
    freq = np.linspace(1.0, 400.0, 60)
    outs = ["propeller:+X", "stern_bearing:+Y", "thrust_bearing:+Z", "motor:+Y"]
    ins = ["propeller:+Y", "thrust_bearing:+X"]
    d = model.frf(freq, outs, ins, method="direct")
    m = model.frf(freq, outs, ins, method="modal")
    assert np.abs(d.data - m.data).max() < 1e-8 * np.abs(d.data).max()


def test_model_frf_and_request_defaults(cfg):
    req = shaftline.frf_request(cfg)
    assert req["freq"][0] == 1.0 and math.isclose(req["freq"][-1], 1000.0)
    frf = shaftline.model_frf(CONFIG, ["stern_bearing:+Y", "1:+X"], ["propeller:+Y"], np.array([10.0, 20.0]),
                              kind="accelerance")
    assert frf.kind == "accelerance" and frf.data.shape == (2, 2, 1)
    assert frf.outputs[0].node == shaftline.build(cfg).named_nodes["stern_bearing"]
    with pytest.raises(DofMismatchError):
        shaftline.model_frf(CONFIG, ["nowhere:+Y"], ["1:+X"], np.array([10.0]))


def test_rigid_propeller_option(cfg):
    c = dict(cfg, propeller=dict(cfg["propeller"], model="rigid"))
    m = shaftline.build(c)
    rows = shaftline.attach_table4(shaftline.mode_table(m, fmax=300.0), c)
    assert not any(r["label"] == "blade" for r in rows)
    assert m.n_dof < shaftline.build(cfg).n_dof


def test_stepped_and_offset_items(cfg):
    seg = [{"from": 0.0, "to": 0.33, "diameter": 0.09}]
    c = dict(cfg, shaft=dict(cfg["shaft"], segment=seg),
             bearing=[dict(cfg["bearing"][0], position=[0.33, -0.05, 0.0])] + cfg["bearing"][1:],
             propeller=dict(cfg["propeller"], model="rigid", offset=[-0.1, 0.0, 0.0]))
    m = shaftline.build(c)
    M, K = m.dense()
    assert np.allclose(K, K.T) and np.allclose(M, M.T)
    L, rho = TABLE1["L"], TABLE1["rho_s"]
    mass = rho * np.pi / 4 * (0.09**2 * 0.33 + 0.07**2 * (L - 0.33))
    R = m.rigid_body_modes()
    total = (R.T @ (m.M @ R))[0, 0]
    assert math.isclose(total, mass + 5.51 + 11.2 + 34 + 85 + 37.8, rel_tol=1e-10)
    assert m.named_nodes["propeller"] not in m.dofs.coords   # the hub is a rigidly linked slave node


def _write(tmp_path, text):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    return p


def test_config_errors_name_file_and_key(tmp_path, cfg):
    base = CONFIG.read_text()
    with pytest.raises(ConfigError, match=r"bad\.toml.*shaft\.length"):
        shaftline.load_config(_write(tmp_path, base.replace("length = 4.09", "")))
    with pytest.raises(ConfigError, match=r"bad\.toml.*unknown key 'shaft\.lenght'"):
        shaftline.load_config(_write(tmp_path, base.replace("length = 4.09", "lenght = 4.09")))
    with pytest.raises(ConfigError, match=r"shaft\.diameter"):
        shaftline.load_config(_write(tmp_path, base.replace("diameter = 0.07 ", 'diameter = "7 cm" ')))
    with pytest.raises(ConfigError, match=r"propeller\.model"):
        shaftline.load_config(_write(tmp_path, base.replace('model = "harmonic"', 'model = "elastic"')))
    with pytest.raises(ConfigError, match=r"not found"):
        shaftline.load_config(tmp_path / "missing.toml")
    with pytest.raises(ConfigError, match=r"not valid TOML"):
        shaftline.load_config(_write(tmp_path, "[shaft\nlength = 1"))
    with pytest.raises(ConfigError, match=r"layout\.rigid_coupling"):
        shaftline.load_config(_write(tmp_path, base.replace("rigid_coupling = 2.935", "rigid_coupling = 5.0")))
    with pytest.raises(ConfigError, match=r"propeller\.mass.*exceed"):
        shaftline.build(dict(cfg, propeller=dict(cfg["propeller"], mass=2.0)))
    with pytest.raises(ConfigError, match=r"bearing\.stern_bearing\.stiffness\.w"):
        shaftline.build(dict(cfg, bearing=[dict(cfg["bearing"][0], stiffness={"w": 1.0})]))


def test_cli_modes_json():
    from hybridfbsm import cli

    buf = io.StringIO()
    with redirect_stdout(buf):
        code = cli.main(["modes", str(CONFIG), "--json", "--fmax", "120"])
    assert code == 0
    out = json.loads(buf.getvalue())
    assert all({"index", "frequency_hz", "label"} <= set(r) for r in out)
    assert any(r.get("table4_hz") == 49.6 for r in out)
