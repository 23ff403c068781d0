"""3-D Timoshenko beam element.

Local DOF order per node: ``[u, v, w, theta_x, theta_y, theta_z]`` with the
local x along the element. Bending in the x-y plane uses ``theta_z = dv/dx``
(Euler-Bernoulli limit), bending in the x-z plane ``theta_y = -dw/dx``; the
blade element (:mod:`hybridfbsm.fe.blade`) uses the same convention.

The bending parts are the "interdependent interpolation" element (Friedman &
Kosmatka 1993): the cubic/quadratic shape functions solve the static
Timoshenko equations exactly, so the stiffness is exact for a uniform
element, rigid-body motion is represented exactly and the element tends to
the Hermite Euler-Bernoulli element as the shear parameter goes to zero. The
consistent mass has the translational (rho A) and rotary (rho I) parts, both
integrated from the same shape functions. Axial and torsion are linear.

Everything is a small function that returns plain arrays:
:func:`circular_section` (solid or hollow, with the Cowper shear
coefficient), :func:`timoshenko_local` (12x12 M and K in the local frame),
:func:`rotation_matrix` / :func:`transformation` (local -> global),
:func:`beam_global` and :func:`beam_gyroscopic` (the gyroscopic matrix of a
beam spinning about its own axis, docs/shaft_model.md "The shaft line at speed").
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

#: local DOF indices of each deformation family (used for energy splits)
AXIAL = (0, 6)
TORSION = (3, 9)
BENDING_XY = (1, 5, 7, 11)   # v, theta_z
BENDING_XZ = (2, 4, 8, 10)   # w, theta_y


@dataclass(frozen=True)
class Section:
    """Uniform beam cross-section and material.

    Parameters
    ----------
    A : float
        Area (m^2).
    Iy, Iz : float
        Second moments about the local y and z axes (m^4); ``Iz`` governs
        bending in the x-y plane, ``Iy`` in the x-z plane.
    J : float
        Torsion constant (m^4); the polar moment for a circular section.
    E, G : float
        Young's and shear moduli (Pa).
    rho : float
        Density (kg/m^3).
    ky, kz : float
        Shear correction factors for shear along local y and z (0 < k <= 1).
    Ip : float, optional
        Polar second moment for the torsional inertia (default Iy + Iz).
    """

    A: float
    Iy: float
    Iz: float
    J: float
    E: float
    G: float
    rho: float
    ky: float = 5.0 / 6.0
    kz: float = 5.0 / 6.0
    Ip: float | None = None

    def __post_init__(self):
        for name in ("A", "Iy", "Iz", "J", "E", "G", "rho", "ky", "kz"):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise ConfigError(f"beam section: {name} must be a positive number, got {v!r}")
        if self.Ip is None:
            object.__setattr__(self, "Ip", self.Iy + self.Iz)

    @property
    def mass_per_length(self) -> float:
        return self.rho * self.A


def cowper_circular(nu: float, ratio: float = 0.0) -> float:
    """Cowper (1966) shear coefficient of a circular tube.

    Parameters
    ----------
    nu : float
        Poisson's ratio.
    ratio : float
        Inner over outer diameter (0 for a solid section).

    Returns
    -------
    float
        ``6(1+nu)(1+m^2)^2 / ((7+6nu)(1+m^2)^2 + (20+12nu) m^2)``;
        ``6(1+nu)/(7+6nu)`` for the solid section (0.886 at nu = 0.3).
    """
    m2 = float(ratio) ** 2
    return 6 * (1 + nu) * (1 + m2) ** 2 / ((7 + 6 * nu) * (1 + m2) ** 2 + (20 + 12 * nu) * m2)


def circular_section(d_out: float, E: float, rho: float, nu: float = 0.3, d_in: float = 0.0,
                     shear_coefficient: float | str = "cowper") -> Section:
    """Solid or hollow circular section.

    Parameters
    ----------
    d_out, d_in : float
        Outer and inner diameters (m); ``d_in = 0`` for a solid shaft.
    E, rho, nu : float
        Young's modulus (Pa), density (kg/m^3), Poisson's ratio.
    shear_coefficient : float or "cowper"
        Shear correction factor, or ``"cowper"`` for :func:`cowper_circular`.
    """
    if not (d_out > 0) or not (0 <= d_in < d_out):
        raise ConfigError(f"circular section: need 0 <= d_in < d_out, got d_out={d_out!r}, d_in={d_in!r}")
    A = np.pi / 4 * (d_out ** 2 - d_in ** 2)
    I_sec = np.pi / 64 * (d_out ** 4 - d_in ** 4)
    k = cowper_circular(nu, d_in / d_out) if shear_coefficient == "cowper" else float(shear_coefficient)
    return Section(A=A, Iy=I_sec, Iz=I_sec, J=2 * I_sec, E=E, G=E / (2 * (1 + nu)), rho=rho, ky=k, kz=k)


# ----------------------------------------------------------------------------- shape functions
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(5)   # exact for degree <= 9
_GX = 0.5 * (_GAUSS_X + 1.0)
_GW = 0.5 * _GAUSS_W


def _plane_shapes(xi: np.ndarray, L: float, phi: float):
    """Interdependent shape functions for one bending plane.

    DOFs ``[v1, t1, v2, t2]`` with ``t`` the section rotation that equals
    ``dv/dx`` in the Euler-Bernoulli limit. Returns ``Nv, Nt`` (n_pts, 4)
    and their x-derivatives ``dNv, dNt``.
    """
    x = xi
    c = 1.0 / (1.0 + phi)
    Nv = c * np.stack([2 * x**3 - 3 * x**2 - phi * x + 1 + phi,
                       L * (x**3 - (2 + phi / 2) * x**2 + (1 + phi / 2) * x),
                       -2 * x**3 + 3 * x**2 + phi * x,
                       L * (x**3 - (1 - phi / 2) * x**2 - (phi / 2) * x)], axis=-1)
    dNv = c / L * np.stack([6 * x**2 - 6 * x - phi,
                            L * (3 * x**2 - (4 + phi) * x + (1 + phi / 2)),
                            -6 * x**2 + 6 * x + phi,
                            L * (3 * x**2 - (2 - phi) * x - phi / 2)], axis=-1)
    Nt = c * np.stack([6 / L * (x**2 - x),
                       3 * x**2 - (4 + phi) * x + 1 + phi,
                       -6 / L * (x**2 - x),
                       3 * x**2 - (2 - phi) * x], axis=-1)
    dNt = c / L * np.stack([6 / L * (2 * x - 1),
                            6 * x - (4 + phi),
                            -6 / L * (2 * x - 1),
                            6 * x - (2 - phi)], axis=-1)
    return Nv, dNv, Nt, dNt


def bending_plane(L: float, EI: float, kGA: float | None, rhoA: float, rhoI: float):
    """Mass and stiffness (4x4) of one bending plane, DOFs ``[v1, t1, v2, t2]``.

    Parameters
    ----------
    L : float
        Element length (m).
    EI : float
        Bending stiffness (N m^2).
    kGA : float or None
        Shear stiffness (N); None for the Euler-Bernoulli (shear-rigid) limit.
    rhoA, rhoI : float
        Mass per length (kg/m) and rotary inertia per length (kg m); pass
        ``rhoI = 0`` to drop rotary inertia.

    Returns
    -------
    M, K : (4, 4) arrays
    """
    phi = 0.0 if kGA is None else 12.0 * EI / (kGA * L * L)
    Nv, dNv, Nt, dNt = _plane_shapes(_GX, L, phi)
    w = _GW * L
    M = rhoA * np.einsum("g,gi,gj->ij", w, Nv, Nv) + rhoI * np.einsum("g,gi,gj->ij", w, Nt, Nt)
    c = EI / ((1 + phi) * L**3)
    K = c * np.array([[12, 6 * L, -12, 6 * L],
                      [6 * L, (4 + phi) * L**2, -6 * L, (2 - phi) * L**2],
                      [-12, -6 * L, 12, -6 * L],
                      [6 * L, (2 - phi) * L**2, -6 * L, (4 + phi) * L**2]], float)
    return M, K


def bending_plane_stiffness_by_quadrature(L: float, EI: float, kGA: float):
    """The same stiffness as :func:`bending_plane`, integrated from the energy.

    ``U = 1/2 int EI t'^2 + kGA (v' - t)^2 dx``; used by the tests to check
    the closed form against the shape functions.
    """
    phi = 12.0 * EI / (kGA * L * L)
    Nv, dNv, Nt, dNt = _plane_shapes(_GX, L, phi)
    w = _GW * L
    g = dNv - Nt
    return EI * np.einsum("g,gi,gj->ij", w, dNt, dNt) + kGA * np.einsum("g,gi,gj->ij", w, g, g)


def timoshenko_local(L: float, s: Section, shear: bool = True, rotary_inertia: bool = True):
    """Local 12x12 mass and stiffness of a uniform 3-D Timoshenko beam.

    Parameters
    ----------
    L : float
        Length (m).
    s : Section
    shear : bool
        False gives the Euler-Bernoulli stiffness (shear-rigid).
    rotary_inertia : bool
        False drops the rotary inertia of the bending planes (the torsional
        inertia rho Ip is always kept).

    Returns
    -------
    M, K : (12, 12) arrays, DOF order per node ``[u, v, w, tx, ty, tz]``.
    """
    if not (L > 0):
        raise ConfigError(f"beam element length must be > 0, got {L!r}")
    M = np.zeros((12, 12))
    K = np.zeros((12, 12))
    # axial and torsion: linear
    bar_k = np.array([[1.0, -1.0], [-1.0, 1.0]]) / L
    bar_m = np.array([[2.0, 1.0], [1.0, 2.0]]) * L / 6.0
    ia, it = np.array(AXIAL), np.array(TORSION)
    K[np.ix_(ia, ia)] = s.E * s.A * bar_k
    M[np.ix_(ia, ia)] = s.rho * s.A * bar_m
    K[np.ix_(it, it)] = s.G * s.J * bar_k
    M[np.ix_(it, it)] = s.rho * s.Ip * bar_m
    # x-y plane: v, theta_z = dv/dx  -> same sign as the plane DOFs
    Mp, Kp = bending_plane(L, s.E * s.Iz, s.kz * s.G * s.A if shear else None, s.rho * s.A,
                           s.rho * s.Iz if rotary_inertia else 0.0)
    i = np.array(BENDING_XY)
    M[np.ix_(i, i)] = Mp
    K[np.ix_(i, i)] = Kp
    # x-z plane: w, theta_y = -dw/dx  -> plane rotation t = -theta_y
    Mp, Kp = bending_plane(L, s.E * s.Iy, s.ky * s.G * s.A if shear else None, s.rho * s.A,
                           s.rho * s.Iy if rotary_inertia else 0.0)
    i = np.array(BENDING_XZ)
    sgn = np.array([1.0, -1.0, 1.0, -1.0])
    S = np.outer(sgn, sgn)
    M[np.ix_(i, i)] = Mp * S
    K[np.ix_(i, i)] = Kp * S
    return M, K


def rotation_matrix(x1, x2, ref=None) -> np.ndarray:
    """3x3 matrix whose rows are the local x, y, z axes in global components.

    Parameters
    ----------
    x1, x2 : (3,) arrays
        End points of the element.
    ref : (3,) array, optional
        A vector in the local x-y plane (default: global Y, or global Z when
        the element is parallel to Y).
    """
    x1, x2 = np.asarray(x1, float), np.asarray(x2, float)
    ex = x2 - x1
    L = np.linalg.norm(ex)
    if L <= 0:
        raise ConfigError(f"beam element from {tuple(x1)} to {tuple(x2)} has zero length")
    ex = ex / L
    if ref is None:
        ref = np.array([0.0, 1.0, 0.0]) if abs(ex[1]) < 0.99 else np.array([0.0, 0.0, 1.0])
    ref = np.asarray(ref, float)
    ez = np.cross(ex, ref)
    nz = np.linalg.norm(ez)
    if nz < 1e-9:
        raise ConfigError("beam orientation vector is parallel to the element axis")
    ez /= nz
    ey = np.cross(ez, ex)
    return np.vstack([ex, ey, ez])


def transformation(R: np.ndarray, n_nodes: int = 2) -> np.ndarray:
    """Block-diagonal (6 n x 6 n) transform: local = T @ global."""
    return np.kron(np.eye(2 * n_nodes), R)


def beam_global(x1, x2, s: Section, ref=None, shear: bool = True, rotary_inertia: bool = True):
    """Global 12x12 M and K of a beam between points ``x1`` and ``x2``.

    Returns
    -------
    M, K, T : (12, 12) arrays; ``T`` maps global to local DOFs.
    """
    R = rotation_matrix(x1, x2, ref)
    L = float(np.linalg.norm(np.asarray(x2, float) - np.asarray(x1, float)))
    Ml, Kl = timoshenko_local(L, s, shear=shear, rotary_inertia=rotary_inertia)
    T = transformation(R)
    return T.T @ Ml @ T, T.T @ Kl @ T, T


def gyroscopic_local(L: float, s: Section, shear: bool = True, rotary_inertia: bool = True) -> np.ndarray:
    """Local 12x12 gyroscopic matrix per unit spin (1 rad/s about the local +x).

    A slice of a spinning axisymmetric beam is a thin disc of polar inertia
    ``rho Ip dx``: its moments are ``M_y = ... + rho Ip Omega d(theta_z)/dt``
    and ``M_z = ... - rho Ip Omega d(theta_y)/dt`` (Nelson & McVaugh 1976;
    Lalanne & Ferraris 1998, ch. 2), so
    ``G = rho Ip int (N_ty^T N_tz - N_tz^T N_ty) dx`` with the section-rotation
    shape functions of the element (the same ones as its rotary inertia).
    Skew-symmetric; the equations are ``M q'' + (C + Omega G) q' + K q = f``.
    ``rotary_inertia=False`` gives zero (no rotary inertia, no gyroscopic moment).
    """
    if not (L > 0):
        raise ConfigError(f"beam element length must be > 0, got {L!r}")
    G = np.zeros((12, 12))
    if not rotary_inertia:
        return G
    phi_z = 0.0 if not shear else 12.0 * s.E * s.Iz / (s.kz * s.G * s.A * L * L)
    phi_y = 0.0 if not shear else 12.0 * s.E * s.Iy / (s.ky * s.G * s.A * L * L)
    nz = np.zeros((_GX.size, 12))
    ny = np.zeros((_GX.size, 12))
    nz[:, list(BENDING_XY)] = _plane_shapes(_GX, L, phi_z)[2]                        # theta_z = t
    ny[:, list(BENDING_XZ)] = -_plane_shapes(_GX, L, phi_y)[2] * [1.0, -1.0, 1.0, -1.0]   # theta_y = -t
    w = _GW * L
    a = s.rho * s.Ip * np.einsum("g,gi,gj->ij", w, ny, nz)
    return a - a.T


def beam_gyroscopic(x1, x2, s: Section, ref=None, shear: bool = True, rotary_inertia: bool = True) -> np.ndarray:
    """Global 12x12 gyroscopic matrix per unit spin about the element axis (from ``x1`` to ``x2``)."""
    T = transformation(rotation_matrix(x1, x2, ref))
    L = float(np.linalg.norm(np.asarray(x2, float) - np.asarray(x1, float)))
    return T.T @ gyroscopic_local(L, s, shear, rotary_inertia) @ T
