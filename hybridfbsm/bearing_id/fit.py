"""The FRF misfit between the low-rank-updated prediction and the test, and its minimisation.

Residual per kept line ``f``, output ``o`` and input ``i`` (see docs/bearing_id.md)::

    r = w (log(Y(p) / H_test)),      w = 1 / sqrt(s_coh^2 + floor^2)

split into its real part (log-magnitude error) and imaginary part (phase
error, rad). ``s_coh^2 = (1 - g^2) / (2 n g^2)`` is the variance of the
real and of the imaginary part of ``log H`` of an H1 estimate with
coherence ``g^2`` from ``n`` averages (:mod:`hybridfbsm.uncertainty`);
``floor`` stands for the model-form error the coherence does not know.
The parameters are ``theta = log(k / k_nominal)`` per direction and, where
asked, the loss factor ``eta``. The Jacobian comes from the rank-1 update
formula (:mod:`.update`), never from finite differences.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Misfit", "FitOutcome", "fit", "levenberg_marquardt", "weights", "sandwich_covariance",
           "weighted_log_ratio"]


def weights(coherence: np.ndarray | None, n_averages: int, floor: float, min_coherence: float) -> np.ndarray:
    """Residual weights ``1 / sqrt(s_coh^2 + floor^2)`` (0 where the coherence is below ``min_coherence``).

    Parameters
    ----------
    coherence : (n_f, n_o, n_i) or None
        Ordinary coherence of the test (None: noise-free, the floor only).
    n_averages : int
    floor : float
        Model-form error, log units (0.02 is 2 % in magnitude, 0.02 rad in phase).
    min_coherence : float
    """
    if coherence is None:
        return np.full((1, 1, 1), 1.0 / max(floor, 1e-12))
    g = np.clip(coherence, 1e-3, 0.9999)  # 4-decimal files print 1.0 for anything above 0.99995
    var = (1.0 - g) / (2.0 * n_averages * g) + floor ** 2
    return np.where(coherence >= min_coherence, 1.0 / np.sqrt(var), 0.0)


def weighted_log_ratio(z: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``[w log|z|, w arg z]`` (2 n,): the real and imaginary parts of ``w log z`` (principal branch).

    The same numbers as ``np.log`` of the complex ratio, about ten times faster (log of the
    modulus and ``arctan2``); the phase error is wrapped to (-pi, pi].
    """
    return np.concatenate([w * np.log(np.abs(z)), w * np.angle(z)])


@dataclass
class Misfit:
    """Weighted residuals and their Jacobian for a parameter vector.

    Parameters
    ----------
    model : ReducedModel
        Low-rank factors with the identified rows free.
    nominal : (n_f, k) complex
        The rows' nominal impedance (N/m).
    test : (n_f, n_o, n_i) complex
        Test FRFs in receptance (m/N) on the model's grid.
    weight : (n_f, n_o, n_i) float
        Residual weights; 0 leaves a point out.
    loss : list
        Per row: True to estimate its loss factor, a number to fix it, None
        to keep the nominal impedance's imaginary part.
    history : list, optional
        Filled by each evaluation with ``(cost, p)``, the half sum of squared
        weighted residuals and a copy of the parameter vector; starts empty.
    """

    model: object
    nominal: np.ndarray
    test: np.ndarray
    weight: np.ndarray
    loss: list
    history: list = field(default_factory=list)

    def __post_init__(self):
        self.mask = self.weight > 0
        self.w = self.weight[self.mask]
        self.test_kept = self.test[self.mask]
        self.points = np.nonzero(self.mask)
        self._values = self.model.points(*self.points)
        self.k_real = self.nominal.real.copy()
        self.loss_rows = [j for j, x in enumerate(self.loss) if x is True]
        self.n_p = self.model.k + len(self.loss_rows)
        self._cache = (None, None, None)

    @property
    def n_residuals(self) -> int:
        """Number of real residuals (twice the kept complex points)."""
        return 2 * int(self.mask.sum())

    def impedance(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Row impedances (n_f, k) and their derivatives (n_f, n_p) w.r.t. each parameter."""
        k = self.model.k
        scale = np.exp(p[:k])
        eta = dict(zip(self.loss_rows, p[k:], strict=True))
        d = np.empty_like(self.nominal)
        dd = np.zeros((len(self.model.freq), self.n_p), complex)
        for j in range(k):
            if self.loss[j] is None:
                d[:, j] = scale[j] * self.nominal[:, j]
                dd[:, j] = d[:, j]
                continue
            e = eta[j] if j in eta else float(self.loss[j])
            d[:, j] = scale[j] * self.k_real[:, j] * (1 + 1j * e)
            dd[:, j] = d[:, j]
            if j in eta:
                dd[:, k + self.loss_rows.index(j)] = 1j * scale[j] * self.k_real[:, j]
        return d, dd

    def evaluate(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Weighted residuals (n_res,) and Jacobian (n_res, n_p) at ``p``."""
        p = np.asarray(p, float)
        if self._cache[0] is not None and np.array_equal(self._cache[0], p):
            return self._cache[1], self._cache[2]
        d, dd = self.impedance(p)
        Y, dY = self.model.at_points(d, *self.points)
        rows = [j if j < self.model.k else self.loss_rows[j - self.model.k] for j in range(self.n_p)]
        # d log Y / d p = (dY / d d_j) (d d_j / d p) / Y
        J = dY[:, rows] * dd[self.points[0]] * (self.w / Y)[:, None]
        res, jac = weighted_log_ratio(Y / self.test_kept, self.w), np.concatenate([J.real, J.imag])
        self._cache = (p.copy(), res, jac)
        self.history.append((float(0.5 * res @ res), p.copy()))
        return res, jac

    def residuals(self, p: np.ndarray) -> np.ndarray:
        """Weighted residuals (n_res,) only (no Jacobian, not recorded in :attr:`history`)."""
        d, _ = self.impedance(np.asarray(p, float))
        return weighted_log_ratio(self._values(d) / self.test_kept, self.w)

    def cost(self, p: np.ndarray) -> float:
        """Half the sum of squared weighted residuals at ``p``."""
        r, _ = self.evaluate(p)
        return float(0.5 * r @ r)

    def blocks(self, block_hz: float) -> np.ndarray:
        """Frequency-block number of every residual (blocks of ``block_hz`` Hz), (n_res,)."""
        f = np.broadcast_to(self.model.freq[:, None, None], self.mask.shape)[self.mask]
        b = np.floor((f - self.model.freq[0]) / block_hz).astype(int)
        return np.concatenate([b, b])


def sandwich_covariance(J: np.ndarray, r: np.ndarray, blocks: np.ndarray) -> tuple[np.ndarray, int]:
    """Cluster-robust covariance ``B^-1 (sum_b g_b g_b^T) B^-1`` with ``B = J^T J``, ``g_b = J_b^T r_b``.

    The clusters are frequency blocks: the model-form error is smooth in
    frequency, so residuals of neighbouring lines are not independent, and
    the scatter of the per-block scores measures how much the estimate
    would move with other lines. A small-sample factor ``n_b / (n_b - p)``
    is applied.

    Returns
    -------
    (cov (p, p), number of blocks)
    """
    B = J.T @ J
    Binv = np.linalg.pinv(B)
    ids, inv = np.unique(blocks, return_inverse=True)
    g = np.zeros((len(ids), J.shape[1]))
    np.add.at(g, inv, J * r[:, None])
    n_b, n_p = len(ids), J.shape[1]
    meat = g.T @ g * (n_b / max(n_b - n_p, 1))
    return Binv @ meat @ Binv, n_b


@dataclass
class FitOutcome:
    """One least-squares fit: parameters, covariance, convergence."""

    p: np.ndarray
    cov: np.ndarray
    n_blocks: int
    cost: float
    cost_start: float
    converged: bool
    message: str
    n_evaluations: int
    sensitivity: np.ndarray
    history: list
    singular_values: np.ndarray = None
    cov_residual: np.ndarray = None

    def __post_init__(self):
        if self.cov_residual is None:  # the residuals' part of ``cov`` (other terms may be added to ``cov``)
            self.cov_residual = self.cov


def levenberg_marquardt(fun, p0: np.ndarray, lower: np.ndarray, upper: np.ndarray, max_iterations: int,
                        tol: float = 1e-10) -> tuple[np.ndarray, bool, str, int]:
    """Levenberg-Marquardt on the normal equations, steps clipped to the box ``[lower, upper]``.

    ``fun(p)`` returns the residuals (n,) and the Jacobian (n, n_p). The
    n_p x n_p normal equations are used (n_p is small), with Marquardt's
    diagonal scaling. Converged when the relative decrease of the cost and
    the step are both below ``tol``, or the projected gradient vanishes.

    Returns
    -------
    (p, converged, message, evaluations)
    """
    p = np.clip(np.asarray(p0, float), lower, upper)
    r, J = fun(p)
    cost, lam, n_eval = 0.5 * r @ r, 1e-3, 1
    while n_eval < max_iterations:
        A, g = J.T @ J, J.T @ r
        free = ~(((p <= lower) & (g > 0)) | ((p >= upper) & (g < 0)))  # at a bound and pushed outwards: held
        if np.all(np.abs(g[free]) <= tol * max(cost, 1e-300)):
            return p, True, "projected gradient below tolerance", n_eval
        diag = np.where(np.diag(A) > 0, np.diag(A), 1.0)
        step = np.zeros_like(p)
        Af = A[np.ix_(free, free)] + lam * np.diag(diag[free])
        step[free] = np.linalg.solve(Af, -g[free])
        p_new = np.clip(p + step, lower, upper)
        r_new, J_new = fun(p_new)
        n_eval += 1
        cost_new = 0.5 * r_new @ r_new
        if cost_new <= cost:
            small = (cost - cost_new) <= tol * cost and np.max(np.abs(p_new - p)) <= np.sqrt(tol)
            p, r, J, cost = p_new, r_new, J_new, cost_new
            lam = max(lam / 3.0, 1e-12)
            if small:
                return p, True, "cost and step below tolerance", n_eval
        else:
            lam *= 4.0
            if lam > 1e12:
                return p, True, "no step decreases the cost (a minimum within the bounds)", n_eval
    return p, False, f"stopped after {max_iterations} evaluations", n_eval


def fit(misfit: Misfit, p0: np.ndarray, lower: np.ndarray, upper: np.ndarray, active: list, max_iterations: int,
        block_hz: float) -> FitOutcome:
    """Minimise the misfit over the ``active`` parameters (the others stay at ``p0``) within the bounds.

    Levenberg-Marquardt (:func:`levenberg_marquardt`) with the analytic
    Jacobian of :meth:`Misfit.evaluate`. The returned covariance and
    sensitivities are over the active parameters.
    """
    active = list(active)
    start = len(misfit.history)
    cost0 = misfit.cost(p0)

    def full(x):
        p = p0.copy()
        p[active] = x
        return p

    def fun(x):
        r, J = misfit.evaluate(full(x))
        return r, J[:, active]

    if active:
        x, converged, message, nfev = levenberg_marquardt(fun, p0[active], lower[active], upper[active],
                                                          max_iterations)
        p = full(x)
    else:
        p, converged, message, nfev = p0.copy(), True, "no parameter left to fit", 0
    r, J = misfit.evaluate(p)
    J = J[:, active]
    cov, n_b = sandwich_covariance(J, r, misfit.blocks(block_hz))
    sens = np.linalg.norm(J, axis=0)
    sv = np.linalg.svd(J, compute_uv=False) if len(active) else np.zeros(0)
    return FitOutcome(p, cov, n_b, float(0.5 * r @ r), cost0, converged, message, nfev,
                      sens / max(sens.max(), 1e-300) if len(sens) else sens, misfit.history[start:],
                      sv / max(sv.max(), 1e-300) if len(sv) else sv)
