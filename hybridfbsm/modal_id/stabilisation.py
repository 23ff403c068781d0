"""Stabilisation diagram: poles over model orders, with stability labels.

A pole of order p is compared with the nearest pole (in frequency) of the
previous computed order. It is *stable in frequency* when the relative
frequency change is below ``freq_tol``, *in damping* when the relative
damping change is below ``damping_tol``, and *in vector* when
``1 - MAC`` of the two participation vectors is below ``vector_tol``.
``run`` counts how many consecutive lower orders a pole has been fully
stable against.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .lscf import OrderPoles

#: status codes, from least to most stable
STATUS = {0: "new", 1: "frequency", 2: "frequency+damping", 3: "frequency+vector", 4: "stable"}
_STYLE = {0: ("x", "0.65", "new"), 1: ("_", "tab:orange", "stable frequency"),
          2: ("d", "tab:green", "stable frequency + damping"), 3: ("v", "tab:purple", "stable frequency + vector"),
          4: ("o", "tab:red", "stable (all)")}


@dataclass(frozen=True)
class Criteria:
    """Stability tolerances between consecutive orders.

    Attributes
    ----------
    freq_tol : float
        Relative frequency change (-), default 1 %.
    damping_tol : float
        Relative damping change (-), default 5 %.
    vector_tol : float
        1 - MAC of the participation vectors (-), default 2 %.
    """

    freq_tol: float = 0.01
    damping_tol: float = 0.05
    vector_tol: float = 0.02


def vector_mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """MAC between matching rows of two complex arrays (n, k) -> (n,)."""
    num = np.abs(np.sum(a.conj() * b, axis=-1)) ** 2
    den = np.sum(np.abs(a) ** 2, axis=-1) * np.sum(np.abs(b) ** 2, axis=-1)
    return np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)


@dataclass
class StabilisationDiagram:
    """Poles per model order with stability labels (a result, not a GUI).

    Attributes
    ----------
    orders : list of OrderPoles
        Poles of each computed order.
    status : list of (n,) int arrays
        Stability code per pole (see :data:`STATUS`).
    run : list of (n,) int arrays
        Consecutive fully stable orders per pole.
    criteria : Criteria
    selected_hz : (n_modes,) array
        Frequencies of the selected modes (filled by the selection).
    indicator : (freq_hz, values) or None
        A sum-of-magnitudes curve drawn behind the poles.
    """

    orders: list
    status: list
    run: list
    criteria: Criteria
    selected_hz: np.ndarray = field(default_factory=lambda: np.zeros(0))
    indicator: tuple | None = None

    def table(self):
        """All poles as a pandas DataFrame (order, frequency_hz, damping, status, run)."""
        import pandas as pd

        rows = [dict(order=o.order, frequency_hz=f, damping=z, status=STATUS[int(s)], run=int(r))
                for o, st, ru in zip(self.orders, self.status, self.run, strict=True)
                for f, z, s, r in zip(o.freq_hz, o.damping, st, ru, strict=True)]
        return pd.DataFrame(rows, columns=["order", "frequency_hz", "damping", "status", "run"])

    def plot(self, ax=None):
        """Draw the diagram on ``ax`` (a new Figure's axes when None); returns the axes.

        No pyplot state is touched: without ``ax`` a ``matplotlib.figure.Figure``
        is created and its axes returned (``ax.figure.savefig(...)``).
        """
        if ax is None:
            from matplotlib.figure import Figure

            ax = Figure(figsize=(9, 5.5)).add_subplot()
        for code, (marker, colour, label) in _STYLE.items():
            f = [o.freq_hz[st == code] for o, st in zip(self.orders, self.status, strict=True)]
            y = [np.full(len(ff), o.order) for ff, o in zip(f, self.orders, strict=True)]
            if f and sum(len(ff) for ff in f):
                ax.plot(np.concatenate(f), np.concatenate(y), linestyle="none", marker=marker, color=colour,
                        markersize=4, markerfacecolor="none" if code < 4 else colour, label=label)
        for k, fs in enumerate(self.selected_hz):
            ax.axvline(fs, color="k", linewidth=0.7, linestyle="--", label="selected" if k == 0 else None)
        if self.indicator is not None:
            twin = ax.twinx()
            twin.semilogy(self.indicator[0], self.indicator[1], color="tab:blue", linewidth=0.8, alpha=0.6)
            twin.set_ylabel("sum |H|")
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("model order")
        ax.legend(loc="upper left", fontsize="small")
        return ax

    def save(self, path) -> None:
        """Write the plot to an image file (atomically: temporary name, then rename)."""
        from pathlib import Path

        from hybridfbsm.importers._io import publish

        path = Path(path)
        ax = self.plot()
        tmp = path.with_name(f".{path.name}.tmp{path.suffix}")
        try:
            ax.figure.savefig(tmp, dpi=120, bbox_inches="tight")
            publish(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)


def stabilise(orders: list[OrderPoles], criteria: Criteria = Criteria()) -> StabilisationDiagram:
    """Label every pole by comparing it with the previous computed order.

    Parameters
    ----------
    orders : list of OrderPoles
        Increasing orders.
    criteria : Criteria

    Returns
    -------
    StabilisationDiagram
    """
    status, runs = [], []
    for k, cur in enumerate(orders):
        if k == 0:
            st, ru = np.zeros(len(cur.poles), int), np.zeros(len(cur.poles), int)
        else:
            st, ru = _compare(orders[k - 1], cur, criteria, runs[-1])
        status.append(st)
        runs.append(ru)
    return StabilisationDiagram(list(orders), status, runs, criteria)


def _compare(prev: OrderPoles, cur: OrderPoles, c: Criteria, prev_run: np.ndarray):
    n = len(cur.poles)
    if n == 0 or len(prev.poles) == 0:
        return np.zeros(n, int), np.zeros(n, int)
    near = np.argmin(np.abs(cur.freq_hz[:, None] - prev.freq_hz[None, :]), axis=1)
    df = np.abs(cur.freq_hz - prev.freq_hz[near]) / cur.freq_hz
    dz = np.abs(cur.damping - prev.damping[near]) / np.maximum(np.abs(cur.damping), 1e-12)
    dv = 1 - vector_mac(cur.participation, prev.participation[near])
    ok_f, ok_z, ok_v = df < c.freq_tol, dz < c.damping_tol, dv < c.vector_tol
    st = np.where(ok_f, 1, 0)
    st = np.where(ok_f & ok_z, 2, st)
    st = np.where(ok_f & ok_v, 3, st)
    st = np.where(ok_f & ok_z & ok_v, 4, st)
    run = np.where(st == 4, prev_run[near] + 1, 0)
    return st, run
