"""The [tpa] job stage, `hybridfbsm tpa` and the report section.

Independent truths: operational responses made from the job's own seat FRFs and the coupled model's load
paths for known hub forces (the stage must return those forces and hub forces to 1e-8), and the sample's
operational run against the monolithic truth (sample_data/operational_truth.json).
"""
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from hybridfbsm.cli import main
from hybridfbsm.errors import ConfigError, DofMismatchError, FormatError, PoorlyPosedWarning
from hybridfbsm.importers import operational as opio
from hybridfbsm.pipeline.job import load_job
from hybridfbsm.pipeline.result import JobResult
from hybridfbsm.pipeline.runner import run_job
from hybridfbsm.pipeline.stages import tpa
from hybridfbsm.pipeline.stages.inputs import read_inputs
from hybridfbsm.pipeline.stages.load_paths import load_paths
from hybridfbsm.pipeline.stages.setup import setup
from hybridfbsm.tpa import force_error

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data"
JOB = SAMPLE / "shaft_hull_tpa_job.toml"


@pytest.fixture(scope="module")
def base():
    job = load_job(JOB)
    res = JobResult(job)
    res.inputs = read_inputs(job)
    res.setup = setup(res.inputs)
    res.load_paths = load_paths(res)
    return res


def _with(res, **tpa_keys):
    from hybridfbsm.pipeline.job import Job

    # the settings are parsed when the job is read: a changed table is a new Job
    res.job = Job(res.job.path, {**res.job.spec, "tpa": dict(load_job(JOB).spec["tpa"], **tpa_keys)})
    return res


def test_stage_recovers_forces_and_hub_forces_of_a_consistent_run(base, tmp_path):
    # operational data made from the job's own seat FRFs, for the bearing forces of known hub forces
    res = _with(base)
    vp, _ = tpa._frf_at_seats(res, tpa.settings(res.job))
    rows, names = tpa._rows(res)
    op = opio.read(SAMPLE / "operational.uff")
    f = op.freq_hz.ravel()
    T = np.stack([-res.load_paths.forces[n] for n in names], axis=1)
    T = tpa._at_lines(f, res.load_paths.freq, T, "test")
    rng = np.random.default_rng(7)
    hub = (rng.standard_normal((len(f), 2)) + 1j * rng.standard_normal((len(f), 2))) * 1e3
    F = np.einsum("lrs,ls->lr", T, hub)
    io, so = vp.outputs.locate(op.channels)
    ii, si = vp.inputs.locate(rows)
    H = tpa._at_lines(f, vp.freq, vp.data[:, io][:, :, ii] * so[None, :, None] * si[None, None, :], "test")
    a = np.einsum("lcr,lr->lc", H, F).reshape(op.data.shape)
    path = tmp_path / "consistent.h5"
    opio.write(opio.OperationalData(op.speeds_rpm, "order", op.x, op.channels, a, unit="g"), path)
    res = _with(base, operational=str(path), regularisation="none")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = tpa.run(res)
    np.testing.assert_allclose(out.inversion.forces, F, rtol=0, atol=1e-8 * np.abs(F).max())
    np.testing.assert_allclose(out.forward["hub"], hub, rtol=0, atol=1e-8 * np.abs(hub).max())
    assert out.forward["error"].max() < 1e-8
    np.testing.assert_allclose(out.targets_c.synthesis, out.targets_c.measured, atol=1e-10)
    assert np.median(out.indicators_c.error) < 1e-10
    assert out.rows == ["91:+X", "91:+Y", "92:+X", "92:+Y", "93:+Z", "93:+X", "93:+Y"]


def test_sample_job_against_the_truth(base):
    res = _with(base)
    out = tpa.run(res)
    truth = json.loads((SAMPLE / "operational_truth.json").read_text())
    F = (np.array(truth["forces_on_hull_N"]["re"]) + 1j * np.array(truth["forces_on_hull_N"]["im"]))
    err, counted = force_error(out.inversion.forces, F.reshape(len(out.freq), -1))
    assert [out.rows[k] for k in np.flatnonzero(counted)] == ["91:+X", "92:+X", "93:+Z"]
    # measured FRFs (5-hit H1, instrument errors, rigid virtual points on flexible seats): docs/tpa.md
    assert err[0] < 0.08 and err[2] < 0.35 and err[4] < 0.35, err
    hub = np.array(truth["hub_forces_N"]["re"]) + 1j * np.array(truth["hub_forces_N"]["im"])
    hub = hub.reshape(len(out.freq), 2)
    big = np.abs(hub) > 0.3 * np.abs(hub).max(0)
    rel = np.abs(out.forward["hub"] - hub)[big] / np.abs(hub)[big]
    assert np.median(rel) < 0.2, np.median(rel)                     # the forward fit finds the stated excitation
    s = out.summary()["tpa"]
    assert s["lines"] == 32 and s["channels"] == 44 and s["dominant_path"]["1010:+Z"] == "93:+Z"
    assert max(s["indicator_error_median"].values()) < 0.15
    frame = out.to_frame()
    assert len(frame) == 32 * 2 * 7
    sums = frame.groupby(["speed_rpm", "order", "target"]).apply(
        lambda g: abs(complex(g.re.sum(), g.im.sum())) - g.synthesis_magnitude.iloc[0], include_groups=False)
    assert np.abs(sums).max() < 1e-12


def test_autopower_and_bad_settings_are_refused(base, tmp_path):
    op = opio.read(SAMPLE / "operational.uff")
    p = tmp_path / "auto.csv"
    opio.write(opio.OperationalData(op.speeds_rpm, "order", op.x, op.channels, np.abs(op.data) ** 2,
                                    spectrum="autopower"), p, unit="g")
    with pytest.raises(FormatError, match="phase reference"):
        tpa.run(_with(base, operational=str(p)))
    with pytest.raises(ConfigError, match="regularisation = 'ridge'"):
        tpa.run(_with(base, regularisation="ridge"))
    with pytest.raises(ConfigError, match="parameter = 'aic'"):
        tpa.run(_with(base, parameter="aic"))
    with pytest.raises(ConfigError, match="also targets or indicators"):
        tpa.run(_with(base, channels=["1015:+X", "1011:+X"]))
    with pytest.raises(DofMismatchError, match="target '1099:\\+Y' is not a channel"):
        tpa.run(_with(base, targets=["1099:+Y"]))
    _with(base)


def test_too_few_channels_in_the_job_warns(base):
    res = _with(base, channels=["1011:+X", "1013:-X", "1014:+X", "1016:+X", "1017:-X", "1019:+X", "1020:+X",
                                "1002:+Y", "1004:+Y"])
    with pytest.warns(PoorlyPosedWarning) as rec:
        out = tpa.run(res)
    msgs = [str(w.message) for w in rec]
    assert any("1.3 channels per force row (7 rows: 91:+X (stern_bearing:Y)" in m for m in msgs), msgs
    # the ill-conditioned lines are named, and the rows the channels cannot tell apart
    assert any("condition number above 1000 on" in m and "300 rpm, order 10 (50 Hz)" in m
               and "92:+Y (intermediate_bearing:Z)" in m for m in msgs), msgs
    assert out.inversion.warnings == msgs
    assert out.inversion.ratio == pytest.approx(9 / 7)
    _with(base)


def test_cli_and_report(tmp_path, capsys):
    assert main(["tpa", str(JOB)]) == 0
    text = capsys.readouterr().out
    assert "32 lines (8 speeds x 4 orders), 44 channels for 7 force rows" in text and "thrust_bearing:X" in text
    assert main(["tpa", str(JOB), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["rows"][0] == "91:+X"
    assert main(["tpa", str(SAMPLE / "shaft_hull_job.toml")]) == 2
    assert "has no [tpa] table" in capsys.readouterr().err
    out = run_job(JOB, out_dir=tmp_path / "rep", progress=False).parent
    html = (out / "report.html").read_text()
    assert "Transfer path analysis" in html and "tpa_contributions_0" in html
    assert (out / "figures" / "tpa_contributions_0.png").stat().st_size > 10_000
    table = (out / "tables" / "tpa_contributions.csv").read_text().splitlines()
    assert table[0].startswith("speed_rpm,order,freq_hz,target,path,bearing,re,im,magnitude,share,rank")
    assert json.loads((out / "summary.json").read_text())["tpa"]["lines"] == 32
