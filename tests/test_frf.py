"""FRF container: selection, kind conversion against analytic SDOF FRFs, grids."""
import numpy as np
import pytest

from hybridfbsm import FRF, GridError, KindError, join, unit_factor

M, C, K = 2.0, 3.0, 8.0e4


def sdof(freq, power):
    """Analytic SDOF receptance/mobility/accelerance (e^{+jwt})."""
    w = 2 * np.pi * freq
    h = 1.0 / (K - w**2 * M + 1j * w * C)
    return {0: h, 1: 1j * w / (K - w**2 * M + 1j * w * C), 2: -(w**2) / (K - w**2 * M + 1j * w * C)}[power]


def frf_of(freq, power, kind):
    return FRF(freq, sdof(freq, power)[:, None, None], ["1:+X"], ["1:+X"], kind)


@pytest.mark.parametrize("src,dst", [(0, 1), (0, 2), (1, 2), (2, 0), (2, 1), (1, 0)])
def test_kind_conversions_match_analytic_sdof(src, dst):
    kinds = ["receptance", "mobility", "accelerance"]
    freq = np.linspace(1.0, 100.0, 400)
    got = frf_of(freq, src, kinds[src]).to_kind(kinds[dst]).data[:, 0, 0]
    np.testing.assert_allclose(got, sdof(freq, dst), rtol=1e-13)


def test_no_division_by_omega_at_zero_hz():
    freq = np.linspace(0.0, 10.0, 11)
    acc = frf_of(freq, 2, "accelerance")
    with pytest.raises(GridError, match="0 Hz"):
        acc.to_kind("receptance")
    rec = acc.to_kind("receptance", at_zero="drop")
    assert rec.freq[0] == 1.0
    np.testing.assert_allclose(rec.data[:, 0, 0], sdof(freq[1:], 0), rtol=1e-12)


def test_g_units_converted():
    freq = np.linspace(1.0, 50.0, 50)
    in_g = sdof(freq, 2) / 9.80665
    frf = FRF(freq, in_g[:, None, None] * unit_factor("g/N", "accelerance"), ["1:+X"], ["1:+X"], "accelerance")
    np.testing.assert_allclose(frf.to_kind("receptance").data[:, 0, 0], sdof(freq, 0), rtol=1e-12)
    with pytest.raises(KindError, match="receptance unit"):
        unit_factor("mm/N", "accelerance")


def test_sel_returns_frf_with_signs():
    freq = np.arange(1.0, 4.0)
    data = np.arange(12.0).reshape(3, 2, 2) + 0j
    f = FRF(freq, data, ["1:+X", "2:+Y"], ["1:+X", "2:+Y"])
    s = f.sel(outputs=["2:-Y"], inputs=["1:+X"])
    assert isinstance(s, FRF) and s.outputs.labels == ["2:-Y"]
    np.testing.assert_array_equal(s.data[:, 0, 0], -data[:, 1, 0])


def test_grid_checks():
    with pytest.raises(GridError, match="not strictly increasing at line 2"):
        FRF([1.0, 2.0, 2.0], np.zeros((3, 1, 1)), ["1:+X"], ["1:+X"])
    with pytest.raises(GridError, match="shape"):
        FRF([1.0, 2.0], np.zeros((3, 1, 1)), ["1:+X"], ["1:+X"])


def test_resample_is_explicit_and_exact_for_linear_data():
    freq = np.linspace(0.0, 10.0, 11)
    data = (freq * (1 + 2j))[:, None, None]
    f = FRF(freq, data, ["1:+X"], ["1:+X"])
    r = f.resample(np.array([0.5, 2.25, 9.0]))
    np.testing.assert_allclose(r.data[:, 0, 0], np.array([0.5, 2.25, 9.0]) * (1 + 2j))
    with pytest.raises(GridError, match="outside"):
        f.resample(np.array([5.0, 11.0]))


def test_join_and_reciprocity():
    freq = np.linspace(1.0, 20.0, 20)
    Kmat = np.array([[2e4, -1e4], [-1e4, 1e4]])
    Mmat = np.diag([1.0, 0.5])
    w = 2 * np.pi * freq
    Y = np.linalg.inv(Kmat[None] - w[:, None, None] ** 2 * Mmat[None] + 1j * w[:, None, None] * 0.01 * Kmat[None])
    a = FRF(freq, Y[:, :, :1], ["1:+X", "2:+X"], ["1:+X"])
    b = FRF(freq, Y[:, :, 1:], ["1:+X", "2:+X"], ["2:+X"])
    full = join([a, b], along="inputs")
    assert full.inputs.labels == ["1:+X", "2:+X"]
    assert full.reciprocity() < 1e-12
    skew = full.replace(data=full.data * np.array([[1, 1.1], [1, 1]]))
    assert skew.reciprocity() > 0.05


def test_sel_by_label_keeps_stored_coordinates_and_group():
    from hybridfbsm import Dof
    outs = [Dof(1, 0, 1, "hull", (0.1, 0.2, 0.3)), Dof(2, 1, 1, "hull", (0.4, 0.5, 0.6))]
    f = FRF(np.arange(1.0, 4.0), np.ones((3, 2, 1)), outs, [Dof(1, 0, 1, "hull", (0.1, 0.2, 0.3))])
    by_label = f.sel(outputs=["2:-Y", "1:+X"], inputs=["1:+X"])
    by_dof = f.sel(outputs=[Dof(2, 1, -1, "hull"), outs[0]], inputs=f.inputs)
    for s in (by_label, by_dof):
        assert [d.coord for d in s.outputs] == [(0.4, 0.5, 0.6), (0.1, 0.2, 0.3)]
        assert s.outputs.full_labels == ["hull/2:-Y", "hull/1:+X"] and s.inputs[0].coord == (0.1, 0.2, 0.3)
