"""FRF-based substructuring: kernels on arrays and the object layer on top.

Coupled receptance of substructures joined by connectors (signed Boolean
``B``, one row per connector direction, +1 at the DOF on side a, -1 at the
DOF on side b)::

    elastic:  Y_c = Y - Y B^T (I + Z B Y B^T)^-1 Z B Y
    rigid:    Y_c = Y - Y B^T (B Y B^T)^-1 B Y                 (LM-FBS)

Only the rows ``o`` and columns ``i`` asked for are computed. With ``c`` the
interface DOFs, ``P = Y[o,c] B^T``, ``G = B Y[c,c] B^T`` and ``Q = B Y[c,i]``,
every case is one interface system per frequency line::

    A lambda = S Q,    A = D + S G,    Y_c[o,i] = Y[o,i] - P lambda

where, row by row, a rigid row has ``D = 0, S = I`` and an elastic row has
``D = I, S = Z`` (so no inverse of Z is ever needed and zero stiffness
simply leaves a direction unjoined).

Layout
------
Kernels (plain ndarrays, frequency first, SI receptance):
    :func:`interface_system`, :func:`solve_interface`,
    :func:`interface_condition`, :func:`couple_reduced`,
    :func:`couple_subset`, :func:`couple`, :func:`elastic_couple`,
    :func:`lmfbs`, :func:`decouple_arrays`, :func:`sweep_reduced`.
Objects (validate, align DOFs, frames, kinds and grids, warn):
    :class:`Substructure`, :class:`Connector`, :class:`Assembly`,
    :class:`CoupledResult`, :class:`SweepResult`, :func:`decouple`.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from .dofs import AXES, Dof, DofTable
from .errors import ConfigError, DofMismatchError, GridError, HybridFBSMError, IllConditionedWarning, KindError
from .frf import FRF, KIND_POWER, check_grid, check_kind, unit_factor
from .interface import Frame, dofs_at, frame_map
from .modal import ModalModel

__all__ = ["SingularInterfaceError", "interface_system", "solve_interface", "interface_condition",
           "weak_connector_rows", "couple_reduced", "couple_subset", "couple", "elastic_couple", "lmfbs", "decouple_arrays",
           "sweep_reduced", "Substructure", "Connector", "Assembly", "CoupledResult", "SweepResult",
           "decouple", "grid_from_config", "couple_options", "sweep_options", "assembly_from_config"]


class SingularInterfaceError(HybridFBSMError, np.linalg.LinAlgError):
    """The interface matrix is singular on some lines (the message names them)."""


# =========================================================================
# Kernels
# =========================================================================
def _rigid_mask(m: int, rigid, elastic_given: bool) -> np.ndarray:
    if rigid is None:
        return np.full(m, not elastic_given)
    mask = np.broadcast_to(np.asarray(rigid, bool), (m,)).copy()
    return mask


def interface_system(G: np.ndarray, Q: np.ndarray, z: np.ndarray | None = None, Z: np.ndarray | None = None,
                     rigid: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The interface matrix ``A = D + S G`` and right-hand side ``S Q``.

    Parameters
    ----------
    G : (n_f, m, m) complex
        ``B Y[c,c] B^T`` in m/N (connector space).
    Q : (n_f, m, n_i) complex
        ``B Y[c,i]`` in m/N.
    z : (m,) or (n_f, m) complex, optional
        Diagonal connector impedance k + j w c (N/m or N m/rad).
    Z : (m, m) or (n_f, m, m) complex, optional
        Full connector impedance (cross terms allowed between elastic rows).
    rigid : (m,) bool, optional
        Rows that are rigid (their z/Z entries are ignored). Default: all
        rigid when neither z nor Z is given, none otherwise.

    Returns
    -------
    A : (n_f, m, m), rhs : (n_f, m, n_i)
    """
    n_f, m = G.shape[0], G.shape[1]
    if z is not None and Z is not None:
        raise ValueError("give the connector impedance as z (diagonal) or Z (full), not both")
    mask = _rigid_mask(m, rigid, z is not None or Z is not None)
    el = np.flatnonzero(~mask)
    if len(el) == 0:
        return G, Q
    if z is not None:
        zz = np.broadcast_to(np.asarray(z, complex), (n_f, m))
        if len(el) == m:
            A = zz[:, :, None] * G
            rhs = zz[:, :, None] * Q
        else:
            A, rhs = G.copy(), Q.copy()
            A[:, el] = zz[:, el, None] * G[:, el]
            rhs[:, el] = zz[:, el, None] * Q[:, el]
    else:
        ZZ = np.broadcast_to(np.asarray(Z, complex), (n_f, m, m))
        if len(el) == m:
            A = ZZ @ G
            rhs = ZZ @ Q
        else:
            Zee = ZZ[:, el[:, None], el[None, :]]
            A, rhs = G.copy(), Q.copy()
            A[:, el] = Zee @ G[:, el]
            rhs[:, el] = Zee @ Q[:, el]
    A[:, el, el] += 1.0
    return A, rhs


def _equilibrate(A: np.ndarray, rhs: np.ndarray | None = None):
    """Scale each row of A (and rhs) by 1 / its largest absolute entry."""
    s = np.abs(A).max(axis=2)
    s = np.where(s > 0, 1.0 / np.where(s > 0, s, 1.0), 1.0)
    return s[:, :, None] * A, (None if rhs is None else s[:, :, None] * rhs)


def interface_condition(A: np.ndarray) -> np.ndarray:
    """2-norm condition number of the row-equilibrated interface matrix per line.

    Rows are scaled to unit largest entry first, so the figure does not
    depend on the units of rigid (m/N) and elastic (dimensionless) rows.

    Parameters
    ----------
    A : (n_f, m, m)

    Returns
    -------
    (n_f,) float; inf where the matrix is singular.
    """
    Ae, _ = _equilibrate(A)
    s = np.linalg.svd(Ae, compute_uv=False)
    with np.errstate(divide="ignore"):
        return np.where(s[:, -1] > 0, s[:, 0] / s[:, -1], np.inf)


def weak_connector_rows(A: np.ndarray) -> np.ndarray:
    """Share of each connector row in the weakest direction of A, per line.

    Returns the squared moduli of the right singular vector of the smallest
    singular value of the row-equilibrated A, (n_f, m), rows summing to 1:
    large entries name the connector rows whose forces are ill-determined.
    """
    Ae, _ = _equilibrate(A)
    _, _, vh = np.linalg.svd(Ae)
    return np.abs(vh[:, -1, :]) ** 2


def solve_interface(A: np.ndarray, rhs: np.ndarray, regularise: float | None = None) -> np.ndarray:
    """Solve the interface system per line, optionally by truncated SVD.

    Parameters
    ----------
    A : (n_f, m, m), rhs : (n_f, m, n)
    regularise : float, optional
        Relative singular-value cutoff: singular values below
        ``regularise * s_max`` of the row-equilibrated A are dropped.

    Returns
    -------
    (n_f, m, n) solution.
    """
    if regularise is None:
        return np.linalg.solve(A, rhs)
    if not 0 < regularise < 1:
        raise ValueError(f"regularise is a relative singular-value cutoff in (0, 1), got {regularise!r}")
    Ae, be = _equilibrate(A, rhs)
    u, s, vh = np.linalg.svd(Ae, full_matrices=False)
    keep = s >= regularise * s[:, :1]
    inv_s = np.where(keep, 1.0 / np.where(keep, s, 1.0), 0.0)
    return np.conj(vh.transpose(0, 2, 1)) @ (inv_s[:, :, None] * (np.conj(u.transpose(0, 2, 1)) @ be))


def couple_reduced(Y_oi: np.ndarray, P: np.ndarray, G: np.ndarray, Q: np.ndarray, z=None, Z=None, rigid=None,
                   regularise: float | None = None, cond: bool = False):
    """Coupled FRF from the connector-space blocks.

    ``Y_c = Y_oi - P (D + S G)^-1 S Q`` (see the module docstring).

    Parameters
    ----------
    Y_oi : (n_f, n_o, n_i)   uncoupled Y[o, i] (m/N)
    P : (n_f, n_o, m)        Y[o, c] B^T
    G : (n_f, m, m)          B Y[c, c] B^T
    Q : (n_f, m, n_i)        B Y[c, i]
    z, Z, rigid : see :func:`interface_system`
    regularise : float, optional
        Truncated-SVD cutoff (relative).
    cond : bool
        Also return the condition number per line.

    Returns
    -------
    Y_c : (n_f, n_o, n_i), or (Y_c, cond) when ``cond`` is True.
    """
    A, rhs = interface_system(G, Q, z, Z, rigid)
    lam = solve_interface(A, rhs, regularise)
    Yc = Y_oi - P @ lam
    if cond:
        return Yc, interface_condition(A)
    return Yc


def couple_subset(Y_oi, Y_oc, Y_cc, Y_ci, B, z=None, Z=None, rigid=None, regularise=None, cond=False):
    """Coupled ``Y_c[o, i]`` from the blocks of the uncoupled Y.

    ``Y_c[o,i] = Y[o,i] - Y[o,c] B^T (D + S B Y[c,c] B^T)^-1 S B Y[c,i]``;
    elastic rows: ``D = I, S = Z``; rigid rows: ``D = 0, S = I``.

    Parameters
    ----------
    Y_oi : (n_f, n_o, n_i), Y_oc : (n_f, n_o, n_c), Y_cc : (n_f, n_c, n_c), Y_ci : (n_f, n_c, n_i)
        Blocks of the block-diagonal uncoupled receptance (m/N); ``c`` are
        the interface DOFs of all substructures.
    B : (m, n_c)
        Signed Boolean matrix on the interface DOFs.
    z, Z, rigid, regularise, cond : see :func:`couple_reduced`
    """
    B = np.asarray(B, float)
    P = Y_oc @ B.T
    G = B @ Y_cc @ B.T
    Q = B @ Y_ci
    return couple_reduced(Y_oi, P, G, Q, z, Z, rigid, regularise, cond)


def _chunks(n_f: int, per_line: int, memory_mb: float | None) -> list[slice]:
    """Line slices whose temporaries (``per_line`` bytes a line) fit ``memory_mb``; at least one line each."""
    if memory_mb is None:
        return [slice(0, n_f)]
    if not memory_mb > 0:
        raise ValueError(f"memory_mb must be positive or None, got {memory_mb!r}")
    step = max(1, int(memory_mb * 2 ** 20 // max(per_line, 1)))
    return [slice(a, min(a + step, n_f)) for a in range(0, n_f, step)]


def couple(Y: np.ndarray, B: np.ndarray, z=None, Z=None, rigid=None, rows=None, cols=None,
           regularise: float | None = None, memory_mb: float | None = 256.0, cond: bool = False):
    """Coupled receptance from the full block-diagonal Y, rows/cols on request.

    Parameters
    ----------
    Y : (n_f, n, n) complex
        Uncoupled (block-diagonal) receptance of all DOFs (m/N).
    B : (m, n)
        Signed Boolean connector matrix.
    z, Z, rigid : see :func:`interface_system`
    rows, cols : index arrays, optional
        Coupled rows and columns wanted (default: all, the full matrix).
    regularise : float, optional
        Truncated-SVD cutoff.
    memory_mb : float or None
        Budget for the temporaries of one frequency chunk (None: one chunk).
    cond : bool
        Also return the condition number per line.
    """
    B = np.asarray(B, float)
    n_f, n = Y.shape[0], Y.shape[1]
    rows = np.arange(n) if rows is None else np.asarray(rows, int)
    cols = np.arange(n) if cols is None else np.asarray(cols, int)
    c = np.flatnonzero(np.any(B != 0, axis=0))
    Bc = B[:, c]
    m = B.shape[0]
    out = np.empty((n_f, len(rows), len(cols)), complex)
    kappa = np.empty(n_f) if cond else None
    per_line = 16 * (2 * len(rows) * len(cols) + len(rows) * (len(c) + m) + 3 * m * m + 2 * len(c) ** 2
                     + (len(c) + m) * len(cols))
    zz = None if z is None else np.broadcast_to(np.asarray(z, complex), (n_f, m))
    ZZ = None if Z is None else np.broadcast_to(np.asarray(Z, complex), (n_f, m, m))
    for sl in _chunks(n_f, per_line, memory_mb):
        Yk = Y[sl]
        res = couple_subset(Yk[:, rows[:, None], cols[None, :]], Yk[:, rows[:, None], c[None, :]],
                            Yk[:, c[:, None], c[None, :]], Yk[:, c[:, None], cols[None, :]], Bc,
                            None if zz is None else zz[sl], None if ZZ is None else ZZ[sl], rigid,
                            regularise, cond)
        if cond:
            out[sl], kappa[sl] = res
        else:
            out[sl] = res
    return (out, kappa) if cond else out


def elastic_couple(Y: np.ndarray, B: np.ndarray, Z: np.ndarray, rows=None, cols=None, **kw):
    """Elastic coupling ``Y - Y B^T (I + Z B Y B^T)^-1 Z B Y`` (rows/cols on request).

    ``Z`` is the connector impedance: (m,) diagonal, (m, m) full or
    (n_f, m, m) full per line (N/m). See :func:`couple` for the rest.
    """
    Z = np.asarray(Z, complex)
    if Z.ndim == 1:
        return couple(Y, B, z=Z, rows=rows, cols=cols, **kw)
    return couple(Y, B, Z=Z, rows=rows, cols=cols, **kw)


def lmfbs(Y: np.ndarray, B: np.ndarray, rows=None, cols=None, **kw):
    """Rigid LM-FBS ``Y - Y B^T (B Y B^T)^-1 B Y`` (rows/cols on request)."""
    return couple(Y, B, rows=rows, cols=cols, **kw)


def decouple_arrays(Y_asm: np.ndarray, Y_rem: np.ndarray, interface: Sequence[int],
                    interface_rem: Sequence[int], rows=None, cols=None, regularise=None) -> np.ndarray:
    """Remove a substructure from an assembly (rigid decoupling, negative substructure).

    The removed substructure enters with ``-Y_rem`` and is joined rigidly to
    the assembly at the paired DOFs, so for the kept DOFs::

        Y_kept = Y[o,i] - Y[o,c] (Y[c,c] - Y_rem[c',c'])^-1 Y[c,i]

    Parameters
    ----------
    Y_asm : (n_f, n, n)
        Receptance of the assembly (m/N).
    Y_rem : (n_f, p, p)
        Receptance of the substructure to remove.
    interface, interface_rem : index arrays of equal length
        DOFs of the removed substructure as positions in ``Y_asm`` and in
        ``Y_rem``. They must include every DOF through which it was joined
        (for an elastic joint: its own side of the joint).
    rows, cols : index arrays into Y_asm, optional
        Rows/columns of the result (default: all of Y_asm).
    """
    n = Y_asm.shape[1]
    rows = np.arange(n) if rows is None else np.asarray(rows, int)
    cols = np.arange(n) if cols is None else np.asarray(cols, int)
    c = np.asarray(interface, int)
    cr = np.asarray(interface_rem, int)
    G = Y_asm[:, c[:, None], c[None, :]] - Y_rem[:, cr[:, None], cr[None, :]]
    return couple_reduced(Y_asm[:, rows[:, None], cols[None, :]], Y_asm[:, rows[:, None], c[None, :]], G,
                          Y_asm[:, c[:, None], cols[None, :]], regularise=regularise)


def sweep_reduced(Y_oi, P, G, Q, rows: Sequence[int], *, z=None, Z=None, rigid=None, dZ=None, delta=None,
                  C=None, out: np.ndarray | None = None) -> np.ndarray:
    """Coupled FRFs for many values of some connector rows, by low-rank updates.

    The base interface (z/Z/rigid) is solved once. A value changes the
    impedance of the ``k`` rows ``rows`` by ``dZ`` (k x k), a rank-k change
    of the interface system, so (Woodbury, no inverse of dZ needed)::

        Y_v = Y_base - Pe (I + dZ GA)^-1 dZ R

    with ``Pe = P A^-1 E``, ``GA = E^T G A^-1 E``, ``R = E^T (Q - G A^-1 S Q)``
    (the relative motion of the changed rows in the base assembly) and ``E``
    the columns of the identity at ``rows``.

    Parameters
    ----------
    Y_oi, P, G, Q : connector-space blocks (see :func:`couple_reduced`)
    rows : (k,) int
        Elastic rows whose impedance changes.
    z, Z, rigid : base interface (see :func:`interface_system`)
    dZ : (n_v, k, k) or (n_v, n_f, k, k) complex, optional
        Impedance change per value (general form).
    delta, C : optional
        Scalar-multiple form ``dZ_v = delta_v C``: ``delta`` (n_v,) or
        (n_v, n_f), ``C`` (k, k) or (n_f, k, k). Solved by diagonalising
        ``C GA`` once per line, so each value costs only products; lines
        where the eigenvectors are ill-conditioned use the general form.

    out : (n_f, n_v, n_o, n_i) complex array, optional
        Where to write the result (line-first layout).

    Returns
    -------
    (n_v, n_f, n_o, n_i) complex: a value-first view of a line-first array.
    """
    rows = np.asarray(rows, int)
    n_f, m = G.shape[0], G.shape[1]
    n_i = Q.shape[2]
    k = len(rows)
    if dZ is None and (delta is None or C is None):
        raise ValueError("give dZ, or delta and C")
    n_v = len(dZ) if dZ is not None else np.shape(delta)[0]
    want = (n_f, n_v) + Y_oi.shape[1:]
    if out is not None and (out.shape != want or not out.flags.c_contiguous):
        # the result is written through reshaped views of out: a copy would leave it unfilled
        raise ValueError(f"out must be a C-contiguous {want} array, got {out.shape}")
    mask = _rigid_mask(m, rigid, z is not None or Z is not None)
    if np.any(mask[rows]):
        raise ValueError("swept rows must be elastic in the base interface")
    A, rhs = interface_system(G, Q, z, Z, mask)
    E = np.zeros((m, k))
    E[rows, np.arange(k)] = 1.0
    sol = np.linalg.solve(A, np.concatenate([rhs, np.broadcast_to(E, (n_f, m, k))], axis=2))
    X, Ae = sol[:, :, :n_i], sol[:, :, n_i:]
    Y0 = Y_oi - P @ X
    Pe = P @ Ae
    Gk = G[:, rows, :]
    GA = Gk @ Ae
    R = Q[:, rows, :] - Gk @ X
    if dZ is not None:
        dZ = np.asarray(dZ, complex)
        dZ = np.broadcast_to(dZ[:, None] if dZ.ndim == 3 else dZ, (dZ.shape[0], n_f, k, k))
        return _sweep_direct(Y0, Pe, GA, R, dZ, out)
    d = np.broadcast_to(np.asarray(delta, complex).reshape(n_v, -1), (n_v, n_f))
    Cf = np.broadcast_to(np.asarray(C, complex), (n_f, k, k))
    return _sweep_eig(Y0, Pe, GA, R, d, Cf, out)


def _sweep_direct(Y0, Pe, GA, R, dZ, out=None):
    n_v, n_f, k = dZ.shape[0], dZ.shape[1], dZ.shape[2]
    out = np.empty((n_f, n_v) + Y0.shape[1:], complex) if out is None else out
    out = np.moveaxis(out, 1, 0)
    eye = np.eye(k)
    for v in range(n_v):
        out[v] = Y0 - Pe @ np.linalg.solve(eye + dZ[v] @ GA, dZ[v] @ R)
    return out


def _sweep_eig(Y0, Pe, GA, R, delta, C, out=None, max_cond: float = 1e6):
    """dZ_v = delta_v C: diagonalise H = C GA = V L V^-1 once per line."""
    n_f, n_o, n_i = Y0.shape
    k = GA.shape[1]
    n_v = delta.shape[0]
    lam, V = np.linalg.eig(C @ GA)
    bad = np.linalg.cond(V) > max_cond
    if np.any(bad):  # defective or nearly so: identity eigenvectors, exact fallback below
        V[bad] = np.eye(k)
        lam[bad] = 0.0
    W = Pe @ V  # (n_f, n_o, k)
    U = np.linalg.solve(V, C @ R)  # (n_f, k, n_i)
    O = np.ascontiguousarray((W.transpose(0, 2, 1)[:, :, :, None] * U[:, :, None, :]).reshape(n_f, k, n_o * n_i))
    dT = np.ascontiguousarray(delta.T)[:, None, :]  # (n_f, 1, n_v)
    w = dT / (1.0 + dT * lam[:, :, None])  # (n_f, k, n_v)
    upd = np.empty((n_f, n_v, n_o * n_i), complex) if out is None else out.reshape(n_f, n_v, n_o * n_i)
    # einsum's own loop rather than thousands of tiny (threaded) GEMMs, which stall on a busy machine
    np.einsum("fkv,fkn->fvn", w, O, out=upd)
    np.subtract(Y0.reshape(n_f, 1, n_o * n_i), upd, out=upd)
    out = np.moveaxis(upd.reshape(n_f, n_v, n_o, n_i), 1, 0)
    if np.any(bad):
        b = np.flatnonzero(bad)
        dZ = delta[:, b, None, None] * C[None, b]
        out[:, b] = _sweep_direct(Y0[b], Pe[b], GA[b], R[b], dZ)
    return out


# =========================================================================
# Object layer
# =========================================================================
def _match_lines(have: np.ndarray, want: np.ndarray, rtol: float = 1e-9) -> np.ndarray | None:
    """Positions of ``want`` in ``have`` when every line is there, else None."""
    pos = np.clip(np.searchsorted(have, want), 0, len(have) - 1)
    near = pos - 1
    near = np.where((near >= 0) & (np.abs(have[np.maximum(near, 0)] - want) < np.abs(have[pos] - want)), near, pos)
    ok = np.abs(have[near] - want) <= rtol * np.maximum(np.abs(want), 1.0)
    return near if ok.all() else None


def _as_slice(idx: np.ndarray):
    """A slice when ``idx`` is a contiguous increasing range, else idx."""
    if len(idx) and np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
        return slice(int(idx[0]), int(idx[0]) + len(idx))
    return idx


def _gather(data: np.ndarray, lines, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """data[lines][:, rows][:, :, cols] in one pass (flat take when possible)."""
    lines = _as_slice(np.asarray(lines)) if not isinstance(lines, slice) else lines
    part = data[lines]
    n_r, n_c = data.shape[1], data.shape[2]
    if part.flags.c_contiguous:
        flat = part.reshape(part.shape[0], n_r * n_c)
        idx = (rows[:, None] * n_c + cols[None, :]).ravel()
        return np.take(flat, idx, axis=1).reshape(part.shape[0], len(rows), len(cols))
    return part[:, rows[:, None], cols[None, :]]


class _FrfSource:
    """Receptance from a stored FRF (any kind, converted per block)."""

    def __init__(self, frf: FRF, factor: float):
        self.frf = frf
        self.factor = factor
        self.power = KIND_POWER[frf.kind]
        self.freq = frf.freq
        self.outputs, self.inputs = frf.outputs, frf.inputs

    def _to_receptance(self, freq: np.ndarray) -> np.ndarray:
        if self.power and np.any(freq == 0):
            raise GridError(f"{self.frf.source or 'FRF'} ({self.frf.kind}): cannot convert to receptance at the "
                            "0 Hz line (division by omega); start the coupling grid above 0 Hz")
        w = 2 * np.pi * freq
        return self.factor / (1j * w) ** self.power if self.power else np.full(len(freq), self.factor, complex)

    def block(self, freq, lines, rows: list[Dof], cols: list[Dof]) -> np.ndarray:
        io, so = self.outputs.locate(rows)
        ii, si = self.inputs.locate(cols)
        scale = self._to_receptance(freq)
        if lines is None:  # resample (asked for): the needed rows/columns only
            part = FRF(self.frf.freq, _gather(self.frf.data, slice(None), io, ii),
                       [Dof(k, 0) for k in range(len(io))], [Dof(k, 0) for k in range(len(ii))])
            data = part.resample(freq).data
        else:
            data = _gather(self.frf.data, lines, io, ii)
        if self.power or self.factor != 1.0:
            data *= scale[:, None, None]
        if not (np.all(so == 1) and np.all(si == 1)):
            data *= np.outer(so, si)[None]
        return data


class _ModalSource:
    """Receptance synthesised from a modal model on any grid."""

    def __init__(self, model: ModalModel, residuals: bool):
        self.model, self.residuals = model, residuals
        self.freq = None
        self.outputs = self.inputs = model.dofs

    def block(self, freq, lines, rows, cols):
        ur, ir, sr = _unique(rows)
        uc, ic, sc = _unique(cols)
        y = self.model.frf(freq, ur, uc, residuals=self.residuals).data
        return y[:, ir[:, None], ic[None, :]] * np.outer(sr, sc)[None]


class _MatrixSource:
    """Receptance (K - w^2 M + j w C)^-1 of matrices, the needed columns only."""

    def __init__(self, M, K, C, dofs: DofTable):
        self.M, self.K = np.asarray(M, float), np.asarray(K, float)
        self.C = np.zeros_like(self.K) if C is None else np.asarray(C, float)
        n = self.K.shape[0]
        if self.M.shape != (n, n) or self.C.shape != (n, n) or len(dofs) != n:
            raise DofMismatchError(f"matrices {self.M.shape}, {self.K.shape}, {self.C.shape} do not fit "
                                   f"{len(dofs)} DOF labels")
        self.freq = None
        self.outputs = self.inputs = dofs

    def block(self, freq, lines, rows, cols):
        ir, sr = self.outputs.locate(rows)
        ic, sc = self.inputs.locate(cols)
        n = self.K.shape[0]
        w = 2 * np.pi * np.asarray(freq, float)
        E = np.zeros((n, len(ic)))
        E[ic, np.arange(len(ic))] = sc
        out = np.empty((len(w), len(ir), len(ic)), complex)
        step = max(1, int(2 ** 27 // (16 * n * n)))
        for a in range(0, len(w), step):
            ww = w[a:a + step, None, None]
            D = self.K[None] - ww ** 2 * self.M[None] + 1j * ww * self.C[None]
            X = np.linalg.solve(D, np.broadcast_to(E, (D.shape[0], n, len(ic))))
            out[a:a + step] = X[:, ir] * sr[None, :, None]
        return out


def _unique(dofs: list[Dof]):
    """Distinct (node, axis) DOFs (sign +1) and, per input DOF, its position and sign."""
    keys, index, uniq = {}, [], []
    for d in dofs:
        k = (d.node, d.axis)
        if k not in keys:
            keys[k] = len(uniq)
            uniq.append(Dof(d.node, d.axis, 1, d.group))
        index.append(keys[k])
    return uniq, np.asarray(index, int), np.array([d.sign for d in dofs], float)


class Substructure:
    """A substructure as FRFs: measured, modal or from matrices.

    Parameters
    ----------
    name : str
        Name; it becomes the group of all its DOFs (labels such as
        ``"hull/101:+X"`` select them).
    frf : FRF
        Its FRFs in any kind (receptance, mobility, accelerance), converted
        to receptance internally. Interface DOFs must be both outputs and
        inputs; requested outputs must be among the outputs, requested
        inputs among the inputs.
    frame : Frame, optional
        Orientation of its axes in the global frame (default: global).
        Labels given to the assembly are in the global frame.
    units : str, optional
        Declared units of an FRF whose ``units`` are ``"unknown"`` (e.g.
        ``"g/N"``); refused for an FRF already in SI.

    See Also
    --------
    Substructure.from_modal, Substructure.from_matrices
    """

    def __init__(self, name: str, frf: FRF | None = None, *, frame: Frame | None = None, units: str | None = None,
                 _source=None):
        if not name or any(ch in name for ch in "/: \t"):
            raise ConfigError(f"substructure name {name!r} must be non-empty without '/', ':' or spaces")
        self.name = name
        self.frame = frame
        self.sign = 1.0
        self._nodes = None
        if _source is not None:
            self._source = _source
            return
        if not isinstance(frf, FRF):
            raise ConfigError(f"substructure {name!r}: frf must be an FRF, got {type(frf).__name__}")
        factor = 1.0
        if frf.units == "unknown":
            if units is None:
                raise KindError(f"substructure {name!r}: the FRF {frf.source or ''} has unknown units; declare them "
                                f"(units='g/N', '(m/s^2)/N', 'mm/N' ...) for its kind {frf.kind!r}")
            factor = unit_factor(units, frf.kind)
        elif units is not None and unit_factor(units, frf.kind) != 1.0:
            raise KindError(f"substructure {name!r}: the FRF is already in SI; do not declare units={units!r}")
        frf = replace(frf, outputs=frf.outputs.with_group(name), inputs=frf.inputs.with_group(name))
        self._source = _FrfSource(frf, factor)

    @classmethod
    def from_modal(cls, name: str, model: ModalModel, *, frame: Frame | None = None,
                   residuals: bool = True) -> "Substructure":
        """Substructure whose receptance is synthesised from modes on demand."""
        model = replace(model, dofs=model.dofs.with_group(name))
        return cls(name, frame=frame, _source=_ModalSource(model, residuals))

    @classmethod
    def from_matrices(cls, name: str, M, K, dofs, C=None, *, frame: Frame | None = None) -> "Substructure":
        """Substructure from mass (kg), stiffness (N/m) and damping (N s/m) matrices."""
        dofs = (dofs if isinstance(dofs, DofTable) else DofTable(dofs)).with_group(name)
        return cls(name, frame=frame, _source=_MatrixSource(M, K, C, dofs))

    def __repr__(self):
        kind = type(self._source).__name__.strip("_").replace("Source", "").lower()
        return f"Substructure({self.name!r}, {kind}, {len(self.outputs)} outputs x {len(self.inputs)} inputs)"

    @property
    def outputs(self) -> DofTable:
        """Local response DOFs."""
        return self._source.outputs

    @property
    def inputs(self) -> DofTable:
        """Local excitation DOFs."""
        return self._source.inputs

    @property
    def nodes(self) -> frozenset:
        """Node numbers that carry at least one output or input DOF."""
        if self._nodes is None:
            self._nodes = frozenset(d.node for d in self.outputs) | frozenset(d.node for d in self.inputs)
        return self._nodes

    @property
    def freq(self) -> np.ndarray | None:
        """Frequency grid (Hz) of an FRF substructure; None when any grid works."""
        return self._source.freq

    def negated(self) -> "Substructure":
        """The same substructure entering with -Y (for decoupling)."""
        new = Substructure(self.name, frame=self.frame, _source=self._source)
        new.sign = -self.sign
        return new

    def local_dofs(self, dofs: Sequence[Dof]) -> list[Dof]:
        """Local DOFs the given global DOFs need (through the frame)."""
        return frame_map(self.frame, dofs)[0]

    def check(self, dofs: Sequence[Dof], role: str, why: Sequence[str]):
        """Raise DofMismatchError when a DOF is missing from the outputs or inputs."""
        table = self.outputs if role == "outputs" else self.inputs
        for d, reason in zip(dofs, why):
            for loc in self.local_dofs([d]):
                if not table.contains(loc):
                    turned = "" if self.frame is None or self.frame.is_identity else \
                        f" (global {d.label} needs local {loc.label} through the frame)"
                    what = "response (output)" if role == "outputs" else "excitation (input)"
                    raise DofMismatchError(f"substructure {self.name!r}: {reason} {d.full_label} is not among its "
                                           f"{what} DOFs{turned}")

    def receptance(self, freq: np.ndarray, lines, rows: Sequence[Dof], cols: Sequence[Dof]) -> np.ndarray:
        """Receptance block in the global frame (m/N), times the sign (+1, or -1 when negated).

        Parameters
        ----------
        freq : (n_f,) Hz
        lines : index array into the substructure's grid, or None (any grid / resample)
        rows, cols : global DOFs (with signs)
        """
        lr, Tr = frame_map(self.frame, rows)
        lc, Tc = frame_map(self.frame, cols)
        sel_r, sel_c = _selection(Tr), _selection(Tc)
        if sel_r is not None and sel_c is not None:
            (pr, sr), (pc, sc) = sel_r, sel_c
            y = self._source.block(freq, lines, [lr[p] for p in pr], [lc[p] for p in pc])
            w = self.sign * np.outer(sr, sc)
            if not np.all(w == 1):
                y *= w[None]
            return y
        y = self._source.block(freq, lines, lr, lc)
        return self.sign * (Tr[None] @ y @ Tc.T[None])


def _selection(T: np.ndarray):
    """(positions, signs) when every row of T holds one +-1, else None."""
    nz = T != 0
    if not np.all(nz.sum(axis=1) == 1):
        return None
    pos = nz.argmax(axis=1)
    val = T[np.arange(len(T)), pos]
    if not np.all(np.abs(np.abs(val) - 1) < 1e-12):
        return None
    return pos, np.sign(val)


@dataclass(frozen=True, eq=False)
class Connector:
    """An elastic or rigid joint between DOFs of two substructures.

    Row ``r`` joins ``dofs_a[r]`` to ``dofs_b[r]`` (global frame; their
    relative motion is ``u_a - u_b``). The impedance (dynamic stiffness)
    is ``Z = K + j w C`` over the rows, given in one of these forms:

    * per direction: ``stiffness`` (N/m, N m/rad; may be complex for a loss
      factor, ``inf`` for a rigid direction) and ``damping`` (N s/m), each a
      scalar or one value per row;
    * full matrices with cross terms: ``stiffness`` and/or ``damping`` of
      shape (k, k);
    * a complex impedance ``matrix`` (k, k);
    * frequency-dependent: any of the above with a leading frequency axis,
      (n_f,), (n_f, k) or (n_f, k, k), on the grid ``freq`` (Hz);
    * a measured connector FRF ``frf``: the k x k compliance of the element
      between its ends (receptance, mobility or accelerance, SI, rows and
      columns in the order of the connector rows); Z is its inverse per line.

    ``rigid=True`` makes every row rigid (LM-FBS). Zero stiffness leaves a
    direction unjoined.

    Parameters
    ----------
    name : str
    dofs_a, dofs_b : sequences of DOF labels or Dof, equal length
        e.g. ``["hull/101:+X", "hull/101:+Y"]`` and ``["shaft/7:+X", "shaft/7:+Y"]``.
    stiffness, damping, rigid, matrix, frf, freq : see above.
    """

    name: str
    dofs_a: tuple = ()
    dofs_b: tuple = ()
    stiffness: object = 0.0
    damping: object = 0.0
    rigid: bool = False
    matrix: object = None
    frf: FRF | None = None
    freq: object = None
    points: tuple | None = None  # (sub_a, point_a, sub_b, point_b, directions, tol), see at_points

    def __post_init__(self):
        a = tuple(Dof.parse(d) for d in self.dofs_a)
        b = tuple(Dof.parse(d) for d in self.dofs_b)
        object.__setattr__(self, "dofs_a", a)
        object.__setattr__(self, "dofs_b", b)
        if self.points is None:
            if len(a) != len(b) or not a:
                raise ConfigError(f"connector {self.name!r}: dofs_a ({len(a)}) and dofs_b ({len(b)}) must be "
                                  "non-empty and of equal length")
        if self.freq is not None:
            object.__setattr__(self, "freq", check_grid(np.asarray(self.freq, float), where=f"connector {self.name}"))
        if self.frf is not None and self.matrix is not None:
            raise ConfigError(f"connector {self.name!r}: give matrix or frf, not both")

    @classmethod
    def at_points(cls, name: str, a: tuple, b: tuple, directions="XYZ", tol: float = 1e-3, **kw) -> "Connector":
        """Connector located by positions: ``a=("hull", (x, y, z))``, ``b=("shaft", (x, y, z))``.

        The nodes nearest to the points (global frame, within ``tol`` m)
        are found when the connector joins an :class:`Assembly`.
        """
        return cls(name, points=(a[0], tuple(a[1]), b[0], tuple(b[1]), directions, float(tol)), **kw)

    @classmethod
    def from_dict(cls, spec: dict) -> "Connector":
        """From a job-file table (see docs/coupling.md for the fields)."""
        spec = dict(spec)
        allowed = {"name", "a", "b", "stiffness", "damping", "rigid", "matrix", "freq", "at", "directions", "tol"}
        unknown = set(spec) - allowed
        if unknown:
            raise ConfigError(f"connector {spec.get('name')!r}: unknown keys {sorted(unknown)}; "
                              f"expected {sorted(allowed)}")
        kw = {k: spec[k] for k in ("stiffness", "damping", "rigid", "freq") if k in spec}
        if "matrix" in spec:
            mat = spec["matrix"]
            kw["matrix"] = (np.asarray(mat["real"], float) + 1j * np.asarray(mat.get("imag", 0.0), float)
                            if isinstance(mat, dict) else np.asarray(mat, float))
        for key in ("stiffness", "damping"):
            if isinstance(kw.get(key), list):
                kw[key] = np.asarray(kw[key], float)
        if "at" in spec:
            at = spec["at"]
            return cls.at_points(spec["name"], tuple(at["a"]), tuple(at["b"]), spec.get("directions", "XYZ"),
                                 spec.get("tol", 1e-3), **kw)
        return cls(spec["name"], tuple(spec["a"]), tuple(spec["b"]), **kw)

    @property
    def size(self) -> int:
        """Number of rows (joined directions)."""
        return len(self.dofs_a)

    def rows_of(self, directions) -> list[int]:
        """Row numbers for row numbers or direction names (``"Y"``, ``"+RZ"``, matched on side a)."""
        out = []
        for d in directions:
            if isinstance(d, str):
                name = d.strip().upper().lstrip("+-")
                hits = [r for r, x in enumerate(self.dofs_a) if AXES[x.axis] == name]
                if not hits:
                    raise ConfigError(f"connector {self.name!r} has no row in direction {d!r}; its rows are "
                                      f"{[x.direction for x in self.dofs_a]}")
                out += hits
            else:
                out.append(int(d))
        return out

    @property
    def is_diagonal(self) -> bool:
        """True for the per-direction form (no cross terms)."""
        if self.rigid:
            return True
        if self.matrix is not None or self.frf is not None:
            return False
        full_ndim = 3 if self.freq is not None else 2
        return all(np.ndim(x) < full_ndim for x in (self.stiffness, self.damping))

    def rigid_rows(self) -> np.ndarray:
        """(k,) bool: rows that are rigid (rigid=True, or infinite stiffness at every line)."""
        if self.rigid:
            return np.ones(self.size, bool)
        if not self.is_diagonal:
            return np.zeros(self.size, bool)
        ks = np.asarray(self.stiffness)
        inf = np.isinf(ks.real)
        if self.freq is not None and inf.ndim >= 1:
            inf = inf.all(axis=0)
        return np.broadcast_to(inf, (self.size,)).copy()

    def _on_grid(self, x, freq, lines, name):
        """A frequency-dependent array (leading axis on self.freq) taken on ``freq``."""
        x = np.asarray(x)
        if self.freq is None or x.ndim == 0:
            return x
        if x.shape[0] != len(self.freq):
            raise GridError(f"connector {self.name!r}: {name} has {x.shape[0]} rows but its freq has "
                            f"{len(self.freq)} lines")
        if lines is not None:
            return x[lines]
        flat = x.reshape(len(self.freq), -1)
        if freq[0] < self.freq[0] - 1e-9 or freq[-1] > self.freq[-1] + 1e-9:
            raise GridError(f"connector {self.name!r}: its {self.freq[0]:g}-{self.freq[-1]:g} Hz data do not "
                            f"cover the coupling grid {freq[0]:g}-{freq[-1]:g} Hz")
        out = np.stack([np.interp(freq, self.freq, c.real) + 1j * np.interp(freq, self.freq, c.imag)
                        for c in flat.T.astype(complex)], axis=1)
        return out.reshape((len(freq),) + x.shape[1:])

    def impedance(self, freq: np.ndarray, resample: bool = False) -> np.ndarray:
        """Impedance on the coupling grid: (n_f, k) diagonal or (n_f, k, k) full (N/m).

        Rigid rows hold 0 (see :meth:`rigid_rows`).
        """
        freq = np.asarray(freq, float)
        w = 2 * np.pi * freq
        k = self.size
        n_f = len(freq)
        lines = None
        grid = self.frf.freq if self.frf is not None else self.freq
        if grid is not None:
            lines = _match_lines(grid, freq)
            if lines is None and not resample:
                raise GridError(f"connector {self.name!r}: its frequency lines do not include the coupling grid "
                                f"({len(freq)} lines {freq[0]:g}-{freq[-1]:g} Hz); pass resample=True to "
                                "interpolate")
        if self.rigid:
            return np.zeros((n_f, k), complex)
        if self.frf is not None:
            return self._frf_impedance(freq, lines)
        if self.matrix is not None:
            Zm = self._on_grid(self.matrix, freq, lines, "matrix").astype(complex)
            if Zm.shape[-2:] != (k, k):
                raise ConfigError(f"connector {self.name!r}: matrix must be ({k}, {k}), got {Zm.shape}")
            return np.broadcast_to(Zm, (n_f, k, k)).copy()
        if self.is_diagonal:
            Kd, Cd = self.per_direction(freq, resample)
            return np.where(np.isinf(Kd.real), 0.0, Kd) + 1j * w[:, None] * Cd
        K = self._on_grid(self.stiffness, freq, lines, "stiffness")
        Cm = self._on_grid(self.damping, freq, lines, "damping")
        full = []
        for x in (K, Cm):
            x = np.asarray(x)
            lead = x.ndim == 3 or (self.freq is None and x.ndim == 2)
            if not lead:  # scalar or per-direction part of a full connector
                if x.ndim == 0:
                    x = x * np.eye(k)
                elif self.freq is not None and x.ndim == 1:
                    x = x[:, None, None] * np.eye(k)
                else:
                    x = x[..., :, None] * np.eye(k)
            try:
                full.append(np.broadcast_to(x, (n_f, k, k)).astype(complex))
            except ValueError:
                raise ConfigError(f"connector {self.name!r}: stiffness {np.shape(self.stiffness)} / damping "
                                  f"{np.shape(self.damping)} do not fit {k} rows") from None
        if np.any(np.isinf(full[0].real)):
            raise ConfigError(f"connector {self.name!r}: infinite stiffness is allowed in the per-direction form only")
        return full[0] + 1j * w[:, None, None] * full[1]

    def per_direction(self, freq: np.ndarray, resample: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Stiffness and damping per row on the grid, (n_f, k) each (per-direction form only)."""
        if not self.is_diagonal or self.rigid:
            raise ConfigError(f"connector {self.name!r} is not in the per-direction form")
        freq = np.asarray(freq, float)
        lines = None if self.freq is None else _match_lines(self.freq, freq)
        if self.freq is not None and lines is None and not resample:
            raise GridError(f"connector {self.name!r}: its frequency lines do not include the coupling grid; "
                            "pass resample=True to interpolate")
        out = []
        for name, x in (("stiffness", self.stiffness), ("damping", self.damping)):
            x = np.asarray(self._on_grid(x, freq, lines, name))
            if self.freq is not None and x.ndim == 1:
                x = x[:, None]
            try:
                out.append(np.broadcast_to(x, (len(freq), self.size)).astype(complex))
            except ValueError:
                raise ConfigError(f"connector {self.name!r}: {name} of shape {np.shape(x)} does not fit "
                                  f"{self.size} rows") from None
        inf = np.isinf(out[0].real)
        partly = np.flatnonzero(inf.any(axis=0) & ~inf.all(axis=0))
        if len(partly):  # a row is rigid on every line or on none; 0 on the others would unjoin it silently
            r = int(partly[0])
            line = int(np.flatnonzero(~inf[:, r])[0])
            raise ConfigError(f"connector {self.name!r}: stiffness of row {r} ({self.dofs_a[r].direction}) is "
                              f"infinite on some lines but {out[0][line, r].real:g} N/m at {freq[line]:g} Hz; "
                              "a row is rigid on every line or on none")
        return out[0], out[1]

    def _frf_impedance(self, freq, lines):
        f = self.frf
        k = self.size
        if f.shape[1:] != (k, k):
            raise ConfigError(f"connector {self.name!r}: its FRF must be {k} x {k}, got {f.shape[1:]}")
        if f.units != "SI":
            raise KindError(f"connector {self.name!r}: its FRF has unknown units; convert it to SI first")
        frf = replace(f, freq=f.freq[lines], data=f.data[lines], coherence=None) if lines is not None \
            else f.resample(freq)
        y = frf.to_kind("receptance").data
        try:
            return np.linalg.inv(y)
        except np.linalg.LinAlgError:
            bad = next(j for j in range(len(y)) if not _solvable(y[j]))
            raise GridError(f"connector {self.name!r}: its compliance FRF is singular at {frf.freq[bad]:g} Hz "
                            "(cannot invert it to an impedance)") from None


@dataclass(frozen=True, eq=False)
class CoupledResult:
    """Result of :meth:`Assembly.couple`.

    Attributes
    ----------
    frf : FRF
        Coupled FRFs in the kind asked for.
    cond : (n_f,) array or None
        Condition number of the (row-equilibrated) interface matrix per line.
    warnings : list of str
        Messages also issued as IllConditionedWarning.
    connectors : list of str
        Connector names in row order of the interface.
    """

    frf: FRF
    cond: np.ndarray | None
    warnings: list
    connectors: list

    @property
    def freq(self) -> np.ndarray:
        """Frequency lines (Hz)."""
        return self.frf.freq

    @property
    def data(self) -> np.ndarray:
        """Coupled FRF values (n_f, n_out, n_in), SI units of the kind asked for."""
        return self.frf.data


@dataclass(frozen=True, eq=False)
class SweepResult:
    """Result of :meth:`Assembly.sweep`.

    Attributes
    ----------
    values : list
        The swept values, in order.
    frfs : list of FRF
        Coupled FRFs per value (kind as asked).
    peaks : list of ndarray
        Peak frequencies (Hz) per value, from local maxima of the summed
        magnitude of all requested FRFs.
    connector : list of str
    parameter : str
    """

    values: list
    frfs: list
    peaks: list
    connector: list
    parameter: str

    @property
    def freq(self) -> np.ndarray:
        """Frequency lines (Hz)."""
        return self.frfs[0].freq

    @property
    def tracks(self) -> np.ndarray:
        """(n_values, n_peaks_max) peak frequencies, j-th peak in frequency order, NaN padded."""
        n = max((len(p) for p in self.peaks), default=0)
        out = np.full((len(self.peaks), n), np.nan)
        for v, p in enumerate(self.peaks):
            out[v, :len(p)] = p
        return out

    def nearest_peak(self, f_hz: float) -> np.ndarray:
        """Per value, the peak nearest to ``f_hz`` (follow one mode through the sweep)."""
        return np.array([p[np.argmin(np.abs(p - f_hz))] if len(p) else np.nan for p in self.peaks])


def _local_maxima(freq: np.ndarray, mag: np.ndarray, rel_height: float = 1e-4) -> np.ndarray:
    """Frequencies of strict local maxima of ``mag`` above ``rel_height * max``."""
    if len(mag) < 3:
        return np.array([])
    mid = mag[1:-1]
    hit = (mid > mag[:-2]) & (mid >= mag[2:]) & (mid >= rel_height * mag.max())
    return freq[1:-1][hit]


@dataclass
class _Plan:
    """Everything about one coupling job that does not depend on the lines."""

    freq: np.ndarray
    lines: dict            # sub name -> index array into its grid, or None
    outputs: list          # global Dofs
    inputs: list
    rows: dict             # sub name -> (out positions, row DOFs, n_out_s)
    cols: dict             # sub name -> (in positions, col DOFs, n_c_s)
    entries: dict          # sub name -> list of (rows (r,), c-index (r,), signs (r,))
    m: int
    row_names: list        # connector name of each row
    z: np.ndarray | None
    Z: np.ndarray | None
    rigid: np.ndarray


class Assembly:
    """Substructures joined by connectors.

    Parameters
    ----------
    substructures : list of Substructure
        Distinct names.
    connectors : list of Connector
        Rows reference global DOFs ``"name/node:dir"`` of the substructures.
    """

    def __init__(self, substructures: Sequence[Substructure], connectors: Sequence[Connector]):
        self.subs: dict[str, Substructure] = {}
        for s in substructures:
            if s.name in self.subs:
                raise ConfigError(f"two substructures are named {s.name!r}")
            self.subs[s.name] = s
        names = [c.name for c in connectors]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ConfigError(f"connector names must be unique: {sorted(dup)}")
        self.connectors = [self._locate(c) for c in connectors]
        for c in self.connectors:
            for d in c.dofs_a + c.dofs_b:
                self._owner(d, f"connector {c.name!r}")

    # ------------------------------------------------------------ DOF lookup
    def _locate(self, c: Connector) -> Connector:
        if c.points is None:
            return c
        sa, pa, sb, pb, dirs, tol = c.points
        a = self.dofs_at(sa, pa, dirs, tol)
        b = self.dofs_at(sb, pb, dirs, tol)
        return replace(c, dofs_a=tuple(a), dofs_b=tuple(b), points=None)

    def dofs_at(self, sub: str, point, directions="XYZ", tol: float = 1e-3) -> list[Dof]:
        """Global DOFs of substructure ``sub`` at the node nearest to ``point`` (m, global frame)."""
        s = self._sub(sub, "dofs_at")
        return dofs_at([s.outputs, s.inputs], point, directions, tol, s.frame, s.name)

    def _sub(self, name: str, why: str) -> Substructure:
        if name not in self.subs:
            raise DofMismatchError(f"{why}: no substructure named {name!r}; have {sorted(self.subs)}")
        return self.subs[name]

    def _owner(self, d: Dof, why: str) -> Dof:
        """The DOF with its substructure's name as group."""
        if d.group:
            s = self._sub(d.group, f"{why}: DOF {d.full_label}")
            if d.node not in s.nodes:
                raise DofMismatchError(f"{why}: substructure {s.name!r} has no DOF at node {d.node} "
                                       f"(asked for {d.full_label})")
            return d
        hits = [s.name for s in self.subs.values() if d.node in s.nodes]
        if len(hits) != 1:
            what = "is ambiguous: node found in " + ", ".join(hits) if hits else "matches no substructure"
            raise DofMismatchError(f"{why}: DOF {d.label} {what}; write it as 'name/{d.label}'")
        return d.with_group(hits[0])

    # ----------------------------------------------------------------- grid
    def _grid(self, freq, resample: bool) -> tuple[np.ndarray, dict]:
        grids = {n: s.freq for n, s in self.subs.items() if s.freq is not None}
        if freq is None:
            if not grids:
                raise GridError("no substructure carries a frequency grid: give freq (Hz)")
            first_name, first = next(iter(grids.items()))
            same = all(len(g) == len(first) and np.allclose(g, first, rtol=1e-9, atol=1e-12) for g in grids.values())
            if same:
                freq = first
            elif not resample:
                desc = "; ".join(f"{n}: {len(g)} lines {g[0]:g}-{g[-1]:g} Hz" for n, g in grids.items())
                raise GridError(f"substructure frequency grids differ ({desc}); give freq= on a common grid or "
                                "pass resample=True")
            else:
                lo = max(g[0] for g in grids.values())
                hi = min(g[-1] for g in grids.values())
                if lo > hi:
                    raise GridError(f"substructure frequency grids do not overlap (common band {lo:g}-{hi:g} Hz "
                                    "is empty)")
                freq = first[(first >= lo - 1e-9) & (first <= hi + 1e-9)]
        freq = check_grid(np.asarray(freq, float), where="coupling grid")
        lines = {}
        for n, g in grids.items():
            idx = _match_lines(g, freq)
            if idx is None:
                if not resample:
                    raise GridError(f"substructure {n!r}: its {len(g)} lines {g[0]:g}-{g[-1]:g} Hz do not include "
                                    f"every line of the coupling grid ({len(freq)} lines {freq[0]:g}-{freq[-1]:g} "
                                    "Hz); pass resample=True to interpolate")
                if freq[0] < g[0] - 1e-9 or freq[-1] > g[-1] + 1e-9:
                    raise GridError(f"substructure {n!r}: grid {g[0]:g}-{g[-1]:g} Hz does not overlap the coupling "
                                    f"grid {freq[0]:g}-{freq[-1]:g} Hz")
            lines[n] = idx
        return freq, lines

    # ----------------------------------------------------------------- plan
    def _plan(self, outputs, inputs, freq, resample, overrides=None) -> _Plan:
        freq, lines = self._grid(freq, resample)
        outs = [self._owner(Dof.parse(d), "output") for d in _labels(outputs)]
        ins = [self._owner(Dof.parse(d), "input") for d in _labels(inputs)]
        if not outs or not ins:
            raise ConfigError("couple: give at least one output and one input DOF")
        # interface DOFs per substructure, (node, axis) -> index
        cidx = {n: {} for n in self.subs}
        cdofs = {n: [] for n in self.subs}
        why = {n: [] for n in self.subs}
        entries = {n: {"a": [], "b": []} for n in self.subs}
        row_names = []
        r = 0
        for con in self.connectors:
            for da, db in zip(con.dofs_a, con.dofs_b):
                for side, d, sgn in (("a", da, 1.0), ("b", db, -1.0)):
                    key = (d.node, d.axis)
                    table = cidx[d.group]
                    if key not in table:
                        table[key] = len(cdofs[d.group])
                        cdofs[d.group].append(Dof(d.node, d.axis, 1, d.group))
                        why[d.group].append(f"interface DOF of connector {con.name!r}")
                    entries[d.group][side].append((r, table[key], sgn * d.sign))
                row_names.append(con.name)
                r += 1
        m = r
        plan_rows, plan_cols, plan_entries = {}, {}, {}
        for n, s in self.subs.items():
            o_pos = [k for k, d in enumerate(outs) if d.group == n]
            i_pos = [k for k, d in enumerate(ins) if d.group == n]
            rows_d = [outs[k] for k in o_pos] + cdofs[n]
            cols_d = cdofs[n] + [ins[k] for k in i_pos]
            s.check([outs[k] for k in o_pos] + cdofs[n], "outputs",
                    ["requested output"] * len(o_pos) + why[n])
            s.check(cdofs[n] + [ins[k] for k in i_pos], "inputs", why[n] + ["requested input"] * len(i_pos))
            plan_rows[n] = (np.asarray(o_pos, int), rows_d, len(o_pos))
            plan_cols[n] = (np.asarray(i_pos, int), cols_d, len(cdofs[n]))
            plan_entries[n] = [tuple(np.asarray(v) for v in zip(*e)) for e in entries[n].values() if e]
        z, Z, rigid = self._impedance(freq, resample, m, overrides)
        return _Plan(freq, lines, outs, ins, plan_rows, plan_cols, plan_entries, m, row_names, z, Z, rigid)

    def _impedance(self, freq, resample, m, overrides=None):
        """Stack connector impedances: diagonal z (n_f, m) or full Z (n_f, m, m), rigid mask (m,)."""
        overrides = overrides or {}
        blocks, rigid = [], []
        for con in self.connectors:
            if con.name in overrides:
                zc, rig = overrides[con.name]
            else:
                zc, rig = con.impedance(freq, resample), con.rigid_rows()
            rigid.append(rig)
            blocks.append(zc)
        rigid = np.concatenate(rigid)
        n_f = len(freq)
        if all(b.ndim == 2 for b in blocks):
            return np.concatenate(blocks, axis=1), None, rigid
        Z = np.zeros((n_f, m, m), complex)
        r = 0
        for b in blocks:
            k = b.shape[1]
            Z[:, r:r + k, r:r + k] = _full(b)
            r += k
        return None, Z, rigid

    def _blocks(self, plan: _Plan, sl: slice):
        """Connector-space blocks Y_oi, P, G, Q on the lines ``sl`` of the plan."""
        freq = plan.freq[sl]
        n_f, n_o, n_i, m = len(freq), len(plan.outputs), len(plan.inputs), plan.m
        Y_oi = _Target((n_f, n_o, n_i))
        P = _Target((n_f, n_o, m))
        G = _Target((n_f, m, m))
        Q = _Target((n_f, m, n_i))
        for n, s in self.subs.items():
            o_pos, rows_d, no = plan.rows[n]
            i_pos, cols_d, nc = plan.cols[n]
            if not plan.entries[n] and (len(o_pos) == 0 or len(i_pos) == 0):
                continue
            lines = plan.lines.get(n)
            y = s.receptance(freq, None if lines is None else lines[sl], rows_d, cols_d)
            y_o = np.arange(no)
            y_i = nc + np.arange(len(i_pos))
            one_o, one_i = np.ones(no), np.ones(len(i_pos))
            if len(o_pos) and len(i_pos):
                _add_block(Y_oi, o_pos, i_pos, y, y_o, y_i, one_o, one_i)
            for r1, c1, s1 in plan.entries[n]:
                if len(o_pos):
                    _add_block(P, o_pos, r1, y, y_o, c1, one_o, s1)
                if len(i_pos):
                    _add_block(Q, r1, i_pos, y, no + c1, y_i, s1, one_i)
                for r2, c2, s2 in plan.entries[n]:
                    _add_block(G, r1, r2, y, no + c1, c2, s1, s2)
        return Y_oi.zeroed, P.zeroed, G.zeroed, Q.zeroed

    def _per_line_bytes(self, plan: _Plan) -> int:
        n_o, n_i, m = len(plan.outputs), len(plan.inputs), plan.m
        b = 2 * n_o * n_i + n_o * m + 4 * m * m + 3 * m * n_i
        for n in self.subs:
            b += 2 * len(plan.rows[n][1]) * len(plan.cols[n][1])
            src = self.subs[n]._source
            if isinstance(src, _MatrixSource):
                b += 2 * src.K.shape[0] ** 2
        return 16 * b

    # ------------------------------------------------------------- couple
    def couple(self, outputs, inputs, kind: str = "receptance", freq=None, *, resample: bool = False,
               memory_mb: float | None = 256.0, regularise: float | None = None, diagnostics: bool = True,
               cond_warn: float = 1e8) -> CoupledResult:
        """Coupled FRFs at the requested DOFs.

        Parameters
        ----------
        outputs, inputs : DOF labels
            Global DOFs ``"name/node:dir"`` (the name may be left out when
            the node is unique); the result's rows and columns in this order.
        kind : {"receptance", "mobility", "accelerance"}
            Kind of the result (SI).
        freq : (n_f,) array, optional
            Coupling grid in Hz. Default: the common grid of the FRF
            substructures (they must agree unless ``resample``).
        resample : bool
            Allow linear interpolation of FRFs (and frequency-dependent
            connectors) onto the grid; otherwise a mismatch is an error.
        memory_mb : float or None
            Budget for one frequency chunk's temporaries (None: one chunk).
        regularise : float, optional
            Truncated-SVD cutoff relative to the largest singular value.
        diagnostics : bool
            Compute the interface condition number per line and warn.
        cond_warn : float
            Condition number above which a line is reported.

        Returns
        -------
        CoupledResult
        """
        check_kind(kind)
        plan = self._plan(outputs, inputs, freq, resample)
        n_f = len(plan.freq)
        data = np.empty((n_f, len(plan.outputs), len(plan.inputs)), complex)
        cond = np.empty(n_f) if diagnostics else None
        weak = {}
        singular = []
        for sl in _chunks(n_f, self._per_line_bytes(plan), memory_mb):
            Y_oi, P, G, Q = self._blocks(plan, sl)
            A, rhs = interface_system(G, Q, _part(plan.z, sl), _part(plan.Z, sl), plan.rigid)
            try:
                data[sl] = Y_oi - P @ solve_interface(A, rhs, regularise)
            except np.linalg.LinAlgError:
                singular += [sl.start + j for j in range(A.shape[0]) if not _solvable(A[j])]
                data[sl] = np.nan
                diagnostics = True
                if cond is None:
                    cond = np.full(n_f, np.nan)
            if diagnostics:
                cond[sl] = interface_condition(A)
                bad = np.flatnonzero(cond[sl] > cond_warn)
                if len(bad):
                    shares = weak_connector_rows(A[bad])
                    for b, sh in zip(bad, shares):
                        weak[sl.start + b] = sh
        messages = _condition_messages(plan.freq, cond, weak, plan.row_names, cond_warn) if diagnostics else []
        for msg in messages:
            warnings.warn(msg, IllConditionedWarning, stacklevel=2)
        if singular:
            shown = ", ".join(f"{plan.freq[j]:g}" for j in singular[:8]) + (" ..." if len(singular) > 8 else "")
            raise SingularInterfaceError(f"the interface matrix is singular at {len(singular)} line(s): {shown} Hz "
                                         "(see the IllConditionedWarning for the connectors); remove redundant "
                                         "connectors or pass regularise=1e-8")
        frf = FRF(plan.freq, data, _table(plan.outputs), _table(plan.inputs), "receptance",
                  source="coupled: " + " + ".join(self.subs)).to_kind(kind)
        return CoupledResult(frf, cond, messages, plan.row_names)

    # -------------------------------------------------------------- sweep
    def sweep(self, connector: str | Sequence[str], parameter: str, values, outputs, inputs,
              kind: str = "receptance", freq=None, *, directions=None, resample: bool = False,
              memory_mb: float | None = 256.0) -> SweepResult:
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
        indicator = np.empty((len(f), n_v))
        per_line = self._per_line_bytes(plan) + 16 * n_v * n_o * n_i * 2
        for sl in _chunks(len(f), per_line, memory_mb):
            Y_oi, P, G, Q = self._blocks(plan, sl)
            base = dict(z=_part(plan.z, sl), Z=_part(plan.Z, sl), rigid=plan.rigid, out=data[sl])
            if scalar:
                sweep_reduced(Y_oi, P, G, Q, rows, delta=np.array(vals), C=C[sl], **base)
            else:
                sweep_reduced(Y_oi, P, G, Q, rows, dZ=np.stack([C[sl] * v[None, :, None] for v in vals]), **base)
            indicator[sl] = np.abs(data[sl]).sum(axis=(2, 3))  # summed magnitude, while the chunk is in cache
        outs, ins = _table(plan.outputs), _table(plan.inputs)
        indicator *= (2 * np.pi * f[:, None]) ** KIND_POWER[kind]  # peaks of the kind asked for
        frfs = [FRF(f, data[:, v], outs, ins, "receptance", source=f"sweep {parameter}={values[v]!r}").to_kind(kind)
                for v in range(n_v)]
        peaks = [_local_maxima(f, indicator[:, v]) for v in range(n_v)]
        return SweepResult(values, frfs, peaks, names, parameter)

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
        start = dict(zip(cons, np.cumsum([0] + [c.size for c in self.connectors]).tolist()))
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


def _swept_per_direction(con: Connector, parameter: str, dirs: np.ndarray, f: np.ndarray, resample: bool):
    """``C`` block and base (impedance, rigid mask) of a per-direction connector whose ``dirs`` are swept.

    The swept stiffness (or damping) is taken out of the base and enters as
    ``value * I`` (or ``value * j w I``); the rest of the impedance stays.
    """
    if con.rigid:
        raise ConfigError(f"sweep: connector {con.name!r} is rigid; it has no {parameter} to sweep")
    if not con.is_diagonal:
        raise ConfigError(f"sweep: connector {con.name!r} is not in the per-direction form; sweep 'scale' instead")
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


def _solvable(A: np.ndarray) -> bool:
    try:
        np.linalg.solve(A, np.ones(A.shape[0], complex))
    except np.linalg.LinAlgError:
        return False
    return True


def _full(z: np.ndarray) -> np.ndarray:
    return z if z.ndim == 3 else np.einsum("fk,kl->fkl", z, np.eye(z.shape[1]))


def _part(x, sl):
    return None if x is None else x[sl]


def _index_pair(rows: np.ndarray, cols: np.ndarray):
    """Index for [:, rows, cols]: slices where the positions are contiguous ranges."""
    r, c = _as_slice(np.asarray(rows, int)), _as_slice(np.asarray(cols, int))
    if isinstance(r, slice) or isinstance(c, slice):
        return r, c
    return r[:, None], c[None, :]


class _Target:
    """An accumulator that is written, not added to, by a first block covering all of it."""

    def __init__(self, shape):
        self.array = np.empty(shape, complex)
        self.fresh = True

    def add(self, tr, tc, src, negate: bool):
        full = all(isinstance(x, slice) and x.start == 0 and x.stop == n
                   for x, n in ((tr, self.array.shape[1]), (tc, self.array.shape[2])))
        if self.fresh and full:
            if negate:
                np.negative(src, out=self.array)
            else:
                np.copyto(self.array, src)
            self.fresh = False
            return
        arr = self.zeroed
        if negate:
            arr[:, tr, tc] -= src
        else:
            arr[:, tr, tc] += src

    @property
    def zeroed(self):
        if self.fresh:
            self.array[...] = 0.0
            self.fresh = False
        return self.array


def _add_block(T: _Target, t_rows, t_cols, S: np.ndarray, s_rows, s_cols, w_rows, w_cols):
    """T[:, t_rows, t_cols] += outer(w_rows, w_cols) * S[:, s_rows, s_cols], with views where possible."""
    sr, sc = _index_pair(s_rows, s_cols)
    src = S[:, sr, sc]
    w = np.outer(w_rows, w_cols)
    negate = bool(np.all(w == -1))
    if not negate and not np.all(w == 1):
        src = src * w[None]
    tr, tc = _index_pair(t_rows, t_cols)
    T.add(tr, tc, src, negate)


def _labels(dofs) -> list:
    if isinstance(dofs, (str, Dof)):
        return [dofs]
    return list(dofs)


def _table(dofs: list[Dof]) -> DofTable:
    try:
        return DofTable(dofs)
    except DofMismatchError as exc:
        raise DofMismatchError(f"requested DOFs repeat a coordinate: {exc}") from None


def _condition_messages(freq, cond, weak: dict, row_names: list, limit: float, shown: int = 8) -> list[str]:
    """The warning for lines with ``cond > limit``, naming the connectors in the weakest direction."""
    bad = np.flatnonzero(cond > limit)
    if not len(bad):
        return []
    worst = int(bad[np.argmax(cond[bad])])
    names = list(dict.fromkeys(row_names))
    owner = np.array([names.index(n) for n in row_names])
    culprits: dict[str, list] = {}
    for b in bad:
        share = np.bincount(owner, weights=weak[b], minlength=len(names))
        for j in np.flatnonzero(share >= max(0.25, share.max() * 0.999)):
            culprits.setdefault(names[j], []).append(freq[b])
    lines = ", ".join(f"{freq[b]:g}" for b in bad[:shown]) + (f" ... ({len(bad)} lines)" if len(bad) > shown else "")
    who = "; ".join(f"{n} ({', '.join(f'{x:g}' for x in fs[:shown])}{' ...' if len(fs) > shown else ''} Hz)"
                    for n, fs in culprits.items())
    return [f"interface matrix ill-conditioned (cond > {limit:.3g}) at {lines} Hz; worst {cond[worst]:.3g} at "
            f"{freq[worst]:g} Hz; connectors involved: {who}. Consider regularise=1e-6 or check these lines."]


# ------------------------------------------------------------- job tables
_COUPLE_KEYS = {"outputs", "inputs", "kind", "freq", "resample", "memory_mb", "regularise", "diagnostics",
                "cond_warn"}
_SWEEP_KEYS = {"connector", "parameter", "values", "directions", "outputs", "inputs", "kind", "freq", "resample",
               "memory_mb"}


def grid_from_config(spec) -> np.ndarray:
    """Frequency grid (Hz) from a list, ``{start, stop, step}`` or ``{start, stop, n}``."""
    if isinstance(spec, dict):
        keys = set(spec)
        if keys == {"start", "stop", "step"}:
            if not spec["step"] > 0:
                raise ConfigError(f"freq table {spec!r}: step must be positive (Hz)")
            spec = np.arange(spec["start"], spec["stop"] + 0.5 * spec["step"], spec["step"], dtype=float)
        elif keys == {"start", "stop", "n"}:
            spec = np.linspace(spec["start"], spec["stop"], int(spec["n"]))
        else:
            raise ConfigError(f"freq table {spec!r}: expected keys start, stop and step (or n)")
    return check_grid(np.asarray(spec, float), where="job freq")


def couple_options(table: dict) -> dict:
    """Keyword arguments of :meth:`Assembly.couple` from a job file's ``[coupling]`` table."""
    unknown = set(table) - _COUPLE_KEYS
    if unknown:
        raise ConfigError(f"[coupling]: unknown keys {sorted(unknown)}; expected {sorted(_COUPLE_KEYS)}")
    for key in ("outputs", "inputs"):
        if key not in table:
            raise ConfigError(f"[coupling]: '{key}' is required")
    out = dict(table)
    if "freq" in out:
        out["freq"] = grid_from_config(out["freq"])
    return out


def sweep_options(table: dict, coupling: dict | None = None) -> dict:
    """Keyword arguments of :meth:`Assembly.sweep` from a ``[[sweep]]`` table.

    ``outputs``, ``inputs``, ``kind``, ``freq``, ``resample`` and ``memory_mb``
    default to those of the ``[coupling]`` table.
    """
    unknown = set(table) - _SWEEP_KEYS
    if unknown:
        raise ConfigError(f"[[sweep]]: unknown keys {sorted(unknown)}; expected {sorted(_SWEEP_KEYS)}")
    out = {k: v for k, v in (coupling or {}).items() if k in _SWEEP_KEYS}
    out.update(table)
    for key in ("connector", "parameter", "values", "outputs", "inputs"):
        if key not in out:
            raise ConfigError(f"[[sweep]]: '{key}' is required (outputs/inputs may come from [coupling])")
    if "freq" in out and not isinstance(out["freq"], np.ndarray):
        out["freq"] = grid_from_config(out["freq"])
    return out


def assembly_from_config(substructures: Sequence[Substructure], connectors: Sequence[dict]) -> Assembly:
    """An :class:`Assembly` from substructures and the ``[[connector]]`` tables of a job file."""
    return Assembly(substructures, [Connector.from_dict(c) for c in connectors])


# ---------------------------------------------------------------- decoupling
def decouple(assembly: Substructure, removed: Substructure, interface, outputs, inputs, kind: str = "receptance",
             freq=None, *, resample: bool = False, regularise: float | None = None,
             diagnostics: bool = True, memory_mb: float | None = 256.0) -> CoupledResult:
    """Remove a substructure from a measured or modelled assembly.

    The removed substructure enters with -Y and is joined rigidly to the
    assembly at ``interface`` (compatibility and equilibrium), which leaves
    the FRFs of what remains at the assembly's other DOFs.

    Parameters
    ----------
    assembly : Substructure
        The assembled system (its FRFs).
    removed : Substructure
        The part to take away.
    interface : sequence of labels or (assembly_label, removed_label) pairs
        DOFs of the removed part as present in both (labels without a
        substructure name are looked up in each). They must include every
        DOF through which the part was joined; for an elastic joint, the
        removed part's own side of it.
    outputs, inputs : labels of the assembly (the kept part's DOFs).
    kind, freq, resample, regularise, diagnostics, memory_mb : see :meth:`Assembly.couple`.
    """
    if assembly.name == removed.name:
        raise ConfigError("decouple: the assembly and the removed substructure need different names")
    a_dofs, r_dofs = [], []
    for item in _labels(interface):
        la, lr = (item, item) if not isinstance(item, (tuple, list)) else item
        da, dr = Dof.parse(la), Dof.parse(lr)
        a_dofs.append(da.with_group(assembly.name))
        r_dofs.append(dr.with_group(removed.name))
    con = Connector("decoupling interface", tuple(a_dofs), tuple(r_dofs), rigid=True)
    asm = Assembly([assembly, removed.negated()], [con])

    def own(labels):
        return [Dof.parse(d).with_group(assembly.name) if not Dof.parse(d).group else Dof.parse(d)
                for d in _labels(labels)]

    return asm.couple(own(outputs), own(inputs), kind, freq, resample=resample, memory_mb=memory_mb,
                      regularise=regularise, diagnostics=diagnostics)
