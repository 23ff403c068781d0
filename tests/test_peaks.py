"""Peak picking against closed-form modal models.

Every expected value is a parameter of the synthesised model (natural
frequency, damping ratio, mode shape), never a result of the code under test.
"""
import numpy as np
import pandas as pd
import pytest
from scipy.signal import find_peaks as sp_find_peaks

from hybridfbsm.errors import GridError, HybridFBSMError
from hybridfbsm.frf import FRF
from hybridfbsm.peaks import (
    PeakError,
    PeakTable,
    cmif,
    find_peaks,
    noise_level,
    operating_shapes,
    pick_peaks,
    pick_shapes,
    sum_indicator,
)

# ----------------------------------------------------------------- the model
# five modes; 95 and 97.85 Hz are 3 % apart with 1 % damping
FN = np.array([40.0, 95.0, 97.85, 160.0, 260.0])
ZETA = np.array([0.010, 0.010, 0.010, 0.015, 0.020])
PHI = np.array([[1.0, 0.8, -0.6, 0.5, 0.7],
                [0.5, -0.9, 0.7, -0.8, 0.4],
                [-0.7, 0.4, 0.9, 0.6, -0.5]])
FREQ = np.arange(1.0, 350.0, 0.25)


def modal_frf(freq, fn, zeta, phi_out, phi_in, power=0):
    """Closed form sum_r phi_o phi_i / (wn^2 - w^2 + 2j zeta wn w), times (jw)^power.

    Returns (n_f, n_out, n_in).
    """
    w = 2 * np.pi * np.asarray(freq)[:, None]
    wn = 2 * np.pi * np.asarray(fn)[None, :]
    q = 1.0 / (wn ** 2 - w ** 2 + 2j * np.asarray(zeta) * wn * w)  # (n_f, n_modes)
    h = np.einsum("or,ir,fr->foi", np.atleast_2d(phi_out), np.atleast_2d(phi_in), q)
    return h * ((1j * w[:, :, None]) ** power)


def complex_noise(rng, shape):
    """Circular complex Gaussian noise of unit standard deviation."""
    return (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) / np.sqrt(2)


H00 = modal_frf(FREQ, FN, ZETA, PHI[0:1], PHI[0:1])[:, 0, 0]


def assert_matches_modes(table, fn, zeta, f_rtol=0.002, z_rtol=0.10, must=None, near=3.0):
    """Every mode in ``must`` found within tolerance; no peak far from a true mode.

    A reported peak counts as invented when it lies more than ``near``
    half-power bandwidths (zeta * fn) from every true mode.
    """
    must = np.arange(len(fn)) if must is None else np.asarray(must)
    f = table.frequency_hz
    for r in must:
        k = np.argmin(np.abs(f - fn[r]))
        assert len(f) and abs(f[k] / fn[r] - 1) < f_rtol, f"mode {fn[r]} Hz: nearest peak {f[k] if len(f) else None}"
        assert abs(table.damping[k] / zeta[r] - 1) < z_rtol, f"mode {fn[r]} Hz: damping {table.damping[k]}"
    dist = np.abs(f[:, None] - fn[None, :]) / (zeta * fn)[None, :]
    assert np.all(dist.min(axis=1) <= near), f"invented peaks at {f[dist.min(axis=1) > near]} Hz"
    # one peak per mode at most
    assert len(np.unique(dist.argmin(axis=1))) == len(f)


# ------------------------------------------------------------------- SDOF
@pytest.mark.parametrize("power", [0, 1, 2])
@pytest.mark.parametrize("zeta, df", [(0.02, 0.5), (0.001, 0.5)])  # 0.1 %: 0.25 line per half-bandwidth
def test_sdof_fit_exact_without_noise(power, zeta, df):
    fn = 123.4
    freq = np.arange(50.0, 200.0, df)
    h = modal_frf(freq, [fn], [zeta], [[1.0]], [[1.0]], power)[:, 0, 0]
    t = find_peaks(freq, h)
    assert len(t) == 1 and t.method[0] == "fit"
    assert t.frequency_hz[0] == pytest.approx(fn, rel=1e-7)
    assert t.damping[0] == pytest.approx(zeta, rel=1e-6)


def test_sdof_halfpower_without_noise():
    fn, zeta = 123.4, 0.01
    freq = np.arange(50.0, 200.0, 0.1)
    h = modal_frf(freq, [fn], [zeta], [[1.0]], [[1.0]], power=1)[:, 0, 0]  # mobility peaks at fn
    t = find_peaks(freq, h, refine="halfpower")
    assert len(t) == 1 and t.method[0] == "halfpower"
    assert t.frequency_hz[0] == pytest.approx(fn, rel=2e-5)
    assert t.damping[0] == pytest.approx(zeta, rel=0.01)
    # peak value of a mobility: 1 / (2 zeta wn)
    assert t.amplitude[0] == pytest.approx(1 / (2 * zeta * 2 * np.pi * fn), rel=1e-3)


def test_real_indicator_uses_halfpower():
    fn, zeta = 80.0, 0.015
    freq = np.arange(20.0, 150.0, 0.1)
    mag = np.abs(modal_frf(freq, [fn], [zeta], [[1.0]], [[1.0]], power=1)[:, 0, 0])
    t = find_peaks(freq, mag)
    assert t.method[0] == "halfpower"
    assert t.frequency_hz[0] == pytest.approx(fn, rel=5e-5)
    assert t.damping[0] == pytest.approx(zeta, rel=0.01)
    with pytest.raises(PeakError):
        find_peaks(freq, mag, refine="fit")


# ------------------------------------------------------------ MDOF + noise
def test_mdof_without_noise():
    t = find_peaks(FREQ, H00)
    assert len(t) == 5
    assert_matches_modes(t, FN, ZETA, f_rtol=5e-4, z_rtol=0.01)


def clear_modes(h_clean, sigma_db, k=10.0):
    """Modes of FN whose noise-free |H| has a maximum (within 0.5 %) standing
    ``k`` noise deviations (dB) above its surroundings: the ones that must be found."""
    y = 20 * np.log10(np.abs(h_clean))
    lines, props = sp_find_peaks(y, prominence=0)
    strong = FREQ[lines][props["prominences"] >= k * sigma_db]
    return [r for r, f in enumerate(FN) if np.any(np.abs(strong / f - 1) < 0.005)]


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("channel", [(0, 0), (1, 1), (2, 2), (0, 1)])
def test_mdof_relative_noise(seed, channel):
    """2 % complex Gaussian output noise, relative to the response at each line."""
    rng = np.random.default_rng(seed)
    o, i = channel
    h = modal_frf(FREQ, FN, ZETA, PHI[o:o + 1], PHI[i:i + 1])[:, 0, 0]
    # relative noise of 2 %: std of 20 log10 |h| is 8.686 * 0.02 / sqrt(2) dB
    must = clear_modes(h, 20 / np.log(10) * 0.02 / np.sqrt(2))
    # all five in channels 0-0 and 0-1; in 2-2, 95 Hz is a 0.65 dB bump on 97.85 Hz
    assert len(must) >= (5 if channel in [(0, 0), (0, 1)] else 3)
    t = find_peaks(FREQ, h * (1 + 0.02 * complex_noise(rng, h.shape)))
    assert_matches_modes(t, FN, ZETA, must=must)


@pytest.mark.parametrize("seed", range(6))
def test_mdof_additive_noise(seed):
    """Additive noise of 2 % of the RMS of |H|: modes well above it are found, none invented."""
    rng = np.random.default_rng(100 + seed)
    sigma = 0.02 * np.sqrt(np.mean(np.abs(H00) ** 2))
    h = H00 + sigma * complex_noise(rng, H00.shape)
    # peak of each modal term alone, in noise deviations
    peak_snr = PHI[0] ** 2 / (2 * ZETA * (2 * np.pi * FN) ** 2) / sigma
    clear = np.flatnonzero(peak_snr > 30)
    assert len(clear) >= 3  # the test means something
    t = find_peaks(FREQ, h)
    assert_matches_modes(t, FN, ZETA, must=clear)


def test_hump_without_resonance_is_not_a_peak():
    """Channel 0-1 has a broad maximum near 345 Hz above its last anti-resonance: no mode."""
    h = modal_frf(FREQ, FN, ZETA, PHI[0:1], PHI[1:2])[:, 0, 0]
    t = find_peaks(FREQ, h)
    assert_matches_modes(t, FN, ZETA, f_rtol=5e-4, z_rtol=0.01)
    loose = find_peaks(FREQ, h, confirm=False)
    assert np.any(loose.frequency_hz > 300) and np.all(loose.method[loose.frequency_hz > 300] == "halfpower")


def test_accelerance_with_noise():
    rng = np.random.default_rng(7)
    h = modal_frf(FREQ, FN, ZETA, PHI[1:2], PHI[1:2], power=2)[:, 0, 0]
    h = h * (1 + 0.02 * complex_noise(rng, h.shape))
    assert_matches_modes(find_peaks(FREQ, h), FN, ZETA)


def test_many_channels_common_poles():
    """20 outputs (more than the principal responses kept by the fit), 2 % relative noise."""
    rng = np.random.default_rng(21)
    fn, zeta = np.array([30.0, 75.0, 140.0, 210.0]), np.array([0.01, 0.02, 0.015, 0.01])
    phi = rng.standard_normal((20, 4))
    data = modal_frf(FREQ, fn, zeta, phi, phi[:2])
    data = data * (1 + 0.02 * complex_noise(rng, data.shape))
    frf = FRF(FREQ, data, [f"{i + 1}:+Z" for i in range(20)], ["1:+Z", "2:+Z"])
    for method in ("sum", "cmif"):
        t = pick_peaks(frf, method)
        assert len(t) == 4 and np.all(t.method == "fit")
        assert_matches_modes(t, fn, zeta)


@pytest.mark.parametrize("seed", range(10))
def test_no_peaks_from_noise_alone(seed):
    rng = np.random.default_rng(seed)
    assert len(find_peaks(FREQ, complex_noise(rng, FREQ.shape))) == 0
    flat = 1e-3 * (1 + 0.05 * complex_noise(rng, FREQ.shape))  # a flat response with noise
    assert len(find_peaks(FREQ, flat)) == 0
    assert len(find_peaks(FREQ, np.abs(flat))) == 0


def test_noise_level_estimates_the_noise():
    rng = np.random.default_rng(3)
    sigma = 1e-6
    h = H00 + sigma * complex_noise(rng, H00.shape)
    sig, _ = noise_level(h)
    # the magnitude noise of circular complex noise of std sigma is sigma / sqrt(2)
    assert np.median(sig) == pytest.approx(sigma / np.sqrt(2), rel=0.15)
    _, sig_db = noise_level(H00 * (1 + 0.02 * complex_noise(rng, H00.shape)))
    # relative noise 0.02: |h| noise 0.02/sqrt(2) relative, i.e. 8.686 * 0.0141 dB
    assert np.median(sig_db) == pytest.approx(20 / np.log(10) * 0.02 / np.sqrt(2), rel=0.15)


# ------------------------------------------------------------------ options
def test_band_and_max_peaks():
    t = find_peaks(FREQ, H00, f_min=90, f_max=200)
    np.testing.assert_allclose(t.frequency_hz, FN[1:4], rtol=5e-4)
    t = find_peaks(FREQ, H00, max_peaks=2)
    assert len(t) == 2
    # the two most prominent modes of H00: 40 Hz and 95 Hz (largest phi^2 / (zeta wn^2))
    np.testing.assert_allclose(t.frequency_hz, FN[:2], rtol=5e-4)


def test_noise_floor_given():
    rng = np.random.default_rng(11)
    sigma = 2e-7
    h = H00 + sigma * complex_noise(rng, H00.shape)
    t = find_peaks(FREQ, h, noise_floor=sigma / np.sqrt(2))
    assert_matches_modes(t, FN, ZETA)
    # a floor far above every peak leaves nothing
    assert len(find_peaks(FREQ, h, noise_floor=1.0)) == 0


def test_peak_table_frame_and_len():
    t = find_peaks(FREQ, H00)
    df = t.to_frame()
    assert isinstance(df, pd.DataFrame) and len(df) == len(t) == 5
    assert {"frequency_hz", "damping", "amplitude"} <= set(df.columns)
    assert np.all(np.diff(df["frequency_hz"]) > 0)
    assert len(PeakTable.empty()) == 0


def test_errors():
    with pytest.raises(GridError):
        find_peaks(FREQ, H00[:-1])
    with pytest.raises(GridError):
        find_peaks(FREQ[::-1], H00)
    with pytest.raises(PeakError):
        find_peaks(FREQ, -np.abs(H00))
    with pytest.raises(PeakError):
        find_peaks(FREQ, H00, refine="circle")
    h = H00.copy()
    h[10] = np.nan
    with pytest.raises(HybridFBSMError):
        find_peaks(FREQ, h)


# --------------------------------------------------------------- indicators
def test_sum_indicator_and_cmif_rank_one():
    rng = np.random.default_rng(0)
    a = rng.standard_normal(4) + 1j * rng.standard_normal(4)
    b = rng.standard_normal(2) + 1j * rng.standard_normal(2)
    q = modal_frf(FREQ, [100.0], [0.01], [[1.0]], [[1.0]])[:, 0, 0]
    data = q[:, None, None] * np.outer(a, b)[None]
    s = cmif(data)
    assert s.shape == (len(FREQ), 2)
    np.testing.assert_allclose(s[:, 0], np.abs(q) * np.linalg.norm(a) * np.linalg.norm(b), rtol=1e-10)
    assert np.all(s[:, 1] <= 1e-12 * s[:, 0].max())
    np.testing.assert_allclose(sum_indicator(data), np.abs(q) * np.abs(np.outer(a, b)).sum(), rtol=1e-12)


# two close modes, 1 % apart at 1 % damping: one peak in |H|, two in the CMIF
FN2 = np.array([60.0, 100.0, 101.0, 150.0])
ZETA2 = np.full(4, 0.01)
PHI2 = np.array([[0.5, 1.0, 0.3, 0.4],
                 [0.4, 0.2, 1.0, -0.5],
                 [-0.3, 0.5, -0.6, 0.8],
                 [0.6, -0.3, 0.4, 0.3]])
FREQ2 = np.arange(20.0, 200.0, 0.1)
OUT2 = [f"{i + 1}:+Z" for i in range(4)]


def close_mode_frf(seed=None):
    data = modal_frf(FREQ2, FN2, ZETA2, PHI2, PHI2[:2])  # references at DOFs 1 and 2
    if seed is not None:
        data = data * (1 + 0.02 * complex_noise(np.random.default_rng(seed), data.shape))
    return FRF(FREQ2, data, OUT2, OUT2[:2])


def test_cmif_curves_separate_close_modes():
    frf = close_mode_frf()
    s = cmif(frf.data)
    band = (FREQ2 > 97) & (FREQ2 < 104)
    # the sum of |H| shows one peak between 97 and 104 Hz; each CMIF curve shows one, apart
    assert len(find_peaks(FREQ2[band], sum_indicator(frf.data)[band])) == 1
    p1 = find_peaks(FREQ2[band], s[band, 0]).frequency_hz
    p2 = find_peaks(FREQ2[band], s[band, 1]).frequency_hz
    assert len(p1) == 1 and len(p2) == 1
    assert abs(p1[0] - p2[0]) > 0.3
    # sorted singular values: first >= second everywhere
    assert np.all(s[:, 0] >= s[:, 1])


@pytest.mark.parametrize("seed", [None, 0, 1, 2, 3])
def test_pick_peaks_cmif_two_curves_finds_close_modes(seed):
    frf = close_mode_frf(seed)
    t = pick_peaks(frf, "cmif", n_curves=2)
    assert len(t) == 4
    assert_matches_modes(t, FN2, ZETA2)
    # the sum indicator sees one mode in the pair
    ts = pick_peaks(frf, "sum")
    assert np.sum(np.abs(ts.frequency_hz - 100.5) < 2) == 1


def test_pick_peaks_single_and_errors():
    frf = close_mode_frf()
    t = pick_peaks(frf, "single", output="3:+Z", input="1:+Z")
    assert_matches_modes(t, FN2, ZETA2, must=[0, 3])  # the close pair may show as one peak
    t_idx = pick_peaks(frf, "single", output=2, input=0)
    np.testing.assert_allclose(t_idx.frequency_hz, t.frequency_hz)
    with pytest.raises(PeakError):
        pick_peaks(frf, "single")
    with pytest.raises(PeakError):
        pick_peaks(frf, "best")
    with pytest.raises(PeakError):
        pick_peaks(frf.data, "sum")
    with pytest.raises(PeakError):
        pick_peaks(frf, "sum", promince=3)
    band = pick_peaks(frf, "cmif", n_curves=2, f_min=90, f_max=120)
    assert np.all((band.frequency_hz >= 90) & (band.frequency_hz <= 120)) and len(band) == 2


# ------------------------------------------------------------------- shapes
def test_operating_shapes_quadrature():
    data = modal_frf(FREQ, FN, ZETA, PHI, PHI[:1])  # 3 outputs, 1 input
    # well-separated modes: 40, 160, 260 Hz
    sel = [0, 3, 4]
    shapes = operating_shapes(FREQ, data, FN[sel], input_index=0)
    assert shapes.shape == (3, 3)
    for c, r in enumerate(sel):
        expected = PHI[:, r] / PHI[np.argmax(np.abs(PHI[:, r])), r]
        np.testing.assert_allclose(shapes[:, c], expected, atol=0.05)
    assert np.allclose(np.abs(shapes).max(axis=0), 1.0)
    # mobility: the real part carries the shape
    mob = FRF(FREQ, data * (2j * np.pi * FREQ)[:, None, None], ["1:+Z", "2:+Z", "3:+Z"], ["1:+Z"],
              kind="mobility")
    np.testing.assert_allclose(pick_shapes(mob, FN[sel]), shapes, atol=0.05)
    with pytest.raises(GridError):
        operating_shapes(FREQ, data, [1000.0])


@pytest.mark.parametrize("n_lines", [1, 4])
def test_pick_peaks_on_too_few_lines_names_the_source(n_lines):
    from hybridfbsm import FRF

    frf = FRF(np.arange(1.0, n_lines + 1), np.ones((n_lines, 1, 1)), ["1:+X"], ["1:+X"], source="short.uff")
    with pytest.raises(GridError, match=f"short.uff: peak search needs at least 5 lines, got {n_lines}"):
        pick_peaks(frf)


def test_all_zero_signal_has_no_peak():
    freq = np.linspace(1.0, 100.0, 200)
    assert len(find_peaks(freq, np.zeros(200))) == 0
    assert len(find_peaks(freq, np.zeros(200, complex))) == 0


@pytest.mark.parametrize("shape", [(400, 12, 2), (300, 8, 3), (60, 1, 4), (1, 5, 2)])
def test_tracked_cmif_follows_the_greatest_overlap_line_by_line(shape):
    """Tracked curves: at each line the order that best matches the previous line's (reordered) vectors."""
    from scipy.optimize import linear_sum_assignment

    from hybridfbsm.peaks.indicators import _svd

    rng = np.random.default_rng(sum(shape))
    data = np.cumsum(rng.standard_normal(shape) + 1j * rng.standard_normal(shape), axis=0)  # smooth, crossing curves
    u, s, vh = np.linalg.svd(data, full_matrices=False)
    for k in range(1, len(s)):  # the definition, one line at a time
        cols = linear_sum_assignment(-np.abs(u[k - 1].conj().T @ u[k]))[1]
        u[k], s[k], vh[k] = u[k][:, cols], s[k][cols], vh[k][cols, :]
    got = _svd(data, tracked=True)
    for a, b in zip(got, (u, s, vh), strict=True):
        np.testing.assert_array_equal(a, b)
    assert len(s) < 2 or s.shape[1] < 2 or not np.all(np.diff(s, axis=1) <= 0)  # tracking did reorder some lines
