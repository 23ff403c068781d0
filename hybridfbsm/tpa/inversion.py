"""Matrix-inversion TPA: operational forces ``F = H^+ a`` per line, all lines in one batched SVD.

For each line l (a speed and an order, or a frequency) the measured
operational responses ``a_l`` (n_c channels) and the measured FRFs ``H_l``
(n_c channels x n_r force rows) give the least-squares forces

    F_l = V_l diag(phi_l / s_l) U_l^H a_l,     H_l = U_l diag(s_l) V_l^H,

with filter factors ``phi``: 1 (plain pseudo-inverse), 0 or 1 (truncated
SVD: singular values below ``lambda`` dropped) or ``s^2 / (s^2 + lambda^2)``
(Tikhonov). ``lambda`` per line is fixed (given relative to the line's
largest singular value) or chosen by

- **GCV** (generalised cross-validation): minimise
  ``||a - H F||^2 / (n_c - sum(phi))^2`` over a log grid of lambda;
- **L-curve**: the grid point of largest curvature of
  ``(log ||a - H F||, log ||F||)``.

Both are evaluated for every line and grid value at once from ``U^H a``
(no second decomposition). The decomposition itself is batched (blocks of
:data:`BLOCK` lines): the Gram matrices' eigenvalues for well-conditioned
lines, a true SVD for the others (:func:`_decompose`); ``U`` is not formed on
the Gram lines (``U^H = diag(1/s) V^H H^H``). Variances are first order: ``Var F_r = sum_c |P_rc|^2
Var a_c`` from the operational data and ``sum_c |P_rc|^2 sum_j |F_j|^2
Var H_cj`` from the FRFs, ``P = V diag(phi/s) U^H`` (the regularised
inverse), every entry independent.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from hybridfbsm.errors import ConfigError, PoorlyPosedWarning

METHODS = ("none", "tsvd", "tikhonov")
RULES = ("gcv", "lcurve")
#: default thresholds of the warning: over-determination ratio n_channels / n_rows and condition number
MIN_RATIO = 2.0
MAX_CONDITION = 1e3


@dataclass(frozen=True, eq=False)
class Inversion:
    """Forces of every line with their diagnostics.

    Attributes
    ----------
    forces : (n_l, n_r) complex
        Operational forces, N (the FRFs' force unit).
    var_from_frf, var_from_data : (n_l, n_r) float
        First-order variance of ``forces`` from the FRFs' and from the operational data's variance, N^2
        (zeros when not given).
    singular : (n_l, k) float
        Singular values of each line's FRF matrix, largest first.
    condition : (n_l,) float
        ``s_max / s_min`` per line (inf when rank deficient).
    ratio : float
        Over-determination ratio ``n_channels / n_rows``.
    parameter : (n_l,) float
        Regularisation parameter used per line, relative to ``s_max`` (0 = none).
    effective_rank : (n_l,) float
        ``sum(phi)``: the number of force directions kept.
    residual : (n_l,) float
        ``||a - H F|| / ||a||`` per line.
    filters : (n_l, k) float
        Filter factors ``phi``.
    method, rule : str
    warnings : list of str
        Messages of the :class:`PoorlyPosedWarning` raised.
    """

    forces: np.ndarray
    var_from_frf: np.ndarray
    var_from_data: np.ndarray
    singular: np.ndarray
    condition: np.ndarray
    ratio: float
    parameter: np.ndarray
    effective_rank: np.ndarray
    residual: np.ndarray
    filters: np.ndarray
    method: str
    rule: str
    warnings: list = field(default_factory=list)
    pinv: np.ndarray | None = None

    @property
    def variance(self) -> np.ndarray:
        """Total first-order variance of the forces, N^2."""
        return self.var_from_frf + self.var_from_data

    @property
    def std(self) -> np.ndarray:
        """Standard deviation of the forces, N."""
        return np.sqrt(self.variance)


#: lines whose condition number (from the Gram matrix) exceeds this get a true SVD: the Gram route squares it
GRAM_MAX_CONDITION = 1e4


def _decompose(H: np.ndarray, Hc: np.ndarray | None = None):
    """Singular values and right singular vectors of every line's matrix (n_l, n_c, n_r), largest first.

    For a tall matrix (n_c >= n_r) through the Gram matrix: one stacked product ``H^H H`` and one batched
    ``eigh`` of n_r x n_r matrices (LAPACK's SVD of the tall matrices costs 2-3x more), ``s = sqrt(w)``.
    The left vectors ``U = H V / s`` are not formed: every use of ``U^H`` goes through
    ``diag(1/s) V^H H^H``. Squaring costs accuracy as ``eps cond^2``; lines above
    :data:`GRAM_MAX_CONDITION` are recomputed by ``numpy.linalg.svd`` (batched over those lines only), whose
    ``U`` is returned for them. ``Hc`` is ``H.conj()`` if the caller has it (saves a copy of the size of H).

    Returns
    -------
    s : (n_l, k) float
    V : (n_l, n_r, k) complex
    svd_lines : (n_b,) int
        Lines decomposed by a true SVD (all lines for a wide matrix).
    U_svd : (n_b, n_c, k) complex or None
        Their left singular vectors (None when n_b = 0).
    """
    n_l, n_c, n_r = H.shape
    if n_c < n_r:
        U, s, Vh = np.linalg.svd(H, full_matrices=False)
        return s, Vh.conj().transpose(0, 2, 1), np.arange(n_l), U
    Hc = H.conj() if Hc is None else Hc
    w, V = np.linalg.eigh(Hc.transpose(0, 2, 1) @ H)
    # largest first; contiguous, as matmul on reversed (negative-stride) views leaves BLAS (3x slower here)
    w, V = np.maximum(w[:, ::-1], 0.0), np.ascontiguousarray(V[:, :, ::-1])
    s = np.sqrt(w)
    cond = np.divide(s[:, 0], s[:, -1], out=np.full(n_l, np.inf), where=s[:, -1] > 0)
    bad = np.flatnonzero(~(cond <= GRAM_MAX_CONDITION))
    U_bad = None
    if bad.size:
        U_bad, s[bad], Vh = np.linalg.svd(H[bad], full_matrices=False)
        V[bad] = Vh.conj().transpose(0, 2, 1)
    return s, V, bad, U_bad


def _svd(H: np.ndarray):
    """Thin SVD ``U, s, V^H`` of every line's matrix from :func:`_decompose` (``U = H V / s`` on Gram lines)."""
    s, V, bad, U_bad = _decompose(H)
    with np.errstate(divide="ignore", invalid="ignore"):
        U = (H @ V) * np.where(s > 0, 1.0 / s, 0.0)[:, None, :]
    if bad.size:
        U[bad] = U_bad
    return U, s, V.conj().transpose(0, 2, 1)


def _mv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Stacked matrix-vector products: (n_l, m, n) @ (n_l, n) -> (n_l, m)."""
    return (A @ x[..., None])[..., 0]


#: positions of the trial values between the ends of the grid (log scale)
_T = np.linspace(0.0, 1.0, 60)


def _grid(s: np.ndarray) -> np.ndarray:
    """Trial lambda per line (n_l, 60): log-spaced from 1e-4 s_min (or 1e-8 s_max) to s_max."""
    smax = s[:, 0]
    lo, hi = np.log(1e-4 * np.maximum(s[:, -1], 1e-8 * smax))[:, None], np.log(smax)[:, None]
    return np.exp(lo * (1 - _T) + hi * _T)


def _filters(s: np.ndarray, lam: np.ndarray, method: str) -> np.ndarray:
    """Filter factors (..., k) for singular values s (n_l, k) and lambda (n_l, ...) broadcast over a trailing grid."""
    s_ = s[:, None, :] if lam.ndim == 2 else s
    lam_ = lam[..., None]
    if method == "tikhonov":
        return s_ ** 2 / (s_ ** 2 + lam_ ** 2)
    return (s_ >= lam_).astype(float)


def _choose(s, beta, perp2, n_c, method, rule) -> np.ndarray:
    """Lambda per line by GCV or the L-curve, on a log grid (all lines and grid values at once)."""
    lam = _grid(s)
    b2 = np.abs(beta) ** 2
    if method == "tsvd" and rule == "gcv":
        # s is sorted: a trial lambda keeps the first n_kept values, so the residual is a cumulative sum
        kept = (s[:, None, :] >= lam[:, :, None]).sum(-1)           # (n_l, n_g)
        tail = np.zeros((len(s), s.shape[1] + 1))
        tail[:, :-1] = np.cumsum(b2[:, ::-1], -1)[:, ::-1]            # sum over i >= k
        res2 = tail[np.arange(len(s))[:, None], kept] + perp2[:, None]
        dof = n_c - kept
    else:
        phi = _filters(s, lam, method)                               # (n_l, n_g, k)
        res2 = ((1 - phi) ** 2 * b2[:, None, :]).sum(-1) + perp2[:, None]
        dof = n_c - phi.sum(-1)
    if rule == "gcv":
        with np.errstate(divide="ignore", invalid="ignore"):
            g = np.where(dof > 0.5, res2 / np.maximum(dof, 1e-12) ** 2, np.inf)
        return lam[np.arange(len(s)), np.argmin(g, axis=1)]
    sol2 = (phi ** 2 * b2[:, None, :] / np.maximum(s[:, None, :], 1e-300) ** 2).sum(-1)
    x, y = 0.5 * np.log(np.maximum(res2, 1e-300)), 0.5 * np.log(np.maximum(sol2, 1e-300))
    # curvature is a property of the curve: the grid index (uniform in log lambda) serves as its parameter
    dx, dy = np.gradient(x, axis=1), np.gradient(y, axis=1)
    ddx, ddy = np.gradient(dx, axis=1), np.gradient(dy, axis=1)
    kappa = (dx * ddy - ddx * dy) / np.maximum((dx ** 2 + dy ** 2) ** 1.5, 1e-300)
    kappa[:, [0, -1]] = -np.inf                                      # the ends have one-sided derivatives
    # where the curve stands still (lambda far below s_min or above s_max) its derivatives are rounding noise and
    # their curvature ~ 1/noise: only points moving at least 1e-3 of the line's fastest count
    speed = np.hypot(dx, dy)
    kappa[speed < 1e-3 * speed.max(axis=1, keepdims=True)] = -np.inf
    return lam[np.arange(len(s)), np.argmax(kappa, axis=1)]


def invert(H: np.ndarray, a: np.ndarray, *, method: str = "none", parameter="gcv", H_var: np.ndarray | None = None,
           a_var: np.ndarray | None = None, line_names=None, row_names=None, min_ratio: float = MIN_RATIO,
           max_condition: float = MAX_CONDITION, keep_pinv: bool = False) -> Inversion:
    """Forces ``F = H^+ a`` of every line, regularised, with diagnostics and first-order variance.

    Parameters
    ----------
    H : (n_l, n_c, n_r) complex array
        FRFs from each force row to each channel, per line (e.g. (m/s^2)/N).
    a : (n_l, n_c) complex array
        Operational responses at the channels (same unit as H times N).
    method : {"none", "tsvd", "tikhonov"}
        Plain least squares, truncated SVD or Tikhonov regularisation.
    parameter : {"gcv", "lcurve"} or float
        Rule choosing lambda per line, or a fixed lambda relative to the line's largest singular value
        (tsvd keeps ``s >= parameter * s_max``; tikhonov uses ``lambda = parameter * s_max``).
    H_var : (n_l, n_c, n_r) float array, optional
        Variance of each FRF entry, ``E|dH|^2``.
    a_var : (n_l, n_c) float array, optional
        Variance of each operational response.
    line_names, row_names : sequences of str, optional
        Names used in the warnings ("420 rpm order 5 (35 Hz)", "hull/91:+X").
    min_ratio, max_condition : float
        A line whose over-determination ratio is below ``min_ratio`` or whose condition number is above
        ``max_condition`` is named in a :class:`PoorlyPosedWarning`.
    keep_pinv : bool
        Keep the regularised inverse ``P`` (n_l, n_r, n_c) in the result.

    Returns
    -------
    Inversion
    """
    H = np.asarray(H, complex)
    a = np.asarray(a, complex)
    if H.ndim != 3 or a.shape != H.shape[:2]:
        raise ConfigError(f"tpa: H must be (lines, channels, rows) and a (lines, channels); got {H.shape} and "
                          f"{a.shape}")
    if method not in METHODS:
        raise ConfigError(f"tpa: regularisation {method!r} is not one of {METHODS}")
    n_l, n_c, n_r = H.shape
    if isinstance(parameter, str):
        if parameter not in RULES:
            raise ConfigError(f"tpa: parameter {parameter!r} is neither a rule {RULES} nor a number")
    elif not (np.isfinite(parameter) and parameter >= 0):
        raise ConfigError(f"tpa: a fixed parameter must be a number >= 0 (relative to s_max), got {parameter!r}")
    a_var = None if a_var is None else np.asarray(a_var, float)
    H_var = None if H_var is None else np.asarray(H_var, float)
    rule = "none" if method == "none" else parameter if isinstance(parameter, str) else "fixed"
    # blocks of lines: the temporaries (the size of H and P) stay in the cache, 10-20 % faster than one block of 400
    parts = [_solve(H[k:k + BLOCK], a[k:k + BLOCK], method, parameter,
                    None if H_var is None else H_var[k:k + BLOCK], None if a_var is None else a_var[k:k + BLOCK],
                    keep_pinv) for k in range(0, max(n_l, 1), BLOCK)]
    if len(parts) > 1:
        parts = [[None if x[0] is None else np.concatenate(x) for x in zip(*parts, strict=True)]]
    F, v_h, v_a, s, lam, phi, residual, weak, P = parts[0]
    smax = s[:, 0]
    with np.errstate(divide="ignore"):
        cond = np.where(s[:, -1] > 0, smax / s[:, -1], np.inf)
    msgs = _warn(weak, cond, n_c / n_r, n_r, line_names, row_names, min_ratio, max_condition, method)
    return Inversion(F, v_h, v_a, s, cond, n_c / n_r, lam / np.where(smax > 0, smax, 1.0), phi.sum(-1), residual,
                     phi, method, rule, msgs, P)


#: lines per block of :func:`invert`
BLOCK = 64


def _solve(H, a, method, parameter, H_var, a_var, keep_pinv):
    """The numbers of :func:`invert` for one block of lines (arguments checked there)."""
    n_l, n_c, n_r = H.shape
    Hc = H.conj()
    s, V, svd_lines, U_svd = _decompose(H, Hc)                       # batched over every line of the block
    inv_s = np.divide(1.0, s, out=np.zeros_like(s), where=s > 0)
    # U^H a = diag(1/s) V^H H^H a on the Gram lines: stacked matrix-vector products, no U
    beta = ((a[:, None, :] @ Hc) @ V.conj())[:, 0, :] * inv_s
    if svd_lines.size:
        beta[svd_lines] = (a[svd_lines].conj()[:, None, :] @ U_svd)[:, 0, :].conj()
    perp2 = np.maximum((np.abs(a) ** 2).sum(-1) - (np.abs(beta) ** 2).sum(-1), 0.0)   # part outside range(H)
    smax = s[:, 0]
    if method == "none":
        lam = np.zeros(n_l)
        phi = (s > max(n_c, n_r) * np.finfo(float).eps * smax[:, None]).astype(float)
    elif isinstance(parameter, str):
        lam = _choose(s, beta, perp2, n_c, method, parameter)
        phi = _filters(s, lam, method)
    else:
        lam = float(parameter) * smax
        phi = _filters(s, lam, method)
    g = phi * inv_s                                                  # (n_l, k)
    F = _mv(V, g * beta)
    norm_a2 = (np.abs(a) ** 2).sum(-1)
    res2 = (np.abs(a - _mv(H, F)) ** 2).sum(-1)                       # direct: U^H a would cancel to 1e-8
    residual = np.sqrt(res2 / np.where(norm_a2 > 0, norm_a2, 1.0))
    P = None
    v_a = v_h = np.zeros(F.shape)
    if a_var is not None or H_var is not None or keep_pinv:          # regularised inverse (n_l, n_r, n_c)
        # P = V diag(phi/s) U^H = (V diag(phi/s^2) V^H) H^H: one small product and one of the size of H
        M = (V * (g * inv_s)[:, None, :]) @ V.conj().transpose(0, 2, 1)
        P = M @ Hc.transpose(0, 2, 1)
        if svd_lines.size:
            P[svd_lines] = (V[svd_lines] * g[svd_lines, None, :]) @ U_svd.conj().transpose(0, 2, 1)
        P2 = np.abs(P)
        P2 *= P2                                                     # |P|^2: one temporary of the size of P
        if a_var is not None:
            v_a = _mv(P2, a_var)
        if H_var is not None:
            v_h = _mv(P2, _mv(H_var, np.abs(F) ** 2))
    return F, v_h, v_a, s, lam, phi, residual, V[:, :, -1], P if keep_pinv else None


def _warn(weak, cond, ratio, n_r, line_names, row_names, min_ratio, max_condition, method) -> list[str]:
    """One PoorlyPosedWarning for a low ratio, one per run of ill-conditioned lines (naming rows and lines).

    ``weak`` (n_l, n_r): each line's weakest force direction (the right singular vector of ``s_min``).
    """
    rows = list(row_names) if row_names is not None else [f"row {j + 1}" for j in range(n_r)]
    lines = list(line_names) if line_names is not None else [f"line {k + 1}" for k in range(len(cond))]
    msgs = []
    if ratio < min_ratio:
        msgs.append(f"tpa: {ratio:.2g} channels per force row ({len(rows)} rows: {', '.join(rows)}) on every line, "
                    f"below {min_ratio:g}: the forces fit the channels' noise; add channels or remove rows")
    bad = np.flatnonzero(~(cond <= max_condition))
    if bad.size:
        worst = int(bad[np.argmax(np.where(np.isfinite(cond[bad]), cond[bad], np.finfo(float).max))])
        weak = np.abs(weak[worst])                                   # rows in the weakest force direction
        names = [rows[j] for j in np.argsort(-weak) if weak[j] > 0.3] or [rows[int(np.argmax(weak))]]
        shown = "; ".join(lines[k] for k in bad[:6]) + (f" and {bad.size - 6} more" if bad.size > 6 else "")
        fix = "" if method != "none" else "; use regularisation (tsvd or tikhonov)"
        msgs.append(f"tpa: condition number above {max_condition:g} on {bad.size} of {len(cond)} lines ({shown}); "
                    f"worst {cond[worst]:.3g} at {lines[worst]}, where rows {', '.join(names)} are barely "
                    f"distinguished by the channels{fix}")
    for m in msgs:
        warnings.warn(m, PoorlyPosedWarning, stacklevel=3)
    return msgs


def invert_loop(H: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Plain least-squares forces line by line (``numpy.linalg.lstsq`` per line): the baseline of the benchmark."""
    return np.array([np.linalg.lstsq(H[k], a[k], rcond=None)[0] for k in range(len(H))])
