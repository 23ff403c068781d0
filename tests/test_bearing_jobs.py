"""Any legal bearing writes its report (issue 19 item 1, issue 21 item 3).

The sample job is run end to end (``hybridfbsm run``, report included) on a
copy of the sample data whose shaft configuration has, between two jobs,
every bearing form the configuration supports:

* ``forms_a``: stern per-direction stiffness and damping with its spring
  point 0.05 m below the axis; intermediate an oil-film journal table
  against speed (non-symmetric cross terms, damping) 0.03 m off the axis;
  thrust a full 6x6 with tilt and lateral-tilt cross terms, a zero torsion
  row and column, and a full damping matrix.
* ``forms_b``: stern a complex 6x6 (loss) with a zero x row whose column is
  not zero, off the axis in y and z; intermediate an impedance table
  against frequency; thrust per-direction stiffness and damping 0.04 m
  above the axis. Monte Carlo as well as the first order.

Each job has sweeps on three bearings, the uncertainty stage and a bearing
identification, so every report section meets every form. Truths: the
connector table equals the configuration (values, the journal and impedance
tables interpolated by hand, and the rigid-offset terms of
``u_P = u_N + theta x r`` written out by hand), and the path shares of the
uncertainty stage (its own force assembly, :mod:`hybridfbsm.uncertainty`)
equal those of the load-path stage (:func:`hybridfbsm.stages.bearing_forces`).
The band is cut to 2-80 Hz and the sweeps to 3 values to keep it fast.
"""
from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"
DATA = ["hull_measured.h5", "assembly_test.uff", "assembly_modal.uff"]
SPEED = 600.0
JOURNAL = """speed_rpm,k_yy,k_yz,k_zy,k_zz,c_yy,c_yz,c_zy,c_zz
300,6.0e6,1.0e6,-1.5e6,7.0e6,4.0e3,3.0e2,3.0e2,5.0e3
1200,9.0e6,3.0e6,-4.0e6,1.0e7,2.0e3,1.0e2,1.5e2,3.0e3
"""
IMPEDANCE = """freq_hz,k_yy,k_yz,k_zy,k_zz,c_yy,c_zz
1,8.0e6,5.0e5,-5.0e5,8.2e6,100,120
400,9.0e6,1.0e6,-1.0e6,9.2e6,300,320
"""
TILT_6X6 = """matrix = [[1.2e8, 0, 0, 0, 0, 0],
          [0, 2.5e7, 1.0e6, 0, 0, 2.0e5],
          [0, 1.0e6, 2.5e7, 0, -2.0e5, 0],
          [0, 0, 0, 0, 0, 0],
          [0, 0, -2.0e5, 0, 2.0e6, 0],
          [0, 2.0e5, 0, 0, 0, 2.0e6]]
damping_matrix = [[50, 0, 0, 0, 0, 0], [0, 80, 5, 0, 0, 0], [0, 5, 80, 0, 0, 0],
                  [0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 1]]"""
ZERO_ROW_6X6 = ("matrix = { re = [[0, 0, 0, 0, 0, 0], [2.0e5, 1.1e7, 0, 0, 0, 0], [0, 0, 1.1e7, 0, 0, 0], "
                "[0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0]], "
                "im = [[0, 0, 0, 0, 0, 0], [0, 2.2e5, 0, 0, 0, 0], [0, 0, 2.2e5, 0, 0, 0], "
                "[0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0]] }")


def _bearing(name, x, lines, y=0.0, z=0.0):
    return f'[[bearing]]\nname = "{name}"\nat = "{name}"\nposition = [{x}, {y}, {z}]\n{lines}\n\n'


def _lerp(x, x0, x1, y0, y1):
    return y0 + (y1 - y0) * (x - x0) / (x1 - x0)


#: form -> (bearing blocks, extra job text, connectors.csv rows expected: direction, stiffness, shaft DOF)
FORMS = {
    "forms_a": (
        [_bearing("stern_bearing", 0.33, "stiffness = { y = 1.1e7, z = 1.1e7 }\ndamping = { y = 300.0, z = 300.0 }",
                  z=-0.05),
         _bearing("intermediate_bearing", 2.43, 'table = "journal.csv"', y=0.03),
         _bearing("thrust_bearing", 3.44, TILT_6X6)],
        '[[identify]]\nbearing = "stern_bearing"\ndirections = ["Y", "Z"]\nrange = [1e6, 1e8]\n'
        '\n[[sweep]]\nname = "journal"\nbearing = "intermediate_bearing"\ndirections = ["Y"]\n'
        'range = [1e6, 1e8]\nn = 3\ninput = "lateral"\noutputs = ["shaft/11:+Y"]\n',
        {"stern_bearing": [("Y", 1.1e7, "shaft/2:+Y + 0.05 shaft/2:+RX"), ("Z", 1.1e7, "shaft/2:+Z")],
         "intermediate_bearing": [("Y", _lerp(SPEED, 300, 1200, 6e6, 9e6), "shaft/11:+Y"),
                                  ("Z", _lerp(SPEED, 300, 1200, 7e6, 1e7), "shaft/11:+Z + 0.03 shaft/11:+RX")],
         "thrust_bearing": [("X", 1.2e8, "shaft/15:+X"), ("Y", 2.5e7, "shaft/15:+Y"), ("Z", 2.5e7, "shaft/15:+Z"),
                            ("RY", 2e6, "shaft/15:+RY"), ("RZ", 2e6, "shaft/15:+RZ")]}),
    "forms_b": (
        [_bearing("stern_bearing", 0.33, ZERO_ROW_6X6, y=0.02, z=-0.04),
         _bearing("intermediate_bearing", 2.43, 'table = "impedance.csv"'),
         _bearing("thrust_bearing", 3.44, "stiffness = { x = 1.2e8, y = 2.5e7, z = 2.5e7 }\n"
                  "damping = { x = 500.0, y = 200.0, z = 200.0 }", z=0.04)],
        '[[identify]]\nbearing = "thrust_bearing"\ndirections = ["X"]\nrange = [2e7, 1e9]\n'
        '\n[[sweep]]\nname = "impedance table"\nbearing = "intermediate_bearing"\ndirections = ["Z"]\n'
        'range = [1e6, 1e8]\nn = 3\ninput = "lateral"\noutputs = ["shaft/11:+Z"]\n',
        {"stern_bearing": [("X", 0.0, "shaft/2:+X - 0.04 shaft/2:+RY - 0.02 shaft/2:+RZ"),
                           ("Y", 1.1e7, "shaft/2:+Y + 0.04 shaft/2:+RX"),
                           ("Z", 1.1e7, "shaft/2:+Z + 0.02 shaft/2:+RX")],
         "intermediate_bearing": [("Y", _lerp(2.0, 1, 400, 8e6, 9e6), "shaft/11:+Y"),
                                  ("Z", _lerp(2.0, 1, 400, 8.2e6, 9.2e6), "shaft/11:+Z")],
         "thrust_bearing": [("X", 1.2e8, "shaft/15:+X + 0.04 shaft/15:+RY"),
                            ("Y", 2.5e7, "shaft/15:+Y - 0.04 shaft/15:+RX"), ("Z", 2.5e7, "shaft/15:+Z")]}),
}


def _make(tmp: Path, form: str) -> Path:
    for name in DATA:
        shutil.copy(SAMPLE / name, tmp / name)
    (tmp / "journal.csv").write_text(JOURNAL)
    (tmp / "impedance.csv").write_text(IMPEDANCE)
    blocks, extra, _ = FORMS[form]
    cfg = (SAMPLE / "propeller_shaft.toml").read_text()
    head, rest = cfg.split("[[bearing]]", 1)
    (tmp / "shaft.toml").write_text(head + "".join(blocks) + rest[rest.index("[damping]"):])
    job = (SAMPLE / "shaft_hull_job.toml").read_text()
    for old, new in [('config = "propeller_shaft.toml"', f'config = "shaft.toml"\nspeed_rpm = {SPEED}'),
                     ('file = "hull_measured.uff"', 'file = "hull_measured.h5"'),
                     ("f_max = 250.0", "f_max = 80.0"), ("n = 13", "n = 3"), ("n_samples = 60", "n_samples = 20")]:
        assert old in job
        job = job.replace(old, new)
    job = job[:job.index("[operation]")]  # the operating response's 60-200 rpm lie outside forms_a's journal table
    if form == "forms_b":
        job = job.replace('method = "linear"', 'method = "both"')
    job += "\n[modal]\nmax_order = 24\n\n" + extra
    (tmp / "job.toml").write_text(job)
    return tmp / "job.toml"


@pytest.fixture(scope="module", params=list(FORMS))
def report(request, tmp_path_factory):
    tmp = tmp_path_factory.mktemp(request.param)
    job = _make(tmp, request.param)
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-m", "hybridfbsm", "run", str(job), "--out", str(tmp / "report"),
                           "--quiet"], capture_output=True, text=True, cwd=ROOT, env=env, timeout=600)
    return request.param, proc, tmp / "report"


def _csv(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_the_whole_job_writes_every_section(report):
    form, proc, out = report
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    html = (out / "report.html").read_text()
    for heading in ("What went in", "Load paths through the bearings", "Bearing stiffness sweeps",
                    "Reliability of the virtual-point DOFs", "Measurement uncertainty through the coupling",
                    "Bearing identification", "Identified modes: test against prediction"):
        assert f">{heading}</h2>" in html, heading
    tables = {p.name for p in (out / "tables").iterdir()}
    assert {"connectors.csv", "bearing_paths.csv", "uncertainty_shares.csv", "identified.csv",
            "sweep_3_intermediate_bearing.csv"} <= tables, sorted(tables)
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["dominant_path"]) == {"longitudinal", "lateral"}
    if form == "forms_b":
        assert summary["uncertainty"]["monte_carlo"]["n_samples"] == 20


def test_connector_table_is_the_configuration(report):
    form, proc, out = report
    assert proc.returncode == 0, proc.stderr
    rows = _csv(out / "tables" / "connectors.csv")
    got = {}
    for r in rows:
        got.setdefault(r["bearing"], []).append((r["direction (shaft frame)"], float(r["stiffness_N_per_m"]),
                                                 r["shaft DOF"]))
    want = FORMS[form][2]
    assert sorted(got) == sorted(want)
    for name, expected in want.items():
        assert [(d, s) for d, _, s in got[name]] == [(d, s) for d, _, s in expected], name
        for (_, k, _), (_, k_want, _) in zip(got[name], expected, strict=True):
            assert k == pytest.approx(k_want, rel=1e-12, abs=1e-9), name
    node = {"stern_bearing": 91, "intermediate_bearing": 92, "thrust_bearing": 93}
    assert all(r["hull DOF"] == f"hull/{node[r['bearing']]}:+{r['direction (shaft frame)']}" for r in rows)


def test_uncertainty_path_shares_equal_the_load_path_shares(report):
    _, proc, out = report
    assert proc.returncode == 0, proc.stderr
    paths = {(r["excitation"], r["bearing:direction"]): float(r["share"])
             for r in _csv(out / "tables" / "bearing_paths.csv")}
    shares = {(r["excitation"], r["bearing:direction"].replace(":+", ":")): float(r["share"])
              for r in _csv(out / "tables" / "uncertainty_shares.csv")}
    assert sorted(paths) == sorted(shares) and len(paths) >= 14
    for key, v in paths.items():
        assert shares[key] == pytest.approx(v, rel=1e-9, abs=1e-12), key
