"""Local maxima of a sampled signal with their prominences and widths.

The definitions are those of ``scipy.signal.find_peaks``, ``peak_prominences``
and ``peak_widths`` (and the tests compare with them), written with numpy
alone: importing ``scipy.signal`` loads ``scipy.stats`` and costs about
0.6 s per process, more than the peak search of a whole job.
"""
from __future__ import annotations

import numpy as np


def local_maxima(x: np.ndarray) -> np.ndarray:
    """Indices of the local maxima of ``x`` (1-D), the ends excluded.

    A flat top (equal neighbouring values, lower on both sides) gives one
    maximum at its middle sample (the left one of two middles).

    Parameters
    ----------
    x : (n,) float array

    Returns
    -------
    (m,) int array, increasing.
    """
    x = np.asarray(x, float)
    if len(x) < 3:
        return np.zeros(0, int)
    # runs of equal values: a run is a maximum when both its neighbours are lower (and it is not at an end)
    start = np.flatnonzero(np.concatenate([[True], x[1:] != x[:-1]]))
    end = np.concatenate([start[1:], [len(x)]]) - 1
    v = x[start]
    inner = (start > 0) & (end < len(x) - 1)
    top = np.zeros(len(start), bool)
    top[1:-1] = (v[1:-1] > v[:-2]) & (v[1:-1] > v[2:])
    top &= inner
    return (start[top] + end[top]) // 2


def prominences(x: np.ndarray, peaks: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Prominence of each peak and the bases it is measured from.

    On each side, the lowest sample between the peak and the first sample
    higher than the peak (or the end); the prominence is the peak's height
    above the higher of the two minima. The left base is the rightmost
    position of its minimum, the right base the leftmost.

    Parameters
    ----------
    x : (n,) float array
    peaks : (m,) int array
        All the local maxima of ``x`` (:func:`local_maxima`), increasing.

    Returns
    -------
    prominence : (m,) float array
        Units of ``x``.
    left_base, right_base : (m,) int arrays
    """
    x = np.asarray(x, float)
    peaks = np.asarray(peaks, int)
    if len(peaks) == 0:
        return np.zeros(0), np.zeros(0, int), np.zeros(0, int)
    # between two neighbouring maxima (and from an end to its nearest one) the signal falls, then rises:
    # a walk from a peak takes in whole valleys, up to the nearest higher peak on each side
    starts = np.concatenate([[0], peaks])
    low = np.minimum.reduceat(x, starts)                             # valley j: x[starts[j] : starts[j+1]]
    seg = np.repeat(np.arange(len(starts)), np.diff(np.concatenate([starts, [len(x)]])))
    at_min = x == low[seg]
    pos = np.arange(len(x))
    first = np.minimum.reduceat(np.where(at_min, pos, len(x)), starts)
    last = np.maximum.reduceat(np.where(at_min, pos, -1), starts)
    top = x[peaks].tolist()
    left = _walk(top, low[:-1].tolist(), last[:-1].tolist(), range(len(top)))
    right = _walk(top, low[1:].tolist(), first[1:].tolist(), range(len(top) - 1, -1, -1))
    left, right = np.array(left, int), np.array(right, int)
    return x[peaks] - np.maximum(x[left], x[right]), left, right


def _walk(top, low, where, order) -> list:
    """For each peak (taken in ``order``), the position of the lowest valley before the nearest higher peak.

    ``low[k]``, ``where[k]``: the valley beside peak k on the side walked
    from; a tie goes to the valley nearer the peak.
    """
    base = [0] * len(top)
    stack = []                                                      # (peak, lowest valley it owns)
    for k in order:
        best = (low[k], where[k])
        while stack and top[stack[-1][0]] <= top[k]:
            owned = stack.pop()[1]
            if owned[0] < best[0]:
                best = owned
        base[k] = best[1]
        stack.append((k, best))
    return base


def widths(x: np.ndarray, peaks: np.ndarray, prominence: np.ndarray, left_base: np.ndarray,
           right_base: np.ndarray, rel_height: float = 0.5) -> np.ndarray:
    """Width of each peak (samples) at ``rel_height`` of its prominence below the top.

    From the peak, each side walks to the first sample at or below that
    height (at most to its base) and interpolates linearly between it and
    its inner neighbour.

    Parameters
    ----------
    x : (n,) float array
    peaks, prominence, left_base, right_base
        As from :func:`local_maxima` and :func:`prominences`.
    rel_height : float
        Fraction of the prominence (0.5: half the prominence).

    Returns
    -------
    (m,) float array
        Samples (fractional).
    """
    x = np.asarray(x, float)
    out = np.empty(len(peaks))
    for k, (p, lb, rb) in enumerate(zip(peaks, left_base, right_base, strict=True)):
        height = x[p] - prominence[k] * rel_height
        low = np.flatnonzero(x[lb + 1:p + 1] <= height)
        i = lb + 1 + low[-1] if len(low) else lb
        left_ip = float(i)
        if x[i] < height:
            left_ip += (height - x[i]) / (x[i + 1] - x[i])
        low = np.flatnonzero(x[p:rb] <= height)
        i = p + low[0] if len(low) else rb
        right_ip = float(i)
        if x[i] < height:
            right_ip -= (height - x[i]) / (x[i - 1] - x[i])
        out[k] = right_ip - left_ip
    return out
