"""Modal synthesis against direct inversion of a damped system."""
import numpy as np
import pytest
from scipy.linalg import eigh

from hybridfbsm import GridError, ModalModel, dof_list, modes_from_matrices


def chain(n=5, k=1e5, m=2.0, grounded=True):
    K = np.zeros((n, n))
    for i in range(n - 1):
        K[np.ix_([i, i + 1], [i, i + 1])] += k * np.array([[1, -1], [-1, 1]])
    if grounded:
        K[0, 0] += k
    M = np.diag(m * (1 + 0.1 * np.arange(n)))
    return M, K


def test_synthesis_with_all_modes_equals_direct_inversion():
    M, K = chain()
    a, b = 2.0, 1e-5  # Rayleigh (proportional) damping
    C = a * M + b * K
    lam, phi = eigh(K, M)
    wn = np.sqrt(lam)
    zeta = 0.5 * (a / wn + b * wn)
    dofs = dof_list(range(1, 6), "X")
    model = ModalModel(wn / 2 / np.pi, zeta, phi, dofs)
    freq = np.linspace(0.5, 80.0, 300)
    w = 2 * np.pi * freq
    direct = np.linalg.inv(K[None] - w[:, None, None] ** 2 * M[None] + 1j * w[:, None, None] * C[None])
    got = model.frf(freq).data
    assert np.abs(got - direct).max() / np.abs(direct).max() < 1e-10
    sub = model.frf(freq, outputs=["5:+X"], inputs=["2:+X", "3:-X"]).data
    np.testing.assert_allclose(sub[:, 0, 0], direct[:, 4, 1], rtol=1e-10)
    np.testing.assert_allclose(sub[:, 0, 1], -direct[:, 4, 2], rtol=1e-10)


def test_free_free_keeps_rigid_body_mode_and_refuses_zero_hz():
    M, K = chain(grounded=False)
    model = modes_from_matrices(M, K, dof_list(range(1, 6), "X"), damping=0.0)
    assert model.freq_hz[0] < 1e-6
    freq = np.linspace(1.0, 60.0, 50)
    w = 2 * np.pi * freq
    direct = np.linalg.inv(K[None] - w[:, None, None] ** 2 * M[None])
    got = model.frf(freq).data
    assert np.abs(got - direct).max() / np.abs(direct).max() < 1e-9
    with pytest.raises(GridError, match="0 Hz"):
        model.frf(np.linspace(0.0, 10.0, 5))


def test_residuals_restore_truncated_modes():
    M, K = chain()
    full = modes_from_matrices(M, K, dof_list(range(1, 6), "X"))
    freq = np.linspace(1.0, 0.3 * full.freq_hz[2], 40)  # well below the first mode left out
    kept = full.select([0, 1])
    phi_out, wn_out = full.shapes[:, 2:], 2 * np.pi * full.freq_hz[2:]
    upper = phi_out @ np.diag(1 / wn_out**2) @ phi_out.T  # static flexibility of the missing modes
    exact = full.frf(freq).data
    plain = kept.frf(freq).data
    with_res = ModalModel(kept.freq_hz, 0.0, kept.shapes, kept.dofs, upper_residual=upper).frf(freq).data
    # the static residual leaves an error of order (f/f_3)^2 of the truncation error
    assert np.abs(with_res - exact).max() < 1.2 * 0.3**2 * np.abs(plain - exact).max()


def test_modal_mass_scaling_equivalent():
    M, K = chain()
    full = modes_from_matrices(M, K, dof_list(range(1, 6), "X"), damping=0.02)
    scaled = ModalModel(full.freq_hz, full.damping, full.shapes * 3.0, full.dofs, modal_mass=np.full(5, 9.0))
    freq = np.linspace(1.0, 50.0, 30)
    np.testing.assert_allclose(scaled.frf(freq).data, full.frf(freq).data, rtol=1e-12)


def test_residual_given_as_nested_lists_and_label_count_checked():
    from hybridfbsm import DofMismatchError

    M, K = chain()
    full = modes_from_matrices(M, K, dof_list(range(1, 6), "X"))
    upper = np.diag(np.arange(1.0, 6.0)) * 1e-6
    as_array = ModalModel(full.freq_hz, 0.01, full.shapes, full.dofs, upper_residual=upper)
    as_lists = ModalModel(full.freq_hz, 0.01, full.shapes, full.dofs, upper_residual=upper.tolist())
    freq = np.linspace(1.0, 40.0, 20)
    np.testing.assert_array_equal(as_lists.frf(freq).data, as_array.frf(freq).data)
    # the residual is added as it is: the difference from the plain synthesis is exactly it
    plain = ModalModel(full.freq_hz, 0.01, full.shapes, full.dofs).frf(freq).data
    np.testing.assert_allclose(as_array.frf(freq).data - plain, np.broadcast_to(upper, plain.shape), atol=1e-18)
    with pytest.raises(DofMismatchError, match="4 DOF labels for matrices of size 5"):
        modes_from_matrices(M, K, dof_list(range(1, 5), "X"))
