"""A model at speed: complex (state-space) modes, whirl, and the state-space receptance.

A spinning shaft line has ``M q'' + (C + Omega G) q' + K(Omega) q = f`` with
a skew gyroscopic matrix G; a journal bearing adds a non-symmetric K
(``k_yz != k_zy``, circulatory forces). Neither has real modes: the
eigenproblem is quadratic, solved here in first-order form
``[0 I; -K -D] x = lambda [I 0; 0 M] x`` (``D = C + Omega G``), and the
FRFs are neither reciprocal nor a real modal sum.

Whirl (docs/shaft_model.md, "Whirl"): a lateral DOF pair ``(u_y, u_z)`` of a
mode ``phi e^{lambda t}`` traces an ellipse; its sense about +x is
``-Im(conj(u_y) u_z)`` (positive: counter-clockwise looking from +x along
-x, i.e. with a positive spin: forward whirl). The tilts give the sense of
the section axis tip ``(theta_z, -theta_y)``. Summed over the nodes with
their mass (and inertia) and divided by the lateral kinetic energy it is the
mode's *orbit* number in [-1, 1]: +1 a circular forward orbit, -1 a circular
backward one (Lalanne & Ferraris 1998, sec. 2.3; Friswell et al. 2010,
"Dynamics of Rotating Machines", sec. 3.5). Modes whose lateral share of the
kinetic energy is below :data:`LATERAL_SHARE_MIN` (axial, torsional, blade
order 0) have no whirl (None).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import ConfigError

#: a mode with a smaller lateral share of its kinetic energy has no whirl label (axial/torsional)
LATERAL_SHARE_MIN = 1e-3


@dataclass
class ComplexModes:
    """Complex modes of a model (upper half-plane eigenvalues, increasing frequency).

    Attributes
    ----------
    eigenvalues : (n_m,) complex
        ``lambda = sigma + j omega_d`` (1/s).
    freq_hz : (n_m,) float
        Damped natural frequency ``omega_d / 2 pi`` (Hz).
    damping_ratio : (n_m,) float
        ``-sigma / |lambda|``; negative for an unstable mode.
    shapes : (n_dof, n_m) complex
        Displacement part of the eigenvectors, largest entry 1.
    orbit : (n_m,) float
        Whirl orbit number in [-1, 1] (+ forward, - backward; module doc).
    lateral_share : (n_m,) float
        Lateral (bending) share of the kinetic energy of each mode.
    whirl : list of str or None
        ``"forward"``, ``"backward"`` or None (axial / torsional).
    speed_rpm : float
    n_real : int
        Real eigenvalues (rigid-body, overdamped or divergent), not listed.
    """

    eigenvalues: np.ndarray
    freq_hz: np.ndarray
    damping_ratio: np.ndarray
    shapes: np.ndarray
    orbit: np.ndarray
    lateral_share: np.ndarray
    whirl: list
    speed_rpm: float
    n_real: int = 0

    @property
    def stable(self) -> np.ndarray:
        """True per mode when its real part is not positive (to round-off)."""
        return self.eigenvalues.real <= 1e-9 * np.abs(self.eigenvalues)

    def __len__(self):
        return len(self.freq_hz)


def _damping_matrices(model, damped: bool):
    """(D, K_eff) of the first-order form: viscous C + model-wide damping + spin G; K + j H."""
    n = model.n_dof
    D = sp.csr_matrix((n, n))
    K = model.K.astype(complex)
    if damped:
        Cx, Hx = model._damping_C()
        for A in (model.C, Cx):
            if A is not None:
                D = D + A
        for A in (model.H, Hx):
            if A is not None:
                K = K + 1j * A
    if model.gyroscopic:
        D = D + model.spin * model.G
    return D, K


def _massless(model) -> bool:
    return bool(np.any(model.M.diagonal() <= 0))


def _first_order(model, damped: bool):
    """Dense A, B of ``A x = lambda B x`` with ``x = [q; q']`` (any M, massless DOFs included)."""
    n = model.n_dof
    D, K = _damping_matrices(model, damped)
    A = np.zeros((2 * n, 2 * n), complex)
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -K.toarray()
    A[n:, n:] = -D.toarray()
    B = np.eye(2 * n)
    B[n:, n:] = model.M.toarray()
    return A, B


def complex_modes(model, fmax: float | None = None, damped: bool = True) -> ComplexModes:
    """Complex modes of an :class:`~hybridfbsm.fe.FEModel` at its spin speed.

    Parameters
    ----------
    model : FEModel
        Its ``spin`` (rad/s) and ``G`` give the gyroscopic term; a
        non-symmetric K or C is kept as it is.
    fmax : float, optional
        Highest frequency listed (Hz).
    damped : bool
        Include the damping (viscous C, hysteretic H and the model-wide
        spec; modal ratios through the damping matrix of the real modes).
        ``False``: only M, ``spin G`` and K (a circulatory K stays).

    Returns
    -------
    ComplexModes
    """
    from scipy import linalg

    if model.n_dof > model.dense_limit:
        raise ConfigError(f"{model.name or 'model'}: {model.n_dof} DOFs; complex modes are solved dense "
                          f"(up to {model.dense_limit} DOFs)")
    n = model.n_dof
    if _massless(model):
        A, B = _first_order(model, damped)
        lam, V = linalg.eig(A, B)
        ok = np.isfinite(lam)
        lam, V = lam[ok], V[:, ok]
    else:
        A, Phi, w, _ = _modal_state(model, damped)
        lam, V = linalg.eig(A)
        V = Phi @ (V[:n] / w[:, None])
    scale = max(np.abs(lam).max(), 1.0)
    upper = lam.imag > 1e-9 * scale
    n_real = int(np.sum(np.abs(lam.imag) <= 1e-9 * scale))
    lam, V = lam[upper], V[: model.n_dof, upper]
    order = np.argsort(lam.imag, kind="stable")
    lam, V = lam[order], V[:, order]
    if fmax is not None:
        keep = lam.imag / (2 * np.pi) <= fmax
        lam, V = lam[keep], V[:, keep]
    big = np.argmax(np.abs(V), axis=0)
    V = V / V[big, np.arange(V.shape[1])][None, :]
    orbit, share = whirl_orbit(model, V)
    whirl = [None if s < LATERAL_SHARE_MIN or o == 0 else ("forward" if o > 0 else "backward")
             for o, s in zip(orbit, share, strict=True)]
    return ComplexModes(lam, lam.imag / (2 * np.pi), -lam.real / np.abs(lam), V, orbit, share, whirl,
                        model.speed_rpm, n_real)


def whirl_orbit(model, shapes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orbit number (+1 circular forward .. -1 circular backward) and lateral kinetic share of each shape.

    Sums over the real nodes that have both lateral translations (and both
    tilts) of the model's ``axial_axis``; weights are the diagonal of M.
    """
    ax = model.axial_axis
    ay, az = (ax + 1) % 3, (ax + 2) % 3
    m = model.M.diagonal()
    pos = {(d.node, d.axis): i for i, d in enumerate(model.dofs) if d.node not in model.virtual_nodes}
    shapes = np.atleast_2d(np.asarray(shapes).T).T
    total = np.einsum("i,im->m", m, np.abs(shapes) ** 2)
    sense = np.zeros(shapes.shape[1])
    lateral = np.zeros(shapes.shape[1])
    for node in sorted({n for n, _ in pos}):
        for a, b, flip in ((ay, az, False), (ay + 3, az + 3, True)):
            if (node, a) not in pos or (node, b) not in pos:
                continue
            ia, ib = pos[(node, a)], pos[(node, b)]
            u, v = shapes[ia], shapes[ib]
            w = 0.5 * (m[ia] + m[ib])
            # the tilts' axis tip moves as (theta_b, -theta_a): its sense is Im(conj(theta_b) theta_a)
            sense += w * (np.imag(np.conj(v) * u) if flip else -np.imag(np.conj(u) * v))
            lateral += 0.5 * w * (np.abs(u) ** 2 + np.abs(v) ** 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        orbit = np.where(lateral > 0, sense / np.where(lateral > 0, lateral, 1.0), 0.0)
        share = np.where(total > 0, 2 * lateral / np.where(total > 0, total, 1.0), 0.0)
    return np.clip(orbit, -1.0, 1.0), np.clip(share, 0.0, 1.0)


def _modal_state(model, damped: bool, lift: float = 0.0):
    """State matrix in the real modes of the symmetric problem, balanced per mode.

    ``q = Phi eta`` (all real modes of ``(M, (K + K^T)/2)``, mass-normalised)
    and ``z = [w_r eta_r; eta_r']``: the undamped, non-spinning part is then
    exactly skew with entries ``w_r``, which keeps the eigenvalues as
    accurate as those of the real modes. Rigid-body modes get ``w_r^2 =
    lift`` (a ground stiffness ``lift M Phi_r Phi_r^T M``; 1 rad/s scaling
    when ``lift = 0``). Returns ``(A, Phi, w, rigid)``; ``q = Phi (z_1 / w)``.
    """
    e = model.eigen(sparse=False)
    Phi = e.shapes
    rigid = e.freq_hz == 0
    D, K = _damping_matrices(model, damped)
    Kt = Phi.T @ (K @ Phi)
    if not np.any(Kt.imag):
        Kt = Kt.real
    Kt[rigid, rigid] += lift
    Dt = Phi.T @ (D @ Phi)
    w = np.where(rigid, np.sqrt(lift) if lift > 0 else 1.0, 2 * np.pi * e.freq_hz)
    n = len(w)
    A = np.zeros((2 * n, 2 * n), Kt.dtype)
    A[:n, n:] = np.diag(w)
    A[n:, :n] = -Kt / w[None, :]
    A[n:, n:] = -Dt
    return A, Phi, w, rigid


def state_space_receptance(model, freq, io, ii) -> np.ndarray:
    """Receptance at rows ``io``, columns ``ii`` from all complex modes (one eigen solve).

    The first-order form in the coordinates of :func:`_modal_state`:
    ``Y(w) = C_o V diag(1 / (j w - lambda)) V^-1 B_i``; exact (no
    truncation) and equal to the direct solve to round-off. Rigid-body
    modes (double zero eigenvalues with one eigenvector, a defective state
    matrix) are first lifted by a ground stiffness ``alpha M Phi_r Phi_r^T
    M`` below the lowest line and taken out again exactly by the Woodbury
    identity. A model with massless DOFs falls back to the direct solve.

    Returns
    -------
    (n_f, n_rows, n_cols) complex, m/N.
    """
    if _massless(model):
        return model._frf_direct(freq, io, ii)
    w = 2 * np.pi * np.asarray(freq, float)
    e = model.eigen(sparse=False)
    k = int(np.sum(e.freq_hz == 0))
    alpha = (0.5 * w.min()) ** 2 if k else 0.0
    A, Phi, wr, rigid = _modal_state(model, True, alpha)
    n = len(wr)
    # rows: the outputs, then eta_r (V^T q with V = M Phi_r); columns: the inputs, then U = alpha M Phi_r
    rows = np.vstack([Phi[io] / wr[None, :], np.eye(n)[rigid] / wr[None, :]])
    cols = np.hstack([Phi[ii].T, alpha * np.eye(n)[:, rigid]])
    Out = np.hstack([rows, np.zeros((rows.shape[0], n))])
    F = np.vstack([np.zeros((n, cols.shape[1])), cols])
    Y = _state_solve(A, Out, F, w)
    if not k:
        return Y
    no, ni = len(io), len(ii)
    corr = np.linalg.solve(np.eye(k)[None] - Y[:, no:, ni:], Y[:, no:, :ni])
    return Y[:, :no, :ni] + Y[:, :no, ni:] @ corr


def _state_solve(A, Out, F, w) -> np.ndarray:
    """``Out (j w I - A)^-1 F`` per line by the eigen decomposition of A, (n_f, n_out, n_in)."""
    from scipy import linalg

    lam, V = linalg.eig(A)
    P = linalg.solve(V, F)
    Vo = Out @ V
    out = np.empty((len(w), Out.shape[0], F.shape[1]), complex)
    step = max(1, int(2 ** 24 // max(1, Out.shape[0] * len(lam))))
    for a in range(0, len(w), step):
        g = 1.0 / (1j * w[a:a + step, None] - lam[None, :])
        out[a:a + step] = np.einsum("or,fr,ri->foi", Vo, g, P, optimize=True)
    return out
