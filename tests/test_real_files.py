"""Real files from other labs and tools: each is read, or refused with a clear reason.

The files live in ``tests/data/real`` (each folder's README gives source, commit
and licence); without them these tests fail rather than skip.
"""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
import pyuff

from hybridfbsm import importers
from hybridfbsm.errors import DofMismatchError, FormatError, HybridFBSMWarning
from hybridfbsm.importers import hdf5, uff

REAL = Path(__file__).resolve().parent / "data" / "real"

#: every data file -> None (read as FRF) or the pattern of the refusal message
OUTCOMES = {
    "pyuff-beam-frf/measurement_lf.uff": None,
    "pyuff-beam-frf/measurement_crlf.uff": None,
    "ladisk-sdpy-beam-frf/beam_frf_ascii58.uff": None,
    "ladisk-sdpy-beam-frf/beam_frf_binary58b.uff": None,
    "pyuff-quirks/non_ascii_header.uff": r"direction code 0 .*zero_direction",
    "pyuff-quirks/Sample_UFF58_ascii.uff": r"holds no FRF .*1 time response",
    "pyuff-quirks/Sample_UFF58b_bin.uff": r"holds no FRF .*1 time response",
    "pyuff-quirks/binary8byte.uff": r"holds no FRF .*1 time response",
    "pyuff-quirks/MPSTD_Set001_58b_float32.uff": r"holds no FRF .*4 time response",
    "pyuff-quirks/time-history-not-all-columns-filled.uff": r"holds no FRF .*1 time response",
    "pyuff-quirks/sample_dataset58_psd.uff": r"holds no FRF .*power spectral density",
    "pyuff-quirks/dataset_milestone_in_header.uff":
        r"promises 2508876 points but only 42 values follow: the record is truncated",
    "pyuff-quirks/TestLab_161_164_18_15_82.uff": r"no dataset 58.*151, 164, 18, 15, 82.*read_geometry",
    "pyuff-quirks/Artemis_geometry_RPBC_setup_05.uff": r"no dataset 58.*15, 82, 2412.*read_geometry",
    "pyuff-quirks/uff55_translation_rotation.uff": r"no dataset 58.*55.*read_modal",
}


@pytest.fixture(scope="module")
def real() -> Path:
    if not REAL.is_dir():
        pytest.fail(f"the real test files are missing: expected the folder {REAL} (tests/data/real/*/ with "
                    "their READMEs)")
    return REAL


def _quiet_read(path, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return importers.read(path, **kw)


def test_every_real_file_has_an_outcome(real):
    found = {p.relative_to(real).as_posix() for p in real.rglob("*") if p.is_file() and p.name != "README.md"}
    assert found == set(OUTCOMES), f"unclassified: {found - set(OUTCOMES)}, gone: {set(OUTCOMES) - found}"


@pytest.mark.parametrize("name", sorted(OUTCOMES))
def test_read_or_refuse(real, name):
    path = real / name
    if OUTCOMES[name] is None:
        frf = _quiet_read(path)
        assert frf.kind == "accelerance" and frf.units == "unknown"  # NONE labels, no dataset 164
        assert np.isfinite(frf.data).all()
    else:
        with pytest.raises(FormatError, match=OUTCOMES[name]) as exc:
            _quiet_read(path)
        assert str(path) in str(exc.value)


@pytest.mark.parametrize("name", sorted(OUTCOMES))
def test_summary_of_every_file(real, name):
    path = real / name
    if "milestone" in name:
        with pytest.raises(FormatError, match="truncated"):
            importers.summary(path)
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = importers.summary(path)
    for key in ("n_freq", "f_min_hz", "f_max_hz", "kind", "outputs", "inputs", "n_functions", "format"):
        assert key in s
    if OUTCOMES[name] is None:
        assert s["problem"] is None and s["n_freq"] > 0
    else:
        assert s["problem"]


def test_beam_lf_crlf_parity_and_pyuff(real):
    lf = importers.read(real / "pyuff-beam-frf/measurement_lf.uff")
    crlf = importers.read(real / "pyuff-beam-frf/measurement_crlf.uff")
    np.testing.assert_array_equal(lf.data, crlf.data)
    assert lf.shape == (1001, 1, 3) and lf.outputs.labels == ["1:+X"]
    assert lf.inputs.labels == ["1:+X", "2:+X", "3:+X"]
    assert lf.freq[0] == 0.0 and lf.freq[-1] == 1000.0 and lf.data[0, 0, 0] == 0
    sets = pyuff.UFF(str(real / "pyuff-beam-frf/measurement_lf.uff")).read_sets()
    for j, s in enumerate(sets):
        np.testing.assert_array_equal(lf.data[:, 0, j], s["data"])


def test_beam_peaks_and_antiresonances(real):
    frf = importers.read(real / "pyuff-beam-frf/measurement_lf.uff")
    mag = np.abs(frf.data[:, 0, 0])
    for f_peak in (52, 142, 279, 460, 687, 959):
        window = (frf.freq > f_peak - 15) & (frf.freq < f_peak + 15)
        assert abs(frf.freq[window][mag[window].argmax()] - f_peak) <= 3
    for f_anti in (84, 207, 361, 572, 819):
        window = (frf.freq > f_anti - 15) & (frf.freq < f_anti + 15)
        assert abs(frf.freq[window][mag[window].argmin()] - f_anti) <= 4


def test_sdpy_ascii_and_58b_agree_node_zero_no_dc(real):
    a = importers.read(real / "ladisk-sdpy-beam-frf/beam_frf_ascii58.uff")
    with pytest.warns(HybridFBSMWarning, match="byte count .*79992.*159984"):
        b = importers.read(real / "ladisk-sdpy-beam-frf/beam_frf_binary58b.uff")
    assert a.outputs.labels == ["0:+X"] and a.inputs.labels == ["1:+X"]
    assert a.shape == (9999, 1, 1) and a.freq[0] == pytest.approx(1.0002)
    np.testing.assert_allclose(np.diff(a.freq), 1.0002, rtol=1e-9)
    np.testing.assert_array_equal(a.freq, b.freq)
    assert np.abs(a.data - b.data).max() < 1e-9
    ref = pyuff.UFF(str(real / "ladisk-sdpy-beam-frf/beam_frf_binary58b.uff")).read_sets()
    np.testing.assert_array_equal(b.data[:, 0, 0], ref["data"])
    band = importers.read(real / "ladisk-sdpy-beam-frf/beam_frf_ascii58.uff", band=(170, 180))
    assert 170 <= band.freq[0] and band.freq[-1] <= 180


def test_non_ascii_header_latin1_units(real):
    path = real / "pyuff-quirks/non_ascii_header.uff"
    frf = importers.read(path, zero_direction="+Z")
    assert frf.kind == "accelerance" and frf.units == "SI"  # from '(1/N)*(m/s²)' with a latin-1 '²'
    assert frf.outputs.labels == ["0:+Z"] and frf.shape == (6, 1, 1)
    assert uff.read_headers(path)[0].ordinate.unit == "(1/N)*(m/s²)"
    np.testing.assert_array_equal(frf.data[:, 0, 0], pyuff.UFF(str(path)).read_sets()["data"])


def test_time_and_psd_functions_are_read_as_functions(real):
    q = real / "pyuff-quirks"
    a = uff.read_functions(q / "Sample_UFF58_ascii.uff")[0]
    b = uff.read_functions(q / "Sample_UFF58b_bin.uff")[0]
    assert a.header.type_name == "time response" and len(a.y) == len(b.y) == 79292
    assert np.abs(a.y - b.y).max() <= 1e-5 * np.abs(b.y).max()
    sine = uff.read_functions(q / "binary8byte.uff")[0]
    assert sine.header.is_double and len(sine.y) == 250 and sine.header.ordinate.unit == "g"
    psd = uff.read_functions(q / "sample_dataset58_psd.uff")[0]
    assert not psd.header.even and psd.header.type_name == "power spectral density"
    np.testing.assert_array_equal(psd.x, np.arange(3201.0))
    assert psd.header.ordinate.unit == "g²/Hz"
    th = uff.read_functions(q / "time-history-not-all-columns-filled.uff")[0]
    assert len(th.y) == 13 and th.y[-1] == pytest.approx(-5.84096) and th.header.ordinate.unit == "m/s²"
    for name in ("Sample_UFF58_ascii.uff", "binary8byte.uff", "sample_dataset58_psd.uff"):
        ref = pyuff.UFF(str(q / name)).read_sets()
        np.testing.assert_array_equal(uff.read_functions(q / name)[0].y, ref["data"])


def test_float32_58b_with_cr_bytes_and_duplicate_dof(real):
    path = real / "pyuff-quirks/MPSTD_Set001_58b_float32.uff"
    with pytest.raises(DofMismatchError, match="records 1 and 4 both hold the time response of response 1:3"):
        uff.read_functions(path)
    funcs = uff.read_functions(path, unique=False)
    assert [len(f.y) for f in funcs] == [222400] * 4 and not funcs[0].header.is_double
    ref = pyuff.UFF(str(path)).read_sets()
    for f, r in zip(funcs, ref, strict=True):
        np.testing.assert_array_equal(f.y, r["data"])


def test_truncated_record_is_an_error_not_a_short_array(real):
    path = real / "pyuff-quirks/dataset_milestone_in_header.uff"
    with pytest.raises(FormatError, match="only 42 values follow"):
        uff.read_functions(path)


def test_testlab_geometry_units_and_local_systems(real):
    path = real / "pyuff-quirks/TestLab_161_164_18_15_82.uff"
    units = uff.read_units(path)
    assert units.description == "USER_DEFINED" and units.temp_offset == pytest.approx(-273.15)
    assert units.length == 1.0 and units.force == 1.0  # Fortran D exponents
    geo = uff.read_geometry(path)
    assert len(geo.nodes) == 36 and len(geo.systems) == 36
    rot, cs = geo.rotation(1)
    assert cs == 1
    np.testing.assert_allclose(rot, np.diag([-1.0, 1.0, -1.0]), atol=1e-6)  # SYS1: x -> -X, z -> -Z
    assert geo.position(7) == pytest.approx((-1.75, 0.0, 0.1))


def test_artemis_geometry(real):
    geo = uff.read_geometry(real / "pyuff-quirks/Artemis_geometry_RPBC_setup_05.uff")
    assert len(geo.nodes) == 74 and geo.position(17) == pytest.approx((1.53, 0.0, 0.0))


def test_dataset_55_with_rotations(real):
    path = real / "pyuff-quirks/uff55_translation_rotation.uff"
    m = importers.read_modal(path)
    assert m.n_modes == 1 and m.freq_hz[0] == pytest.approx(97.013)
    assert len(m.dofs) == 43 * 6 and m.dofs.labels[3] == "1:+RX" and m.modal_mass is None
    ref = pyuff.UFF(str(path)).read_sets()
    for a, key in enumerate(("r1", "r2", "r3", "r4", "r5", "r6")):
        np.testing.assert_array_equal(m.shapes[a::6, 0], ref[key])


# ------------------------------------------------------------ round trips
def _chain(start, tmp_path, *, single=False):
    """UFF -> HDF5 -> CSV -> UFF; returns the FRF read back at the end."""
    h5, csvp, out = tmp_path / "x.h5", tmp_path / "x.csv", tmp_path / "x.uff"
    hdf5.write(start, h5, dtype="complex64" if single else "complex128")
    importers.write(importers.read(h5), csvp)
    importers.write(importers.read(csvp), out, precision="single" if single else "double")
    return importers.read(out, **({"zero_direction": "+Z"} if single else {}))


def test_round_trip_real_complex_double(real, tmp_path):
    first = importers.read(real / "pyuff-beam-frf/measurement_lf.uff")
    last = _chain(first, tmp_path)
    assert last.outputs == first.outputs and last.inputs == first.inputs and last.kind == first.kind
    assert last.units == "unknown"
    np.testing.assert_array_equal(last.freq, first.freq)
    assert np.abs(last.data - first.data).max() <= 1e-12 * np.abs(first.data).max()


def test_round_trip_real_single_precision(real, tmp_path):
    first = importers.read(real / "pyuff-quirks/non_ascii_header.uff", zero_direction="+Z")
    last = _chain(first, tmp_path, single=True)
    assert uff.summary(tmp_path / "x.uff")["precision"] == ["single"]
    np.testing.assert_array_equal(last.data.astype(np.complex64), first.data.astype(np.complex64))
    assert np.abs(last.data - first.data).max() <= 1e-6 * np.abs(first.data).max()
