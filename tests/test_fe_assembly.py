"""Assembly, lumped items, connectors, constraints, modes and FRFs.

Truths: rigid-body mass/inertia sums, hand-derived spring/offset matrices,
single-DOF formulas, and direct inversion of the dynamic stiffness.
"""
import numpy as np
import pytest

from hybridfbsm.errors import ConfigError, DofMismatchError, GridError
from hybridfbsm.fe import Damping, ModelBuilder, circular_section, offset_transform, point_mass
from hybridfbsm.fe.lumped import connector_matrix, diagonal6, skew

E, RHO, NU = 2.06e11, 7800.0, 0.3


def beam_chain(n_el: int, length: float) -> ModelBuilder:
    """A builder holding a 60 mm steel beam of ``n_el`` elements along x, nodes 1 .. n_el + 1."""
    s = circular_section(0.06, E, RHO, NU)
    a = ModelBuilder()
    for i in range(n_el + 1):
        a.add_node(i + 1, (length * i / n_el, 0.0, 0.0))
    for i in range(n_el):
        a.add_beam(i + 1, i + 2, s)
    return a


def free_model(damping=None, with_spring=True):
    """Free-free beam (5 elements along x), an offset mass, a mass on an internal spring."""
    a = beam_chain(5, 1.0)
    a.add_mass(3, 4.0, (0.02, 0.05, 0.06), offset=(0.0, 0.1, -0.05))
    if with_spring:
        a.add_node(10, (1.0, 0.0, 0.0))
        a.add_mass(10, 7.0, (0.1, 0.1, 0.1))
        a.add_spring(6, 10, {"x": 1e6, "y": 2e6, "z": 2e6, "rx": 1e4, "ry": 1e4, "rz": 1e4})
    return a.build(group="t", damping=damping), circular_section(0.06, E, RHO, NU)


def test_matrices_symmetric_and_six_zero_modes():
    m, _ = free_model()
    M, K = m.dense()
    assert np.allclose(M, M.T, atol=0) and np.allclose(K, K.T, atol=0)
    e = m.eigen()
    assert e.n_rigid == 6 and np.all(e.freq_hz[:6] == 0) and e.freq_hz[6] > 1.0
    # rigid-body fields have no strain energy
    R = m.rigid_body_modes()
    assert np.abs(K @ R).max() < 1e-6 * np.abs(K).max()


def test_rigid_body_mass_and_inertia_sums():
    m, s = free_model()
    ref = np.array([0.3, -0.1, 0.2])
    Mr = m.rigid_body_modes(ref).T @ m.M @ m.rigid_body_modes(ref)
    # analytic: rod + offset body + body on the spring
    bodies = []
    L = 1.0
    mr = RHO * s.A * L
    ex = np.array([1.0, 0, 0])
    Jrod = RHO * L * (s.Iy * (np.eye(3) - np.outer(ex, ex)) + s.Ip * np.outer(ex, ex)) \
        + mr * L**2 / 12 * (np.eye(3) - np.outer(ex, ex))
    bodies.append((mr, np.array([0.5, 0, 0]), Jrod))
    bodies.append((4.0, np.array([0.4, 0.1, -0.05]), np.diag([0.02, 0.05, 0.06])))
    bodies.append((7.0, np.array([1.0, 0, 0]), np.diag([0.1, 0.1, 0.1])))
    mt = sum(b[0] for b in bodies)
    first = sum(b[0] * (b[1] - ref) for b in bodies)
    J = sum(b[2] + b[0] * ((b[1] - ref) @ (b[1] - ref) * np.eye(3) - np.outer(b[1] - ref, b[1] - ref))
            for b in bodies)
    assert np.allclose(Mr[:3, :3], mt * np.eye(3), rtol=1e-12)
    assert np.allclose(Mr[:3, 3:], -skew(first), rtol=1e-10, atol=1e-12)
    assert np.allclose(Mr[3:, 3:], J, rtol=1e-10)


def test_point_mass_offset_is_parallel_axis():
    r = np.array([0.2, -0.1, 0.3])
    M = point_mass(3.0, (0.1, 0.2, 0.3), offset=r)
    J = np.diag([0.1, 0.2, 0.3]) + 3.0 * (r @ r * np.eye(3) - np.outer(r, r))
    assert np.allclose(M[3:, 3:], J)
    assert np.allclose(M[:3, 3:], -3.0 * skew(r))


def test_offset_spring_gives_moment_arm():
    # spring k_y at (a, 0, 0) from a node: K[rz, rz] = k a^2, K[uy, rz] = k a
    k, a = 2e6, 0.3
    K = connector_matrix(diagonal6({"y": k}), offset_a=(a, 0, 0), grounded=True).real
    assert np.isclose(K[5, 5], k * a * a) and np.isclose(K[1, 5], k * a) and np.isclose(K[1, 1], k)
    assert np.allclose(K, K.T)
    T = offset_transform((a, 0, 0))
    assert np.allclose(T[:3, 3:] @ np.array([0, 0, 1.0]), [0, a, 0])   # theta_z moves the point along +y


def test_rigid_link_equals_offset_mass():
    s = circular_section(0.05, E, RHO, NU)

    def model(link):
        a = ModelBuilder()
        a.add_node(1, (0, 0, 0))
        a.add_node(2, (0.5, 0, 0))
        a.add_beam(1, 2, s)
        a.fix(1)
        if link:
            a.add_node(50, (0.5, 0.2, 0.1))
            a.add_rigid_link(2, 50)
            a.add_mass(50, 6.0, (0.01, 0.02, 0.03))
        else:
            a.add_mass(2, 6.0, (0.01, 0.02, 0.03), offset=(0, 0.2, 0.1))
        return a.build()

    f1, f2 = model(True).eigen().freq_hz, model(False).eigen().freq_hz
    assert np.allclose(f1, f2, rtol=1e-10)


def test_massless_dof_condensation_springs_in_series():
    a = ModelBuilder()
    a.add_node(1, (0, 0, 0))
    a.add_node(2, (0, 0, 0))
    a.add_mass(2, 3.0)
    a.add_node(3, (0, 0, 0))       # massless middle point
    a.add_spring(1, None, {"x": 1e9, "y": 1e9, "z": 1e9})
    a.add_spring(1, 3, {"x": 2e5})
    a.add_spring(3, 2, {"x": 6e5})
    a.add_spring(2, None, {"y": 1e5, "z": 4e5})
    a.fix(1)
    m = a.build()
    f = np.sort(m.eigen().freq_hz)
    k_series = 1 / (1 / 2e5 + 1 / 6e5)
    ref = np.sort(np.sqrt(np.array([k_series, 1e5, 4e5]) / 3.0) / (2 * np.pi))
    assert np.allclose(f, ref, rtol=1e-10)


def test_sparse_and_dense_eigen_agree():
    m, _ = free_model()
    d = m.eigen(n=20, sparse=False)
    s = m.eigen(n=20, sparse=True)
    assert s.n_rigid == 6
    assert np.allclose(d.freq_hz[6:], s.freq_hz[6:], rtol=1e-8)


@pytest.mark.parametrize("damping", [Damping("modal", ratio=0.02), Damping("rayleigh", alpha=2.0, beta=1e-5),
                                     Damping("hysteretic", eta=0.03)])
def test_modal_superposition_equals_direct_solve(damping):
    m, _ = free_model(damping)
    freq = np.linspace(5.0, 2000.0, 97)
    outs, ins = ["1:+X", "3:+Y", "6:RZ", "10:+Z"], ["1:+X", "6:+Y", "3:RX"]
    d = m.frf(freq, outs, ins, method="direct")
    s = m.frf(freq, outs, ins, method="modal")
    assert d.data.shape == (97, 4, 3)
    assert np.abs(s.data - d.data).max() < 1e-8 * np.abs(d.data).max()
    # reciprocity of the direct solve
    sq = m.frf(freq, outs, outs, method="direct")
    assert sq.reciprocity() < 1e-10


def test_truncated_superposition_residual_helps():
    m, _ = free_model(Damping("modal", ratio=0.02))
    freq = np.linspace(5.0, 400.0, 80)
    outs, ins = ["1:+X", "3:+Y", "6:+Z"], ["1:+X", "6:+Y", "6:+Z"]
    d = m.frf(freq, outs, ins, method="direct").data
    e_plain = np.abs(m.frf(freq, outs, ins, method="modal", fmax_modes=800.0, residuals=False).data - d).max()
    e_res = np.abs(m.frf(freq, outs, ins, method="modal", fmax_modes=800.0).data - d).max()
    assert e_res < 0.2 * e_plain


def test_discrete_dampers_and_complex_springs():
    a = beam_chain(4, 1.0)
    a.add_spring(1, None, {"x": 1e7, "y": 1e7 * (1 + 0.05j), "z": 1e7, "rx": 1e5}, damping={"y": 300.0})
    a.add_spring(5, None, {"y": 5e6, "z": 5e6}, damping={"z": 200.0})
    m = a.build(damping=Damping("modal", ratio=0.01))
    assert m.C is not None and m.H is not None
    freq = np.linspace(2.0, 1500.0, 60)
    d = m.frf(freq, ["1:+Y", "5:+Z"], ["1:+Y", "3:+Z"], method="direct")
    s_ = m.frf(freq, ["1:+Y", "5:+Z"], ["1:+Y", "3:+Z"], method="modal")
    assert np.abs(s_.data - d.data).max() < 1e-8 * np.abs(d.data).max()
    # the single-DOF limit: hysteretic spring on a mass -> 1 / (k (1 + j eta) - w^2 m)
    b = ModelBuilder()
    b.add_node(1, (0, 0, 0))
    b.add_mass(1, 2.0)
    b.add_spring(1, None, {"x": 8e4 * (1 + 0.1j)})
    one = b.build()
    f = np.array([10.0, 31.8, 50.0])
    w = 2 * np.pi * f
    y = one.frf(f, ["1:+X"], ["1:+X"]).data[:, 0, 0]
    assert np.allclose(y, 1 / (8e4 * (1 + 0.1j) - w**2 * 2.0))


def test_frf_kinds_signs_and_errors():
    m, _ = free_model(Damping("modal", ratio=0.02))
    f = np.array([10.0, 100.0])
    r = m.frf(f, ["3:+Y"], ["3:+Y"])
    neg = m.frf(f, ["3:-Y"], ["3:+Y"])
    assert np.allclose(neg.data, -r.data)
    acc = m.frf(f, ["3:+Y"], ["3:+Y"], kind="accelerance")
    assert np.allclose(acc.data[:, 0, 0], -(2 * np.pi * f) ** 2 * r.data[:, 0, 0])
    with pytest.raises(GridError):
        m.frf([0.0, 1.0], ["3:+Y"], ["3:+Y"])       # rigid-body modes: infinite at 0 Hz
    with pytest.raises(DofMismatchError):
        m.frf(f, ["99:+Y"], ["3:+Y"])
    with pytest.raises(ConfigError):
        Damping("viscous")


def test_modes_returns_modal_model_usable_for_synthesis():
    m, _ = free_model(Damping("modal", ratio=0.02))
    mm = m.modes()
    assert mm.n_modes == m.n_dof and np.all(mm.damping == 0.02)
    f = np.linspace(5.0, 500.0, 30)
    y1 = mm.frf(f, ["3:+Y"], ["6:+Y"]).data
    y2 = m.frf(f, ["3:+Y"], ["6:+Y"], method="direct").data
    assert np.abs(y1 - y2).max() < 1e-8 * np.abs(y2).max()
    # mass normalisation
    phi = mm.shapes
    assert np.allclose(phi.T @ (m.M @ phi), np.eye(m.n_dof), atol=1e-7)


def test_superelement_internal_dofs_get_labels():
    a = ModelBuilder()
    a.add_node(1, (0, 0, 0))
    a.add_mass(1, 1.0, (1, 1, 1))
    a.add_spring(1, None, {d: 1e4 for d in ("x", "y", "z", "rx", "ry", "rz")})
    Ms = np.array([[0.0, 0.0], [0.0, 0.5]])
    Ks = np.array([[2e4, -2e4], [-2e4, 2e4]])
    a.add_superelement(Ms, Ks, [(1, 0), "q"], name="tmd", category="absorber")
    m = a.build(group="g")
    assert any(name == "tmd/q" for name in m.dof_names.values())
    e = m.eigen()
    fr = m.energy_fractions(e.shapes)
    assert "absorber" in fr and fr["absorber"].max() > 0.3
    # two-DOF system along x: masses 1, 0.5, springs 1e4 to ground, 2e4 between
    Mx, Kx = np.diag([1.0, 0.5]), np.array([[3e4, -2e4], [-2e4, 2e4]])
    ref = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(Mx, Kx)).real)) / (2 * np.pi)
    fx = e.freq_hz[(fr["axial"] + fr["absorber"]) > 0.99]
    assert np.allclose(np.sort(fx), ref, rtol=1e-10)
