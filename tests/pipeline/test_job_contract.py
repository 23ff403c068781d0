"""Issue 9, job side: every bad job value gives a one-line error naming the job file and key;
the report folder keeps what the report did not write; prediction-only jobs; layout names;
sweep tracking independent of the sampling."""
import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from job_stub import JobStub, two_dof_setup
from job_stub import sample_variant as _variant

from hybridfbsm import ConfigError, DofMismatchError
from hybridfbsm.dofs import Dof
from hybridfbsm.errors import KeptFilesWarning
from hybridfbsm.pipeline import runner
from hybridfbsm.pipeline.job import load_job
from hybridfbsm.pipeline.runner import run, run_job
from hybridfbsm.pipeline.stages.inputs import read_inputs
from hybridfbsm.pipeline.stages.setup import _shaft_dof, setup
from hybridfbsm.pipeline.stages.sweeps import sweep_study
from hybridfbsm.report import MANIFEST, Report, check_target

SAMPLE = Path(__file__).resolve().parents[2] / "sample_data"
JOB = SAMPLE / "shaft_hull_job.toml"


# ----------------------------------------------------------------------------- item 1: manifest
def _written_report(tmp_path):
    rep = Report("t")
    rep.text("x")
    return rep.write(tmp_path / "keep", workers=1).parent


def test_a_rerun_replaces_only_what_the_report_wrote(tmp_path):
    out = _written_report(tmp_path)
    listed = json.loads((out / MANIFEST).read_text())["files"]
    assert "report.html" in listed and "summary.json" in listed
    assert check_target(out) == out                     # an untouched report may be replaced
    for sub in ("figures", "tables"):
        mine = out / sub / "mine.png"
        mine.write_text("keep me")
        with pytest.raises(ConfigError, match=f"'{sub}/mine.png' was not written by the report"):
            check_target(out)
        # at the write (after computing) the report is written and the file kept beside it, not lost
        with pytest.warns(KeptFilesWarning, match=f"'{sub}/mine.png' .not written by the report.; kept in"):
            Report("t").write(out, workers=1)
        assert not mine.exists()
        assert [p.read_text() for p in out.parent.glob(f"{out.name}.kept*/{sub}/mine.png")] == ["keep me"]
    (out / "summary.json").write_text('{"edited": 1}')              # a report file changed by hand
    with pytest.raises(ConfigError, match="'summary.json' was changed"):
        check_target(out)


def test_a_folder_without_manifest_is_refused_unless_empty(tmp_path):
    (tmp_path / "empty").mkdir()
    assert check_target(tmp_path / "empty")
    legacy = tmp_path / "legacy"
    (legacy / "figures").mkdir(parents=True)
    (legacy / "report.html").write_text("")
    with pytest.raises(ConfigError, match="not a hybridfbsm report"):
        check_target(legacy)


def test_an_unwritable_out_is_refused_before_any_input_is_read(tmp_path, monkeypatch):
    blocker = tmp_path / "somefile.txt"
    blocker.write_text("x")
    monkeypatch.setattr(runner, "read_inputs", lambda job: pytest.fail("inputs read"))
    job = _variant(tmp_path)
    with pytest.raises(ConfigError, match=re.escape(f"{job}: --out: ") + ".*somefile.txt is a file"):
        run_job(job, blocker / "sub", progress=False)
    with pytest.raises(ConfigError, match=r"\[output\] folder"):
        run_job(_variant(tmp_path, 'folder = "report"', 'folder = "somefile.txt/sub"'), progress=False)


# ----------------------------------------------------------------------------- item 19: default folder
def test_the_default_report_folder_is_relative_to_the_job_file(tmp_path, monkeypatch):
    (tmp_path / "jobs").mkdir()
    job = load_job(_variant(tmp_path / "jobs"))
    monkeypatch.chdir(tmp_path)
    assert job.report_folder() == (tmp_path / "jobs" / "report").resolve()
    assert job.report_folder("here") == (tmp_path / "here").resolve()     # --out: the current folder


# ----------------------------------------------------------------------------- items 3, 4, 5, 9: values
@pytest.mark.parametrize("old,new,words", [
    ("centre = [0.0, -0.25, 0.83]", "centre = [0.0, -0.25]", r"\[\[hull.virtual_points\]\] #1 centre"),
    ("centre = [0.0, -0.25, 0.83]", "centre = [0.0, -0.25, 0.83, 1.0]", r"#1 centre = .*three numbers"),
    ("centre = [0.0, -0.25, 0.83]", 'centre = ["0", "a", "b"]', r"#1 centre = \['0', 'a', 'b'\]"),
    ('title = "Propeller shaft on the hull: hybrid FBS prediction against the assembly test"', "title = 5",
     r"title = 5 has the wrong type"),
    ("sensors = [101, 102, 103]", "sensors = [101.5, 102, 103]", r"#1 sensors = \[101.5"),
    ("range = [1e7, 1e9]", "range = [1e9, 1e7]", r"\[\[sweep\]\] #1 range = \[1000000000.0, 10000000.0\]"),
    ("hull_nodes = [1000, 1999]", "hull_nodes = [1999, 1000]", r"\[test\] hull_nodes = \[1999, 1000\]: .*lo <= hi"),
    ("mac_min = 0.6", "mac_min = 1.6", r"\[peaks\] mac_min = 1.6: expected a MAC value in \[0, 1\]"),
    ('directions = ["X"]', 'directions = ["Q"]', r"\[\[sweep\]\] #1 directions"),
    ("f_max = 250.0", "f_max = 1.0", r"\[band\] f_max = 1.0 must be above"),
])
def test_bad_values_name_the_job_file_table_and_key(tmp_path, old, new, words):
    path = _variant(tmp_path, old, new)
    with pytest.raises(ConfigError, match=re.escape(str(path)) + ".*" + words) as info:
        load_job(path)
    assert "\n" not in str(info.value)


def test_an_input_name_that_is_not_a_test_input_is_named(tmp_path):
    path = _variant(tmp_path, '"1:+Y" = "lateral"', '"1:+Y" = "lateral", "2:+Z" = "vertical"')
    job = load_job(path)
    with pytest.raises(ConfigError, match=re.escape(str(path)) + r": \[test\] input_names: '2:\+Z' is not an "
                       r"input of the test file assembly_test.uff; its inputs are \['1:\+X', '1:\+Y'\]"):
        setup(read_inputs(job))


def test_an_unknown_shaft_dof_of_a_sweep_names_job_and_key(tmp_path):
    path = _variant(tmp_path, '"shaft/15:+X"', '"shaft/999:+X"')
    with pytest.raises(DofMismatchError, match=re.escape(str(path)) + r".*\[\[sweep\]\] #1 outputs: 'shaft/999"):
        setup(read_inputs(load_job(path)))


# ----------------------------------------------------------------------------- item 10: unconnected bearing
def test_a_bearing_left_without_connection_is_stated(tmp_path):
    path = _variant(tmp_path, '[[connection]]\nbearing = "intermediate_bearing"\nhull_node = 92\n', "")
    path.write_text(path.read_text().replace('bearing = "stern_bearing"\ndirections = ["Y", "Z"]',
                                             'bearing = "thrust_bearing"\ndirections = ["Y"]'))
    job = load_job(path)
    with pytest.warns(UserWarning, match="intermediate_bearing .*no \\[\\[connection\\]\\]: left free"):
        st = setup(read_inputs(job))
    assert len(st.notes) == 1 and str(path) in st.notes[0]


# ----------------------------------------------------------------------------- item 11: layout names
def test_layout_names_address_the_right_dof_after_a_renumbering(tmp_path):
    """A layout point added ahead of the bearings renumbers them; a named DOF follows, a stale number is flagged."""
    text = (SAMPLE / "propeller_shaft.toml").read_text()
    assert "rigid_coupling = 2.935" in text
    renum = text.replace("[propeller]", "[layout.points]\nsensor_ring = 0.2\n\n[propeller]", 1)
    (tmp_path / "shaft.toml").write_text(renum)
    path = _variant(tmp_path, '"shaft/15:+X"', '"shaft/stern_bearing:+X"')
    path.write_text(path.read_text().replace(f'"{(SAMPLE / "propeller_shaft.toml").as_posix()}"', '"shaft.toml"'))
    job = load_job(path)
    from hybridfbsm import shaftline

    model = shaftline.build(shaftline.load_config(tmp_path / "shaft.toml"), bearings="free")
    old = shaftline.build(shaftline.load_config(SAMPLE / "propeller_shaft.toml"), bearings="free")
    assert model.named_nodes["stern_bearing"] != old.named_nodes["stern_bearing"]   # renumbered
    d = _shaft_dof(job, model, "shaft/stern_bearing:+X", "[[sweep]] #1 outputs")
    assert d == Dof(model.named_nodes["stern_bearing"], 0, 1, "shaft")
    # the sample test file still carries the old node numbers, with coordinates: flagged, naming the channel
    with pytest.raises(DofMismatchError, match=r"assembly_test.uff: channel \d+:\+\w+ lies at .* a stale node"):
        read_inputs(job)


# ----------------------------------------------------------------------------- item 18: prediction only
def test_a_prediction_only_job_runs_every_stage_and_renders(tmp_path):
    text = _variant(tmp_path).read_text()
    start, end = text.index("[test]"), text.index("[peaks]")
    text = text[:start] + ('[prediction]\ninputs = ["propeller:+X", "propeller:+Y"]\n'
                           'input_names = { "propeller:+X" = "longitudinal", "propeller:+Y" = "lateral" }\n\n') \
        + text[end:]
    path = tmp_path / "predict.toml"
    path.write_text(text)
    res = run(path)
    assert res.inputs.test_frf is None and res.correlation is None
    assert len(res.peaks.predicted) > 3 and len(res.peaks.test) == 0
    assert res.load_paths.inputs == ["longitudinal", "lateral"] and len(res.sweeps) == 2
    s = res.summary()
    assert "paired_modes" not in s and s["dominant_path"]["longitudinal"] == "thrust_bearing:X"
    from hybridfbsm.report import render

    html = render(res, tmp_path / "out", workers=1)
    assert "without a test" in html.read_text()


def test_a_prediction_only_job_with_a_lateral_input_alone_renders(tmp_path):
    """The substructure figure shows the shaft at the job's own inputs (it named shaft/1:+X, not in the model's
    FRFs when the job asks only for +Y, and the report crashed)."""
    text = _variant(tmp_path).read_text()
    start, end = text.index("[test]"), text.index("[peaks]")
    text = text[:start] + '[prediction]\ninputs = ["propeller:+Y"]\n\n' + text[end:]
    text = text[:text.index("[[sweep]]")]  # the sample's sweeps name the longitudinal input
    path = tmp_path / "predict_y.toml"
    path.write_text(text)
    res = run(path)
    from hybridfbsm.report import render
    from hybridfbsm.report.sections.setup import _shaft_driving_points

    assert [d.full_label for d in _shaft_driving_points(res.setup)] == [res.setup.test_inputs[0].full_label]
    html = render(res, tmp_path / "out", workers=1)
    assert "without a test" in html.read_text()


# ----------------------------------------------------------------------------- item 12: tracking
def _two_dof_setup():
    return two_dof_setup(np.linspace(2.0, 250.0, 5000))


_Job = JobStub


def _ends(sw):
    return sorted((t.start, t.end) for t in sw.followed())


def test_two_dof_sweep_tracks_do_not_depend_on_the_sampling():
    st, d_in = _two_dof_setup()
    got = {}
    for n in (9, 13, 25):
        job = _Job({"sweep": [{"bearing": "b", "directions": ["X"], "range": [1e5, 1e7], "n": n,
                               "outputs": ["hull/1:+X", "shaft/2:+X"]}]})
        got[n] = _ends(sweep_study(st, job, 0, {"longitudinal": d_in}))
    assert len(got[9]) == 2
    for n in (13, 25):
        np.testing.assert_allclose(got[n], got[9], rtol=0.02)


@pytest.fixture(scope="module")
def sample_setup():
    job = load_job(JOB)
    st = setup(read_inputs(job))
    return job, st


def test_the_thrust_sweep_gives_the_same_tracks_at_9_13_and_25_values(sample_setup):
    job, st = sample_setup
    by = {"longitudinal": st.test_inputs[0]}
    got, parsed = {}, job.settings
    for n in (9, 13, 25):
        job.settings = replace(parsed, sweep=(replace(parsed.sweep[0], n=n), *parsed.sweep[1:]))
        sw = sweep_study(st, job, 0, by)
        got[n] = _ends(sw)
        assert len(sw.peaks) == len(sw.values) and all(len(p) for p in sw.peaks)   # per-value peaks kept
        assert n <= len(sw.values) <= n + len(parsed.sweep[0].also)               # the settings' n was used
    job.settings = parsed
    assert len(got[9]) == len(got[13]) == len(got[25]) == 4
    for n in (13, 25):
        np.testing.assert_allclose(got[n], got[9], rtol=0.05)
    swept = [t for t in got[9] if t[1] / t[0] > 2]      # the thrust-axial shaft mode, followed end to end
    assert len(swept) == 1 and swept[0][0] == pytest.approx(35.5, abs=0.5) and swept[0][1] == pytest.approx(103, abs=1)
