"""hybridfbsm.peaks.maxima against scipy.signal (find_peaks, peak_prominences, peak_widths).

The peak search uses its own local maxima, prominences and widths so that
it need not import scipy.signal (and with it scipy.stats); they must equal
scipy's on every kind of signal: noise, random walks, plateaus, short ones.
"""
import numpy as np
import pytest
from scipy.signal import find_peaks

from hybridfbsm.peaks.maxima import local_maxima, prominences, widths


def _signals():
    rng = np.random.default_rng(7)
    for trial in range(600):
        n = int(rng.integers(3, 250))
        x = rng.standard_normal(n)
        if trial % 3 == 0:
            x = np.round(x)                      # plateaus and equal minima
        if trial % 4 == 0:
            x = np.cumsum(x)                     # long walks
        yield x
    yield np.array([0.0, 1.0, 1.0, 1.0, 0.0])      # a flat top: its middle
    yield np.array([0.0, 1.0, 1.0, 0.0, 2.0, 2.0])  # a flat top of two; a plateau at the end is no peak
    yield np.array([3.0, 1.0, 2.0, 1.0, 3.0])
    yield np.ones(6)


def test_maxima_prominences_and_widths_equal_scipy_signal():
    n_peaks = 0
    for x in _signals():
        idx, props = find_peaks(x, prominence=0.0, width=0.0, rel_height=0.5)
        got = local_maxima(x)
        np.testing.assert_array_equal(got, idx)
        prom, left, right = prominences(x, got)
        np.testing.assert_array_equal(prom, props["prominences"])
        np.testing.assert_array_equal(left, props["left_bases"])
        np.testing.assert_array_equal(right, props["right_bases"])
        np.testing.assert_allclose(widths(x, got, prom, left, right, 0.5), props["widths"], rtol=1e-13, atol=1e-13)
        n_peaks += len(idx)
    assert n_peaks > 5000  # the comparison saw many peaks


@pytest.mark.parametrize("rel_height", [0.25, 1.0])
def test_widths_at_other_heights_equal_scipy_signal(rel_height):
    from scipy.signal import peak_widths

    x = np.cumsum(np.random.default_rng(1).standard_normal(400))
    idx = local_maxima(x)
    prom, left, right = prominences(x, idx)
    np.testing.assert_allclose(widths(x, idx, prom, left, right, rel_height), peak_widths(x, idx, rel_height)[0],
                               rtol=1e-13, atol=1e-13)


def test_no_maxima():
    assert len(local_maxima(np.array([1.0, 2.0]))) == 0
    assert len(local_maxima(np.arange(10.0))) == 0
    assert all(len(a) == 0 for a in prominences(np.arange(5.0), np.zeros(0, int)))
