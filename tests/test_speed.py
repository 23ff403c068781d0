"""The shaft line at speed: gyroscopic matrices, whirl, non-reciprocal FRFs, Campbell (issue 22; issue 19 item 2)."""
from __future__ import annotations

import copy
import io
import json
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np
import pytest

from hybridfbsm import shaftline
from hybridfbsm.cli import main
from hybridfbsm.errors import ConfigError
from hybridfbsm.fe import ModelBuilder, circular_section
from hybridfbsm.fe.beam import beam_gyroscopic
from hybridfbsm.shaftline.speed import campbell, speed_modes

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data" / "propeller_shaft.toml"


# ---------------------------------------------------------------------------- closed forms
def overhung_disc(m=20.0, Id=0.3, Ip=0.5, L=0.6, d=0.05, E=2.1e11, shear=False):
    """A rigid disc (m, Id, Ip) at the free end of a massless clamped shaft (one beam element)."""
    b = ModelBuilder(0)
    b.add_node(1, (0, 0, 0))
    b.add_node(2, (L, 0, 0))
    b.add_beam(1, 2, circular_section(d, E, 1e-30), shear=shear)    # density 1e-30: massless in effect
    b.add_mass(2, m, (Ip, Id, Id), spin=True)
    b.fix(1)
    return b.build(), E * np.pi * d**4 / 64


def analytic_whirl(m, Id, Ip, L, EI, spin):
    """Roots of (k11 - m w^2)(k22 - Id w^2 + Ip spin w) - k12^2 = 0: w > 0 forward, w < 0 backward (rad/s).

    Circular whirl q = r e^{j w t} of the overhung rotor (Lalanne & Ferraris 1998, ch. 3; Genta 2005, sec. 4.4):
    the gyroscopic moment Ip spin w stiffens the tilt of a forward orbit and softens a backward one.
    """
    k11, k12, k22 = 12 * EI / L**3, -6 * EI / L**2, 4 * EI / L
    poly = np.poly1d([-m, 0, k11]) * np.poly1d([-Id, Ip * spin, k22]) - k12**2
    r = np.sort(np.roots(poly.coeffs).real)
    return np.sort(r[r > 0]) / (2 * np.pi), np.sort(-r[r < 0]) / (2 * np.pi)


@pytest.mark.parametrize("rpm", [1000.0, 6000.0, 30000.0])
def test_overhung_disc_forward_and_backward_whirl_match_the_closed_form(rpm):
    m, Id, Ip, L = 20.0, 0.3, 0.5, 0.6
    model, EI = overhung_disc(m, Id, Ip, L)
    model.spin = 2 * np.pi * rpm / 60
    cm = model.complex_modes()
    fwd = cm.freq_hz[[w == "forward" for w in cm.whirl]]
    bwd = cm.freq_hz[[w == "backward" for w in cm.whirl]]
    f_true, b_true = analytic_whirl(m, Id, Ip, L, EI, model.spin)
    np.testing.assert_allclose(fwd, f_true, rtol=1e-8)
    np.testing.assert_allclose(bwd, b_true, rtol=1e-8)
    assert np.all(np.abs(cm.orbit[[w is not None for w in cm.whirl]]) > 1 - 1e-9)   # isotropic: circular orbits
    assert [w for w in cm.whirl if w is None] == [None, None]                        # axial, torsional


def test_beam_gyroscopic_matrix_of_a_rigid_tilt_is_the_polar_moment():
    """A rigid whirl of a uniform element: G couples the tilts by rho Ip L (its polar moment, Ip = pi d^4 / 32)."""
    d, rho, L = 0.07, 7800.0, 0.4
    s = circular_section(d, 2.06e11, rho)
    G = beam_gyroscopic((0, 0, 0), (L, 0, 0), s)
    assert np.allclose(G, -G.T, atol=0)
    ty = np.zeros(12)
    tz = np.zeros(12)
    ty[[4, 10]] = 1.0                     # theta_y = 1: w = -x theta_y
    ty[8] = -L
    tz[[5, 11]] = 1.0                     # theta_z = 1: v = x theta_z
    tz[7] = L
    assert ty @ G @ tz == pytest.approx(rho * np.pi * d**4 / 32 * L, rel=1e-12)


# ---------------------------------------------------------------------------- speed 0, non-reciprocity
def test_speed_zero_changes_nothing():
    a = shaftline.build(SAMPLE, "grounded")
    b = shaftline.build(SAMPLE, "grounded", speed_rpm=0.0)
    assert a.spin == b.spin == 0.0 and a.symmetric and b.symmetric
    assert abs(a.K - b.K).max() == 0 and abs(a.M - b.M).max() == 0
    f = np.arange(5.0, 60.0, 5.0)
    np.testing.assert_array_equal(a.frf(f, ["propeller:+Y"], ["propeller:+Z"]).data,
                                  b.frf(f, ["propeller:+Y"], ["propeller:+Z"]).data)


@pytest.mark.parametrize("bearings", ["grounded", "free"])
def test_frf_at_speed_is_non_reciprocal_and_the_state_solve_equals_the_direct_solve(bearings):
    model = shaftline.build(SAMPLE, bearings, speed_rpm=3000.0)
    assert model.gyroscopic and not model.symmetric
    f = np.arange(3.0, 250.0, 7.0)
    dofs = ["propeller:+Y", "propeller:+Z", "stern_bearing:+Y", "thrust_bearing:+X", "propeller:+RX"]
    auto = model.frf(f, dofs, dofs)
    direct = model.frf(f, dofs, dofs, method="direct")
    err = np.linalg.norm(auto.data - direct.data, axis=(1, 2)) / np.linalg.norm(direct.data, axis=(1, 2))
    assert err.max() < 1e-8, err.max()
    yz, zy = auto.data[:, 0, 1], auto.data[:, 1, 0]
    assert np.all(np.abs(yz + zy) < 0.2 * np.abs(yz))      # nearly antisymmetric (the motor mount is not isotropic)
    with pytest.raises(ConfigError, match="modal superposition"):
        model.frf(f, dofs, dofs, method="modal")


def _standstill_modal_C(model):
    """C = M Phi diag(2 zeta w) Phi^T M from every real mode of ``model`` (scipy's dense eigh of K, M)."""
    from scipy.linalg import eigh

    M, K = model.M.toarray(), model.K.toarray()
    lam, phi = eigh(K, M)                                # mass-normalised shapes
    w = np.sqrt(np.clip(lam, 0, None))
    w[lam < 1.0] = 0.0                                   # rigid-body modes (below 0.16 Hz) carry no damping
    MP = M @ phi
    return (MP * (2 * model.damping.ratio * w)) @ MP.T


@pytest.mark.parametrize("bearings", ["grounded", "free"])
def test_modal_damping_at_speed_is_the_standstill_models(bearings):
    """At speed the modal damping matrix is the standstill model's, for ``build(..., speed_rpm=)`` and the
    two-build family alike, and the direct solve at speed uses it: against a truth built here from the
    standstill M and K (scipy's eigh). Any two eigen solvers give this C to ~1e-4 of its largest entry
    (the stiffest modes' 2 zeta w reach 4e5 N s/m against eigenvector round-off), the FRFs to ~1e-7."""
    from hybridfbsm.shaftline.speed import ShaftAtSpeed

    still = shaftline.build(SAMPLE, bearings)
    assert still.damping.kind == "modal" and still.modal_C is None
    own = still.modal_damping_matrix().toarray()
    truth = _standstill_modal_C(still)
    np.testing.assert_allclose(own, truth, rtol=0, atol=1e-3 * np.abs(truth).max())
    fast = shaftline.build(SAMPLE, bearings, speed_rpm=2000.0)
    family = ShaftAtSpeed(shaftline.load_config(SAMPLE), bearings).at(2000.0)
    f = np.array([4.0, 17.5, 33.0])
    dofs = ["propeller:+Y", "propeller:+Z", "propeller:+X", "stern_bearing:+Y"]
    for model in (fast, family):
        np.testing.assert_array_equal(model.modal_damping_matrix().toarray(), own)   # the same matrix
        got = model.frf(f, dofs, dofs, method="direct").data
        i = [model.dofs.index(model.dof(d)) for d in dofs]
        M, K, G = model.M.toarray(), model.K.toarray(), model.G.toarray()
        for k, fk in enumerate(f):
            w = 2 * np.pi * fk
            ref = np.linalg.solve(K - w * w * M + 1j * w * (truth + model.spin * G), np.eye(model.n_dof)[:, i])[i]
            np.testing.assert_allclose(got[k], ref, rtol=0, atol=1e-6 * np.abs(ref).max())


def test_the_direct_solve_by_blocks_equals_one_dense_solve():
    """The at-speed direct solve takes the uncoupled DOF blocks apart (axial-torsional, lateral): the same
    receptance as one dense solve of the whole matrix, the cross terms between blocks exactly zero."""
    from hybridfbsm.fe.model import direct_receptance

    model = shaftline.build(SAMPLE, "free", speed_rpm=1500.0)
    labels = np.unique(model.dof_blocks(), return_counts=True)
    assert len(labels[0]) == 2 and sorted(labels[1]) == [97, 194]
    f = np.array([2.5, 30.0, 140.0])
    dofs = ["propeller:+X", "propeller:+Y", "propeller:+RX", "stern_bearing:+Z", "thrust_bearing:+X"]
    got = model.frf(f, dofs, dofs, method="direct").data
    i = [model.dofs.index(model.dof(d)) for d in dofs]
    C = model.modal_damping_matrix() + model.spin * model.G
    one = direct_receptance(f, model.M, model.K, C, None, i, i, blocks=np.zeros(model.n_dof, int))
    # 1e-10: near the free torsion mode (2.5 Hz) the two solves round differently (4e-12 seen with 2 BLAS threads)
    np.testing.assert_allclose(got, one, rtol=0, atol=1e-10 * np.abs(one).max())
    assert got[:, 0, 1].tolist() == [0j] * 3 and got[:, 1, 0].tolist() == [0j] * 3   # axial x lateral


def test_disc_cross_receptance_is_antisymmetric_and_vanishes_at_standstill():
    """Isotropic rotor: H_zy = -H_yz at speed (gyroscopic skew coupling), both zero at standstill."""
    model, _ = overhung_disc()
    model.damping = type(model.damping)("modal", 0.02)
    f = np.linspace(5.0, 300.0, 60)
    model.spin = 2 * np.pi * 3000 / 60
    frf = model.frf(f, ["2:+Y", "2:+Z"], ["2:+Y", "2:+Z"])
    yz, zy = frf.data[:, 0, 1], frf.data[:, 1, 0]
    np.testing.assert_allclose(zy, -yz, rtol=1e-9, atol=1e-12 * np.abs(frf.data).max())
    assert np.abs(yz).max() > 1e-2 * np.abs(frf.data[:, 0, 0]).max()
    model.spin = 0.0
    frf = model.frf(f, ["2:+Y", "2:+Z"], ["2:+Y", "2:+Z"])
    assert np.abs(frf.data[:, 0, 1]).max() < 1e-12 * np.abs(frf.data).max()


def test_negative_speed_is_refused():
    with pytest.raises(ConfigError, match="speed_rpm.*>= 0"):
        shaftline.build(SAMPLE, speed_rpm=-10.0)


# ---------------------------------------------------------------------------- issue 19 item 2: circulatory bearing
def circulatory_config():
    cfg = copy.deepcopy(shaftline.load_config(SAMPLE))
    K = np.zeros((6, 6))
    K[1, 1] = K[2, 2] = 1.1e7
    K[1, 2], K[2, 1] = 3e6, -3e6
    cfg["bearing"][0] = {"name": "stern_bearing", "at": "stern_bearing", "matrix": K.tolist()}
    return cfg


def test_a_non_symmetric_bearing_takes_the_direct_solve_and_has_complex_modes():
    cfg = circulatory_config()
    model = shaftline.build(cfg)
    assert not model.symmetric and not model.gyroscopic
    f = np.arange(20.0, 40.0, 0.25)
    auto = model.frf(f, ["propeller:+Y", "propeller:+Z"], ["propeller:+Y", "propeller:+Z"])
    direct = model.frf(f, ["propeller:+Y", "propeller:+Z"], ["propeller:+Y", "propeller:+Z"], method="direct")
    np.testing.assert_allclose(auto.data, direct.data, rtol=1e-8, atol=1e-8 * np.abs(direct.data).max())
    # the independent eigen solution: the companion matrix of M q'' + K q = 0 (no damping)
    M, K = model.M.toarray(), model.K.toarray()
    n = len(M)
    lam = np.linalg.eigvals(np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), np.zeros((n, n))]]))
    lam = lam[(lam.imag > 0) & (lam.imag < 2 * np.pi * 60)]
    cm = model.complex_modes(fmax=60, damped=False)
    np.testing.assert_allclose(np.sort(cm.eigenvalues.imag), np.sort(lam.imag), rtol=1e-9)
    unstable = cm.eigenvalues[~cm.stable]
    assert len(unstable) >= 1 and np.all(unstable.real > 0)
    near = cm.eigenvalues[np.abs(cm.freq_hz - 30.0) < 0.5]
    assert near.real.max() > 0 > near.real.min()             # one of the pair grows, the other decays
    rows, notes = speed_modes(cfg, fmax=60)
    assert any("not symmetric" in n for n in notes) and any("grow" in n for n in notes)


def test_modes_cli_says_why_the_modes_are_complex(tmp_path, capsys):
    cfg = circulatory_config()
    K = np.array(cfg["bearing"][0]["matrix"])
    text = SAMPLE.read_text()
    block = text[text.index("[[bearing]]                           # Table 1 row 18"):
                 text.index("[[bearing]]                           # Table 1 row 19")]
    rows = ", ".join("[" + ", ".join(f"{v:g}" for v in r) + "]" for r in K)
    new = ('[[bearing]]\nname = "stern_bearing"\nat = "stern_bearing"\n'
           f"matrix = [{rows}]\n\n")
    path = tmp_path / "circ.toml"
    path.write_text(text.replace(block, new))
    assert main(["modes", str(path), "--fmax", "40", "--json"]) == 0
    out = capsys.readouterr()
    data = json.loads(out.out)
    assert {"frequency_hz", "whirl", "stable", "damping_ratio"} <= set(data[0])
    assert "not symmetric" in out.err and "grow" in out.err


# ---------------------------------------------------------------------------- CLI: modes at speed, campbell
def test_modes_at_speed_lists_forward_and_backward_pairs():
    buf = io.StringIO()
    with redirect_stdout(buf), redirect_stderr(io.StringIO()):
        assert main(["modes", str(SAMPLE), "--speed-rpm", "3000", "--fmax", "50", "--json"]) == 0
    rows = json.loads(buf.getvalue())
    pair = [r for r in rows if 29 < r["frequency_hz"] < 31]
    assert [r["whirl"] for r in pair] == ["backward", "forward"]
    assert pair[0]["frequency_hz"] < pair[1]["frequency_hz"]
    assert any(r["whirl"] is None for r in rows)           # the first longitudinal / torsional mode


def test_campbell_crossings_lie_on_the_order_lines_and_on_the_modes(tmp_path):
    c = campbell(SAMPLE, np.linspace(0, 300, 7), orders=(10.0,), fmax=50.0)
    assert c.crossings
    for x in c.crossings:
        assert x["frequency_hz"] == pytest.approx(10.0 * x["speed_rpm"] / 60.0, rel=1e-12)
        # the mode at the crossing speed: within the linear-interpolation error of the 50 rpm step
        rows, _ = speed_modes(SAMPLE, x["speed_rpm"], fmax=50.0)
        assert min(abs(r["frequency_hz"] - x["frequency_hz"]) for r in rows) < 2e-3 * x["frequency_hz"]
        break


@pytest.mark.parametrize("args, text", [
    (["--speeds", "300", "0"], "must increase"),
    (["--speeds", "-5", "300"], "negative"),
    (["--speeds", "0", "300", "--orders", "1", "0"], "engine order"),
])
def test_campbell_bad_input_is_one_line_and_writes_nothing(tmp_path, args, text, capsys):
    out = tmp_path / "c.png"
    assert main(["campbell", str(SAMPLE), *args, "--plot", str(out)]) == 2
    err = capsys.readouterr().err
    assert text in err and len(err.strip().splitlines()) == 1
    assert not out.exists() and not list(tmp_path.iterdir())


def test_campbell_speed_outside_a_journal_table_is_refused_before_computing(tmp_path, capsys):
    (tmp_path / "journal.csv").write_text("speed_rpm,k_yy,k_zz\n100,1.1e7,1.1e7\n200,1.2e7,1.2e7\n")
    text = SAMPLE.read_text()
    block = text[text.index("[[bearing]]                           # Table 1 row 18"):
                 text.index("[[bearing]]                           # Table 1 row 19")]
    path = tmp_path / "shaft.toml"
    path.write_text(text.replace(block, '[[bearing]]\nname = "stern_bearing"\nat = "stern_bearing"\n'
                                        'table = "journal.csv"\n\n'))
    out = tmp_path / "c.png"
    assert main(["campbell", str(path), "--speeds", "100", "300", "--plot", str(out)]) == 2
    err = capsys.readouterr().err
    assert "300" in err and "journal.csv" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_campbell_json_lists_modes_and_critical_speeds(capsys):
    assert main(["campbell", str(SAMPLE), "--speeds", "100", "300", "--n", "3", "--orders", "10",
                 "--fmax", "35", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["speeds_rpm"] == [100.0, 200.0, 300.0] and data["orders"] == [10.0]
    assert {m["whirl"] for m in data["modes"]} >= {"forward", "backward"}
    crit = data["critical_speeds"]
    assert crit and all(c["frequency_hz"] == pytest.approx(10 * c["speed_rpm"] / 60) for c in crit)
    # the 10x line meets the 29.9 / 30.0 Hz pair near 180 rpm
    assert any(abs(c["speed_rpm"] - 179.5) < 1.0 and c["whirl"] == "backward" for c in crit)
