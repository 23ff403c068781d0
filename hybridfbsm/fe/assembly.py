"""Building an FE model: nodes, beams, lumped items, connectors, superelements.

:class:`ModelBuilder` collects nodes and elements, each a small local matrix
plus its DOF map; :meth:`ModelBuilder.build` returns an
:class:`~hybridfbsm.fe.model.FEModel`.

Constraints are applied by one sparse map ``q_full = T q``: fixed DOFs are
dropped, a rigid link writes a slave node's DOFs from its master, and DOFs
that no element touches (e.g. the rotations of a point mass without
inertia) are dropped.
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..dofs import Dof, DofTable
from ..errors import ConfigError
from . import beam as _beam
from . import lumped as _lumped
from .model import Damping, FEModel

__all__ = ["ModelBuilder", "Element"]


@dataclass
class Element:
    """One assembled item: its matrices and the global DOF keys they act on.

    ``category`` decides how the strain energy of a mode is attributed:
    ``"beam"`` (split into axial / torsion / bending with ``T`` the
    global-to-local transform), ``"directional"`` (a connector: by global
    direction) or any other string (all energy to that category).
    """

    name: str
    kind: str
    keys: list
    M: np.ndarray | None = None
    K: np.ndarray | None = None
    C: np.ndarray | None = None
    H: np.ndarray | None = None
    G: np.ndarray | None = None           # gyroscopic matrix per unit spin (rad/s), skew
    category: str = "beam"
    T: np.ndarray | None = None
    k6: np.ndarray | None = None          # connector stiffness at its point (real part)
    offsets: tuple = (None, None)


@dataclass
class _Node:
    id: int
    xyz: np.ndarray
    name: str | None = None
    virtual: bool = False


class ModelBuilder:
    """Collects nodes and elements and builds an :class:`FEModel`.

    Parameters
    ----------
    axial_axis : int
        Global axis (0, 1, 2) of the structure's long direction; connector
        energy along it counts as ``"axial"``, about it as ``"torsion"``,
        the rest as ``"bending"``.
    """

    def __init__(self, axial_axis: int = 0):
        self.nodes: dict[int, _Node] = {}
        self.elements: list[Element] = []
        self.fixed: set = set()
        self.links: list[tuple[int, int]] = []
        self.dof_names: dict[tuple, str] = {}
        self.axial_axis = axial_axis
        self._virtual_base = 1000

    # ------------------------------------------------------------------ nodes
    def add_node(self, node: int, xyz, name: str | None = None) -> int:
        """Add a node with coordinates (m); returns its id."""
        node = int(node)
        if node in self.nodes:
            raise ConfigError(f"node {node} is defined twice")
        self.nodes[node] = _Node(node, np.asarray(xyz, float).reshape(3), name)
        self._virtual_base = max(self._virtual_base, (node // 1000 + 1) * 1000)
        return node

    def _check(self, *nodes):
        for n in nodes:
            if n not in self.nodes:
                raise ConfigError(f"element refers to node {n}, which is not defined")

    @staticmethod
    def _keys(*nodes):
        return [(n, a) for n in nodes for a in range(6)]

    # --------------------------------------------------------------- elements
    def add_beam(self, n1: int, n2: int, section: _beam.Section, ref=None, name: str = "",
                 shear: bool = True, rotary_inertia: bool = True, spin: bool = True) -> Element:
        """Timoshenko beam between two nodes.

        ``spin``: the beam spins about its axis with the model's speed (its
        gyroscopic matrix :func:`~hybridfbsm.fe.beam.beam_gyroscopic` is kept).
        """
        self._check(n1, n2)
        a, b = self.nodes[n1].xyz, self.nodes[n2].xyz
        M, K, T = _beam.beam_global(a, b, section, ref, shear, rotary_inertia)
        G = _beam.beam_gyroscopic(a, b, section, ref, shear, rotary_inertia) if spin else None
        el = Element(name or f"beam {n1}-{n2}", "beam", self._keys(n1, n2), M=M, K=K, G=G, category="beam", T=T)
        self.elements.append(el)
        return el

    def add_mass(self, node: int, m: float, inertia=(0.0, 0.0, 0.0), offset=None, name: str = "",
                 spin: bool = False) -> Element:
        """Rigid body (mass, inertia about its centre) at a node, optionally off it.

        ``spin``: the body spins about the ``axial_axis`` with the model's
        speed; its polar moment (the inertia about that axis) gives the
        gyroscopic matrix :func:`~hybridfbsm.fe.lumped.spin_gyroscopic`.
        """
        self._check(node)
        M = _lumped.point_mass(m, inertia, offset)
        G = None
        if spin:
            J = np.asarray(inertia, float)
            polar = J[self.axial_axis] if J.shape == (3,) else J[self.axial_axis, self.axial_axis]
            G = _lumped.spin_gyroscopic(float(polar), self.axial_axis) if polar else None
        el = Element(name or f"mass @{node}", "mass", self._keys(node), M=M, G=G, category="mass")
        self.elements.append(el)
        return el

    def add_spring(self, node_a: int, node_b: int | None = None, stiffness=None, damping=None,
                   offset_a=None, offset_b=None, name: str = "", category: str = "directional") -> Element:
        """Spring and/or damper between two nodes, or from ``node_a`` to ground.

        Parameters
        ----------
        node_a, node_b : int
            Node ids; ``node_b`` None grounds the spring at ``node_a``.
        stiffness : dict, 6 values or (6, 6) array
            Per-direction values such as ``{"y": 1.1e7}`` (N/m, N m/rad) or a
            full matrix; a complex value ``k (1 + j eta)`` is a hysteretic
            spring (its imaginary part goes to H).
        damping : dict, 6 values or (6, 6) array
            Viscous damping (N s/m, N m s/rad).
        offset_a, offset_b : (3,) arrays
            Connection point relative to each node (rigid offsets, m).
        name : str
            Element name (default ``"spring (node_a, node_b)"``).
        category : str
            Strain-energy category (see :class:`Element`); ``"directional"``
            splits the energy by direction.
        """
        nodes = (node_a,) if node_b is None else (node_a, node_b)
        self._check(*nodes)
        grounded = node_b is None
        mats = {}
        for key, val in (("K", stiffness), ("C", damping)):
            if val is None:
                continue
            k6 = _lumped.diagonal6(val, what=f"{name or 'spring'} {key}")
            mats[key] = _lumped.connector_matrix(k6, offset_a, offset_b, grounded)
        K = mats.get("K")
        k6 = None if stiffness is None else _lumped.diagonal6(stiffness).real
        el = Element(name or f"spring {nodes}", "spring", self._keys(*nodes),
                     K=None if K is None else K.real.copy(),
                     H=None if K is None or not np.any(K.imag) else K.imag.copy(),
                     C=None if "C" not in mats else mats["C"].real.copy(), category=category,
                     k6=k6, offsets=(offset_a, offset_b))
        self.elements.append(el)
        return el

    def add_superelement(self, M, K, dofs: list, name: str = "super", category: str = "super",
                         virtual_xyz=None, G=None) -> Element:
        """Matrices on a mix of node DOFs and internal DOFs.

        Parameters
        ----------
        M, K : (n, n) arrays
        dofs : list
            One entry per row: ``(node, axis)`` for a DOF of an existing node,
            or a string naming an internal DOF. Internal DOFs get virtual
            nodes (ids from 1000 up, six axes each) so that they have DOF
            labels; their names are kept in ``FEModel.dof_names``.
        name : str
            Element name.
        category : str
            Strain-energy category (see :class:`Element`): all of the
            element's energy goes to it.
        virtual_xyz : (3,) array, optional
            Coordinates given to the virtual nodes (default: the first real
            node of ``dofs``).
        G : (n, n) array, optional
            Gyroscopic matrix per unit spin (skew; e.g. a spinning blade array).
        """
        M, K = np.asarray(M, float), np.asarray(K, float)
        if M.shape != K.shape or M.shape != (len(dofs), len(dofs)):
            raise ConfigError(f"superelement {name!r}: M {M.shape}, K {K.shape} and {len(dofs)} DOFs disagree")
        real = [d for d in dofs if not isinstance(d, str)]
        self._check(*{d[0] for d in real})
        xyz = virtual_xyz if virtual_xyz is not None else (self.nodes[real[0][0]].xyz if real else np.zeros(3))
        keys, n_int = [], 0
        base = self._virtual_base
        for d in dofs:
            if isinstance(d, str):
                vnode = base + n_int // 6
                if vnode not in self.nodes:
                    self.nodes[vnode] = _Node(vnode, np.asarray(xyz, float), None, virtual=True)
                key = (vnode, n_int % 6)
                self.dof_names[key] = f"{name}/{d}"
                keys.append(key)
                n_int += 1
            else:
                keys.append((int(d[0]), int(d[1])))
        self._virtual_base = base + ((n_int + 5) // 6 // 1000 + 1) * 1000
        el = Element(name, "super", keys, M=M, K=K, category=category,
                     G=None if G is None else np.asarray(G, float))
        self.elements.append(el)
        return el

    def add_rigid_link(self, master: int, slave: int):
        """Make ``slave`` follow ``master`` rigidly (slave DOFs are eliminated)."""
        self._check(master, slave)
        if any(s == slave for _, s in self.links):
            raise ConfigError(f"node {slave} is the slave of two rigid links")
        self.links.append((master, slave))

    def fix(self, node: int, axes: Iterable[int] = range(6)):
        """Clamp DOFs of a node (boundary conditions)."""
        self._check(node)
        for a in axes:
            self.fixed.add((node, int(a)))

    # ------------------------------------------------------------------ build
    def build(self, group: str = "", damping: Damping | None = None, named_nodes: dict | None = None,
              name: str = "") -> FEModel:
        """Assemble into an :class:`FEModel` (sparse matrices, DOF table)."""
        touched = sorted({k for el in self.elements for k in el.keys})
        # full key list: every axis of every touched node, in node order
        full = sorted({(n, a) for n, _ in touched for a in range(6)} | set(touched))
        pos = {k: i for i, k in enumerate(full)}
        nf = len(full)

        def assemble(attr):
            rows, cols, vals = [], [], []
            for el in self.elements:
                A = getattr(el, attr)
                if A is None:
                    continue
                idx = np.array([pos[k] for k in el.keys])
                r, c = np.nonzero(A)
                rows.append(idx[r])
                cols.append(idx[c])
                vals.append(A[r, c])
            if not rows:
                return None
            return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                                 shape=(nf, nf)).tocsr()

        Mf, Kf, Cf, Hf = (assemble(a) for a in ("M", "K", "C", "H"))
        Gf = assemble("G")
        if Mf is None or Kf is None:
            raise ConfigError("the assembly has no mass or no stiffness")
        # constraint map q_full = T q_red
        slaves = {s: m for m, s in self.links}
        for m in slaves.values():
            if m in slaves:
                raise ConfigError(f"rigid link chains are not supported (node {m} is itself a slave)")
        active = np.zeros(nf, bool)
        for A in (Mf, Kf, Cf, Hf):
            if A is not None:
                active |= np.asarray(abs(A).sum(axis=1)).ravel() > 0
        # DOFs of a slave are active if anything touches them; then their master's DOFs are needed
        for s, m in slaves.items():
            if any(active[pos[(s, a)]] for a in range(6) if (s, a) in pos):
                for a in range(6):
                    if (m, a) not in pos:
                        raise ConfigError(f"rigid link master node {m} carries no element")
                    active[pos[(m, a)]] = True
        red = [k for k in full if active[pos[k]] and k not in self.fixed and k[0] not in slaves]
        rpos = {k: i for i, k in enumerate(red)}
        rows, cols, vals = [], [], []
        for k in red:
            rows.append(pos[k])
            cols.append(rpos[k])
            vals.append(1.0)
        for s, m in slaves.items():
            r = self.nodes[s].xyz - self.nodes[m].xyz
            Tl = _lumped.offset_transform(r)
            for a in range(6):
                if (s, a) not in pos or (s, a) in self.fixed:
                    continue
                for b in range(6):
                    if Tl[a, b] != 0 and (m, b) in rpos:
                        rows.append(pos[(s, a)])
                        cols.append(rpos[(m, b)])
                        vals.append(Tl[a, b])
        T = sp.coo_matrix((vals, (rows, cols)), shape=(nf, len(red))).tocsr()
        red_mats = [None if A is None else (T.T @ A @ T).tocsr() for A in (Mf, Kf, Cf, Hf)]
        red_mats = [None if A is None else ((A + A.T) * 0.5).tocsr() for A in red_mats]   # exact symmetry
        for A in red_mats:
            if A is not None:
                A.eliminate_zeros()
        G = None if Gf is None else (T.T @ Gf @ T).tocsr()
        G = None if G is None else ((G - G.T) * 0.5).tocsr()     # exact skew symmetry
        if G is not None:
            G.eliminate_zeros()
        dof_objs = [Dof(n, a, 1, group, coord=tuple(self.nodes[n].xyz)) for n, a in red]
        names = {Dof(n, a, 1, group).key: nm for (n, a), nm in self.dof_names.items() if (n, a) in rpos}
        named = dict(named_nodes or {})
        for nd in self.nodes.values():
            if nd.name:
                named.setdefault(nd.name, nd.id)
        return FEModel(M=red_mats[0], K=red_mats[1], C=red_mats[2], H=red_mats[3], dofs=DofTable(dof_objs),
                       nodes={i: nd.xyz.copy() for i, nd in self.nodes.items()}, elements=list(self.elements),
                       T=T, full_keys=full, damping=damping or Damping(), named_nodes=named, dof_names=names,
                       G=G if G is not None and G.nnz else None,
                       axial_axis=self.axial_axis, name=name,
                       virtual_nodes={i for i, nd in self.nodes.items() if nd.virtual})
