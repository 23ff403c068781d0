"""Issue 19 (the user contract, round two): job settings and inputs that were ignored, accepted or
reported badly (items 6, 7, 8, 15, 16, the non-bearing parts).

Every bad value is a one-line error naming the file and the table/key (or record, channel and
frequency) at fault; job settings are refused when the job is read, before any input.
"""
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from job_stub import sample_variant as _variant

from hybridfbsm.errors import ConfigError
from hybridfbsm.pipeline.job import load_job
from hybridfbsm.pipeline.result import JobResult
from hybridfbsm.pipeline.stages.inputs import read_inputs
from hybridfbsm.pipeline.stages.predict import predict
from hybridfbsm.pipeline.stages.setup import setup

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"
JOB = SAMPLE / "shaft_hull_job.toml"
ID_JOB = SAMPLE / "shaft_hull_identify_job.toml"


def _refused_at_read(path, words, monkeypatch):
    """load_job raises a one-line ConfigError naming the file and ``words``, reading no input."""
    from hybridfbsm import importers

    def no_read(*a, **k):
        raise AssertionError("an input was read")

    monkeypatch.setattr(importers, "read", no_read)
    with pytest.raises(ConfigError, match=re.escape(str(path)) + ".*" + words) as info:
        load_job(path)
    assert "\n" not in str(info.value)
    return str(info.value)


def _cli(*args, cwd=ROOT):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}  # the worktree's package, from any folder
    return subprocess.run([sys.executable, "-m", "hybridfbsm", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=300)


# ----------------------------------------------------------------------------- settings refused at job read
@pytest.mark.parametrize("old,new,words", [
    # item 6: two inputs of one name would leave one input's results out
    ('"1:+Y" = "lateral"', '"1:+Y" = "longitudinal"',
     r"\[test\] input_names: '1:\+Y' and '1:\+X' are both named 'longitudinal'"),
    # item 7: a left-handed hull frame, a negative reliability threshold
    ('frame = { x = "+Y", y = "+Z" }', 'frame = { x = "+Y", y = "+Z", z = "-X" }',
     r"\[hull\] frame = .* is left-handed \(det = -1"),
    ("[uncertainty]", "[reliability]\nnsr_max = -1\n\n[uncertainty]", r"\[reliability\] nsr_max = -1: expected"),
    # item 15: a negative seed raised from a worker, after computing
    ("seed = 0", "seed = -5", r"\[uncertainty\] seed = -5: expected an integer >= 0"),
    ("n_samples = 60", "n_samples = 1", r"\[uncertainty\] n_samples = 1: expected"),
    ("[peaks]", '[modal]\nweighting = "rmss"\n\n[peaks]', r"\[modal\] weighting = 'rmss'"),
    ("[peaks]", "[modal]\nclose = nan\n\n[peaks]", r"\[modal\] close = nan"),
    # item 16: an empty sensor list; a direction swept twice (was np.int64(1), after the stages)
    ("sensors = [101, 102, 103]", "sensors = []",
     r"\[\[hull.virtual_points\]\] #1 \('stern seat'\): sensors = \[\]: the sensors list is empty"),
    ('directions = ["Y", "Z"]', 'directions = ["Y", "y"]',
     r"\[\[sweep\]\] #2 directions = \['Y', 'y'\]: Y given twice"),
])
def test_bad_stage_settings_are_refused_when_the_job_is_read(tmp_path, monkeypatch, old, new, words):
    msg = _refused_at_read(_variant(tmp_path, old, new), words, monkeypatch)
    assert "np." not in msg


@pytest.mark.parametrize("old,new,words", [
    ("loss_factor = true\n\n[[identify]]\nbearing = \"intermediate_bearing\"",
     "loss_factor = true\nbands = [[20.0, 400.0]]\n\n[[identify]]\nbearing = \"intermediate_bearing\"",
     r"\[\[identify\]\] bands: \[20, 400\] Hz lies beyond the job's data, \[band\] 2-250 Hz"),
    ("loss_factor = true\n\n[[identify]]\nbearing = \"intermediate_bearing\"",
     "loss_factor = true\nbands = [[20.0, inf]]\n\n[[identify]]\nbearing = \"intermediate_bearing\"",
     r"bands = \[\[20.0, inf\]\]: expected"),
    ("loss_factor = true\n\n[[identify]]\nbearing = \"intermediate_bearing\"",
     "loss_factor = true\nblock_hz = -1\n\n[[identify]]\nbearing = \"intermediate_bearing\"",
     r"\[\[identify\]\] #1: block_hz = -1: expected"),
])
def test_identification_bands_beyond_the_data_are_refused(tmp_path, monkeypatch, old, new, words):
    _refused_at_read(_variant(tmp_path, old, new, job=ID_JOB), words, monkeypatch)


def test_a_band_between_two_lines_names_the_band_and_the_data(tmp_path, monkeypatch):
    """A band inside the job's band that holds no test line: was ZeroDivisionError in bearing_id/estimate.py."""
    from hybridfbsm.bearing_id import estimate

    nxt = "\n\n[[identify]]\nbearing = \"intermediate_bearing\""
    path = _variant(tmp_path, "loss_factor = true" + nxt, "loss_factor = true\nbands = [[100.01, 100.02]]" + nxt,
                    job=ID_JOB)
    job = load_job(path)
    res = JobResult(job, "test")
    res.inputs = read_inputs(job)
    res.setup = setup(res.inputs)
    monkeypatch.setattr(estimate, "_fit_band", lambda *a, **k: pytest.fail("fitted a band without lines"))
    from hybridfbsm.pipeline.stages.identify import identify

    with pytest.raises(ConfigError, match=re.escape(str(path)) + r".*bands: \[100.01, 100.02\] Hz holds no line of "
                       r"the test data \(2-250 Hz"):
        identify(res)


def test_a_virtual_point_centre_typo_names_the_point_and_the_distance(tmp_path):
    path = _variant(tmp_path, "centre = [0.0, -0.25, 0.83]", "centre = [0.0, -0.25, 83.0]")
    with pytest.raises(ConfigError, match=re.escape(str(path)) + r": \[\[hull.virtual_points\]\] #1 \('stern seat'\): "
                       r"centre = \[0.0, -0.25, 83.0\] m is 82.1 m from its channels") as info:
        read_inputs(load_job(path))
    assert "\n" not in str(info.value)


# ----------------------------------------------------------------------------- item 7: n_samples of "linear"
def test_n_samples_sets_the_draws_of_a_linear_job(monkeypatch):
    """``n_samples`` reaches the first-order peak and share bands (60 draws were fixed in the code)."""
    from hybridfbsm import uncertainty
    from hybridfbsm.pipeline.stages import uncertainty as stage_uncertainty

    seen = []
    real = uncertainty.linear_peak_and_share_bands

    def spy(first, ff, template, n, seed, **kw):
        seen.append(n)
        raise _Stop

    class _Stop(Exception):
        pass

    monkeypatch.setattr(uncertainty, "linear_peak_and_share_bands", spy)
    job = load_job(JOB)
    res = JobResult(job, "test")
    res.inputs = read_inputs(job)
    res.setup = setup(res.inputs)
    res.prediction = predict(res)
    from hybridfbsm.pipeline.job import Job

    for n in (17, 60):  # the settings are parsed when the job is read: a changed table is a new Job
        job = Job(job.path, {**job.spec, "uncertainty": {**job.spec["uncertainty"], "n_samples": n}})
        with pytest.raises(_Stop):
            stage_uncertainty._first_order_part(res, stage_uncertainty.settings(job))
    assert seen == [17, 60] and real is not spy
    job = Job(job.path, {**job.spec, "uncertainty": {k: v for k, v in job.spec["uncertainty"].items()
                                                      if k != "n_samples"}})
    assert stage_uncertainty.settings(job)["n_samples"] == stage_uncertainty.N_FIRST_ORDER  # linear default


# ----------------------------------------------------------------------------- the job file itself
def test_a_byte_order_mark_is_accepted(tmp_path):
    path = _variant(tmp_path)
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    assert load_job(path).spec["band"]["f_max"] == 250.0


@pytest.mark.parametrize("content,words", [
    ('title = "caf\xe9"\n'.encode("latin-1"),
     r": line 1 is not UTF-8 \(byte 12: b'\\xe9'\): save the job file as UTF-8"),
    (b"\x7fELF\x02\x01\x01\x00\x00\x00\xd0\x00\xff", r": a binary file, not a TOML job file"),
])
def test_a_job_that_is_not_utf8_text_is_one_line(tmp_path, content, words):
    path = tmp_path / "job.toml"
    path.write_bytes(content)
    r = _cli("run", path, "--out", tmp_path / "r")
    assert r.returncode == 2 and re.fullmatch("hybridfbsm run: " + re.escape(str(path)) + words + r".*\n", r.stderr), \
        r.stderr


def test_a_missing_input_is_not_reported_under_out(tmp_path):
    path = _variant(tmp_path, 'frf = "assembly_test.uff"', 'frf = "no_such_test.uff"')
    r = _cli("run", path, "--out", tmp_path / "r", "--quiet")
    assert r.returncode == 2
    assert "--out" not in r.stderr and re.search(r"\[test\] frf = 'no_such_test.uff': no such file", r.stderr), \
        r.stderr


# ----------------------------------------------------------------------------- the second trial's tracebacks
@pytest.mark.parametrize("old,new,words", [
    ('name = "intermediate seat"', 'name = "stern seat"', r"name = 'stern seat' is also the name of #1"),
    ("node = 92", "node = 91", r"node = 91 is also the node of #1"),
])
def test_two_virtual_points_may_not_share_a_name_or_node(tmp_path, old, new, words):
    text = (SAMPLE / "shaft_hull_job.toml").read_text()
    assert old in text
    path = tmp_path / "job.toml"
    path.write_text(text.replace(old, new))
    with pytest.raises(ConfigError, match=words):
        load_job(path)
