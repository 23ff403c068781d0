"""Estimate bearing stiffnesses (and loss factors) from the assembly test.

:func:`identify_bearings` frees the named connector rows once
(:func:`.update.reduced_model`), screens the test's output/input pairs,
fits per band and decides per direction whether the test sees it.
"""
from __future__ import annotations

import time
import warnings

import numpy as np

from ..errors import ConvergenceWarning, GridError
from ..frf import FRF
from .fit import Misfit, fit, weights
from .modelform import ShaftTolerance
from .result import BandFit, Estimate, IdentifyResult
from .update import reduced_model

__all__ = ["ConvergenceWarning", "identify_bearings", "Z95", "LOSS_BOUNDS"]

#: two-sided 95 % normal quantile
Z95 = 1.959963984540054
#: bounds of an estimated loss factor
LOSS_BOUNDS = (0.0, 0.5)
#: a column of the Jacobian below this share of the largest: the misfit is flat in that parameter
FLAT = 1e-3
#: rounds of fit -> verdict -> refit without the unidentifiable directions
MAX_ROUNDS = 4


def _ordered(spec) -> list:
    """Parameters in the row order of :attr:`IdentifySpec.rows` (grouped by bearing)."""
    return [p for name in spec.rows for p in spec.parameters if p.bearing == name]


def _test_receptance(test_frf: FRF, freq: np.ndarray) -> FRF:
    if len(test_frf.freq) != len(freq) or not np.allclose(test_frf.freq, freq, rtol=1e-9):
        raise GridError(f"{test_frf.source or 'test FRF'}: its {len(test_frf.freq)} lines do not match the coupling "
                        f"grid ({len(freq)} lines); identification compares line by line")
    return test_frf.to_kind("receptance")


def _screen(model, nominal, test: FRF, w: np.ndarray, max_pair_misfit: float):
    """Leave out pairs the nominal model cannot represent (median |log ratio| > ``max_pair_misfit``)."""
    Y = model.evaluate(nominal)
    w = np.where((test.data != 0) & (Y != 0) & np.isfinite(test.data), w, 0.0)  # no log of an exact zero
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.abs(np.log(Y / test.data))
    used, left = [], []
    for o, do in enumerate(test.outputs):
        for i, di in enumerate(test.inputs):
            keep = w[:, o, i] > 0
            med = float(np.median(a[keep, o, i])) if keep.any() else np.inf
            pair = (do.full_label, di.full_label)
            if med > max_pair_misfit:
                w[:, o, i] = 0.0
                left.append(pair + (round(med, 3),))
            else:
                used.append(pair)
    return w, used, left


def identify_bearings(assembly, outputs, inputs, test_frf: FRF, spec, kind: str = "accelerance",
                      instrument=None, shaft_scaled=None) -> IdentifyResult:
    """Estimate the ``spec``'s bearing directions from the test FRFs.

    Parameters
    ----------
    assembly : hybridfbsm.coupling.Assembly
        The nominal prediction's assembly.
    outputs, inputs : global DOFs of the test's rows and columns (in the test's order).
    test_frf : FRF
        The assembly test (any kind, SI; coherence used when present), on the assembly's grid.
    spec : IdentifySpec
    kind : str
        Kind of the before/after FRFs kept for the report.
    instrument : InstrumentBootstrap, optional
        Adds the tests' instrument tolerances to every covariance (None: the
        residuals' sandwich covariance only).
    shaft_scaled : callable, optional
        ``shaft_scaled(c)`` -> ``assembly`` with the shaft's frequencies
        scaled by ``c`` (:func:`.modelform.scaled_shaft_assembly`): with the
        setting ``shaft_tolerance`` > 0 the stated shaft-model tolerance is
        added to every covariance (:class:`.modelform.ShaftTolerance`).

    Returns
    -------
    IdentifyResult
    """
    t0 = time.perf_counter()
    params = _ordered(spec)
    s = spec.settings
    model, nominal = reduced_model(assembly, spec.rows, outputs, inputs, freq=test_frf.freq)
    test = _test_receptance(test_frf, model.freq)
    w = weights(test.coherence, int(s["n_averages"]), float(s["floor"]), float(s["min_coherence"]))
    w = np.broadcast_to(w, test.data.shape).copy()
    w, used, left = _screen(model, nominal, test, w, float(s["max_pair_misfit"]))
    loss = [p.loss for p in params]
    bands = s["bands"] or [[float(model.freq[0]), float(model.freq[-1])]]
    out = IdentifyResult([], used, left, dict(s), test_frf, instrument=instrument is not None)
    shaft = None
    if shaft_scaled is not None and float(s.get("shaft_tolerance", 0.0)) > 0:
        shaft = ShaftTolerance(float(s["shaft_tolerance"]), shaft_scaled, spec.rows, outputs, inputs)
    out.model_form = shaft is not None
    for lo, hi in bands:
        in_band = (model.freq >= lo - 1e-9) & (model.freq <= hi + 1e-9)
        misfit = Misfit(model, nominal, test.data, w * in_band[:, None, None], loss)
        band = (float(lo), float(hi)) if s["bands"] else None
        out.fits.append(_fit_band(misfit, params, s, band, (float(lo), float(hi)), test_frf, kind, out.warnings,
                                  instrument, shaft))
    out.seconds = time.perf_counter() - t0
    return out


def _bounds(params, misfit: Misfit):
    k = len(params)
    lo = [np.log(p.range[0] / p.nominal) for p in params] + [LOSS_BOUNDS[0]] * len(misfit.loss_rows)
    hi = [np.log(p.range[1] / p.nominal) for p in params] + [LOSS_BOUNDS[1]] * len(misfit.loss_rows)
    p0 = np.zeros(misfit.n_p)
    p0[:k] = np.clip(0.0, np.array(lo[:k]) + 1e-9, np.array(hi[:k]) - 1e-9)
    p0[k:] = 0.01
    return p0, np.array(lo), np.array(hi)


def _columns(params, misfit: Misfit, j: int) -> list:
    """Parameter columns of direction ``j``: its stiffness and, when estimated, its loss factor."""
    cols = [j]
    if j in misfit.loss_rows:
        cols.append(len(params) + misfit.loss_rows.index(j))
    return cols


def _verdicts(params, misfit, p, lo, hi, active, outcome, max_ci_ratio) -> dict:
    """Reasons, per direction, why it cannot be identified (none for the identifiable ones)."""
    pos = {c: n for n, c in enumerate(active)}
    reasons = {}
    for j, par in enumerate(params):
        if j not in pos:
            continue
        sd = np.sqrt(max(outcome.cov[pos[j], pos[j]], 0.0))
        ratio = np.exp(2 * Z95 * sd)
        if outcome.sensitivity[pos[j]] < FLAT:
            reasons[j] = (f"the misfit is flat in {par.bearing} {par.direction}: its sensitivity is "
                          f"{outcome.sensitivity[pos[j]]:.1e} of the largest parameter's")
        elif min(p[j] - lo[j], hi[j] - p[j]) < 1e-6:
            reasons[j] = (f"the estimate ran to the range limit {par.range[0 if p[j] - lo[j] < 1e-6 else 1]:.3g} N/m: "
                          "the test cannot hold it")
        elif ratio > max_ci_ratio:
            reasons[j] = (f"its 95 % interval spans a factor {ratio:.3g} (more than {max_ci_ratio:g}): the test "
                          "barely sees it")
    return reasons


def _fit_band(misfit: Misfit, params, s, band, limits, test_frf, kind, warn_list, instrument=None,
              shaft=None) -> BandFit:
    p0, lo, hi = _bounds(params, misfit)
    active = list(range(misfit.n_p))
    reasons: dict = {}
    cost_nominal = misfit.cost(np.concatenate([np.zeros(len(params)), _nominal_loss(params, misfit)]))
    history, starts = [], []
    for rounds in range(1, MAX_ROUNDS + 1):  # noqa: B007 (the count is reported)
        outcome = fit(misfit, p0.copy(), lo, hi, active, int(s["max_iterations"]), float(s["block_hz"]))
        if instrument is not None:
            outcome.cov = outcome.cov + instrument.covariance(misfit, params, outcome.p, active)
        outcome.cov_model_form = np.zeros_like(outcome.cov)
        if shaft is not None:
            outcome.cov_model_form = shaft.covariance(misfit, outcome.p, active)
            outcome.cov = outcome.cov + outcome.cov_model_form
        starts.append(len(history))
        history += outcome.history
        new = _verdicts(params, misfit, outcome.p, lo, hi, active, outcome, float(s["max_ci_ratio"]))
        if not outcome.converged:  # no refit: report the best point of every direction still fitted
            best = ", ".join(f"{par.bearing} {par.direction} = {par.nominal * np.exp(outcome.p[j]):.4g} N/m"
                             for j, par in enumerate(params) if j in active)
            msg = (f"bearing identification ({limits[0]:g}-{limits[1]:g} Hz) did not converge in "
                   f"{s['max_iterations']} evaluations ({outcome.message}); best point found: {best or 'none'}")
            warnings.warn(msg, ConvergenceWarning, stacklevel=3)
            warn_list.append(msg)
        reasons.update(new)
        if not new or not outcome.converged:
            break
        for j in new:
            for c in _columns(params, misfit, j):
                active.remove(c)
        p0 = outcome.p.copy()
        for j in new:
            p0[j] = 0.0
        if not active:
            break
    p = outcome.p
    for j in reasons:  # unidentifiable directions stay at their nominal values
        p[j] = 0.0
    estimates = _estimates(params, misfit, p, active, outcome, reasons, band)
    cov = outcome.cov
    sd = np.sqrt(np.clip(np.diag(cov), 1e-300, None)) if len(active) else np.zeros(0)
    corr = cov / np.outer(sd, sd) if len(active) else np.zeros((0, 0))
    labels = [_label(params, misfit, c) for c in active]
    n_pts = misfit.n_residuals
    pred_nom = _prediction(misfit, np.concatenate([np.zeros(len(params)), _nominal_loss(params, misfit)]),
                           test_frf, kind)
    pred_upd = _prediction(misfit, p, test_frf, kind)
    return BandFit(limits, estimates, corr, labels, outcome.converged, str(outcome.message), history,
                   cost_nominal, outcome.cost, float(np.sqrt(2 * cost_nominal / n_pts)),
                   float(np.sqrt(2 * outcome.cost / n_pts)), n_pts, outcome.n_blocks, rounds, pred_nom, pred_upd,
                   outcome.singular_values, starts)


def _nominal_loss(params, misfit) -> np.ndarray:
    """Loss factors of the nominal impedance for the estimated-loss rows (Im/Re of the nominal)."""
    return np.array([float(np.median(misfit.nominal[:, j].imag / misfit.nominal[:, j].real))
                     for j in misfit.loss_rows])


def _label(params, misfit, c: int) -> str:
    k = len(params)
    if c < k:
        return f"{params[c].bearing}:{params[c].direction}"
    par = params[misfit.loss_rows[c - k]]
    return f"{par.bearing}:{par.direction} loss"


def _estimates(params, misfit, p, active, outcome, reasons, band) -> list:
    pos = {c: n for n, c in enumerate(active)}
    out = []
    for j, par in enumerate(params):
        if j in reasons:
            out.append(Estimate(par.bearing, par.direction, par.nominal, False, reasons[j], band_hz=band))
            continue
        sd = np.sqrt(max(outcome.cov[pos[j], pos[j]], 0.0))
        value = par.nominal * np.exp(p[j])
        e = Estimate(par.bearing, par.direction, par.nominal, True, "", float(value),
                     float(value * np.exp(-Z95 * sd)), float(value * np.exp(Z95 * sd)),
                     float(outcome.sensitivity[pos[j]]), band_hz=band)
        residual = float(np.sqrt(max(outcome.cov_residual[pos[j], pos[j]], 0.0)))
        form = float(np.sqrt(max(outcome.cov_model_form[pos[j], pos[j]], 0.0)))
        e.sd_log = {"residual": residual,
                    "instrument": float(np.sqrt(max(sd ** 2 - residual ** 2 - form ** 2, 0.0))),
                    "model_form": form}
        if j in misfit.loss_rows:
            c = pos[len(params) + misfit.loss_rows.index(j)]
            sl = np.sqrt(max(outcome.cov[c, c], 0.0))
            eta = float(p[len(params) + misfit.loss_rows.index(j)])
            e.loss_factor, e.loss_ci95 = eta, (float(eta - Z95 * sl), float(eta + Z95 * sl))
        out.append(e)
    return out


def _prediction(misfit: Misfit, p, test_frf: FRF, kind: str) -> FRF:
    d, _ = misfit.impedance(p)
    Y = misfit.model.evaluate(d)
    return FRF(misfit.model.freq, Y, test_frf.outputs, test_frf.inputs, "receptance").to_kind(kind)
