"""Bearing connectors of a job (used by setup, sweeps, campbell, operate, tpa).

:func:`bearing_connector` turns a shaft bearing (:class:`~hybridfbsm.coupling.BearingSpec`)
and a hull node into a coupling connector (offsets and full matrices kept,
optionally translations only); :func:`reliability` is the stage that checks
the virtual-point DOFs each connector row uses.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from ...coupling import Connector
from ...dofs import Dof
from ...errors import ConfigError
from ..result import Inputs


def _bearing_connector(bearing, hull_node: int, freq: np.ndarray, translations_only: bool = False,
                       vp_dofs: int | None = None) -> tuple[Connector, list[str], list[Dof]]:
    """The coupling connector of one shaft bearing (:class:`~hybridfbsm.coupling.BearingSpec`) joined to a hull node.

    Offset spring points and full 6x6 matrices are kept
    (:meth:`~hybridfbsm.coupling.Connector.from_bearing`); the hull side
    joins at ``hull_node`` (the virtual point at the spring point).
    ``translations_only`` drops the bearing's rotational rows and columns
    (:func:`neglected_by_translations_only` says what that neglects).
    ``vp_dofs`` is the number of DOFs of the virtual point at ``hull_node``
    (None: a measured node); rotational rows meeting a 3-DOF point are refused.

    Returns
    -------
    (Connector, directions, shaft DOFs)
    """
    if translations_only:
        bearing = _translations_of(bearing)
    rot = [d for d in bearing.directions if d.startswith("R")]
    if rot and vp_dofs == 3:
        raise ConfigError(f"connection {bearing.name!r}: the bearing acts in {rot} (rotational rows of its 6x6) "
                          f"but the virtual point at hull node {hull_node} has 3 DOFs (no {', '.join(rot)}); set "
                          "n_dof = 6 on the point or translations_only = true on the connection")
    con = Connector.from_bearing(bearing, bearing.dofs_at(hull_node, "hull"), freq=freq)
    return con, list(bearing.directions), list(con.dofs_b)


def _translations_of(bearing):
    """The bearing restricted to its translational directions (a new BearingSpec)."""
    keep = [d for d in bearing.directions if not d.startswith("R")]
    if not keep:
        raise ConfigError(f"connection {bearing.name!r}: translations_only leaves no direction (it acts in "
                          f"{list(bearing.directions)})")
    return replace(bearing, directions=tuple(keep))


def neglected_by_translations_only(bearing, freq: np.ndarray) -> str:
    """What joining ``bearing`` by translations only neglects, in words (with the largest terms dropped)."""
    axes = bearing.axes
    rot = [a for a in axes if a >= 3]
    if not rot:
        return f"{bearing.name}: translations only changes nothing (it acts in {list(bearing.directions)})."
    K, _ = bearing.matrices(bearing.grid(freq))
    K = np.abs(K if K.ndim == 2 else K[0])
    from ...dofs import AXES

    terms = sorted(((K[i, j], f"K[{AXES[i]},{AXES[j]}]") for i in axes for j in axes if (i >= 3 or j >= 3)
                    and K[i, j] > 0), reverse=True)[:4]
    listed = ", ".join(f"{n} = {v:.3g}" for v, n in terms)
    return (f"{bearing.name}: translations only: joins {[d for d in bearing.directions if not d.startswith('R')]} "
            f"and neglects the rotational rows {[AXES[a] for a in rot]}: the tilt/torsion stiffness and its cross "
            f"terms ({listed}; N m/rad, N/rad) and the hull seat's rotations at the spring point. The shaft "
            "node's rotation still moves the spring point through the rigid offset.")


def _points(inp: Inputs) -> list:
    """The job's virtual points, with noise weights where ``weights = "noise"``."""
    from ...reliability import noise_weights

    how = {vp.name: vp.weights for vp in inp.job.settings.hull.virtual_points}  # checked when the job was read
    return [noise_weights(inp.hull_frf, vp) if how.get(vp.name) == "noise" else vp for vp in inp.points]


def _row_stiffness(con: Connector) -> np.ndarray:
    """Direct (diagonal) complex stiffness of each row (N/m), at the first line when frequency-dependent."""
    k = np.asarray(con.stiffness, complex)
    if con.freq is not None and k.ndim >= 1:
        k = k[0]
    if k.ndim == 2:  # a full matrix: its diagonal
        k = np.diagonal(k)
    return np.array(np.broadcast_to(k, (con.size,)))


def _with_row_stiffness(con: Connector, rows: list, value) -> Connector:
    """``con`` with the direct stiffness of ``rows`` set to ``value`` (N/m); cross terms and the rest kept."""
    k = np.array(np.asarray(con.stiffness, complex))
    full = k.ndim == (3 if con.freq is not None else 2)
    if not full:
        k = np.array(np.broadcast_to(k, ((len(con.freq),) if con.freq is not None and k.ndim else ()) + (con.size,)))
        k[..., rows] = value
        return replace(con, stiffness=k)
    idx = np.asarray(rows)
    k[..., idx, idx] = value
    return replace(con, stiffness=k)
