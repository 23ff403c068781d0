"""Modal identification (pLSCF + selection + LSFD) against independent truths.

Truths: modes that synthesised the data (closed-form modal superposition),
pure noise (no modes), FE eigenvalues of a chain, the peer library
sdypy-EMA's LSCF on the two real measured beams, and file round trips.
"""
import warnings
from pathlib import Path

import numpy as np
import pytest

from hybridfbsm import importers
from hybridfbsm.correlate import mac
from hybridfbsm.dofs import DofTable
from hybridfbsm.errors import FormatError, GridError
from hybridfbsm.frf import FRF
from hybridfbsm.modal import ModalModel, modes_from_matrices
from hybridfbsm.modal_id import Criteria, identify, identify_modes, modal_rows, mpc, mpd, write_shapes
from hybridfbsm.peaks import pick_peaks

REAL = Path(__file__).parent / "data" / "real"


def _noisy(frf: FRF, level: float, seed: int) -> FRF:
    """Complex Gaussian noise of ``level`` times each FRF's rms over the band."""
    rng = np.random.default_rng(seed)
    rms = np.sqrt(np.mean(np.abs(frf.data) ** 2, axis=0))
    noise = (rng.standard_normal(frf.shape) + 1j * rng.standard_normal(frf.shape)) / np.sqrt(2)
    return frf.replace(data=frf.data + level * rms * noise)


@pytest.fixture(scope="module")
def close_modes():
    rng = np.random.default_rng(0)
    f = np.array([60.0, 100.0, 100.1, 150.0])  # 100 and 100.1 Hz: 0.1 % apart
    z = np.array([0.005, 0.002, 0.002, 0.003])  # half-power bands overlap (0.4 Hz > 0.1 Hz)
    dofs = [f"{k + 1}:+X" for k in range(8)]
    truth = ModalModel(f, z, rng.standard_normal((8, 4)), dofs)
    clean = truth.frf(np.arange(50, 170, 0.02), dofs, dofs[:3])
    noisy = _noisy(clean, 0.01, 1)
    return truth, clean, noisy, identify_modes(noisy, max_order=20)


def test_close_modes_both_found_with_damping(close_modes):
    truth, _, _, est = close_modes
    assert est.n_modes == 4
    np.testing.assert_allclose(est.frequency_hz, truth.freq_hz, rtol=2e-4)
    np.testing.assert_allclose(est.damping, truth.damping, rtol=0.10)
    m = mac(est.shapes, truth.shapes)
    assert np.all(np.diag(m) > 0.99), np.round(m, 3)
    assert est.frequency_hz[2] - est.frequency_hz[1] == pytest.approx(0.1, abs=0.01)


def test_close_modes_quality_and_synthesis(close_modes):
    _, clean, noisy, est = close_modes
    assert np.all(est.mpc > 0.99) and np.all(est.mpd < 2.0)  # real modes in the data
    fit = est.frf(clean.freq)
    assert np.linalg.norm(fit.data - clean.data) / np.linalg.norm(clean.data) < 0.01
    model = est.to_modal_model()  # mass-normalised through the driving points
    syn = model.frf(clean.freq, clean.outputs, clean.inputs)
    assert np.linalg.norm(syn.data - clean.data) / np.linalg.norm(clean.data) < 0.03
    frame = est.to_frame()
    assert list(frame.columns[:5]) == ["mode", "frequency_hz", "damping", "mpc", "mpd_deg"]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pure_noise_selects_no_pole(seed):
    rng = np.random.default_rng(seed)
    freq = np.arange(1, 500, 0.5)
    data = rng.standard_normal((len(freq), 6, 2)) + 1j * rng.standard_normal((len(freq), 6, 2))
    est = identify_modes(FRF(freq, data, [f"{k + 1}:+X" for k in range(6)], ["1:+X", "2:+X"]), max_order=30)
    assert est.n_modes == 0
    assert est.to_frame().empty


def _chain(n: int, k: float, m: float) -> np.ndarray:
    kk = np.zeros((n, n))
    for i in range(n):  # fixed at the left end, free at the right
        kk[i, i] += k
        if i + 1 < n:
            kk[i, i] += k
            kk[i, i + 1] = kk[i + 1, i] = -k
    return kk


def test_fe_chain_every_mode_found():
    """Two planes of a 5-mass chain, stiffness 0.4 % apart and weakly coupled: five close pairs."""
    n = 5
    kx = _chain(n, 1e6, 2.0)
    stiff = np.block([[kx, np.zeros((n, n))], [np.zeros((n, n)), 1.004 * kx]])
    stiff[n - 1, n - 1] += 2e3
    stiff[2 * n - 1, 2 * n - 1] += 2e3
    stiff[n - 1, 2 * n - 1] = stiff[2 * n - 1, n - 1] = -2e3
    dofs = DofTable([f"{i + 1}:+X" for i in range(n)] + [f"{i + 1}:+Y" for i in range(n)])
    fe = modes_from_matrices(np.eye(2 * n) * 2.0, stiff, dofs, damping=0.005)
    freq = np.arange(10, fe.freq_hz.max() * 1.15, 0.05)
    data = _noisy(fe.frf(freq, dofs, ["5:+X", "5:+Y"]), 0.005, 3)
    est = identify_modes(data, max_order=20)
    assert est.n_modes == 2 * n
    np.testing.assert_allclose(est.frequency_hz, fe.freq_hz, rtol=5e-4)
    np.testing.assert_allclose(est.damping, 0.005, rtol=0.10)
    assert np.all(np.diag(mac(est.shapes, fe.shapes)) > 0.98)


@pytest.fixture(scope="module")
def ema():
    try:
        from sdypy import EMA
    except ImportError:
        pytest.fail("the peer library sdypy-EMA is needed for the real-beam comparison: pip install sdypy-ema")
    return EMA


def _peer(ema, frf: FRF, band, approx):
    """sdypy-EMA LSCF poles (common denominator over all FRFs), picked nearest to ``approx``."""
    model = ema.Model(frf=frf.data.reshape(len(frf.freq), -1).T, freq=frf.freq, lower=band[0], upper=band[1],
                      pol_order_high=40, frf_form=frf.kind)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model.get_poles(show_progress=False)
        model.select_closest_poles(approx)
    return np.asarray(model.nat_freq), np.asarray(model.nat_xi)


@pytest.mark.parametrize("name, band, max_order, n_modes", [
    ("pyuff-beam-frf/measurement_lf.uff", (30, 1000), None, 6),
    ("ladisk-sdpy-beam-frf/beam_frf_ascii58.uff", (50, 4500), 60, 8),
])
def test_real_beams_agree_with_sdypy_lscf(ema, name, band, max_order, n_modes):
    frf = importers.read(REAL / name)
    est = identify_modes(frf, band=band, max_order=max_order)
    peaks = pick_peaks(frf, f_min=band[0], f_max=band[1])
    assert est.n_modes == len(peaks) == n_modes
    f_peer, z_peer = _peer(ema, frf, band, peaks.frequency_hz)
    np.testing.assert_allclose(est.frequency_hz, f_peer, rtol=5e-4)
    np.testing.assert_allclose(est.damping, z_peer, rtol=0.20)


def test_shapes_round_trip_uff_and_csv(close_modes, tmp_path):
    est = close_modes[3]
    model = est.to_modal_model()
    for path in (tmp_path / "fit.uff", tmp_path / "fit.csv"):
        write_shapes(est, path)
        back = importers.read_modal(path)
        np.testing.assert_allclose(back.freq_hz, est.frequency_hz, rtol=1e-5)  # UFF 55 keeps 6 digits
        np.testing.assert_allclose(back.damping, est.damping, rtol=1e-5)
        idx, sign = back.dofs.locate(model.dofs)
        np.testing.assert_allclose(back.shapes[idx] * sign[:, None], model.shapes, rtol=1e-5, atol=1e-9)


def test_unit_scaling_without_driving_point(close_modes):
    est = close_modes[3]
    crossed = est.with_dofs(est.outputs, ["11:+X", "12:+X", "13:+X"], est.kind)
    with pytest.raises(KeyError, match="no input DOF is also an output"):
        crossed.to_modal_model(scaling="mass")
    unit = crossed.to_modal_model()
    assert np.allclose(np.abs(unit.shapes).max(axis=0), 1.0) and "unit-scaled" in unit.source


def test_modal_rows_from_file_and_diagram(close_modes, tmp_path):
    path = tmp_path / "close.uff"
    importers.write(close_modes[2], path)
    png = tmp_path / "diagram.png"
    rows = modal_rows(path, band=(55, 165), plot=png, max_order=20)
    assert [round(r["frequency_hz"], 1) for r in rows] == [60.0, 100.0, 100.1, 150.0]
    assert {"frequency_hz", "damping", "mpc", "mpd"} <= set(rows[0])
    assert png.stat().st_size > 1000 and not list(tmp_path.glob(".*tmp*"))


def test_diagram_plot_on_given_axes_and_table(close_modes):
    from matplotlib.figure import Figure

    diagram = close_modes[3].diagram
    ax = Figure().add_subplot()
    assert diagram.plot(ax=ax) is ax and len(ax.lines) >= 3
    table = diagram.table()
    assert set(table.status) <= {"new", "frequency", "frequency+damping", "frequency+vector", "stable"}
    assert table.order.max() == 20


def test_stability_criteria_change_the_labels(close_modes):
    _, _, noisy, _ = close_modes
    strict = identify_modes(noisy, max_order=12, criteria=Criteria(freq_tol=1e-6, damping_tol=1e-6))
    assert strict.n_modes == 0 and not (strict.diagram.table().status == "stable").any()


def test_quality_figures_closed_form():
    real = np.array([[1.0], [-2.0], [0.5]])
    assert mpc(real * np.exp(0.7j))[0] == pytest.approx(1.0)
    assert mpd(real * np.exp(0.7j))[0] == pytest.approx(0, abs=1e-9)
    circle = np.exp(1j * np.linspace(0, np.pi, 4, endpoint=False))[:, None]  # phases 0, 45, 90, 135 deg
    assert mpc(circle)[0] == pytest.approx(0.0, abs=1e-12)
    quad = np.array([[1.0], [1.0j]])  # one component 90 degrees off the other
    assert mpd(quad)[0] == pytest.approx(45.0)


def test_bad_input_is_named():
    freq = np.arange(1.0, 50.0)
    data = np.ones((len(freq), 2, 1), complex)
    data[10, 1, 0] = np.nan
    with pytest.raises(FormatError, match=r"11 Hz \(output 1, input 0\)"):
        identify(freq, data)
    with pytest.raises(GridError, match="at least 8"):
        identify(freq[:5], data[:5])


def test_a_cancelling_near_coincident_pole_is_dropped_and_an_isolated_mode_kept():
    """One true mode (50 Hz, 1 %) + 1 % noise, fitted with an extra pole 0.01 zeta f away: the residues cancel.

    The rule drops the pole with the smaller cluster; the kept shape is the true one.
    Far apart (two real modes), nothing is dropped.
    """
    from hybridfbsm.modal_id import _drop_cancelling
    from hybridfbsm.modal_id.lsfd import lsfd
    from hybridfbsm.modal_id.selection import Selected

    freq = np.linspace(30, 70, 400)
    w, z = 2 * np.pi * 50.0, 0.01
    lam = complex(-z * w, w * np.sqrt(1 - z ** 2))
    phi = np.array([1.0, -0.5, 0.3])
    jw = 2j * np.pi * freq
    data = (np.outer(1 / (jw - lam) - 1 / (jw - lam.conjugate()), np.outer(phi, [1.0, 0.4])).reshape(-1, 3, 2)
            * 1e-3 / (2j * w))  # receptance of one real mode ...
    rng = np.random.default_rng(3)
    data = data + 0.01 * np.abs(data).max() * (rng.standard_normal(data.shape) + 1j * rng.standard_normal(data.shape))
    for shift, expect in ((1e-4 * z, 1), (0.3, 2)):  # relative to f: 0.01 zeta f, then 30 % apart
        poles = np.array([lam, lam * (1 + shift)])
        chosen = Selected(poles, np.abs(poles) / (2 * np.pi), -poles.real / np.abs(poles), np.ones((2, 2)),
                          np.array([20, 10]))
        fit = lsfd(freq, data, poles)
        kept, fit = _drop_cancelling(freq, data, chosen, fit, 0, 5.0, True)
        assert len(kept.poles) == expect
        if expect == 1:
            assert kept.poles[0] == lam  # the larger cluster stays
            assert mac(fit.shapes[:, 0], phi)[0, 0] > 0.9999


def _modal_receptance(freq, f_hz, zeta, shapes, participations):
    """Closed-form receptance of real modes: sum_r phi_r L_r^T (1/(jw - lam) - 1/(jw - lam*)) / (2j wd)."""
    jw = 2j * np.pi * np.asarray(freq)[:, None, None]
    out = np.zeros((len(freq), len(shapes[0]), len(participations[0])), complex)
    for f, z, phi, part in zip(f_hz, zeta, shapes, participations, strict=True):
        w = 2 * np.pi * f
        lam = complex(-z * w, w * np.sqrt(1 - z ** 2))
        out += np.outer(phi, part)[None] * (1 / (jw - lam) - 1 / (jw - lam.conjugate())) / (2j * lam.imag)
    return out


def test_a_mode_only_one_reference_excites_is_kept_beside_a_large_mode_of_the_other():
    """Independent truth: three real modes in closed form, two references.

    A bending mode at 196 Hz and a large one at 216 Hz are excited by reference 2 only;
    an axial mode at 208 Hz by reference 1 only (the sample assembly's 196/208/216 Hz case).
    Over the whole FRF matrix the 208 Hz mode is small beside the 216 Hz skirt of reference 2
    (whole-matrix contribution < 0.25, the weak-mode limit), but it is a clear resonance in its
    own column: with ``contribution_per_reference`` it is kept and every shape is the true one
    (the default whole-matrix rule drops it).
    """
    from hybridfbsm.modal_id import SelectionRules, contribution

    freq = np.arange(150.0, 250.0, 0.25)
    lateral = [np.array([0.0, 0.0, 1.0, 0.8, -0.6, 0.3]), np.array([0.0, 0.0, 1.0, -0.5, 0.9, 0.7])]
    axial = np.array([1.0, 0.9, 0.05, 0.0, 0.0, 0.02])
    f_hz, zeta = [196.5, 208.0, 216.5], [0.011, 0.011, 0.011]
    shapes = [lateral[0], axial, lateral[1]]
    parts = [np.array([0.0, 0.3]), np.array([0.05, 0.0]), np.array([0.0, 1.0])]
    data = _modal_receptance(freq, f_hz, zeta, shapes, parts) * (2j * np.pi * freq[:, None, None]) ** 2
    rng = np.random.default_rng(11)
    data = data + 1e-3 * np.abs(data).mean() * (rng.standard_normal(data.shape) + 1j * rng.standard_normal(data.shape))
    old = identify(freq, data, power=2, max_order=30)
    assert not np.any(np.abs(old.frequency_hz - 208.0) < 1.0), old.frequency_hz  # the whole-matrix rule drops it
    est = identify(freq, data, power=2, max_order=30, rules=SelectionRules(contribution_per_reference=True))
    assert np.all(np.abs(est.frequency_hz[:, None] - np.array(f_hz)[None]).min(axis=0) <= 2e-3 * np.array(f_hz)), \
        est.frequency_hz
    k = [int(np.argmin(np.abs(est.frequency_hz - f))) for f in f_hz]
    whole = contribution(freq, data, est.poles, est.residues, 2)
    assert whole[k[1]] < 0.25  # the old whole-matrix rule would have dropped the axial mode
    for j, phi in zip(k, shapes, strict=True):
        assert mac(est.shapes[:, j], phi)[0, 0] > 0.99


@pytest.fixture(scope="module")
def many_references():
    """18 references, 20 outputs, 7 known modes (100 and 100.1 Hz: 0.1 % apart), 1 % noise."""
    rng = np.random.default_rng(3)
    f = np.array([40.0, 72.0, 100.0, 100.1, 131.0, 160.0, 188.0])
    z = np.array([0.004, 0.006, 0.002, 0.002, 0.005, 0.003, 0.004])
    dofs = [f"{k + 1}:+X" for k in range(20)]
    truth = ModalModel(f, z, rng.standard_normal((20, len(f))), dofs)
    frf = _noisy(truth.frf(np.arange(20, 210, 0.05), dofs, dofs[:18]), 0.01, 4)
    return truth, frf


def _modes_match(est, truth):
    """Every true mode has an identified mode within 0.05 % in frequency and 10 % in damping."""
    for f, z in zip(truth.freq_hz, truth.damping, strict=True):
        k = np.argmin(np.abs(est.frequency_hz - f))
        assert abs(est.frequency_hz[k] - f) / f < 5e-4, (f, est.frequency_hz)
        assert abs(est.damping[k] - z) / z < 0.10, (f, z, est.damping[k])


def test_many_references_compressed_finds_every_mode_like_uncompressed(many_references, monkeypatch):
    from hybridfbsm.modal_id import lscf

    truth, frf = many_references
    basis = lscf.reference_basis(frf.data, np.ones(frf.data.shape[:2]))
    assert basis.shape == (18, lscf.MAX_REFERENCES)  # 7 modes: more than 6 significant directions
    np.testing.assert_allclose(basis.T @ basis, np.eye(lscf.MAX_REFERENCES), atol=1e-12)
    compressed = identify_modes(frf, max_order=40)
    _modes_match(compressed, truth)
    assert compressed.n_modes == truth.n_modes
    assert compressed.diagram.orders[-1].participation.shape[1] == 18  # expanded back: L = V_r L_v
    assert compressed.participation.shape == (18, truth.n_modes)
    monkeypatch.setattr(lscf, "MAX_REFERENCES", 18)  # the uncompressed estimator on the same data
    full = identify_modes(frf, max_order=12)
    _modes_match(full, truth)
    np.testing.assert_allclose(compressed.frequency_hz, full.frequency_hz, rtol=5e-4)


def test_reference_basis_keeps_only_significant_directions():
    rng = np.random.default_rng(5)
    data = rng.standard_normal((50, 10, 2)) @ rng.standard_normal((2, 9))  # rank 2 over 9 references
    data = data + 1e-6 * rng.standard_normal(data.shape)
    from hybridfbsm.modal_id.lscf import reference_basis

    basis = reference_basis(data.astype(complex), np.ones((50, 10)))
    assert basis.shape == (9, 2)
    assert reference_basis(data[:, :, :6].astype(complex), np.ones((50, 10))) is None  # <= 6: unchanged


def _subset(est, keep):
    """An estimate reduced to the modes where ``keep`` is True (the fields merge_modes reads)."""
    from dataclasses import replace

    return replace(est, frequency_hz=est.frequency_hz[keep], poles=est.poles[keep],
                   cluster_size=est.cluster_size[keep], extra={})


def test_merge_completes_a_close_pair_that_main_finds_only_half_of():
    """Independent truth: the closed-form modes (85.8, 86.2 and 120 Hz) that synthesised the FRFs.

    ``main`` holds 86.2 and 120 Hz only; ``other`` holds all three. 85.8 Hz lies within the 1 %
    tolerance of 86.2 Hz, but 86.2 Hz is matched with its own counterpart (one-to-one), so 85.8 Hz
    is added, and the refitted shapes are the true ones.
    """
    from hybridfbsm.modal_id import merge_modes

    rng = np.random.default_rng(5)
    f = np.array([85.8, 86.2, 120.0])
    dofs = [f"{k + 1}:+X" for k in range(8)]
    truth = ModalModel(f, np.array([0.007, 0.007, 0.01]), rng.standard_normal((8, 3)), dofs)
    frf = truth.frf(np.arange(60, 150, 0.05), dofs, dofs[:2])
    full = identify_modes(frf, max_order=20)
    assert np.allclose(full.frequency_hz, f, rtol=1e-3), full.frequency_hz
    main = _subset(full, np.abs(full.frequency_hz - 85.8) > 0.1)
    merged = merge_modes(frf, main, full, freq_tol=0.01)
    assert np.allclose(merged.frequency_hz, f, rtol=1e-3) and merged.extra["added_from_other"] == \
        pytest.approx([full.frequency_hz[0]])
    assert np.all(np.diag(mac(merged.shapes, truth.shapes)) > 0.99)
    same = merge_modes(frf, full, full, freq_tol=0.01)  # nothing missing: nothing added
    assert same is full


def test_window_correction_recovers_the_unwindowed_damping():
    """Closed form: modal superposition evaluated at s = j w + sigma is the FRF of an exponentially windowed
    response; the corrected modes carry the true damping, the uncorrected ones sigma / w_n too much."""
    rng = np.random.default_rng(2)
    f, z = np.array([40.0, 90.0, 150.0]), np.array([0.004, 0.006, 0.003])
    wn = 2 * np.pi * f
    phi = rng.standard_normal((6, 3))
    freq = np.arange(20.0, 180.0, 0.05)
    sigma = np.log(4.0) / 4.0                                    # 25 % at the end of a 4 s record
    s = 1j * 2 * np.pi * freq + sigma
    H = np.einsum("or,ir,fr->foi", phi, phi[:2], 1.0 / (s[:, None] ** 2 + 2 * z * wn * s[:, None] + wn ** 2))
    frf = FRF(freq, H, [f"{k + 1}:+X" for k in range(6)], ["1:+X", "2:+X"], "receptance")
    raw = identify_modes(frf, max_order=12)
    fixed = identify_modes(frf, max_order=12, window_decay=sigma)
    np.testing.assert_allclose(raw.damping, z + sigma / wn, rtol=0.02)  # the window's damping is there
    np.testing.assert_allclose(fixed.damping, z, rtol=0.02)
    np.testing.assert_allclose(fixed.frequency_hz, f, rtol=1e-4)
    assert fixed.extra["window_decay_per_s"] == sigma
    with pytest.raises(ValueError, match="window decay"):
        raw.window_corrected(-1.0)
