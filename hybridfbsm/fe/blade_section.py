"""Blade section properties for the harmonic blade-array element.

:class:`BladeSection` tabulates the properties of one blade along the
radius (bending, extension and, optionally, St-Venant torsion with the
pre-twist couplings of docs/shaft_model.md section 6); :func:`blade_from_table3`
builds the B-series-like blade of the study's Table 3.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["BladeSection", "blade_from_table3", "TORSION_PROPERTIES"]

#: optional torsion properties of :class:`BladeSection` (zero when not given)
TORSION_PROPERTIES = ("GJ", "rho_Ip", "E_Ip", "E_B", "E_Q1", "E_Q2")
_BENDING_PROPERTIES = ("mu", "EA", "D1", "D2", "psi")

# Wageningen B-series outline (Z != 3): chord factor K at x = r/R
_BSERIES_X = np.array([0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0])
_BSERIES_K = np.array([1.662, 1.882, 2.050, 2.152, 2.187, 2.144, 1.970, 1.582, 0.0])
_TABLE3_BLADES = 5          # Z of Table 3
_TABLE3_AREA_RATIO = 0.72   # expanded area ratio of Table 3
_AREA_FACTOR = 0.68         # A = k_A c t
_FLAT_FACTOR = 0.045        # I_flat = k_I c t^3
_EDGE_FACTOR = 0.035        # I_edge = k_E c^3 t
_MIN_STATION_INTERVALS = 160  # blade_from_table3: at least this many station intervals
# thin section with a parabolic thickness distribution t(a) = t0 (1 - 4 a^2 / c^2)
# and a flat face (docs/shaft_model.md section 6.3): J = 1/3 int t^3 da,
# int a^4 dA, and int b (a^2 + b^2) dA about the centroid (b towards the back)
_TORSION_FACTOR = 16.0 / 105.0   # J = k_J c t^3
_QUARTIC_FACTOR = 1.0 / 280.0    # int rho^4 dA = k_B c^5 t
_CAMBER_FACTOR = -0.0038095      # int b rho^2 dA = k_Q c^3 t^2 (flat face on the -p2 side)


# ----------------------------------------------------------------------------
# section properties
# ----------------------------------------------------------------------------

@dataclass(frozen=True)
class BladeSection:
    """Blade section properties tabulated along the radius.

    Between stations every property is interpolated linearly (the pre-twist
    angle too; the bending rigidities are projected after interpolation).

    Parameters
    ----------
    r : ndarray
        Stations (m), strictly increasing; ``r[0]`` is the hub (root) radius
        where the blade is clamped, ``r[-1]`` the tip radius.
    mu : ndarray
        Mass per unit length (kg/m).
    EA : ndarray
        Axial rigidity (N).
    D1 : ndarray
        Edgewise (large) principal bending rigidity (N m^2), for deflection
        along the chordwise principal axis p1.
    D2 : ndarray
        Flatwise (small) principal bending rigidity (N m^2), for deflection
        along the thickness axis p2.
    psi : ndarray
        Pre-twist angle (rad) from the tangential axis e_t to p1, positive
        towards +e_x.
    GJ : ndarray, optional
        St-Venant torsional rigidity (N m^2).
    rho_Ip : ndarray, optional
        Polar mass moment of the section about the blade axis,
        ``rho (I_flat + I_edge)`` (kg m).
    E_Ip : ndarray, optional
        ``E int (a^2 + b^2) dA`` (N m^2): extension-twist coupling of a
        pre-twisted beam (with ``psi'``).
    E_B : ndarray, optional
        ``E int (a^2 + b^2)^2 dA`` (N m^4): twist stiffening by pre-twist.
    E_Q1, E_Q2 : ndarray, optional
        ``E int a (a^2 + b^2) dA`` and ``E int b (a^2 + b^2) dA`` (N m^3),
        a along p1, b along p2 from the centroid: bending-torsion coupling
        by pre-twist (zero for a doubly symmetric section).

    Notes
    -----
    The torsion properties are used only by a :class:`BladeArray` built
    with ``torsion=True``; missing ones are zero.
    """

    r: np.ndarray
    mu: np.ndarray
    EA: np.ndarray
    D1: np.ndarray
    D2: np.ndarray
    psi: np.ndarray
    GJ: np.ndarray | None = None
    rho_Ip: np.ndarray | None = None
    E_Ip: np.ndarray | None = None
    E_B: np.ndarray | None = None
    E_Q1: np.ndarray | None = None
    E_Q2: np.ndarray | None = None

    def __post_init__(self):
        r = _frozen_array(self.r, "r")
        if r.ndim != 1 or r.size < 2:
            raise ValueError(f"BladeSection.r must be 1-D with at least 2 stations, got shape {r.shape}")
        if np.any(np.diff(r) <= 0) or r[0] < 0:
            raise ValueError("BladeSection.r must be non-negative and strictly increasing (m)")
        object.__setattr__(self, "r", r)
        for name in _BENDING_PROPERTIES + TORSION_PROPERTIES:
            given = getattr(self, name)
            value = _frozen_array(np.zeros_like(r) if given is None else given, name)
            if value.shape != r.shape:
                raise ValueError(f"BladeSection.{name} has shape {value.shape}, expected {r.shape} like r")
            if name in ("mu", "EA", "D1", "D2", "GJ", "rho_Ip", "E_Ip", "E_B") and np.any(value < 0):
                raise ValueError(f"BladeSection.{name} must be non-negative")
            object.__setattr__(self, name, value)

    @classmethod
    def uniform(cls, r_hub, r_tip, mu, EA, D1, D2, psi=0.0, **torsion):
        """Section with constant properties (and constant pre-twist).

        Parameters
        ----------
        r_hub, r_tip : float
            Root and tip radii (m).
        mu, EA, D1, D2 : float
            Mass per length (kg/m), axial rigidity (N), edgewise and flatwise
            bending rigidities (N m^2).
        psi : float
            Pre-twist angle (rad).
        **torsion : float
            Constant torsion properties (:data:`TORSION_PROPERTIES`).

        Returns
        -------
        BladeSection
        """
        two = np.ones(2)
        extra = {name: value * two for name, value in torsion.items()}
        return cls(np.array([r_hub, r_tip], float), mu * two, EA * two, D1 * two, D2 * two, psi * two, **extra)

    @property
    def hub_radius(self) -> float:
        """Root radius (m)."""
        return float(self.r[0])

    @property
    def tip_radius(self) -> float:
        """Tip radius (m)."""
        return float(self.r[-1])

    def at(self, radius) -> dict[str, np.ndarray]:
        """Linearly interpolated properties at the radii ``radius`` (m).

        Returns
        -------
        dict
            Keys ``mu, EA, D1, D2, psi``, the torsion properties
            (:data:`TORSION_PROPERTIES`), the pre-twist rate ``dpsi``
            (rad/m, the slope of the station interval) and the projected
            rigidities ``Dvv, Dww, Dvw`` (N m^2).
        """
        radius = np.asarray(radius, float)
        out = {name: np.interp(radius, self.r, getattr(self, name))
               for name in _BENDING_PROPERTIES + TORSION_PROPERTIES}
        index = np.clip(np.searchsorted(self.r, radius, side="right") - 1, 0, self.r.size - 2)
        out["dpsi"] = (np.diff(self.psi) / np.diff(self.r))[index]
        c, s = np.cos(out["psi"]), np.sin(out["psi"])
        out["Dvv"] = out["D1"] * c**2 + out["D2"] * s**2
        out["Dww"] = out["D1"] * s**2 + out["D2"] * c**2
        out["Dvw"] = (out["D1"] - out["D2"]) * s * c
        return out

    def mass_moment(self, power: int, radius=None) -> np.ndarray | float:
        """Integral of ``mu r^power`` from the root to ``radius``.

        Exact for the piecewise-linear mass distribution.

        Parameters
        ----------
        power : int
            Power of r (0: mass, 1: first moment, 2: second moment).
        radius : array_like, optional
            Upper limits (m); default the tip.

        Returns
        -------
        float or ndarray
            In kg m^power.
        """
        upper = np.atleast_1d(self.r[-1] if radius is None else np.asarray(radius, float))
        x, w = np.polynomial.legendre.leggauss(power // 2 + 2)   # exact for mu s^power
        lo = self.r[:-1]
        seg = _gauss_on(lo, self.r[1:], x, w, lambda s: np.interp(s, self.r, self.mu) * s**power)
        cumulative = np.concatenate([[0.0], np.cumsum(seg)])
        index = np.clip(np.searchsorted(self.r, upper, side="right") - 1, 0, self.r.size - 2)
        partial = _gauss_on(self.r[index], np.clip(upper, self.r[0], self.r[-1]), x, w,
                            lambda s: np.interp(s, self.r, self.mu) * s**power)
        result = cumulative[index] + partial
        return float(result[0]) if radius is None or np.ndim(radius) == 0 else result

    def outboard_first_moment(self, radius) -> np.ndarray:
        """Centrifugal force per unit spin squared, ``int_r^R mu s ds`` (kg m)."""
        return self.mass_moment(1) - self.mass_moment(1, np.atleast_1d(radius))


def _frozen_array(value, name) -> np.ndarray:
    array = np.array(value, dtype=float, copy=True)
    if not np.all(np.isfinite(array)):
        raise ValueError(f"BladeSection.{name} must be finite")
    array.flags.writeable = False
    return array


def _gauss_on(lo, hi, x, w, func) -> np.ndarray:
    """Gauss-Legendre integral of ``func`` over each interval [lo_i, hi_i]."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    half = 0.5 * (hi - lo)
    points = 0.5 * (hi + lo)[:, None] + half[:, None] * x[None, :]
    return half * (func(points) @ w)


def blade_from_table3(n_elements=10, radius=0.279, thickness_scale=0.52, rho=7590., E=1.86e11,
                      pitch=0.221, r_hub=0.07, nu=0.3) -> BladeSection:
    """B-series-like blade of the propeller of Table 3 (note section 6.2).

    Chord ``c = K(x) D EAR / Z`` with K linearly interpolated in the
    Wageningen B-series outline table (Z = 5, EAR = 0.72), maximum thickness
    ``t = s_t D (0.0326 - 0.037 (x - 0.2))``, section factors
    ``A = 0.68 c t``, ``I_flat = 0.045 c t^3``, ``I_edge = 0.035 c^3 t`` and
    pre-twist ``psi = atan(P / (2 pi r))`` (constant pitch P). Torsion
    (thin section with a parabolic thickness distribution and a flat face,
    docs/shaft_model.md section 6.3): ``GJ = G c t^3 16/105`` with
    ``G = E / (2 (1 + nu))``, ``rho_Ip = rho (I_flat + I_edge)``,
    ``E_Ip = E (I_flat + I_edge)``, ``E_B = E c^5 t / 280``,
    ``E_Q2 = -0.0038 E c^3 t^2`` (flat face on the -p2 side), ``E_Q1 = 0``.

    Parameters
    ----------
    n_elements : int
        The stations contain the nodes of a uniform mesh of ``n_elements``
        elements from ``r_hub`` to ``radius`` (use the same number in
        :class:`BladeArray`); each element interval is subdivided evenly
        so that there are at least 160 station intervals (the linear
        interpolation then follows the geometry to about 1e-4 in f1), and
        the break points of the chord table are added.
    radius : float
        Tip radius R (m).
    thickness_scale : float
        Factor s_t on the B-series thickness (1 is the standard series).
    rho : float
        Density (kg/m^3).
    E : float
        Young's modulus (Pa).
    pitch : float
        Constant pitch P (m); Table 3's "mean spacing".
    r_hub : float
        Root (hub) radius (m).
    nu : float
        Poisson's ratio (for the shear modulus of the torsion).

    Returns
    -------
    BladeSection
    """
    if n_elements < 1 or not 0 <= r_hub < radius:
        raise ValueError("need n_elements >= 1 and 0 <= r_hub < radius (m)")
    diameter = 2.0 * radius
    per_element = -(-_MIN_STATION_INTERVALS // n_elements)      # ceil
    uniform = np.linspace(r_hub, radius, per_element * n_elements + 1)
    breaks = _BSERIES_X * radius
    r = np.unique(np.concatenate([uniform, breaks[(breaks > r_hub) & (breaks < radius)]]))
    r = r[np.concatenate([[True], np.diff(r) > 1e-9 * radius])]
    x = r / radius
    chord = np.interp(x, _BSERIES_X, _BSERIES_K) * diameter * _TABLE3_AREA_RATIO / _TABLE3_BLADES
    thick = thickness_scale * diameter * (0.0326 - 0.037 * (x - 0.2))
    area = _AREA_FACTOR * chord * thick
    i_flat, i_edge = _FLAT_FACTOR * chord * thick**3, _EDGE_FACTOR * chord**3 * thick
    shear_modulus = E / (2.0 * (1.0 + nu))
    return BladeSection(r=r, mu=rho * area, EA=E * area, D1=E * i_edge, D2=E * i_flat,
                        psi=np.arctan(pitch / (2.0 * np.pi * r)),
                        GJ=shear_modulus * _TORSION_FACTOR * chord * thick**3, rho_Ip=rho * (i_flat + i_edge),
                        E_Ip=E * (i_flat + i_edge), E_B=E * _QUARTIC_FACTOR * chord**5 * thick,
                        E_Q1=np.zeros_like(r), E_Q2=E * _CAMBER_FACTOR * chord**3 * thick**2)

