"""Peak picking on FRFs and mode indicator functions.

Two layers. The ndarray functions do the maths:

* :func:`find_peaks` finds resonance peaks of one FRF (complex 1-D) or of a
  real, non-negative indicator, with sub-line frequency, a damping ratio and
  a significance measured against a robust noise estimate;
* :func:`sum_indicator` and :func:`cmif` turn an FRF matrix into indicators;
* :func:`operating_shapes` picks quadrature deflection shapes at peaks;
* :func:`noise_level` is the robust noise estimate used by the peak test.

:func:`pick_peaks` and :func:`pick_shapes` are thin wrappers that take an
:class:`~hybridfbsm.frf.FRF`.

How a peak is accepted
----------------------
The magnitude is smoothed over ``smooth`` lines (a moving average, to damp
one-line noise spikes) and every local maximum is a candidate. A candidate is
kept when its topographic prominence is at least ``prominence`` times the
local noise, measured twice: in linear units against the noise standard
deviation of ``|h|`` (this rejects ripples of additive noise in valleys) and
in dB against the noise of ``20 log10 |h|`` (this rejects ripples of
multiplicative noise on high peaks). Both noise levels are rolling medians of
second differences over ``noise_window`` lines, so peaks and their
curvature do not bias them. With pure white noise on a flat baseline of a
few thousand lines, the largest ripple reaches about 4.5 noise deviations
after the default 3-line smoothing, so the default threshold of 6 invents no
peak from noise while a resonance that stands 6 deviations clear is kept.

How a peak is refined
---------------------
``refine="halfpower"``: the frequency and amplitude of the maximum come from
a parabola through the log magnitude of the three lines around it; the
damping ratio from the half-power (-3 dB) points, linearly interpolated in
dB, ``zeta = (f2 - f1) / (f2 + f1)``; when one side of the peak never falls
to -3 dB (a close neighbour), the other side alone gives
``zeta = |f_side - f_peak| / f_peak``.

``refine="fit"`` (the default for complex FRFs): a rational fraction
polynomial is fitted by least squares (Sanathanan-Koerner iterations) to the
lines within 3 half-power bandwidths of the peak, with one pole pair for the
peak and for each detected neighbour within 4 bandwidths, so close modes do
not bias each other, plus one spare pair when that lowers the BIC and the
spare pole stands apart from every peak (a mode too weak to show its own
peak). With several channels (:func:`pick_peaks`) the poles are common to
all of them. Poles are shared out among the peaks one-to-one; a pole is
plausible for a peak within 1.5 half-bandwidths of it and with a bandwidth
within a factor 3 of the measured one. The undamped natural frequency
``|lambda| / 2 pi`` and ``zeta = -Re(lambda) / |lambda|`` are reported. A
peak that gets no plausible pole is no resonance (or lies too deep in the
noise) and is dropped, unless ``confirm=False`` keeps it with its
half-power values (column ``method``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import GridError, HybridFBSMError
from .frf import FRF, check_grid

_TINY = 1e-300
_DB = 20.0 / np.log(10.0)  # dB per neper
#: median |second difference| / std for real and complex Gaussian noise
_MED_REAL = 0.6744897501960817 * np.sqrt(6.0)
_MED_COMPLEX = np.sqrt(6.0 * np.log(2.0))


class PeakError(HybridFBSMError, ValueError):
    """A peak search that cannot be done as asked (bad signal or option)."""


# ---------------------------------------------------------------------------
# result table
# ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class PeakTable:
    """Peaks found in one signal, sorted by frequency.

    Parameters
    ----------
    frequency_hz : (n,) float array
        Peak (or, after a fit, undamped natural) frequency in Hz.
    damping : (n,) float array
        Viscous damping ratio (fraction of critical, not percent); NaN when
        no estimate was possible.
    amplitude : (n,) float array
        Interpolated value of ``|h|`` at the peak, in the units of the signal.
    line : (n,) int array
        Index of the frequency line nearest the peak (into the ``freq``
        passed to :func:`find_peaks`).
    snr : (n,) float array
        Significance: the smaller of the linear and the dB prominence, each
        in noise standard deviations (peaks need ``snr >= prominence``).
    method : (n,) str array
        ``"fit"`` or ``"halfpower"``: how frequency and damping were found.
    """

    frequency_hz: np.ndarray
    damping: np.ndarray
    amplitude: np.ndarray
    line: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    snr: np.ndarray = field(default_factory=lambda: np.zeros(0))
    method: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype="<U9"))

    def __post_init__(self):
        n = len(np.atleast_1d(self.frequency_hz))
        defaults = {"line": np.full(n, -1), "snr": np.full(n, np.nan), "method": np.full(n, "", dtype="<U9")}
        for name, kind in (("frequency_hz", float), ("damping", float), ("amplitude", float),
                           ("line", int), ("snr", float), ("method", str)):
            val = np.atleast_1d(np.asarray(getattr(self, name)))
            if len(val) == 0 and n > 0 and name in defaults:
                val = defaults[name]
            val = val.astype(kind if kind is not str else "<U9")
            if val.shape != (n,):
                raise PeakError(f"PeakTable field {name} has shape {val.shape}, expected ({n},)")
            object.__setattr__(self, name, val)

    def __len__(self) -> int:
        return len(self.frequency_hz)

    def __repr__(self):
        shown = ", ".join(f"{f:.4g} Hz" for f in self.frequency_hz[:6])
        more = ", ..." if len(self) > 6 else ""
        return f"PeakTable({len(self)} peaks: {shown}{more})"

    def to_frame(self) -> pd.DataFrame:
        """The table as a DataFrame with one row per peak."""
        import pandas as pd

        return pd.DataFrame({"frequency_hz": self.frequency_hz, "damping": self.damping,
                             "amplitude": self.amplitude, "line": self.line, "snr": self.snr,
                             "method": self.method})

    def take(self, index) -> "PeakTable":
        """Sub-table of the rows ``index`` (int array or boolean mask)."""
        return PeakTable(*(getattr(self, n)[index] for n in _FIELDS))

    @staticmethod
    def empty() -> "PeakTable":
        return PeakTable(np.zeros(0), np.zeros(0), np.zeros(0))


_FIELDS = ("frequency_hz", "damping", "amplitude", "line", "snr", "method")


def _concat(tables: list[PeakTable]) -> PeakTable:
    if not tables:
        return PeakTable.empty()
    return PeakTable(*(np.concatenate([getattr(t, n) for t in tables]) for n in _FIELDS))


# ---------------------------------------------------------------------------
# indicators
# ---------------------------------------------------------------------------
def sum_indicator(data: np.ndarray) -> np.ndarray:
    """Sum of ``|H|`` over all channels at each line.

    Parameters
    ----------
    data : (n_f,) or (n_f, ...) complex array
        FRFs, frequency first, e.g. (n_f, n_out, n_in).

    Returns
    -------
    (n_f,) float array
        Units of the FRF.
    """
    data = np.asarray(data)
    if data.ndim == 0:
        raise PeakError("sum_indicator needs an array with a frequency axis first")
    return np.abs(data).reshape(len(data), -1).sum(axis=1)


def cmif(data: np.ndarray, tracked: bool = False) -> np.ndarray:
    """Complex mode indicator function: singular values of H at each line.

    Parameters
    ----------
    data : (n_f, n_out, n_in) complex array
        FRF matrix, frequency first.
    tracked : bool
        False (classic CMIF): singular values sorted in decreasing order at
        every line. True: the curves follow their left singular vectors from
        line to line (greatest overlap), so a curve stays with one mode where
        two modes cross instead of showing a cusp.

    Returns
    -------
    (n_f, min(n_out, n_in)) float array
        Units of the FRF.
    """
    return _svd(data, tracked)[1]


def _svd(data: np.ndarray, tracked: bool):
    """SVD per line, (u, s, vh), optionally reordered to track singular vectors."""
    from scipy.optimize import linear_sum_assignment

    data = np.asarray(data)
    if data.ndim != 3:
        raise PeakError(f"cmif needs data of shape (n_f, n_out, n_in), got {data.shape}")
    u, s, vh = np.linalg.svd(data, full_matrices=False)
    if not tracked:
        return u, s, vh
    for k in range(1, len(s)):
        overlap = np.abs(u[k - 1].conj().T @ u[k])  # (r_prev, r_new)
        _, cols = linear_sum_assignment(-overlap)
        u[k], s[k], vh[k] = u[k][:, cols], s[k][cols], vh[k][cols, :]
    return u, s, vh


# ---------------------------------------------------------------------------
# noise
# ---------------------------------------------------------------------------
def _rolling_median(x: np.ndarray, window: int) -> np.ndarray:
    """Median over ``window`` lines, the window kept inside the data at the ends."""
    from scipy.ndimage import median_filter

    w = max(1, min(int(window), len(x)))
    out = median_filter(x, size=w, mode="nearest")
    half = w // 2
    if half:
        out[:half] = np.median(x[:w])
        out[len(x) - half:] = np.median(x[len(x) - w:])
    return out


def noise_level(h: np.ndarray, window: int = 101) -> tuple[np.ndarray, np.ndarray]:
    """Robust local noise of ``|h|`` and of ``20 log10 |h|`` at each line.

    Second differences remove the smooth part of the signal; a rolling median
    of their magnitude over ``window`` lines ignores the few lines where a
    resonance makes them large. The scale factors assume Gaussian noise
    (complex circular for complex ``h``).

    Parameters
    ----------
    h : (n_f,) complex or real array
        One FRF, or a real non-negative indicator.
    window : int
        Lines in the rolling median (wider than any resonance).

    Returns
    -------
    sigma : (n_f,) float array
        Standard deviation of the noise on ``|h|``, units of ``h``.
    sigma_db : (n_f,) float array
        Standard deviation of the noise on ``20 log10 |h|``, dB.
    """
    h = np.asarray(h)
    if h.ndim != 1 or len(h) < 5:
        raise PeakError(f"noise_level needs a 1-D signal of at least 5 lines, got shape {h.shape}")
    mag = np.abs(h)
    floor = 1e-12 * max(mag.max(), _TINY)
    d2 = np.abs(h[2:] - 2 * h[1:-1] + h[:-2])
    # complex noise of total std s: the radial (magnitude) part has std s / sqrt(2)
    scale = _MED_COMPLEX * np.sqrt(2.0) if np.iscomplexobj(h) else _MED_REAL
    sigma = np.pad(_rolling_median(d2, window) / scale, 1, mode="edge")
    y = _DB * np.log(np.maximum(mag, floor))
    sigma_db = np.pad(_rolling_median(np.abs(np.diff(y, 2)), window) / _MED_REAL, 1, mode="edge")
    return np.maximum(sigma, floor), np.maximum(sigma_db, 1e-9)


# ---------------------------------------------------------------------------
# peak search
# ---------------------------------------------------------------------------
def _check_signal(freq, h) -> tuple[np.ndarray, np.ndarray]:
    freq = check_grid(freq, where="peak search")
    h = np.asarray(h)
    if h.ndim != 1 or len(h) != len(freq):
        raise GridError(f"peak search needs one signal of {len(freq)} lines (like freq), got shape {h.shape}")
    if len(freq) < 5:
        raise GridError(f"peak search needs at least 5 lines, got {len(freq)}")
    if np.iscomplexobj(h):
        h = h.astype(np.complex128)
    else:
        h = h.astype(float)
        if np.any(h < 0):
            raise PeakError("a real signal is taken as an indicator and must be >= 0; pass np.abs(h) "
                            "or the complex FRF")
    if not np.all(np.isfinite(h)):
        bad = int(np.flatnonzero(~np.isfinite(h))[0])
        raise PeakError(f"signal has a non-finite value at line {bad} ({freq[bad]:g} Hz)")
    return freq, h


def _candidates(mag, sigma, sigma_db, prominence, smooth):
    """Lines of the significant local maxima and their significance."""
    from scipy.ndimage import uniform_filter1d
    from scipy.signal import find_peaks as _sp_find_peaks
    from scipy.signal import peak_prominences

    sm = uniform_filter1d(mag, smooth, mode="nearest") if smooth > 1 else mag
    # the ends count as high ground: a peak must come down on both sides
    wall = 2.0 * sm.max() + 1.0
    sm_p = np.concatenate([[wall], sm, [wall]])
    ys_p = _DB * np.log(np.maximum(sm_p, _TINY))
    idx, props = _sp_find_peaks(sm_p, prominence=0.0, width=0.0, rel_height=0.5)
    if len(idx) == 0:
        return idx, np.zeros(0), np.zeros(0)
    prom_db = peak_prominences(ys_p, idx)[0]
    width = props["widths"]
    idx = idx - 1
    snr = np.minimum(props["prominences"] / sigma[idx], prom_db / sigma_db[idx])
    keep = snr >= prominence
    idx, snr, width = idx[keep], snr[keep], width[keep]
    # the raw maximum near the smoothed one, away from the very ends
    r = smooth // 2
    lows = np.maximum(idx - r, 0)
    raw = np.array([lo + int(np.argmax(mag[lo:i + r + 1])) for lo, i in zip(lows, idx)], dtype=int)
    raw, first = np.unique(np.clip(raw, 1, len(mag) - 2), return_index=True)
    return raw, snr[first], width[first]


def _parabola(freq, mag, k):
    """Frequency and value of the maximum of a parabola through log|h| at k-1, k, k+1."""
    f = freq[k - 1:k + 2]
    y = np.log(np.maximum(mag[k - 1:k + 2], _TINY))
    x = f - f[1]
    a, b, c = np.polyfit(x, y, 2)
    if a >= 0:
        return freq[k], mag[k]
    x0 = np.clip(-b / (2 * a), x[0], x[2])
    return f[1] + x0, float(np.exp(c + b * x0 + a * x0 * x0))


def _crossing(freq, ydb, k, level, step):
    """Frequency where ydb first falls below ``level`` walking from k by ``step``.

    Stops (returns NaN) when the curve rises above the peak again or the end
    is reached before the crossing.
    """
    i = k
    top = ydb[k]
    while 0 <= i + step < len(ydb):
        j = i + step
        if ydb[j] > top:
            return np.nan
        if ydb[j] < level:
            t = (ydb[i] - level) / (ydb[i] - ydb[j])
            return freq[i] + t * (freq[j] - freq[i])
        i = j
    return np.nan


def _halfpower(freq, mag, k, f_peak, amp):
    """Damping ratio from the -3 dB points around line k (NaN if none)."""
    ydb = _DB * np.log(np.maximum(mag, _TINY))
    level = _DB * np.log(amp) - 10 * np.log10(2.0)
    f1 = _crossing(freq, ydb, k, level, -1)
    f2 = _crossing(freq, ydb, k, level, +1)
    if np.isfinite(f1) and np.isfinite(f2):
        return (f2 - f1) / (f2 + f1)
    if np.isfinite(f1):
        return (f_peak - f1) / f_peak
    if np.isfinite(f2):
        return (f2 - f_peak) / f_peak
    return np.nan


def _real_stack(a: np.ndarray) -> np.ndarray:
    """Stack real and imaginary parts along the line axis (-2)."""
    return np.concatenate([a.real, a.imag], axis=-2)


def _rfp_poles(freq, h, n_pairs, extra=2, iterations=6):
    """Poles (rad/s, upper half plane, stable) of a local rational fit.

    Every channel ``c`` is fitted as ``h_c ~ N_c(s) / D(s)`` with one common
    monic denominator D of degree ``2 n_pairs`` and its own numerator of
    degree ``2 n_pairs + extra`` (the extra terms take up the smooth
    background of the modes outside the band). Linearised least squares,
    reweighted by ``1 / |D|`` of the previous pass (Sanathanan-Koerner); the
    numerators are projected out, so the cost grows with the channels only
    linearly.

    Parameters
    ----------
    freq : (n,) array
        Lines of the fit, Hz.
    h : (n,) or (n, n_chan) complex array
        FRFs on those lines.
    n_pairs : int
        Pole pairs sought.

    Returns
    -------
    poles : complex array
        In rad/s.
    bic : float
        Bayesian information criterion of the fit (Gaussian errors), to
        compare model orders on the same lines: lower is better.
    """
    h = h.reshape(len(freq), -1).T  # (n_chan, n)
    h = h / max(np.abs(h).max(), _TINY)
    w = 2 * np.pi * freq
    w0 = 0.5 * (w[0] + w[-1])
    s = 1j * w / w0
    n_den = 2 * n_pairs
    n_num = n_den + extra
    powers = s[:, None] ** np.arange(max(n_num, n_den) + 1)[None, :]
    weight = np.ones(len(s))
    den = np.ones(1)
    for _ in range(iterations):
        # N_c(s) - h_c (a_0 + ... + a_{n-1} s^{n-1}) = h_c s^n   for every channel c
        q, _ = np.linalg.qr(_real_stack(powers[:, :n_num + 1] * weight[:, None]))
        mat = _real_stack(-(h * weight)[:, :, None] * powers[None, :, :n_den])  # (c, 2n, n_den)
        rhs = _real_stack((h * weight * powers[:, n_den])[:, :, None])  # (c, 2n, 1)
        mat = mat - q @ (q.T @ mat)
        rhs = rhs - q @ (q.T @ rhs)
        mat = mat.reshape(-1, n_den)
        col = np.linalg.norm(mat, axis=0)
        col[col == 0] = 1.0
        a = np.linalg.lstsq(mat / col, rhs.reshape(-1), rcond=None)[0] / col
        den = np.concatenate([a, [1.0]])  # a_0 .. a_{n-1}, 1
        d_val = np.abs(powers[:, :n_den + 1] @ den)
        weight = 1.0 / np.maximum(d_val, 1e-12 * d_val.max())
    # at convergence the equation error of the last pass is close to h - N/D
    rss = float(np.sum((mat @ a - rhs.reshape(-1)) ** 2))
    n_eq, n_par = mat.shape[0], n_den + h.shape[0] * (n_num + 1)
    bic = n_eq * np.log(max(rss, _TINY) / n_eq) + n_par * np.log(n_eq)
    roots = np.roots(den[::-1]) * w0
    return roots[(roots.imag > 0) & (roots.real < 0)], bic


def _fit_peak(freq, h, p, f_peaks, half_bw, reach=4.0, span=3.0, max_pairs=4, max_lines=300,
              max_channels=12):
    """Natural frequency and damping of peak p from a local multi-pole fit.

    The fit covers ``span`` half-bandwidths around peak p and around every
    peak within ``reach`` half-bandwidths of it (at most ``max_pairs``, the
    nearest; their windows at most twice as wide as that of p; at most
    ``max_lines`` lines, evenly thinned; at most ``max_channels`` principal
    response functions of the channels), with one pole pair each,
    and one more when that lowers the BIC (a mode too weak to give its own
    peak, that would otherwise bias its neighbours).
    A pole is plausible for a peak when it lies within 1.5 half-bandwidths
    of it and its half-bandwidth is within a factor 3 of the one measured;
    plausible poles are assigned to the peaks of the fit one-to-one, least
    total distance first, and peak p gets its own.

    Returns (f_n, zeta) or None when no pole is plausible.
    """
    hb = half_bw
    near = np.flatnonzero(np.abs(f_peaks - f_peaks[p]) <= reach * hb[p])
    if len(near) > max_pairs:  # the nearest ones
        near = np.sort(near[np.argsort(np.abs(f_peaks[near] - f_peaks[p]), kind="stable")[:max_pairs]])
    reach_q = span * np.minimum(hb[near], 2 * hb[p])
    sel = np.flatnonzero((freq >= np.min(f_peaks[near] - reach_q)) & (freq <= np.max(f_peaks[near] + reach_q)))
    if len(sel) > max_lines:  # evenly thinned: enough to fit, bounded cost
        sel = sel[np.round(np.linspace(0, len(sel) - 1, max_lines)).astype(int)]
    need = 4 * (len(near) + 1) + 4  # twice the (4 n + 3) real unknowns, in complex lines
    if len(sel) < need:  # widen to enough lines around the peak line
        k = int(np.argmin(np.abs(freq - f_peaks[p])))
        half = need // 2
        sel = np.arange(max(0, k - half), min(len(freq), k + half + 1))
        if len(sel) < need:
            return None
    try:
        hw = _principal(h[sel], max_channels)
        fits = [_rfp_poles(freq[sel], hw, len(near) + spare) for spare in (0, 1)]
    except np.linalg.LinAlgError:
        return None
    # a peak resolved by fewer than two lines per half-bandwidth may be much sharper than it looks
    df = np.interp(f_peaks[near], freq, np.gradient(freq))
    sharp = hb[near] <= 2 * df * (1 + 1e-9)
    mine = [_assign(poles, f_peaks[near], hb[near], sharp, int(np.flatnonzero(near == p)[0]))
            for poles, _ in fits]
    # the spare pole pair only when it fits better and stands apart: not a
    # second pole splitting a noisy peak
    use_spare = fits[1][1] < fits[0][1] and mine[1] is not None and mine[1][1]
    res = mine[1] if use_spare else mine[0]
    return None if res is None else res[0]


def _principal(h: np.ndarray, n: int) -> np.ndarray:
    """The ``n`` principal response functions of the channels (lines, channels).

    The poles are common to all channels, so the leading left singular
    vectors (scaled) carry them; this bounds the cost for large FRF sets.
    """
    h = h.reshape(len(h), -1)
    if h.shape[1] <= n:
        return h
    if h.shape[1] <= h.shape[0]:  # eigenvectors of the smaller Gram matrix
        val, vec = np.linalg.eigh(h.conj().T @ h)
        return h @ vec[:, ::-1][:, :n]
    val, vec = np.linalg.eigh(h @ h.conj().T)
    return vec[:, ::-1][:, :n] * np.sqrt(np.maximum(val[::-1][:n], 0.0))


def _assign(poles, f_peaks, hb, sharp, p):
    """Pole of peak p when the poles are shared out among the peaks.

    Returns ``((f_n, zeta), apart)`` -- ``apart`` is True when every pole
    left over lies more than one half-bandwidth from every peak -- or None
    when peak p gets no plausible pole.
    """
    from scipy.optimize import linear_sum_assignment

    if len(poles) == 0:
        return None
    fn = np.abs(poles) / (2 * np.pi)
    zeta = -poles.real / np.abs(poles)
    dist = np.abs(fn[None, :] - f_peaks[:, None]) / hb[:, None]
    ratio = zeta[None, :] * fn[None, :] / hb[:, None]
    plausible = (dist <= 1.5) & ((ratio >= 1 / 3) | sharp[:, None]) & (ratio <= 3)
    rows, cols = linear_sum_assignment(np.where(plausible, dist, 1e6))
    mine = cols[rows == p]
    if len(mine) == 0 or not plausible[p, mine[0]]:
        return None
    used = cols[plausible[rows, cols]]
    spare = np.setdiff1d(np.arange(len(poles)), used)
    apart = bool(np.all(dist[:, spare] > 1.0))
    return (float(fn[mine[0]]), float(zeta[mine[0]])), apart


def find_peaks(freq: np.ndarray, h: np.ndarray, *, f_min: float | None = None, f_max: float | None = None,
               prominence: float = 6.0, noise_floor: float | np.ndarray | None = None,
               noise_window: int = 101, smooth: int = 3, refine: str = "auto", confirm: bool = True,
               max_peaks: int | None = None) -> PeakTable:
    """Find resonance peaks of one FRF or of a real indicator.

    Parameters
    ----------
    freq : (n_f,) array
        Frequencies in Hz, strictly increasing.
    h : (n_f,) complex or real array
        One FRF (complex) or a non-negative indicator (real), any units.
    f_min, f_max : float, optional
        Keep peaks in this band (Hz). The whole signal is still used for
        the noise estimate and for fits near the band edges.
    prominence : float
        Least prominence, in standard deviations of the noise, both in
        linear and in dB terms (see the module notes). Default 6.
    noise_floor : float or (n_f,) array, optional
        Standard deviation of the noise on ``|h|`` (units of ``h``), when
        known; replaces the linear part of the estimate. The dB part is
        still estimated from the data.
    noise_window : int
        Lines in the rolling median of the noise estimate.
    smooth : int
        Lines of the moving average applied to ``|h|`` before the search
        (1 = none). Refinement always uses the raw lines.
    refine : {"auto", "fit", "halfpower"}
        "auto" is "fit" for a complex ``h`` and "halfpower" for a real one.
    confirm : bool
        With the fit: drop peaks for which it finds no plausible pole (a
        maximum of ``|h|`` that is no resonance, such as the hump between
        an anti-resonance and the end of the band, or a peak so deep in the
        noise that no pole can be fitted). False keeps them with their
        half-power values (``method == "halfpower"``).
    max_peaks : int, optional
        Keep only this many peaks, the most significant (after fitting).

    Returns
    -------
    PeakTable
        Sorted by frequency. Frequencies in Hz, damping ratios as fractions.

    Raises
    ------
    GridError
        ``freq`` is not a valid axis or does not match ``h``.
    PeakError
        Bad signal (non-finite, negative indicator) or option.
    """
    freq, h = _check_signal(freq, h)
    refine = _check_refine(refine, complex_ok=np.iscomplexobj(h))
    table, half_bw = _search(freq, h, prominence, noise_floor, noise_window, smooth)
    if refine == "fit":
        table, ok = _fit_table(freq, h[:, None], table, half_bw)
        if confirm:
            table = table.take(ok)
    return _in_band(_strongest(table, max_peaks), f_min, f_max)


def _strongest(table: PeakTable, max_peaks: int | None) -> PeakTable:
    if max_peaks is None or len(table) <= max_peaks:
        return table
    return table.take(np.sort(np.argsort(-table.snr, kind="stable")[:max_peaks]))


def _check_refine(refine: str, complex_ok: bool) -> str:
    if refine not in ("auto", "fit", "halfpower"):
        raise PeakError(f"refine must be 'auto', 'fit' or 'halfpower', got {refine!r}")
    if refine == "fit" and not complex_ok:
        raise PeakError("refine='fit' needs a complex FRF; a real indicator has no phase (use 'halfpower')")
    if refine == "auto":
        return "fit" if complex_ok else "halfpower"
    return refine


def _in_band(table: PeakTable, f_min, f_max) -> PeakTable:
    lo = -np.inf if f_min is None else f_min
    hi = np.inf if f_max is None else f_max
    table = table.take((table.frequency_hz >= lo) & (table.frequency_hz <= hi))
    return table.take(np.argsort(table.frequency_hz, kind="stable"))


def _search(freq, h, prominence, noise_floor, noise_window, smooth):
    """Significant peaks with parabola frequency and half-power damping.

    Returns the table and the half-power half-bandwidth (Hz) of each peak
    (estimated from the peak width where the damping is NaN).
    """
    if int(smooth) < 1:
        raise PeakError(f"smooth must be a number of lines >= 1, got {smooth!r}")
    if not prominence > 0:
        raise PeakError(f"prominence must be > 0 (noise deviations), got {prominence!r}")
    mag = np.abs(h)
    sigma, sigma_db = noise_level(h, noise_window)
    if noise_floor is not None:
        sigma = np.broadcast_to(np.asarray(noise_floor, float), mag.shape).copy()
        if np.any(sigma <= 0):
            raise PeakError("noise_floor must be > 0")
    lines, snr, width = _candidates(mag, sigma, sigma_db, prominence, int(smooth))
    n = len(lines)
    f_pk, amp, zeta = np.empty(n), np.empty(n), np.empty(n)
    for i, k in enumerate(lines):
        f_pk[i], amp[i] = _parabola(freq, mag, k)
        zeta[i] = _halfpower(freq, mag, k, f_pk[i], amp[i])
    table = PeakTable(f_pk, zeta, amp, lines, snr, np.full(n, "halfpower"))
    return table, _half_bandwidth(freq, table, width)


def _half_bandwidth(freq, table: PeakTable, width) -> np.ndarray:
    """Half-power half-bandwidth (Hz) of each peak, for sizing fit windows.

    From the damping where known; else from the width at half prominence
    (``width``, lines; a Lorentzian is sqrt(3) half-bandwidths wide at half
    its height); at least two lines.
    """
    df = np.gradient(freq)[table.line]
    guess = 0.5 * np.asarray(width) * df / np.sqrt(3.0)
    hb = np.where(np.isfinite(table.damping), table.damping * table.frequency_hz, guess)
    return np.maximum(hb, 2 * df)


def _fit_table(freq, chans, table: PeakTable, half_bw) -> tuple[PeakTable, np.ndarray]:
    """Refine every peak by a local fit on the channels (n_f, n_chan).

    Returns the new table and a mask of the peaks that the fit accepted
    (the others keep their half-power values).
    """
    f_pk, zeta, method = table.frequency_hz.copy(), table.damping.copy(), table.method.copy()
    ok = np.zeros(len(table), bool)
    for p in range(len(table)):
        res = _fit_peak(freq, chans, p, table.frequency_hz, half_bw)
        if res is not None:
            f_pk[p], zeta[p] = res
            method[p], ok[p] = "fit", True
    return PeakTable(f_pk, zeta, table.amplitude, table.line, table.snr, method), ok


# ---------------------------------------------------------------------------
# shapes
# ---------------------------------------------------------------------------
def operating_shapes(freq: np.ndarray, data: np.ndarray, peak_freqs, input_index: int = 0,
                     part: str = "imag") -> np.ndarray:
    """Quadrature-picked deflection shapes at peaks.

    At resonance a receptance or accelerance is (nearly) imaginary and a
    mobility (nearly) real, so that part of one FRF column at the line
    nearest each peak, across the outputs, approximates the mode shape.

    Parameters
    ----------
    freq : (n_f,) array
        Frequencies in Hz.
    data : (n_f, n_out, n_in) complex array
        FRF matrix (any SI kind; choose ``part`` to match).
    peak_freqs : sequence of float
        Peak frequencies in Hz, inside the band.
    input_index : int
        The input (column) whose responses give the shapes.
    part : {"imag", "real"}
        "imag" for receptance and accelerance, "real" for mobility.

    Returns
    -------
    (n_out, n_peaks) float array
        Each column scaled so that its largest-magnitude entry is +1.
    """
    freq = check_grid(freq, where="operating shapes")
    data = np.asarray(data)
    if data.ndim != 3 or data.shape[0] != len(freq):
        raise GridError(f"operating_shapes needs data (n_f={len(freq)}, n_out, n_in), got {data.shape}")
    if not 0 <= input_index < data.shape[2] and not -data.shape[2] <= input_index < 0:
        raise PeakError(f"input_index {input_index} out of range for {data.shape[2]} inputs")
    if part not in ("imag", "real"):
        raise PeakError(f"part must be 'imag' or 'real', got {part!r}")
    pf = np.atleast_1d(np.asarray(peak_freqs, float))
    half = 0.5 * (freq[1] - freq[0]) if len(freq) > 1 else 0.0
    outside = (pf < freq[0] - half) | (pf > freq[-1] + half)
    if outside.any():
        raise GridError(f"peak at {pf[outside][0]:g} Hz is outside the band {freq[0]:g}-{freq[-1]:g} Hz")
    lines = np.abs(freq[None, :] - pf[:, None]).argmin(axis=1)
    cols = data[lines, :, input_index].T
    shapes = cols.imag if part == "imag" else cols.real
    return _normalise_columns(shapes)


def _normalise_columns(shapes: np.ndarray) -> np.ndarray:
    out = np.array(shapes, dtype=float)
    for j in range(out.shape[1]):
        k = int(np.argmax(np.abs(out[:, j])))
        if out[k, j] == 0:
            raise PeakError(f"shape {j} is zero at every DOF: nothing to normalise")
        out[:, j] /= out[k, j]
    return out


# ---------------------------------------------------------------------------
# FRF wrappers
# ---------------------------------------------------------------------------
def _index(table, which, what: str) -> int:
    if isinstance(which, (int, np.integer)):
        if not -len(table) <= which < len(table):
            raise PeakError(f"{what} index {which} out of range for {len(table)} {what}s")
        return int(which)
    return int(table.locate([which])[0][0])


def _merge(tables: list[PeakTable], freq: np.ndarray) -> PeakTable:
    """Union of peak tables; peaks closer than a quarter half-power bandwidth are one."""
    allp = _concat(tables)
    if len(allp) == 0:
        return allp
    df = np.gradient(freq)[np.clip(allp.line, 0, len(freq) - 1)]
    tol = np.maximum(np.nan_to_num(0.25 * allp.damping * allp.frequency_hz), 1.5 * df)
    kept: list[int] = []
    for i in np.argsort(-allp.amplitude, kind="stable"):
        if all(abs(allp.frequency_hz[i] - allp.frequency_hz[j]) > max(tol[i], tol[j]) for j in kept):
            kept.append(int(i))
    kept_arr = np.array(sorted(kept, key=lambda i: allp.frequency_hz[i]), dtype=int)
    return allp.take(kept_arr)


def pick_peaks(frf: FRF, method: str = "sum", *, output=None, input=None, n_curves: int = 1,
               tracked: bool = True, refine: str = "auto", confirm: bool = True,
               f_min: float | None = None, f_max: float | None = None, max_peaks: int | None = None,
               **search) -> PeakTable:
    """Peaks of an FRF object.

    Parameters
    ----------
    frf : FRF
        The FRF matrix.
    method : {"sum", "cmif", "single"}
        "sum": peaks of :func:`sum_indicator`.
        "cmif": peaks of the first ``n_curves`` CMIF curves, merged.
        "single": peaks of the one FRF chosen by ``output`` and ``input``
        (label, Dof or index; may be left out for a 1 x 1 FRF).
    output, input : str, Dof or int, optional
        For ``method="single"``.
    n_curves : int
        CMIF curves searched (``method="cmif"``); 2 or more find close or
        repeated modes that the first curve shows as one peak. A peak of a
        lower curve is kept only when the fit finds a pole for it, so bumps
        of the residual between modes are dropped (``refine="halfpower"``
        keeps them all).
    tracked : bool
        Track CMIF curves by singular vector (see :func:`cmif`).
    refine : {"auto", "fit", "halfpower"}
        "auto"/"fit": frequencies and damping from a local fit with common
        poles over all the channels of the FRF ("single": that channel);
        "halfpower": from the indicator alone (see :func:`find_peaks`).
    confirm : bool
        With the fit, drop peaks for which it finds no plausible pole.
    f_min, f_max : float, optional
        Band of the reported peaks, Hz.
    max_peaks : int, optional
        Keep only this many peaks, the most significant.
    **search
        Options of the peak search: ``prominence``, ``noise_floor``,
        ``noise_window``, ``smooth`` (see :func:`find_peaks`).

    Returns
    -------
    PeakTable
        Frequencies in Hz; ``line`` indexes ``frf.freq``.
    """
    if not isinstance(frf, FRF):
        raise PeakError(f"pick_peaks needs an FRF object, got {type(frf).__name__}; use find_peaks for arrays")
    refine = _check_refine(refine, complex_ok=True)
    options = dict(prominence=6.0, noise_floor=None, noise_window=101, smooth=3)
    unknown = set(search) - set(options)
    if unknown:
        raise PeakError(f"pick_peaks got unknown options {sorted(unknown)}; search options are {sorted(options)}")
    options.update(search)
    if len(frf.freq) < 5:
        raise GridError(f"{frf.source or 'FRF'}: peak search needs at least 5 lines, got {len(frf.freq)}")
    freq, chans = frf.freq, frf.data.reshape(len(frf.freq), -1)
    if method == "single":
        chans = _single_channel(frf, output, input)
        table, half_bw = _search(freq, chans[:, 0], **options)
        curve = np.zeros(len(table), int)
    elif method == "sum":
        table, half_bw = _search(freq, sum_indicator(frf.data), **options)
        curve = np.zeros(len(table), int)
    elif method == "cmif":
        table, half_bw, curve = _cmif_search(freq, frf.data, int(n_curves), tracked, options)
    else:
        raise PeakError(f"method must be 'sum', 'cmif' or 'single', got {method!r}")
    if refine == "fit":
        table, ok = _fit_table(freq, chans, table, half_bw)
        table = table.take(ok | ((curve == 0) & (not confirm)))
    return _in_band(_strongest(_merge([table], freq), max_peaks), f_min, f_max)


def _single_channel(frf: FRF, output, input) -> np.ndarray:
    if (output is None or input is None) and frf.data.shape[1:] != (1, 1):
        raise PeakError(f"method='single' on a {frf.data.shape[1]} x {frf.data.shape[2]} FRF needs "
                        "output= and input= (label or index)")
    i = 0 if output is None else _index(frf.outputs, output, "output")
    j = 0 if input is None else _index(frf.inputs, input, "input")
    return frf.data[:, i, j][:, None]


def _cmif_search(freq, data, n_curves, tracked, options):
    """Peaks of the first CMIF curves: table, half-bandwidths, curve of each peak."""
    s = _svd(data, tracked)[1]
    n = min(n_curves, s.shape[1])
    if n < 1:
        raise PeakError(f"n_curves must be >= 1, got {n_curves!r}")
    found = [_search(freq, s[:, c], **options) for c in range(n)]
    table = _concat([t for t, _ in found])
    half_bw = np.concatenate([hb for _, hb in found])
    curve = np.concatenate([np.full(len(t), c, dtype=int) for c, (t, _) in enumerate(found)])
    return table, half_bw, curve


def pick_shapes(frf: FRF, peak_freqs, input=0) -> np.ndarray:
    """Quadrature shapes of an FRF object at the peaks (see :func:`operating_shapes`).

    The part taken follows ``frf.kind``: imaginary for receptance and
    accelerance, real for mobility. Rows follow ``frf.outputs``.
    """
    if not isinstance(frf, FRF):
        raise PeakError(f"pick_shapes needs an FRF object, got {type(frf).__name__}")
    part = "real" if frf.kind == "mobility" else "imag"
    if isinstance(peak_freqs, PeakTable):
        peak_freqs = peak_freqs.frequency_hz
    return operating_shapes(frf.freq, frf.data, peak_freqs, _index(frf.inputs, input, "input"), part)


# ---------------------------------------------------------------------------
# peaks over a sweep
# ---------------------------------------------------------------------------
def track_peaks(peaks: list, max_jump: float = 0.2, values=None, max_slope: float = 0.6,
                max_gap: float = 0.25) -> list[np.ndarray]:
    """Follow peaks over a sweep; the result does not depend on how finely the sweep is sampled.

    Tracks live in log frequency against log swept value (``values``; the
    index when None). At each value every track that has two points or more
    predicts its next peak by linear continuation of its last two; a peak
    matches a track when it is within ``log(1 + max_jump)`` of the track's
    last peak *or* of that continuation, so a mode moving fast is followed
    with coarse sampling. Tracks and peaks are paired one-to-one by least
    total mismatch (a track that lost its peak earlier competes too, with a
    handicap of half the tolerance, so a missed peak does not split its track
    but a live track is preferred). Peaks left over start new tracks.
    Finally a track that ends is joined with one that starts later when the
    backward continuation of the later one meets it (within half the
    tolerance): a fast mode first seen as two pieces becomes one track.
    With ``values`` given, a track of one point accepts a faster move, and
    gaps are bridged over a bounded share of the range (see below).

    Parameters
    ----------
    peaks : list of (n_p,) arrays
        Peak frequencies (Hz, > 0) at each swept value.
    max_jump : float
        Relative tolerance of a match (0.2 = 20 %).
    values : (n_values,) array, optional
        Swept values (> 0, increasing), e.g. stiffness in N/m. With them a
        track of one point may follow a peak moving up to ``max_slope`` in
        ``d ln f / d ln value``, and a track bridges a gap of at most
        ``max_gap`` of the swept range (in log value); both are independent
        of the number of values.
    max_slope, max_gap : float
        See ``values``.

    Returns
    -------
    list of (n_values,) arrays
        One per track, Hz, NaN where the track has no peak.
    """
    from scipy.optimize import linear_sum_assignment

    n = len(peaks)
    x = np.log(np.asarray(values, float)) if values is not None else np.arange(n, dtype=float)
    tol = np.log1p(max_jump)
    tracks: list[np.ndarray] = []  # Hz per value, NaN where absent
    logs: list[np.ndarray] = []  # log f per value, NaN where absent
    for v, p in enumerate(peaks):
        hz = np.atleast_1d(np.asarray(p, float))
        hz = hz[np.isfinite(hz) & (hz > 0)]
        lp = np.log(hz)
        cost = np.full((len(logs), len(lp)), np.inf)
        gate = np.full(len(logs), tol)
        for t, tr in enumerate(logs):
            last, pred, x_last, single = _continuation(tr, x, v)
            cost[t] = np.minimum(np.abs(lp - last), np.abs(lp - pred))
            if values is not None:
                if x[v] - x_last > max_gap * (x[-1] - x[0]):
                    gate[t] = -1.0  # lost too long ago: no bridge
                elif single:  # no slope yet: it may move as fast as max_slope
                    gate[t] = max(tol, max_slope * (x[v] - x_last))
        taken = set()
        if cost.size:
            lost = np.array([not (v and np.isfinite(tr[v - 1])) for tr in logs])
            ok = cost <= gate[:, None]
            big = np.where(ok, cost + lost[:, None] * tol / 2, 1e6)  # live tracks come first
            rows, cols = linear_sum_assignment(big)
            for t, j in zip(rows, cols):
                if ok[t, j]:
                    logs[t][v], tracks[t][v] = lp[j], hz[j]
                    taken.add(j)
        for j in range(len(lp)):
            if j not in taken:
                logs.append(np.full(n, np.nan))
                tracks.append(np.full(n, np.nan))
                logs[-1][v], tracks[-1][v] = lp[j], hz[j]
    return _join_pieces(logs, tracks, x, tol / 2)


def _continuation(tr: np.ndarray, x: np.ndarray, v: int) -> tuple[float, float, float, bool]:
    """Last log peak of a track before value ``v``, its linear continuation to ``x[v]``, its x, and
    whether the track has a single point (no slope)."""
    k = np.flatnonzero(np.isfinite(tr[:v]))
    last = tr[k[-1]]
    if len(k) < 2:
        return last, last, x[k[-1]], True
    a, b = k[-2], k[-1]
    return last, last + (tr[b] - tr[a]) / (x[b] - x[a]) * (x[v] - x[b]), x[b], False


def _join_pieces(logs: list, tracks: list, x: np.ndarray, tol: float) -> list:
    """Join a track that ends with a later-starting one that continues it (best match first); Hz tracks."""
    while True:
        best = None
        for a, ta in enumerate(logs):
            ka = np.flatnonzero(np.isfinite(ta))
            for b, tb in enumerate(logs):
                kb = np.flatnonzero(np.isfinite(tb))
                if a == b or kb[0] <= ka[-1] or len(kb) < 2:
                    continue
                i, j0, j1 = ka[-1], kb[0], kb[1]
                back = tb[j0] + (tb[j1] - tb[j0]) / (x[j1] - x[j0]) * (x[i] - x[j0])
                err = abs(back - ta[i])
                if err <= tol and (best is None or err < best[0]):
                    best = (err, a, b)
        if best is None:
            return tracks
        _, a, b = best
        for lst in (logs, tracks):
            lst[a] = np.where(np.isfinite(lst[a]), lst[a], lst[b])
            del lst[b]
