"""Tests of the harmonic blade-array element (hybridfbsm.fe.blade).

Every check compares with a truth that does not come from the harmonic
element itself: closed-form beam and rod solutions, an independent ODE table
of the pre-twisted beam (note section 5 V3), literature values of the
rotating cantilever, rigid-rotor formulas, and an explicit N-blade model
written here from the kinematics of note section 2.1 (V5).
"""
import numpy as np
import pytest
from scipy import linalg

from hybridfbsm.fe.blade import (
    HUB_DOFS,
    BladeArray,
    BladeSection,
    blade_from_table3,
    gyroscopic_frequencies,
    natural_frequencies,
)

BETA_L = np.array([1.875104069, 4.694091133, 7.854757438])


# ----------------------------------------------------------------------------
# independent explicit model (each blade in its own frame, physical DOFs)
# ----------------------------------------------------------------------------

def _hermite(xi, length):
    """Cubic Hermite values, first and second r-derivatives at one point."""
    h = np.array([1 - 3 * xi**2 + 2 * xi**3, length * (xi - 2 * xi**2 + xi**3),
                  3 * xi**2 - 2 * xi**3, length * (xi**3 - xi**2)])
    d1 = np.array([6 * xi**2 - 6 * xi, length * (1 - 4 * xi + 3 * xi**2),
                   6 * xi - 6 * xi**2, length * (3 * xi**2 - 2 * xi)]) / length
    d2 = np.array([-6 + 12 * xi, length * (-4 + 6 * xi), 6 - 12 * xi, length * (6 * xi - 2)]) / length**2
    return h, d1, d2


def _blade_points(section, n_elements, n_gauss=8):
    """Per Gauss point: radius, weight, properties and one-blade shape rows.

    A blade has 5 DOFs per node (u, v, v', w, w'), root node removed.
    """
    nodes = np.linspace(section.r[0], section.r[-1], n_elements + 1)
    x, w = np.polynomial.legendre.leggauss(n_gauss)
    n_b = 5 * n_elements
    points = []
    for e in range(n_elements):
        a, b = nodes[e], nodes[e + 1]
        length = b - a
        for xg, wg in zip(x, w, strict=True):
            r = a + 0.5 * length * (1 + xg)
            xi = (r - a) / length
            h, d1, d2 = _hermite(xi, length)
            rows = {k: np.zeros(n_b) for k in ("u", "du", "v", "dv", "ddv", "w", "dw", "ddw")}
            for side, node in ((0, e), (1, e + 1)):
                if node == 0:
                    continue
                base = 5 * (node - 1)
                rows["u"][base] = 1 - xi if side == 0 else xi
                rows["du"][base] = (-1 if side == 0 else 1) / length
                for off, name in ((1, "v"), (3, "w")):
                    rows[name][base + off:base + off + 2] = h[2 * side:2 * side + 2]
                    rows["d" + name][base + off:base + off + 2] = d1[2 * side:2 * side + 2]
                    rows["dd" + name][base + off:base + off + 2] = d2[2 * side:2 * side + 2]
            props = {k: np.interp(r, section.r, getattr(section, k)) for k in ("mu", "EA", "D1", "D2", "psi")}
            points.append((r, 0.5 * length * wg, props, rows))
    return points


def _curvature_rigidity(props):
    """2x2 bending rigidity on (v'', w''): D1, D2 along axes rotated by psi."""
    c, s = np.cos(props["psi"]), np.sin(props["psi"])
    p1, p2 = np.array([c, s]), np.array([-s, c])
    return props["D1"] * np.outer(p1, p1) + props["D2"] * np.outer(p2, p2)


def single_blade(section, n_elements):
    """(M, K) of one blade clamped at the root."""
    n_b = 5 * n_elements
    mass, stiff = np.zeros((n_b, n_b)), np.zeros((n_b, n_b))
    for _, wt, props, rows in _blade_points(section, n_elements):
        for name in ("u", "v", "w"):
            mass += wt * props["mu"] * np.outer(rows[name], rows[name])
        curv = np.vstack([rows["ddv"], rows["ddw"]])
        stiff += wt * (props["EA"] * np.outer(rows["du"], rows["du"]) + curv.T @ _curvature_rigidity(props) @ curv)
    return mass, stiff


def explicit_array(n_blades, section, n_elements):
    """(M, K) of N explicit blades on a massless 6-DOF hub (hub DOFs first).

    The rigid motion of a blade point at r e_r is t + phi x (r e_r) for the
    hub translation t and rotation vector phi, projected on the blade frame.
    """
    n_b = 5 * n_elements
    n = 6 + n_blades * n_b
    mass, stiff = np.zeros((n, n)), np.zeros((n, n))
    blade_m, blade_k = single_blade(section, n_elements)
    points = _blade_points(section, n_elements)
    for j in range(n_blades):
        theta = 2 * np.pi * j / n_blades
        e_r = np.array([0.0, np.cos(theta), np.sin(theta)])
        e_t = np.cross([1.0, 0.0, 0.0], e_r)
        e_x = np.array([1.0, 0.0, 0.0])
        blk = slice(6 + j * n_b, 6 + (j + 1) * n_b)
        stiff[blk, blk] += blade_k
        for r, wt, props, rows in points:
            rigid = np.zeros((3, 6))            # displacement (x, y, z) per hub DOF
            for i in range(6):
                t, phi = np.eye(6)[i, :3], np.eye(6)[i, 3:]
                rigid[:, i] = t + np.cross(phi, r * e_r)
            for e_dir, name in ((e_r, "u"), (e_t, "v"), (e_x, "w")):
                a = np.zeros(n)
                a[:6] = e_dir @ rigid
                a[blk] = rows[name]
                mass += wt * props["mu"] * np.outer(a, a)
    return mass, stiff


def _outboard_first_moment(section, r, n_gauss=8):
    """int_r^R mu s ds by Gauss quadrature split at the stations."""
    x, w = np.polynomial.legendre.leggauss(n_gauss)
    cuts = np.concatenate([[r], section.r[section.r > r]])
    total = 0.0
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        s = 0.5 * (a + b) + 0.5 * (b - a) * x
        total += 0.5 * (b - a) * np.sum(w * np.interp(s, section.r, section.mu) * s)
    return total


def explicit_rotating_array(n_blades, section, n_elements, speed):
    """(M, G, K) of N explicit blades on a massless hub, all in the frame spinning with the rotor.

    Hub DOFs are the translation t and rotation vector phi in rotating axes.
    Position of a blade point: r e_r + d1 + d2 with the linear part
    d1 = t + phi x (r e_r) + u e_r + v e_t + w e_x and the quadratic part
    d2 = 1/2 phi x (phi x r e_r) + phi x (u e_r + v e_t + w e_x)
    - 1/2 e_r int_{r_h}^r (v'^2 + w'^2). Absolute velocity dp/dt + Omega e_x x p.
    The part linear in the DOFs of the centrifugal potential (a static load) is dropped.
    """
    n_b = 5 * n_elements
    n = 6 + n_blades * n_b
    mass, gyro, stiff = (np.zeros((n, n)) for _ in range(3))
    blade_k = single_blade(section, n_elements)[1]
    points = _blade_points(section, n_elements)
    e_x = np.array([1.0, 0.0, 0.0])
    for j in range(n_blades):
        theta = 2 * np.pi * j / n_blades
        e_r = np.array([0.0, np.cos(theta), np.sin(theta)])
        e_t = np.cross(e_x, e_r)
        blk = slice(6 + j * n_b, 6 + (j + 1) * n_b)
        stiff[blk, blk] += blade_k
        for r, wt, props, rows in points:
            mw = wt * props["mu"]
            d1 = np.zeros((3, n))                       # rows: x, y, z components
            for i in range(6):
                t, phi = np.eye(6)[i, :3], np.eye(6)[i, 3:]
                d1[:, i] = t + np.cross(phi, r * e_r)
            d1[:, blk] = np.outer(e_r, rows["u"]) + np.outer(e_t, rows["v"]) + np.outer(e_x, rows["w"])
            mass += mw * d1.T @ d1
            s = np.outer(d1[2], d1[1]) - np.outer(d1[1], d1[2])       # from Omega d1' . (e_x x d1)
            gyro += speed * mw * (s - s.T)
            stiff -= speed**2 * mw * (np.outer(d1[1], d1[1]) + np.outer(d1[2], d1[2]))
            # - Omega^2 mu r e_r . d2 : rigid rotation and rotation x elastic
            rot = np.zeros((n, n))
            rot[3:6, 3:6] = 0.5 * r * (np.outer(e_r, e_r) - np.eye(3))
            phi_x, phi_t = np.r_[np.zeros(3), e_x, np.zeros(n - 6)], np.r_[np.zeros(3), e_t, np.zeros(n - 6)]
            v_row, w_row = np.zeros(n), np.zeros(n)
            v_row[blk], w_row[blk] = rows["v"], rows["w"]
            rot += 0.5 * (np.outer(phi_t, w_row) + np.outer(w_row, phi_t) - np.outer(phi_x, v_row)
                          - np.outer(v_row, phi_x))
            stiff -= speed**2 * mw * r * 2 * rot
            # elastic foreshortening: 1/2 Omega^2 int F(r) (v'^2 + w'^2)
            fw = speed**2 * wt * _outboard_first_moment(section, r)
            stiff[blk, blk] += fw * (np.outer(rows["dv"], rows["dv"]) + np.outer(rows["dw"], rows["dw"]))
    return mass, gyro, stiff


def harmonic_hub_model(array, orders, hub_mass, hub_stiff):
    """Orders sharing one hub: hub DOFs first, then each order's blade DOFs."""
    blocks = [array.superelement(k)[:2] for k in orders]
    n = 6 + sum(m.shape[0] - 6 for m, _ in blocks)
    mass, stiff = np.zeros((n, n)), np.zeros((n, n))
    mass[:6, :6], stiff[:6, :6] = hub_mass, hub_stiff
    start = 6
    for m, k in blocks:
        idx = np.concatenate([np.arange(6), start + np.arange(m.shape[0] - 6)])
        mass[np.ix_(idx, idx)] += m
        stiff[np.ix_(idx, idx)] += k
        start += m.shape[0] - 6
    return mass, stiff


def tapered_twisted_section():
    """Tapered blade, pre-twist 40 -> 25 deg, stations on element nodes of a 6-element mesh."""
    r = np.array([0.05, 0.05 + 0.2 / 3, 0.05 + 0.4 / 3, 0.25])
    mu = np.array([3.0, 2.4, 1.5, 0.9])
    return BladeSection(r=r, mu=mu, EA=2e7 * mu, D1=np.array([2e4, 1.4e4, 8e3, 3e3]),
                        D2=np.array([300.0, 150.0, 70.0, 20.0]), psi=np.radians(np.linspace(40, 25, 4)))


def uniform_beam(L=0.2, r_hub=0.05, psi=0.0):
    """The V1 steel strip 50 x 5 mm: (section, E, rho, L)."""
    E, rho, b, h = 2e11, 7800.0, 0.05, 0.005
    sec = BladeSection.uniform(r_hub, r_hub + L, rho * b * h, E * b * h, E * h * b**3 / 12, E * b * h**3 / 12, psi)
    return sec, E, rho, L


def select(names, field):
    return np.array([i for i, n in enumerate(names) if n.split(":")[1].startswith(field + "@")
                     or n.split(":")[1].startswith("d" + field + "@")])


# ----------------------------------------------------------------------------
# V1, V2: untwisted and constant-twist uniform cantilever
# ----------------------------------------------------------------------------

def test_v1_uniform_cantilever_closed_form():
    sec, E, rho, L = uniform_beam()
    mass, stiff, names = BladeArray(5, sec, 16).superelement(0)
    names = names[6:]
    mass, stiff = mass[6:, 6:], stiff[6:, 6:]
    mu = sec.mu[0]
    for field, rigidity in (("w", sec.D2[0]), ("v", sec.D1[0])):
        idx = select(names, field)
        f = natural_frequencies(mass[np.ix_(idx, idx)], stiff[np.ix_(idx, idx)])[:3]
        exact = BETA_L**2 / (2 * np.pi * L**2) * np.sqrt(rigidity / mu)
        assert np.all(np.abs(f / exact - 1) < 1e-4), (field, f, exact)
    assert abs(exact[0] / 10 / 102.2487 - 1) < 1e-6       # the note's analytic example value

    idx = select(names, "u")
    f_axial = natural_frequencies(mass[np.ix_(idx, idx)], stiff[np.ix_(idx, idx)])[:3]
    c = np.sqrt(E / rho)
    exact = (2 * np.arange(1, 4) - 1) / (4 * L) * c
    # linear rod elements: dispersion error (k h)^2 / 24, 4e-4 for mode 1 with 16 elements
    assert abs(f_axial[0] / exact[0] - 1) < 5e-4
    # exact discrete solution of a fixed-free chain of consistent-mass linear elements
    h, n_el = L / 16, 16
    phi = (2 * np.arange(1, 4) - 1) * np.pi / (2 * n_el)
    discrete = np.sqrt(6 * c**2 / h**2 * (1 - np.cos(phi)) / (2 + np.cos(phi))) / (2 * np.pi)
    np.testing.assert_allclose(f_axial, discrete, rtol=1e-9)

    # no coupling between u, v and w without pre-twist
    iu, iv, iw = select(names, "u"), select(names, "v"), select(names, "w")
    assert np.abs(stiff[np.ix_(iv, iw)]).max() == 0 and np.abs(mass[np.ix_(iu, iv)]).max() == 0


def test_v2_constant_twist_keeps_the_spectrum():
    f0 = BladeArray(5, uniform_beam()[0], 8).hub_clamped_frequencies(0, 12)
    f30 = BladeArray(5, uniform_beam(psi=np.radians(30))[0], 8).hub_clamped_frequencies(0, 12)
    np.testing.assert_allclose(f30, f0, rtol=1e-8)


# ----------------------------------------------------------------------------
# V3: linearly pre-twisted uniform beam against the ODE table of the note
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("ratio, twist_deg, expected", [
    (100, 0, [3.51602, 22.0345, 35.1602, 61.697]),
    (100, 45, [3.54106, 16.9433, 44.5982, 59.467]),
    (100, 90, [3.61406, 12.1517, 46.3211, 68.553]),
    (25, 30, [3.52686, 15.4444, 25.1402, 59.338]),
])
def test_v3_pretwisted_beam(ratio, twist_deg, expected):
    r, one = np.array([0.0, 1.0]), np.ones(2)
    sec = BladeSection(r, one, 1e8 * one, ratio * one, one, np.radians(twist_deg) * r)
    lam = 2 * np.pi * BladeArray(3, sec, 32).hub_clamped_frequencies(0, 4)
    np.testing.assert_allclose(lam, expected, rtol=2e-4)


# ----------------------------------------------------------------------------
# V4: harmonic invariance with the hub clamped
# ----------------------------------------------------------------------------

def test_v4_orders_give_the_single_blade_spectrum():
    sec = tapered_twisted_section()
    array = BladeArray(5, sec, 6)
    single = natural_frequencies(*single_blade(sec, 6))
    n = single.size
    np.testing.assert_allclose(array.hub_clamped_frequencies(0, n), single, rtol=1e-8)
    for order in (1, 2):
        f = array.hub_clamped_frequencies(order, 2 * n)
        np.testing.assert_allclose(f, np.repeat(single, 2), rtol=1e-8)


def test_v4_even_blade_count_order_half():
    sec = tapered_twisted_section()
    array = BladeArray(4, sec, 6)
    assert array.patterns(2) == ("c",) and array.pattern_factor(2) == 4
    single = natural_frequencies(*single_blade(sec, 6))
    np.testing.assert_allclose(array.hub_clamped_frequencies(2, single.size), single, rtol=1e-8)


# ----------------------------------------------------------------------------
# V5: brute-force equivalence with an explicit N-blade model on a sprung hub
# ----------------------------------------------------------------------------

def sprung_hub(rng):
    """A hub mass/inertia and a full positive-definite 6x6 ground spring."""
    hub_mass = np.diag([4.0, 4.0, 4.0, 0.02, 0.012, 0.014])
    q, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    scale = np.diag([1, 1, 1, 0.1, 0.1, 0.1])
    hub_stiff = scale @ q @ np.diag([2e6, 5e6, 9e6, 1.5e7, 3e7, 6e7]) @ q.T @ scale
    return hub_mass, hub_stiff


@pytest.mark.parametrize("n_blades", [5, 4])
def test_v5_explicit_blades_on_sprung_hub(n_blades):
    rng = np.random.default_rng(7)
    sec, n_el = tapered_twisted_section(), 6
    hub_mass, hub_stiff = sprung_hub(rng)

    m_exp, k_exp = explicit_array(n_blades, sec, n_el)
    m_exp[:6, :6] += hub_mass
    k_exp[:6, :6] += hub_stiff
    f_exp = natural_frequencies(m_exp, k_exp)

    array = BladeArray(n_blades, sec, n_el)
    f_harm = [natural_frequencies(*harmonic_hub_model(array, (0, 1), hub_mass, hub_stiff))]
    for order in range(2, n_blades // 2 + 1):
        f_harm.append(array.hub_clamped_frequencies(order, len(array.patterns(order)) * array.n_blade_dofs))
    f_harm = np.sort(np.concatenate(f_harm))

    assert f_harm.size == f_exp.size
    rel = np.abs(f_harm - f_exp) / f_exp
    assert rel.max() < 1e-6, rel.max()
    # the hub takes part: the lowest modes differ from the hub-clamped blade modes
    assert abs(f_exp[0] - array.hub_clamped_frequencies(0, 1)[0]) > 1e-3 * f_exp[0]


# ----------------------------------------------------------------------------
# V6: mass and rigid-body checks
# ----------------------------------------------------------------------------

def test_v6_hub_masses():
    sec = tapered_twisted_section()
    n_blades = 5
    array = BladeArray(n_blades, sec, 6)
    # piecewise-linear mu: exact integrals by Simpson's rule on each station interval
    m_b, j_b = 0.0, 0.0
    for a, b, ma, mb in zip(sec.r[:-1], sec.r[1:], sec.mu[:-1], sec.mu[1:], strict=True):
        mid, mm = 0.5 * (a + b), 0.5 * (ma + mb)
        m_b += (b - a) * (ma + 4 * mm + mb) / 6
        j_b += (b - a) * (ma * a**2 + 4 * mm * mid**2 + mb * b**2) / 6
    assert array.blade_mass() == pytest.approx(m_b, rel=1e-12)
    assert array.polar_moment() == pytest.approx(n_blades * j_b, rel=1e-12)

    m0 = array.superelement(0)[0][:6, :6]
    m1 = array.superelement(1)[0][:6, :6]
    np.testing.assert_allclose(np.diag(m0), [n_blades * m_b, 0, 0, n_blades * j_b, 0, 0], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(np.diag(m1), [0, n_blades * m_b, n_blades * m_b, 0, n_blades * j_b / 2,
                                             n_blades * j_b / 2], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(m0 - np.diag(np.diag(m0)), 0, atol=1e-15)
    np.testing.assert_allclose(m1 - np.diag(np.diag(m1)), 0, atol=1e-15)
    # whole array on one hub: counted once per DOF, equal to the explicit model
    total = m0 + m1
    m_exp = explicit_array(n_blades, sec, 6)[0][:6, :6]
    np.testing.assert_allclose(total, m_exp, rtol=1e-10, atol=1e-14)


def test_v6_free_hub_has_six_rigid_modes():
    array = BladeArray(5, tapered_twisted_section(), 6)
    mass, stiff = harmonic_hub_model(array, (0, 1, 2), np.zeros((6, 6)), np.zeros((6, 6)))
    f = natural_frequencies(mass, stiff)
    assert np.all(f[:6] < 1e-6 * f[6])
    assert f[6] > 1.0


# ----------------------------------------------------------------------------
# V7: matrix properties
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("order", [0, 1, 2])
def test_v7_symmetry_and_definiteness(order):
    array = BladeArray(5, tapered_twisted_section(), 6)
    mass, stiff, names = array.superelement(order)
    assert len(names) == mass.shape[0] == stiff.shape[0]
    assert tuple(names[:6]) == HUB_DOFS
    assert np.array_equal(mass, mass.T) and np.array_equal(stiff, stiff.T)
    coupled = {0: [0, 3], 1: [1, 2, 4, 5], 2: []}[order]     # hub DOFs the order moves
    keep = np.r_[coupled, 6:mass.shape[0]].astype(int)
    linalg.cholesky(mass[np.ix_(keep, keep)])
    other = np.setdiff1d(np.arange(6), coupled)
    np.testing.assert_array_equal(mass[other], 0.0)
    scale = np.abs(stiff).max()
    assert np.linalg.eigvalsh(stiff).min() > -1e-10 * scale
    np.testing.assert_array_equal(stiff[:6], 0.0)     # rigid hub motion costs no strain energy


def test_names():
    array = BladeArray(5, blade_from_table3(), 10)
    names = array.superelement(1)[2]
    assert names[6] == "k1c:u@0.0909"
    assert names[6 + 50] == "k1s:u@0.0909"
    assert names[-1] == "k1s:dw@0.2790"
    assert len(names) == 6 + 2 * 5 * 10


# ----------------------------------------------------------------------------
# the Table 3 blade (note section 6)
# ----------------------------------------------------------------------------

def test_table3_blade():
    array = BladeArray(5, blade_from_table3(), 10)
    f = array.hub_clamped_frequencies(0, 3)
    assert abs(f[0] / 217.9 - 1) < 0.06                              # paper, Table 4
    np.testing.assert_allclose(f, [219.06, 721.27, 1558.29], rtol=2e-3)  # note, V8 (10 elements)
    assert array.blade_mass() == pytest.approx(0.843, rel=2e-3)
    assert array.polar_moment() == pytest.approx(0.0976, rel=2e-3)
    sec = array.section
    assert sec.psi[0] - sec.psi[-1] == pytest.approx(np.radians(19.5), abs=np.radians(0.1))
    # station table of the note, r = 0.1116 m: A = 819.0 mm^2, I_flat = 2897.9 mm^4
    props = sec.at(0.4 * 0.279)
    assert props["mu"] / 7590 == pytest.approx(819.0e-6, rel=2e-3)
    assert props["D2"] / 1.86e11 == pytest.approx(2897.9e-12, rel=2e-3)


# ----------------------------------------------------------------------------
# rotation (V9)
# ----------------------------------------------------------------------------

# first flap mode of a uniform rotating cantilever, lambda = omega sqrt(mu L^4 / D) against
# spin Omega sqrt(mu L^4 / D): classic tabulated values (e.g. Wright et al. 1982)
ROTATING_FLAP = {0: 3.5160, 1: 3.6816, 2: 4.1373, 3: 4.7973, 4: 5.5850, 5: 6.4495, 6: 7.3604,
                 8: 9.2568, 10: 11.2023, 12: 13.1702}


def test_v9_rotating_cantilever_flap():
    """Uniform cantilever on the axis (hub radius 0), stiff in plane."""
    r, one = np.array([0.0, 1.0]), np.ones(2)
    array = BladeArray(3, BladeSection(r, one, 1e9 * one, 1e4 * one, one, 0 * r), 14)
    for spin, expected in ROTATING_FLAP.items():
        lam = 2 * np.pi * array.hub_clamped_frequencies(0, 1, speed=spin)[0]
        assert lam == pytest.approx(expected, abs=2e-4), spin


def test_v9_order1_inertial_pattern_shift():
    array = BladeArray(5, tapered_twisted_section(), 3)
    speed = 2 * np.pi * 20.0
    f0 = array.hub_clamped_frequencies(0, 8, speed=speed)
    f1 = array.hub_clamped_frequencies(1, 10, speed=speed)
    shifted = np.sort(np.concatenate([f0 - 20.0, f0 + 20.0]))[:10]
    np.testing.assert_allclose(f1, shifted, rtol=1e-7)


def test_v9_rigid_array_gyroscopic_tilt_and_lateral():
    sec0 = tapered_twisted_section()
    # blades 1e6 times stiffer: blade modes ~ 1e5 Hz, flexibility error ~ (f / f_blade)^2 < 1e-7
    stiff_blades = BladeSection(sec0.r, sec0.mu, 1e6 * sec0.EA, 1e6 * sec0.D1, 1e6 * sec0.D2, sec0.psi)
    array = BladeArray(5, stiff_blades, 4)
    j_p = array.polar_moment()
    j_d, m_tot = j_p / 2, 5 * array.blade_mass()
    k_t, k_l = 400.0, 2e5
    hub_k = np.diag([0, k_l, k_l, 0, k_t, k_t])
    for speed in (0.0, 150.0):
        mass, stiff, _ = array.superelement(1, speed)
        gyro = array.gyroscopic(1, speed)
        assert np.array_equal(gyro, -gyro.T)
        stiff = stiff.copy()
        stiff[:6, :6] += hub_k
        keep = np.r_[1, 2, 4, 5, 6:mass.shape[0]]
        f = gyroscopic_frequencies(mass[np.ix_(keep, keep)], gyro[np.ix_(keep, keep)],
                                   stiff[np.ix_(keep, keep)])[:4]
        root = np.sqrt((j_p * speed)**2 + 4 * j_d * k_t)
        tilt = np.array([(root - j_p * speed) / (2 * j_d), (root + j_p * speed) / (2 * j_d)]) / (2 * np.pi)
        lateral = np.sqrt(k_l / m_tot) / (2 * np.pi)
        np.testing.assert_allclose(f, np.sort(np.r_[tilt, lateral, lateral]), rtol=1e-6)
        if speed:
            assert gyro[4, 5] == pytest.approx(j_p * speed, rel=1e-10)


def test_rotation_keeps_rigid_body_and_symmetry():
    array = BladeArray(5, tapered_twisted_section(), 3)
    for order in (0, 1, 2):
        mass, stiff, _ = array.superelement(order, speed=100.0)
        gyro = array.gyroscopic(order, 100.0)
        assert np.array_equal(stiff, stiff.T)
        np.testing.assert_allclose(gyro, -gyro.T, atol=0)
        np.testing.assert_allclose(stiff[:6], 0.0, atol=1e-9 * np.abs(stiff).max())


# ----------------------------------------------------------------------------
# input checking
# ----------------------------------------------------------------------------

def test_bad_inputs():
    sec = tapered_twisted_section()
    with pytest.raises(ValueError):
        BladeArray(1, sec)
    with pytest.raises(ValueError):
        BladeArray(5, sec).superelement(3)
    with pytest.raises(ValueError):
        BladeArray(2, sec).gyroscopic(1, 10.0)
    with pytest.raises(ValueError):
        BladeSection(np.array([0.1, 0.05]), np.ones(2), np.ones(2), np.ones(2), np.ones(2), np.zeros(2))
    with pytest.raises(ValueError):
        BladeSection(np.array([0.05, 0.1]), np.ones(3), np.ones(2), np.ones(2), np.ones(2), np.zeros(2))


def _match_shifted(f_inertial, f_rotating, shift):
    """Pair every inertial frequency with one rotating-frame frequency shifted by +-shift.

    Returns the largest relative mismatch.
    """
    free = list(f_rotating)
    worst = 0.0
    for f in f_inertial:
        cands = [(min(abs(abs(w + shift) - f), abs(abs(w - shift) - f)), i) for i, w in enumerate(free)]
        err, i = min(cands)
        worst = max(worst, err / f)
        free.pop(i)
    return worst


def _remove_matching(values, subset, rtol):
    values = list(values)
    for f in subset:
        i = int(np.argmin(np.abs(np.array(values) - f)))
        assert abs(values[i] - f) < rtol * f, (f, values[i])
        values.pop(i)
    return np.array(values)


def test_v9_rotating_explicit_model_on_isotropic_hub():
    """Spinning array on an axisymmetric spring hub: harmonic model vs explicit rotating-frame model.

    Orders 0 and >= 2 of the harmonic model are blade-fixed, so they equal the rotating-frame
    frequencies; order 1 has inertial hub DOFs, so each of its frequencies is a rotating-frame
    frequency shifted by +- the spin frequency.
    """
    n_blades, n_el = 5, 3                             # stations on element nodes
    sec = tapered_twisted_section()
    speed = 2 * np.pi * 35.0
    k_axial, k_lat, k_tor, k_tilt, k_cross = 3e6, 5e6, 4e4, 6e4, 1.5e5
    support = np.zeros((6, 6))
    support[np.diag_indices(6)] = [k_axial, k_lat, k_lat, k_tor, k_tilt, k_tilt]
    support[1, 5] = support[5, 1] = k_cross          # axisymmetric: u_y-theta_z and u_z-theta_y
    support[2, 4] = support[4, 2] = -k_cross

    m_e, g_e, k_e = explicit_rotating_array(n_blades, sec, n_el, speed)
    k_e[:6, :6] += support
    f_rot = gyroscopic_frequencies(m_e, g_e, k_e)

    array = BladeArray(n_blades, sec, n_el)
    spectra = {}
    for order, hub in ((0, [0, 3]), (1, [1, 2, 4, 5])):
        mass, stiff, _ = array.superelement(order, speed)
        stiff = stiff.copy()
        stiff[:6, :6] += support
        keep = np.r_[hub, 6:mass.shape[0]].astype(int)
        gyro = array.gyroscopic(order, speed)
        spectra[order] = gyroscopic_frequencies(mass[np.ix_(keep, keep)], gyro[np.ix_(keep, keep)],
                                                stiff[np.ix_(keep, keep)])
    f2 = array.hub_clamped_frequencies(2, 2 * array.n_blade_dofs, speed=speed)

    rest = _remove_matching(f_rot, np.concatenate([spectra[0], f2]), rtol=1e-7)
    assert rest.size == spectra[1].size
    assert _match_shifted(spectra[1], rest, speed / (2 * np.pi)) < 1e-7
