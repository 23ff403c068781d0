"""Peaks followed over a parameter sweep (:func:`track_peaks`)."""
from __future__ import annotations

import numpy as np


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
            for t, j in zip(rows, cols, strict=True):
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
