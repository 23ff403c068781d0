"""Transfer path analysis (hybridfbsm.tpa): closed forms, Monte Carlo variance, ill-posed lines, the sample's run.

Independent truths: forces put into a random linear system; Monte Carlo draws of the noise; and the sample's
operational run, whose bearing forces come from a direct solve of the monolithic truth model
(sample_data/samplegen/operation.py, kept in sample_data/operational_truth.json).
"""
import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from job_stub import sample_generator

from hybridfbsm.errors import ConfigError, PoorlyPosedWarning
from hybridfbsm.importers import operational as opio
from hybridfbsm.tpa import contributions, fit_sources, force_error, invert, invert_loop

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data"


def _system(n_l=12, n_c=30, n_r=6, seed=0):
    rng = np.random.default_rng(seed)
    H = rng.standard_normal((n_l, n_c, n_r)) + 1j * rng.standard_normal((n_l, n_c, n_r))
    F = rng.standard_normal((n_l, n_r)) + 1j * rng.standard_normal((n_l, n_r))
    return rng, H, F, np.einsum("lcr,lr->lc", H, F)


def _cn(rng, shape):
    return (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) / np.sqrt(2)


def test_exact_forces_and_loop_agree():
    _, H, F, a = _system()
    r = invert(H, a)
    np.testing.assert_allclose(r.forces, F, rtol=0, atol=1e-12)
    np.testing.assert_allclose(invert_loop(H, a), r.forces, atol=1e-12)
    assert r.ratio == 5.0 and r.warnings == [] and np.all(r.residual < 1e-13)
    np.testing.assert_allclose(r.condition, np.linalg.cond(H))


@pytest.mark.parametrize("method,parameter", [("tsvd", "gcv"), ("tikhonov", "gcv"), ("tikhonov", "lcurve"),
                                              ("tikhonov", 1e-6), ("tsvd", 1e-6)])
def test_mild_regularisation_keeps_a_well_posed_answer(method, parameter):
    rng, H, F, a = _system()
    r = invert(H, a + 1e-3 * _cn(rng, a.shape), method=method, parameter=parameter)
    assert np.abs(r.forces - F).max() < 5e-3                       # noise 1e-3 on 30 channels, condition ~3
    assert r.method == method and np.all(r.effective_rank > 5.9)


def test_variance_from_data_and_frfs_against_monte_carlo():
    rng, H, F, a = _system(n_l=3, n_c=14, n_r=4, seed=2)
    a_var = (0.02 * np.abs(a)) ** 2 + 1e-4
    H_var = (0.01 * np.abs(H)) ** 2
    r = invert(H, a, a_var=a_var, H_var=H_var)
    draws_a, draws_h = [], []
    for _ in range(4000):
        draws_a.append(invert(H, a + np.sqrt(a_var) * _cn(rng, a.shape)).forces)
        draws_h.append(invert(H + np.sqrt(H_var) * _cn(rng, H.shape), a).forces)
    for draws, v in ((draws_a, r.var_from_data), (draws_h, r.var_from_frf)):
        emp = np.mean(np.abs(np.array(draws) - F) ** 2, axis=0)
        np.testing.assert_allclose(emp, v, rtol=0.12)                # 4000 draws: about 2.2 % sampling error


def test_too_few_channels_warns_naming_rows():
    _, H, F, a = _system(n_c=7, n_r=6)
    with pytest.warns(PoorlyPosedWarning, match=r"1.2 channels per force row \(6 rows: 91:\+X"):
        invert(H, a, row_names=["91:+X", "91:+Y", "92:+X", "92:+Y", "93:+Z", "93:+X"])


def test_near_singular_line_warns_blows_up_and_regularisation_bounds_it():
    rng, H, F, a = _system(n_l=5, n_c=20, n_r=4, seed=4)
    H[2, :, 3] = H[2, :, 1] + 1e-6 * _cn(rng, 20)                  # rows 2 and 4 nearly the same path on line 3
    a = np.einsum("lcr,lr->lc", H, F)
    noisy = a + 1e-3 * _cn(rng, a.shape)
    names = [f"{rpm} rpm" for rpm in (300, 360, 420, 480, 540)]
    rows = ["91:+X", "91:+Y", "92:+X", "92:+Y"]
    with pytest.warns(PoorlyPosedWarning, match=r"1 of 5 lines \(420 rpm\).*rows 92:\+Y, 91:\+Y"):
        plain = invert(H, noisy, line_names=names, row_names=rows)
    assert np.abs(plain.forces[2]).max() > 50 * np.abs(F).max()    # blows up without regularisation
    # GCV for the truncation, the L-curve for Tikhonov (Tikhonov's GCV curve is flat here: docs/tpa.md), fixed values
    for method, parameter in (("tsvd", "gcv"), ("tikhonov", "lcurve"), ("tsvd", 1e-3), ("tikhonov", 1e-4)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PoorlyPosedWarning)
            reg = invert(H, noisy, method=method, parameter=parameter, line_names=names, row_names=rows)
        assert np.abs(reg.forces[2]).max() < 2 * np.abs(F).max()  # bounded
        # the resolvable combination (rows 2 + 4 together) and the other rows stay right
        np.testing.assert_allclose(reg.forces[2, 1] + reg.forces[2, 3], F[2, 1] + F[2, 3], atol=1e-2)
        np.testing.assert_allclose(reg.forces[2, [0, 2]], F[2, [0, 2]], atol=1e-2)
        np.testing.assert_allclose(reg.forces[[0, 1, 3, 4]], F[[0, 1, 3, 4]], atol=1e-2)


def test_bad_settings():
    _, H, F, a = _system(n_l=2)
    with pytest.raises(ConfigError, match="regularisation 'ridge'"):
        invert(H, a, method="ridge")
    with pytest.raises(ConfigError, match="'aic' is neither"):
        invert(H, a, method="tsvd", parameter="aic")
    with pytest.raises(ConfigError, match="lines, channels"):
        invert(H, a[:, :3])


def test_contributions_and_source_fit():
    rng, H, F, a = _system(n_l=4, n_c=10, n_r=3)
    c = contributions(H, F, a)
    np.testing.assert_allclose(c.synthesis, a, atol=1e-12)
    np.testing.assert_allclose(c.share.sum(-1), 1.0)
    assert np.all(np.abs(np.take_along_axis(c.paths, c.ranking(), -1))[..., 0] >= np.abs(c.paths).max(-1) - 1e-15)
    T = rng.standard_normal((4, 3, 2)) + 1j * rng.standard_normal((4, 3, 2))
    src = rng.standard_normal((4, 2)) + 0j
    got, refit = fit_sources(T, np.einsum("lrs,ls->lr", T, src))
    np.testing.assert_allclose(got, src, atol=1e-12)


# ----------------------------------------------------------------------------- the sample's operational run
@pytest.fixture(scope="module")
def run():
    msd = sample_generator()
    from samplegen import operation

    ctx = msd.setup()
    r = operation.run(ctx)
    fr = r["freq"].ravel()
    cal = np.asarray(ctx["hull"]["cal_out"], float)              # the same sensors measured the FRFs
    H = operation.seat_frf(ctx, r["rows"], fr)
    return {"r": r, "H_plain": H, "H": H * cal[None, :, None], "F": r["forces"].reshape(len(fr), -1), "n": len(fr)}


def test_truth_file_is_the_generators(run):
    t = json.loads((SAMPLE / "operational_truth.json").read_text())
    F = np.array(t["forces_on_hull_N"]["re"]) + 1j * np.array(t["forces_on_hull_N"]["im"])
    np.testing.assert_allclose(F, run["r"]["forces"], atol=1e-5)
    op = opio.read(SAMPLE / "operational.uff")
    assert op.channels.labels == run["r"]["channels"]
    assert (op.spectrum, op.unit, op.axis) == ("order", "g", "order")
    # 1e-7: the truth's solves sum in another order with another BLAS thread count (about 2e-8 seen)
    np.testing.assert_allclose(op.data, run["r"]["measured"], rtol=1e-7, atol=1e-14)


def test_sample_forces_exact_without_noise(run):
    # clean responses (no calibration, no noise) and the exact hull FRFs from the seat centres, no regularisation
    r = invert(run["H_plain"], run["r"]["clean"].reshape(run["n"], -1), max_condition=1e4)
    err, counted = force_error(r.forces, run["F"])
    assert counted.sum() == 3                                      # stern X, intermediate X, thrust axial Z
    assert err[counted].max() < 1e-8, err


def test_sample_forces_within_5_percent_with_noise(run):
    op = opio.read(SAMPLE / "operational.uff")
    a = op.data.reshape(run["n"], -1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PoorlyPosedWarning)      # the 4 Hz line has condition 1.1e3
        r = invert(run["H"], a, a_var=op.variance.reshape(run["n"], -1))
    err, counted = force_error(r.forces, run["F"])
    assert err[counted].max() < 0.05, err
    # the first-order standard deviation describes the actual error (within a factor 2 per counted row)
    actual = np.sqrt(np.mean(np.abs(r.forces - run["F"]) ** 2, axis=0))
    predicted = np.sqrt(r.var_from_data.mean(0))
    assert np.all((predicted[counted] > actual[counted] / 2) & (predicted[counted] < 2 * actual[counted]))


def test_sample_synthesis_and_indicators_within_bands(run):
    op = opio.read(SAMPLE / "operational.uff")
    labels = op.channels.labels
    a, v = op.data.reshape(run["n"], -1), op.variance.reshape(run["n"], -1)
    targets = [labels.index(x) for x in ("1005:+Y", "1015:+X")]
    indicators = [labels.index(x) for x in ("1003:+Y", "1008:+Y", "1018:+X")]
    used = [k for k in range(len(labels)) if k not in targets + indicators]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PoorlyPosedWarning)
        r = invert(run["H"][:, used], a[:, used], a_var=v[:, used])
    for group in (targets, indicators):
        c = contributions(run["H"][:, group], r.forces, a[:, group], force_var=r.variance)
        sigma = np.sqrt(c.variance + v[:, group])
        inside = np.abs(c.synthesis - c.measured) <= 3 * sigma
        assert inside.mean() >= 0.95, inside.mean()
        assert np.median(c.error) < 0.02


def test_batched_decomposition_against_numpy_svd():
    from hybridfbsm.tpa.inversion import GRAM_MAX_CONDITION, _svd

    rng, H, F, a = _system(n_l=3, n_c=20, n_r=5, seed=9)
    for k, cond in enumerate((10.0, 3e3, 1e7)):             # Gram route, Gram near its limit, the SVD fallback
        U, _, Vh = np.linalg.svd(H[k], full_matrices=False)
        H[k] = (U * np.geomspace(1.0, 1.0 / cond, 5)) @ Vh
    U, s, Vh = _svd(H)
    s_ref = np.linalg.svd(H, compute_uv=False)
    np.testing.assert_allclose(s[:, 0], s_ref[:, 0], rtol=1e-13)
    np.testing.assert_allclose(s[:2], s_ref[:2], rtol=1e-16 * 3e3 ** 2 * 10)
    np.testing.assert_allclose(s[2], s_ref[2], rtol=1e-8)  # 1e7 > GRAM_MAX_CONDITION: a true SVD
    assert 1e7 > GRAM_MAX_CONDITION
    np.testing.assert_allclose((U * s[:, None, :]) @ Vh, H, atol=1e-12 * np.abs(H).max())
    np.testing.assert_allclose(U.conj().transpose(0, 2, 1) @ U, np.broadcast_to(np.eye(5), (3, 5, 5)), atol=1e-9)


def test_lcurve_choice_does_not_follow_rounding_noise():
    # lambda far below s_min: the L-curve stands still and its curvature is rounding noise (1/eps); the rule must
    # pick the same corner when the data change at 1e-13
    rng = np.random.default_rng(1)
    n_l, n_c, n_r = 50, 30, 7
    H = rng.standard_normal((n_l, n_c, n_r)) + 1j * rng.standard_normal((n_l, n_c, n_r))
    U, s, Vh = np.linalg.svd(H, full_matrices=False)
    s = s * np.geomspace(1, 1e-6, n_r)[None, :] ** rng.uniform(0, 1, (n_l, 1))   # condition 1 to 1e6
    H = (U * s[:, None, :]) @ Vh
    a = np.einsum("lcr,lr->lc", H, _cn(rng, (n_l, n_r))) + 0.01 * _cn(rng, (n_l, n_c))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PoorlyPosedWarning)
        r1 = invert(H, a, method="tikhonov", parameter="lcurve")
        r2 = invert(H, a * (1 + 1e-13 * _cn(rng, a.shape)), method="tikhonov", parameter="lcurve")
    np.testing.assert_allclose(r2.parameter, r1.parameter, rtol=1e-6)


def test_blocks_of_lines_agree_with_line_by_line():
    from hybridfbsm.tpa.inversion import BLOCK

    rng, H, F, a = _system(n_l=2 * BLOCK + 7, n_c=12, n_r=5, seed=11)     # three blocks, the last one short
    U, s, Vh = np.linalg.svd(H[BLOCK + 3], full_matrices=False)
    H[BLOCK + 3] = (U * np.geomspace(1.0, 1e-7, 5)) @ Vh                # second block: a true SVD (condition 1e7)
    a = np.einsum("lcr,lr->lc", H, F) + 1e-3 * _cn(rng, a.shape)
    H_var, a_var = (0.01 * np.abs(H)) ** 2, np.full(a.shape, 1e-6)
    names = [f"line {k}" for k in range(len(H))]
    kw = dict(method="tsvd", parameter="gcv", keep_pinv=True)
    with pytest.warns(PoorlyPosedWarning, match=rf"1 of {len(H)} lines \(line {BLOCK + 3}\)"):
        r = invert(H, a, H_var=H_var, a_var=a_var, line_names=names, **kw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PoorlyPosedWarning)
        one = [invert(H[k:k + 1], a[k:k + 1], H_var=H_var[k:k + 1], a_var=a_var[k:k + 1], **kw) for k in range(len(H))]
    for name in ("forces", "var_from_frf", "var_from_data", "singular", "parameter", "effective_rank", "pinv"):
        np.testing.assert_allclose(getattr(r, name), np.concatenate([getattr(o, name) for o in one]), rtol=1e-12,
                                   atol=0, err_msg=name)
    assert r.effective_rank[BLOCK + 3] < 5 and r.pinv.shape == (len(H), 5, 12)
