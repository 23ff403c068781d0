"""Coupling kernels on plain arrays, each against an independent truth.

Truths: closed-form 2-DOF receptances written out by hand, and the inverse
of the monolithic (assembled) dynamic stiffness of small spring-mass and
beam models from tests/fe_helpers.py.
"""
import numpy as np
import pytest
from fe_helpers import beam, chain, monolithic, receptance, rel_err_per_line

from hybridfbsm.coupling import (
    couple,
    couple_reduced,
    couple_subset,
    decouple_arrays,
    elastic_couple,
    interface_condition,
    interface_system,
    lmfbs,
    solve_interface,
    sweep_reduced,
)

FREQ = np.linspace(0.5, 40.0, 120)
W = 2 * np.pi * FREQ
M1, K1, C1 = 2.0, 4.0e3, 3.0   # mass on a grounded spring (A)
M2 = 1.5                         # free mass (B)


def blockdiag(*Ys):
    n = sum(Y.shape[1] for Y in Ys)
    out = np.zeros((Ys[0].shape[0], n, n), complex)
    a = 0
    for Y in Ys:
        b = Y.shape[1]
        out[:, a:a + b, a:a + b] = Y
        a += b
    return out


def two_dof_uncoupled():
    ya = 1.0 / (K1 - W ** 2 * M1 + 1j * W * C1)
    yb = -1.0 / (W ** 2 * M2)
    Y = np.zeros((len(W), 2, 2), complex)
    Y[:, 0, 0], Y[:, 1, 1] = ya, yb
    return Y


def test_two_dof_elastic_closed_form():
    k, c = 2.5e3, 1.2
    zc = k + 1j * W * c
    d11 = K1 + k - W ** 2 * M1 + 1j * W * (C1 + c)
    d22 = k + 1j * W * c - W ** 2 * M2
    det = d11 * d22 - zc ** 2
    truth = np.stack([np.stack([d22, zc], -1), np.stack([zc, d11], -1)], -2) / det[:, None, None]
    Yc = couple(two_dof_uncoupled(), [[1.0, -1.0]], z=zc[:, None])
    assert np.abs(Yc - truth).max() / np.abs(truth).max() < 1e-12


def test_two_dof_rigid_closed_form():
    truth = 1.0 / (K1 - W ** 2 * (M1 + M2) + 1j * W * C1)
    Yc = lmfbs(two_dof_uncoupled(), np.array([[1.0, -1.0]]))
    assert np.abs(Yc - truth[:, None, None]).max() / np.abs(truth).max() < 1e-12


def test_zero_stiffness_gives_uncoupled():
    Y = two_dof_uncoupled()
    assert np.array_equal(elastic_couple(Y, np.array([[1.0, -1.0]]), np.zeros(1)), Y)


def test_stiff_connector_tends_to_rigid():
    Y = two_dof_uncoupled()
    B = np.array([[1.0, -1.0]])
    rigid = lmfbs(Y, B)
    errs = [np.abs(elastic_couple(Y, B, np.array([k])) - rigid).max() / np.abs(rigid).max()
            for k in (1e5, 1e7, 1e9, 1e11)]
    assert errs[0] > errs[1] > errs[2] > errs[3]
    assert errs[3] < 1e-6
    assert errs[0] / errs[1] == pytest.approx(100, rel=0.2)  # error ~ 1/k


def _chains():
    a = chain([1.0, 2.0, 1.5], [3e4, 2e4], [2.0, 1.0], ground={0: (1e4, 1.0)})
    b = chain([0.8, 1.2], [1.5e4], [0.5])
    return a, b


def _joined(pairs, n=5):
    """The two chains' block-diagonal receptance and the signed Boolean B of the (DOF a, DOF b) pairs."""
    a, b = _chains()
    B = np.zeros((len(pairs), n))
    for r, (i, j) in enumerate(pairs):
        B[r, i], B[r, j] = 1, -1
    return a, b, blockdiag(receptance(a, FREQ), receptance(b, FREQ)), B


def test_mixed_rigid_and_elastic_against_monolithic():
    # rows: a2 -- b0 elastic (k = 5e3, c = 2), a1 -- b1 rigid
    a, b, Y, B = _joined([(2, 3), (1, 4)])
    z = np.array([5e3 + 0j, 0.0]) + 1j * np.outer(W, [2.0, 0.0])
    Yc = couple(Y, B, z=z, rigid=[False, True])
    rec, _ = monolithic([a, b], springs=[([2], [3], 5e3, 2.0)], rigid=[([1], [4])])
    truth = rec(FREQ, range(5), range(5))
    assert rel_err_per_line(Yc, truth).max() < 1e-10


def test_reciprocity_kept():
    a, b, Y, B = _joined([(2, 3), (0, 4)])
    Yc = couple(Y, B, Z=np.array([[4e3, 1e3], [1e3, 2e3]]))
    assert np.abs(Yc - Yc.transpose(0, 2, 1)).max() / np.abs(Yc).max() < 1e-12


def test_full_matrix_connector_between_beams():
    """6 x 6 connector with cross terms, frequency-dependent damping, against the monolithic beam model."""
    f = np.linspace(5, 400, 60)
    w = 2 * np.pi * f
    A = beam(4, 1.2, first_node=1, alpha=1.0, beta=2e-5)
    Bm = beam(3, 0.8, first_node=11, origin=(1.2, 0, 0), alpha=1.0, beta=2e-5)
    rng = np.random.default_rng(3)
    L = rng.standard_normal((6, 6))
    Kc = L @ L.T * 1e6 + np.diag([5e7, 5e7, 5e7, 1e5, 1e5, 1e5])
    Cc = np.diag([50.0, 50, 50, 1, 1, 1])
    ia, ib = np.arange(24, 30), np.arange(6)  # last node of A, first node of B
    Y = blockdiag(receptance(A, f), receptance(Bm, f))
    B = np.zeros((6, A.n + Bm.n))
    B[np.arange(6), ia] = 1
    B[np.arange(6), A.n + ib] = -1
    Z = Kc[None] + 1j * w[:, None, None] * Cc[None]
    rows, cols = [0, 7, 14, 40], [2, 30, 45]
    Yc = elastic_couple(Y, B, Z, rows=rows, cols=cols)
    rec, off = monolithic([A, Bm], springs=[(ia, A.n + ib, Kc, Cc)])
    truth = rec(f, rows, cols)
    assert rel_err_per_line(Yc, truth).max() < 1e-9


def test_frequency_dependent_stiffness():
    a, b, Y, B = _joined([(2, 3)])
    k_f = 4e3 * (1 + 0.02 * FREQ)  # stiffening mount, N/m
    Yc = couple(Y, B, z=(k_f + 0.5j * W)[:, None])
    for j in (0, 57, 119):
        rec, _ = monolithic([a, b], springs=[([2], [3], k_f[j], 0.5)])
        truth = rec(FREQ[j:j + 1], range(5), range(5))
        assert rel_err_per_line(Yc[j:j + 1], truth).max() < 1e-10


def test_three_substructures_rigid_lmfbs():
    a, b = _chains()
    c = chain([0.5, 0.7], [9e3], [0.3])
    Y = blockdiag(receptance(a, FREQ), receptance(b, FREQ), receptance(c, FREQ))
    B = np.zeros((2, 7))
    B[0, 2], B[0, 3] = 1, -1   # a2 = b0
    B[1, 4], B[1, 5] = 1, -1   # b1 = c0
    Yc = lmfbs(Y, B)
    rec, _ = monolithic([a, b, c], rigid=[([2], [3]), ([4], [5])])
    assert rel_err_per_line(Yc, rec(FREQ, range(7), range(7))).max() < 1e-10


def test_subset_equals_full_and_chunks_agree():
    a, b, Y, B = _joined([(2, 3), (0, 4)])
    z = np.array([3e3, 8e3])
    full = couple(Y, B, z=z)
    sub = couple(Y, B, z=z, rows=[4, 1], cols=[0], memory_mb=1e-3)  # tiny budget: one line per chunk
    assert np.allclose(sub, full[:, [4, 1]][:, :, [0]], rtol=1e-13, atol=0)
    c = [0, 2, 3, 4]
    direct = couple_subset(Y[:, [4, 1]][:, :, [0]], Y[:, [4, 1]][:, :, c], Y[:, c][:, :, c], Y[:, c][:, :, [0]],
                           B[:, c], z=z)
    assert np.allclose(direct, sub, rtol=1e-13, atol=0)


def test_decoupling_recovers_removed_substructure():
    a, b = _chains()
    Ya, Yb = receptance(a, FREQ), receptance(b, FREQ)
    # rigid assembly a2 = b0, then remove b at the joint DOF
    rec, _ = monolithic([a, b], rigid=[([2], [3])])
    Yab = rec(FREQ, range(5), range(5))
    got = decouple_arrays(Yab, Yb, [3], [0], rows=[0, 1, 2], cols=[0, 1, 2])
    assert rel_err_per_line(got, Ya).max() < 1e-9
    # extended interface (all of b's DOFs): the interface matrix is rank deficient, truncated SVD copes
    got = decouple_arrays(Yab, Yb, [3, 4], [0, 1], rows=[0, 1, 2], cols=[0, 1, 2], regularise=1e-8)
    assert rel_err_per_line(got, Ya).max() < 1e-6
    # elastic assembly a2 -- b0: remove b at its own side of the joint
    rec, _ = monolithic([a, b], springs=[([2], [3], 6e3, 1.0)])
    Yab = rec(FREQ, range(5), range(5))
    got = decouple_arrays(Yab, Yb, [3], [0], rows=[0, 1, 2], cols=[0, 1, 2])
    assert rel_err_per_line(got, Ya).max() < 1e-9
    # and the other way round: remove a, recover b
    got = decouple_arrays(Yab, Ya, [2], [2], rows=[3, 4], cols=[3, 4])
    assert rel_err_per_line(got, Yb).max() < 1e-9


def test_regularised_solve_and_condition():
    rng = np.random.default_rng(0)
    A = rng.standard_normal((5, 4, 4)) + 1j * rng.standard_normal((5, 4, 4))
    b = rng.standard_normal((5, 4, 2)) + 0j
    assert np.allclose(solve_interface(A, b, regularise=1e-14), np.linalg.solve(A, b), rtol=1e-9, atol=1e-12)
    D = np.broadcast_to(np.diag([1.0, 2.0, 3.0]), (2, 3, 3)).astype(complex)
    D = D.copy()
    D[1, 2, 2] = 1e-12
    cond = interface_condition(D)
    assert cond[0] == pytest.approx(1.0)  # rows equilibrated: identity
    assert cond[1] == pytest.approx(1.0)
    S = np.array([[[1.0, 1.0], [1.0, 1.0 + 1e-13]]], complex)
    assert interface_condition(S)[0] > 1e12
    # truncated SVD keeps the well-determined part of a rank-deficient system
    x = solve_interface(np.array([[[1.0, 1.0], [1.0, 1.0]]], complex), np.array([[[2.0], [2.0]]], complex),
                        regularise=1e-8)
    assert np.allclose(x[0, :, 0], [1.0, 1.0])


def _sweep_setup():
    a, b, Y, B = _joined([(2, 3), (0, 4), (1, 4)])
    rows, cols = [0, 4], [1, 3]
    c = [0, 1, 2, 3, 4]
    blocks = (Y[:, rows][:, :, cols], Y[:, rows][:, :, c] @ B.T, B @ Y[:, c][:, :, c] @ B.T, B @ Y[:, c][:, :, cols])
    return blocks


def test_sweep_low_rank_equals_direct_coupling():
    Y_oi, P, G, Q = _sweep_setup()
    base = np.array([2e3 + 0j, 7e3, 0.0]) + 1j * np.outer(W, [1.0, 0.5, 0.0])
    values = np.array([0.0, 1e2, 1e4, 1e6, 3e7])
    # rows 0 and 2 vary together: scalar form (eigen path), damping of row 0 kept in the base
    got = sweep_reduced(Y_oi, P, G, Q, [0, 2], z=base, rigid=[False, False, False], delta=values, C=np.eye(2))
    got_d = sweep_reduced(Y_oi, P, G, Q, [0, 2], z=base, rigid=[False, False, False],
                          dZ=values[:, None, None] * np.eye(2)[None])
    for v, k in enumerate(values):
        z = base.copy()
        z[:, [0, 2]] += k
        direct = couple_reduced(Y_oi, P, G, Q, z=z)
        assert rel_err_per_line(got[v], direct).max() < 1e-10
        assert rel_err_per_line(got_d[v], direct).max() < 1e-10


def test_interface_system_rows():
    G = np.arange(8.0).reshape(1, 2, 2, 2)[0] + 1j
    Q = np.ones((2, 2, 1), complex)
    A, rhs = interface_system(G, Q, z=np.array([3.0, 0.0]), rigid=[False, True])
    assert np.allclose(A[:, 0], 3 * G[:, 0] + np.array([1, 0]))
    assert np.allclose(A[:, 1], G[:, 1])
    assert np.allclose(rhs[:, 0], 3 * Q[:, 0]) and np.allclose(rhs[:, 1], Q[:, 1])


def test_sweep_per_line_complex_change_on_full_base_with_rigid_row():
    """Damping form dZ = delta j w I on a full complex base Z (cross terms) with a rigid row, eigen and direct."""
    Y_oi, P, G, Q = _sweep_setup()
    Z = np.zeros((len(W), 3, 3), complex)
    Z[:, :2, :2] = np.array([[3e3, 4e2], [4e2, 6e3]]) * (1 + 0.03j) + 1j * W[:, None, None] * np.eye(2)
    rigid = [False, False, True]
    C = 1j * W[:, None, None] * np.eye(1)[None]
    values = np.array([0.0, 5.0, 80.0])
    got = sweep_reduced(Y_oi, P, G, Q, [1], Z=Z, rigid=rigid, delta=values, C=C)
    got_d = sweep_reduced(Y_oi, P, G, Q, [1], Z=Z, rigid=rigid, dZ=values[:, None, None, None] * C[None])
    for v, c in enumerate(values):
        Zv = Z.copy()
        Zv[:, 1, 1] += 1j * W * c
        direct = couple_reduced(Y_oi, P, G, Q, Z=Zv, rigid=rigid)
        assert rel_err_per_line(got[v], direct).max() < 1e-10
        assert rel_err_per_line(got_d[v], direct).max() < 1e-10
    with pytest.raises(ValueError, match="elastic"):
        sweep_reduced(Y_oi, P, G, Q, [2], Z=Z, rigid=rigid, delta=values, C=np.eye(1))
    with pytest.raises(ValueError, match="C-contiguous"):
        out = np.empty((len(W), 3) + Y_oi.shape[1:], complex, order="F")
        sweep_reduced(Y_oi, P, G, Q, [1], Z=Z, rigid=rigid, delta=values, C=C, out=out)
