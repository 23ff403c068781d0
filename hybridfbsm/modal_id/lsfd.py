"""Least-squares frequency-domain (LSFD) residues with upper and lower residuals, and quality figures.

With the poles fixed, every FRF column (o, i) is fitted, in the data's own
kind (receptance times (j omega)^q, q = 0, 1, 2), by::

    H_oi(w) / (j w)^q = sum_r [A_r,oi / (j w - l_r) + conj(A_r,oi) / (j w - conj(l_r))]
                        + UR_oi - LR_oi / w^2

with real UR (residual flexibility, m/N) and LR (residual inertia, 1/kg).
The basis is the same for every column, so it is one real least-squares
problem with n_out * n_in right-hand sides. Each residue matrix A_r is
split into a mode shape psi_r (n_out) and participation L_r (n_in) by its
dominant singular pair: A_r ~ psi_r L_r^T.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LsfdFit:
    """An LSFD fit: residues (n_modes, n_out, n_in), shapes (n_out, n_modes), participation (n_in, n_modes).

    Also the upper and lower residuals (n_out, n_in).
    """

    residues: np.ndarray
    shapes: np.ndarray
    participation: np.ndarray
    upper_residual: np.ndarray
    lower_residual: np.ndarray


def _basis(omega, poles, power, upper, lower):
    jw = 1j * omega[:, None]
    g = jw ** power
    a = 1 / (jw - poles[None, :])
    b = 1 / (jw - poles.conj()[None, :])
    cols = [g * (a + b), g * 1j * (a - b)]
    if upper:
        cols.append(g)
    if lower:
        cols.append(-g / omega[:, None] ** 2)
    return np.hstack(cols)


def lsfd(freq, data, poles, power: int = 0, upper: bool = True, lower: bool = True) -> LsfdFit:
    """Residues and residuals of every FRF column for fixed poles.

    Parameters
    ----------
    freq : (n_f,) array
        Frequencies in Hz (> 0 when ``lower`` is set).
    data : (n_f, n_out, n_in) complex array
        FRFs of the kind whose receptance power is ``power``.
    poles : (n_modes,) complex array
        Poles in rad/s (positive imaginary part).
    power : int
        0 receptance, 1 mobility, 2 accelerance.
    upper, lower : bool
        Fit the upper (constant) and lower (-1/w^2) residual terms.

    Returns
    -------
    LsfdFit
    """
    n_f, n_out, n_in = data.shape
    n_m = len(poles)
    omega = 2 * np.pi * np.asarray(freq, float)
    basis = _basis(omega, np.asarray(poles), power, upper, lower)
    real = np.vstack([basis.real, basis.imag])
    scale = np.linalg.norm(real, axis=0)
    scale[scale == 0] = 1.0
    rhs = data.reshape(n_f, -1)
    coef = np.linalg.lstsq(real / scale, np.vstack([rhs.real, rhs.imag]), rcond=None)[0] / scale[:, None]
    res = (coef[:n_m] + 1j * coef[n_m:2 * n_m]).reshape(n_m, n_out, n_in)
    k = 2 * n_m
    ur = coef[k].reshape(n_out, n_in) if upper else np.zeros((n_out, n_in))
    lr = coef[k + int(upper)].reshape(n_out, n_in) if lower else np.zeros((n_out, n_in))
    shapes, part = split_residues(res)
    return LsfdFit(res, shapes, part, ur, lr)


def split_residues(residues: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shapes (n_out, n_m) and participation (n_in, n_m) with A_r ~ psi_r L_r^T.

    Each shape is scaled so that its largest component is 1 (real).
    """
    n_m, n_out, n_in = residues.shape
    shapes = np.zeros((n_out, n_m), complex)
    part = np.zeros((n_in, n_m), complex)
    for r in range(n_m):
        u, s, vh = np.linalg.svd(residues[r], full_matrices=False)
        psi, lvec = u[:, 0], s[0] * vh[0]
        big = psi[np.argmax(np.abs(psi))]
        if big != 0:
            psi, lvec = psi / big, lvec * big
        shapes[:, r], part[:, r] = psi, lvec
    return shapes, part


def mpc(shapes: np.ndarray) -> np.ndarray:
    """Modal phase collinearity per column: 1 for a mode with one phase (real mode), 0 for circular scatter.

    MPC = ((l1 - l2) / (l1 + l2))^2 with l1, l2 the eigenvalues of the 2 x 2
    covariance of (Re psi, Im psi).
    """
    shapes = np.atleast_2d(shapes)
    out = np.zeros(shapes.shape[1])
    for r in range(shapes.shape[1]):
        x, y = shapes[:, r].real, shapes[:, r].imag
        cov = np.array([[x @ x, x @ y], [x @ y, y @ y]])
        l1, l2 = np.linalg.eigvalsh(cov)[::-1]
        out[r] = ((l1 - l2) / (l1 + l2)) ** 2 if l1 + l2 > 0 else 0.0
    return out


def mpd(shapes: np.ndarray) -> np.ndarray:
    """Mean phase deviation per column in degrees (0 for a real mode).

    The magnitude-weighted mean of each component's phase distance (folded
    to 0-90 degrees) from the best-fit straight line through the complex
    components (principal direction of (Re psi, Im psi)).
    """
    shapes = np.atleast_2d(shapes)
    out = np.zeros(shapes.shape[1])
    for r in range(shapes.shape[1]):
        psi = shapes[:, r]
        _, _, vt = np.linalg.svd(np.column_stack([psi.real, psi.imag]), full_matrices=False)
        theta = np.arctan2(vt[0, 1], vt[0, 0])
        dev = np.abs(np.angle(psi * np.exp(-1j * theta)))
        dev = np.minimum(dev, np.pi - dev)
        w = np.abs(psi)
        out[r] = np.degrees(np.sum(w * dev) / np.sum(w)) if w.sum() > 0 else 0.0
    return out
