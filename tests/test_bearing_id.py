"""Bearing identification (hybridfbsm.bearing_id) against independent truths.

- a synthetic assembly whose "test" is the coupled model itself with altered bearing
  stiffnesses and loss factors (recovered to 1e-6), with one direction the test cannot see;
- the low-rank update against recoupling from scratch, and its rank-1 derivatives against
  central finite differences;
- the sample data: the hidden bearing factors of sample_data/assembly_truth.json.
"""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hybridfbsm.bearing_id import (
    ConvergenceWarning,
    IdentifySpec,
    Misfit,
    Parameter,
    identify_bearings,
    parse_identify,
    reduced_model,
)
from hybridfbsm.bearing_id.spec import SETTINGS
from hybridfbsm.coupling import Assembly, Connector, Substructure
from hybridfbsm.dofs import Dof
from hybridfbsm.errors import ConfigError
from hybridfbsm.frf import FRF

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"
FREQ = np.linspace(2.0, 120.0, 400)


def _chain(name, nodes, masses, k_ground, k_link):
    """Masses on X, Y, Z at each node: each axis its own chain (axes never couple), lightly damped."""
    dofs = [Dof(n, a) for n in nodes for a in range(3)]
    n = len(dofs)
    M, K = np.zeros((n, n)), np.zeros((n, n))
    for j, m in enumerate(masses):
        for a in range(3):
            r = 3 * j + a
            M[r, r] = m
            K[r, r] += k_ground[j] * (1 + a * 0.3)
            if j:
                q = 3 * (j - 1) + a
                K[np.ix_([r, q], [r, q])] += k_link * (1 + 0.2 * a) * np.array([[1, -1], [-1, 1]])
    return Substructure.from_matrices(name, M, K, dofs, C=2e-4 * K)  # light stiffness-proportional damping


def _assembly(k1=(2e5, 3e5, 4e5), k2=(5e5, 6e5), eta1=(0.0, 0.0, 0.0), eta2=(0.0, 0.0)):
    hull = _chain("hull", [1, 2], [40.0, 30.0], [4e5, 2e5], 3e5)
    shaft = _chain("shaft", [10, 11], [10.0, 8.0], [0.0, 0.0], 8e5)
    b1 = Connector("b1", ["hull/1:+X", "hull/1:+Y", "hull/1:+Z"], ["shaft/10:+X", "shaft/10:+Y", "shaft/10:+Z"],
                   stiffness=np.array(k1) * (1 + 1j * np.array(eta1)))
    b2 = Connector("b2", ["hull/2:+X", "hull/2:+Y"], ["shaft/11:+X", "shaft/11:+Y"],
                   stiffness=np.array(k2) * (1 + 1j * np.array(eta2)))
    return Assembly([hull, shaft], [b1, b2])


OUTS = ["shaft/10:+X", "shaft/10:+Y", "shaft/11:+X", "shaft/11:+Y", "hull/1:+X", "hull/2:+Y"]
INS = ["shaft/10:+X", "shaft/10:+Y"]  # nothing excites Z: b1 Z is unobservable


def _params(loss=True):
    nominal = {("b1", "X"): 2e5, ("b1", "Y"): 3e5, ("b1", "Z"): 4e5, ("b2", "X"): 5e5, ("b2", "Y"): 6e5}
    rows = {"X": 0, "Y": 1, "Z": 2}
    return [Parameter(b, d, rows[d], k, (k / 10, k * 10), True if loss else None) for (b, d), k in nominal.items()]


def _test_frf(asm, outs=OUTS, ins=INS):
    res = asm.couple(outs, ins, freq=FREQ, diagnostics=False)
    return FRF(FREQ, res.data, [Dof.parse(o) for o in outs], [Dof.parse(i) for i in ins], "receptance")


OUTS_Z, INS_Z = OUTS + ["hull/1:+Z"], INS + ["shaft/10:+Z"]  # every row seen: no zero derivative


TRUE_K1, TRUE_K2 = (2.6e5, 2.1e5, 4e5), (4.0e5, 7.5e5)
TRUE_E1, TRUE_E2 = (0.03, 0.05, 0.0), (0.02, 0.04)


@pytest.fixture(scope="module")
def synthetic():
    """The identification of the synthetic case: the test is the model with altered bearings."""
    test = _test_frf(_assembly(TRUE_K1, TRUE_K2, TRUE_E1, TRUE_E2))
    spec = IdentifySpec(_params(), dict(SETTINGS, min_coherence=0.0, max_pair_misfit=1e9))
    return identify_bearings(_assembly(), OUTS, INS, test, spec, kind="receptance")


def test_synthetic_truth_recovered_to_1e6(synthetic):
    est = {(e.bearing, e.direction): e for e in synthetic.estimates}
    truth = {("b1", "X"): (TRUE_K1[0], TRUE_E1[0]), ("b1", "Y"): (TRUE_K1[1], TRUE_E1[1]),
             ("b2", "X"): (TRUE_K2[0], TRUE_E2[0]), ("b2", "Y"): (TRUE_K2[1], TRUE_E2[1])}
    for key, (k, eta) in truth.items():
        e = est[key]
        assert e.identifiable, e.reason
        assert abs(e.value / k - 1) < 1e-6, (key, e.value, k)
        assert abs(e.loss_factor - eta) < 1e-6, (key, e.loss_factor, eta)
        assert e.ci95_low <= k <= e.ci95_high
    assert synthetic.fits[0].converged
    assert synthetic.fits[0].rms_final < 1e-6 * synthetic.fits[0].rms_nominal


def test_unobservable_direction_flagged(synthetic):
    z = next(e for e in synthetic.estimates if (e.bearing, e.direction) == ("b1", "Z"))
    assert not z.identifiable and z.value is None
    assert "flat" in z.reason
    s = z.summary()
    assert s["identifiable"] is False and s["value"] is None and s["ci95_low"] is None and "reason" in s


def test_low_rank_update_matches_recoupling():
    """The update at any stiffness equals a new coupling from scratch with those stiffnesses."""
    asm = _assembly()
    rows = {"b1": [0, 1, 2], "b2": [0, 1]}
    model, nominal = reduced_model(asm, rows, OUTS, INS, freq=FREQ)
    new = np.array([1.7e5 * (1 + 0.02j), 4.1e5, 3.3e5 * (1 + 0.1j), 9e5, 2e5 * (1 + 0.05j)])
    got = model.evaluate(new)
    ref = _assembly(new[:3].real, new[3:].real, new[:3].imag / new[:3].real, new[3:].imag / new[3:].real)
    want = ref.couple(OUTS, INS, freq=FREQ, diagnostics=False).data
    assert np.max(np.abs(got - want)) < 1e-10 * np.max(np.abs(want))
    assert np.allclose(nominal, [2e5, 3e5, 4e5, 5e5, 6e5])


def test_rank1_derivatives_match_central_differences():
    asm = _assembly()
    model, nominal = reduced_model(asm, {"b1": [0, 1, 2], "b2": [0, 1]}, OUTS_Z, INS_Z, freq=FREQ)
    d = nominal[0] * np.array([1.1, 0.9, 1.0, 1.2, 0.8]) * (1 + 0.03j)
    Y, dY = model.evaluate_with_derivatives(d)
    for j in range(model.k):
        h = 1e-5 * abs(d[j])
        e = np.zeros(model.k)
        e[j] = h
        fd = (model.evaluate(d + e) - model.evaluate(d - e)) / (2 * h)
        assert np.max(np.abs(fd - dY[:, j])) < 1e-6 * np.max(np.abs(dY[:, j])), j
    f, o, i = np.array([3, 100, 399]), np.array([0, 4, 5]), np.array([1, 0, 1])
    Yp, dYp = model.at_points(d, f, o, i)
    assert np.allclose(Yp, Y[f, o, i], rtol=1e-12) and np.allclose(dYp, dY[f, :, o, i], rtol=1e-12)


def test_misfit_jacobian_matches_finite_differences():
    """The Jacobian in log-stiffness and loss factor (chain rule through the weights and the log)."""
    asm = _assembly()
    model, nominal = reduced_model(asm, {"b1": [0, 1, 2], "b2": [0, 1]}, OUTS_Z, INS_Z, freq=FREQ)
    test = _test_frf(_assembly(TRUE_K1, TRUE_K2, TRUE_E1, TRUE_E2), OUTS_Z, INS_Z).data
    rng = np.random.default_rng(3)
    w = rng.uniform(0.5, 2.0, test.shape) * (test != 0)  # uncoupled axes: their exact zeros have no log
    misfit = Misfit(model, nominal, test, w, [True, True, None, 0.02, True])
    p = np.array([0.1, -0.2, 0.05, 0.3, -0.1, 0.02, 0.01, 0.04])
    _, J = misfit.evaluate(p)
    for j in range(len(p)):
        h = 1e-6
        e = np.zeros(len(p))
        e[j] = h
        fd = (misfit.evaluate(p + e)[0] - misfit.evaluate(p - e)[0]) / (2 * h)
        assert np.max(np.abs(fd - J[:, j])) < 1e-6 * np.max(np.abs(J[:, j])), j


def test_no_convergence_warns_with_best_point():
    test = _test_frf(_assembly(TRUE_K1, TRUE_K2, TRUE_E1, TRUE_E2))
    spec = IdentifySpec(_params(), dict(SETTINGS, min_coherence=0.0, max_pair_misfit=1e9, max_iterations=2))
    with pytest.warns(ConvergenceWarning, match=r"did not converge.*best point found: b1 X = "):
        res = identify_bearings(_assembly(), OUTS, INS, test, spec, kind="receptance")
    assert res.warnings and "b1 X" in res.warnings[0]
    assert len(res.summary()["identified"]) == 5


# ----------------------------------------------------------------------------- job tables
@pytest.fixture(scope="module")
def sample_setup():
    from hybridfbsm.pipeline.job import load_job
    from hybridfbsm.pipeline.stages.inputs import read_inputs
    from hybridfbsm.pipeline.stages.setup import setup

    job = load_job(SAMPLE / "shaft_hull_identify_job.toml")
    return job, setup(read_inputs(job))


def _with_identify(job, tables):
    from hybridfbsm.pipeline.job import Job

    return Job(job.path, dict(job.spec, identify=tables))


@pytest.mark.parametrize("table, message", [
    ({"bearing": "aft_bearing", "directions": ["Y"]}, r"bearing 'aft_bearing' is not connected"),
    ({"bearing": "stern_bearing", "directions": ["X"]}, r"direction 'X' is not one of 'stern_bearing'"),
    ({"bearing": "stern_bearing", "directions": ["Y"], "range": [2e7, 5e7]},
     r"range = \[20000000.0, 50000000.0\] N/m excludes the nominal 1.1e\+07 N/m of stern_bearing Y; .*"
     "allow_outside_nominal"),
    ({"bearing": "stern_bearing", "directions": ["Y"], "misfit": "modal"}, r"only 'frf'"),
    ({"bearing": "stern_bearing", "directions": ["Y"], "range": [5e7, 2e7]}, r"0 < low < high"),
    ({"bearing": "stern_bearing", "directions": ["Y"], "orientation_deg": -1}, r"orientation_deg = -1: .*0 to 30"),
    ({"bearing": "stern_bearing", "directions": ["Y"], "instrument_draws": 5}, r"instrument_draws = 5: .*>= 20"),
    ({"bearing": "stern_bearing", "directions": ["Y"], "instrument_seed": -2}, r"instrument_seed = -2"),
])
def test_bad_identify_tables(sample_setup, table, message):
    job, st = sample_setup
    with pytest.raises(ConfigError, match=message) as exc:
        parse_identify(_with_identify(job, [table]), st)
    assert "[[identify]]" in str(exc.value) and str(job.path) in str(exc.value)


def test_without_the_instrument_term_the_summary_says_residual_scatter_only(synthetic):
    """identify_bearings without an InstrumentBootstrap: sandwich intervals, and the summary says so."""
    assert "residual scatter only" in synthetic.summary()["identify"]["ci95"]
    assert all(e.sd_log["instrument"] == 0.0 for e in synthetic.estimates if e.identifiable)


@pytest.mark.parametrize("extra", [{"instrument_draws": 0},
                                   {"orientation_deg": 0, "position_mm": 0, "tilt_deg": 0, "impact_position_mm": 0}])
def test_job_settings_can_switch_the_instrument_term_off(sample_setup, extra):
    """No draws, or every tolerance zero: no bootstrap (the sample run's test covers the default, with it)."""
    from hybridfbsm.pipeline.stages.identify import _instrument

    job, st = sample_setup
    spec = parse_identify(_with_identify(job, [{"bearing": "thrust_bearing", "directions": ["X"], **extra}]), st)
    assert _instrument(type("R", (), {"setup": st})(), spec) is None


def test_range_outside_nominal_allowed_when_said(sample_setup):
    job, st = sample_setup
    spec = parse_identify(_with_identify(job, [{"bearing": "stern_bearing", "directions": ["Y"],
                                                "range": [2e7, 5e7], "allow_outside_nominal": True}]), st)
    assert spec.parameters[0].range == (2e7, 5e7) and spec.parameters[0].nominal == 1.1e7


def test_schema_rejects_unknown_key(tmp_path):
    from hybridfbsm.pipeline.job import load_job

    text = (SAMPLE / "shaft_hull_identify_job.toml").read_text().replace('loss_factor = true\n',
                                                                          'loss_factor = true\nstiff = 1\n', 1)
    job = tmp_path / "job.toml"
    job.write_text(text)
    with pytest.raises(ConfigError, match=r"\[\[identify\]\] #1: unknown keys \['stiff'\]"):
        load_job(job)


# ----------------------------------------------------------------------------- sample data
@pytest.fixture(scope="module")
def sample_run():
    from hybridfbsm.pipeline.runner import run

    return run(SAMPLE / "shaft_hull_identify_job.toml")


def test_sample_bearings_within_3_percent(sample_run):
    truth = json.loads((SAMPLE / "assembly_truth.json").read_text())["bearing_factors"]
    out = sample_run.summary()["identified"]
    assert len(out) == 7
    seen = {(e["bearing"], e["direction"]): e for e in out}
    # the hub inputs are axial (X) and lateral Y: every Y direction and the thrust X are excited
    for key in [("stern_bearing", "Y"), ("intermediate_bearing", "Y"), ("thrust_bearing", "X"),
                ("thrust_bearing", "Y")]:
        e = seen[key]
        assert e["identifiable"], e
        assert abs(e["factor"] / truth[key[0]][key[1]] - 1) < 0.03, (key, e["factor"])
        assert e["ci95_low"] < e["value"] < e["ci95_high"]
        # the interval holds the hidden factor, once the tests' instrument tolerances are in it
        low, high = e["factor_ci95"]
        assert low <= truth[key[0]][key[1]] <= high, (key, e["factor_ci95"])
        assert e["sd_log"]["instrument"] > 0 and e["sd_log"]["residual"] > 0, (key, e["sd_log"])
    assert "parametric bootstrap of 100 draws" in sample_run.summary()["identify"]["ci95"]
    # nothing excites the Z plane (only through weak cross-coupling buried in the sensors' errors)
    for key in [("stern_bearing", "Z"), ("intermediate_bearing", "Z"), ("thrust_bearing", "Z")]:
        e = seen[key]
        assert not e["identifiable"] and e["value"] is None and e["reason"], e
    fit = sample_run.summary()["identify"]["fits"][0]
    assert fit["converged"] and fit["rms_log_misfit_final"] < 0.5 * fit["rms_log_misfit_nominal"]


def test_cli_identify_without_table_is_one_line_error():
    proc = subprocess.run([sys.executable, "-m", "hybridfbsm", "identify", str(SAMPLE / "shaft_hull_job.toml")],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "has no [[identify]] table" in lines[0] and "shaft_hull_job.toml" in lines[0]


def test_bands_give_one_estimate_per_band():
    """Frequency-dependent estimates: each band recovers the (constant) truth on its own lines."""
    spec = IdentifySpec(_params(loss=False), dict(SETTINGS, min_coherence=0.0, max_pair_misfit=1e9,
                                                  bands=[[2.0, 60.0], [60.0, 120.0]]))
    truth = _test_frf(_assembly(TRUE_K1, TRUE_K2))  # loss factors not estimated here: a loss-free truth
    res = identify_bearings(_assembly(), OUTS, INS, truth, spec, kind="receptance")
    assert [f.band_hz for f in res.fits] == [(2.0, 60.0), (60.0, 120.0)]
    rows = res.summary()["identified"]
    assert len(rows) == 10 and {tuple(r["band_hz"]) for r in rows} == {(2.0, 60.0), (60.0, 120.0)}
    for r in rows:
        if r["identifiable"]:
            k = dict(zip("XYZ", TRUE_K1 if r["bearing"] == "b1" else TRUE_K2 + (0.0,), strict=True))[r["direction"]]
            assert abs(r["value"] / k - 1) < 1e-6, r
    assert sum(r["identifiable"] for r in rows) == 8


def test_cli_identify_json_prints_the_estimates():
    proc = subprocess.run([sys.executable, "-m", "hybridfbsm", "identify", str(SAMPLE / "shaft_hull_identify_job.toml"),
                           "--json"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)
    assert [(r["bearing"], r["direction"]) for r in rows] == [
        ("stern_bearing", "Y"), ("stern_bearing", "Z"), ("intermediate_bearing", "Y"), ("intermediate_bearing", "Z"),
        ("thrust_bearing", "X"), ("thrust_bearing", "Y"), ("thrust_bearing", "Z")]
    assert all(set(r) >= {"bearing", "direction", "value", "ci95_low", "ci95_high", "identifiable"} for r in rows)
