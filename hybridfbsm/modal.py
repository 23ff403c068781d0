"""Modal models and FRF synthesis by modal superposition.

    Y_ab(w) = sum_n phi_n(a) phi_n(b) / (m_n (w_n^2 - w^2 + 2 j zeta_n w_n w))
              + R_upper(a, b) - R_lower(a, b) / w^2

Rigid-body modes (w_n = 0) stay in the sum. Only the requested rows and
columns are computed.
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace

import numpy as np

from .dofs import DofLike, DofTable
from .errors import DofMismatchError, GridError
from .frf import FRF, check_grid, check_kind


@dataclass(frozen=True, eq=False)
class ModalModel:
    """Real normal modes of a substructure.

    Parameters
    ----------
    freq_hz : (n_m,) array
        Natural frequencies in Hz (0 for rigid-body modes).
    damping : (n_m,) array
        Viscous modal damping ratios (-).
    shapes : (n_dof, n_m) array
        Mode shapes at ``dofs``; mass-normalised unless ``modal_mass`` is given.
    dofs : DofTable
        The DOFs of the rows of ``shapes``.
    modal_mass : (n_m,) array, optional
        Modal masses in kg (None: shapes are mass-normalised, m_n = 1).
    upper_residual, lower_residual : (n_dof, n_dof) arrays, optional
        Residual flexibility (m/N) and residual inertia (1/kg, applied as
        -R/w^2) for the modes left out.
    source : str
        Where the modes come from (a file name, or "" if built in memory); used in messages.
    """

    freq_hz: np.ndarray
    damping: np.ndarray
    shapes: np.ndarray
    dofs: DofTable
    modal_mass: np.ndarray | None = None
    upper_residual: np.ndarray | None = None
    lower_residual: np.ndarray | None = None
    source: str = ""

    def __post_init__(self):
        f = np.atleast_1d(np.asarray(self.freq_hz, float))
        z = np.broadcast_to(np.asarray(self.damping, float), f.shape).copy()
        phi = np.asarray(self.shapes)
        phi = phi.astype(np.complex128 if np.iscomplexobj(phi) else float)
        dofs = self.dofs if isinstance(self.dofs, DofTable) else DofTable(self.dofs)
        if phi.ndim != 2 or phi.shape != (len(dofs), len(f)):
            raise GridError(f"mode shapes{self._at()} have shape {phi.shape}; expected ({len(dofs)}, {len(f)})")
        if np.any(f < 0) or not np.all(np.isfinite(f)):
            raise GridError(f"natural frequencies{self._at()} must be finite and >= 0")
        object.__setattr__(self, "freq_hz", f)
        object.__setattr__(self, "damping", z)
        object.__setattr__(self, "shapes", phi)
        object.__setattr__(self, "dofs", dofs)
        if self.modal_mass is not None:
            m = np.broadcast_to(np.asarray(self.modal_mass, float), f.shape).copy()
            if np.any(m <= 0):
                raise GridError(f"modal masses{self._at()} must be > 0")
            object.__setattr__(self, "modal_mass", m)
        for name in ("upper_residual", "lower_residual"):
            r = getattr(self, name)
            if r is None:
                continue
            r = np.asarray(r, np.complex128 if np.iscomplexobj(r) else float)
            if r.shape != (len(dofs), len(dofs)):
                raise GridError(f"{name}{self._at()} has shape {r.shape}; expected ({len(dofs)}, {len(dofs)})")
            object.__setattr__(self, name, r)

    def _at(self):
        return f" in {self.source}" if self.source else ""

    @property
    def n_modes(self) -> int:
        return len(self.freq_hz)

    def mass_normalised(self) -> ModalModel:
        """The same model with shapes scaled to unit modal mass."""
        if self.modal_mass is None:
            return self
        return replace(self, shapes=self.shapes / np.sqrt(self.modal_mass)[None, :], modal_mass=None)

    def select(self, modes: Iterable[int]) -> ModalModel:
        """Keep only the given mode indices (residuals kept as they are).

        Parameters
        ----------
        modes : iterable of int
            Zero-based mode indices, in the order wanted.
        """
        m = np.asarray(list(modes), int)
        mm = None if self.modal_mass is None else self.modal_mass[m]
        return replace(self, freq_hz=self.freq_hz[m], damping=self.damping[m], shapes=self.shapes[:, m],
                       modal_mass=mm)

    def frf(self, freq: np.ndarray, outputs: Iterable[DofLike] | None = None,
            inputs: Iterable[DofLike] | None = None, kind: str = "receptance",
            residuals: bool = True) -> FRF:
        """Synthesise FRFs at the requested DOFs.

        Parameters
        ----------
        freq : (n_f,) array
            Frequencies in Hz. A 0 Hz line is refused when rigid-body modes
            or a lower residual are present (the response is infinite).
        outputs, inputs : DOF labels, optional
            Rows and columns to compute (default: all DOFs).
        kind : {"receptance", "mobility", "accelerance"}
        residuals : bool
            Add the upper/lower residual terms when the model has them.
        """
        check_kind(kind)
        freq = check_grid(freq, where="synthesis grid")
        outs = self.dofs if outputs is None else DofTable(outputs)
        ins = self.dofs if inputs is None else DofTable(inputs)
        io, so = self.dofs.locate(outs)
        ii, si = self.dofs.locate(ins)
        w = 2 * np.pi * freq
        wn = 2 * np.pi * self.freq_hz
        has_rigid = np.any(wn == 0) or (residuals and self.lower_residual is not None)
        if has_rigid and np.any(freq == 0):
            raise GridError(f"modal synthesis{self._at()} at 0 Hz with rigid-body modes or a lower residual "
                            "is infinite: start the grid above 0 Hz")
        phi = self.mass_normalised().shapes
        po = phi[io] * so[:, None]
        pi = phi[ii] * si[:, None]
        data = modal_sum(po, pi, wn, w, 2 * self.damping[None, :] * wn[None, :] * w[:, None])
        if residuals and self.upper_residual is not None:
            data = data + (self.upper_residual[np.ix_(io, ii)] * np.outer(so, si))[None]
        if residuals and self.lower_residual is not None:
            data = data - (self.lower_residual[np.ix_(io, ii)] * np.outer(so, si))[None] / w[:, None, None] ** 2
        frf = FRF(freq, data, outs, ins, "receptance", source=self.source)
        return frf.to_kind(kind)


def modal_sum(po: np.ndarray, pi: np.ndarray, wn: np.ndarray, w: np.ndarray, damping_term) -> np.ndarray:
    """Receptance by modal superposition at the given rows and columns.

    ``Y[f, o, i] = sum_m po[o, m] pi[i, m] / (wn_m^2 - w_f^2 + j d[f, m])``

    Parameters
    ----------
    po, pi : (n_o, n_m), (n_i, n_m) arrays
        Mass-normalised shapes at the output and input DOFs (signs applied).
    wn : (n_m,) array
        Natural frequencies (rad/s).
    w : (n_f,) array
        Frequencies (rad/s).
    damping_term : (n_f, n_m) array or broadcastable
        ``d``: ``2 zeta wn w`` for viscous modal damping, ``eta wn^2`` for a
        loss factor, ``(alpha + beta wn^2) w`` for Rayleigh damping.

    Returns
    -------
    (n_f, n_o, n_i) complex, m/N.
    """
    d = (wn[None, :] ** 2 - w[:, None] ** 2) + 1j * np.broadcast_to(damping_term, (len(w), len(wn)))
    R = (po[:, None, :] * pi[None, :, :]).reshape(-1, len(wn))        # (n_o*n_i, n_m)
    return ((1.0 / d) @ R.T).reshape(len(w), po.shape[0], pi.shape[0])


def real_modes(K: np.ndarray, M: np.ndarray, shift: float = (2 * np.pi) ** 2) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (rad^2/s^2) and mass-normalised shapes of ``K phi = lambda M phi`` (dense, symmetric).

    ``eigh(K, M)`` has an absolute eigenvalue error of about eps * lambda_max,
    which a model with stiff, light DOFs makes large relative to its first
    modes. Solving ``M phi = mu (K + s M) phi`` (``mu = 1 / (lambda + s)``,
    ``s > 0`` so that rigid-body modes are fine) puts the low modes at the
    top of the spectrum; the shapes are then mass-normalised and the
    eigenvalues taken as Rayleigh quotients. The eigenvalues are returned
    as computed (in any order; round-off may leave rigid-body values
    slightly negative).

    Examples
    --------
    Two equal masses (1 kg) on springs (100 N/m) in a fixed-free chain:
    ``lambda = (3 -+ sqrt(5)) / 2 * 100``.

    >>> import numpy as np
    >>> lam, phi = real_modes(np.array([[200.0, -100.0], [-100.0, 100.0]]), np.eye(2))
    >>> np.allclose(np.sort(lam), [(3 - 5 ** 0.5) * 50, (3 + 5 ** 0.5) * 50], rtol=1e-14)
    True
    """
    from scipy.linalg import eigh

    _, phi = eigh(M, K + shift * M)
    phi = phi / np.sqrt(np.einsum("im,im->m", phi, M @ phi))[None, :]
    lam = np.einsum("im,im->m", phi, K @ phi)
    return lam, phi


def modes_from_matrices(M: np.ndarray, K: np.ndarray, dofs: DofTable, damping: float | np.ndarray = 0.0,
                        n_modes: int | None = None) -> ModalModel:
    """Mass-normalised real modes of (K - w^2 M) phi = 0 by a dense symmetric solve (:func:`real_modes`).

    Parameters
    ----------
    M, K : (n, n) arrays
        Symmetric mass (kg) and stiffness (N/m) matrices; M positive definite.
    dofs : DofTable
    damping : float or (n_m,) array
        Modal damping ratios given to the modes.
    n_modes : int, optional
        Keep the lowest modes only.
    """
    if len(dofs) != M.shape[0]:
        raise DofMismatchError(f"{len(dofs)} DOF labels for matrices of size {M.shape[0]}")
    lam, phi = real_modes(np.asarray(K, float), np.asarray(M, float))
    order = np.argsort(lam, kind="stable")
    lam, phi = np.clip(lam[order], 0.0, None), phi[:, order]  # round-off makes rigid-body modes slightly negative
    if n_modes is not None:
        lam, phi = lam[:n_modes], phi[:, :n_modes]
    f = np.sqrt(lam) / (2 * np.pi)
    return ModalModel(f, np.broadcast_to(damping, f.shape), phi, dofs)
