"""Timoshenko beam element against closed-form beam theory.

Truths used: Euler-Bernoulli cantilever and free-free roots (beta_n L), the
fixed-free bar and shaft, the stepped-bar frequency equation, the
Timoshenko pinned-pinned frequency equation, Cowper's coefficients and the
textbook Hermite consistent mass.
"""
import numpy as np
import pytest
from scipy.optimize import brentq

from hybridfbsm.fe import ModelBuilder, circular_section, cowper_circular
from hybridfbsm.fe.beam import (
    beam_global,
    bending_plane,
    bending_plane_stiffness_by_quadrature,
    rotation_matrix,
    timoshenko_local,
)

E, RHO, NU = 2.06e11, 7800.0, 0.3
CANTILEVER = [1.8751040687, 4.6940911330, 7.8547574382]
FREE_FREE = [4.7300407449, 7.8532046241, 10.9956078380]
TOL = 0.005   # the 0.5 %


def beam_model(L, d, n, bc, shear=True, rotary=True, d_in=0.0, sections=None):
    s = circular_section(d, E, RHO, NU, d_in)
    a = ModelBuilder()
    for i in range(n + 1):
        a.add_node(i + 1, (L * i / n, 0.0, 0.0))
    for i in range(n):
        sec = s if sections is None else sections((i + 0.5) * L / n)
        a.add_beam(i + 1, i + 2, sec, shear=shear, rotary_inertia=rotary)
    if bc == "cantilever":
        a.fix(1)
    elif bc == "pinned":
        a.fix(1, [0, 1, 2, 3])
        a.fix(n + 1, [1, 2])
    return a.build(), s


def bending_freqs(model, n):
    """First n distinct bending frequencies (pairs y/z collapse)."""
    e = model.eigen()
    fr = model.energy_fractions(e.shapes)["bending"]
    f = e.freq_hz[(fr > 0.99) & (e.freq_hz > 0)]
    return f[::2][:n]   # each bending frequency twice (xy and xz)


def family_freq(model, cat, k=0):
    e = model.eigen()
    fr = model.energy_fractions(e.shapes)
    f = e.freq_hz[(fr.get(cat, 0) > 0.99) & (e.freq_hz > 0)]
    return f[k]


def eb_freq(beta_l, L, s):
    return beta_l**2 / (2 * np.pi * L**2) * np.sqrt(E * s.Iz / (RHO * s.A))


@pytest.mark.parametrize("bc, roots", [("cantilever", CANTILEVER), ("free", FREE_FREE)])
def test_euler_bernoulli_limit_matches_closed_form(bc, roots):
    L, d = 3.0, 0.07
    m, s = beam_model(L, d, 24, bc, shear=False, rotary=False)
    f = bending_freqs(m, 3)
    ref = np.array([eb_freq(b, L, s) for b in roots])
    assert np.all(np.abs(f / ref - 1) < 1e-4)


@pytest.mark.parametrize("bc, roots", [("cantilever", CANTILEVER), ("free", FREE_FREE)])
def test_slender_timoshenko_within_half_percent_of_closed_form(bc, roots):
    # L/d = 100: shear and rotary inertia change the 3rd mode by ~0.1 %
    L, d = 7.0, 0.07
    m, s = beam_model(L, d, 30, bc)
    f = bending_freqs(m, 3)
    ref = np.array([eb_freq(b, L, s) for b in roots])
    err = np.abs(f / ref - 1)
    assert np.all(err < TOL), err
    assert err[2] > err[0]   # Timoshenko sits below EB, more so for higher modes
    assert np.all(f < ref)


def test_free_free_beam_has_six_zero_modes():
    m, _ = beam_model(2.0, 0.07, 10, "free")
    e = m.eigen()
    assert e.n_rigid == 6
    assert np.all(e.freq_hz[:6] == 0) and e.freq_hz[6] > 1.0


def test_axial_and_torsion_fixed_free():
    L, d = 4.09, 0.07
    m, s = beam_model(L, d, 40, "cantilever")
    f_ax = family_freq(m, "axial")
    f_to = family_freq(m, "torsion")
    assert abs(f_ax / (np.sqrt(E / RHO) / (4 * L)) - 1) < TOL
    assert abs(f_to / (np.sqrt(s.G / RHO) / (4 * L)) - 1) < TOL
    # second axial: 3 c / 4L
    assert abs(family_freq(m, "axial", 1) / (3 * np.sqrt(E / RHO) / (4 * L)) - 1) < TOL


def test_axial_free_free_and_stepped_bar():
    # free-free: n c / 2L
    L = 2.0
    m, _ = beam_model(L, 0.07, 40, "free")
    assert abs(family_freq(m, "axial") / (np.sqrt(E / RHO) / (2 * L)) - 1) < TOL
    # stepped fixed-free bar: tan(k L1) tan(k L2) = A1 / A2 (same material)
    L1, L2, d1, d2 = 1.2, 0.8, 0.09, 0.05
    s1, s2 = circular_section(d1, E, RHO, NU), circular_section(d2, E, RHO, NU)
    m, _ = beam_model(L1 + L2, d1, 40, "cantilever", sections=lambda x: s1 if x < L1 else s2)
    c = np.sqrt(E / RHO)
    g = lambda w: np.tan(w / c * L1) * np.tan(w / c * L2) - s1.A / s2.A  # noqa: E731
    w1 = brentq(g, 1e-3, np.pi / 2 * c / max(L1, L2) * 0.999)
    assert abs(family_freq(m, "axial") / (w1 / (2 * np.pi)) - 1) < TOL


def timoshenko_pinned(n, L, s):
    """Lower root of the Timoshenko pinned-pinned frequency equation (Hz)."""
    k = n * np.pi / L
    kGA = s.kz * s.G * s.A
    a = RHO * s.A * RHO * s.Iz
    b = -(kGA * RHO * s.Iz * k**2 + RHO * s.A * E * s.Iz * k**2 + RHO * s.A * kGA)
    c = kGA * E * s.Iz * k**4
    w2 = (-b - np.sqrt(b * b - 4 * a * c)) / (2 * a)
    return np.sqrt(w2) / (2 * np.pi)


def test_timoshenko_pinned_pinned_stubby_and_slender():
    d = 0.07
    for L, departs in ((0.35, True), (7.0, False)):   # L/d = 5 and 100
        m, s = beam_model(L, d, 32, "pinned")
        f = bending_freqs(m, 3)
        t = np.array([timoshenko_pinned(n, L, s) for n in (1, 2, 3)])
        eb = np.array([(n * np.pi / L) ** 2 * np.sqrt(E * s.Iz / (RHO * s.A)) / (2 * np.pi) for n in (1, 2, 3)])
        assert np.all(np.abs(f / t - 1) < TOL), (L, f, t)
        dep = 1 - t / eb
        if departs:   # stubby: shear + rotary inertia lower the frequencies a lot, more for higher modes
            assert dep[0] > 0.03 and np.all(np.diff(dep) > 0)
            assert np.all(np.abs(f / eb - 1) > 0.03)
        else:         # slender: Timoshenko -> Euler-Bernoulli
            assert np.all(np.abs(f / eb - 1) < 0.002)


def test_mesh_convergence_cantilever():
    L, d = 3.0, 0.07
    errs = []
    for n in (2, 4, 8, 16, 32):
        m, s = beam_model(L, d, n, "cantilever", shear=False, rotary=False)
        f = bending_freqs(m, 3)
        errs.append(abs(f[2] / eb_freq(CANTILEVER[2], L, s) - 1))
    errs = np.array(errs)
    assert np.all(np.diff(errs) < 0)          # monotone
    assert errs[-1] < 1e-5 and errs[0] > 1e-2
    assert errs[-2] / errs[-1] > 8            # about h^4


def test_element_matrices():
    s = circular_section(0.07, E, RHO, NU)
    M, K = timoshenko_local(0.25, s)
    assert np.allclose(M, M.T, atol=0) and np.allclose(K, K.T, atol=0)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    w = np.linalg.eigvalsh(K)
    assert np.sum(np.abs(w) < 1e-8 * w.max()) == 6   # six rigid-body modes
    # stiffness in closed form = energy integral of the shape functions
    L, EI, kGA = 0.25, E * s.Iz, s.kz * s.G * s.A
    Mp, Kp = bending_plane(L, EI, kGA, 1.0, 0.0)
    assert np.allclose(Kp, bending_plane_stiffness_by_quadrature(L, EI, kGA), rtol=1e-12)
    # shear-rigid limit: the textbook Hermite consistent mass
    M0, _ = bending_plane(L, EI, None, 1.0, 0.0)
    ref = L / 420 * np.array([[156, 22 * L, 54, -13 * L], [22 * L, 4 * L**2, 13 * L, -3 * L**2],
                              [54, 13 * L, 156, -22 * L], [-13 * L, -3 * L**2, -22 * L, 4 * L**2]])
    assert np.allclose(M0, ref, rtol=1e-12, atol=1e-16)


def test_element_rigid_body_mass():
    L, s = 0.4, circular_section(0.08, E, RHO, NU, d_in=0.03)
    x1, x2 = np.array([0.3, 0.1, -0.2]), np.array([0.3, 0.1, -0.2]) + L * np.array([1, 2, 2]) / 3
    M, K, T = beam_global(x1, x2, s)
    # rigid motion about the origin: u = t + theta x r, rotations = theta
    R = np.zeros((12, 6))
    for n, x in enumerate((x1, x2)):
        R[6 * n:6 * n + 3, :3] = np.eye(3)
        R[6 * n:6 * n + 3, 3:] = -np.array([[0, -x[2], x[1]], [x[2], 0, -x[0]], [-x[1], x[0], 0]])
        R[6 * n + 3:6 * n + 6, 3:] = np.eye(3)
    assert np.allclose(K @ R, 0, atol=1e-6 * abs(K).max())
    Mr = R.T @ M @ R
    m = RHO * s.A * L
    c = 0.5 * (x1 + x2)
    ex = (x2 - x1) / L
    # inertia of a solid rod about its centre, then parallel axes
    Jc = RHO * L * (s.Iy * (np.eye(3) - np.outer(ex, ex)) + s.Ip * np.outer(ex, ex)) \
        + m * L**2 / 12 * (np.eye(3) - np.outer(ex, ex))
    J = Jc + m * (c @ c * np.eye(3) - np.outer(c, c))
    assert np.isclose(Mr[0, 0], m, rtol=1e-12)
    assert np.allclose(Mr[:3, 3:], -m * np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]]),
                       rtol=1e-10, atol=1e-12)
    assert np.allclose(Mr[3:, 3:], J, rtol=1e-10)


def test_rotation_matrix_is_orthonormal():
    R = rotation_matrix([0, 0, 0], [1.0, 2.0, -0.5])
    assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
    assert np.allclose(R[0], np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5]))


def test_cowper_coefficients():
    assert np.isclose(cowper_circular(NU), 6 * (1 + NU) / (7 + 6 * NU))
    # thin-walled tube limit: 2 (1 + nu) / (4 + 3 nu)
    assert np.isclose(cowper_circular(NU, 1.0), 2 * (1 + NU) / (4 + 3 * NU))
    s = circular_section(0.1, E, RHO, NU, d_in=0.06)
    assert np.isclose(s.A, np.pi / 4 * (0.1**2 - 0.06**2)) and np.isclose(s.J, np.pi / 32 * (0.1**4 - 0.06**4))
    assert cowper_circular(NU, 1.0) < s.ky < cowper_circular(NU)


def test_hollow_shaft_bending():
    # hollow shaft: EB frequencies scale with sqrt(I / A) = sqrt(d^2 + d_in^2) / 4
    L, d, di = 6.0, 0.1, 0.06
    m, s = beam_model(L, d, 30, "cantilever", d_in=di)
    f = bending_freqs(m, 2)
    ref = np.array([eb_freq(b, L, s) for b in CANTILEVER[:2]])
    assert np.all(np.abs(f / ref - 1) < TOL)
