"""The end-to-end job on the bundled sample data, and its refusal of bad inputs.

The sample "test of the assembly" is a monolithic FE model of hull + shaft
with bearing stiffnesses off the nominal values (sample_data/assembly_truth.json),
so the hybrid prediction is checked against an independent model.
"""
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from hybridfbsm import ConfigError, DofMismatchError, GridError
from hybridfbsm.peaks import track_peaks
from hybridfbsm.pipeline import runner
from hybridfbsm.pipeline.runner import run_job
from hybridfbsm.pipeline.stages.sweeps import sweep_study

SAMPLE = Path(__file__).resolve().parents[2] / "sample_data"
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
    assert all(row["subspace_mac"] >= 0.6 for row in summary["paired_modes"])  # close groups by subspace angle


def test_thrust_bearing_carries_longitudinal_and_stern_the_lateral_load(summary):
    assert summary["dominant_path"] == {"longitudinal": "thrust_bearing:X", "lateral": "stern_bearing:Y"}


def test_thrust_axial_stiffness_moves_a_shaft_mode_strongly_and_hull_modes_little(summary):
    tracks = summary["sweeps"]["thrust bearing axial stiffness"]
    shifts = sorted(abs(t["shift_percent"]) for t in tracks)
    assert shifts[-1] > 50.0
    # the hull's 1st vertical bending (Table 5: 24.8 Hz) does not feel the shaft's axial stiffness
    hull_1st_bending = [t for t in tracks if abs(t["track_start_hz"] - 24.8) < 2.0]
    assert hull_1st_bending and abs(hull_1st_bending[0]["shift_percent"]) < 2.0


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
    for name in ("hull_measured.uff", "hull_measured.h5", "propeller_shaft.toml", "assembly_test.uff",
                 "assembly_modal.uff"):
        text = text.replace(f'"{name}"', f'"{(SAMPLE / name).as_posix()}"')
    path = tmp_path / "job.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("old,new,error,words", [
    ('file = "hull_measured.uff"', 'file = "no_such_hull.uff"', ConfigError, "no_such_hull.uff"),
    ("hull_node = 93", "hull_nod = 93", ConfigError, r"\[\[connection\]\] #3: unknown keys \['hull_nod'\]"),
    ("range = [1e7, 1e9]", "rnage = [1e7, 1e9]", ConfigError, "rnage"),
    ("range = [1e7, 1e9]", "range = [0.0, 1e9]", ConfigError, r"\[\[sweep\]\] #1: .*stiffnesses > 0"),
    ("hull_nodes = [1000, 1999]", "hull_nodes = [1000]", ConfigError, r"hull_nodes = \[1000\]"),
    ("prominence = 6.0", "prominance = 6.0", ConfigError, r"\[peaks\]: unknown keys \['prominance'\]"),
    ('modal = "assembly_modal.uff"', 'modl = "assembly_modal.uff"', ConfigError, "modl"),
    ("mac_min = 0.6", 'mac_min = "0.6"', ConfigError, "'mac_min' = \"0.6\" has the wrong type: expected a number"),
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
    from hybridfbsm.pipeline.job import load_job
    from hybridfbsm.pipeline.stages.inputs import read_inputs
    from hybridfbsm.pipeline.stages.setup import setup

    job = load_job(JOB)
    inp = read_inputs(job)
    tb = inp.bearings["thrust_bearing"]
    inp.bearings["thrust_bearing"] = replace(tb, stiffness=tb.stiffness.real * (1 + 0.02j))
    st = setup(inp)
    job.settings = replace(job.settings, sweep=(replace(job.settings.sweep[0], range=(1.2e8, 1.2e8), n=1, also=()),))
    sw = sweep_study(st, job, 0, {"longitudinal": st.test_inputs[0]})
    swept = sw.result.frfs[0]
    direct = st.assembly.couple(swept.outputs, [st.test_inputs[0]], diagnostics=False).frf
    assert np.abs(swept.data - direct.data).max() < 1e-10 * np.abs(direct.data).max()


def test_summary_is_strict_json(tmp_path_factory, summary):
    out = next(tmp_path_factory.getbasetemp().glob("job*/report/summary.json"))
    json.loads(out.read_text(), parse_constant=lambda c: pytest.fail(f"summary.json holds {c}"))


def test_check_target_refuses_files_foreign_folders_and_input_folders(tmp_path):
    from hybridfbsm.report import check_target

    keep = tmp_path / "notes.txt"
    keep.write_text("mine")
    with pytest.raises(ConfigError, match="not a hybridfbsm report"):
        check_target(tmp_path)                          # a folder of other files
    with pytest.raises(ConfigError, match="is not a folder"):
        check_target(keep)
    inputs = tmp_path / "in"
    inputs.mkdir()
    with pytest.raises(ConfigError, match="would hold the input"):
        check_target(inputs, protect=[inputs / "job.toml"])
    assert check_target(tmp_path / "new") == (tmp_path / "new").resolve()  # a new folder is fine
    old = tmp_path / "old"
    old.mkdir()
    (old / "report.html").write_text("")
    (old / "figures").mkdir()
    with pytest.raises(ConfigError, match="no .hybridfbsm-manifest.json"):
        check_target(old)                               # no manifest: nothing says a report wrote it
    (old / ".hybridfbsm-manifest.json").write_text(json.dumps({"files": {
        "report.html": "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"}}))  # sha256 of b""
    assert check_target(old) == old.resolve()           # an earlier report may be replaced
    assert keep.read_text() == "mine"


def test_run_job_checks_the_report_folder_before_reading_any_input(tmp_path, monkeypatch):
    from hybridfbsm.pipeline.runner import run_job

    def fail(job):
        raise AssertionError("inputs read before the report folder was checked")

    monkeypatch.setattr(runner, "read_inputs", fail)
    job = _job_variant(tmp_path, "n = 13", "n = 13")
    with pytest.raises(ConfigError, match="would hold the input"):
        run_job(job, tmp_path, progress=False)     # the folder that holds the job itself
    assert job.is_file()


def test_track_peaks_gives_a_peak_to_the_closest_track():
    """Two tracks compete for one peak: the closer one gets it, whatever their order."""
    tracks = track_peaks([np.array([50.0, 52.0]), np.array([51.9])])
    assert len(tracks) == 2
    np.testing.assert_array_equal(tracks[0], [50.0, np.nan])
    np.testing.assert_array_equal(tracks[1], [52.0, 51.9])


def test_track_peaks_bridges_a_missed_peak_after_the_live_tracks():
    peaks = [np.array([10.0, 50.0]), np.array([50.5]), np.array([10.2, 51.0])]
    tracks = track_peaks(peaks)
    assert len(tracks) == 2
    np.testing.assert_array_equal(tracks[0], [10.0, np.nan, 10.2])
    # a track that lost its peak takes only what the live tracks leave
    peaks = [np.array([105.0, 118.0]), np.array([110.6, 116.5]), np.array([111.3]), np.array([114.3])]
    tracks = track_peaks(peaks)
    np.testing.assert_array_equal(tracks[0], [105.0, 110.6, 111.3, 114.3])
    np.testing.assert_array_equal(tracks[1], [118.0, 116.5, np.nan, np.nan])


@pytest.mark.parametrize("axes", [{"x": "+Y", "y": "+Z"}, {"x": "-Z", "y": "+X", "z": "+Y"},
                                  {"x": "+X", "y": "-Y", "z": "+Z"}])
def test_to_global_rotations_follow_the_motion_of_points(axes):
    """A small local rotation moves a point as the global rotation DOF says, in mirrored frames too."""
    from hybridfbsm.dofs import Dof
    from hybridfbsm.interface import Frame
    from hybridfbsm.pipeline.stages.setup import to_global

    frame = Frame.from_dict(axes)
    R = frame.rotation
    point = np.array([0.3, -1.1, 0.7])  # local, m
    for axis in range(6):
        for sign in (1, -1):
            g = to_global(frame, Dof(5, axis, sign), "hull")
            e_local, e_global = sign * np.eye(3)[axis % 3], g.sign * np.eye(3)[g.axis % 3]
            assert g.is_rotation == (axis >= 3) and g.node == 5 and g.group == "hull"
            if axis < 3:
                np.testing.assert_allclose(R @ e_local, e_global, atol=1e-12)
            else:  # local motion e x p (right-hand rule in the local axes), seen in the global frame
                np.testing.assert_allclose(R @ np.cross(e_local, point), np.cross(e_global, R @ point), atol=1e-12)


def test_bearing_forces_use_the_full_impedance_matrix():
    """Two free masses joined by a spring matrix with cross terms, against the monolithic model."""
    from hybridfbsm import FRF
    from hybridfbsm.coupling import Assembly, Connector, Substructure
    from hybridfbsm.pipeline.result import Setup
    from hybridfbsm.pipeline.stages.load_paths import bearing_forces

    freq = np.linspace(5.0, 60.0, 12)
    w2 = (2 * np.pi * freq) ** 2
    m_hull, m_shaft = 40.0, 10.0
    K = np.array([[3e5, 1e5], [1e5, 2e5]])

    def free_mass(m, dofs):  # receptance of a free point mass, -1 / (w^2 m)
        return FRF(freq, -np.eye(2)[None] / (w2[:, None, None] * m), dofs, dofs)

    subs = [Substructure("hull", free_mass(m_hull, ["1:+X", "1:+Y"])),
            Substructure("shaft", free_mass(m_shaft, ["2:+X", "2:+Y"]))]
    con = Connector("b", ["hull/1:+X", "hull/1:+Y"], ["shaft/2:+X", "shaft/2:+Y"], stiffness=K)
    st = Setup(Assembly(subs, [con]), [con], None, [], [], {"b": ["X", "Y"]})
    forces = bearing_forces(st, ["shaft/2:+X"])
    M = np.diag([m_hull, m_hull, m_shaft, m_shaft])
    Kt = np.block([[K, -K], [-K, K]])
    for k, w in enumerate(w2):
        u = np.linalg.solve(Kt - w * M, [0.0, 0.0, 1.0, 0.0])
        expect = K @ (u[:2] - u[2:])
        got = [forces["b:X"][k, 0], forces["b:Y"][k, 0]]
        np.testing.assert_allclose(got, expect, rtol=1e-8)


def test_decade_values_are_exact_powers_of_ten():
    from hybridfbsm.validation import _decade

    assert _decade(1e8) and _decade(np.geomspace(1e6, 1e8, 13)[6])
    assert not _decade(1.0001e8) and not _decade(1.2e8)


def test_test_frfs_are_compared_in_the_kind_of_the_prediction():
    from hybridfbsm import importers
    from hybridfbsm.pipeline.job import Job, load_job
    from hybridfbsm.pipeline.stages.inputs import read_inputs

    job = load_job(JOB)  # the settings are parsed when the job is read: a changed table is a new Job
    job = Job(job.path, {**job.spec, "output": {**job.spec.get("output", {}), "kind": "mobility"}})
    inp = read_inputs(job)
    raw = importers.read(SAMPLE / "assembly_test.uff").band(inp.freq[0], inp.freq[-1])
    assert raw.kind == "accelerance" and inp.test_frf.kind == "mobility"
    w = 2 * np.pi * raw.freq
    np.testing.assert_allclose(inp.test_frf.data * (1j * w)[:, None, None], raw.data, rtol=1e-12)


def test_sweep_condition_at_the_nominal_value_equals_the_plain_coupling():
    from hybridfbsm.pipeline.job import load_job
    from hybridfbsm.pipeline.stages.inputs import read_inputs
    from hybridfbsm.pipeline.stages.setup import setup

    job = load_job(JOB)
    st = setup(read_inputs(job))
    job.settings = replace(job.settings, sweep=(replace(job.settings.sweep[0], range=(1.2e8, 1.2e8), n=1, also=()),))
    sw = sweep_study(st, job, 0, {"longitudinal": st.test_inputs[0]})
    cond, msgs = sw.condition[1.2e8]
    plain = st.assembly.couple([st.test_inputs[0]], [st.test_inputs[0]]).cond
    assert cond == pytest.approx(np.nanmax(plain), rel=1e-9) and msgs == []
