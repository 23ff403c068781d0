"""Path contributions, synthesis and on-board validation of a TPA inversion.

A path is one force row (a bearing direction at a seat): its contribution
to a target channel is ``H_target,row F_row``; their sum over the rows is
the synthesised target response, compared with the measured one. Channels
left out of the inversion (indicators) are predicted the same way and
compared with what they measured.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Contributions:
    """Contributions of every row to every target channel, per line.

    Attributes
    ----------
    paths : (n_l, n_t, n_r) complex
        ``H_target,row F_row``.
    measured : (n_l, n_t) complex
        Measured target responses.
    variance : (n_l, n_t) float
        First-order variance of the synthesised response (from the forces' and the target FRFs' variance).
    """

    paths: np.ndarray
    measured: np.ndarray
    variance: np.ndarray

    @property
    def synthesis(self) -> np.ndarray:
        """Sum of the path contributions (n_l, n_t)."""
        return self.paths.sum(-1)

    @property
    def error(self) -> np.ndarray:
        """Synthesis error ``|sum - measured| / |measured|`` per line and target (n_l, n_t)."""
        m = np.abs(self.measured)
        return np.abs(self.synthesis - self.measured) / np.where(m > 0, m, 1.0)

    @property
    def share(self) -> np.ndarray:
        """Share of each path in the target: ``|c_r|^2 / sum |c|^2`` (n_l, n_t, n_r)."""
        p = np.abs(self.paths) ** 2
        tot = p.sum(-1, keepdims=True)
        return p / np.where(tot > 0, tot, 1.0)

    def ranking(self) -> np.ndarray:
        """Row indices sorted by contribution magnitude, largest first, per line and target (n_l, n_t, n_r)."""
        return np.argsort(-np.abs(self.paths), axis=-1, kind="stable")

    def within(self, k: float = 2.0, relative: float = 0.0) -> np.ndarray:
        """True where the measured value lies inside ``synthesis +- (k sigma + relative |synthesis|)``."""
        tol = k * np.sqrt(self.variance) + relative * np.abs(self.synthesis)
        return np.abs(self.synthesis - self.measured) <= tol


def contributions(H: np.ndarray, forces: np.ndarray, measured: np.ndarray, force_var: np.ndarray | None = None,
                  H_var: np.ndarray | None = None) -> Contributions:
    """Path contributions ``H_target,row F_row`` and their sum against the measured targets.

    Parameters
    ----------
    H : (n_l, n_t, n_r) complex
        FRFs from the force rows to the target (or indicator) channels.
    forces : (n_l, n_r) complex
        Operational forces (e.g. :attr:`Inversion.forces`).
    measured : (n_l, n_t) complex
        Measured responses at those channels.
    force_var : (n_l, n_r), optional
        Variance of the forces (rows taken as independent).
    H_var : (n_l, n_t, n_r), optional
        Variance of the FRF entries.

    Returns
    -------
    Contributions
    """
    H = np.asarray(H, complex)
    F = np.asarray(forces, complex)
    paths = H * F[:, None, :]
    var = np.zeros(paths.shape[:2])
    if force_var is not None:
        var = var + np.einsum("ltr,lr->lt", np.abs(H) ** 2, force_var)
    if H_var is not None:
        var = var + np.einsum("ltr,lr->lt", H_var, np.abs(F) ** 2)
    return Contributions(paths, np.asarray(measured, complex), var)


def band_rms(values: np.ndarray, axis: int = 0) -> np.ndarray:
    """Root mean square of ``|values|`` along ``axis`` (over the lines of a band)."""
    return np.sqrt(np.mean(np.abs(values) ** 2, axis=axis))


def force_error(estimate: np.ndarray, truth: np.ndarray, share_min: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Band-RMS error per row ``rms(F - F_true) / rms(F_true)`` over the lines, and the rows that count.

    A row counts when its truth carries at least ``share_min`` of the summed mean-square force of all rows.

    Returns
    -------
    (n_r,) error, (n_r,) bool mask of the rows that count
    """
    t = band_rms(truth)
    e = band_rms(np.asarray(estimate) - truth) / np.where(t > 0, t, 1.0)
    return e, t ** 2 >= share_min * (t ** 2).sum()


def fit_sources(transfer: np.ndarray, forces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The source forces that best explain the inverted bearing forces, by least squares per line.

    Parameters
    ----------
    transfer : (n_l, n_r, n_s) complex
        Bearing force per unit source (the coupled model's load paths, N/N).
    forces : (n_l, n_r) complex
        Bearing forces from the inversion.

    Returns
    -------
    sources : (n_l, n_s) complex
        Fitted source forces, N.
    refit : (n_l, n_r) complex
        Bearing forces of the coupled model for those sources.
    """
    T = np.asarray(transfer, complex)
    U, s, Vh = np.linalg.svd(T, full_matrices=False)
    with np.errstate(divide="ignore"):
        g = np.where(s > s[:, :1] * 1e-12, 1.0 / s, 0.0)
    src = np.einsum("lks,lk,lrk,lr->ls", Vh.conj(), g, U.conj(), forces)
    return src, np.einsum("lrs,ls->lr", T, src)
