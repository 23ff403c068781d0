"""Small finite-element models written for the coupling tests.

Independent of :mod:`hybridfbsm.fe` on purpose: the coupling tests compare
FRF-based substructuring with the monolithic inverse of models built here.

DOFs are numbered node-major with six per node (ux, uy, uz, rx, ry, rz) for
beams; the helpers return plain arrays plus a :class:`DofTable` with
coordinates so that the object layer can be driven from them.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hybridfbsm.dofs import Dof, DofTable


@dataclass
class Model:
    """Mass, stiffness and damping matrices with their DOF table."""

    M: np.ndarray
    K: np.ndarray
    C: np.ndarray
    dofs: DofTable
    nodes: dict = field(default_factory=dict)  # node id -> position (global)

    @property
    def n(self) -> int:
        return self.M.shape[0]

    def index(self, node: int, axis: int) -> int:
        """Row of the DOF (node, axis) (sign ignored)."""
        return int(self.dofs.locate([Dof(node, axis, 1, self.dofs[0].group)])[0][0])


def _planar_bending(EI: float, rhoA: float, L: float):
    """Euler-Bernoulli bending element for (v1, t1, v2, t2) with t = dv/dx."""
    k = EI / L ** 3 * np.array([[12, 6 * L, -12, 6 * L],
                                [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                                [-12, -6 * L, 12, -6 * L],
                                [6 * L, 2 * L * L, -6 * L, 4 * L * L]])
    m = rhoA * L / 420 * np.array([[156, 22 * L, 54, -13 * L],
                                   [22 * L, 4 * L * L, 13 * L, -3 * L * L],
                                   [54, 13 * L, 156, -22 * L],
                                   [-13 * L, -3 * L * L, -22 * L, 4 * L * L]])
    return k, m


def beam_element(L, E, G, A, Iy, Iz, J, rho):
    """12 x 12 stiffness and consistent mass of a 3-D beam along local x.

    Order per node: ux, uy, uz, rx, ry, rz. Bending in x-y uses (uy, rz),
    bending in x-z uses (uz, ry) with ry = -duz/dx.
    """
    K = np.zeros((12, 12))
    M = np.zeros((12, 12))
    ax = [0, 6]
    K[np.ix_(ax, ax)] = E * A / L * np.array([[1, -1], [-1, 1]])
    M[np.ix_(ax, ax)] = rho * A * L / 6 * np.array([[2, 1], [1, 2]])
    tor = [3, 9]
    K[np.ix_(tor, tor)] = G * J / L * np.array([[1, -1], [-1, 1]])
    M[np.ix_(tor, tor)] = rho * J * L / 6 * np.array([[2, 1], [1, 2]])
    kb, mb = _planar_bending(E * Iz, rho * A, L)
    xy = [1, 5, 7, 11]
    K[np.ix_(xy, xy)] = kb
    M[np.ix_(xy, xy)] = mb
    kb, mb = _planar_bending(E * Iy, rho * A, L)
    s = np.diag([1.0, -1.0, 1.0, -1.0])
    xz = [2, 4, 8, 10]
    K[np.ix_(xz, xz)] = s @ kb @ s
    M[np.ix_(xz, xz)] = s @ mb @ s
    return K, M


def beam(n_el: int, length: float, *, first_node: int = 1, group: str = "", rotation=None,
         origin=(0.0, 0.0, 0.0), E=2.1e11, nu=0.3, rho=7800.0, diameter=0.07,
         alpha: float = 0.0, beta: float = 0.0) -> Model:
    """Free-free straight 3-D Euler-Bernoulli beam of a solid round section.

    Parameters
    ----------
    n_el : int
        Number of elements (n_el + 1 nodes numbered from ``first_node``).
    length : float
        Length in m.
    rotation : (3, 3) array, optional
        Columns are the beam's local axes in the frame the matrices are
        written in (default identity: beam along x).
    origin : (3,) array
        Position of the first node (m).
    alpha, beta : float
        Rayleigh damping C = alpha M + beta K.
    """
    R = np.eye(3) if rotation is None else np.asarray(rotation, float)
    Gm = E / (2 * (1 + nu))
    A = np.pi * diameter ** 2 / 4
    I_sec = np.pi * diameter ** 4 / 64
    Ke, Me = beam_element(length / n_el, E, Gm, A, I_sec, I_sec, 2 * I_sec, rho)
    T = np.kron(np.eye(4), R)  # local -> frame: u_frame = T u_local
    Ke, Me = T @ Ke @ T.T, T @ Me @ T.T
    n = 6 * (n_el + 1)
    K = np.zeros((n, n))
    M = np.zeros((n, n))
    for e in range(n_el):
        sl = slice(6 * e, 6 * e + 12)
        K[sl, sl] += Ke
        M[sl, sl] += Me
    nodes = {}
    dofs = []
    for i in range(n_el + 1):
        p = np.asarray(origin, float) + R[:, 0] * length * i / n_el
        nodes[first_node + i] = p
        dofs += [Dof(first_node + i, a, 1, group, tuple(p)) for a in range(6)]
    return Model(M, K, alpha * M + beta * K, DofTable(dofs), nodes)


def chain(masses, springs, dampers=None, *, ground=None, first_node: int = 1, group: str = "",
          axis: int = 0) -> Model:
    """Spring-mass chain along one axis.

    Parameters
    ----------
    masses : (n,) kg
    springs : (n - 1,) N/m between neighbours
    dampers : (n - 1,) N s/m, optional
    ground : dict {position: (k, c)}, optional
        Springs (and dampers) from masses to ground.
    """
    m = np.asarray(masses, float)
    n = len(m)
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    d = np.zeros(n - 1) if dampers is None else np.asarray(dampers, float)
    for i, k in enumerate(springs):
        e = [i, i + 1]
        K[np.ix_(e, e)] += k * np.array([[1, -1], [-1, 1]])
        C[np.ix_(e, e)] += d[i] * np.array([[1, -1], [-1, 1]])
    for i, (k, c) in (ground or {}).items():
        K[i, i] += k
        C[i, i] += c
    dofs = DofTable([Dof(first_node + i, axis, 1, group, (float(i), 0.0, 0.0)) for i in range(n)])
    return Model(np.diag(m), K, C, dofs, {first_node + i: np.array([float(i), 0, 0]) for i in range(n)})


def frame_matrix(R: np.ndarray, n_nodes: int) -> np.ndarray:
    """Node-wise 6-DOF rotation: u_global = T u_local for beams (rotations as vectors)."""
    return np.kron(np.eye(2 * n_nodes), np.asarray(R, float))


def monolithic(parts, springs=(), rigid=()):
    """Join models into one and return a receptance function.

    Parameters
    ----------
    parts : list of Model
        Their DOFs are stacked in order (global index = offset + local).
    springs : list of (ia, ib, Kc, Cc)
        ``ia``, ``ib`` global index arrays (k,), ``Kc``/``Cc`` (k, k)
        stiffness and damping between them (added as [[Kc, -Kc], [-Kc, Kc]]).
    rigid : list of (ia, ib)
        Index pairs that are made one DOF (u[ia] = u[ib]).

    Returns
    -------
    receptance(freq, rows, cols) -> (n_f, len(rows), len(cols)) complex
        Rows/cols are global indices (of the stacked DOFs).
    offsets : list of int
    """
    offsets = np.cumsum([0] + [p.n for p in parts])
    n = offsets[-1]
    M = np.zeros((n, n))
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    for p, o in zip(parts, offsets[:-1], strict=True):
        sl = slice(o, o + p.n)
        M[sl, sl] += p.M
        K[sl, sl] += p.K
        C[sl, sl] += p.C
    for ia, ib, Kc, Cc in springs:
        e = np.r_[np.asarray(ia), np.asarray(ib)]
        Kc = np.atleast_2d(Kc)
        Cc = np.atleast_2d(Cc)
        K[np.ix_(e, e)] += np.block([[Kc, -Kc], [-Kc, Kc]])
        C[np.ix_(e, e)] += np.block([[Cc, -Cc], [-Cc, Cc]])
    Bc = np.zeros((sum(len(np.atleast_1d(a)) for a, _ in rigid), n))
    r = 0
    for ia, ib in rigid:
        for a, b in zip(np.atleast_1d(ia), np.atleast_1d(ib), strict=True):
            Bc[r, a] = 1.0
            Bc[r, b] = -1.0
            r += 1
    if r:
        _, s, vt = np.linalg.svd(Bc)
        L = vt[r:].T  # null space: u = L q satisfies Bc u = 0
    else:
        L = np.eye(n)
    Mr, Kr, Cr = L.T @ M @ L, L.T @ K @ L, L.T @ C @ L

    def receptance(freq, rows, cols):
        w = 2 * np.pi * np.asarray(freq, float)
        D = Kr[None] - w[:, None, None] ** 2 * Mr[None] + 1j * w[:, None, None] * Cr[None]
        rhs = np.broadcast_to(L[np.asarray(cols)].T, (len(w), L.shape[1], len(cols)))
        X = np.linalg.solve(D, rhs)
        return L[np.asarray(rows)][None] @ X

    return receptance, list(offsets[:-1])


def receptance(model: Model, freq, rows=None, cols=None) -> np.ndarray:
    """(n_f, rows, cols) receptance (K - w^2 M + j w C)^-1 of one model."""
    rows = np.arange(model.n) if rows is None else np.asarray(rows)
    cols = np.arange(model.n) if cols is None else np.asarray(cols)
    w = 2 * np.pi * np.asarray(freq, float)
    D = model.K[None] - w[:, None, None] ** 2 * model.M[None] + 1j * w[:, None, None] * model.C[None]
    E = np.zeros((model.n, len(cols)))
    E[cols, np.arange(len(cols))] = 1.0
    X = np.linalg.solve(D, np.broadcast_to(E, (len(w),) + E.shape))
    return X[:, rows, :]


def rel_err_per_line(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """max |a - b| / max |b| on each frequency line (axis 0)."""
    a = a.reshape(a.shape[0], -1)
    b = b.reshape(b.shape[0], -1)
    return np.abs(a - b).max(axis=1) / np.abs(b).max(axis=1)
