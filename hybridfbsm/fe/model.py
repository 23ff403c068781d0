"""An assembled FE model: damping, modes, energies and FRFs.

:class:`FEModel` holds sparse M, K (and viscous C, hysteretic H when
present), a DOF table for the FRF container, the node coordinates and the
element list (used to split the strain energy of a mode into bending /
axial / torsion / ... parts). Massless DOFs that carry stiffness are
condensed statically for the eigenproblem (exact for the finite
eigenvalues).

Damping: discrete dampers (C) and complex springs (H = imaginary stiffness),
plus one model-wide spec (:class:`Damping`): modal ratios, Rayleigh
``C = alpha M + beta K`` or a hysteretic loss factor ``K (1 + j eta)``.

The FRF solvers are shared with the rest of the package: the direct solve
:func:`direct_receptance` (also behind
:meth:`hybridfbsm.coupling.Substructure.from_matrices`), the eigen solver
:func:`hybridfbsm.modal.real_modes` and the modal sum
:func:`hybridfbsm.modal.modal_sum`.
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..dofs import Dof, DofLike, DofTable
from ..errors import ConfigError, DofMismatchError, GridError
from ..frf import FRF, check_grid, check_kind
from ..modal import ModalModel, modal_sum, real_modes
from . import beam as _beam
from . import lumped as _lumped

DENSE_LIMIT = 3000
DampingKind = Literal["none", "modal", "rayleigh", "hysteretic"]


@dataclass(frozen=True)
class Damping:
    """Model-wide damping.

    Parameters
    ----------
    kind : {"none", "modal", "rayleigh", "hysteretic"}
    ratio : float or array
        Modal viscous damping ratio(s) for ``"modal"`` (one value, or one per
        mode from the lowest).
    alpha, beta : float
        Rayleigh coefficients: ``C = alpha M + beta K`` (1/s and s).
    eta : float
        Loss factor for ``"hysteretic"``: ``K -> K (1 + j eta)``.
    """

    kind: DampingKind = "none"
    ratio: float | tuple = 0.0
    alpha: float = 0.0
    beta: float = 0.0
    eta: float = 0.0

    def __post_init__(self):
        if self.kind not in ("none", "modal", "rayleigh", "hysteretic"):
            raise ConfigError(f"damping kind {self.kind!r} is not one of none, modal, rayleigh, hysteretic")
        for name in ("alpha", "beta", "eta"):
            if getattr(self, name) < 0:
                raise ConfigError(f"damping {name} must be >= 0, got {getattr(self, name)!r}")
        if np.any(np.asarray(self.ratio, float) < 0):
            raise ConfigError(f"damping ratio must be >= 0, got {self.ratio!r}")

    def ratios(self, wn: np.ndarray) -> np.ndarray:
        """Equivalent viscous ratio of each mode (hysteretic: eta/2 at resonance)."""
        wn = np.asarray(wn, float)
        if self.kind == "modal":
            r = np.asarray(self.ratio, float)
            if r.ndim == 0:
                return np.full(wn.shape, float(r))
            out = np.full(wn.shape, float(r[-1]))
            out[: min(len(r), len(wn))] = r[: len(wn)]
            return out
        if self.kind == "rayleigh":
            with np.errstate(divide="ignore"):
                z = np.where(wn > 0, self.alpha / (2 * np.where(wn > 0, wn, 1)) + self.beta * wn / 2, 0.0)
            return z
        if self.kind == "hysteretic":
            return np.full(wn.shape, self.eta / 2)
        return np.zeros(wn.shape)

    def modal_term(self, wn: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Imaginary part added to ``wn^2 - w^2`` in the modal denominator, (n_f, n_m)."""
        wn = np.asarray(wn, float)[None, :]
        w = np.asarray(w, float)[:, None]
        if self.kind == "hysteretic":
            return np.broadcast_to(self.eta * wn**2, (w.shape[0], wn.shape[1]))
        if self.kind == "rayleigh":
            return (self.alpha + self.beta * wn**2) * w
        return 2 * self.ratios(wn[0])[None, :] * wn * w


@dataclass
class Eigen:
    """Eigen solution of a model: frequencies (Hz), mass-normalised shapes."""

    freq_hz: np.ndarray
    shapes: np.ndarray
    complete: bool
    n_rigid: int


@dataclass(eq=False)
class FEModel:
    """An assembled linear FE model.

    Attributes
    ----------
    M, K : scipy.sparse (n, n)
        Mass (kg) and stiffness (N/m) on the free DOFs.
    C, H : scipy.sparse or None
        Discrete viscous damping and hysteretic (imaginary) stiffness.
    dofs : DofTable
        One DOF per row, with coordinates and the model's group.
    nodes : dict
        Node id -> (3,) coordinates (m), virtual nodes included.
    named_nodes : dict
        Name -> node id (e.g. ``{"propeller": 1, "stern_bearing": 3}``).
    dof_names : dict
        (group, node, axis) -> name, for internal DOFs of superelements.
    damping : Damping
    G : scipy.sparse or None
        Gyroscopic matrix per unit spin (skew, N s/m per rad/s) of the parts
        that spin about ``axial_axis``; the equations are
        ``M q'' + (C + spin G) q' + K q = f`` (docs/shaft_model.md).
    spin : float
        Spin speed (rad/s) the model was built at (K includes the spin
        stiffening of blades at that speed).
    modal_C : scipy.sparse or None
        The model-wide modal damping as a fixed viscous matrix (N s/m); a
        model at speed carries its standstill model's (damping is a property
        of the structure, not of the spin: docs/shaft_model.md). None: from
        this model's own real modes (:meth:`modal_damping_matrix`).
    """

    M: sp.spmatrix
    K: sp.spmatrix
    C: sp.spmatrix | None
    H: sp.spmatrix | None
    dofs: DofTable
    nodes: dict
    elements: list
    T: sp.spmatrix
    full_keys: list
    damping: Damping = field(default_factory=Damping)
    named_nodes: dict = field(default_factory=dict)
    dof_names: dict = field(default_factory=dict)
    axial_axis: int = 0
    name: str = ""
    virtual_nodes: set = field(default_factory=set)
    dense_limit: int = DENSE_LIMIT
    rigid_tol: float = 1e-12
    eig_shift: float = (2 * np.pi) ** 2
    G: sp.spmatrix | None = None
    spin: float = 0.0
    modal_C: sp.spmatrix | None = field(default=None, repr=False)
    _eig: Eigen | None = field(default=None, repr=False)
    _dof_blocks: np.ndarray | None = field(default=None, repr=False)

    # ------------------------------------------------------------------ basics
    @property
    def n_dof(self) -> int:
        return self.M.shape[0]

    @property
    def group(self) -> str:
        return self.dofs[0].group if len(self.dofs) else ""

    def __repr__(self):
        return f"FEModel({self.name or 'unnamed'}: {self.n_dof} DOFs, {len(self.elements)} elements)"

    def dof(self, label: DofLike) -> Dof:
        """A DOF from a label; the node may be a name, e.g. ``"stern_bearing:+Y"``."""
        if isinstance(label, Dof):
            return label
        text = str(label)
        grp, _, rest = text.rpartition("/")
        node, sep, direction = rest.rpartition(":")
        if sep and node.strip() in self.named_nodes:
            text = f"{grp + '/' if grp else ''}{self.named_nodes[node.strip()]}:{direction}"
        elif sep and self.named_nodes and not node.strip().lstrip("+-").isdigit():
            raise DofMismatchError(f"DOF {label!r}: unknown node name {node.strip()!r} in {self.name or 'the model'}; "
                                   f"known names: {', '.join(sorted(self.named_nodes))} (or a node number)")
        d = Dof.parse(text, group=self.group)
        if not self.dofs.contains(d):
            near = [x.label for x in self.dofs if x.node == d.node]
            hint = f"; node {d.node} has {', '.join(near)}" if near else f"; node {d.node} has no free DOF"
            raise DofMismatchError(f"DOF {label!r} is not a free DOF of {self.name or 'the model'}{hint}")
        return d

    def table(self, labels: Iterable[DofLike] | None) -> DofTable:
        """DOF table of the requested labels (all DOFs when None)."""
        if labels is None:
            return self.dofs
        if isinstance(labels, DofTable):
            return labels
        if isinstance(labels, (str, Dof)):
            labels = [labels]
        return DofTable([self.dof(x) for x in labels])

    def dense(self):
        """Dense (M, K) arrays."""
        return self.M.toarray(), self.K.toarray()

    def rigid_body_modes(self, ref=(0.0, 0.0, 0.0)) -> np.ndarray:
        """(n, 6) rigid-body displacement fields about the point ``ref``.

        Columns: translations x, y, z and rotations about x, y, z through
        ``ref``. Internal (virtual-node) DOFs are relative coordinates and
        stay zero.
        """
        R = np.zeros((self.n_dof, 6))
        ref = np.asarray(ref, float)
        for i, d in enumerate(self.dofs):
            if d.node in self.virtual_nodes:
                continue
            if d.axis < 3:
                R[i, d.axis] = 1.0
                r = self.nodes[d.node] - ref
                # u = theta x r  -> column for theta_b: e_b x r
                for b in range(3):
                    R[i, 3 + b] = np.cross(np.eye(3)[b], r)[d.axis]
            else:
                R[i, d.axis] = 1.0
        return R

    # ------------------------------------------------------------------- modes
    def _condensation(self):
        """Indices of the massless DOFs (zero mass row), condensed statically by the eigen solve."""
        Md = np.asarray(abs(self.M).sum(axis=1)).ravel()
        s = np.flatnonzero(Md == 0)
        return s

    def eigen(self, n: int | None = None, fmax: float | None = None, sparse: bool | None = None) -> Eigen:
        """Natural frequencies and mass-normalised shapes (cached when complete).

        Dense symmetric solve up to ``dense_limit`` DOFs, shift-invert Lanczos
        beyond. Rigid-body modes (eigenvalue below ``rigid_tol`` times the
        largest K_ii/M_ii) are set to exactly 0 Hz.
        """
        use_sparse = self.n_dof > self.dense_limit if sparse is None else sparse
        if not use_sparse:
            if self._eig is None:
                self._eig = self._dense_eigen()
            e = self._eig
        else:
            e = self._sparse_eigen(n, fmax)
        keep = np.ones(len(e.freq_hz), bool)
        if n is not None:
            keep &= np.arange(len(e.freq_hz)) < n
        if fmax is not None:
            keep &= e.freq_hz <= fmax
        return Eigen(e.freq_hz[keep], e.shapes[:, keep], e.complete and keep.all(), int((e.freq_hz[keep] == 0).sum()))

    def _lam_tol(self):
        Md, Kd = self.M.diagonal(), self.K.diagonal()
        ok = Md > 0
        scale = np.max(np.abs(Kd[ok]) / Md[ok]) if ok.any() else 1.0
        return self.rigid_tol * scale

    def _finish(self, lam, phi, complete):
        tol = self._lam_tol()
        lam = np.where(lam < tol, 0.0, lam)
        order = np.argsort(lam, kind="stable")
        lam, phi = lam[order], phi[:, order]
        return Eigen(np.sqrt(lam) / (2 * np.pi), phi, complete, int((lam == 0).sum()))

    # --------------------------------------------------- speed and asymmetry
    @property
    def speed_rpm(self) -> float:
        """Spin speed (rpm)."""
        return self.spin * 60.0 / (2 * np.pi)

    @property
    def gyroscopic(self) -> bool:
        """True when the model spins and has spinning inertia (its FRFs are non-reciprocal)."""
        return bool(self.spin) and self.G is not None

    def asymmetry(self) -> dict[str, float]:
        """Relative size of the skew part ``|A - A^T| / |A|`` of K, C and H (0 for symmetric matrices).

        A non-zero value (e.g. a journal bearing's cross-coupled
        ``k_yz != k_zy``) means circulatory forces: complex modes, possibly
        unstable, and no real modal superposition.
        """
        out = {}
        for name in ("K", "C", "H"):
            A = getattr(self, name)
            if A is None:
                continue
            big = abs(A).max()
            out[name] = float(abs(A - A.T).max() / big) if big else 0.0
        return out

    @property
    def symmetric(self) -> bool:
        """True when K, C and H are symmetric (to 1e-12) and nothing spins: real modes are exact."""
        return not self.gyroscopic and all(v <= 1e-12 for v in self.asymmetry().values())

    def complex_modes(self, fmax: float | None = None, damped: bool = True):
        """Complex (state-space) modes with whirl labels; see :func:`hybridfbsm.fe.rotor.complex_modes`."""
        from .rotor import complex_modes

        return complex_modes(self, fmax=fmax, damped=damped)

    def _real_modes(self, K, M):
        """:func:`~hybridfbsm.modal.real_modes`, with a clear error where K has lost positive definiteness."""
        try:
            return real_modes(K, M, self.eig_shift)
        except np.linalg.LinAlgError:
            spin = float(getattr(self, "spin", 0.0) or 0.0)
            why = (f" at {spin * 60 / (2 * np.pi):.4g} rpm: the blades' spin terms make it indefinite "
                   "(no real modes at that speed; lower the speed)" if spin else ": check for negative stiffness")
            raise ConfigError(f"{self.name or 'model'}: the stiffness matrix is not positive semi-definite{why}") \
                from None

    def _dense_eigen(self) -> Eigen:
        M, K = self.dense()
        if self.K is not None and (abs(self.K - self.K.T).max() > 0):
            K = 0.5 * (K + K.T)         # the real modes are those of the symmetric part (the skew part is not in them)
        s = self._condensation()
        if len(s) == 0:
            lam, phi = self._real_modes(K, M)
            return self._finish(lam, phi, True)
        m = np.setdiff1d(np.arange(self.n_dof), s)
        Kss = K[np.ix_(s, s)]
        try:
            G = -np.linalg.solve(Kss, K[np.ix_(s, m)])
        except np.linalg.LinAlgError:
            bad = ", ".join(self.dofs[i].label for i in s[:8])
            raise ConfigError(f"{self.name or 'model'}: DOFs without mass are not held by any stiffness: "
                              f"{bad}") from None
        Kc = K[np.ix_(m, m)] + K[np.ix_(m, s)] @ G
        lam, pm = self._real_modes(Kc, M[np.ix_(m, m)])
        phi = np.zeros((self.n_dof, len(lam)))
        phi[m] = pm
        phi[s] = G @ pm
        return self._finish(lam, phi, False)   # the infinite modes of the massless DOFs are left out

    def _sparse_eigen(self, n, fmax) -> Eigen:
        if n is None and fmax is None:
            raise ConfigError(f"{self.name or 'model'} has {self.n_dof} DOFs: give n or fmax for the sparse solver")
        # a negative shift keeps K - sigma M positive definite with rigid-body modes; its size (a small
        # fraction of the largest K_ii / M_ii) keeps the factorisation well conditioned
        sigma = -1e-6 * self._lam_tol() / self.rigid_tol
        k = n if n is not None else min(20, self.n_dof - 2)
        while True:
            k = min(k, self.n_dof - 2)
            lam, phi = spla.eigsh((0.5 * (self.K + self.K.T)).tocsc(), k=k, M=self.M.tocsc(), sigma=sigma, which="LM")
            if n is not None or lam.max() >= (2 * np.pi * fmax) ** 2 or k >= self.n_dof - 2:
                return self._finish(lam, phi, False)
            k *= 2

    def modes(self, n: int | None = None, fmax: float | None = None, sparse: bool | None = None) -> ModalModel:
        """Modes as a :class:`~hybridfbsm.modal.ModalModel` over all DOFs.

        The damping ratios are the equivalent viscous ratios of the model's
        :class:`Damping` (hysteretic: eta/2). Discrete dampers are not in
        them; use :meth:`frf` (direct) for non-proportional damping.
        """
        e = self.eigen(n, fmax, sparse)
        z = self.damping.ratios(2 * np.pi * e.freq_hz)
        return ModalModel(e.freq_hz, z, e.shapes, self.dofs, source=self.name)

    # ---------------------------------------------------------------- energies
    def expand(self, phi: np.ndarray) -> np.ndarray:
        """Shapes on the full (unconstrained) DOF list, (n_full, n_m)."""
        return self.T @ np.asarray(phi)

    def strain_energy(self, phi: np.ndarray) -> dict[str, np.ndarray]:
        """Strain energy of each mode by category (axial, torsion, bending, ...).

        Beams split exactly by deformation family (their local matrices are
        block-diagonal); connectors by global direction relative to
        ``axial_axis``; superelements give all to their category.
        """
        phi = np.atleast_2d(np.asarray(phi, float).T).T
        full = self.expand(phi)
        pos = {k: i for i, k in enumerate(self.full_keys)}
        out: dict[str, np.ndarray] = {}

        def add(cat, e):
            out[cat] = out.get(cat, 0.0) + e

        ax = self.axial_axis
        fam = {"axial": _beam.AXIAL, "torsion": _beam.TORSION,
               "bending": _beam.BENDING_XY + _beam.BENDING_XZ}
        for el in self.elements:
            if el.K is None:
                continue
            q = full[[pos[k] for k in el.keys]]
            if el.category == "beam":
                ql = el.T @ q
                Kl = el.T @ el.K @ el.T.T
                for cat, idx in fam.items():
                    i = np.array(idx)
                    add(cat, 0.5 * np.einsum("im,ij,jm->m", ql[i], Kl[np.ix_(i, i)], ql[i]))
            elif el.category == "directional":
                oa, ob = el.offsets
                Ta = _lumped.offset_transform(oa) if oa is not None else np.eye(6)
                rel = Ta @ q[:6]
                if len(el.keys) == 12:
                    Tb = _lumped.offset_transform(ob) if ob is not None else np.eye(6)
                    rel = rel - Tb @ q[6:]
                f = el.k6 @ rel
                for a in range(6):
                    cat = "axial" if a == ax else "torsion" if a == ax + 3 else "bending"
                    add(cat, 0.5 * rel[a] * f[a])
            else:
                add(el.category, 0.5 * np.einsum("im,ij,jm->m", q, el.K, q))
        return out

    def energy_fractions(self, phi: np.ndarray) -> dict[str, np.ndarray]:
        """Strain-energy fractions per category (sum 1 per flexible mode)."""
        e = self.strain_energy(phi)
        tot = sum(e.values())
        with np.errstate(invalid="ignore", divide="ignore"):
            return {k: np.where(tot > 0, v / np.where(tot > 0, tot, 1), 0.0) for k, v in e.items()}

    def kinetic_fractions(self, phi: np.ndarray, nodes: Iterable[int]) -> np.ndarray:
        """Share of each mode's kinetic energy carried by the DOFs of ``nodes``.

        Exact for nodes with a block-diagonal mass (lumped items); otherwise
        an apportioning of phi^T M phi by rows.
        """
        phi = np.atleast_2d(np.asarray(phi, float).T).T
        Mp = self.M @ phi
        nodes = set(nodes)
        rows = [i for i, d in enumerate(self.dofs) if d.node in nodes]
        tot = np.einsum("im,im->m", phi, Mp)
        return np.einsum("im,im->m", phi[rows], Mp[rows]) / tot

    # --------------------------------------------------------------------- FRF
    def _damping_C(self):
        """Model-wide damping as matrices for the direct solve: (C_extra, H_extra)."""
        d = self.damping
        if d.kind == "rayleigh":
            return d.alpha * self.M + d.beta * self.K, None
        if d.kind == "hysteretic":
            return None, d.eta * self.K
        if d.kind == "modal" and np.any(np.asarray(d.ratio) > 0):
            return self.modal_damping_matrix(), None
        return None, None

    def modal_damping_matrix(self) -> sp.csr_matrix | None:
        """The modal damping as a viscous matrix ``C = M Phi diag(2 zeta_r w_r) Phi^T M`` (N s/m).

        :attr:`modal_C` when set (a model at speed: its standstill model's),
        else from every real mode of this model; None without modal damping.
        Entries between DOFs that M and K do not couple (e.g. the axial /
        torsional and the lateral DOFs of a straight shaft) are zero: there
        they are rounding, and keeping them zero lets a direct solve take
        each uncoupled block on its own.
        """
        d = self.damping
        if self.modal_C is not None:
            return self.modal_C
        if d.kind != "modal" or not np.any(np.asarray(d.ratio) > 0):
            return None
        e = self.eigen(sparse=False)
        if not e.complete:
            raise ConfigError("modal damping in a direct solve needs every mode of a model without "
                              "massless DOFs; use method='modal' or Rayleigh/hysteretic damping")
        MP = self.M @ e.shapes
        z = d.ratios(2 * np.pi * e.freq_hz)
        C = (MP * (2 * z * 2 * np.pi * e.freq_hz)) @ MP.T
        block = dof_blocks(self.M, self.K)
        return sp.csr_matrix(np.where(block[:, None] == block[None, :], C, 0.0))

    def _check_grid(self, freq):
        freq = check_grid(np.asarray(freq, float), where=f"{self.name or 'model'} FRF grid")
        if freq[0] == 0:
            e = self.eigen(n=12)
            if e.n_rigid:
                raise GridError(f"{self.name or 'model'} has {e.n_rigid} rigid-body mode(s): the receptance at "
                                "0 Hz is infinite; start the grid above 0 Hz")
        return freq

    def frf(self, freq, outputs: Iterable[DofLike] | None = None, inputs: Iterable[DofLike] | None = None,
            kind: str = "receptance", method: Literal["auto", "direct", "modal"] = "auto",
            n_modes: int | None = None, fmax_modes: float | None = None, residuals: bool = True) -> FRF:
        """FRFs at the requested DOFs only.

        Parameters
        ----------
        freq : (n_f,) array
            Hz.
        outputs, inputs : labels, optional
            DOFs (node ids or node names, e.g. ``"stern_bearing:+Y"``);
            default all.
        kind : {"receptance", "mobility", "accelerance"}
        method : {"auto", "direct", "modal", "state"}
            ``direct``: solve ``(K - w^2 M + j w (C + spin G) + j H) X = B`` per
            line for the input columns only. ``state``: the same receptance
            from all complex modes of the first-order (state-space) form, one
            eigen solve for every line (:mod:`hybridfbsm.fe.rotor`). ``modal``: superposition of the modes
            (all of them, or ``n_modes`` / those up to ``fmax_modes`` plus a
            static upper residual); discrete damping is then handled by a
            per-line solve in modal coordinates; refused for a spinning or
            non-symmetric model. ``auto``: ``state`` (or ``direct`` beyond
            ``dense_limit`` DOFs) for a spinning or non-symmetric model (its
            FRFs are not reciprocal), else modal when all damping is
            proportional, direct otherwise.
        n_modes : int, optional
            ``modal``: superpose the first ``n_modes`` modes (default: all, or
            those up to ``fmax_modes``).
        fmax_modes : float, optional
            ``modal``: superpose the modes up to this frequency (Hz).
        residuals : bool
            ``modal`` with a truncated mode set: add the static upper residual
            of the modes left out (default True).
        """
        check_kind(kind)
        freq = self._check_grid(freq)
        outs, ins = self.table(outputs), self.table(inputs)
        io, so = self.dofs.locate(outs)
        ii, si = self.dofs.locate(ins)
        nonprop = self.C is not None or self.H is not None
        if method == "auto" and not self.symmetric:
            method = "state" if self.n_dof <= self.dense_limit else "direct"
        if method == "auto":
            method = "direct" if nonprop and n_modes is None and fmax_modes is None else "modal"
        if method == "modal" and not self.symmetric:
            raise ConfigError(f"{self.name or 'model'}: modal superposition of real modes is wrong for a "
                              f"{'spinning (gyroscopic)' if self.gyroscopic else 'non-symmetric'} model; use "
                              "method='auto', 'state' or 'direct'")
        if method == "direct":
            data = self._frf_direct(freq, io, ii)
        elif method == "state":
            from .rotor import state_space_receptance

            data = state_space_receptance(self, freq, io, ii)
        elif method == "modal":
            data = self._frf_modal(freq, io, ii, n_modes, fmax_modes, residuals)
        else:
            raise ConfigError(f"FRF method {method!r} is not one of auto, direct, modal")
        data = data * so[None, :, None] * si[None, None, :]
        return FRF(freq, data, outs, ins, "receptance", source=self.name).to_kind(kind)

    def _frf_direct(self, freq, io, ii):
        Cx, Hx = self._damping_C()
        Cg = self.spin * self.G if self.gyroscopic else None
        return direct_receptance(freq, self.M, self.K, _add(_add(self.C, Cx), Cg), _add(self.H, Hx), io, ii,
                                 dense_limit=self.dense_limit, blocks=self.dof_blocks() if Cg is not None else None)

    def dof_blocks(self) -> np.ndarray:
        """Block label of each DOF: the DOFs that M, K, C, H, the modal damping and the spin terms couple.

        Cached on first use (a copy whose matrices change must reset ``_dof_blocks``, as
        :meth:`~hybridfbsm.shaftline.speed.ShaftAtSpeed.at` sets the pattern of every speed).
        """
        if self._dof_blocks is None:
            Cx, Hx = self._damping_C()
            self._dof_blocks = dof_blocks(self.M, self.K, self.C, self.H, Cx, Hx, self.G if self.gyroscopic else None)
        return self._dof_blocks

    def _frf_modal(self, freq, io, ii, n_modes, fmax_modes, residuals):
        e = self.eigen(n_modes, fmax_modes)
        truncated = not e.complete
        wn = 2 * np.pi * e.freq_hz
        w = 2 * np.pi * freq
        po, pi = e.shapes[io], e.shapes[ii]
        nonprop = self.C is not None or self.H is not None
        if not nonprop:
            data = modal_sum(po, pi, wn, w, self.damping.modal_term(wn, w))
        else:
            Cm = _proj(self.C, e.shapes)
            Hm = _proj(self.H, e.shapes)
            data = np.empty((len(freq), len(io), len(ii)), complex)
            base = np.diag(wn**2)
            for k, wk in enumerate(w):
                D = base - wk**2 * np.eye(len(wn)) + 0j
                D += np.diag(1j * self.damping.modal_term(wn, w[k:k + 1])[0])
                if Cm is not None:
                    D += 1j * wk * Cm
                if Hm is not None:
                    D += 1j * Hm
                data[k] = po @ np.linalg.solve(D, pi.T)
        if truncated and residuals:
            data = data + self._upper_residual(e, io, ii)[None]
        return data

    def _upper_residual(self, e: Eigen, io, ii):
        """Static flexibility of the flexible modes left out, at (io, ii).

        The elastic flexibility ``sum_flexible phi phi^T / w_n^2`` is obtained
        exactly by a bordered solve that removes the rigid-body modes
        ``Phi_r`` (inertia relief): ``[K, M Phi_r; (M Phi_r)^T, 0] [x; l] =
        [(I - M Phi_r Phi_r^T) b; 0]``; the kept flexible modes are then
        subtracted.
        """
        rigid = e.freq_hz == 0
        B = np.zeros((self.n_dof, len(ii)))
        B[ii, np.arange(len(ii))] = 1.0
        if rigid.any():
            MR = self.M @ e.shapes[:, rigid]
            A = sp.bmat([[self.K, sp.csr_matrix(MR)], [sp.csr_matrix(MR.T), None]]).tocsc()
            rhs = np.vstack([B - MR @ (e.shapes[:, rigid].T @ B), np.zeros((MR.shape[1], len(ii)))])
            X = spla.splu(A).solve(rhs)[: self.n_dof]
        else:
            X = spla.splu(self.K.tocsc()).solve(B)
        flex = ~rigid
        wn2 = (2 * np.pi * e.freq_hz[flex]) ** 2
        kept = (e.shapes[io][:, flex] / wn2[None, :]) @ e.shapes[ii][:, flex].T
        return X[io] - kept


def dof_blocks(*mats) -> np.ndarray:
    """Block label of each DOF: the connected components of the matrices' joint sparsity pattern."""
    from scipy.sparse.csgraph import connected_components

    pattern = sum(abs(sp.csr_matrix(A)) for A in mats if A is not None)
    return connected_components(pattern, directed=False)[1]


def _add(a, b):
    if a is None:
        return b
    if b is None:
        return a
    return a + b


def _proj(A, phi):
    if A is None:
        return None
    P = phi.T @ (A @ phi)
    return P if np.any(P) else None


def direct_receptance(freq, M, K, C=None, H=None, rows=None, cols=None, col_signs=None,
                      dense_limit: int = DENSE_LIMIT, memory_mb: float = 128.0, blocks=None) -> np.ndarray:
    """Receptance ``(K - w^2 M + j w C + j H)^-1`` at the rows and columns asked for.

    Only the columns ``cols`` are solved for. Up to ``dense_limit`` DOFs the
    lines are solved in batches of dense systems (each batch under
    ``memory_mb``), beyond by a sparse LU per line.

    Parameters
    ----------
    freq : (n_f,) array
        Hz.
    M, K : (n, n) arrays or sparse matrices
        Mass (kg) and stiffness (N/m).
    C, H : (n, n), optional
        Viscous damping (N s/m) and hysteretic (imaginary) stiffness (N/m).
    rows, cols : index arrays, optional
        Output and input DOF positions (default all).
    col_signs : (n_cols,) array, optional
        Weights of the unit loads (default 1).
    dense_limit : int
        Largest number of DOFs solved as dense systems; beyond it a sparse
        LU per line.
    memory_mb : float
        Memory (MiB) of one batch of dense systems.
    blocks : (n,) int array, optional
        Block label per DOF, equal labels for DOFs the matrices couple
        (default: the connected components of their sparsity pattern).

    Returns
    -------
    (n_f, n_rows, n_cols) complex, m/N.

    Examples
    --------
    >>> import numpy as np
    >>> y = direct_receptance([0.0], np.eye(1), np.array([[4.0]]))
    >>> float(y[0, 0, 0].real)
    0.25
    """
    n = K.shape[0]
    rows = np.arange(n) if rows is None else np.asarray(rows, int)
    cols = np.arange(n) if cols is None else np.asarray(cols, int)
    B = np.zeros((n, len(cols)))
    B[cols, np.arange(len(cols))] = 1.0 if col_signs is None else col_signs
    w = 2 * np.pi * np.asarray(freq, float)
    out = np.empty((len(w), len(rows), len(cols)), complex)
    if n <= dense_limit:
        # DOF blocks that no matrix couples (a straight shaft's axial-torsional and lateral DOFs) are solved
        # apart: a fraction of the work of one dense solve, and only the blocks holding an input column
        out[:] = 0.0
        mats = [None if A is None else (A.toarray() if sp.issparse(A) else np.asarray(A)) for A in (M, K, C, H)]
        block = dof_blocks(M, K, C, H) if blocks is None else np.asarray(blocks)
        for b in np.unique(block[cols]):
            idx = np.flatnonzero(block == b)
            jc, jr = np.flatnonzero(block[cols] == b), np.flatnonzero(block[rows] == b)
            Md, Kd, Cd, Hd = [None if A is None else A.take(idx, 0).take(idx, 1) for A in mats]
            real = all(A is None or np.isrealobj(A) for A in (Md, Kd, Cd, Hd))
            Bb = B[np.ix_(idx, jc)]
            at = np.searchsorted(idx, rows[jr])
            m = len(idx)
            step = max(1, int(memory_mb * 2 ** 20 // (16 * m * m)))
            for a in range(0, len(w), step):
                D = np.empty((len(w[a:a + step]), m, m), complex)
                for j, wk in enumerate(w[a:a + step]):   # line by line: no (n_f, m, m) temporaries
                    if real:
                        D[j].real = Kd - wk * wk * Md
                        D[j].imag = 0.0 if Cd is None else wk * Cd
                    else:
                        D[j] = Kd - wk * wk * Md + (0.0 if Cd is None else 1j * wk * Cd)
                    if Hd is not None:
                        D[j] += 1j * Hd
                X = np.linalg.solve(D, np.broadcast_to(Bb, (D.shape[0], m, len(jc))))
                out[a:a + step, jr[:, None], jc[None, :]] = X[:, at]
        return out
    for k, wk in enumerate(w):
        Z = (K - wk ** 2 * M).astype(complex)
        if C is not None:
            Z = Z + 1j * wk * C
        if H is not None:
            Z = Z + 1j * H
        out[k] = spla.splu(sp.csc_matrix(Z)).solve(B.astype(complex))[rows]
    return out
