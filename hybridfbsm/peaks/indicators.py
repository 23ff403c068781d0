"""Mode indicators of an FRF matrix (sum, CMIF) and the robust noise estimate of the peak test."""
from __future__ import annotations

import numpy as np

from .table import _DB, _MED_COMPLEX, _MED_REAL, _TINY, PeakError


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
    data = np.asarray(data)
    if data.ndim != 3:
        raise PeakError(f"cmif needs data of shape (n_f, n_out, n_in), got {data.shape}")
    u, s, vh = np.linalg.svd(data, full_matrices=False)
    if not tracked or s.shape[1] < 2 or len(s) < 2:
        return u, s, vh
    # the best matching of line k's vectors to line k-1's, as found from the unordered vectors; the
    # order of line k composes the steps before it (the matching does not depend on how rows are numbered)
    overlap = np.abs(np.einsum("kai,kaj->kij", u[:-1].conj(), u[1:]))  # (n_f - 1, r_prev, r_new)
    if s.shape[1] == 2:  # two curves: keep or swap, whichever overlaps more; line k is swapped an odd number of times
        swap = overlap[:, 0, 1] + overlap[:, 1, 0] > overlap[:, 0, 0] + overlap[:, 1, 1]
        odd = np.concatenate([[0], np.cumsum(swap)]) % 2
        order = np.where(odd[:, None] == 1, [1, 0], [0, 1])
    else:
        from scipy.optimize import linear_sum_assignment

        step = np.array([linear_sum_assignment(-o)[1] for o in overlap])
        order = np.empty((len(s), s.shape[1]), dtype=int)
        order[0] = np.arange(s.shape[1])
        for k in range(1, len(s)):
            order[k] = step[k - 1][order[k - 1]]
    u = np.take_along_axis(u, order[:, None, :], axis=2)
    s = np.take_along_axis(s, order, axis=1)
    vh = np.take_along_axis(vh, order[:, :, None], axis=1)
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
