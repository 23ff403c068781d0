"""Coupling kernels on plain arrays (frequency first, SI receptance).

See :mod:`hybridfbsm.coupling` for the formulas. Every function takes the
connector-space blocks or the full block-diagonal receptance and returns
only the rows and columns asked for.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import SingularInterfaceError  # noqa: F401 (its old home; coupling imports it from here)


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

    Parameters
    ----------
    A : (n_f, m, m) complex array
        Interface matrix per line (from :func:`interface_system`).

    Returns
    -------
    (n_f, m) float array
        The squared moduli of the right singular vector of the smallest
        singular value of the row-equilibrated A, rows summing to 1: large
        entries name the connector rows whose forces are ill-determined.
    """
    Ae, _ = _equilibrate(A)
    _, _, vh = np.linalg.svd(Ae)
    return np.abs(vh[:, -1, :]) ** 2


def condition_messages(freq, cond, weak: dict, row_names: list, limit: float, shown: int = 8) -> list[str]:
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


def solve_interface(A: np.ndarray, rhs: np.ndarray, regularise: float | None = None) -> np.ndarray:
    """Solve the interface system per line, optionally by truncated SVD.

    Parameters
    ----------
    A : (n_f, m, m) complex array
        Interface matrix per line (from :func:`interface_system`).
    rhs : (n_f, m, n) complex array
        Right-hand sides per line.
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
    Y_oi, Y_oc, Y_cc, Y_ci : complex arrays
        Blocks of the block-diagonal uncoupled receptance (m/N), shaped
        (n_f, n_o, n_i), (n_f, n_o, n_c), (n_f, n_c, n_c) and (n_f, n_c, n_i);
        ``o`` are the outputs, ``i`` the inputs and ``c`` the interface DOFs
        of all substructures.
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

    Parameters
    ----------
    Y : (n_f, n, n) complex array
        Uncoupled (block-diagonal) receptance of all DOFs (m/N).
    B : (m, n) array
        Signed Boolean connector matrix.
    Z : array
        The connector impedance: (m,) diagonal, (m, m) full or (n_f, m, m)
        full per line (N/m, N m/rad).
    rows, cols : index arrays, optional
        Coupled rows and columns wanted (default: all).
    **kw
        Further options of :func:`couple` (``regularise``, ``memory_mb``, ``cond``).
    """
    Z = np.asarray(Z, complex)
    if Z.ndim == 1:
        return couple(Y, B, z=Z, rows=rows, cols=cols, **kw)
    return couple(Y, B, Z=Z, rows=rows, cols=cols, **kw)


def lmfbs(Y: np.ndarray, B: np.ndarray, rows=None, cols=None, **kw):
    """Rigid LM-FBS ``Y - Y B^T (B Y B^T)^-1 B Y`` (rows/cols on request).

    Parameters
    ----------
    Y : (n_f, n, n) complex array
        Uncoupled (block-diagonal) receptance of all DOFs (m/N).
    B : (m, n) array
        Signed Boolean connector matrix.
    rows, cols : index arrays, optional
        Coupled rows and columns wanted (default: all).
    **kw
        Further options of :func:`couple` (``regularise``, ``memory_mb``, ``cond``).
    """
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
    regularise : float, optional
        Truncated-SVD cutoff (relative singular value) of the interface
        solve, see :func:`solve_interface`; default: a plain solve.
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
    outer = np.ascontiguousarray((W.transpose(0, 2, 1)[:, :, :, None] * U[:, :, None, :]).reshape(n_f, k, n_o * n_i))
    dT = np.ascontiguousarray(delta.T)[:, None, :]  # (n_f, 1, n_v)
    w = dT / (1.0 + dT * lam[:, :, None])  # (n_f, k, n_v)
    upd = np.empty((n_f, n_v, n_o * n_i), complex) if out is None else out.reshape(n_f, n_v, n_o * n_i)
    # einsum's own loop rather than thousands of tiny (threaded) GEMMs, which stall on a busy machine
    np.einsum("fkv,fkn->fvn", w, outer, out=upd)
    np.subtract(Y0.reshape(n_f, 1, n_o * n_i), upd, out=upd)
    out = np.moveaxis(upd.reshape(n_f, n_v, n_o, n_i), 1, 0)
    if np.any(bad):
        b = np.flatnonzero(bad)
        dZ = delta[:, b, None, None] * C[None, b]
        out[:, b] = _sweep_direct(Y0[b], Pe[b], GA[b], R[b], dZ)
    return out
