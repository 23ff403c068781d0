"""Refinement of a peak: parabola and half-power points, local rational fit with common poles.

See "How a peak is refined" in :mod:`hybridfbsm.peaks`.
"""
from __future__ import annotations

import numpy as np

from .table import _DB, _TINY, PeakTable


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
