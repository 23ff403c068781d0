"""Blade torsion in the harmonic blade-array element (hybridfbsm.fe.blade, torsion=True).

Truths that do not come from the harmonic element:

* closed forms: the St-Venant torsion rod, and the extension-twist problem of a
  uniformly pre-twisted rod (constant coefficients, so its modes are the rod's
  sines times the eigenvectors of a 2 x 2 wave-speed problem);
* an independent Rayleigh-Ritz solution (Legendre polynomials) of a linearly
  pre-twisted beam with all torsion couplings;
* an explicit model: N separate pre-twisted blades as 3-D beams with torsion,
  6 DOFs per node in GLOBAL axes (translations and rotations), each root node
  tied to a rigid hub by a rigid link, the hub on springs. Its spectrum and hub
  FRFs must equal the harmonic orders' (docs/shaft_model.md section 6.5).

The explicit beams use the element's beam theory (Euler-Bernoulli bending,
i.e. shear-rigid 3-D beams without bending rotary inertia, St-Venant torsion
with the pre-twist couplings), so the comparison checks the harmonic
decomposition, the hub kinematics and every coupling sign and factor.
"""
from pathlib import Path

import numpy as np
import pytest
from scipy import linalg

from hybridfbsm import shaftline
from hybridfbsm.errors import ConfigError
from hybridfbsm.fe.blade import BladeArray, BladeSection, blade_from_table3, natural_frequencies

FIELDS = ("mu", "EA", "D1", "D2", "psi", "GJ", "rho_Ip", "E_Ip", "E_B", "E_Q1", "E_Q2")


# ----------------------------------------------------------------------------
# the explicit model
# ----------------------------------------------------------------------------

def _shape_rows(xi, length):
    """Rows on the 12 local element DOFs [u, v, v', w, w', phi] x 2 nodes at one point.

    Returns a dict of 12-vectors: u, du, v, ddv, w, ddw, phi, dphi.
    """
    h = np.array([1 - 3 * xi**2 + 2 * xi**3, length * (xi - 2 * xi**2 + xi**3),
                  3 * xi**2 - 2 * xi**3, length * (xi**3 - xi**2)])
    d2 = np.array([-6 + 12 * xi, length * (-4 + 6 * xi), 6 - 12 * xi, length * (6 * xi - 2)]) / length**2
    lin, dlin = np.array([1 - xi, xi]), np.array([-1.0, 1.0]) / length
    rows = {k: np.zeros(12) for k in ("u", "du", "v", "ddv", "w", "ddw", "phi", "dphi")}
    for side in (0, 1):
        b = 6 * side
        rows["u"][b], rows["du"][b] = lin[side], dlin[side]
        rows["phi"][b + 5], rows["dphi"][b + 5] = lin[side], dlin[side]
        for off, name in ((1, "v"), (3, "w")):
            rows[name][b + off:b + off + 2] = h[2 * side:2 * side + 2]
            rows["dd" + name][b + off:b + off + 2] = d2[2 * side:2 * side + 2]
    return rows


def beam_element(section, a, b, n_gauss=8):
    """(M, K) of one pre-twisted blade element on [a, b], local DOFs [u, v, v', w, w', phi] x 2.

    Energy density (docs/shaft_model.md section 6): mu (u^2 + v^2 + w^2) + rho_Ip phi^2 and
    E int eps^2 dA + GJ phi'^2 with eps = u' - a k1 - b k2 + psi' (a^2 + b^2) phi'.
    """
    x, w = np.polynomial.legendre.leggauss(n_gauss)
    length = b - a
    mass, stiff = np.zeros((12, 12)), np.zeros((12, 12))
    slope = (np.interp(b, section.r, section.psi) - np.interp(a, section.r, section.psi)) / length   # stations on nodes
    for xg, wg in zip(x, w, strict=True):
        r = a + 0.5 * length * (1 + xg)
        wt = 0.5 * length * wg
        g = {k: np.interp(r, section.r, getattr(section, k)) for k in FIELDS}
        s = _shape_rows((r - a) / length, length)
        mass += wt * (g["mu"] * sum(np.outer(s[k], s[k]) for k in "uvw") + g["rho_Ip"] * np.outer(s["phi"], s["phi"]))
        k1 = np.cos(g["psi"]) * s["ddv"] + np.sin(g["psi"]) * s["ddw"]
        k2 = -np.sin(g["psi"]) * s["ddv"] + np.cos(g["psi"]) * s["ddw"]
        strain = np.vstack([s["du"], k1, k2, slope * s["dphi"]])       # (u', k1, k2, psi' phi')
        # E int [1, -a, -b, rho^2]^T [1, -a, -b, rho^2] dA for principal centroidal axes
        moments = np.array([[g["EA"], 0, 0, g["E_Ip"]],
                            [0, g["D1"], 0, -g["E_Q1"]],
                            [0, 0, g["D2"], -g["E_Q2"]],
                            [g["E_Ip"], -g["E_Q1"], -g["E_Q2"], g["E_B"]]])
        stiff += wt * (strain.T @ moments @ strain + g["GJ"] * np.outer(s["dphi"], s["dphi"]))
    return mass, stiff


def _local_from_global(frame):
    """12 x 12 map of an element's global node DOFs to [u, v, v', w, w', phi] x 2.

    Global node DOFs: translation d and rotation vector Theta (x, y, z). Locally
    u = d.e_r, v = d.e_t, w = d.e_x, phi = Theta.e_r, v' = Theta.e_x, w' = -Theta.e_t.
    """
    e_r, e_t, e_x = frame
    node = np.zeros((6, 6))
    node[0, :3], node[1, :3], node[3, :3] = e_r, e_t, e_x
    node[2, 3:], node[4, 3:], node[5, 3:] = e_x, -e_t, e_r
    return linalg.block_diag(node, node)


def _rigid_link(point):
    """6 x 6 map of the hub DOFs to the DOFs of a node rigidly attached at ``point``."""
    link = np.eye(6)
    px, py, pz = point
    link[:3, 3:] = -np.array([[0, -pz, py], [pz, 0, -px], [-py, px, 0]])   # Theta x p = -[p]x Theta
    return link


def explicit_array(n_blades, section, n_elements):
    """(M, K) of N explicit blades on a 6-DOF hub: hub DOFs first, then 6 global DOFs per blade node.

    Root nodes are slaved to the hub by rigid links.
    """
    nodes = np.linspace(section.r[0], section.r[-1], n_elements + 1)
    per_blade = 6 * n_elements
    n = 6 + n_blades * per_blade
    mass, stiff = np.zeros((n, n)), np.zeros((n, n))
    e_x = np.array([1.0, 0.0, 0.0])
    for j in range(n_blades):
        theta = 2 * np.pi * j / n_blades
        e_r = np.array([0.0, np.cos(theta), np.sin(theta)])
        frame = (e_r, np.cross(e_x, e_r), e_x)
        to_local = _local_from_global(frame)
        for e in range(n_elements):
            m_e, k_e = beam_element(section, nodes[e], nodes[e + 1])
            gather = np.zeros((12, n))                   # element global node DOFs from model DOFs
            for side, node in ((0, e), (1, e + 1)):
                if node == 0:
                    gather[6 * side:6 * side + 6, :6] = _rigid_link(nodes[0] * e_r)
                else:
                    start = 6 + j * per_blade + 6 * (node - 1)
                    gather[6 * side:6 * side + 6, start:start + 6] = np.eye(6)
            t = to_local @ gather
            mass += t.T @ m_e @ t
            stiff += t.T @ k_e @ t
    return mass, stiff


def harmonic_hub_model(array, orders, hub_mass, hub_stiff):
    """Orders sharing one hub: hub DOFs first, then each order's blade DOFs."""
    blocks = [array.superelement(k)[:2] for k in orders]
    n = 6 + sum(m.shape[0] - 6 for m, _ in blocks)
    mass, stiff = np.zeros((n, n)), np.zeros((n, n))
    mass[:6, :6], stiff[:6, :6] = hub_mass, hub_stiff
    start = 6
    for m, k in blocks:
        idx = np.r_[np.arange(6), start + np.arange(m.shape[0] - 6)]
        mass[np.ix_(idx, idx)] += m
        stiff[np.ix_(idx, idx)] += k
        start += m.shape[0] - 6
    return mass, stiff


def table3_like_section(n_elements=6, tip_fraction=0.95):
    """The Table 3 blade (all torsion couplings) sampled on the element nodes of a coarse mesh."""
    full = blade_from_table3()
    r = np.linspace(full.r[0], tip_fraction * full.r[-1], n_elements + 1)
    props = full.at(r)
    return BladeSection(r=r, **{k: props[k] for k in FIELDS})


def sprung_hub(rng):
    """A hub mass/inertia and a full positive-definite 6x6 ground spring."""
    hub_mass = np.diag([4.0, 4.0, 4.0, 0.02, 0.012, 0.014])
    q, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    scale = np.diag([1, 1, 1, 0.1, 0.1, 0.1])
    return hub_mass, scale @ q @ np.diag([2e6, 5e6, 9e6, 1.5e7, 3e7, 6e7]) @ q.T @ scale


def _explicit_on_hub(n_blades, section, n_el, hub_mass, hub_stiff):
    m, k = explicit_array(n_blades, section, n_el)
    m[:6, :6] += hub_mass
    k[:6, :6] += hub_stiff
    return m, k


def torsion_share(mass, shape, is_phi):
    """Share of the blade kinetic energy in the torsion DOFs."""
    ke = shape * (mass @ shape)
    return ke[is_phi].sum() / ke[6:].sum()


# ----------------------------------------------------------------------------
# explicit N-blade model: spectrum and hub FRFs
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("n_blades", [5, 4])
def test_explicit_blades_spectrum(n_blades):
    rng = np.random.default_rng(3)
    sec, n_el = table3_like_section(), 6
    hub_mass, hub_stiff = sprung_hub(rng)
    m_e, k_e = _explicit_on_hub(n_blades, sec, n_el, hub_mass, hub_stiff)
    f_exp = natural_frequencies(m_e, k_e)

    array = BladeArray(n_blades, sec, n_el, torsion=True)
    spectra = {"hub": natural_frequencies(*harmonic_hub_model(array, (0, 1), hub_mass, hub_stiff))}
    for order in range(2, n_blades // 2 + 1):
        spectra[order] = array.hub_clamped_frequencies(order, len(array.patterns(order)) * array.n_blade_dofs)
    f_harm = np.sort(np.concatenate(list(spectra.values())))
    assert f_harm.size == f_exp.size
    rel = np.abs(f_harm - f_exp) / f_exp
    assert rel.max() < 1e-6, rel.max()

    # the comparison covers bending, torsion and coupled blade modes
    mass, stiff = harmonic_hub_model(array, (0, 1), hub_mass, hub_stiff)
    names = sum((array.superelement(k)[2][6:] for k in (0, 1)), [])
    is_phi = np.r_[np.zeros(6, bool), [":phi@" in x for x in names]]
    _, shapes = linalg.eigh(stiff, mass)
    shares = np.array([torsion_share(mass, shapes[:, i], is_phi) for i in range(30)])
    assert (shares < 0.2).any() and (shares > 0.8).any() and ((shares > 0.2) & (shares < 0.8)).any()


def test_explicit_blades_hub_frfs():
    rng = np.random.default_rng(11)
    n_blades, sec, n_el = 5, table3_like_section(), 6
    hub_mass, hub_stiff = sprung_hub(rng)
    eta = 0.02
    m_e, k_e = _explicit_on_hub(n_blades, sec, n_el, hub_mass, hub_stiff)
    m_h, k_h = harmonic_hub_model(BladeArray(n_blades, sec, n_el, torsion=True), (0, 1), hub_mass, hub_stiff)
    omega2 = (2 * np.pi * np.linspace(20.0, 3000.0, 600))**2

    def hub_receptance(mass, stiff):
        # (1 + i eta) K - w^2 M is diagonalised by the undamped modes: exact, and one eigh per model
        scale = 1.0 / np.sqrt(np.diag(mass))          # unit mass diagonal: accurate low modes
        lam, phi = linalg.eigh(scale[:, None] * stiff * scale, scale[:, None] * mass * scale)
        hub = scale[:6, None] * phi[:6]
        return np.einsum("im,fm,jm->fij", hub, 1.0 / ((1 + 1j * eta) * lam[None, :] - omega2[:, None]), hub)

    h_e, h_h = hub_receptance(m_e, k_e), hub_receptance(m_h, k_h)
    direct = linalg.solve((1 + 1j * eta) * k_e - omega2[100] * m_e, np.eye(m_e.shape[0])[:, :6])[:6]
    np.testing.assert_allclose(h_e[100], direct, rtol=1e-8, atol=1e-10 * np.abs(direct).max())
    worst = np.max(np.linalg.norm(h_h - h_e, axis=(1, 2)) / np.linalg.norm(h_e, axis=(1, 2)))
    assert worst < 1e-6, worst


def test_rigid_array_inertia_matches_explicit():
    """Hub blocks of orders 0 + 1 equal the explicit rigid-array mass (section polar inertia in the tilts)."""
    sec = table3_like_section()
    array = BladeArray(5, sec, 6, torsion=True)
    total = array.superelement(0)[0][:6, :6] + array.superelement(1)[0][:6, :6]
    mass = explicit_array(5, sec, 6)[0]
    rigid = np.zeros((mass.shape[0], 6))               # every node follows the hub rigidly
    rigid[:6] = np.eye(6)
    nodes = np.linspace(sec.r[0], sec.r[-1], 7)[1:]
    for j in range(5):
        e_r = np.array([0.0, np.cos(2 * np.pi * j / 5), np.sin(2 * np.pi * j / 5)])
        for i, radius in enumerate(nodes):
            start = 6 + j * 36 + 6 * i
            rigid[start:start + 6] = _rigid_link(radius * e_r)
    explicit = rigid.T @ mass @ rigid
    np.testing.assert_allclose(total, explicit, rtol=1e-10, atol=1e-14)
    assert total[4, 4] == pytest.approx(array.diametral_moment(), rel=1e-10)
    assert total[3, 3] == pytest.approx(array.polar_moment(), rel=1e-10)
    assert array.diametral_moment() > 0.5 * array.polar_moment()


# ----------------------------------------------------------------------------
# closed forms and an independent Ritz solution
# ----------------------------------------------------------------------------

def test_st_venant_rod_closed_form():
    """Untwisted uniform blade: torsion decouples; consistent linear rod elements, exact discrete solution."""
    L, n_el, gj, rho_ip = 0.2, 16, 40.0, 2e-4
    sec = BladeSection.uniform(0.05, 0.05 + L, 2.0, 4e7, 5e4, 30.0, GJ=gj, rho_Ip=rho_ip, E_Ip=1.0, E_B=1.0)
    array = BladeArray(5, sec, n_el, torsion=True)
    mass, stiff, names = array.superelement(0)
    idx = np.array([i for i, x in enumerate(names) if ":phi@" in x])
    others = np.setdiff1d(np.arange(6, len(names)), idx)
    assert np.abs(stiff[np.ix_(idx, others)]).max() == 0 and np.abs(mass[np.ix_(idx, others)]).max() == 0
    f = natural_frequencies(mass[np.ix_(idx, idx)], stiff[np.ix_(idx, idx)])[:3]
    c, h = np.sqrt(gj / rho_ip), L / n_el
    phase = (2 * np.arange(1, 4) - 1) * np.pi / (2 * n_el)
    discrete = np.sqrt(6 * c**2 / h**2 * (1 - np.cos(phase)) / (2 + np.cos(phase))) / (2 * np.pi)
    np.testing.assert_allclose(f, discrete, rtol=1e-9)
    exact = (2 * np.arange(1, 4) - 1) / (4 * L) * c
    assert abs(f[0] / exact[0] - 1) < 5e-4


def test_extension_twist_closed_form():
    """Uniformly pre-twisted rod, symmetric section: u and phi couple through psi' E_Ip only.

    Modes: sin((2n-1) pi s / 2L) times the eigenvectors of K_s x = c^2 M_s x with
    K_s = [[EA, k E_Ip], [k E_Ip, GJ + k^2 E_B]] and M_s = diag(mu, rho_Ip).
    """
    L, n_el, k = 0.2, 16, 2.0                 # twist rate (rad/m)
    mu, ea, gj, rho_ip, e_ip, e_b = 3.0, 6e8, 60.0, 3e-4, 1.2e3, 4.0
    r = np.array([0.05, 0.05 + L])
    one = np.ones(2)
    sec = BladeSection(r, mu * one, ea * one, 1e6 * one, 1e6 * one, k * (r - r[0]), GJ=gj * one,
                       rho_Ip=rho_ip * one, E_Ip=e_ip * one, E_B=e_b * one)
    k_s = np.array([[ea, k * e_ip], [k * e_ip, gj + k**2 * e_b]])
    speeds = np.sqrt(linalg.eigh(k_s, np.diag([mu, rho_ip]), eigvals_only=True))
    h = L / n_el
    phase = (2 * np.arange(1, 5) - 1) * np.pi / (2 * n_el)
    chain = np.sqrt(6 / h**2 * (1 - np.cos(phase)) / (2 + np.cos(phase))) / (2 * np.pi)   # unit wave speed
    expected = np.sort(np.outer(speeds, chain).ravel())[:4]
    mass, stiff, names = BladeArray(5, sec, n_el, torsion=True).superelement(0)
    idx = np.array([i for i, x in enumerate(names) if ":phi@" in x or ":u@" in x])
    f = natural_frequencies(mass[np.ix_(idx, idx)], stiff[np.ix_(idx, idx)])
    np.testing.assert_allclose(f[:4], expected, rtol=1e-9)
    assert abs(speeds[0] / np.sqrt(gj / rho_ip) - 1) > 0.1          # the coupling matters here


def ritz_pretwisted(sec, n_poly=14, n_gauss=40):
    """Rayleigh-Ritz frequencies (Hz) of one clamped pre-twisted blade: Legendre bases.

    u, phi = s P_i(x); v, w = s^2 P_i(x), with s = r - r_h and x in [-1, 1] along the blade.
    Uses the same energy as the element (section 6 of docs/shaft_model.md), nothing of its code.
    """
    r_h, length = sec.r[0], sec.r[-1] - sec.r[0]
    xg, wg = np.polynomial.legendre.leggauss(n_gauss)
    s = 0.5 * length * (1 + xg)
    wt = 0.5 * length * wg
    leg = np.polynomial.legendre
    p = np.array([leg.legval(xg, np.eye(n_poly)[i]) for i in range(n_poly)])          # (n, pts)
    dp = np.array([leg.legval(xg, leg.legder(np.eye(n_poly)[i])) for i in range(n_poly)]) * 2 / length
    ddp = np.array([leg.legval(xg, leg.legder(np.eye(n_poly)[i], 2)) for i in range(n_poly)]) * (2 / length)**2
    lin, dlin = s * p, p + s * dp
    quad, ddquad = s**2 * p, 2 * p + 4 * s * dp + s**2 * ddp
    z = np.zeros_like(p)
    fields = {"u": np.vstack([lin, z, z, z]), "du": np.vstack([dlin, z, z, z]),
              "v": np.vstack([z, quad, z, z]), "ddv": np.vstack([z, ddquad, z, z]),
              "w": np.vstack([z, z, quad, z]), "ddw": np.vstack([z, z, ddquad, z]),
              "phi": np.vstack([z, z, z, lin]), "dphi": np.vstack([z, z, z, dlin])}
    g = {k: np.interp(r_h + s, sec.r, getattr(sec, k)) for k in FIELDS}
    rate = (sec.psi[-1] - sec.psi[0]) / length                                        # linear twist
    c, sn = np.cos(g["psi"]), np.sin(g["psi"])
    k1, k2 = c * fields["ddv"] + sn * fields["ddw"], -sn * fields["ddv"] + c * fields["ddw"]
    eps = [fields["du"], k1, k2, rate * fields["dphi"]]
    coef = [[g["EA"], 0, 0, g["E_Ip"]], [0, g["D1"], 0, -g["E_Q1"]], [0, 0, g["D2"], -g["E_Q2"]],
            [g["E_Ip"], -g["E_Q1"], -g["E_Q2"], g["E_B"]]]
    stiff = (fields["dphi"] * g["GJ"] * wt) @ fields["dphi"].T
    for i in range(4):
        for j in range(4):
            if np.any(coef[i][j]):
                stiff += (eps[i] * (coef[i][j] * wt)) @ eps[j].T
    mass = sum((fields[k] * g["mu"] * wt) @ fields[k].T for k in "uvw")
    mass += (fields["phi"] * g["rho_Ip"] * wt) @ fields["phi"].T
    return natural_frequencies(mass, 0.5 * (stiff + stiff.T))


def test_pretwisted_coupled_beam_against_ritz():
    """Uniform strip, 60 deg linear twist, all couplings (E_Q1, E_Q2 non-zero): FE -> Ritz."""
    r = np.array([0.0, 0.25])
    one = np.ones(2)
    sec = BladeSection(r, 1.2 * one, 3e7 * one, 2e4 * one, 40.0 * one, np.radians(60) * r / 0.25,
                       GJ=150.0 * one, rho_Ip=2.5e-4 * one, E_Ip=600.0 * one, E_B=30.0 * one,
                       E_Q1=12.0 * one, E_Q2=-25.0 * one)
    ritz = ritz_pretwisted(sec)[:5]
    np.testing.assert_allclose(ritz, ritz_pretwisted(sec, n_poly=18)[:5], rtol=1e-8)   # Ritz converged
    coarse = BladeArray(3, sec, 32, torsion=True).hub_clamped_frequencies(0, 5)
    fe = BladeArray(3, sec, 64, torsion=True).hub_clamped_frequencies(0, 5)
    np.testing.assert_allclose(fe, ritz, rtol=6e-4)
    # linear torsion elements: the error falls as h^2 (more meshing meets round-off in this stiff strip)
    assert np.all(np.abs(fe / ritz - 1)[1:4] < 0.3 * np.abs(coarse / ritz - 1)[1:4])
    # the couplings move the spectrum (otherwise the test would not see them)
    plain = BladeArray(3, BladeSection(r, sec.mu, sec.EA, sec.D1, sec.D2, sec.psi, GJ=sec.GJ, rho_Ip=sec.rho_Ip),
                       64, torsion=True).hub_clamped_frequencies(0, 5)
    assert np.abs(plain / fe - 1).max() > 0.05


# ----------------------------------------------------------------------------
# properties, options and the Table 3 blade
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("order", [0, 1, 2])
def test_torsion_matrices(order):
    array = BladeArray(5, table3_like_section(), 6, torsion=True)
    mass, stiff, names = array.superelement(order)
    assert len(names) == mass.shape[0] == 6 + len(array.patterns(order)) * 36
    assert names[6 + 5] == f"k{order}c:phi@{array.nodes[1]:.4f}"
    assert np.array_equal(mass, mass.T) and np.array_equal(stiff, stiff.T)
    np.testing.assert_array_equal(stiff[:6], 0.0)
    assert np.linalg.eigvalsh(stiff).min() > -1e-10 * np.abs(stiff).max()
    coupled = {0: [0, 3], 1: [1, 2, 4, 5], 2: []}[order]
    keep = np.r_[coupled, 6:mass.shape[0]].astype(int)
    linalg.cholesky(mass[np.ix_(keep, keep)])


def test_torsion_off_is_the_bending_element():
    sec = table3_like_section()
    m0, k0, n0 = BladeArray(5, sec, 6).superelement(1)
    m1, k1, n1 = BladeArray(5, sec, 6, torsion=True).superelement(1)
    keep = [i for i, x in enumerate(n1) if ":phi@" not in x]
    assert [n1[i] for i in keep] == n0
    np.testing.assert_allclose(k1[np.ix_(keep, keep)], k0, rtol=0, atol=1e-9 * np.abs(k0).max())
    extra = np.zeros_like(m0)
    extra[4, 4] = extra[5, 5] = BladeArray(5, sec, 6, torsion=True).diametral_moment() - 0.5 * BladeArray(
        5, sec, 6).polar_moment()
    np.testing.assert_allclose(m1[np.ix_(keep, keep)], m0 + extra, rtol=1e-12, atol=1e-15)


def test_rotation_with_torsion_keeps_the_translational_spin_terms():
    """At speed the torsion element has the bending-only element's spin terms on u, v, w and none on phi."""
    sec = table3_like_section()
    with_t, without = BladeArray(5, sec, 3, torsion=True), BladeArray(5, sec, 3)
    for order in (0, 1):
        names_t = with_t.dof_names(order)
        keep = [i for i, n in enumerate(names_t) if not n.endswith(tuple(f"phi@{r:.4f}" for r in with_t.nodes))]
        phi = np.setdiff1d(np.arange(len(names_t)), keep)
        assert [names_t[i] for i in keep] == without.dof_names(order)
        spin_t = with_t.superelement(order, 40.0)[1] - with_t.superelement(order)[1]
        spin_0 = without.superelement(order, 40.0)[1] - without.superelement(order)[1]
        np.testing.assert_allclose(spin_t[np.ix_(keep, keep)], spin_0, rtol=1e-9, atol=1e-9 * abs(spin_0).max())
        gyro_t, gyro_0 = with_t.gyroscopic(order, 40.0), without.gyroscopic(order, 40.0)
        np.testing.assert_allclose(gyro_t[np.ix_(keep, keep)], gyro_0, rtol=1e-12, atol=1e-12 * abs(gyro_0).max())
        assert not np.any(gyro_t[phi]) and not np.any(spin_t[phi])


def test_table3_blade_with_torsion():
    """Regression of the study comparison reported in docs/shaft_model.md section 6.6."""
    sec = blade_from_table3()
    f = BladeArray(5, sec, 10, torsion=True).hub_clamped_frequencies(0, 3)
    np.testing.assert_allclose(f, [203.37, 639.71, 758.55], rtol=1e-3)
    # St-Venant torsion alone (no pre-twist couplings): the torsion mode lands near Table 4's 426.1 Hz
    plain = BladeSection(sec.r, sec.mu, sec.EA, sec.D1, sec.D2, sec.psi, GJ=sec.GJ, rho_Ip=sec.rho_Ip)
    f_sv = BladeArray(5, plain, 10, torsion=True).hub_clamped_frequencies(0, 3)
    np.testing.assert_allclose(f_sv, [219.06, 429.63, 721.23], rtol=1e-3)
    # thin-section torsion constant: J = 1/3 int t^3 = 16/105 c t^3 for a parabolic thickness
    props = sec.at(0.1395)
    chord, thick = 172.9e-3, 6.24e-3
    assert props["GJ"] == pytest.approx(1.86e11 / 2.6 * 16 / 105 * chord * thick**3, rel=5e-3)


# ----------------------------------------------------------------------------
# the [propeller] torsion option and the mode labels
# ----------------------------------------------------------------------------

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data" / "propeller_shaft.toml"


def _with_torsion(value):
    cfg = shaftline.load_config(SAMPLE)
    out = dict(cfg, propeller=dict(cfg["propeller"], torsion=value))
    out.pop("_source")
    return out


def test_config_option_and_blade_labels():
    on = shaftline.modes_rows(_with_torsion(True))
    off = shaftline.modes_rows(_with_torsion(False))
    blade_on = {r["table4_mode"]: r for r in on if r.get("table4_mode", "").endswith("blade")}
    blade_off = {r["table4_mode"]: r for r in off if r.get("table4_mode", "").endswith("blade")}
    # bending-only element: the values of issue 15 (222.4, 735.6, 1590.4 Hz), all flexural
    np.testing.assert_allclose([blade_off[k]["frequency_hz"] for k in ("1st blade", "2nd blade", "3rd blade")],
                               [222.4, 735.6, 1590.4], atol=0.05)
    assert {r["blade_kind"] for r in blade_off.values()} == {"bending"}
    # with torsion: docs/shaft_model.md section 6.6
    np.testing.assert_allclose([blade_on[k]["frequency_hz"] for k in ("1st blade", "2nd blade", "3rd blade")],
                               [207.0, 651.0, 762.4], atol=0.1)
    assert abs(blade_on["1st blade"]["frequency_hz"] / 217.9 - 1) < 0.06
    assert blade_on["1st blade"]["blade_kind"] == "bending"
    assert blade_on["2nd blade"]["blade_kind"] == blade_on["3rd blade"]["blade_kind"] == "coupled"
    assert all(0 <= r["blade_torsion_share"] <= 1 for r in on if r["label"] == "blade")


def test_config_option_must_be_boolean():
    with pytest.raises(ConfigError, match="propeller.torsion"):
        shaftline.build(_with_torsion("yes"))


# ----------------------------------------------------------------------------
# plate estimate of docs/shaft_model.md section 6.6 (what a beam leaves out)
# ----------------------------------------------------------------------------

def cantilever_plate(length, chord, thickness, E, rho, nu, n_span=10, n_chord=10, n_gauss=30):
    """Frequencies (Hz) of a flat Kirchhoff plate clamped along x = 0 (Ritz, Legendre products).

    ``thickness(xi, eta)`` with xi = x / length in [0, 1] and eta = 2 y / chord in [-1, 1].
    """
    leg = np.polynomial.legendre
    xg, wg = leg.leggauss(n_gauss)
    xi = 0.5 * (1 + xg)
    f = np.zeros((n_span, 3, n_gauss))
    for i in range(n_span):
        c = np.eye(n_span)[i]
        p, dp, ddp = (2.0**d * leg.legval(2 * xi - 1, leg.legder(c, d)) for d in range(3))
        f[i] = [xi**2 * p, 2 * xi * p + xi**2 * dp, 2 * p + 4 * xi * dp + xi**2 * ddp]
    g = np.array([[leg.legval(xg, leg.legder(np.eye(n_chord)[j], d)) for d in range(3)] for j in range(n_chord)])
    t = thickness(xi[:, None], xg[None, :])
    area = np.outer(0.5 * wg, wg) * length * chord / 2
    rigidity = E * t**3 / (12 * (1 - nu**2)) * area

    def field(a, b, scale):
        return (f[:, a][:, None, :, None] * g[:, b][None, :, None, :]).reshape(-1, n_gauss, n_gauss) * scale

    w = field(0, 0, 1.0)
    wxx, wyy, wxy = field(2, 0, length**-2), field(0, 2, 4 / chord**2), field(1, 1, 2 / (length * chord))

    def gram(a, b, weight):
        return np.einsum("ipq,jpq,pq->ij", a, b, weight)

    stiff = (gram(wxx, wxx, rigidity) + gram(wyy, wyy, rigidity) + nu * (gram(wxx, wyy, rigidity)
             + gram(wyy, wxx, rigidity)) + 2 * (1 - nu) * gram(wxy, wxy, rigidity))
    return np.sqrt(linalg.eigh(stiff, gram(w, w, rho * t * area), eigvals_only=True)) / (2 * np.pi)


def test_cantilever_plate_against_leissa():
    """Square CFFF plate, nu = 0.3: lambda = omega a^2 sqrt(rho h / D) = 3.4711, 8.5077, 21.2844,
    27.1999, 30.9551 (Leissa 1969, Vibration of Plates, NASA SP-160, cantilever square plate)."""
    E, rho, nu, h = 2e11, 7800.0, 0.3, 0.01
    f = cantilever_plate(1.0, 1.0, lambda x, y: h + 0 * x * y, E, rho, nu)[:5]
    lam = 2 * np.pi * f * np.sqrt(rho * h / (E * h**3 / (12 * (1 - nu**2))))
    np.testing.assert_allclose(lam, [3.4711, 8.5077, 21.2844, 27.1999, 30.9551], rtol=1e-3)


def test_plate_estimate_of_the_table3_blade():
    """Flat rectangle of the blade's span and mean chord, its thickness law, parabolic chordwise."""
    E, rho, nu, radius, r_hub, s_t = 1.86e11, 7590.0, 0.3, 0.279, 0.07, 0.52
    span, chord = radius - r_hub, 0.1494                # mean B-series chord over the span (m)

    def t_max(xi):
        return s_t * 2 * radius * (0.0326 - 0.037 * ((r_hub + xi * span) / radius - 0.2))

    f = cantilever_plate(span, chord, lambda xi, eta: t_max(xi) * (1 - eta**2), E, rho, nu)[:3]
    np.testing.assert_allclose(f, [182.8, 412.2, 572.3], rtol=2e-3)
    # the same rectangle as a beam (untwisted, symmetric parabolic section, St-Venant torsion)
    r = np.linspace(r_hub, radius, 161)
    t = t_max((r - r_hub) / span)
    beam = BladeSection(r, rho * 2 / 3 * chord * t, E * 2 / 3 * chord * t, E * chord**3 * t / 30,
                        E * 4 / 105 * chord * t**3, 0 * r, GJ=E / (2 * (1 + nu)) * 16 / 105 * chord * t**3,
                        rho_Ip=rho * (chord**3 * t / 30 + 4 / 105 * chord * t**3))
    fb = BladeArray(5, beam, 40, torsion=True).hub_clamped_frequencies(0, 3)
    np.testing.assert_allclose(fb, [178.4, 382.9, 573.2], rtol=2e-3)


# ----------------------------------------------------------------------------
# flexible hub, with the project's own 3-D beam element for the explicit blades
# ----------------------------------------------------------------------------

def test_explicit_project_beams_on_a_flexible_shaft():
    """Blades of hybridfbsm.fe.beam (shear and bending rotary inertia off, torsion on), constant pitch.

    The hub is the middle node of a 3-element Timoshenko shaft on end springs. Explicit: N blades
    of 6 beam_global elements each, oriented with local y along the chord p1, root nodes slaved
    to the hub node. Harmonic: the same shaft with the order-0 and order-1 superelements on the
    hub node, plus the hub-clamped order 2.
    """
    from hybridfbsm.fe.beam import Section, beam_global, circular_section

    E, rho, nu, psi, n_blades, n_el = 1.86e11, 7590.0, 0.3, np.radians(25.0), 5, 6
    c, t, r_h, r_t = 0.12, 0.006, 0.07, 0.25
    area, i_flat, i_edge = 2 / 3 * c * t, 4 / 105 * c * t**3, c**3 * t / 30
    j_t = 16 / 105 * c * t**3
    blade = Section(A=area, Iy=i_flat, Iz=i_edge, J=j_t, E=E, G=E / (2 * (1 + nu)), rho=rho, Ip=i_flat + i_edge)
    sec = BladeSection.uniform(r_h, r_t, rho * area, E * area, E * i_edge, E * i_flat, psi,
                               GJ=blade.G * j_t, rho_Ip=rho * (i_flat + i_edge))
    shaft = circular_section(0.07, 2.06e11, 7800.0, nu)
    shaft_x = np.array([-0.3, -0.1, 0.0, 0.25])         # hub = node 2
    n_shaft = 6 * shaft_x.size
    ground = np.diag([2e8, 3e7, 3e7, 1e5, 4e5, 4e5])

    def shaft_matrices(n):
        mass, stiff = np.zeros((n, n)), np.zeros((n, n))
        for e in range(shaft_x.size - 1):
            m, k, _ = beam_global([shaft_x[e], 0, 0], [shaft_x[e + 1], 0, 0], shaft)
            idx = np.arange(6 * e, 6 * e + 12)
            mass[np.ix_(idx, idx)] += m
            stiff[np.ix_(idx, idx)] += k
        for node in (0, shaft_x.size - 1):
            stiff[6 * node:6 * node + 6, 6 * node:6 * node + 6] += ground
        return mass, stiff

    hub = slice(12, 18)
    # explicit: shaft DOFs, then 6 global DOFs per blade node
    n = n_shaft + n_blades * n_el * 6
    m_e, k_e = shaft_matrices(n)
    nodes = np.linspace(r_h, r_t, n_el + 1)
    for j in range(n_blades):
        th = 2 * np.pi * j / n_blades
        e_r = np.array([0.0, np.cos(th), np.sin(th)])
        p1 = np.cos(psi) * np.cross([1.0, 0, 0], e_r) + np.sin(psi) * np.array([1.0, 0, 0])
        for e in range(n_el):
            m, k, _ = beam_global(nodes[e] * e_r, nodes[e + 1] * e_r, blade, ref=p1, shear=False,
                                  rotary_inertia=False)
            gather = np.zeros((12, n))
            for side, node in ((0, e), (1, e + 1)):
                if node == 0:
                    gather[0:6, hub] = _rigid_link(nodes[0] * e_r)
                else:
                    start = n_shaft + 6 * (j * n_el + node - 1)
                    gather[6 * side:6 * side + 6, start:start + 6] = np.eye(6)
            m_e += gather.T @ m @ gather
            k_e += gather.T @ k @ gather
    f_exp = natural_frequencies(m_e, k_e)

    array = BladeArray(n_blades, sec, n_el, torsion=True)
    blocks = [array.superelement(k)[:2] for k in (0, 1)]
    n_h = n_shaft + sum(b[0].shape[0] - 6 for b in blocks)
    m_h, k_h = shaft_matrices(n_h)
    start = n_shaft
    for m, k in blocks:
        idx = np.r_[np.arange(12, 18), start + np.arange(m.shape[0] - 6)]
        m_h[np.ix_(idx, idx)] += m
        k_h[np.ix_(idx, idx)] += k
        start += m.shape[0] - 6
    f_harm = np.sort(np.r_[natural_frequencies(m_h, k_h), array.hub_clamped_frequencies(2, 2 * array.n_blade_dofs)])
    assert f_harm.size == f_exp.size
    rel = np.abs(f_harm - f_exp) / f_exp
    assert rel.max() < 1e-6, rel.max()
    # the shaft is flexible in the band of the blade modes: its modes and the blades' mix
    assert f_exp[0] < array.hub_clamped_frequencies(0, 1)[0]
