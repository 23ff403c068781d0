"""Shaft configuration defects found by a new user's trial (second round): each is a one-line error or works.

A bearing stiffer than 1e16 N/m (all modes came out 0 Hz), a non-positive
``[modes] fmax``, an unknown layout name in a DOF label, an inner diameter
above the outer one, ``n_elements = 3000`` with ``--fmax`` (the sparse solver
was not given fmax) and a bearing table against speed without a speed (no
``--speed-rpm`` on ``frf``).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hybridfbsm import cli, shaftline
from hybridfbsm.shaftline.config import MAX_STIFFNESS

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"
STERN = "stiffness = { y = 1.1e7, z = 1.1e7 }  # lateral only"


def _config(tmp_path, old: str, new: str) -> Path:
    text = (SAMPLE / "propeller_shaft.toml").read_text()
    assert old in text
    path = tmp_path / "shaft.toml"
    path.write_text(text.replace(old, new, 1))
    return path


def _one_line(capsys, code, *words):
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, (code, out, err)
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


# ----------------------------------------------------------------------------- 1. stiffness bound
@pytest.mark.parametrize("value", ["1e18", "1e300", "1.0001e16"])
def test_stiffness_above_the_bound_is_refused(tmp_path, capsys, value):
    path = _config(tmp_path, STERN, f"stiffness = {{ y = {value}, z = 1.1e7 }}")
    _one_line(capsys, cli.main(["modes", str(path)]), str(path), "'bearing.stern_bearing.stiffness.y'",
              "above 1e+16", "lose the model's precision", "rigid directions are not supported")


def test_matrix_entry_above_the_bound_is_refused(tmp_path, capsys):
    rows = [[0.0] * 6 for _ in range(6)]
    rows[1][1], rows[2][2] = 1e18, 1.1e7
    path = _config(tmp_path, STERN, f"matrix = {rows}")
    _one_line(capsys, cli.main(["modes", str(path)]), str(path), "'bearing.stern_bearing.matrix'",
              "entry [y, y]", "above 1e+16", "rigid directions are not supported")


def test_motor_spring_above_the_bound_is_refused(tmp_path, capsys):
    path = _config(tmp_path, "mount_stiffness = { x = 3.3e6,", "mount_stiffness = { x = 1e18,")
    _one_line(capsys, cli.main(["modes", str(path)]), "'motor.mount_stiffness.x'", "above 1e+16")


def test_stiffness_at_the_bound_still_gives_the_modes(tmp_path, capsys):
    """At 1e16 N/m the stern bearing is near-rigid: the modes agree with those at 1e15 (which worked)."""
    freqs = {}
    for k in (1e15, MAX_STIFFNESS):
        path = _config(tmp_path, STERN, f"stiffness = {{ y = {k:g}, z = {k:g} }}")
        assert cli.main(["modes", str(path), "--fmax", "100", "--json"]) == 0
        freqs[k] = np.array([r["frequency_hz"] for r in json.loads(capsys.readouterr().out)
                             if not r.get("beyond_fmax")])
    assert len(freqs[1e15]) == len(freqs[MAX_STIFFNESS]) > 3
    assert np.count_nonzero(freqs[MAX_STIFFNESS] > 1.0) >= 3      # not all 0 Hz
    np.testing.assert_allclose(freqs[MAX_STIFFNESS], freqs[1e15], rtol=1e-4, atol=1e-6)


# ----------------------------------------------------------------------------- 2. [modes] fmax
@pytest.mark.parametrize("value", ["-1.0", "0.0", "nan", "inf", '"high"'])
def test_config_fmax_must_be_positive_and_finite(tmp_path, capsys, value):
    path = _config(tmp_path, "fmax = 650.0", f"fmax = {value}")
    _one_line(capsys, cli.main(["modes", str(path)]), str(path), "'modes.fmax'", "frequency > 0 Hz")


# ----------------------------------------------------------------------------- 3. unknown layout name
def test_unknown_layout_name_in_frf_outputs_lists_the_known_names(tmp_path, capsys):
    code = cli.main(["frf", str(SAMPLE / "propeller_shaft.toml"), "--outputs", "nowhere:+Y", "--inputs",
                     "propeller:+Y", "--out", str(tmp_path / "o.h5"), "--quiet"])
    line = _one_line(capsys, code, str(SAMPLE / "propeller_shaft.toml"), "'nowhere'", "unknown node name",
                     "known names:", "stern_bearing", "thrust_bearing", "propeller")
    assert "expected 'node:dir'" not in line
    assert not (tmp_path / "o.h5").exists()


def test_unknown_layout_name_in_extra_dofs_of_a_job(tmp_path, capsys):
    text = (SAMPLE / "shaft_hull_job.toml").read_text()
    text = text.replace('config = "propeller_shaft.toml"',
                        f'config = "{(SAMPLE / "propeller_shaft.toml").as_posix()}"\n'
                        'extra_dofs = ["shaft/nowhere:+X"]')
    text = text.replace('file = "hull_measured.uff"', 'file = "hull_measured.h5"')
    for name in ("hull_measured.h5", "assembly_test.uff", "assembly_modal.uff"):
        text = text.replace(f'"{name}"', f'"{(SAMPLE / name).as_posix()}"')
    job = tmp_path / "job.toml"
    job.write_text(text)
    code = cli.main(["run", str(job), "--out", str(tmp_path / "report"), "--quiet"])
    _one_line(capsys, code, "extra_dofs", "'nowhere'", "unknown node name", "known names:", "stern_bearing")


def test_node_numbers_still_resolve():
    model = shaftline.build(shaftline.load_config(SAMPLE / "propeller_shaft.toml"), "grounded")
    assert model.dof("2:+Y") == model.dof("2:Y")
    assert model.dof("stern_bearing:+Y").node == model.named_nodes["stern_bearing"]


# ----------------------------------------------------------------------------- 4. inner diameter
def test_segment_inner_diameter_above_diameter_names_the_key(tmp_path, capsys):
    path = _config(tmp_path, "[layout]", "[[shaft.segment]]\nfrom = 1.0\nto = 2.0\ndiameter = 0.08\n"
                   "inner_diameter = 0.09\n\n[layout]")
    _one_line(capsys, cli.main(["modes", str(path)]), str(path), "'shaft.segment[0].inner_diameter'",
              "0.09 m", "inner_diameter < diameter = 0.08 m")


def test_shaft_inner_diameter_above_diameter_names_the_key(tmp_path, capsys):
    path = _config(tmp_path, "inner_diameter = 0.0", "inner_diameter = 0.07")
    _one_line(capsys, cli.main(["modes", str(path)]), str(path), "'shaft.inner_diameter'",
              "inner_diameter < diameter = 0.07 m")


# ----------------------------------------------------------------------------- 5. sparse solver gets fmax
def test_fine_mesh_modes_with_fmax_use_the_sparse_solver(tmp_path, capsys):
    """n_elements = 510 (beyond the dense limit) with --fmax: the modes agree with the dense solve."""
    path = _config(tmp_path, "n_elements = 17 ", "n_elements = 510 ")
    cfg = shaftline.load_config(path)
    model = shaftline.build(cfg, "grounded")
    assert model.n_dof > model.dense_limit
    assert cli.main(["modes", str(path), "--fmax", "60", "--json"]) == 0
    every = json.loads(capsys.readouterr().out)
    rows = [r for r in every if not r.get("beyond_fmax")]
    dense = model.eigen(sparse=False).freq_hz
    np.testing.assert_allclose([r["frequency_hz"] for r in rows], dense[dense <= 60], rtol=1e-7, atol=1e-6)
    beyond = [r for r in every if r.get("beyond_fmax")]    # the Table 4 rows above 60 Hz are still shown
    assert sorted(r["table4_hz"] for r in beyond) == [139.9, 217.9, 426.1, 608.4]
    np.testing.assert_allclose([r["frequency_hz"] for r in beyond], dense[[r["index"] - 1 for r in beyond]],
                               rtol=1e-7)
    assert len(rows) >= 5
    path.write_text(path.read_text().replace("fmax = 650.0", ""))  # no [modes] fmax, no --fmax: say what to give
    _one_line(capsys, cli.main(["modes", str(path)]), str(path), "DOFs", "--fmax of `modes` or [modes] fmax")


# ----------------------------------------------------------------------------- 6. speed for bearing tables
JOURNAL = "speed_rpm,k_yy,k_zz,c_yy,c_zz\n0,1.0e7,1.1e7,30,40\n1000,1.1e7,1.2e7,30,40\n"


def _tabled(tmp_path) -> Path:
    (tmp_path / "j.csv").write_text(JOURNAL)
    return _config(tmp_path, STERN, 'table = "j.csv"')


@pytest.mark.parametrize("command", ["modes", "frf"])
def test_table_against_speed_without_a_speed_says_speed_rpm(tmp_path, capsys, command):
    path = _tabled(tmp_path)
    argv = ["modes", str(path)] if command == "modes" else ["frf", str(path), "--out", str(tmp_path / "o.h5"),
                                                            "--quiet"]
    _one_line(capsys, cli.main(argv), "j.csv", "against shaft speed", "--speed-rpm")


def test_frf_speed_rpm_reads_the_table_at_that_speed(tmp_path, capsys):
    """frf --speed-rpm 500 gives the FRF of the model built at 500 rpm (bearing table read there, shaft spinning)."""
    path = _tabled(tmp_path)
    out = tmp_path / "o.h5"
    argv = ["frf", str(path), "--out", str(out), "--quiet", "--speed-rpm", "500", "--outputs",
            "stern_bearing:+Y", "--inputs", "propeller:+Y", "--fmin", "10", "--fmax", "40", "--df", "10"]
    assert cli.main(argv) == 0, capsys.readouterr().err
    from hybridfbsm import importers

    got = importers.read(out)
    model = shaftline.build(shaftline.load_config(path), "grounded", speed_rpm=500.0)
    assert model.speed_rpm == pytest.approx(500.0)
    want = model.frf([10.0, 20.0, 30.0, 40.0], ["stern_bearing:+Y"], ["propeller:+Y"])
    np.testing.assert_allclose(got.data, want.data, rtol=1e-9)
    still = shaftline.build(shaftline.load_config(path), "grounded", speed_rpm=0.0)
    assert not np.allclose(got.data, still.frf(want.freq, ["stern_bearing:+Y"], ["propeller:+Y"]).data, rtol=1e-3)
    assert cli.main(["frf", str(path), "--out", str(tmp_path / "n.h5"), "--speed-rpm", "-1"]) == 2
    assert "--speed-rpm -1" in capsys.readouterr().err


def test_table_stiffness_above_the_bound_is_refused(tmp_path, capsys):
    (tmp_path / "j.csv").write_text("speed_rpm,k_yy,k_zz\n0,1.0e7,1.1e7\n1000,1e18,1.2e7\n")
    path = _config(tmp_path, STERN, 'table = "j.csv"')
    _one_line(capsys, cli.main(["modes", str(path), "--speed-rpm", "500"]), "j.csv", "data row 2 column 'k_yy'",
              "above 1e+16", "rigid directions are not supported")


def test_a_long_campbell_diagram_prints_progress(monkeypatch, capsys):
    """campbell --n 2000 ran for minutes without a word (second trial); long diagrams now print progress."""
    monkeypatch.setattr(cli, "CAMPBELL_PROGRESS_MIN", 3)
    assert cli.main(["campbell", str(SAMPLE / "propeller_shaft.toml"), "--speeds", "0", "100", "--n", "3",
                     "--json"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].startswith("campbell: 1/3 speeds") and err[-1].startswith("campbell: 3/3 speeds (100%)"), err
