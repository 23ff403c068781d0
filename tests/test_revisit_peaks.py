"""A clear FRF peak that the automatic selection left out is looked at again (modal_id.revisit).

The truth is a modal sum written here: six modes on six outputs and two
references. The 104 Hz mode moves the axial outputs only and is excited by
the second (axial) reference only, which at 104 Hz sees a fifth of the
lateral reference's response to the broad 97 Hz mode: over the whole FRF
matrix its own response is below the selection's weak-mode share (0.25), so
the selection drops it, while the CMIF peak picker finds it as a clear peak.
"""
from types import SimpleNamespace

import numpy as np
import pytest

from hybridfbsm import FRF
from hybridfbsm import modal_id as mid
from hybridfbsm.correlate import mac
from hybridfbsm.modal_id import identify_modes
from hybridfbsm.modal_id.revisit import LOCAL_REFIT, PEAK_ESTIMATE, missing_peaks, revisit_peaks
from hybridfbsm.peaks import pick_peaks

FREQ = [30.0, 62.0, 97.0, 104.0, 150.0, 210.0]
ZETA = [0.01, 0.012, 0.03, 0.008, 0.01, 0.012]


def _modal_sum(freq, sigma=0.0, noise=0.01, seed=0):
    """Accelerance of the six modes at ``s = j w + sigma`` (sigma: an exponential window), plus noise."""
    rng = np.random.default_rng(seed)
    phi = rng.standard_normal((6, 6))
    phi[:, 3] = [0, 0, 0, 0, 1.0, 0.8]
    phi[4:, [0, 1, 2, 4, 5]] *= 0.05
    part = np.array([[1, 1, 3, 0.0, 1, 1], [0.02, 0.02, 0.02, 0.1, 0.02, 0.02]])
    s = 2j * np.pi * freq + sigma
    h = np.zeros((len(freq), 6, 2), complex)
    for k, (f, z) in enumerate(zip(FREQ, ZETA, strict=True)):
        w = 2 * np.pi * f
        lam = complex(-z * w, w * np.sqrt(1 - z * z))
        a = np.outer(phi[:, k], part[:, k]) / (2j * w)
        h += s[:, None, None] ** 2 * (a / (s - lam)[:, None, None] + a.conj() / (s - np.conj(lam))[:, None, None])
    h += noise * np.abs(h).mean() * (rng.standard_normal(h.shape) + 1j * rng.standard_normal(h.shape))
    outs = [f"{i + 1}:+Y" for i in range(4)] + ["5:+X", "6:+X"]
    return FRF(freq, h, outs, ["1:+Y", "1:+X"], kind="accelerance"), phi


@pytest.fixture(scope="module")
def case():
    frf, phi = _modal_sum(np.arange(1, 3001) * 0.1)
    est = identify_modes(frf, band=(2, 300), weighting="rms")
    peaks = pick_peaks(frf, method="cmif", n_curves=2, prominence=6.0)
    return frf, phi, est, peaks


def test_the_selection_leaves_out_a_clear_peak(case):
    _, _, est, peaks = case
    assert np.min(np.abs(peaks.frequency_hz - 104.0)) < 0.05  # the peak picker finds it
    assert np.min(np.abs(est.frequency_hz - 104.0)) > 5.0  # the selection does not
    assert missing_peaks(est.frequency_hz, peaks.frequency_hz, peaks.damping) == [
        int(np.argmin(np.abs(peaks.frequency_hz - 104.0)))]


def test_a_local_refit_gives_the_left_out_mode_and_keeps_the_others(case):
    frf, phi, est, peaks = case
    new = revisit_peaks(frf, est, peaks.frequency_hz, peaks.damping, (2, 300))
    assert new.n_modes == est.n_modes + 1 == 6
    np.testing.assert_allclose(new.frequency_hz, FREQ, rtol=1e-3)
    k = int(np.argmin(np.abs(new.frequency_hz - 104.0)))
    assert new.damping[k] == pytest.approx(0.008, rel=0.1)
    assert mac(new.shapes[:, k], phi[:, 3])[0, 0] > 0.99
    assert [r["how"] for r in new.extra["revisited"]] == [LOCAL_REFIT]
    # the other modes keep their frequencies and damping (their poles are kept; only the shapes are refitted)
    others = np.delete(np.arange(6), k)
    np.testing.assert_allclose(new.frequency_hz[others], est.frequency_hz, rtol=1e-12)
    assert revisit_peaks(frf, new, peaks.frequency_hz, peaks.damping, (2, 300)) is new  # nothing left to add


def test_without_a_local_mode_the_peak_is_kept_as_an_estimate_window_taken_out(monkeypatch):
    """Local fit finding nothing (forced): the pole comes from the peak, then corrected for the window's decay."""
    sigma = 0.5
    frf, _ = _modal_sum(np.arange(1, 3001) * 0.1, sigma=sigma)
    est = identify_modes(frf, band=(2, 300), weighting="rms", window_decay=sigma)
    peaks = pick_peaks(frf, method="cmif", n_curves=2, prominence=6.0)
    k = missing_peaks(est.frequency_hz, peaks.frequency_hz, peaks.damping)
    assert len(k) == 1
    fp, zp = peaks.frequency_hz[k[0]], peaks.damping[k[0]]
    monkeypatch.setattr(mid, "identify_modes", lambda frf, band, **kw: SimpleNamespace(n_modes=0))
    new = revisit_peaks(frf, est, peaks.frequency_hz, peaks.damping, (2, 300), window_decay=sigma)
    note = new.extra["revisited"][0]
    assert note["how"] == PEAK_ESTIMATE and note["peak_hz"] == fp
    w = 2 * np.pi * fp
    expect = complex(-zp * w + sigma, w * np.sqrt(1 - zp * zp))
    j = int(np.argmin(np.abs(new.frequency_hz - fp)))
    assert new.poles[j] == pytest.approx(expect, rel=1e-12)
    assert new.damping[j] < zp  # the window's damping taken out
    assert abs(new.frequency_hz[j] - 104.0) < 0.1
