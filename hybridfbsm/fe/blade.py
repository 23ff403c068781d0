"""Harmonic blade-array element for a propeller of N equal blades.

Each blade is a straight radial Euler-Bernoulli beam from the hub radius
``r[0]`` to the tip, with radial extension ``u`` (linear shape functions),
tangential bending ``v`` and axial (out-of-plane) bending ``w`` (cubic
Hermite). The deflections of the N blades are expanded in a discrete Fourier
series over the blade angles ``theta_j = 2 pi j / N``; each harmonic order k
then forms an independent set of equations. Only orders 0 and 1 couple with
the rigid motion of the hub:

* order 0 couples the axial translation ``u_x`` (through ``w``, umbrella
  modes) and the torsion ``theta_x`` (through ``v``);
* order 1 (cosine and sine patterns) couples ``u_y``, ``u_z`` (through ``u``
  and ``v``) and the tilts ``theta_y``, ``theta_z`` (through ``w``).

Pre-twist enters through the principal bending rigidities projected on the
curvatures, which gives a v-w cross stiffness ``D_vw``. The root node of the
blade is clamped to the rigid hub (the transition element).

Blade torsion (optional, ``torsion=True``): a section rotation ``phi``
about the blade axis (linear shape functions) with the section's polar
inertia (it also takes the rigid hub tilt at order 1), St-Venant stiffness
and the pre-twist couplings of a twisted beam: extension-twist and
bending-twist through ``psi'`` (docs/shaft_model.md section 6). The formulation
follows the project note ``harmonic-blade-element.md`` (sections 2-3).

Rotation (optional, spin ``speed`` in rad/s about +x): centrifugal
stiffening, spin softening and the gyroscopic matrix (note section 2.7b).
Orders 0 and >= 2 are written in blade-fixed patterns; order 1 in inertial
patterns, so that its equations with the inertial hub DOFs are
time-invariant (hub-clamped order-1 frequencies are then the rotating-blade
ones shifted by +- speed / 2 pi).

Conventions: SI units, frequencies in Hz, shaft axis x, hub DOF order
``[u_x, u_y, u_z, theta_x, theta_y, theta_z]`` with a right-handed rotation
vector, so that a point at (0, y, z) of the hub moves axially by
``theta_y z - theta_z y``. The DOFs of one blade node of one Fourier pattern
are ``[u, v, dv, w, dw]`` where ``d = d/dr``, plus ``phi`` with torsion.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg

from .blade_section import BladeSection, blade_from_table3

__all__ = ["BladeSection", "BladeArray", "blade_from_table3", "natural_frequencies",
           "gyroscopic_frequencies", "classify_blade_mode", "HUB_DOFS", "NODE_FIELDS",
           "NODE_FIELDS_TORSION"]

#: names of the six hub DOFs, in matrix order
HUB_DOFS = ("hub:ux", "hub:uy", "hub:uz", "hub:rx", "hub:ry", "hub:rz")
#: names of the five DOFs of a blade node of one pattern, in matrix order
NODE_FIELDS = ("u", "v", "dv", "w", "dw")
#: the same with blade torsion (``phi``: section rotation about the blade axis, rad)
NODE_FIELDS_TORSION = NODE_FIELDS + ("phi",)
UX, UY, UZ, RX, RY, RZ = range(6)
N_HUB = 6
GAUSS_POINTS = 6
#: torsion share of a blade mode's kinetic energy: above it "torsion", below 1 - it "bending"
TORSION_LABEL_SHARE = 0.8


# ----------------------------------------------------------------------------
# shape functions and quadrature of one blade (one Fourier pattern)
# ----------------------------------------------------------------------------

@dataclass(frozen=True)
class _BladeField:
    """Interpolation of one blade pattern at the quadrature points.

    Each matrix has one row per point and one column per free blade DOF
    (root node deleted): values and r-derivatives of u, v, w and phi
    (phi columns are zero without torsion).
    """

    r: np.ndarray
    weight: np.ndarray
    props: dict
    u: np.ndarray
    du: np.ndarray
    v: np.ndarray
    dv: np.ndarray
    ddv: np.ndarray
    w: np.ndarray
    dw: np.ndarray
    ddw: np.ndarray
    phi: np.ndarray
    dphi: np.ndarray


def _hermite(xi, length):
    """Cubic Hermite functions and their r-derivatives, shape (n, 4) each."""
    h = np.stack([1 - 3 * xi**2 + 2 * xi**3, length * (xi - 2 * xi**2 + xi**3),
                  3 * xi**2 - 2 * xi**3, length * (xi**3 - xi**2)], axis=1)
    dh = np.stack([-6 * xi + 6 * xi**2, length * (1 - 4 * xi + 3 * xi**2),
                   6 * xi - 6 * xi**2, length * (3 * xi**2 - 2 * xi)], axis=1) / length[:, None]
    ddh = np.stack([-6 + 12 * xi, length * (-4 + 6 * xi),
                    6 - 12 * xi, length * (6 * xi - 2)], axis=1) / length[:, None]**2
    return h, dh, ddh


def _quadrature_points(section: BladeSection, nodes: np.ndarray):
    """Gauss points of every element, split at the section stations.

    Returns
    -------
    element : ndarray of int
        Element index of each point.
    r, weight : ndarray
        Radius (m) and integration weight (m) of each point.
    """
    x, w = np.polynomial.legendre.leggauss(GAUSS_POINTS)
    elements, radii, weights = [], [], []
    for e, (a, b) in enumerate(zip(nodes[:-1], nodes[1:], strict=True)):
        tol = 1e-9 * (b - a)
        inner = section.r[(section.r > a + tol) & (section.r < b - tol)]
        cuts = np.concatenate([[a], inner, [b]])
        half = 0.5 * np.diff(cuts)
        mid = 0.5 * (cuts[1:] + cuts[:-1])
        radii.append((mid[:, None] + half[:, None] * x).ravel())
        weights.append((half[:, None] * w).ravel())
        elements.append(np.full(radii[-1].size, e))
    return np.concatenate(elements), np.concatenate(radii), np.concatenate(weights)


def _blade_field(section: BladeSection, nodes: np.ndarray, torsion: bool = False) -> _BladeField:
    """Interpolation matrices of one blade pattern with the root clamped."""
    element, r, weight = _quadrature_points(section, nodes)
    n_fields = len(NODE_FIELDS_TORSION if torsion else NODE_FIELDS)
    n_dof = n_fields * (nodes.size - 1)
    length = np.diff(nodes)[element]
    xi = (r - nodes[element]) / length
    h, dh, ddh = _hermite(xi, length)
    mats = {name: np.zeros((r.size, n_dof)) for name in ("u", "du", "v", "dv", "ddv", "w", "dw", "ddw",
                                                         "phi", "dphi")}
    rows = np.arange(r.size)
    for side, node in ((0, element), (1, element + 1)):
        free = node > 0                       # node 0 is the clamped root
        base = n_fields * (node[free] - 1)
        p = rows[free]
        lin = (1 - xi if side == 0 else xi)[free]
        slope = (-1.0 if side == 0 else 1.0) / length[free]
        mats["u"][p, base] = lin
        mats["du"][p, base] = slope
        if torsion:
            mats["phi"][p, base + 5] = lin
            mats["dphi"][p, base + 5] = slope
        for name, first in (("v", 1), ("w", 3)):          # value and slope columns
            for col, j in ((first, 2 * side), (first + 1, 2 * side + 1)):
                mats[name][p, base + col] = h[free, j]
                mats["d" + name][p, base + col] = dh[free, j]
                mats["dd" + name][p, base + col] = ddh[free, j]
    return _BladeField(r=r, weight=weight, props=section.at(r), **mats)


def _weighted_gram(a: np.ndarray, weight: np.ndarray, b: np.ndarray | None = None) -> np.ndarray:
    """``sum_p weight_p a_p^T b_p`` for row matrices a, b (b defaults to a)."""
    return (a * weight[:, None]).T @ (a if b is None else b)


# ----------------------------------------------------------------------------
# the blade array
# ----------------------------------------------------------------------------

@dataclass(frozen=True)
class _Pattern:
    """Total displacement amplitudes of one Fourier pattern as row matrices.

    Rows: quadrature points; columns: the DOFs of the order (hub first).
    """

    Ur: np.ndarray       # radial
    Ut: np.ndarray       # tangential, including the rigid torsion r theta_x
    Ut_el: np.ndarray    # tangential without the rigid torsion
    Ux: np.ndarray       # axial
    du: np.ndarray       # radial strain
    dv: np.ndarray       # elastic tangential slope
    ddv: np.ndarray
    dw_tot: np.ndarray   # total axial slope (rigid tilt + elastic)
    ddw: np.ndarray
    beta: np.ndarray     # rigid tilt angle of the pattern (order 1), vector
    Phi: np.ndarray      # section rotation about the blade axis: elastic phi + rigid hub tilt
    dphi: np.ndarray     # torsion rate phi'


@dataclass(frozen=True)
class BladeArray:
    """N equal, equally spaced blades as harmonic blade-array superelements.

    Parameters
    ----------
    n_blades : int
        Number of blades N (>= 2).
    section : BladeSection
        Properties of one blade; clamped to the hub at ``section.r[0]``.
    n_elements : int
        Number of uniform beam elements along the blade.
    torsion : bool
        Add the blade-torsion DOF ``phi`` per node (section properties
        ``GJ, rho_Ip, E_Ip, E_B, E_Q1, E_Q2``). At speed the spin terms are
        those of the sections' translations (centroid motion): the spin
        terms of the sections' own rotary inertia ``rho_Ip`` (their
        gyroscopic moment and the "propeller moment" on the twist, of
        relative size ``speed^2 / omega^2``) are left out.

    Notes
    -----
    Order k has one pattern (``c``) with factor N for k = 0 and for k = N/2
    (even N), and two patterns (``c``, ``s``) with factor N/2 otherwise.
    The rigid-body mass of the array appears once per hub DOF across the
    orders: order 0 carries ``N m_b`` on u_x and ``N int(mu r^2)`` on
    theta_x, order 1 carries ``N m_b`` on u_y, u_z and
    ``(N/2) int(mu r^2)`` on theta_y, theta_z, so the hub blocks of orders
    0 and 1 may both be added to the same hub node.
    """

    n_blades: int
    section: BladeSection
    n_elements: int = 10
    torsion: bool = False

    def __post_init__(self):
        if int(self.n_blades) != self.n_blades or self.n_blades < 2:
            raise ValueError(f"n_blades must be an integer >= 2, got {self.n_blades!r}")
        if int(self.n_elements) != self.n_elements or self.n_elements < 1:
            raise ValueError(f"n_elements must be an integer >= 1, got {self.n_elements!r}")

    # --- bookkeeping -------------------------------------------------------

    @property
    def nodes(self) -> np.ndarray:
        """Radii of the element nodes (m), root included."""
        return np.linspace(self.section.r[0], self.section.r[-1], self.n_elements + 1)

    @property
    def node_fields(self) -> tuple[str, ...]:
        """Names of the DOFs of one blade node: :data:`NODE_FIELDS` (+ ``phi``)."""
        return NODE_FIELDS_TORSION if self.torsion else NODE_FIELDS

    @property
    def n_blade_dofs(self) -> int:
        """Free DOFs of one blade pattern (root deleted)."""
        return len(self.node_fields) * self.n_elements

    def patterns(self, order: int) -> tuple[str, ...]:
        """Fourier patterns of ``order``: ``('c',)`` or ``('c', 's')``."""
        self._check_order(order)
        single = order == 0 or 2 * order == self.n_blades
        return ("c",) if single else ("c", "s")

    def pattern_factor(self, order: int) -> float:
        """Factor of the order's energies: N (one pattern) or N/2 (two)."""
        return float(self.n_blades) if len(self.patterns(order)) == 1 else self.n_blades / 2.0

    def dof_names(self, order: int) -> list[str]:
        """Names of the superelement DOFs: the 6 hub DOFs, then the blades.

        Blade DOFs are named ``'k<order><pattern>:<field>@<r>'``, e.g.
        ``'k0c:w@0.1116'``; fields are u, v, dv (= dv/dr), w, dw (= dw/dr),
        with torsion phi, and r is the node radius in m.
        """
        names = list(HUB_DOFS)
        for p in self.patterns(order):
            for radius in self.nodes[1:]:
                names += [f"k{order}{p}:{field}@{radius:.4f}" for field in self.node_fields]
        return names

    def _check_order(self, order):
        if int(order) != order or not 0 <= order <= self.n_blades // 2:
            raise ValueError(f"harmonic order must be an integer in 0..{self.n_blades // 2} "
                             f"for {self.n_blades} blades, got {order!r}")

    # --- kinematics of one order --------------------------------------------

    def _order_patterns(self, order: int, field: _BladeField) -> list[_Pattern]:
        """Total pattern amplitudes of ``order`` (note sections 2.1, 2.7b)."""
        n_b = self.n_blade_dofs
        patterns = self.patterns(order)
        n_dof = N_HUB + len(patterns) * n_b
        out = []
        for i, p in enumerate(patterns):
            blk = slice(N_HUB + i * n_b, N_HUB + (i + 1) * n_b)
            mats = {}
            for name, src in (("Ur", field.u), ("Ut", field.v), ("Ut_el", field.v), ("Ux", field.w),
                              ("du", field.du), ("dv", field.dv), ("ddv", field.ddv),
                              ("dw_tot", field.dw), ("ddw", field.ddw), ("Phi", field.phi),
                              ("dphi", field.dphi)):
                mats[name] = np.zeros((field.r.size, n_dof))
                mats[name][:, blk] = src
            beta = np.zeros(n_dof)
            _add_rigid_hub(order, p, field.r, mats, beta)
            out.append(_Pattern(beta=beta, **mats))
        return out

    # --- matrices ------------------------------------------------------------

    def superelement(self, order: int, speed: float = 0.0) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """Mass and stiffness of harmonic ``order`` with the root clamped to the hub.

        Parameters
        ----------
        order : int
            Harmonic order, 0..N//2. Orders 0 and 1 couple with the hub;
            for orders >= 2 the hub rows and columns are zero.
        speed : float
            Spin speed about +x (rad/s). When non-zero, K includes the
            centrifugal stiffening and the spin softening (note section 2.7b);
            get the matching gyroscopic matrix from :meth:`gyroscopic`.

        Returns
        -------
        M : ndarray
            Mass matrix (kg, kg m, kg m^2 blocks).
        K : ndarray
            Stiffness matrix (N/m, N, N m blocks).
        names : list of str
            DOF names, aligned with the rows: the 6 hub DOFs
            (:data:`HUB_DOFS`) first, then the blade pattern DOFs.
        """
        field = _blade_field(self.section, self.nodes, self.torsion)
        pats = self._order_patterns(order, field)
        factor = self.pattern_factor(order)
        mass = factor * sum(_pattern_mass(p, field, self.torsion) for p in pats)
        stiff = factor * sum(_pattern_stiffness(p, field, self.torsion) for p in pats)
        if speed:
            stiff = stiff + factor * speed**2 * self._spin_stiffness(order, pats, field)
        return _symmetric(mass), _symmetric(stiff), self.dof_names(order)

    def gyroscopic(self, order: int, speed: float) -> np.ndarray:
        """Gyroscopic (Coriolis) matrix G of ``order`` at spin ``speed`` (rad/s).

        The equations are ``M q'' + G q' + K q = Q`` with M, K from
        :meth:`superelement` at the same speed. G is skew-symmetric (N s/m
        blocks). Orders 0 and >= 2 use blade-fixed patterns; order 1 uses
        inertial patterns (the hub DOFs are inertial), so its hub-clamped
        frequencies are the rotating-blade ones shifted by +- speed / 2 pi.
        """
        field = _blade_field(self.section, self.nodes, self.torsion)
        pats = self._order_patterns(order, field)
        n_dof = pats[0].Ur.shape[1]
        skew = np.zeros((n_dof, n_dof))
        mu_w = field.props["mu"] * field.weight
        for p, (br, bt, bx) in zip(pats, self._spin_rows(order, pats, torsion=True), strict=True):
            for a, b in ((p.Ur, br), (p.Ut, bt), (p.Ux, bx)):
                s = _weighted_gram(a, mu_w, b)
                skew += s - s.T
        return self.pattern_factor(order) * speed * skew

    def _spin_rows(self, order, pats, torsion):
        """Rows of the velocity terms proportional to the spin (per pattern).

        Returns, per pattern, the radial, tangential and axial rows B with
        ``velocity = A q' + speed B q``. ``torsion=False`` drops the rigid
        torsion from the tangential rows (centrifugal terms).
        """
        k = order if order == 1 else 0        # inertial pattern for order 1 only
        if k and len(pats) == 1:
            raise ValueError("rotation effects of order 1 need N >= 3 blades (a 2-blade rotor is "
                             "not axisymmetric, its equations are time-periodic)")
        out = []
        for i, p in enumerate(pats):
            other = pats[1 - i] if len(pats) == 2 else None
            sign = 1.0 if i == 0 else -1.0
            ut = p.Ut if torsion else p.Ut_el
            br, bt, bx = -ut, p.Ur.copy(), np.zeros_like(p.Ux)
            if k and other is not None:
                ut_other = other.Ut if torsion else other.Ut_el
                br = br + sign * k * other.Ur
                bt = bt + sign * k * ut_other
                bx = bx + sign * k * other.Ux
            out.append((br, bt, bx))
        return out

    def _spin_stiffness(self, order, pats, field) -> np.ndarray:
        """Centrifugal stiffening plus spin softening per unit speed^2 and factor."""
        n_dof = pats[0].Ur.shape[1]
        fhat = self.section.outboard_first_moment(field.r)
        r_h = self.section.hub_radius
        foreshortening = r_h * float(self.section.outboard_first_moment(r_h)[0])
        mu_w = field.props["mu"] * field.weight
        stiff = np.zeros((n_dof, n_dof))
        for p, rows in zip(pats, self._spin_rows(order, pats, torsion=False), strict=True):
            stiff += _weighted_gram(p.dv, fhat * field.weight) + _weighted_gram(p.dw_tot, fhat * field.weight)
            stiff += foreshortening * np.outer(p.beta, p.beta)
            for b in rows:
                stiff -= _weighted_gram(b, mu_w)
        return stiff

    # --- results -------------------------------------------------------------

    def hub_clamped_frequencies(self, order: int, n: int, speed: float = 0.0) -> np.ndarray:
        """Lowest ``n`` natural frequencies (Hz) of ``order`` with the hub clamped.

        Every blade frequency appears once per pattern of the order: once for
        order 0 (and N/2 of even N), twice otherwise.

        Parameters
        ----------
        order : int
            Harmonic order, 0..N//2.
        n : int
            Number of frequencies.
        speed : float
            Spin speed (rad/s); see :meth:`gyroscopic` for the frames.

        Returns
        -------
        ndarray
            Frequencies in Hz, increasing.
        """
        mass, stiff, _ = self.superelement(order, speed)
        size = mass.shape[0] - N_HUB
        if not 1 <= n <= size:
            raise ValueError(f"n must be in 1..{size} for order {order}, got {n}")
        mass, stiff = mass[N_HUB:, N_HUB:], stiff[N_HUB:, N_HUB:]
        if not speed:
            return natural_frequencies(mass, stiff)[:n]
        gyro = self.gyroscopic(order, speed)[N_HUB:, N_HUB:]
        return gyroscopic_frequencies(mass, gyro, stiff)[:n]

    def blade_mass(self) -> float:
        """Mass of one blade, ``int mu dr`` (kg)."""
        return float(self.section.mass_moment(0))

    def polar_moment(self) -> float:
        """Polar moment of inertia of the array, ``N int mu r^2 dr`` (kg m^2)."""
        return self.n_blades * float(self.section.mass_moment(2))

    def diametral_moment(self) -> float:
        """Diametral moment of inertia the array carries into the hub tilts (kg m^2).

        ``(N/2) int mu r^2 dr``, plus with torsion the sections' polar
        inertia ``(N/2) int rho_Ip dr`` (a tilt rotates the sections about
        their own axes, note section 6).
        """
        moment = 0.5 * self.polar_moment()
        if self.torsion:
            x, w = np.polynomial.legendre.leggauss(2)
            r = self.section.r
            moment += 0.5 * self.n_blades * float(np.sum(
                [0.5 * (b - a) * (w @ np.interp(0.5 * (a + b) + 0.5 * (b - a) * x, r, self.section.rho_Ip))
                 for a, b in zip(r[:-1], r[1:], strict=True)]))
        return moment


def _add_rigid_hub(order, pattern, r, mats, beta):
    """Add the rigid hub motion to the pattern rows (note section 2.1)."""
    if order == 0:
        mats["Ut"][:, RX] += r            # torsion: r theta_x tangential
        mats["Ux"][:, UX] += 1.0          # axial translation
    elif order == 1 and pattern == "c":
        mats["Phi"][:, RY] += 1.0         # theta . e_r = theta_y cos + theta_z sin
        mats["Ur"][:, UY] += 1.0
        mats["Ut"][:, UZ] += 1.0
        mats["Ut_el"][:, UZ] += 1.0
        mats["Ux"][:, RZ] -= r            # -r theta_z cos(theta)
        mats["dw_tot"][:, RZ] -= 1.0
        beta[RZ] = -1.0
    elif order == 1:
        mats["Phi"][:, RZ] += 1.0
        mats["Ur"][:, UZ] += 1.0
        mats["Ut"][:, UY] -= 1.0
        mats["Ut_el"][:, UY] -= 1.0
        mats["Ux"][:, RY] += r            # +r theta_y sin(theta)
        mats["dw_tot"][:, RY] += 1.0
        beta[RY] = 1.0


def _pattern_mass(p: _Pattern, field: _BladeField, torsion: bool = False) -> np.ndarray:
    """``int mu (Ur^T Ur + Ut^T Ut + Ux^T Ux) dr`` (+ ``int rho_Ip Phi^T Phi dr``) of one pattern."""
    mu_w = field.props["mu"] * field.weight
    mass = _weighted_gram(p.Ur, mu_w) + _weighted_gram(p.Ut, mu_w) + _weighted_gram(p.Ux, mu_w)
    if torsion:
        mass += _weighted_gram(p.Phi, field.props["rho_Ip"] * field.weight)
    return mass


def _pattern_stiffness(p: _Pattern, field: _BladeField, torsion: bool = False) -> np.ndarray:
    """Extension and bending (curvature-projected, with D_vw), and torsion, of one pattern.

    Torsion (docs/shaft_model.md section 6): the fibre strain of a
    pre-twisted beam is ``u' - a k1 - b k2 + psi' (a^2 + b^2) phi'`` with
    the principal curvatures ``k1 = c v'' + s w''``, ``k2 = -s v'' + c w''``;
    its energy plus the St-Venant ``GJ phi'^2``.
    """
    g, w = field.props, field.weight
    cross = _weighted_gram(p.ddv, g["Dvw"] * w, p.ddw)
    stiff = (_weighted_gram(p.du, g["EA"] * w) + _weighted_gram(p.ddv, g["Dvv"] * w)
             + _weighted_gram(p.ddw, g["Dww"] * w) + cross + cross.T)
    if not torsion:
        return stiff
    c, s, rate = np.cos(g["psi"]), np.sin(g["psi"]), g["dpsi"]
    kappa1 = c[:, None] * p.ddv + s[:, None] * p.ddw
    kappa2 = -s[:, None] * p.ddv + c[:, None] * p.ddw
    stiff += _weighted_gram(p.dphi, (g["GJ"] + rate**2 * g["E_B"]) * w)
    for rows, coef in ((p.du, g["E_Ip"]), (kappa1, -g["E_Q1"]), (kappa2, -g["E_Q2"])):
        couple = _weighted_gram(rows, rate * coef * w, p.dphi)
        stiff += couple + couple.T
    return stiff


def classify_blade_mode(torsion_share: float) -> str:
    """Kind of a blade mode from the torsion DOFs' share of its blade kinetic energy.

    Returns ``'torsion'`` (share >= 0.8), ``'bending'`` (share <= 0.2) or
    ``'coupled'``.
    """
    if torsion_share >= TORSION_LABEL_SHARE:
        return "torsion"
    if torsion_share <= 1.0 - TORSION_LABEL_SHARE:
        return "bending"
    return "coupled"


def _symmetric(a: np.ndarray) -> np.ndarray:
    return 0.5 * (a + a.T)


def natural_frequencies(mass: np.ndarray, stiff: np.ndarray) -> np.ndarray:
    """All natural frequencies (Hz) of ``M q'' + K q = 0``, increasing.

    The DOFs are scaled to unit mass diagonal first, which keeps the low
    frequencies accurate (about 1e-9 relative) despite the very wide
    spectrum of blade models (axial and edgewise modes).

    Parameters
    ----------
    mass : ndarray
        Mass matrix, symmetric positive definite.
    stiff : ndarray
        Stiffness matrix, symmetric positive semi-definite.

    Returns
    -------
    ndarray
        Frequencies in Hz; tiny negative eigenvalues are returned as 0.
    """
    scale = 1.0 / np.sqrt(np.diag(mass))
    lam = linalg.eigh(scale[:, None] * stiff * scale, scale[:, None] * mass * scale, eigvals_only=True)
    return np.sqrt(np.clip(lam, 0.0, None)) / (2 * np.pi)


def gyroscopic_frequencies(mass: np.ndarray, gyro: np.ndarray, stiff: np.ndarray) -> np.ndarray:
    """Natural frequencies (Hz) of ``M q'' + G q' + K q = 0``, increasing.

    Parameters
    ----------
    mass, gyro, stiff : ndarray
        Mass (positive definite), gyroscopic (skew) and stiffness matrices.

    Returns
    -------
    ndarray
        The positive imaginary parts of the eigenvalues over 2 pi (Hz); one
        value per DOF for a stable system.
    """
    n = mass.shape[0]
    system = np.block([[np.zeros((n, n)), np.eye(n)],
                       [-linalg.solve(mass, stiff, assume_a="pos"), -linalg.solve(mass, gyro, assume_a="pos")]])
    eig = linalg.eigvals(system)
    return np.sort(eig.imag[eig.imag > 0]) / (2 * np.pi)
