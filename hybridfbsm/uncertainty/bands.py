"""Confidence bands, noise-dominated flags, test coverage, and bands on peaks and path shares."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import DofMismatchError, FormatError, GridError
from ..frf import FRF, grid_difference
from .linear import FirstOrder, LinearResult
from .model import HybridModel, path_shares
from .montecarlo import ConnectorForces, CoupledFRFs, monte_carlo

__all__ = ["Band", "linear_band", "sample_band", "sample_std", "robust_std", "agreement", "noise_dominated",
           "band_coverage", "PickPeaks", "PeakBands", "peak_bands", "share_bands", "linear_peak_bands",
           "linear_share_bands", "linear_peak_and_share_bands"]


@dataclass(frozen=True, eq=False)
class Band:
    """A confidence band on magnitudes.

    Attributes
    ----------
    freq : (n_f,) Hz
    value : (...) float
        Nominal magnitude.
    lower, upper : (...) float
        Band limits (same units).
    level : float
        Confidence level (0.95).
    """

    freq: np.ndarray
    value: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    level: float = 0.95


def _z(level: float) -> float:
    """Two-sided normal quantile of a confidence level (1.96 for 0.95).

    ``scipy.special.ndtri`` is ``scipy.stats.norm.ppf`` without the import
    of scipy.stats (about a second).
    """
    from scipy.special import ndtri

    return float(ndtri(0.5 + level / 2.0))


def linear_band(res: LinearResult, level: float = 0.95) -> Band:
    """Band on ``|value|`` from the first-order variance: ``|Y| +- z sqrt(E|dY|^2 / 2)``.

    The magnitude of a complex-circular error has half of ``E|dY|^2``;
    ``z`` is the two-sided normal quantile (1.96 for 95 %). The lower end
    is clipped at 0.
    """
    half = _z(level) * np.sqrt(res.variance / 2.0)
    mag = np.abs(res.value)
    return Band(res.freq, mag, np.maximum(mag - half, 0.0), mag + half, level)


def sample_std(samples) -> np.ndarray:
    """Standard deviation of complex samples, ``sqrt(mean |x - mean x|^2)`` over the first axis."""
    s = np.asarray(samples)
    return np.sqrt(np.mean(np.abs(s - s.mean(axis=0)) ** 2, axis=0))


def robust_std(samples) -> np.ndarray:
    """Outlier-resistant std of complex samples: ``sqrt(median |x - med x|^2 / ln 2)``.

    For complex-circular Gaussian samples ``|x - mean|^2`` is exponential
    with mean ``sigma^2`` and median ``sigma^2 ln 2``, so this equals
    :func:`sample_std` there, but a few heavy-tail samples (lines where the
    coupling responds non-linearly to the noise) do not dominate it.
    """
    s = np.asarray(samples)
    centre = np.median(s.real, axis=0) + 1j * np.median(s.imag, axis=0)
    return np.sqrt(np.median(np.abs(s - centre) ** 2, axis=0) / np.log(2.0))


def sample_band(freq: np.ndarray, nominal: np.ndarray, samples, level: float = 0.95) -> Band:
    """Band on magnitudes from Monte Carlo samples: the percentiles of ``|samples|``."""
    mag = np.abs(np.asarray(samples))
    lo, hi = np.percentile(mag, [50 * (1 - level), 50 * (1 + level)], axis=0)
    return Band(np.asarray(freq), np.abs(nominal), lo, hi, level)


def agreement(linear_std: np.ndarray, mc_std: np.ndarray, value: np.ndarray, min_snr: float = 10.0) -> dict:
    """Relative difference of the linearised and Monte Carlo standard deviations.

    Parameters
    ----------
    linear_std, mc_std, value : arrays of one shape
        Standard deviations of the complex values and the nominal values.
    min_snr : float
        Only values with ``|value| / linear_std > min_snr`` count.

    Returns
    -------
    dict
        ``n`` values compared, ``max``, ``median``, ``p95`` of
        ``|mc_std / linear_std - 1|``.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        snr = np.abs(value) / linear_std
        keep = (snr > min_snr) & (linear_std > 0)
        rel = np.abs(mc_std[keep] / linear_std[keep] - 1.0)
    if not rel.size:
        return {"n": 0, "max": np.nan, "median": np.nan, "p95": np.nan}
    return {"n": int(rel.size), "max": float(rel.max()), "median": float(np.median(rel)),
            "p95": float(np.percentile(rel, 95))}


def noise_dominated(band: Band) -> np.ndarray:
    """True where the band's half-width reaches the value itself (the band spans down to 0)."""
    return (band.upper - band.lower) / 2.0 >= band.value


def band_coverage(band: Band, test: FRF, min_coherence: float | None = 0.9) -> dict:
    """Fraction of test values inside the predicted band.

    Parameters
    ----------
    band : Band
        On (n_f, n_out, n_in) magnitudes, rows and columns in the test's order.
    test : FRF
        Test FRFs on the band's grid, same kind as the prediction.
    min_coherence : float or None
        Count only values whose test coherence exceeds it (the test must carry
        coherence); None counts every value.

    Returns
    -------
    dict
        ``fraction`` inside, ``n`` values counted, ``inside`` (bool array, False where not counted).
    """
    where = test.source or "test FRF"
    if len(test.freq) != len(band.freq) or not np.allclose(test.freq, band.freq):
        lack, extra = grid_difference(test.freq, band.freq)
        named = (f": it lacks the prediction's line(s) {', '.join(f'{f:g}' for f in lack[:6])} Hz" if lack.size else
                 f": the prediction lacks its line(s) {', '.join(f'{f:g}' for f in extra[:6])} Hz" if extra.size
                 else "")
        raise GridError(f"{where}: its {len(test.freq)} lines differ from the prediction's {len(band.freq)}{named}; "
                        "select or resample them first")
    if test.shape != band.value.shape:
        raise DofMismatchError(f"{where}: shape {test.shape} differs from the prediction's {band.value.shape}")
    keep = np.ones(test.shape, bool)
    if min_coherence is not None:
        if test.coherence is None:
            raise FormatError(f"{where}: no coherence stored, but coverage is asked for lines with coherence > "
                              f"{min_coherence:g}; pass min_coherence=None to count every line")
        keep = test.coherence > min_coherence
    mag = np.abs(test.data)
    inside = keep & (mag >= band.lower) & (mag <= band.upper)
    n = int(keep.sum())
    return {"fraction": float(inside.sum() / n) if n else np.nan, "n": n, "inside": inside}


# -------------------------------------------------------------------- peaks
@dataclass(frozen=True)
class PickPeaks:
    """Peak estimator for :func:`peak_bands`: :func:`hybridfbsm.peaks.pick_peaks`.

    Parameters
    ----------
    method : str
        ``pick_peaks`` method ("sum", "cmif", "single").
    options : tuple of (key, value)
        Further keyword arguments of ``pick_peaks``.
    """

    method: str = "sum"
    options: tuple = ()

    def __call__(self, frf: FRF) -> tuple[np.ndarray, np.ndarray]:
        """(frequencies Hz, damping ratios) of the peaks of ``frf``."""
        from ..peaks import pick_peaks

        t = pick_peaks(frf, method=self.method, **dict(self.options))
        return t.frequency_hz, t.damping


@dataclass(frozen=True)
class _PeakStatistic:
    coupled: CoupledFRFs
    estimator: Callable

    def __call__(self, model, measured):
        frf = model.couple(list(self.coupled.outputs), list(self.coupled.inputs), self.coupled.kind, measured)
        f, z = self.estimator(frf)
        return np.asarray(f, float), np.asarray(z, float)


@dataclass(frozen=True, eq=False)
class PeakBands:
    """Monte Carlo bands on identified frequencies and damping, per nominal peak.

    Attributes
    ----------
    frequency, damping : (n_peaks,) nominal estimates (Hz, ratio)
    frequency_band, damping_band : (n_peaks, 2) 95 % intervals over the samples that found the peak
    frequency_std, damping_std : (n_peaks,)
    found : (n_peaks,) fraction of samples with a peak paired to it
    """

    frequency: np.ndarray
    damping: np.ndarray
    frequency_band: np.ndarray
    damping_band: np.ndarray
    frequency_std: np.ndarray
    damping_std: np.ndarray
    found: np.ndarray


def _pair(nominal: np.ndarray, found: np.ndarray, window: float) -> np.ndarray:
    """Index into ``found`` of the peak paired with each nominal one (-1: none); closest pairs first."""
    out = np.full(len(nominal), -1)
    if not len(found):
        return out
    d = np.abs(nominal[:, None] - found[None, :]) / nominal[:, None]
    for flat in np.argsort(d, axis=None):
        i, j = np.unravel_index(flat, d.shape)
        if d[i, j] > window:
            break
        if out[i] < 0 and j not in out:
            out[i] = j
    return out


def peak_bands(model: HybridModel, variance: np.ndarray, outputs, inputs, n_samples: int, seed: int = 0, *,
               kind: str = "accelerance", estimator: Callable | None = None, window: float = 0.05,
               level: float = 0.95, **mc) -> PeakBands:
    """Bands on peak frequencies and damping by Monte Carlo over the peak estimates.

    Parameters
    ----------
    model : HybridModel
    variance : (n_f, n_out, n_in) float array
    outputs, inputs : global DOF labels of the coupled FRFs the estimator sees
    n_samples, seed : see :func:`monte_carlo`
    kind : str
        Kind of the coupled FRFs given to the estimator.
    estimator : callable ``FRF -> (frequencies_hz, damping)``, picklable
        Default :class:`PickPeaks` (a modal estimator can be plugged in).
    window : float
        A sample's peak pairs with a nominal one within this relative distance.
    level : float
    **mc
        Passed to :func:`monte_carlo` (workers, scheduler, progress, ...).

    Returns
    -------
    PeakBands
    """
    est = estimator or PickPeaks()
    stat = _PeakStatistic(CoupledFRFs(tuple(outputs), tuple(inputs), kind), est)
    f0, z0 = stat(model, model.measured)
    return _peak_stats(f0, z0, monte_carlo(model, variance, stat, n_samples, seed, **mc), window, level)


def _peak_stats(f0, z0, samples, window: float, level: float) -> PeakBands:
    """Pair each sample's (frequencies, damping) with the nominal peaks; intervals and std per peak."""
    f0, z0 = np.asarray(f0, float), np.asarray(z0, float)
    n = len(f0)
    fs, zs = np.full((len(samples), n), np.nan), np.full((len(samples), n), np.nan)
    for k, (f, z) in enumerate(samples):
        idx = _pair(f0, np.asarray(f, float), window)
        ok = idx >= 0
        fs[k, ok], zs[k, ok] = np.asarray(f)[idx[ok]], np.asarray(z)[idx[ok]]
    q = [50 * (1 - level), 50 * (1 + level)]

    def band(x):
        return np.array([np.nanpercentile(c, q) if np.isfinite(c).any() else [np.nan, np.nan] for c in x.T]
                        ).reshape(n, 2)

    def std(x):
        return np.array([np.nanstd(c) if np.isfinite(c).sum() > 1 else np.nan for c in x.T])

    return PeakBands(f0, z0, band(fs), band(zs), std(fs), std(zs), np.isfinite(fs).mean(axis=0))


def linear_peak_bands(first: FirstOrder, template: FRF, n_samples: int, seed: int = 0, *,
                      estimator: Callable | None = None, window: float = 0.05, level: float = 0.95) -> PeakBands:
    """First-order bands on peak frequencies and damping.

    The peak estimator is run on ``n_samples`` draws of the first-order
    (Gaussian) coupled FRFs of ``first`` (:meth:`FirstOrder.sample`: no
    recoupling), so any estimator gets the spread the linearisation
    implies; :func:`peak_bands` is the full Monte Carlo counterpart.

    Parameters
    ----------
    first : FirstOrder
        From :func:`first_order` at the DOFs the estimator sees.
    template : FRF
        An FRF with the grid, DOFs and kind of ``first`` (its data is replaced).
    n_samples, seed : int
    estimator, window, level : see :func:`peak_bands`

    Returns
    -------
    PeakBands
    """
    est = estimator or PickPeaks()
    if template.shape != first.value.shape:
        raise DofMismatchError(f"{template.source or 'template FRF'}: shape {template.shape} differs from the "
                               f"first-order values' {first.value.shape}")
    f0, z0 = est(template.replace(data=first.value))
    samples = [est(template.replace(data=d)) for d in first.samples(n_samples, seed)]
    return _peak_stats(f0, z0, samples, window, level)


def linear_peak_and_share_bands(first: FirstOrder, forces: FirstOrder, template: FRF, n_samples: int,
                                seed: int = 0, *, estimator: Callable | None = None, window: float = 0.05,
                                level: float = 0.95) -> tuple[PeakBands, dict]:
    """:func:`linear_peak_bands` and :func:`linear_share_bands` from one set of draws.

    ``first`` (:func:`first_order`) and ``forces``
    (:func:`first_order_forces`) of one model and variance share their
    measured side, and the two functions with the same seed draw the same
    measured errors: here each is drawn once and carried to both
    (:meth:`FirstOrder.joint`). The results equal the two functions'
    (to round-off); maps that do not share their measured side are
    sampled apart.

    Returns
    -------
    (PeakBands, dict)
        As :func:`linear_peak_bands` and :func:`linear_share_bands`.
    """
    try:
        joint = first.joint(forces)
    except DofMismatchError:
        return (linear_peak_bands(first, template, n_samples, seed, estimator=estimator, window=window, level=level),
                linear_share_bands(forces, n_samples, seed, level))
    est = estimator or PickPeaks()
    if template.shape != first.value.shape:
        raise DofMismatchError(f"{template.source or 'template FRF'}: shape {template.shape} differs from the "
                               f"first-order values' {first.value.shape}")
    n_out = first.value.shape[1]
    f0, z0 = est(template.replace(data=first.value))
    peaks, shares = [], []
    for d in joint.samples(n_samples, seed):
        peaks.append(est(template.replace(data=np.ascontiguousarray(d[:, :n_out]))))
        shares.append(path_shares(d[:, n_out:]))
    return _peak_stats(f0, z0, peaks, window, level), _linear_shares(path_shares(forces.value), np.array(shares),
                                                                     level)


def _linear_shares(shares0, shares, level) -> dict:
    """First-order share band ``share +- z std`` from the samples' shares."""
    std = shares.std(axis=0)
    half = _z(level) * std
    return {"shares": shares0, "share_band": np.array([shares0 - half, shares0 + half]), "share_std": std}


def _share_stats(shares0, shares, level) -> dict:
    band = np.percentile(shares, [50 * (1 - level), 50 * (1 + level)], axis=0)
    return {"shares": shares0, "share_band": band, "share_std": shares.std(axis=0)}


def linear_share_bands(first: FirstOrder, n_samples: int, seed: int = 0, level: float = 0.95) -> dict:
    """First-order bands on path shares from draws of the first-order connector forces.

    The band is ``share +- z std`` (normal quantile ``z``; the first-order
    forces are Gaussian), so a few dozen draws give it.

    Parameters
    ----------
    first : FirstOrder
        From :func:`first_order_forces`.
    n_samples, seed, level : see :func:`share_bands`

    Returns
    -------
    dict
        ``shares`` nominal (m, n_in), ``share_band`` (2, m, n_in), ``share_std`` (m, n_in).
    """
    shares = np.array([path_shares(s) for s in first.samples(n_samples, seed)])
    return _linear_shares(path_shares(first.value), shares, level)


def share_bands(model: HybridModel, variance: np.ndarray, inputs, n_samples: int, seed: int = 0,
                level: float = 0.95, **mc) -> dict:
    """Monte Carlo bands on connector forces and path shares (see :func:`path_shares`).

    Returns
    -------
    dict
        ``forces`` (n_s, n_f, m, n_in) samples, ``force_std`` (n_f, m, n_in),
        ``shares`` nominal (m, n_in), ``share_band`` (2, m, n_in), ``share_std`` (m, n_in).
    """
    samples = np.array(monte_carlo(model, variance, ConnectorForces(tuple(inputs)), n_samples, seed, **mc))
    from .model import connector_forces

    shares0 = path_shares(connector_forces(model, list(inputs))[1])
    shares = np.array([path_shares(s) for s in samples])
    return {"forces": samples, "force_std": sample_std(samples), **_share_stats(shares0, shares, level)}
