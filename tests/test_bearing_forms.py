"""Every bearing form of the shaft configuration, through the coupling, against two independent truths.

1. A near-rigid hull (1e3 kg, 1e20 N/m per DOF) coupled through the bearings
   must equal ``shaftline.build(cfg, bearings="grounded")`` (the bearings as
   springs to ground inside the FE model) to 1e-8 relative per line.
2. A flexible hull (a beam, its nodes at the spring points) coupled to the
   free shaft must equal the monolithic system assembled by hand here:
   block-diagonal M, K plus each bearing ``[T_s, -I]^T (K + j w C) [T_s, -I]``
   (``T_s`` the rigid offset from the shaft node to the spring point),
   solved directly on every line.

Forms: spring-point offset, full 6x6 complex K and full C with tilt and cross
terms, an oil-film journal table against speed (non-symmetric 8 coefficients,
linear in speed), and an impedance table against frequency.
"""
import fe_helpers as fe
import numpy as np
import pytest

from hybridfbsm import shaftline
from hybridfbsm.coupling import Assembly, Connector, Substructure
from hybridfbsm.dofs import Dof
from hybridfbsm.errors import ConfigError, GridError
from hybridfbsm.fe import ModelBuilder, circular_section
from hybridfbsm.fe.lumped import offset_transform
from hybridfbsm.pipeline.stages.bearings import _bearing_connector, neglected_by_translations_only
from hybridfbsm.shaftline.bearing_table import read_table

FREQ = np.linspace(3.0, 300.0, 60)
OUTS = ["shaft/1:+Y", "shaft/1:+Z", "shaft/9:+X", "shaft/3:+RX", "shaft/5:+Y"]
INS = ["shaft/1:+Y", "shaft/9:+X", "shaft/1:+Z"]
HULL_NODES = (1001, 1002)

JOURNAL = """speed_rpm,k_yy,k_yz,k_zy,k_zz,c_yy,c_yz,c_zy,c_zz
# oil-film journal bearing: cross-coupled stiffness k_yz != k_zy (non-symmetric)
300,0.8e7,2.0e6,-3.0e6,1.0e7,4.0e3,3.0e2,3.0e2,5.0e3
600,1.1e7,3.5e6,-5.0e6,1.3e7,3.0e3,2.0e2,2.5e2,4.0e3
1200,1.6e7,6.0e6,-8.0e6,1.9e7,2.0e3,1.0e2,1.5e2,3.0e3
"""
IMPEDANCE = """freq_hz,k_yy,k_yz,k_zy,k_zz,c_yy,c_zz
1,1.0e7,1.0e6,-1.0e6,1.1e7,100,120
400,1.4e7,3.0e6,-2.0e6,1.5e7,300,320
"""


def tilt_config(**stern):
    """The small example with a full 6x6 (tilt, cross terms) at the stern, spring point off the node."""
    cfg = shaftline.small_shaft_example()
    K = np.diag([3e7, 1.1e7, 1.2e7, 2e5, 6e5, 5e5]).astype(complex)
    K[1, 2], K[2, 1] = 2e6, 2e6
    K[1, 5] = K[5, 1] = 3e5          # lateral-tilt cross term
    K[0, 4] = K[4, 0] = -1e5
    K = K * (1 + 0.02j)
    C = np.diag([300.0, 200, 220, 4, 5, 5])
    C[1, 2] = C[2, 1] = 30.0
    cfg["bearing"][0] = {"name": "stern_bearing", "position": [0.5, 0.06, -0.02],
                         "matrix": {"re": K.real.tolist(), "im": K.imag.tolist()}, "damping_matrix": C.tolist(),
                         **stern}
    return cfg


def journal_config(tmp_path, text=JOURNAL, offset=0.0):
    path = tmp_path / "journal.csv"
    path.write_text(text)
    cfg = shaftline.small_shaft_example()
    cfg["_source"] = str(tmp_path / "shaft.toml")
    cfg["bearing"][0] = {"name": "stern_bearing", "position": [0.5, offset, 0.0], "table": "journal.csv",
                         "stiffness": {"x": 2e7}}
    return cfg


def _free_shaft(cfg, cons, speed=None):
    free = shaftline.build(cfg, bearings="free", speed_rpm=speed)
    need = {d for c in cons for d in c.dofs_b} | {Dof.parse(x) for x in OUTS + INS}
    labels = sorted({(d.node, d.axis) for d in need})
    labels = [Dof(n, a, 1, "shaft").label for n, a in labels]
    return free, Substructure("shaft", free.frf(FREQ, labels, labels))


def _rigid_hull():
    dofs = [Dof(n, a, 1, "hull") for n in HULL_NODES for a in range(6)]
    return Substructure.from_matrices("hull", 1e3 * np.eye(12), 1e20 * np.eye(12), dofs)


def _couple_rigid(cfg, speed=None):
    specs = shaftline.connectors(cfg, speed_rpm=speed)
    cons = [Connector.from_bearing(s, s.dofs_at(n, "hull"), freq=FREQ) for s, n in zip(specs, HULL_NODES, strict=True)]
    _, shaft = _free_shaft(cfg, cons, speed)      # one speed for the bearings and the spinning shaft
    return Assembly([_rigid_hull(), shaft], cons).couple(OUTS, INS).data


def _grounded(cfg, speed=None):
    g = shaftline.build(cfg, bearings="grounded", speed_rpm=speed)
    return g.frf(FREQ, [x.split("/")[1] for x in OUTS], [x.split("/")[1] for x in INS], method="direct").data


@pytest.mark.parametrize("form", ["offset+full6x6+tilt", "journal@speed"])
def test_rigid_hull_equals_grounded_build(form, tmp_path):
    if form.startswith("offset"):
        cfg, speed = tilt_config(), None
        assert shaftline.connectors(cfg)[0].offset.any()
    else:
        cfg, speed = journal_config(tmp_path, offset=0.05), 900.0
    err = fe.rel_err_per_line(_couple_rigid(cfg, speed), _grounded(cfg, speed))
    assert err.max() < 1e-8, err.max()


# ---------------------------------------------------------------------------- flexible hull, monolithic truth
def _hull_beam(specs):
    """A clamped-clamped beam with a node at each spring point (nodes 1001, 1002) and its ends 1000, 1003."""
    b = ModelBuilder()
    sec = circular_section(0.2, 2.1e11, 7850.0, 0.3, d_in=0.16)
    pts = [np.asarray(s.position) for s in specs]
    b.add_node(1000, pts[0] - [0.4, 0, 0])
    b.add_node(1001, pts[0])
    b.add_node(1002, pts[1])
    b.add_node(1003, pts[1] + [0.4, 0, 0])
    for a, c in ((1000, 1001), (1001, 1002), (1002, 1003)):
        b.add_beam(a, c, sec, ref=(0.0, 0.0, 1.0))
    b.fix(1000)
    b.fix(1003)
    return b.build(group="hull")


def _monolithic(free, hull, specs, freq, outs, ins):
    """(K + j w C - w^2 M)^-1 of shaft + hull + bearings, assembled by hand, on each line."""
    ds, dh = list(free.dofs), list(hull.dofs)
    n_s = len(ds)
    idx = {(d.group, d.node, d.axis): i for i, d in enumerate(ds + dh)}
    n = len(idx)
    M = np.zeros((n, n))
    K0 = np.zeros((n, n), complex)
    M[:n_s, :n_s], M[n_s:, n_s:] = free.M.toarray(), hull.M.toarray()
    K0[:n_s, :n_s], K0[n_s:, n_s:] = free.K.toarray(), hull.K.toarray()
    out = np.empty((len(freq), len(outs), len(ins)), complex)
    ro = [idx[(d.group, d.node, d.axis)] for d in map(Dof.parse, outs)]
    ci = [idx[(d.group, d.node, d.axis)] for d in map(Dof.parse, ins)]
    for j, f in enumerate(freq):
        w = 2 * np.pi * f
        A = K0 - w ** 2 * M
        for s, hn in zip(specs, HULL_NODES, strict=True):
            Kb, Cb = s.matrices(np.array([f]) if s.frequency_dependent else None)
            Kb, Cb = (x if x.ndim == 2 else x[0] for x in (Kb, Cb))
            Z = Kb + 1j * w * Cb
            B = np.zeros((6, n))
            B[:, [idx[("shaft", s.node_id, a)] for a in range(6)]] = offset_transform(s.offset)
            hull_cols = [idx.get(("hull", hn, a)) for a in range(6)]
            for a, c in enumerate(hull_cols):
                if c is not None:
                    B[a, c] -= 1.0
            A = A + B.T @ Z @ B
        out[j] = np.linalg.solve(A, np.eye(n)[:, ci])[ro]
    return out


def _flexible_check(cfg, speed, freq):
    specs = shaftline.connectors(cfg, speed_rpm=speed)
    cons = [Connector.from_bearing(s, s.dofs_at(n, "hull"), freq=freq) for s, n in zip(specs, HULL_NODES, strict=True)]
    free = shaftline.build(cfg, bearings="free")
    hull = _hull_beam(specs)
    labels = sorted({(d.node, d.axis) for d in free.dofs})
    shaft = Substructure.from_matrices("shaft", free.M.toarray(), free.K.toarray(), free.dofs)
    hsub = Substructure.from_matrices("hull", hull.M.toarray(), hull.K.toarray(), hull.dofs)
    outs = OUTS + ["hull/1001:+Y", "hull/1002:+Z"]
    got = Assembly([hsub, shaft], cons).couple(outs, INS, freq=freq).data
    assert labels  # the free shaft has DOFs
    return fe.rel_err_per_line(got, _monolithic(free, hull, specs, freq, outs, INS))


def test_offset_full_6x6_tilt_equals_monolithic():
    err = _flexible_check(tilt_config(), None, FREQ)
    assert err.max() < 1e-8, err.max()


def test_journal_table_at_speed_equals_monolithic(tmp_path):
    err = _flexible_check(journal_config(tmp_path, offset=0.04), 700.0, FREQ)
    assert err.max() < 1e-8, err.max()


def test_frequency_table_equals_monolithic_per_line(tmp_path):
    cfg = journal_config(tmp_path)
    (tmp_path / "journal.csv").write_text(IMPEDANCE)
    err = _flexible_check(cfg, None, FREQ)
    assert err.max() < 1e-8, err.max()


# ---------------------------------------------------------------------------- the table itself
def test_journal_table_is_linear_in_speed_and_keeps_non_symmetric_terms(tmp_path):
    (tmp_path / "j.csv").write_text(JOURNAL)
    tbl = read_table(tmp_path / "j.csv", "stern")
    K, C = tbl.at_speed(900.0)       # midway between 600 and 1200 rpm
    assert K[1, 2] == pytest.approx(0.5 * (3.5e6 + 6.0e6)) and K[2, 1] == pytest.approx(-6.5e6)
    assert C[2, 2] == pytest.approx(3500.0)
    K, _ = tbl.at_speed(300.0)
    assert K[1, 1] == 0.8e7 and K[1, 2] != K[2, 1]
    spec = shaftline.connectors(journal_config(tmp_path), speed_rpm=450.0)[0]
    assert spec.directions == ("X", "Y", "Z")
    assert spec.stiffness[0, 0] == 2e7 and spec.stiffness[1, 2] == pytest.approx(2.75e6)


def test_bad_tables_are_refused_with_names(tmp_path):
    cfg = journal_config(tmp_path)
    with pytest.raises(ConfigError, match=r"journal.csv: bearing 'stern_bearing': speed 1500 rpm lies outside "
                                          r"the table's 300-1200 rpm"):
        shaftline.connectors(cfg, speed_rpm=1500.0)
    with pytest.raises(ConfigError, match="give the speed"):
        shaftline.connectors(cfg)
    with pytest.raises(ConfigError, match="outside"):
        shaftline.build(cfg, bearings="grounded", speed_rpm=100.0)
    (tmp_path / "journal.csv").write_text(IMPEDANCE)
    spec = shaftline.connectors(cfg)[0]
    with pytest.raises(GridError, match=r"journal.csv: bearing 'stern_bearing': the table's 1-400 Hz do not "
                                        r"cover the band 0.5-500 Hz"):
        Connector.from_bearing(spec, spec.dofs_at(1001, "hull"), freq=np.linspace(0.5, 500, 20))
    with pytest.raises(ConfigError, match="tabulated against frequency"):
        shaftline.build(cfg, bearings="grounded")
    (tmp_path / "journal.csv").write_text("speed_rpm,k_yq\n100,1\n")
    with pytest.raises(Exception, match="unknown column 'k_yq'"):
        shaftline.connectors(cfg, speed_rpm=100.0)


def test_rotational_rows_on_a_3_dof_virtual_point_are_refused():
    spec = shaftline.connectors(tilt_config())[0]
    with pytest.raises(ConfigError, match=r"connection 'stern_bearing': the bearing acts in \['RX', 'RY', 'RZ'\].*"
                                          r"hull node 91 has 3 DOFs"):
        _bearing_connector(spec, 91, FREQ, vp_dofs=3)
    con, dirs, _ = _bearing_connector(spec, 91, FREQ, translations_only=True, vp_dofs=3)
    assert dirs == ["X", "Y", "Z"] and con.size == 3
    text = neglected_by_translations_only(spec, FREQ)
    assert "RX" in text and "K[RY,RY] = 6" in text and "neglects" in text
