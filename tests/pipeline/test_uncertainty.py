"""The job's [uncertainty] stage and the first-order sampling it uses.

Independent truths: the closed-form first-order variance (linear_variance,
itself checked against a finite-difference Jacobian in test_uncertainty.py)
for the first-order draws; the full Monte Carlo (recoupling per sample)
for the first-order peak and path-share bands; the coherence formula for
the stage's variance; a refused scheduler for the error path.
"""
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parents[1]))
from uncertainty_case import model  # noqa: E402

from hybridfbsm import uncertainty as unc  # noqa: E402
from hybridfbsm.errors import ConfigError, DofMismatchError, FormatError  # noqa: E402
from hybridfbsm.pipeline.job import load_job  # noqa: E402
from hybridfbsm.pipeline.result import JobResult  # noqa: E402
from hybridfbsm.pipeline.runner import STAGES, run_job  # noqa: E402
from hybridfbsm.pipeline.stages import uncertainty as stage_uncertainty  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "sample_data"
OUTS = ("hull/4:+X", "shaft/12:+Z", "hull/4:-Y")
INS = ("shaft/12:+X", "hull/4:+Z")


@pytest.fixture(scope="module")
def synthetic():
    m = model(np.linspace(5.0, 80.0, 60), coherence=0.98)
    return m, unc.frf_variance(m.measured, n_averages=20)


# ------------------------------------------------------------------ first-order draws
def test_first_order_variance_and_draws_equal_the_linearisation(synthetic):
    m, v = synthetic
    lin = unc.linear_variance(m, v, OUTS, INS, kind="accelerance")
    fo = unc.first_order(m, v, OUTS, INS, kind="accelerance")
    assert np.allclose(fo.value, lin.value, rtol=1e-12, atol=0) and np.allclose(fo.variance(), lin.variance, rtol=1e-10)
    draws = np.array(list(fo.samples(4000, seed=3)))
    agr = unc.agreement(lin.std, unc.sample_std(draws), lin.value)
    assert agr["n"] > 100 and agr["max"] < 0.08          # 4000 draws: std scatter ~1.1 %
    # covariance between two outputs is kept (Cholesky of the per-channel covariance, not independent entries)
    d = draws - fo.value
    c = np.mean(d[:, :, 0, 0] * np.conj(d[:, :, 2, 0]), axis=0)
    w00 = np.einsum("fpq,fq->fp", 2 * fo.sigma ** 2, np.abs(fo.right[:, :, 0]) ** 2)
    exact = np.einsum("fp,fp,fp->f", fo.left[:, 0], w00, np.conj(fo.left[:, 2]))
    big = np.abs(exact) > 0.3 * np.sqrt(lin.variance[:, 0, 0] * lin.variance[:, 2, 0])
    assert big.any() and np.allclose(c[big], exact[big], rtol=0.15)


def test_first_order_forces_equal_linear_force_variance(synthetic):
    m, v = synthetic
    lf = unc.linear_force_variance(m, v, INS)
    ff = unc.first_order_forces(m, v, INS)
    assert ff.outputs == lf.outputs and np.allclose(ff.value, lf.value, rtol=1e-12)
    assert np.allclose(ff.variance(), lf.variance, rtol=1e-10)


def test_first_order_share_and_peak_bands_agree_with_monte_carlo(synthetic):
    m, v = synthetic                                        # 3 % noise on every measured entry
    est = unc.PickPeaks("sum", (("refine", "halfpower"),))
    full = unc.peak_bands(m, v, OUTS, INS, 300, seed=1, kind="accelerance", estimator=est, workers=1)
    fo = unc.first_order(m, v, OUTS, INS, kind="accelerance")
    template = m.couple(list(OUTS), list(INS), kind="accelerance")
    first = unc.linear_peak_bands(fo, template, 300, seed=2, estimator=est)
    assert np.allclose(first.frequency, full.frequency)
    ok = np.isfinite(full.frequency_std) & (full.frequency_std > 0)
    assert ok.any()
    ratio = first.frequency_std[ok] / full.frequency_std[ok]
    assert np.all(np.abs(ratio - 1) < 0.3), ratio          # found 1.19, 1.23 (300 samples: scatter ~6 %)
    sb = unc.share_bands(m, v, INS, 300, seed=1, workers=1)
    lb = unc.linear_share_bands(unc.first_order_forces(m, v, INS), 300, seed=2)
    assert np.allclose(lb["shares"], sb["shares"])
    assert np.allclose(lb["share_std"], sb["share_std"], rtol=0.25)  # found ratios 0.89-0.98


# ------------------------------------------------------------------ the stage
def _job_with(tmp_path, table: str, name="job.toml", hull_file=None) -> Path:
    """A copy of the sample job whose [uncertainty] table is ``table``, next to links of the sample files."""
    for p in SAMPLE.iterdir():
        if p.is_file() and p.suffix != ".toml" or p.name == "propeller_shaft.toml":
            (tmp_path / p.name).symlink_to(p)
    text = (SAMPLE / "shaft_hull_job.toml").read_text()
    head, rest = text.split("[uncertainty]", 1)
    rest = rest[rest.index("[[sweep]]"):]
    if hull_file:
        head = head.replace('file = "hull_measured.uff"', f'file = "{hull_file}"')
    path = tmp_path / name
    path.write_text(head + table + "\n\n" + rest)
    return path


@pytest.fixture(scope="module")
def sample_res():
    """The sample job's stages up to the sweeps (the uncertainty stage is run by each test)."""
    job = load_job(SAMPLE / "shaft_hull_job.toml")
    res = JobResult(job)
    for s in STAGES:
        if s.field != "uncertainty":
            setattr(res, s.field, s.run(res))
    return res


def test_sample_job_stage_bands_coverage_and_explained_modes(sample_res):
    u = stage_uncertainty.uncertainty(sample_res)
    # the variance is the coherence formula on the HDF5 coherence, 5 averages
    from hybridfbsm import importers

    h5 = importers.read(SAMPLE / "hull_measured.h5").band(2.0, 250.0)
    g2 = np.maximum(h5.coherence, 1e-3)
    hull = sample_res.inputs.hull_frf
    _, var, text = stage_uncertainty.measured_variance(sample_res, stage_uncertainty.settings(sample_res.job))
    assert text == "coherence, 5 averages"
    assert np.allclose(var, (1 - g2) / (5 * g2) * np.abs(hull.data) ** 2, rtol=1e-6)
    assert u.band.value.shape == sample_res.prediction.frf.shape
    assert np.allclose(u.band.value, np.abs(sample_res.prediction.frf.data), rtol=1e-9)
    # coverage: the fraction of coherent test values inside the band, counted by hand
    test = sample_res.inputs.test_frf
    keep = test.coherence > 0.9
    mag = np.abs(test.data)
    inside = keep & (mag >= u.band.lower) & (mag <= u.band.upper)
    assert u.coverage["n"] == keep.sum() and u.coverage["fraction"] == pytest.approx(inside.sum() / keep.sum())
    # one row per paired mode, errors as the correlation reports them
    table = sample_res.correlation.to_frame()
    assert [m["tag"] for m in u.modes] == list(table["tag"])
    assert any(m["half_width_percent"] is not None for m in u.modes)
    for m in u.modes:
        if m["half_width_percent"] is None:  # no sampled peak near the predicted mode: no band, not explained
            assert not m["explained"] and m["share_explained"] is None
            continue
        assert m["explained"] == (abs(m["error_percent"]) <= m["half_width_percent"])
        assert m["share_explained"] == pytest.approx(min(1, m["half_width_percent"] / abs(m["error_percent"])))
    assert np.allclose(u.shares["shares"].sum(axis=0), 1.0)
    low, high = u.shares["share_band"]
    assert np.all(low <= u.shares["shares"]) and np.all(u.shares["shares"] <= high)
    s = u.summary()["uncertainty"]
    assert abs(s["worst_error_percent"]) == pytest.approx(sample_res.correlation.summary()["max_abs_error_percent"])


def _rejob(job, spec):
    """The job with another spec: a new Job (its settings are parsed when it is read)."""
    from hybridfbsm.pipeline.job import Job

    return Job(job.path, spec)


def test_stage_monte_carlo_prints_progress_and_agrees(sample_res, capsys, monkeypatch):
    spec = dict(sample_res.job.spec)
    spec["uncertainty"] = {**spec["uncertainty"], "method": "both", "n_samples": 40, "workers": 2}
    monkeypatch.setattr(sample_res, "job", _rejob(sample_res.job, spec))  # settings are parsed at read
    u = stage_uncertainty.uncertainty(sample_res)
    err = capsys.readouterr().err
    assert "monte carlo: 40/40 samples" in err
    a = u.mc["agreement"]
    assert a["n"] > 1000 and a["median"] < 0.15          # 40 samples: std scatter ~11 %
    assert 0 <= u.mc["coverage"]["fraction"] <= 1
    assert "monte_carlo" in u.summary()["uncertainty"]


def test_noise_model_variance_from_the_job(sample_res, monkeypatch):
    spec = dict(sample_res.job.spec)
    spec["uncertainty"] = {"enabled": True, "noise": {"relative": 0.02, "floor": 1e-4}}
    monkeypatch.setattr(sample_res, "job", _rejob(sample_res.job, spec))  # settings are parsed at read
    cfg = stage_uncertainty.settings(sample_res.job)
    _, var, text = stage_uncertainty.measured_variance(sample_res, cfg)
    assert np.allclose(var, (0.02 * np.abs(sample_res.inputs.hull_frf.data)) ** 2 + 1e-8)
    assert "noise model" in text


def test_missing_or_bad_coherence_names_the_file(sample_res, monkeypatch):
    spec = dict(sample_res.job.spec)
    spec["uncertainty"] = {"enabled": True, "coherence_weighting": True, "n_averages": 5}
    monkeypatch.setattr(sample_res, "job", _rejob(sample_res.job, spec))  # settings are parsed at read
    cfg = stage_uncertainty.settings(sample_res.job)
    with pytest.raises(FormatError, match=r"hull_measured\.uff.*no coherence"):
        stage_uncertainty.measured_variance(sample_res, cfg)
    hull = sample_res.inputs.hull_frf
    coh = np.full(hull.shape, 0.95)
    coh[7, 3, 2] = 1.5
    bad = SimpleNamespace(job=sample_res.job, inputs=SimpleNamespace(hull_frf=hull.replace(coherence=coh)))
    with pytest.raises(FormatError, match=r"hull_measured\.uff / coherence: coherence 1\.5 of output .* at 3\.75 Hz"):
        stage_uncertainty.measured_variance(bad, cfg)


@pytest.mark.parametrize("table, text", [('method = "exact"', "method = 'exact'"),
                                         ("n_averages = 0", "n_averages"),
                                         ("noise = { relative = 0.01 }\ncoherence_weighting = true\nn_averages = 5",
                                          "not both")])
def test_bad_uncertainty_tables_are_refused(table, text, tmp_path):
    with pytest.raises(ConfigError, match=text):  # when the job is read (Job.settings), before any stage
        load_job(_job_with(tmp_path, "[uncertainty]\n" + table))


def test_unreachable_scheduler_fails_fast_and_writes_nothing(tmp_path):
    job = _job_with(tmp_path, '[uncertainty]\nmethod = "monte_carlo"\nn_averages = 5\n'
                              'coherence_file = "hull_measured.h5"\nscheduler = "tcp://127.0.0.1:9"')
    out = tmp_path / "report"
    res = JobResult(load_job(job))
    k = next(i for i, s in enumerate(STAGES) if s.field == "uncertainty")
    for s in STAGES[:k]:
        setattr(res, s.field, s.run(res))
    t0 = time.perf_counter()
    with pytest.raises(unc.SchedulerError, match="127.0.0.1:9"):
        STAGES[k].run(res)
    assert time.perf_counter() - t0 < 8.0
    with pytest.raises(unc.SchedulerError, match="tcp://127.0.0.1:9"):
        run_job(job, out, progress=False)
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".report")]


def test_peak_and_share_bands_from_one_set_of_draws_equal_the_two_apart(synthetic):
    m, v = synthetic
    est = unc.PickPeaks("sum", (("refine", "halfpower"),))
    fo = unc.first_order(m, v, OUTS, INS, kind="accelerance")
    ff = unc.first_order_forces(m, v, INS)
    template = m.couple(list(OUTS), list(INS), kind="accelerance")
    peaks, shares = unc.linear_peak_and_share_bands(fo, ff, template, 50, seed=4, estimator=est)
    apart_p = unc.linear_peak_bands(fo, template, 50, seed=4, estimator=est)
    apart_s = unc.linear_share_bands(ff, 50, seed=4)
    for name in ("frequency", "damping", "frequency_band", "damping_band", "frequency_std", "damping_std", "found"):
        np.testing.assert_allclose(getattr(peaks, name), getattr(apart_p, name), rtol=1e-12, atol=0)
    for key in apart_s:
        np.testing.assert_allclose(shares[key], apart_s[key], rtol=1e-12, atol=1e-15)
    assert np.all(apart_s["share_std"] > 0) and np.isfinite(apart_p.frequency_std).any()
    # maps of other variances share no draws: sampled apart, still the two functions' results
    other = unc.first_order_forces(m, 2 * v, INS)
    with pytest.raises(DofMismatchError, match="same lines, measured variance"):
        fo.joint(other)
    _, shares2 = unc.linear_peak_and_share_bands(fo, other, template, 50, seed=4, estimator=est)
    np.testing.assert_allclose(shares2["share_std"], unc.linear_share_bands(other, 50, seed=4)["share_std"], rtol=1e-12)


# ------------------------------------------------------------------ ahead, in a figure worker
def _close(a, b, where="summary"):
    """Equal structure, strings and ints; floats to 1e-7 (relative).

    1e-7 as in tests/pipeline/test_runner.py: the BLAS thread count changes the order of sums, and the
    modal figures behind the per-mode bands move by about 1e-9 between one and several threads.
    """
    if isinstance(a, dict):
        assert sorted(a) == sorted(b), where
        for k in a:
            _close(a[k], b[k], f"{where}/{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _close(x, y, f"{where}[{i}]")
    elif isinstance(a, float):
        assert a == pytest.approx(b, rel=1e-7, abs=0.0, nan_ok=True), where
    else:
        assert a == b, where


def test_stage_started_in_a_worker_equals_the_stored_summary(sample_res, monkeypatch):
    import json
    import warnings

    from hybridfbsm.report import _strict, figure_pool

    part = stage_uncertainty._first_order_part

    def warning_part(res, cfg):  # a warning raised in the worker must reach the caller
        warnings.warn("from the worker", UserWarning, stacklevel=1)
        return part(res, cfg)

    monkeypatch.setattr(stage_uncertainty, "_first_order_part", warning_part)
    pool = figure_pool(2)  # forked now: the workers have the patched function
    try:
        future = stage_uncertainty.start(sample_res, pool)
        assert future is not None
        with pytest.warns(UserWarning, match="from the worker"):
            there = stage_uncertainty.finish(sample_res, future)
    finally:
        pool.shutdown()
    # the summary stored from the stage run in its turn (tests/pipeline/test_runner.py compares the whole job's)
    ref = json.loads((ROOT / "tests" / "data" / "sample_summary_reference.json").read_text())["uncertainty"]
    got = json.loads(json.dumps(_strict(there.summary()["uncertainty"]), default=lambda o: o.item()))
    _close(got, ref)
    assert len(got["modes"]) > 5 and got["path_shares"]


def test_stage_not_started_ahead_runs_in_its_turn(sample_res, monkeypatch):
    class NoPool:
        def submit(self, *a):
            raise AssertionError("nothing is to be started")

    spec = dict(sample_res.job.spec)
    spec["uncertainty"] = {**spec["uncertainty"], "method": "both"}      # a Monte Carlo: not ahead
    monkeypatch.setattr(sample_res, "job", _rejob(sample_res.job, spec))  # settings are parsed at read
    assert stage_uncertainty.start(sample_res, NoPool()) is None
    spec["uncertainty"] = {**spec["uncertainty"], "method": "exact"}     # an error: found when the job is read
    with pytest.raises(ConfigError, match="method = 'exact'"):
        _rejob(sample_res.job, spec)
    assert stage_uncertainty.start(sample_res, None) is None
