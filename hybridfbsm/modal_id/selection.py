"""Automatic pole selection from a stabilisation diagram (no GUI).

Rules (see docs/modal_id.md):

1. Candidates are the poles that are stable in frequency, damping and
   vector against ``min_run`` consecutive lower orders, with damping in
   (0, ``max_damping``).
2. Candidates are clustered by complete linkage on the distance
   ``max(|df|/f / freq_tol, |dz|/z / damping_tol, (1 - MAC) / vector_tol)``
   cut at 1, so that every pair inside a cluster lies within all three
   tolerances.
3. A cluster is kept when its poles come from at least ``min_orders``
   distinct model orders.
4. A mode is the cluster's median frequency and median damping; its pole
   vector is that of the member nearest to the median.
5. Kept clusters closer than the tolerances to a larger kept cluster (a
   mode split in two by scatter) are dropped.

After the LSFD fit (:func:`hybridfbsm.modal_id.identify`), :func:`weak_poles`
tells apart the poles that are not modes: stable in far fewer orders than
the file's other modes, or with a damping far from their neighbours' and a
low MPC.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .stabilisation import StabilisationDiagram, vector_mac


@dataclass(frozen=True)
class SelectionRules:
    """Tolerances of the automatic pole selection.

    Attributes
    ----------
    min_run : int
        Consecutive fully stable orders a candidate pole needs (default 1).
    max_damping : float
        Largest damping ratio accepted (-), default 0.2.
    freq_tol, damping_tol, vector_tol : float
        Cluster tolerances: relative frequency (0.5 %), relative damping
        (30 %) and 1 - MAC of the pole vectors (5 %).
    min_orders : int or None
        Distinct orders a cluster needs; None: max(3, 15 % of the orders).
    min_contribution : float
        After the LSFD fit, modes whose own peak response is below this
        fraction of the measured response at their frequency are dropped
        (default 0.25; see :func:`hybridfbsm.modal_id.contribution`).
    max_contribution : float
        A mode whose own peak response exceeds this multiple of the measured
        response, with another mode within 0.25 zeta f, is one of a set of
        near-coincident poles whose residues cancel: the one with the fewest
        stable poles in its cluster is dropped and the fit redone, until none
        is left (default 5).
    contribution_per_reference : bool
        Judge ``min_contribution`` per reference (the largest ratio over the
        input columns, see :func:`hybridfbsm.modal_id.contribution`) instead
        of over the whole FRF matrix, so that a mode only one reference
        excites is not dropped beside a large mode of another reference
        (default False: the whole matrix; docs/modal_id.md, step 6).
    stable_share : float
        After the fit, a mode whose cluster is stable in fewer than this
        share of the orders in which the other selected modes are stable
        (the median of their distinct-order counts) is a weak pole, not a
        mode (default 0.25; docs/modal_id.md, step 8).
    damping_factor, weak_mpc : float
        A mode whose damping is more than ``damping_factor`` times (or less
        than 1 / that) the median damping of its nearest four selected
        neighbours, and whose MPC is below ``weak_mpc``, is a weak pole too
        (defaults 5 and 0.99).
    """

    min_run: int = 1
    max_damping: float = 0.2
    freq_tol: float = 0.005
    damping_tol: float = 0.3
    vector_tol: float = 0.05
    min_orders: int | None = None
    min_contribution: float = 0.25
    max_contribution: float = 5.0
    contribution_per_reference: bool = False
    stable_share: float = 0.25
    damping_factor: float = 5.0
    weak_mpc: float = 0.99


@dataclass(frozen=True)
class Selected:
    """Modes picked from a diagram: poles (rad/s), frequency (Hz), damping, pole vectors, cluster sizes,
    and the number of distinct model orders each cluster's poles come from."""

    poles: np.ndarray
    freq_hz: np.ndarray
    damping: np.ndarray
    participation: np.ndarray
    n_members: np.ndarray
    n_orders: np.ndarray | None = None

    def take(self, keep: np.ndarray) -> Selected:
        """The modes where ``keep`` is True."""
        orders = None if self.n_orders is None else self.n_orders[keep]
        return Selected(self.poles[keep], self.freq_hz[keep], self.damping[keep], self.participation[keep],
                        self.n_members[keep], orders)


def _candidates(diagram: StabilisationDiagram, rules: SelectionRules):
    rows = []
    for o, run in zip(diagram.orders, diagram.run, strict=True):
        ok = (run >= rules.min_run) & (o.damping > 0) & (o.damping < rules.max_damping)
        for k in np.flatnonzero(ok):
            rows.append((o.order, o.freq_hz[k], o.damping[k], o.participation[k]))
    return rows


def _distance(f, z, vec, rules):
    """Selection distance of every candidate pair; pairs farther than ``freq_tol`` apart get 2 (> the cut at 1).

    Candidates are split where the sorted frequencies leave a relative gap
    above ``freq_tol``; a pair across such a gap is farther than 1 whatever
    its damping and vector, so only the blocks of each run are computed.
    Complete linkage cut at 1 gives the same clusters as with the full matrix.
    """
    out = np.full((len(f), len(f)), 2.0)
    order = np.argsort(f, kind="stable")
    fs = f[order]
    breaks = np.flatnonzero(np.diff(fs) / np.maximum(fs[1:], 1e-300) > rules.freq_tol) + 1
    for idx in np.split(order, breaks):
        out[np.ix_(idx, idx)] = _block_distance(f[idx], z[idx], vec[idx], rules)
    return out


def _block_distance(f, z, vec, rules):
    df = np.abs(f[:, None] - f[None, :]) / np.maximum(f[:, None], f[None, :]) / rules.freq_tol
    dz = np.abs(z[:, None] - z[None, :]) / np.maximum(z[:, None], z[None, :]) / rules.damping_tol
    num = np.abs(vec.conj() @ vec.T) ** 2
    norm = np.sum(np.abs(vec) ** 2, axis=1)
    dv = (1 - num / np.outer(norm, norm)) / rules.vector_tol
    return np.maximum(np.maximum(df, dz), dv)


def _clusters(dist: np.ndarray) -> np.ndarray:
    from scipy.cluster.hierarchy import fcluster, linkage
    from scipy.spatial.distance import squareform

    if len(dist) == 1:
        return np.array([1])
    np.fill_diagonal(dist, 0.0)
    tree = linkage(squareform(dist, checks=False), method="complete")
    return fcluster(tree, t=1.0, criterion="distance")


def select_poles(diagram: StabilisationDiagram, rules: SelectionRules = SelectionRules()) -> Selected:
    """Pick physical modes from a stabilisation diagram by clustering its stable poles.

    Parameters
    ----------
    diagram : StabilisationDiagram
    rules : SelectionRules

    Returns
    -------
    Selected
        Modes sorted by frequency (possibly none).
    """
    n_in = diagram.orders[0].participation.shape[1] if diagram.orders else 1
    rows = _candidates(diagram, rules)
    if not rows:
        return _empty(n_in)
    order = np.array([r[0] for r in rows])
    f = np.array([r[1] for r in rows])
    z = np.array([r[2] for r in rows])
    vec = np.array([r[3] for r in rows])
    labels = _clusters(_distance(f, z, vec, rules))
    need = rules.min_orders or max(3, int(np.ceil(0.15 * len(diagram.orders))))
    modes = []
    for lab in np.unique(labels):
        idx = np.flatnonzero(labels == lab)
        if len(np.unique(order[idx])) < need:
            continue
        fm, zm = np.median(f[idx]), np.median(z[idx])
        best = idx[np.argmin(np.abs(f[idx] - fm) / fm + np.abs(z[idx] - zm) / zm)]
        modes.append((fm, zm, vec[best], len(idx), len(np.unique(order[idx]))))
    modes = _drop_duplicates(modes, rules)
    if not modes:
        return _empty(n_in)
    modes.sort(key=lambda m: m[0])
    fm = np.array([m[0] for m in modes])
    zm = np.array([m[1] for m in modes])
    wn = 2 * np.pi * fm
    poles = -zm * wn + 1j * wn * np.sqrt(1 - zm ** 2)
    return Selected(poles, fm, zm, np.array([m[2] for m in modes]), np.array([m[3] for m in modes]),
                    np.array([m[4] for m in modes]))


def _drop_duplicates(modes, rules):
    modes = sorted(modes, key=lambda m: -m[3])
    kept = []
    for m in modes:
        dup = any(abs(m[0] - k[0]) / k[0] < rules.freq_tol
                  and 1 - vector_mac(m[2][None], k[2][None])[0] < rules.vector_tol for k in kept)
        if not dup:
            kept.append(m)
    return kept


def _empty(n_in: int) -> Selected:
    return Selected(np.zeros(0, complex), np.zeros(0), np.zeros(0), np.zeros((0, n_in), complex),
                    np.zeros(0, int), np.zeros(0, int))


def weak_poles(chosen: Selected, mpc_values: np.ndarray, rules: SelectionRules) -> list[str]:
    """Per selected mode, why it is a weak pole rather than a mode ("" for a mode).

    1. Stability share: the mode's distinct stable orders against the
       median of the other selected modes' counts; below
       ``rules.stable_share`` it is weak.
    2. Damping and MPC: damping more than ``rules.damping_factor`` times
       (or below 1 / that) the median of its four nearest selected
       neighbours' (by frequency), with MPC below ``rules.weak_mpc``.

    Both need at least two other selected modes to compare with.
    """
    n = len(chosen.poles)
    out = [""] * n
    if n < 3 or chosen.n_orders is None:
        return out
    f, z, no = chosen.freq_hz, chosen.damping, chosen.n_orders.astype(float)
    for k in range(n):
        others = np.delete(np.arange(n), k)
        share = no[k] / np.median(no[others])
        near = others[np.argsort(np.abs(f[others] - f[k]), kind="stable")[:4]]
        ratio = z[k] / np.median(z[near])
        why = []
        if share < rules.stable_share:
            why.append(f"stable in {int(no[k])} orders, {share:.2f} of the other modes' {np.median(no[others]):g}")
        if (ratio > rules.damping_factor or ratio < 1 / rules.damping_factor) and mpc_values[k] < rules.weak_mpc:
            why.append(f"damping {ratio:.1f} x its neighbours' with MPC {mpc_values[k]:.2f}")
        out[k] = "; ".join(why)
    return out
