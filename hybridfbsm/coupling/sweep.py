"""Parameter sweeps of an assembly: a low-rank update of the interface problem per value.

:class:`_Sweeps` holds :meth:`Assembly.sweep <hybridfbsm.coupling.Assembly.sweep>`; it relies on the
assembly's ``connectors``, ``_grid``, ``_plan``, ``_blocks`` and ``_per_line_bytes``.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from ..errors import ConfigError
from ..frf import FRF, check_kind
from ._blocks import _full, _part, _table
from .connector import Connector
from .kernels import (
    _chunks,
    condition_messages,
    interface_condition,
    interface_system,
    sweep_reduced,
    weak_connector_rows,
)
from .results import SweepResult


class _Sweeps:
    """The sweep methods of :class:`~hybridfbsm.coupling.Assembly` (a mixin)."""

    def sweep(self, connector: str | Sequence[str], parameter: str, values, outputs, inputs,
              kind: str = "receptance", freq=None, *, directions=None, resample: bool = False,
              memory_mb: float | None = 256.0, condition_at=(), cond_warn: float = 1e8) -> SweepResult:
        """Coupled FRFs for a list of values of one or more connectors' parameter.

        The substructure FRFs and the base interface solve are reused; each
        value is a low-rank update of the interface problem
        (:func:`sweep_reduced`), equal to a fresh coupling to round-off.

        Parameters
        ----------
        connector : str or list of str
            Connector(s) varied together.
        parameter : {"stiffness", "damping", "scale"}
            "stiffness" (N/m) or "damping" (N s/m): per-direction connectors;
            each value is a scalar given to every selected direction, or a
            sequence with one entry per selected row (all connectors
            concatenated). "scale": the connectors' whole impedance is
            multiplied by each value (any form).
        values : sequence
        outputs, inputs, kind, freq, resample, memory_mb : as in :meth:`couple`
        directions : sequence of int or str, optional
            Rows of each connector that vary: 0-based row numbers, or global
            directions such as ``["Y", "Z"]`` (matched with the rows' axes on
            side a); default all.
        condition_at : sequence of int, optional
            Indices into ``values`` at which to form the interface matrix
            and report its condition number per line and the warning text
            of :meth:`couple` (not issued): ``SweepResult.condition`` and
            ``condition_warnings``. The sweep's own blocks serve, so no
            further coupling is needed.
        cond_warn : float
            Condition number above which a line is reported.

        Returns
        -------
        SweepResult
        """
        check_kind(kind)
        names = [connector] if isinstance(connector, str) else list(connector)
        if parameter not in ("stiffness", "damping", "scale"):
            raise ConfigError(f"sweep parameter {parameter!r}: expected 'stiffness', 'damping' or 'scale'")
        if parameter == "scale" and directions is not None:
            raise ConfigError("sweep: 'scale' multiplies whole connectors; directions apply to 'stiffness' and "
                              "'damping' only")
        values = list(values)
        if not values:
            raise ConfigError("sweep: no values")
        f = self._grid(freq, resample)[0]
        rows, overrides, C = self._sweep_rows(names, parameter, directions, f, resample)
        plan = self._plan(outputs, inputs, f, resample, overrides)
        vals = [np.asarray(v, complex) for v in values]
        scalar = all(v.ndim == 0 for v in vals)
        if not scalar and (parameter == "scale" or any(v.shape != (len(rows),) for v in vals)):
            raise ConfigError(f"sweep: each value must be a scalar or (for stiffness/damping) {len(rows)} numbers")
        n_v, n_o, n_i = len(vals), len(plan.outputs), len(plan.inputs)
        data = np.empty((len(f), n_v, n_o, n_i), complex)  # line first: chunks contiguous
        per_line = self._per_line_bytes(plan) + 16 * n_v * n_o * n_i * 2
        at = [int(j) for j in condition_at]
        cond = {j: np.empty(len(f)) for j in at}
        weak = {j: {} for j in at}
        for sl in _chunks(len(f), per_line, memory_mb):
            Y_oi, P, G, Q = self._blocks(plan, sl)
            for j in at:
                dZ = vals[j] * C[sl] if scalar else C[sl] * vals[j][None, :, None]
                A = _swept_interface(plan, sl, rows, dZ, G, Q)
                cond[j][sl] = interface_condition(A)
                bad = np.flatnonzero(cond[j][sl] > cond_warn)
                if len(bad):
                    for b, sh in zip(bad, weak_connector_rows(A[bad]), strict=True):
                        weak[j][sl.start + b] = sh
            base = dict(z=_part(plan.z, sl), Z=_part(plan.Z, sl), rigid=plan.rigid, out=data[sl])
            if scalar:
                sweep_reduced(Y_oi, P, G, Q, rows, delta=np.array(vals), C=C[sl], **base)
            else:
                sweep_reduced(Y_oi, P, G, Q, rows, dZ=np.stack([C[sl] * v[None, :, None] for v in vals]), **base)
        outs, ins = _table(plan.outputs), _table(plan.inputs)
        frfs = [FRF(f, data[:, v], outs, ins, "receptance", source=f"sweep {parameter}={values[v]!r}").to_kind(kind)
                for v in range(n_v)]
        messages = {j: condition_messages(f, cond[j], weak[j], plan.row_names, cond_warn) for j in at}
        return SweepResult(values, frfs, names, parameter, cond, messages)

    def _sweep_rows(self, names, parameter, directions, f, resample):
        """Interface rows a sweep changes, the base impedances without them, and ``C`` with ``dZ = value * C``.

        Returns
        -------
        rows : list of int
            Interface rows of the swept directions (all connectors, in order).
        overrides : dict
            Connector name -> (base impedance (n_f, k), rigid mask (k,)) for :meth:`_plan`.
        C : (n_f, k_swept, k_swept) complex
            Block-diagonal change per unit value: I (stiffness, N/m), j w I
            (damping, N s/m) or the connector's impedance (scale).
        """
        cons = {c.name: c for c in self.connectors}
        # first row of each connector; the cumulative sum has one entry more (the total), left out
        start = dict(zip(cons, np.cumsum([0] + [c.size for c in self.connectors]).tolist(), strict=False))
        rows, overrides, blocks = [], {}, []
        for n in names:
            if n not in cons:
                raise ConfigError(f"sweep: no connector named {n!r}; have {sorted(cons)}")
            con = cons[n]
            if parameter == "scale":
                dirs = np.arange(con.size)
                if np.any(con.rigid_rows()):
                    raise ConfigError(f"sweep: connector {n!r} has rigid rows; 'scale' needs an elastic connector")
                blocks.append(_full(con.impedance(f, resample)))
                overrides[n] = (np.zeros((len(f), con.size), complex), np.zeros(con.size, bool))
            else:
                dirs = self._swept_directions(con, directions)
                block, overrides[n] = _swept_per_direction(con, parameter, dirs, f, resample)
                blocks.append(block)
            rows += [start[n] + int(d) for d in dirs]
        C = np.zeros((len(f), len(rows), len(rows)), complex)
        a = 0
        for cb in blocks:
            b = cb.shape[1]
            C[:, a:a + b, a:a + b] = cb
            a += b
        return rows, overrides, C

    @staticmethod
    def _swept_directions(con: Connector, directions) -> np.ndarray:
        """Row numbers of ``con`` selected by ``directions`` (all rows when None), checked."""
        dirs = np.arange(con.size) if directions is None else np.asarray(con.rows_of(directions), int)
        if len(dirs) == 0 or dirs.min() < 0 or dirs.max() >= con.size or len(set(dirs.tolist())) < len(dirs):
            raise ConfigError(f"sweep: directions {list(dirs)} do not fit connector {con.name!r} with {con.size} "
                              "rows")
        return dirs



def _swept_interface(plan, sl: slice, rows: list, dZ: np.ndarray, G: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """The interface matrix (lines ``sl``) with the swept rows' impedance change ``dZ`` (n, k, k) added.

    A diagonal base and change stay diagonal, so the matrix is formed as
    :meth:`Assembly.couple` forms it for that connector.
    """
    rows = np.asarray(rows, int)
    rigid = plan.rigid.copy()
    rigid[rows] = False
    k = len(rows)
    diagonal = not np.any(dZ[:, ~np.eye(k, dtype=bool)])
    if plan.Z is None and diagonal:
        z = np.array(np.broadcast_to(_part(plan.z, sl), (G.shape[0], plan.m)), complex)
        z[:, rows] += np.diagonal(dZ, axis1=1, axis2=2)
        return interface_system(G, Q, z=z, rigid=rigid)[0]
    Z = _full(_part(plan.z, sl)) if plan.Z is None else np.array(_part(plan.Z, sl), complex)
    Z = np.array(np.broadcast_to(Z, (G.shape[0], plan.m, plan.m)), complex)
    Z[:, rows[:, None], rows[None, :]] += dZ
    return interface_system(G, Q, Z=Z, rigid=rigid)[0]


def _swept_per_direction(con: Connector, parameter: str, dirs: np.ndarray, f: np.ndarray, resample: bool):
    """``C`` block and base (impedance, rigid mask) of a per-direction connector whose ``dirs`` are swept.

    The swept stiffness (or damping) is taken out of the base and enters as
    ``value * I`` (or ``value * j w I``); the rest of the impedance stays.
    """
    if con.rigid:
        raise ConfigError(f"sweep: connector {con.name!r} is rigid; it has no {parameter} to sweep")
    if not con.is_diagonal:
        return _swept_full(con, parameter, dirs, f, resample)
    w = 2 * np.pi * f
    Kd, Cd = con.per_direction(f, resample)
    eye = np.eye(len(dirs))
    if parameter == "stiffness":
        Kd[:, dirs] = 0.0
        block = np.broadcast_to(eye, (len(f),) + eye.shape)
    else:
        if np.any(np.isinf(Kd[:, dirs].real)):
            raise ConfigError(f"sweep: connector {con.name!r} has rigid directions among those swept")
        Cd[:, dirs] = 0.0
        block = 1j * w[:, None, None] * eye[None]
    rigid = np.isinf(Kd.real).all(axis=0)  # rigid rows that are not swept stay rigid
    return block, (np.where(rigid, 0.0, Kd) + 1j * w[:, None] * Cd, rigid)


def _swept_full(con: Connector, parameter: str, dirs: np.ndarray, f: np.ndarray, resample: bool):
    """As :func:`_swept_per_direction` for a full-matrix connector: the direct terms of ``dirs`` are swept.

    The swept rows' diagonal stiffness (or damping) leaves the base; every
    cross term stays.
    """
    if con.matrix is not None or con.frf is not None:
        raise ConfigError(f"sweep: connector {con.name!r} is an impedance matrix or FRF; sweep 'scale' instead")
    Z = con.impedance(f, resample)
    zero = np.zeros_like(np.asarray(con.stiffness if parameter == "stiffness" else con.damping))
    part = Z - replace(con, **{parameter: zero}).impedance(f, resample)
    base = Z.copy()
    base[:, dirs, dirs] -= part[:, dirs, dirs]
    eye = np.eye(len(dirs))
    w = 2 * np.pi * f
    block = np.broadcast_to(eye, (len(f),) + eye.shape) if parameter == "stiffness" else 1j * w[:, None, None] * eye
    return block, (base, np.zeros(con.size, bool))

