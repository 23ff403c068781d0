"""Coupled FRFs and their derivatives for changed connector rows, by the low-rank update.

With the rows ``r`` (k of them) taken out of the base interface and put
back with the per-line diagonal impedance ``D = diag(d)`` (N/m), the
coupled receptance is (Woodbury, as in
:func:`hybridfbsm.coupling.sweep_reduced`)::

    Y(d) = Y0 - Pe H^-1 D R,        H = I + D GA

and its derivative with respect to one impedance ``d_j`` is a rank-1
product::

    dY / dd_j = -(Pe H^-1 e_j) (e_j^T (I - GA H^-1 D) R)

The left factor is the coupled response at the outputs to a unit force
pair across row ``j``, the right factor the coupled relative motion of
row ``j`` per unit input: ``-Y_c[o, j] Y_c[j, i]``. Neither needs a new
coupling; one evaluation costs a k x k solve per line.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..coupling.kernels import interface_system

__all__ = ["ReducedModel", "reduced_model"]


@dataclass
class ReducedModel:
    """The connector-space factors of one assembly with ``k`` rows left free.

    Attributes
    ----------
    freq : (n_f,) Hz
    Y0 : (n_f, n_o, n_i) complex
        Coupled receptance with the free rows unjoined (m/N).
    Pe : (n_f, n_o, k)
        Output response to unit force pairs across the free rows (m/N).
    GA : (n_f, k, k)
        Relative motion of the free rows per unit force pair (m/N).
    R : (n_f, k, n_i)
        Relative motion of the free rows per unit input (m/N).
    rows : (k,) int
        Interface rows (of the assembly) that are free.
    """

    freq: np.ndarray
    Y0: np.ndarray
    Pe: np.ndarray
    GA: np.ndarray
    R: np.ndarray
    rows: np.ndarray

    @property
    def k(self) -> int:
        """Number of free rows."""
        return len(self.rows)

    def _solve(self, d: np.ndarray):
        d = np.broadcast_to(np.asarray(d, complex), (len(self.freq), self.k))
        H = np.eye(self.k)[None] + d[:, :, None] * self.GA
        if self.k == 1:  # a scalar per line: no batched LAPACK call
            return d, H, d[:, :, None] * self.R / H
        X = np.linalg.solve(H, d[:, :, None] * self.R)  # H^-1 D R, (n_f, k, n_i)
        return d, H, X

    def evaluate(self, d: np.ndarray) -> np.ndarray:
        """Coupled receptance (n_f, n_o, n_i) for row impedances ``d`` ((k,) or (n_f, k), N/m)."""
        _, _, X = self._solve(d)
        return self.Y0 - self.Pe @ X

    def evaluate_with_derivatives(self, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Coupled receptance and its derivatives by the rank-1 update formula.

        Returns
        -------
        Y : (n_f, n_o, n_i) complex
        dY : (n_f, k, n_o, n_i) complex
            ``dY[:, j] = dY / dd_j`` (m/N per N/m).
        """
        d, H, X = self._solve(d)
        Y = self.Y0 - self.Pe @ X
        left = np.linalg.solve(np.swapaxes(H, 1, 2), np.swapaxes(self.Pe, 1, 2))  # (H^-T Pe^T) = (Pe H^-1)^T
        right = self.R - self.GA @ X  # (I - GA H^-1 D) R, (n_f, k, n_i)
        dY = -left[:, :, :, None] * right[:, :, None, :]
        return Y, dY

    def values_at(self, d: np.ndarray, f_idx, o_idx, i_idx) -> np.ndarray:
        """Coupled receptance (n_pts,) at chosen (line, output, input) points, without derivatives."""
        return self.points(f_idx, o_idx, i_idx)(d)

    def points(self, f_idx, o_idx, i_idx):
        """A function ``d -> Y`` at fixed (line, output, input) points, with their rows of Y0 and Pe gathered once."""
        Y0p, Pep = self.Y0[f_idx, o_idx, i_idx], self.Pe[f_idx, o_idx, :]

        def at(d):
            _, _, X = self._solve(d)
            return Y0p - np.einsum("pk,pk->p", Pep, X[f_idx, :, i_idx])

        return at

    def at_points(self, d: np.ndarray, f_idx, o_idx, i_idx) -> tuple[np.ndarray, np.ndarray]:
        """Coupled receptance and its derivatives at chosen (line, output, input) points only.

        Parameters
        ----------
        d : (k,) or (n_f, k) complex
            Row impedances (N/m).
        f_idx, o_idx, i_idx : (n_pts,) int arrays
            Line, output and input of each point.

        Returns
        -------
        Y : (n_pts,) complex
        dY : (n_pts, k) complex
            ``dY[:, j] = dY / dd_j`` at the points (the rank-1 formula).
        """
        d, H, X = self._solve(d)
        left = np.linalg.solve(np.swapaxes(H, 1, 2), np.swapaxes(self.Pe, 1, 2))  # (n_f, k, n_o)
        right = self.R - self.GA @ X  # (n_f, k, n_i)
        Y = self.Y0[f_idx, o_idx, i_idx] - np.einsum("pk,pk->p", self.Pe[f_idx, o_idx, :], X[f_idx, :, i_idx])
        dY = -left[f_idx, :, o_idx] * right[f_idx, :, i_idx]
        return Y, dY


def reduced_model(assembly, rows: dict, outputs, inputs, freq=None) -> tuple[ReducedModel, np.ndarray]:
    """Factor ``assembly`` once with the given connector directions left free.

    Parameters
    ----------
    assembly : hybridfbsm.coupling.Assembly
    rows : dict
        Connector name -> list of its row numbers to free (per-direction
        connectors only).
    outputs, inputs : DOF labels of the coupled FRF wanted.
    freq : (n_f,) Hz, optional
        Default: the assembly's common grid.

    Returns
    -------
    (ReducedModel, nominal) where ``nominal`` (n_f, k) is the complex
    impedance (stiffness + j w damping, N/m) the freed rows had.
    """
    f = assembly._grid(freq, False)[0]
    overrides, glob, nominal = {}, [], []
    for name, dirs in rows.items():
        r, ov, _ = assembly._sweep_rows([name], "stiffness", list(dirs), f, False)
        con = next(c for c in assembly.connectors if c.name == name)
        Kd, Cd = con.per_direction(f, False)
        w = 2 * np.pi * f[:, None]
        nominal.append(Kd[:, list(dirs)] + 1j * w * Cd[:, list(dirs)])
        # freeing the whole row: its damping leaves the base too and comes back in d
        zb, rig = ov[name]
        zb = np.array(zb)
        zb[:, list(dirs)] = 0.0
        overrides[name] = (zb, rig)
        glob += r
    plan = assembly._plan(outputs, inputs, f, False, overrides)
    Y_oi, P, G, Q = assembly._blocks(plan, slice(0, len(f)))
    rows_arr = np.asarray(glob, int)
    A, rhs = interface_system(G, Q, plan.z, plan.Z, plan.rigid)
    m, k, n_i = G.shape[1], len(rows_arr), Q.shape[2]
    E = np.zeros((m, k))
    E[rows_arr, np.arange(k)] = 1.0
    sol = np.linalg.solve(A, np.concatenate([rhs, np.broadcast_to(E, (len(f), m, k))], axis=2))
    X, Ae = sol[:, :, :n_i], sol[:, :, n_i:]
    Gk = G[:, rows_arr, :]
    model = ReducedModel(f, Y_oi - P @ X, P @ Ae, Gk @ Ae, Q[:, rows_arr, :] - Gk @ X, rows_arr)
    return model, np.concatenate(nominal, axis=1)
