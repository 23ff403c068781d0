"""Peak search on one signal, the FRF wrappers and quadrature shapes.

See "How a peak is accepted" in :mod:`hybridfbsm.peaks`.
"""
from __future__ import annotations

import numpy as np

from ..errors import GridError
from ..frf import FRF, check_grid
from .indicators import _svd, noise_level, sum_indicator
from .maxima import local_maxima, prominences, widths
from .refine import _fit_table, _half_bandwidth, _halfpower, _parabola
from .table import _DB, _TINY, PeakError, PeakTable, _concat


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

    sm = uniform_filter1d(mag, smooth, mode="nearest") if smooth > 1 else mag
    # the ends count as high ground: a peak must come down on both sides
    wall = 2.0 * sm.max() + 1.0
    sm_p = np.concatenate([[wall], sm, [wall]])
    ys_p = _DB * np.log(np.maximum(sm_p, _TINY))
    idx = local_maxima(sm_p)
    if len(idx) == 0:
        return idx, np.zeros(0), np.zeros(0)
    prom, left, right = prominences(sm_p, idx)
    # dB is monotone in the magnitude: the same bases, the prominence in dB between them
    prom_db = ys_p[idx] - np.maximum(ys_p[left], ys_p[right])
    snr = np.minimum(prom / sigma[idx - 1], prom_db / sigma_db[idx - 1])
    keep = snr >= prominence
    width = widths(sm_p, idx[keep], prom[keep], left[keep], right[keep], rel_height=0.5)
    idx, snr = idx[keep] - 1, snr[keep]
    # the raw maximum near the smoothed one, away from the very ends
    r = smooth // 2
    lows = np.maximum(idx - r, 0)
    raw = np.array([lo + int(np.argmax(mag[lo:i + r + 1])) for lo, i in zip(lows, idx, strict=True)], dtype=int)
    raw, first = np.unique(np.clip(raw, 1, len(mag) - 2), return_index=True)
    return raw, snr[first], width[first]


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
        linear and in dB terms (see the notes of :mod:`hybridfbsm.peaks`). Default 6.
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

    Parameters
    ----------
    frf : FRF
    peak_freqs : sequence of float, or PeakTable
        Peak frequencies (Hz).
    input : int, Dof or label
        The input (column) whose responses give the shapes.
    """
    if not isinstance(frf, FRF):
        raise PeakError(f"pick_shapes needs an FRF object, got {type(frf).__name__}")
    part = "real" if frf.kind == "mobility" else "imag"
    if isinstance(peak_freqs, PeakTable):
        peak_freqs = peak_freqs.frequency_hz
    return operating_shapes(frf.freq, frf.data, peak_freqs, _index(frf.inputs, input, "input"), part)

