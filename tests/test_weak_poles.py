"""Nothing invented: a pole stable in far fewer orders than the file's modes, or with a damping far from its
neighbours' and a low MPC, is a weak pole, not a mode.

Real data (tests/data/real/pyuff-beam-frf, a measured beam, three FRFs): with unit equation weights on the whole
record, the pole fit finds a 901 Hz pole stable in 9 of the 60 orders, where the beam's six modes are stable in
39-49, with ten times their damping; no FRF has a peak there (the |H| peaks are at 52-959 Hz, an anti-resonance
near 819 Hz). The independent counterpart: the peer library sdypy-EMA's LSCF poles picked at the peaks.
"""
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from hybridfbsm import importers
from hybridfbsm.cli import main
from hybridfbsm.modal_id import SelectionRules, identify_modes
from hybridfbsm.modal_id.selection import Selected, weak_poles
from hybridfbsm.peaks import pick_peaks

BEAM = Path(__file__).parent / "data" / "real" / "pyuff-beam-frf" / "measurement_lf.uff"


def _peer(frf, band, approx):
    try:
        from sdypy import EMA
    except ImportError:
        pytest.fail("the peer library sdypy-EMA is needed for the real-beam comparison: pip install sdypy-ema")
    model = EMA.Model(frf=frf.data.reshape(len(frf.freq), -1).T, freq=frf.freq, lower=band[0], upper=band[1],
                      pol_order_high=40, frf_form=frf.kind)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model.get_poles(show_progress=False)
        model.select_closest_poles(approx)
    return np.asarray(model.nat_freq)


@pytest.mark.parametrize("weighting, max_order", [("none", None), ("rms", 80)])
def test_the_beam_has_no_mode_without_a_counterpart_and_all_counterparts_found(weighting, max_order):
    frf = importers.read(BEAM)
    est = identify_modes(frf, max_order=max_order, weighting=weighting)
    peaks = pick_peaks(frf, f_min=30, f_max=1000)
    f_peer = _peer(frf, (30, 1000), peaks.frequency_hz)
    assert est.n_modes == len(peaks) == len(f_peer) == 6
    np.testing.assert_allclose(est.frequency_hz, f_peer, rtol=5e-4)
    (weak,) = est.extra["weak_poles"]
    assert weak["weak"] is True and abs(weak["frequency_hz"] - 901.0) < 1.0
    assert weak["damping"] > 5 * np.median(est.damping)


def test_the_rule_is_a_share_of_the_other_modes_orders():
    def chosen(orders, zeta, f=(10.0, 20.0, 30.0, 40.0)):
        f, z = np.asarray(f), np.asarray(zeta, float)
        w = 2 * np.pi * f
        return Selected(-z * w + 1j * w, f, z, np.ones((len(f), 1), complex), np.asarray(orders),
                        np.asarray(orders))

    rules = SelectionRules()
    ok = np.ones(4)
    # 9 of a median 45: 0.2 < 0.25; 12 of 45: 0.27, kept
    assert [bool(r) for r in weak_poles(chosen([45, 9, 44, 46], [0.01] * 4), ok, rules)] == [False, True, False, False]
    assert not any(weak_poles(chosen([45, 12, 44, 46], [0.01] * 4), ok, rules))
    # ten times the neighbours' damping: weak with a low MPC only
    z = [0.01, 0.1, 0.01, 0.01]
    assert not any(weak_poles(chosen([45] * 4, z), ok, rules))
    why = weak_poles(chosen([45] * 4, z), np.array([1.0, 0.9, 1.0, 1.0]), rules)
    assert why[1].startswith("damping 10.0 x") and not any(why[k] for k in (0, 2, 3))


def test_modal_json_lists_the_weak_pole_with_weak_true(capsys):
    assert main(["modal", str(BEAM), "--weighting", "none", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["weak"] for r in rows] == [False] * 6 + [True]
    assert abs(rows[-1]["frequency_hz"] - 901.0) < 1.0 and "stable in 9 orders" in rows[-1]["reason"]
