"""Bearing tables of the shaft configuration: what is refused, in `modes`, `frf` and `run` alike (issue 19).

Every bad bearing input stops each command with one line on stderr (exit 2)
naming the file and the key, before anything is computed or written:
a rigid (``inf``) direction, an unknown key in a matrix table, a jagged
matrix, ``nan`` in a matrix or a journal table, a negative diagonal, a
symmetric matrix that is not positive semi-definite, and a spring point
whose x is not its node's. What stays legal (a non-symmetric oil-film
matrix, an axial arm asked for explicitly) is checked against the
configured values.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hybridfbsm import cli, shaftline
from hybridfbsm.errors import ConfigError
from hybridfbsm.shaftline.config import AXIAL_OFFSET_TOL

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"
STERN = ('position = [0.33, 0.0, 0.0]           # CHOSEN: on the shaft axis (journal-bearing reaction)\n'
         'stiffness = { y = 1.1e7, z = 1.1e7 }  # lateral only\n'
         'damping = { y = 0.0, z = 0.0 }        # not given by the study')
Z = "[0, 0, 0, 0, 0, 0]"
ZEROS = ", ".join([Z] * 6)


def _rows(y_row="[0, 1.1e7, 0, 0, 0, 0]", z_row="[0, 0, 1.1e7, 0, 0, 0]"):
    """Six rows of a TOML 6x6 (x, y, z, rx, ry, rz) with the given y and z rows, the others zero."""
    return f"[{Z}, {y_row}, {z_row}, {Z}, {Z}, {Z}]"


LATERAL = "stiffness = { y = 1.1e7, z = 1.1e7 }"
#: case -> (the stern bearing's lines, the words the one error line must hold)
BAD = {
    "inf stiffness": (LATERAL.replace("y = 1.1e7", "y = inf"),
                      ["stiffness.y'", "is inf", "rigid directions are not supported"]),
    "nan stiffness": (LATERAL.replace("y = 1.1e7", "y = nan"), ["stiffness.y'", "must be a number >= 0"]),
    "matrix typo": (f"matrix = {{ real = [{ZEROS}] }}", ["matrix.real'", "unknown key", "re, im"]),
    "matrix empty table": ("matrix = { }", ["matrix'", "is empty"]),
    "all-zero bearing": ("stiffness = { }", ["stern_bearing.stiffness'", "acts in no direction"]),
    "damping_matrix im": (f"{LATERAL}\ndamping_matrix = {{ re = [{ZEROS}], im = [{ZEROS}] }}",
                          ["damping_matrix.im'", "allowed: re", "viscous damping matrix is real"]),
    "matrix and stiffness": (f"{LATERAL}\nmatrix = {_rows()}", ["matrix'", "not both"]),
    "jagged matrix": (f"matrix = {_rows('[0, 1.1e7, 0, 0, 0]')}",
                      ["matrix'", "6 rows of 6 numbers", "[6, 5, 6, 6, 6, 6]"]),
    "matrix of 5 rows": (f"matrix = [{', '.join([Z] * 5)}]", ["matrix'", "6 rows of 6 numbers"]),
    "string in matrix": ("matrix = " + _rows('[0, "1.1e7", 0, 0, 0, 0]'),
                         ["matrix'", "entry [y, y]", "must be a number"]),
    "nan in matrix": (f"matrix = {_rows('[0, nan, 0, 0, 0, 0]')}",
                      ["matrix'", "entry [y, y] (row 2, column 2) is nan"]),
    "inf in matrix.re": (f"matrix = {{ re = {_rows('[0, inf, 0, 0, 0, 0]')} }}", ["matrix.re'", "is inf"]),
    "negative matrix diagonal": (f"matrix = {_rows('[0, -1.1e7, 0, 0, 0, 0]')}",
                                 ["matrix'", "diagonal entry [y, y] = -1.1e+07 is negative"]),
    "negative loss": (f"matrix = {{ re = {_rows()}, im = {_rows('[0, -1e5, 0, 0, 0, 0]', Z)} }}",
                      ["matrix.im'", "diagonal entry [y, y] = -100000 is negative", "loss"]),
    "negative damping_matrix diagonal": (f"{LATERAL}\ndamping_matrix = {_rows('[0, -50, 0, 0, 0, 0]', Z)}",
                                         ["damping_matrix'", "[y, y] = -50 is negative", "damping"]),
    "symmetric matrix not semi-definite": (f"matrix = {_rows('[0, 1.1e7, 2e7, 0, 0, 0]', '[0, 2e7, 1.1e7, 0, 0, 0]')}",
                                           ["matrix'", "not positive semi-definite", "least eigenvalue -9e+06"]),
    "position x of another node": (f"{LATERAL}\nposition = [1.33, 0.0, 0.0]",
                                   ["position'", "x = 1.33 m is +1 m from its node at x = 0.33 m",
                                    "allow_axial_offset"]),
    "position written relative": (f"{LATERAL}\nposition = [0.0, 0.0, -0.05]",
                                  ["position'", "x = 0 m", "absolute, e.g. [0.33, 0, -0.05]"]),
    "position nan": (f"{LATERAL}\nposition = [0.33, nan, 0.0]", ["position'", "finite"]),
    "nan in journal table": ('table = "journal.csv"', ["journal.csv: bearing 'stern_bearing'",
                                                       "data row 2 column 'k_zz' is nan"]),
    "negative direct damping in table": ('table = "journal_c.csv"', ["journal_c.csv", "column 'c_yy'", "-30"]),
}
JOURNAL_NAN = "speed_rpm,k_yy,k_yz,k_zy,k_zz\n# oil film\n0,1.0e7,2e6,-2e6,1.1e7\n1000,1.1e7,3e6,-3e6,nan\n"
JOURNAL_C = "speed_rpm,k_yy,k_zz,c_yy,c_zz\n0,1.0e7,1.1e7,-30,40\n1000,1.1e7,1.2e7,30,40\n"


def _shaft_config(tmp_path, stern_lines: str) -> Path:
    text = (SAMPLE / "propeller_shaft.toml").read_text()
    assert STERN in text
    (tmp_path / "journal.csv").write_text(JOURNAL_NAN)
    (tmp_path / "journal_c.csv").write_text(JOURNAL_C)
    path = tmp_path / "shaft.toml"
    path.write_text(text.replace(STERN, stern_lines))
    return path


def _job(tmp_path, config: Path) -> Path:
    text = (SAMPLE / "shaft_hull_job.toml").read_text()
    text = text.replace('config = "propeller_shaft.toml"', f'config = "{config.as_posix()}"\nspeed_rpm = 500.0')
    text = text.replace('file = "hull_measured.uff"', 'file = "hull_measured.h5"')  # the same FRFs, read faster
    for name in ("hull_measured.uff", "hull_measured.h5", "assembly_test.uff", "assembly_modal.uff"):
        text = text.replace(f'"{name}"', f'"{(SAMPLE / name).as_posix()}"')
    path = tmp_path / "job.toml"
    path.write_text(text)
    return path


def _command(which: str, tmp_path, config: Path) -> list[str]:
    if which == "modes":
        return ["modes", str(config)]
    if which == "frf":
        return ["frf", str(config), "--out", str(tmp_path / "out.h5"), "--quiet"]
    return ["run", str(_job(tmp_path, config)), "--out", str(tmp_path / "report"), "--quiet"]


#: the cases also tried through `run` (a job start costs seconds): one per item of issue 19
IN_RUN = ["inf stiffness", "matrix typo", "jagged matrix", "nan in matrix", "negative matrix diagonal",
          "negative damping_matrix diagonal", "position x of another node", "nan in journal table"]
CASES = [(case, cmd) for case in BAD for cmd in ("modes", "frf")] + [(case, "run") for case in IN_RUN]


@pytest.mark.parametrize("case, command", CASES)
def test_bad_bearing_is_one_line_naming_file_and_key(case, command, tmp_path, capsys):
    lines, needles = BAD[case]
    config = _shaft_config(tmp_path, lines)
    code = cli.main(_command(command, tmp_path, config))
    out, err = capsys.readouterr()
    assert code == 2, (out, err)
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    where = "journal" if "in journal table" in case or "in table" in case else f"{config}: key 'bearing.stern_bearing."
    assert where in err, err
    for n in needles:
        assert n in err, err
    assert not (tmp_path / "out.h5").exists() and not (tmp_path / "report").exists()


# ------------------------------------------------------------------ what stays legal
def _cfg(**stern):
    cfg = shaftline.small_shaft_example()
    cfg["bearing"][0] = {"name": "stern_bearing", **stern}
    return cfg


def test_non_symmetric_matrix_is_accepted_as_given():
    K = np.diag([0.0, 1.1e7, 1.2e7, 0, 0, 0])
    K[1, 2], K[2, 1] = 3e6, -3e6        # circulatory (oil-film) cross terms: no symmetry required
    spec = shaftline.connectors(_cfg(matrix=K.tolist()))[0]
    assert np.array_equal(spec.stiffness.real, K) and spec.directions == ("Y", "Z")


def test_semi_definite_matrix_with_a_zero_row_is_accepted():
    K = np.zeros((6, 6))
    K[1:3, 1:3] = [[1.1e7, 1.1e7], [1.1e7, 1.1e7]]     # singular (eigenvalue 0): a legal limit
    spec = shaftline.connectors(_cfg(matrix=K.tolist()))[0]
    assert np.array_equal(spec.stiffness.real, K)


def test_axial_offset_within_tolerance_or_asked_for():
    spec = shaftline.connectors(_cfg(stiffness={"y": 1e7}, position=[0.5 + 0.9 * AXIAL_OFFSET_TOL, 0.0, 0.0]))[0]
    assert spec.offset[0] == pytest.approx(0.9 * AXIAL_OFFSET_TOL)
    with pytest.raises(ConfigError, match=r"<config>: key 'bearing.stern_bearing.position': x = 0.6 m is \+0.1 m"):
        shaftline.connectors(_cfg(stiffness={"y": 1e7}, position=[0.6, 0.0, 0.0]))
    spec = shaftline.connectors(_cfg(stiffness={"y": 1e7}, position=[0.6, 0.0, 0.0], allow_axial_offset=True))[0]
    assert spec.offset == pytest.approx([0.1, 0.0, 0.0])
    with pytest.raises(ConfigError, match="allow_axial_offset': must be true or false"):
        shaftline.connectors(_cfg(stiffness={"y": 1e7}, allow_axial_offset="yes"))


def test_rigid_motor_spring_is_refused_too():
    cfg = shaftline.load_config(SAMPLE / "propeller_shaft.toml")
    cfg["motor"]["mount_stiffness"] = {"x": float("inf")}
    with pytest.raises(ConfigError, match="motor.mount_stiffness.x': is inf"):
        shaftline.build(cfg)


# ----------------------------------------------------------------------------- the second trial's tracebacks
@pytest.mark.parametrize("old,new,words", [
    ("n_blades = 5", "n_blades = 0", ["propeller.n_blades", "integer >= 2"]),
    ("hub_radius = 0.07", "hub_radius = 0.7", ["propeller.hub_radius", "below tip_radius"]),
])
def test_a_propeller_that_cannot_be_built_is_one_line(tmp_path, capsys, old, new, words):
    text = (SAMPLE / "propeller_shaft.toml").read_text()
    assert old in text
    path = tmp_path / "shaft.toml"
    path.write_text(text.replace(old, new))
    assert cli.main(["modes", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0] and all(w in err[0] for w in words), err


def test_a_bearing_table_that_is_not_utf8_is_one_line(tmp_path, capsys):
    (tmp_path / "j.csv").write_bytes(b"speed_rpm,k_yy,k_zz # \xe9\n0,1e7,1e7\n300,2e7,2e7\n")
    text = (SAMPLE / "propeller_shaft.toml").read_text().replace(STERN, 'position = [0.33, 0.0, 0.0]\n'
                                                                        'table = "j.csv"')
    path = tmp_path / "shaft.toml"
    path.write_text(text)
    assert cli.main(["modes", str(path), "--speed-rpm", "150"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "j.csv" in err[0] and "not UTF-8" in err[0], err


def test_a_speed_at_which_the_stiffness_is_indefinite_is_one_line(capsys):
    assert cli.main(["modes", str(SAMPLE / "propeller_shaft.toml"), "--speed-rpm", "1e6"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not positive semi-definite at 1e+06 rpm" in err[0], err


@pytest.mark.parametrize("edit,words", [
    (lambda t: t.replace('name = "intermediate_bearing"', 'name = "stern_bearing"'),
     ["bearing.stern_bearing", "two [[bearing]] tables have this name"]),
    (lambda t: t.replace('name = "intermediate_bearing"', 'name = ""'), ["bearing.name", "non-empty"]),
    (lambda t: t + "\n[[shaft.segment]]\nfrom = 2.0\nto = 1.0\ndiameter = 0.1\n",
     ["shaft.segment[0]", "from < to"]),
    (lambda t: t + "\n[[shaft.segment]]\nfrom = 3.0\nto = 6.0\ndiameter = 0.1\n", ["shaft.segment[0]", "(the shaft)"]),
    (lambda t: t + "\n[[shaft.segment]]\nfrom = 1.0\nto = 2.0\ndiameter = 0.1\n"
               "\n[[shaft.segment]]\nfrom = 1.5\nto = 2.5\ndiameter = 0.1\n", ["shaft.segment[1]", "overlaps"]),
])
def test_bearing_names_and_segments_are_checked(tmp_path, capsys, edit, words):
    text = (SAMPLE / "propeller_shaft.toml").read_text()
    path = tmp_path / "shaft.toml"
    path.write_text(edit(text))
    assert cli.main(["modes", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0] and all(w in err[0] for w in words), err


def test_a_layout_point_may_not_rename_a_placed_point(tmp_path, capsys):
    text = (SAMPLE / "propeller_shaft.toml").read_text()
    assert "[layout.points]" not in text
    path = tmp_path / "shaft.toml"
    path.write_text(text + "\n[layout.points]\nstern_bearing = 0.5\n")
    assert cli.main(["modes", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "layout.points.stern_bearing" in err[0] and "already places" in err[0], err
