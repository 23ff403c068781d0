"""The interference diagram of the coupled system: [operation], directional FRFs, the job stage (issue 22)."""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from hybridfbsm import shaftline
from hybridfbsm.cli import main
from hybridfbsm.errors import ConfigError
from hybridfbsm.operation import DEFAULT_MARGIN, OperationSettings, parse_operation
from hybridfbsm.pipeline.stages.campbell import directional, identify_at_speed

SAMPLE = Path(__file__).resolve().parents[2] / "sample_data"
JOB = SAMPLE / "shaft_hull_speed_job.toml"


# ---------------------------------------------------------------------------- [operation]
def test_operation_range_list_and_defaults():
    s = parse_operation({"speed_rpm": [0, 300], "n_speeds": 4}, "job.toml")
    assert s.speeds_rpm == (0.0, 100.0, 200.0, 300.0)
    assert s.margin == DEFAULT_MARGIN == 0.15 and s.service_rpm == (0.0, 300.0) and s.orders is None
    s = parse_operation({"speeds_rpm": [60, 90, 120], "service_rpm": [80, 100], "margin": 0.2,
                         "orders": [1, 4]}, "job.toml")
    assert s == OperationSettings((60.0, 90.0, 120.0), 0.2, (80.0, 100.0), (1.0, 4.0))
    assert parse_operation(None, "job.toml") is None


def test_separation_from_the_service_range():
    s = OperationSettings((0.0, 300.0), 0.15, (100.0, 200.0))
    assert s.separation(80.0) == pytest.approx(0.2) and s.clear(80.0)
    assert s.separation(220.0) == pytest.approx(0.1) and not s.clear(220.0)
    assert s.separation(150.0) < 0 and not s.clear(150.0)


@pytest.mark.parametrize("table, words", [
    ({"speed_rpm": [-10, 300]}, "negative"),
    ({"speed_rpm": [300, 0]}, "must increase"),
    ({"speed_rpm": [0, 300], "speeds_rpm": [1, 2]}, "not both"),
    ({}, "one of them"),
    ({"speeds_rpm": [100, 50]}, "must increase"),
    ({"speed_rpm": [0, 300], "orders": [1, 0]}, "orders"),
    ({"speed_rpm": [0, 300], "margin": 1.5}, "margin"),
    ({"speed_rpm": [0, 300], "n_speeds": 1}, "n_speeds"),
    ({"speed_rpm": [0, 300], "rpm": 3}, "unknown keys"),
])
def test_bad_operation_is_one_line_naming_file_and_table(table, words):
    with pytest.raises(ConfigError, match=words) as exc:
        parse_operation(table, "job.toml")
    text = str(exc.value)
    assert text.startswith("job.toml: [operation]") and "\n" not in text


# ---------------------------------------------------------------------------- directional FRFs vs the eigen solution
def test_directional_frfs_separate_the_modes_as_the_eigen_solution_labels_them():
    """On the shaft line at 3000 rpm (FE model with its gyroscopic matrix): pair by pair, the mode the directional
    FRFs call forward (backward) is the one the complex eigen solution's orbit sense calls forward (backward)."""
    model = shaftline.build(SAMPLE / "propeller_shaft.toml", "grounded", speed_rpm=3000.0)
    freq = np.arange(5.0, 120.0, 0.05)
    dofs = ["propeller:+X", "propeller:+Y", "propeller:+Z"]
    outs = dofs + [f"{b}:+{a}" for b in ("stern_bearing", "intermediate_bearing", "thrust_bearing") for a in "YZ"]
    frf = model.frf(freq, outs, dofs)
    found = identify_at_speed(frf, (freq[0], freq[-1]))
    cm = model.complex_modes(fmax=120.0)
    checked = 0
    for f, w, o in zip(cm.freq_hz, cm.whirl, cm.orbit, strict=True):
        if w is None or abs(o) < 0.5:          # planar modes (the anisotropic motor mount) have no clear sense
            continue
        k = int(np.argmin([abs(m["frequency_hz"] - f) for m in found]))
        if abs(found[k]["frequency_hz"] / f - 1) > 2e-3:
            continue                           # a mode the hub hardly feels is not identified from the hub
        assert found[k]["whirl"] == w, (f, w, found[k])
        checked += 1
    assert checked >= 6, checked               # the 30 and 48 Hz pairs, 88 and 112 Hz backward / forward
    # the directional FRFs themselves: |H_f| peaks at the forward member of the 30 Hz pair, |H_b| at the backward
    hf, hb = directional(frf)
    pair = [f for f, o in zip(cm.freq_hz, cm.orbit, strict=True) if 28 < f < 32 and abs(o) > 0.5]
    band = (freq > 28) & (freq < 32)
    assert freq[band][np.argmax(np.abs(hf[band]))] == pytest.approx(max(pair), abs=0.1)
    assert freq[band][np.argmax(np.abs(hb[band]))] == pytest.approx(min(pair), abs=0.1)


# ---------------------------------------------------------------------------- the job
def _job_copy(tmp_path, replace=()):
    text = JOB.read_text().replace("n_speeds = 16", "n_speeds = 4")
    for a, b in replace:
        assert a in text
        text = text.replace(a, b)
    path = tmp_path / "job.toml"
    path.write_text(text)
    for name in ("propeller_shaft.toml", "hull_measured.uff", "hull_measured.h5", "assembly_test.uff",
                 "assembly_modal.uff"):
        (tmp_path / name).symlink_to(SAMPLE / name)
    return path


@pytest.fixture(scope="module")
def speed_report(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("speedjob")
    job = _job_copy(tmp)
    assert main(["run", str(job), "--out", str(tmp / "report"), "--quiet"]) == 0
    return tmp / "report"


def test_speed_job_writes_the_interference_diagram(speed_report):
    summary = json.loads((speed_report / "summary.json").read_text())
    crit = summary["critical_speeds"]
    assert summary["operation"]["orders"] == [1.0, 5.0, 10.0]         # 1x, Z and 2Z of the 5-blade propeller
    assert crit and all(c["frequency_hz"] == pytest.approx(c["order"] * c["speed_rpm"] / 60, rel=1e-12)
                        for c in crit)
    lo, hi = summary["operation"]["service_rpm"]
    for c in crit:
        inside = lo <= c["speed_rpm"] <= hi
        assert (c["separation"] < 0) == inside and c["clear"] == (c["separation"] >= 0.15)
    rows = list(csv.DictReader((speed_report / "tables" / "campbell.csv").read_text().splitlines()))
    assert {float(r["speed_rpm"]) for r in rows} == {0.0, 100.0, 200.0, 300.0}
    assert {r["whirl"] for r in rows} >= {"forward", "backward"}
    # the 10x crossing of the ~30 Hz lateral pair: between the identified modes at 100 and 200 rpm
    c30 = [c for c in crit if c["order"] == 10 and 29 < c["frequency_hz"] < 31]
    assert c30 and all(100 < c["speed_rpm"] < 200 for c in c30)
    html = (speed_report / "report.html").read_text()
    assert "Interference diagram" in html and (speed_report / "figures" / "campbell.png").is_file()


@pytest.mark.parametrize("old, new, words", [
    ("speed_rpm = [0.0, 300.0]", "speed_rpm = [-10.0, 300.0]", "negative"),
    ("speed_rpm = [0.0, 300.0]", "speed_rpm = [300.0, 0.0]", "must increase"),
    ("margin = 0.15", "margin = 0.15\norders = [0, 5]", "engine orders > 0"),
    ("speed_rpm = 150.0 ", "speed_rpm = -5.0 ", ">= 0 rpm"),
])
def test_bad_speed_input_stops_before_any_output(tmp_path, capsys, old, new, words):
    job = _job_copy(tmp_path, [(old, new)])
    out = tmp_path / "report"
    assert main(["run", str(job), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_journal_bearing_takes_its_coefficients_at_each_speed_of_the_diagram(tmp_path):
    """A stern bearing tabulated against speed: the diagram's connector at each speed is the table's, not the job's."""
    from hybridfbsm.pipeline.job import load_job
    from hybridfbsm.pipeline.result import JobResult
    from hybridfbsm.pipeline.stages.campbell import _connectors
    from hybridfbsm.pipeline.stages.inputs import read_inputs
    from hybridfbsm.pipeline.stages.setup import setup

    job = _job_copy(tmp_path)
    (tmp_path / "journal.csv").write_text("speed_rpm,k_yy,k_zz,k_yz,k_zy\n0,1.0e7,1.0e7,0,0\n"
                                          "300,2.2e7,2.2e7,3.0e6,-3.0e6\n")
    shaft = (SAMPLE / "propeller_shaft.toml").read_text()
    old = 'stiffness = { y = 1.1e7, z = 1.1e7 }  # lateral only'
    assert old in shaft
    (tmp_path / "propeller_shaft.toml").unlink()
    (tmp_path / "propeller_shaft.toml").write_text(shaft.replace(old, 'table = "journal.csv"'))
    res = JobResult(load_job(job))
    res.inputs = read_inputs(res.job)
    res.setup = setup(res.inputs)
    stern = [c for c in res.setup.connectors if c.name.startswith("stern")][0]

    def k(cons):
        c = [c for c in cons if c.name == stern.name][0]
        m = np.asarray(c.matrix if c.matrix is not None else c.stiffness)
        return m if m.ndim == 2 else np.diag(m)

    at_job = k(res.setup.connectors)                 # [shaft] speed_rpm = 150: halfway
    at_300 = k(_connectors(res, 300.0))
    at_0 = k(_connectors(res, 0.0))
    assert not np.allclose(at_300, at_job) and not np.allclose(at_0, at_job)
    assert at_300[0, 1] == 3e6 and at_300[1, 0] == -3e6 and at_0[0, 1] == 0
    np.testing.assert_allclose(0.5 * (at_0 + at_300), at_job, rtol=1e-12)     # linear in speed


def test_operation_speed_outside_a_journal_table_stops_the_job_before_computing(tmp_path, capsys):
    job = _job_copy(tmp_path)
    (tmp_path / "journal.csv").write_text("speed_rpm,k_yy,k_zz\n100,1.0e7,1.0e7\n250,2.2e7,2.2e7\n")
    shaft = (SAMPLE / "propeller_shaft.toml").read_text()
    (tmp_path / "propeller_shaft.toml").unlink()
    (tmp_path / "propeller_shaft.toml").write_text(
        shaft.replace('stiffness = { y = 1.1e7, z = 1.1e7 }  # lateral only', 'table = "journal.csv"'))
    out = tmp_path / "report"
    assert main(["run", str(job), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "[operation]" in err and "journal.csv" in err and "outside" in err and len(err.splitlines()) == 1
    assert not out.exists()
