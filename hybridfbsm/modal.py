"""Modal models and FRF synthesis by modal superposition.

    Y_ab(w) = sum_n phi_n(a) phi_n(b) / (m_n (w_n^2 - w^2 + 2 j zeta_n w_n w))
              + R_upper(a, b) - R_lower(a, b) / w^2

Rigid-body modes (w_n = 0) stay in the sum. Only the requested rows and
columns are computed.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Iterable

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

    def mass_normalised(self) -> "ModalModel":
        """The same model with shapes scaled to unit modal mass."""
        if self.modal_mass is None:
            return self
        return replace(self, shapes=self.shapes / np.sqrt(self.modal_mass)[None, :], modal_mass=None)

    def select(self, modes: Iterable[int]) -> "ModalModel":
        """Keep only the given mode indices (residuals kept as they are)."""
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
        inv_d = 1.0 / (wn[None, :] ** 2 - w[:, None] ** 2 + 2j * self.damping[None, :] * wn[None, :] * w[:, None])
        data = (po[None, :, :] * inv_d[:, None, :]) @ pi.T[None, :, :]
        if residuals and self.upper_residual is not None:
            data = data + (self.upper_residual[np.ix_(io, ii)] * np.outer(so, si))[None]
        if residuals and self.lower_residual is not None:
            data = data - (self.lower_residual[np.ix_(io, ii)] * np.outer(so, si))[None] / w[:, None, None] ** 2
        frf = FRF(freq, data, outs, ins, "receptance", source=self.source)
        return frf.to_kind(kind)


def modes_from_matrices(M: np.ndarray, K: np.ndarray, dofs: DofTable, damping: float | np.ndarray = 0.0,
                        n_modes: int | None = None) -> ModalModel:
    """Mass-normalised real modes of (K - w^2 M) phi = 0 by a dense symmetric solve.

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
    from scipy.linalg import eigh

    if len(dofs) != M.shape[0]:
        raise DofMismatchError(f"{len(dofs)} DOF labels for matrices of size {M.shape[0]}")
    lam, phi = eigh(K, M)
    lam = np.clip(lam, 0.0, None)  # round-off makes rigid-body modes slightly negative
    if n_modes is not None:
        lam, phi = lam[:n_modes], phi[:, :n_modes]
    f = np.sqrt(lam) / (2 * np.pi)
    return ModalModel(f, np.broadcast_to(damping, f.shape), phi, dofs)
