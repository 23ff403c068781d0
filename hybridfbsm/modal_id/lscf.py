"""Poly-reference least-squares complex frequency-domain (pLSCF, "PolyMAX") poles.

Right matrix-fraction model with real coefficients in the z-domain,
z = exp(j omega dt), dt = 1 / (2 f_max)::

    H(omega) (n_out x n_in) = B(z) A(z)^-1,   A(z) = sum_k alpha_k z^k,  alpha_p = I

For each output o the equation error (1 x n_in) on line f is
``w_o(f) [sum_k z^k beta_ok - H_o(f) sum_k z^k alpha_k]``. The numerator
coefficients are eliminated output by output (reduced normal equations,
Guillaume et al. 2003, Peeters et al. 2004):

    M = sum_o (T_o - S_o^T R_o^-1 S_o),  M alpha = 0

R_o, S_o and T_o are Toeplitz in the coefficient index, so they are built
from 2 p_max + 1 lag sums. The coefficients are ordered order-major, so
the blocks of a lower order are the leading blocks of the highest order's
R_o, S_o and T. With R_o = L_o L_o^T, the leading block of L_o is the
Cholesky factor of the leading block of R_o, so ``Z_o = L_o^-1 S_o`` is
computed once and ``M`` of order p is ``T^(p) - sum_o sum_{k<=p} z_ok^T z_ok``
restricted to its leading ``(p+1) n_in`` rows and columns: an accumulation
over k, one linear solve and one companion eigenvalue problem per order.

Reference compression: with more than ``MAX_REFERENCES`` references the
poles are fitted on ``H V_r``, the FRFs projected onto the leading real right
singular vectors of the weighted FRF matrix (stacked over lines and outputs,
real and imaginary parts), keeping those with a singular value of at least
``COMPRESSION_TOL`` times the largest, at most ``MAX_REFERENCES``. H V_r has
the poles of H; the pole vectors found in the compressed space are expanded
back as ``L = V_r L_v``. See docs/modal_id.md, "Many references".
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

MAX_REFERENCES = 6
"""More references than this are compressed before the pole fit (and this is the cap of the compressed count)."""
COMPRESSION_TOL = 1e-2
"""Relative singular value (to the largest) below which a compressed reference is dropped (-40 dB)."""


@dataclass(frozen=True)
class OrderPoles:
    """Physical poles of one model order.

    Attributes
    ----------
    order : int
        Polynomial order p (p * n_in poles before filtering).
    poles : (n,) complex array
        Continuous-time poles lambda = -zeta omega_n + j omega_d in rad/s,
        positive frequency, stable, inside the band.
    freq_hz : (n,) array
        Natural frequencies |lambda| / 2 pi in Hz.
    damping : (n,) array
        Damping ratios -Re(lambda) / |lambda|.
    participation : (n, n_in) complex array
        Unit-norm pole (participation) vectors: left null vectors of A(z).
    """

    order: int
    poles: np.ndarray
    freq_hz: np.ndarray
    damping: np.ndarray
    participation: np.ndarray


def _lag_sums(omega, dt, weights2, data, p_max):
    """Lag sums r (2P-1, n_out), s (2P-1, n_out, n_in), t (2P-1, n_in, n_in); P = p_max + 1."""
    lags = np.arange(-p_max, p_max + 1)
    e = np.exp(1j * dt * np.outer(lags, omega))  # (2P-1, n_f)
    n_f, n_out, n_in = data.shape
    r = e @ weights2
    s = (e @ (weights2[:, :, None] * data).reshape(n_f, -1)).reshape(len(lags), n_out, n_in)
    c = np.einsum("fo,foi,foj->fij", weights2, data.conj(), data, optimize=True)
    t = (e @ c.reshape(n_f, -1)).reshape(len(lags), n_in, n_in)
    return r.real, s, t


def reduced_blocks(omega, dt, weights, data, p_max):
    """Build T and Z_o = L_o^-1 S_o for the highest order.

    Parameters
    ----------
    omega : (n_f,) array
        Angular frequencies in rad/s.
    dt : float
        Sampling time of the z-domain model in s.
    weights : (n_f, n_out) array
        Real weights of the equation errors per line and output.
    data : (n_f, n_out, n_in) complex array
    p_max : int
        Highest polynomial order.

    Returns
    -------
    T : (P n_in, P n_in) array, Z : (n_out, P, P n_in) array, with P = p_max + 1.
    """
    n_f, n_out, n_in = data.shape
    big_p = p_max + 1
    r, s, t = _lag_sums(omega, dt, weights ** 2, data, p_max)
    k = np.arange(big_p)
    lag = k[None, :] - k[:, None] + p_max  # index of lag (l - k) for row k, column l
    rmat = r[lag].transpose(2, 0, 1)  # (n_out, P, P)
    smat = -s[lag].real.transpose(2, 0, 1, 3).reshape(n_out, big_p, big_p * n_in)
    tmat = t[lag].real.transpose(0, 2, 1, 3).reshape(big_p * n_in, big_p * n_in)
    chol = np.linalg.cholesky(rmat + 1e-12 * np.trace(rmat, axis1=1, axis2=2)[:, None, None] / big_p
                              * np.eye(big_p))
    z = np.stack([sla.solve_triangular(chol[o], smat[o], lower=True) for o in range(n_out)])
    return tmat, z


def _companion_poles(alpha_low: np.ndarray, n_in: int) -> np.ndarray:
    """Eigenvalues z of the monic matrix polynomial z^p I + sum_{k<p} alpha_k z^k."""
    pn = alpha_low.shape[0]
    comp = np.zeros((pn, pn))
    comp[:-n_in, n_in:] = np.eye(pn - n_in)
    comp[-n_in:, :] = -alpha_low.T  # rows: -alpha_0^T ... -alpha_{p-1}^T (left vectors)
    return np.linalg.eigvals(comp)


def _left_null_vectors(alpha: np.ndarray, z: np.ndarray, n_in: int) -> np.ndarray:
    """Unit vectors r with r^T A(z) ~ 0 for each root z (n, n_in)."""
    p1 = alpha.shape[0] // n_in
    blocks = alpha.reshape(p1, n_in, n_in)
    powers = z[:, None] ** np.arange(p1)[None, :]
    a_z = np.einsum("nk,kij->nji", powers, blocks)  # A(z)^T
    _, _, vh = np.linalg.svd(a_z)
    vec = vh[:, -1, :].conj()
    return vec / np.linalg.norm(vec, axis=1, keepdims=True)


def _solve_order(mat: np.ndarray, p: int, n_in: int) -> np.ndarray:
    """Denominator coefficients (P n_in, n_in) of order p with alpha_p = I."""
    pn = p * n_in
    rhs = -mat[:pn, pn:pn + n_in]
    try:  # an order too high for the band's lines makes the matrix singular: least squares then
        with warnings.catch_warnings():
            warnings.simplefilter("error", sla.LinAlgWarning)
            low = sla.solve(mat[:pn, :pn], rhs, assume_a="pos", check_finite=False)
    except (np.linalg.LinAlgError, sla.LinAlgError, sla.LinAlgWarning):
        low = np.linalg.lstsq(mat[:pn, :pn], rhs, rcond=None)[0]
    return np.vstack([low, np.eye(n_in)])


def reference_basis(data, weights, max_refs: int | None = None, tol: float | None = None):
    """Real orthonormal basis of the leading right singular vectors of the weighted FRF matrix.

    Parameters
    ----------
    data : (n_f, n_out, n_in) complex array
    weights : (n_f, n_out) array
        Real equation weights per line and output (as for the pole fit).
    max_refs : int, optional
        Cap on the number of vectors kept (default ``MAX_REFERENCES``).
    tol : float, optional
        Keep vectors with a singular value >= ``tol`` times the largest
        (default ``COMPRESSION_TOL``).

    Returns
    -------
    (n_in, n_v) array or None
        None when ``n_in <= max_refs`` (no compression); otherwise the
        ``n_v = min(max_refs, #significant)`` real right singular vectors of
        ``[Re(W H); Im(W H)]`` stacked over lines and outputs, by decreasing
        singular value.
    """
    max_refs = MAX_REFERENCES if max_refs is None else int(max_refs)
    tol = COMPRESSION_TOL if tol is None else float(tol)
    n_in = data.shape[2]
    if n_in <= max_refs:
        return None
    x = weights[:, :, None] * data
    gram = np.einsum("foi,foj->ij", x.conj(), x, optimize=True).real  # = [Re x; Im x]^T [Re x; Im x]
    s2, vecs = np.linalg.eigh(gram)
    s2, vecs = s2[::-1], vecs[:, ::-1]
    sv = np.sqrt(np.maximum(s2, 0.0))
    n_v = int(np.clip(np.count_nonzero(sv >= tol * sv[0]), 1, max_refs))
    return vecs[:, :n_v]


def poles_by_order(freq, data, weights, orders, f_band, max_refs: int | None = None):
    """pLSCF poles for each requested order.

    Parameters
    ----------
    freq : (n_f,) array
        Frequencies in Hz of the lines used.
    data : (n_f, n_out, n_in) complex array
    weights : (n_f, n_out) array
        Real weights per line and output.
    orders : sequence of int
        Polynomial orders (>= 1), increasing.
    f_band : (f_lo, f_hi)
        Only poles with natural frequency in this band (Hz) are kept.
    max_refs : int, optional
        With more references than this (default ``MAX_REFERENCES``), the poles are fitted on the
        compressed references of :func:`reference_basis` (order p then has
        p n_v poles) and the pole vectors are expanded back to n_in.

    Returns
    -------
    list of OrderPoles
        Participation vectors always have the data's n_in components.
    """
    basis = reference_basis(data, weights, max_refs)
    if basis is not None:
        compressed = poles_by_order(freq, data @ basis, weights, orders, f_band, max_refs=data.shape[2])
        return [OrderPoles(o.order, o.poles, o.freq_hz, o.damping, o.participation @ basis.T) for o in compressed]
    n_f, n_out, n_in = data.shape
    orders = sorted(int(p) for p in orders)
    p_max = orders[-1]
    dt = 1.0 / (2.0 * freq[-1])
    omega = 2 * np.pi * freq
    tmat, z = reduced_blocks(omega, dt, weights, data, p_max)
    acc = np.zeros_like(tmat)
    wanted = set(orders)
    out = []
    for p in range(p_max + 1):
        zp = z[:, p, :]
        acc += zp.T @ zp
        if p not in wanted:
            continue
        m = (p + 1) * n_in
        mat = tmat[:m, :m] - acc[:m, :m]
        alpha = _solve_order(mat, p, n_in)
        roots = _companion_poles(alpha[:-n_in], n_in)
        out.append(_physical(p, roots, alpha, dt, n_in, f_band))
    return out


def _physical(p, roots, alpha, dt, n_in, f_band) -> OrderPoles:
    """Keep stable, positive-frequency poles in the band."""
    keep = (roots.imag > 0) & (np.abs(roots) < 1) & (np.abs(roots) > 0)
    roots = roots[keep]
    lam = np.log(roots) / dt
    f = np.abs(lam) / (2 * np.pi)
    zeta = -lam.real / np.abs(lam)
    inside = (f >= f_band[0]) & (f <= f_band[1])
    roots, lam, f, zeta = roots[inside], lam[inside], f[inside], zeta[inside]
    order = np.argsort(f)
    roots, lam, f, zeta = roots[order], lam[order], f[order], zeta[order]
    vec = _left_null_vectors(alpha, roots, n_in) if len(roots) else np.zeros((0, n_in), complex)
    return OrderPoles(p, lam, f, zeta, vec)
