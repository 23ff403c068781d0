"""The end-to-end job on the bundled sample data, and its refusal of bad inputs.

The sample "test of the assembly" is a monolithic FE model of hull + shaft
with bearing stiffnesses off the nominal values (sample_data/assembly_truth.json),
so the hybrid prediction is checked against an independent model.
"""
import json
from pathlib import Path

import numpy as np
import pytest

from hybridfbsm import ConfigError, DofMismatchError, GridError
from hybridfbsm.jobs import run_job, track_peaks

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data"
JOB = SAMPLE / "shaft_hull_job.toml"


@pytest.fixture(scope="module")
def summary(tmp_path_factory):
    out = tmp_path_factory.mktemp("job") / "report"
    html = run_job(JOB, out, progress=False)
    assert html.is_file() and (out / "tables" / "paired_modes.csv").is_file()
    assert html.read_text().count("data:image/png;base64") >= 8
    return json.loads((out / "summary.json").read_text())


def test_prediction_pairs_with_the_test_within_10_percent(summary):
    assert summary["n_paired"] >= 6
    assert summary["max_abs_error_percent"] < 10.0
    assert all(row["mac"] >= 0.6 for row in summary["paired_modes"])


def test_thrust_bearing_carries_longitudinal_and_stern_the_lateral_load(summary):
    assert summary["dominant_path"] == {"longitudinal": "thrust_bearing:X", "lateral": "stern_bearing:Y"}


def test_thrust_axial_stiffness_moves_a_shaft_mode_strongly_and_hull_modes_little(summary):
    tracks = summary["sweeps"]["thrust bearing axial stiffness"]
    shifts = sorted(abs(t["shift_percent"]) for t in tracks)
    assert shifts[-1] > 50.0
    hull_2nd_bending = [t for t in tracks if abs(t["track_start_hz"] - 56.4) < 3.0]
    assert hull_2nd_bending and abs(hull_2nd_bending[0]["shift_percent"]) < 2.0


def test_stern_lateral_stiffness_moves_shaft_bending_modes(summary):
    tracks = summary["sweeps"]["stern bearing lateral stiffness"]
    assert max(t["shift_percent"] for t in tracks) > 20.0


def test_track_peaks_follows_nearest_and_starts_new_tracks():
    peaks = [np.array([10.0, 50.0]), np.array([11.0, 50.5]), np.array([12.0, 30.0, 51.0])]
    tracks = track_peaks(peaks)
    assert np.allclose(tracks[0], [10, 11, 12]) and np.allclose(tracks[1], [50, 50.5, 51])
    assert np.isnan(tracks[2][:2]).all() and tracks[2][2] == 30.0


def _job_variant(tmp_path, old, new):
    text = JOB.read_text()
    assert old in text
    text = text.replace(old, new)
    for name in ("hull_measured.uff", "propeller_shaft.toml", "assembly_test.uff", "assembly_modal.uff"):
        text = text.replace(f'"{name}"', f'"{(SAMPLE / name).as_posix()}"')
    path = tmp_path / "job.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("old,new,error,words", [
    ('file = "hull_measured.uff"', 'file = "no_such_hull.uff"', ConfigError, "no_such_hull.uff"),
    ("hull_node = 93", "hull_nod = 93", ConfigError, r"\[\[connection\]\] #3: unknown keys \['hull_nod'\]"),
    ("range = [1e7, 1e9]", "rnage = [1e7, 1e9]", ConfigError, "rnage"),
    ("prominence = 6.0", "prominance = 6.0", ConfigError, r"\[peaks\]: unknown keys \['prominance'\]"),
    ('modal = "assembly_modal.uff"', 'modl = "assembly_modal.uff"', ConfigError, "modl"),
    ("mac_min = 0.6", 'mac_min = "0.6"', ConfigError, "'mac_min' = '0.6' has the wrong type"),
    ('kind = "accelerance"', 'kind = "acceleration"', ConfigError, "acceleration"),
    ('frame = { x = "+Y", y = "+Z" }', 'frame = { x = "+Y", y = "+Z" }\nunits = "g/N"', ConfigError,
     "gives its own units"),
    ("sensors = [301, 302, 303]", "sensors = [301, 302, 399]", DofMismatchError, "node 399"),
    ("f_max = 250.0", "f_max = 300.0", GridError, "do not cover"),
    ('bearing = "thrust_bearing"\nhull_node = 93', 'bearing = "aft_bearing"\nhull_node = 93', ConfigError,
     "aft_bearing"),
])
def test_bad_inputs_stop_before_any_output(tmp_path, old, new, error, words):
    job = _job_variant(tmp_path, old, new)
    out = tmp_path / "report"
    with pytest.raises(error, match=words):
        run_job(job, out, progress=False)
    assert not out.exists() and not any(p.name.startswith(".report") for p in tmp_path.iterdir())


def test_sweep_keeps_the_bearing_loss_factor():
    """A sweep value equal to the nominal stiffness reproduces the plain coupling of a lossy bearing."""
    from hybridfbsm import jobs

    job = jobs.load_job(JOB)
    inp = jobs.read_inputs(job)
    inp.bearings["thrust_bearing"]["loss"] = [0.02 * k for k in inp.bearings["thrust_bearing"]["stiffness"]]
    st = jobs.setup(inp)
    job.spec["sweep"] = [dict(job.spec["sweep"][0], range=[1.2e8, 1.2e8], n=1, also=[])]
    sw = jobs.sweep_runs(st, job, {"longitudinal": st.test_inputs[0]})[0]
    swept = sw["result"].frfs[0]
    direct = st.assembly.couple(swept.outputs, [st.test_inputs[0]], diagnostics=False).frf
    assert np.abs(swept.data - direct.data).max() < 1e-10 * np.abs(direct.data).max()


def test_summary_is_strict_json(tmp_path_factory, summary):
    out = next(tmp_path_factory.getbasetemp().glob("job*/report/summary.json"))
    json.loads(out.read_text(), parse_constant=lambda c: pytest.fail(f"summary.json holds {c}"))


def test_report_never_replaces_a_folder_of_other_files(tmp_path):
    job = _job_variant(tmp_path, "n = 13", "n = 13")
    keep = tmp_path / "notes.txt"
    keep.write_text("mine")
    with pytest.raises(ConfigError, match="not a hybridfbsm report"):
        run_job(job, tmp_path, progress=False)          # the folder that holds the job itself
    with pytest.raises(ConfigError, match="is not a folder"):
        run_job(job, keep, progress=False)
    assert keep.read_text() == "mine" and job.is_file()
    out = tmp_path / "report"
    run_job(job, out, progress=False)
    run_job(job, out, progress=False)                   # an earlier report may be replaced
    assert (out / "report.html").is_file()
