"""Correlation criteria and mode pairing against hand-computed cases."""
import numpy as np
import pandas as pd
import pytest

from hybridfbsm.correlate import (
    TABLE_COLUMNS,
    CorrelationError,
    automac,
    comac,
    correlate_modes,
    csac,
    csac_frf,
    csf,
    csf_frf,
    frac,
    frac_frf,
    frequency_error,
    mac,
    pair_frequencies,
    pair_modes,
    paired_table,
)
from hybridfbsm.errors import DofMismatchError, GridError, KindError
from hybridfbsm.frf import FRF

RNG = np.random.default_rng(42)


def random_shapes(n_dof, n_modes, complex_=True, rng=RNG):
    phi = rng.standard_normal((n_dof, n_modes))
    if complex_:
        phi = phi + 1j * rng.standard_normal((n_dof, n_modes))
    return phi


# --------------------------------------------------------------------- MAC
def test_mac_hand_cases():
    assert mac([1.0, 0.0], [1.0, 1.0])[0, 0] == pytest.approx(0.5)
    assert mac([1.0, 0.0], [0.0, 1.0])[0, 0] == pytest.approx(0.0)
    assert mac([1.0, 2.0], [-2.0, -4.0])[0, 0] == pytest.approx(1.0)
    # complex: [1, j] against [1, 1]: |1 - j|^2 / (2 * 2) = 2 / 4
    assert mac([1.0, 1j], [1.0, 1.0])[0, 0] == pytest.approx(0.5)
    # complex-orthogonal: [1, j] and [1, -j] (a^H b = 1 + j*j... = 1 - 1 = 0)
    assert mac([1.0, 1j], [1.0, -1j])[0, 0] == pytest.approx(0.0, abs=1e-15)


def test_mac_identity_and_orthogonal_sets():
    q, _ = np.linalg.qr(random_shapes(8, 4))  # orthonormal complex columns
    m = mac(q, q)
    np.testing.assert_allclose(m, np.eye(4), atol=1e-12)
    phi = random_shapes(8, 5)
    np.testing.assert_allclose(np.diag(mac(phi, phi)), 1.0, rtol=1e-12)


def test_mac_invariant_to_complex_scaling():
    phi_a, phi_b = random_shapes(10, 4), random_shapes(10, 3)
    scale_a = np.array([2.0, -3j, 0.5 + 0.5j, -1e-6])
    scale_b = np.array([1e6j, -7.0, 0.1 - 2j])
    np.testing.assert_allclose(mac(phi_a * scale_a, phi_b * scale_b), mac(phi_a, phi_b), rtol=1e-10)
    assert mac(phi_a, phi_b).shape == (4, 3)
    assert np.all((mac(phi_a, phi_b) >= 0) & (mac(phi_a, phi_b) <= 1))


def test_automac_symmetric():
    phi = random_shapes(6, 4)
    m = automac(phi)
    np.testing.assert_allclose(m, m.T, rtol=1e-12)
    np.testing.assert_allclose(np.diag(m), 1.0, rtol=1e-12)


def test_mac_errors():
    with pytest.raises(CorrelationError):
        mac(np.ones((3, 2)), np.ones((4, 2)))
    with pytest.raises(CorrelationError):
        mac(np.zeros((3, 1)), np.ones((3, 1)))
    with pytest.raises(CorrelationError):
        mac([1.0, np.nan], [1.0, 1.0])


# ------------------------------------------------------------------- COMAC
def test_comac_identical_and_scaled_sets():
    phi = random_shapes(7, 3)
    np.testing.assert_allclose(comac(phi, phi), 1.0, rtol=1e-12)
    np.testing.assert_allclose(comac(phi, phi * np.array([-2.0, 3j, 1e-3])), 1.0, rtol=1e-10)


def test_comac_hand_case():
    # modes (columns) a1 = [1, 0], a2 = [0, 1]; b1 = [1, 0], b2 = [1, 1].
    # b2 scaled onto a2 by MSF = (b2^H a2)/(b2^H b2) = 1/2 -> [0.5, 0.5].
    # DOF 0: |1*1 + 0*0.5|^2 / ((1 + 0)(1 + 0.25)) = 0.8;  DOF 1: |0.5|^2 / (1 * 0.25) = 1
    a = np.array([[1.0, 0.0], [0.0, 1.0]])
    b = np.array([[1.0, 1.0], [0.0, 1.0]])
    np.testing.assert_allclose(comac(a, b), [0.8, 1.0], rtol=1e-12)
    with pytest.raises(CorrelationError):
        comac(a, b[:, :1])


# -------------------------------------------------------------------- FRFs
FREQ = np.linspace(10.0, 200.0, 400)


def sdof(fn, zeta=0.02):
    w, wn = 2 * np.pi * FREQ, 2 * np.pi * fn
    return 1.0 / (wn ** 2 - w ** 2 + 2j * zeta * wn * w)


def test_frac():
    h = sdof(80.0)
    assert frac(h, h) == pytest.approx(1.0)
    assert frac(h, (3 - 4j) * h) == pytest.approx(1.0)
    assert frac(h, sdof(120.0)) < 0.5
    # hand case over two lines: a = [1, 0], b = [1, 1] -> 1 / (1 * 2)
    assert frac(np.array([1.0, 0.0]), np.array([1.0, 1.0])) == pytest.approx(0.5)
    # per channel of a matrix
    data = np.stack([h, sdof(150.0)], axis=1)[:, :, None]  # (n_f, 2, 1)
    other = np.stack([2 * h, sdof(60.0)], axis=1)[:, :, None]
    f = frac(data, other)
    assert f.shape == (2, 1)
    assert f[0, 0] == pytest.approx(1.0) and f[1, 0] < 0.5
    with pytest.raises(CorrelationError):
        frac(h, h[:-1])


def test_csac_and_csf_per_line():
    a = np.stack([sdof(80.0), 2 * sdof(80.0), -sdof(80.0)], axis=1)  # (n_f, 3): one shape [1, 2, -1]
    np.testing.assert_allclose(csac(a, a), 1.0, rtol=1e-12)
    np.testing.assert_allclose(csf(a, a), 1.0, rtol=1e-12)
    # scaled by 2: shapes agree (CSAC 1), amplitudes not: CSF = 2 * 2 / (1 + 4) = 0.8
    np.testing.assert_allclose(csac(a, 2j * a), 1.0, rtol=1e-12)
    np.testing.assert_allclose(csf(a, 2 * a), 0.8, rtol=1e-12)
    # hand case at one line: [1, 0] against [1, 1]: CSAC 0.5, CSF 2*1 / (1 + 2) = 2/3
    x, y = np.array([[1.0, 0.0]]), np.array([[1.0, 1.0]])
    assert csac(x, y)[0] == pytest.approx(0.5) and csf(x, y)[0] == pytest.approx(2 / 3)
    # 3-D input: one input's column
    cube = np.stack([a, a * np.array([1.0, -1.0, 0.0])], axis=2)  # (n_f, 3, 2)
    np.testing.assert_allclose(csac(cube, cube, input_index=1), 1.0, rtol=1e-12)
    # shapes [1, 2, -1] and [1, -2, 0]: |1 - 4|^2 / (6 * 5) = 0.3 at every line
    np.testing.assert_allclose(csac(cube[:, :, :1], cube[:, :, 1:]), 0.3, rtol=1e-12)
    with pytest.raises(CorrelationError):
        csac(cube, cube)  # two inputs, no index
    # zero vectors give NaN, not an error
    z = np.zeros((1, 2))
    assert np.isnan(csac(z, y)[0]) and np.isnan(csf(z, z)[0])


def test_frf_wrappers_align_dofs():
    h = np.stack([sdof(80.0), 2 * sdof(80.0)], axis=1)[:, :, None]
    test = FRF(FREQ, h, ["1:+Z", "2:+Z"], ["1:+Z"])
    model = FRF(FREQ, h[:, ::-1], ["2:+Z", "1:+Z"], ["1:+Z"])  # same data, other order
    f = frac_frf(test, model)
    assert isinstance(f, pd.DataFrame) and list(f.index) == ["1:+Z", "2:+Z"]
    np.testing.assert_allclose(f.values, 1.0)
    np.testing.assert_allclose(csac_frf(test, model, input="1:+Z"), 1.0)
    np.testing.assert_allclose(csf_frf(test, model), 1.0)
    with pytest.raises(GridError):
        frac_frf(test, model.band(20, 150))
    with pytest.raises(KindError):
        frac_frf(test, model.to_kind("mobility"))
    with pytest.raises(DofMismatchError):
        frac_frf(test, FRF(FREQ, h, ["1:+Z", "3:+Z"], ["1:+Z"]))


# ----------------------------------------------------------------- pairing
F_TEST = np.array([10.0, 25.0, 26.0, 40.0, 61.0])
F_MODEL = np.array([10.5, 24.0, 27.0, 44.0, 80.0, 95.0])


def pairing_case():
    rng = np.random.default_rng(5)
    phi_model = random_shapes(12, 6, rng=rng)
    # test mode i resembles model mode TRUE[i] (plus noise); test mode 4 resembles nothing
    true = {0: 0, 1: 2, 2: 1, 3: 3}  # 25/26 Hz cross over: shapes decide
    phi_test = random_shapes(12, 5, rng=rng)
    for i, j in true.items():
        phi_test[:, i] = (1 + 1j) * phi_model[:, j] + 0.1 * random_shapes(12, 1, rng=rng)[:, 0]
    return phi_test, phi_model, true


@pytest.mark.parametrize("method", ["greedy", "hungarian"])
def test_pair_modes_one_to_one_window_threshold(method):
    phi_test, phi_model, true = pairing_case()
    pairs = pair_modes(F_TEST, phi_test, F_MODEL, phi_model, mac_min=0.6, freq_window=0.2, method=method)
    assert {tuple(p) for p in pairs} == set(true.items())
    assert len(set(pairs[:, 0])) == len(pairs) and len(set(pairs[:, 1])) == len(pairs)
    m = mac(phi_test, phi_model)
    for i, j in pairs:
        assert m[i, j] >= 0.6 and abs(F_MODEL[j] - F_TEST[i]) <= 0.2 * F_TEST[i]
    # a narrow window drops the 40 / 44 Hz pair (10 %), a high threshold drops all
    narrow = pair_modes(F_TEST, phi_test, F_MODEL, phi_model, freq_window=0.08, method=method)
    assert (3, 3) not in {tuple(p) for p in narrow}
    assert len(pair_modes(F_TEST, phi_test, F_MODEL, phi_model, mac_min=0.9999, method=method)) == 0


@pytest.mark.parametrize("method", ["greedy", "hungarian"])
def test_pair_modes_stable_under_shuffling(method):
    phi_test, phi_model, true = pairing_case()
    rng = np.random.default_rng(9)
    for _ in range(5):
        pt, pm = rng.permutation(len(F_TEST)), rng.permutation(len(F_MODEL))
        pairs = pair_modes(F_TEST[pt], phi_test[:, pt], F_MODEL[pm], phi_model[:, pm], method=method)
        back = {(int(pt[i]), int(pm[j])) for i, j in pairs}  # to the original indices
        assert back == set(true.items())


def test_pairing_prefers_highest_mac_in_conflict():
    # two test modes both like model mode 0; the better one gets it, the other takes mode 1
    phi_model = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
    phi_test = np.array([[1.0, 1.0], [0.05, 0.7], [0.0, 0.0]])
    pairs = pair_modes([10.0, 10.5], phi_test, [10.2, 10.4], phi_model, mac_min=0.3)
    assert [tuple(p) for p in pairs] == [(0, 0), (1, 1)]


def test_pair_frequencies():
    pairs = pair_frequencies(F_TEST, F_MODEL, freq_window=0.2)
    # nearest first, one-to-one: 10-10.5, 25-24, 26-27, 40-44; 61 has nothing within 20 %
    assert [tuple(p) for p in pairs] == [(0, 0), (1, 1), (2, 2), (3, 3)]
    rng = np.random.default_rng(1)
    pt, pm = rng.permutation(5), rng.permutation(6)
    shuffled = pair_frequencies(F_TEST[pt], F_MODEL[pm])
    assert {(int(pt[i]), int(pm[j])) for i, j in shuffled} == {tuple(p) for p in pairs}
    assert len(pair_frequencies([100.0], [150.0], freq_window=0.2)) == 0
    # one model mode, two test modes: the nearer test mode wins
    assert [tuple(p) for p in pair_frequencies([9.0, 10.2], [10.0])] == [(1, 0)]


def test_frequency_error():
    assert frequency_error(105.0, 100.0) == pytest.approx(5.0)
    np.testing.assert_allclose(frequency_error([90.0, 110.0], [100.0, 100.0]), [-10.0, 10.0])
    with pytest.raises(CorrelationError):
        frequency_error(1.0, 0.0)


def test_paired_table():
    m = np.array([[0.9, 0.1], [0.2, 0.8]])
    table = paired_table([20.0, 10.0], [0.01, 0.02], [11.0, 19.0], [[0, 1], [1, 0]], m, tags=["B", "A"])
    assert list(table.columns) == TABLE_COLUMNS
    assert list(table["tag"]) == ["A", "B"]  # by test frequency
    row = table.iloc[0]
    assert (row.test_mode, row.model_mode) == (1, 0)
    assert row.test_freq_hz == 10.0 and row.model_freq_hz == 11.0 and row.test_damping == 0.02
    assert row.error_percent == pytest.approx(10.0) and row.mac == pytest.approx(0.2)
    bare = paired_table([10.0], None, [12.0], [[0, 0]])
    assert np.isnan(bare["test_damping"][0]) and np.isnan(bare["mac"][0]) and bare["tag"][0] == "T0"
    with pytest.raises(CorrelationError):
        paired_table([10.0], None, [12.0], [[0, 3]])


def test_correlate_modes_end_to_end():
    phi_test, phi_model, true = pairing_case()
    table = correlate_modes(F_TEST, phi_test, F_MODEL, phi_model, test_damping=np.full(5, 0.01))
    assert {(r.test_mode, r.model_mode) for r in table.itertuples()} == set(true.items())
    assert np.all(table["mac"] > 0.9)
