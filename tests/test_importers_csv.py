"""CSV reader and writer: long and wide layouts, magnitude/phase, units, bad input."""
from __future__ import annotations

import numpy as np
import pytest

from hybridfbsm import FRF, importers
from hybridfbsm.errors import DofMismatchError, FormatError, GridError, KindError
from hybridfbsm.importers import csv as fcsv


def make_frf(n_f=20, kind="mobility", coherence=False, seed=1):
    rng = np.random.default_rng(seed)
    shape = (n_f, 2, 3)
    data = rng.normal(size=shape) + 1j * rng.normal(size=shape)
    coh = rng.uniform(size=shape) if coherence else None
    return FRF(0.25 * np.arange(1, n_f + 1), data, ["hull/1:+X", "hull/2:-Z"], ["3:+Y", "4:RX", "5:-Z"], kind,
               coherence=coh)


@pytest.mark.parametrize("layout", ["long", "wide"])
def test_round_trip_exact(tmp_path, layout):
    frf = make_frf(coherence=True)
    p = tmp_path / f"{layout}.csv"
    fcsv.write(frf, p, layout=layout)
    back = importers.read(p)
    assert back.kind == "mobility" and back.units == "SI"
    assert back.outputs == frf.outputs and back.inputs == frf.inputs
    assert back.outputs.full_labels == ["hull/1:+X", "hull/2:-Z"]
    np.testing.assert_array_equal(back.freq, frf.freq)
    np.testing.assert_array_equal(back.data, frf.data)
    np.testing.assert_array_equal(back.coherence, frf.coherence)
    assert importers.summary(p)["layout"] == layout


@pytest.mark.parametrize("layout", ["long", "wide"])
@pytest.mark.parametrize("phase_unit", ["deg", "rad"])
def test_magnitude_phase_variants(tmp_path, layout, phase_unit):
    frf = make_frf()
    p = tmp_path / "mp.csv"
    fcsv.write(frf, p, layout=layout, values="mag_phase", phase_unit=phase_unit)
    head = p.read_text().splitlines()
    assert any(f"phase_{phase_unit}" in line for line in head[:9])
    np.testing.assert_allclose(fcsv.read(p).data, frf.data, rtol=1e-14, atol=1e-14)


def test_hand_written_long_file_with_units_in_header(tmp_path):
    p = tmp_path / "h.csv"
    p.write_text("# kind: accelerance\n# units: g/N\nfrequency,response,reference,re,im\n"
                 "10,101:X,201:Z,1.0,0.0\n20,101:X,201:Z,0.5,-0.5\n")
    frf = fcsv.read(p)
    assert frf.outputs.labels == ["101:+X"] and frf.units == "SI"
    np.testing.assert_allclose(frf.data[:, 0, 0], 9.80665 * np.array([1.0, 0.5 - 0.5j]))


def test_units_argument_and_unknown(tmp_path):
    p = tmp_path / "u.csv"
    p.write_text("freq_hz,output,input,real,imag\n1,1:+X,1:+X,2.0,0\n")
    assert fcsv.read(p, kind="receptance").units == "unknown"
    frf = fcsv.read(p, kind="receptance", units="mm/N")
    assert frf.units == "SI" and frf.data[0, 0, 0] == pytest.approx(2e-3)


def test_phase_column_needs_unit(tmp_path):
    p = tmp_path / "ph.csv"
    p.write_text("# kind: receptance\nfreq_hz,output,input,magnitude,phase\n1,1:+X,1:+X,2.0,90\n")
    with pytest.raises(FormatError, match="phase: deg"):
        fcsv.read(p)
    p.write_text("# kind: receptance\n# phase: deg\nfreq_hz,output,input,magnitude,phase\n1,1:+X,1:+X,2.0,90\n")
    assert fcsv.read(p).data[0, 0, 0] == pytest.approx(2j)


def test_sign_and_spelling_merge_into_one_dof(tmp_path):
    p = tmp_path / "s.csv"
    p.write_text("# kind: receptance\nfreq_hz,output,input,real,imag\n"
                 "1,1:X,2:+Y,1,0\n2,1:X,2:+Y,2,0\n1,1:-X,3:Z,5,0\n2,1:-X,3:Z,6,0\n")
    frf = fcsv.read(p)
    assert frf.outputs.labels == ["1:+X"]
    np.testing.assert_array_equal(frf.data[:, 0, 1].real, [-5, -6])


def test_band_and_subset(tmp_path):
    frf = make_frf()
    p = tmp_path / "b.csv"
    fcsv.write(frf, p)
    part = fcsv.read(p, band=(1.0, 2.0), outputs=["hull/2:+Z"], inputs=["5:+Z", "3:+Y"])
    ref = frf.band(1.0, 2.0).sel(outputs=["hull/2:+Z"], inputs=["5:+Z", "3:+Y"])
    np.testing.assert_array_equal(part.data, ref.data)


def test_kind_missing_or_conflicting(tmp_path):
    p = tmp_path / "k.csv"
    p.write_text("freq_hz,output,input,real,imag\n1,1:+X,1:+X,1,0\n")
    with pytest.raises(KindError, match="not declared"):
        fcsv.read(p)
    p.write_text("# kind: mobility\n# units: (m/s)/N\nfreq_hz,output,input,real,imag\n1,1:+X,1:+X,1,0\n")
    with pytest.raises(KindError, match="header says kind 'mobility'"):
        fcsv.read(p, kind="receptance")
    with pytest.raises(KindError, match="inconsistent units"):
        fcsv.read(p, units="mm/s/N")


def test_unknown_or_inconsistent_units(tmp_path):
    p = tmp_path / "u.csv"
    p.write_text("# kind: mobility\n# units: parsec/N\nfreq_hz,output,input,real,imag\n1,1:+X,1:+X,1,0\n")
    with pytest.raises(KindError, match="parsec/N"):
        fcsv.read(p)
    assert "parsec/N" in fcsv.summary(p)["problem"]  # the summary says why read refuses
    p.write_text("# kind: mobility\n# units: g/N\nfreq_hz,output,input,real,imag\n1,1:+X,1:+X,1,0\n")
    with pytest.raises(KindError, match="accelerance unit"):
        fcsv.read(p)
    assert "accelerance unit" in fcsv.summary(p)["problem"]
    p.write_text("# kind: mobility\n# units: mm/s/N\nfreq_hz,output,input,real,imag\n1,1:+X,1:+X,1,0\n")
    assert fcsv.summary(p)["problem"] is None


def test_missing_columns(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text("# kind: mobility\nfreq_hz,output,input,real\n1,1:+X,1:+X,1\n")
    with pytest.raises(FormatError, match="real parts only"):
        fcsv.read(p)
    p.write_text("output,input,real,imag\n1:+X,1:+X,1,0\n")
    with pytest.raises(FormatError, match="missing the frequency column"):
        fcsv.read(p, kind="mobility")
    p.write_text("freq_hz,output,real,imag\n1,1:+X,1,0\n")
    with pytest.raises(FormatError, match="needs 'output' and 'input'"):
        fcsv.read(p, kind="mobility")
    p.write_text("freq_hz,a,b\n1,2,3\n")
    with pytest.raises(FormatError, match="missing columns"):
        fcsv.read(p, kind="mobility")


def test_non_numeric_cell_names_line_and_column(tmp_path):
    p = tmp_path / "n.csv"
    p.write_text("# kind: mobility\nfreq_hz,output,input,real,imag\n1,1:+X,1:+X,1,0\n2,1:+X,1:+X,x1,0\n")
    with pytest.raises(FormatError, match="line 4, column 'real': 'x1' is not a number"):
        fcsv.read(p)
    p.write_text("# kind: mobility\nfreq_hz,re(1:+X;1:+X),im(1:+X;1:+X)\n1,1,0\n2,?,0\n")
    with pytest.raises(FormatError, match="line 4, column 're\\(1:\\+X;1:\\+X\\)': '\\?' is not a number"):
        fcsv.read(p)


def test_bad_dof_label(tmp_path):
    p = tmp_path / "d.csv"
    p.write_text("# kind: mobility\nfreq_hz,output,input,real,imag\n1,node1,1:+X,1,0\n")
    with pytest.raises(FormatError, match="output 'node1'"):
        fcsv.read(p)


def test_empty_cells_and_nan_inf(tmp_path):
    p = tmp_path / "e.csv"
    p.write_text("# kind: mobility\nfreq_hz,output,input,real,imag\n1,1:+X,1:+X,1,0\n2,1:+X,1:+X,,0\n")
    with pytest.raises(FormatError, match="line 4, column 'real': the cell is empty or NaN"):
        fcsv.read(p)
    assert np.isnan(fcsv.read(p, allow_missing=True).data[1, 0, 0])
    p.write_text("# kind: mobility\nfreq_hz,output,input,real,imag\n1,1:+X,1:+X,inf,0\n")
    with pytest.raises(FormatError, match="not finite"):
        fcsv.read(p)


def test_duplicate_pairs(tmp_path):
    p = tmp_path / "d.csv"
    p.write_text("# kind: mobility\nfreq_hz,output,input,real,imag\n1,1:+X,2:+X,1,0\n1,1:+X,2:+X,2,0\n")
    with pytest.raises(DofMismatchError, match="1:\\+X / 2:\\+X appears twice at 1 Hz \\(lines 3 and 4\\)"):
        fcsv.read(p)
    p.write_text("# kind: mobility\nfreq_hz,re(1:+X;2:+X),im(1:+X;2:+X),re(1:X;2:X),im(1:X;2:X)\n1,1,0,1,0\n")
    with pytest.raises(DofMismatchError, match="duplicate output/input pair"):
        fcsv.read(p)
    p.write_text("# kind: mobility\nfreq_hz,re(1:+X;2:+X),re(1:+X;2:+X),im(1:+X;2:+X)\n1,1,0,1\n")
    with pytest.raises(DofMismatchError, match="appears twice"):
        fcsv.read(p)


def test_missing_pairs_error_or_nan(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text("# kind: mobility\nfreq_hz,output,input,real,imag\n"
                 "1,1:+X,1:+X,1,0\n1,2:+X,2:+X,1,0\n1,1:+X,2:+X,1,0\n")
    with pytest.raises(DofMismatchError, match="lacks 1 output/input pair\\(s\\): 2:\\+X / 1:\\+X"):
        fcsv.read(p)
    frf = fcsv.read(p, allow_missing=True)
    assert np.isnan(frf.data[0, 1, 0]) and frf.data[0, 1, 1] == 1


def test_non_increasing_and_mismatched_axes(tmp_path):
    p = tmp_path / "g.csv"
    p.write_text("# kind: mobility\nfreq_hz,output,input,real,imag\n2,1:+X,1:+X,1,0\n1,1:+X,1:+X,1,0\n")
    with pytest.raises(GridError, match="not increasing at line 4"):
        fcsv.read(p)
    p.write_text("# kind: mobility\nfreq_hz,output,input,real,imag\n"
                 "1,1:+X,1:+X,1,0\n2,1:+X,1:+X,1,0\n1,1:+X,2:+X,1,0\n3,1:+X,2:+X,1,0\n")
    with pytest.raises(GridError, match="another frequency axis"):
        fcsv.read(p)
    p.write_text("# kind: mobility\nfreq_hz,output,input,real,imag\n"
                 "1,1:+X,1:+X,1,0\n2,1:+X,1:+X,1,0\n1,1:+X,2:+X,1,0\n")
    with pytest.raises(GridError, match="has 1 lines but"):
        fcsv.read(p)
    p.write_text("# kind: mobility\nfreq_hz,re(1:+X;1:+X),im(1:+X;1:+X)\n1,1,0\n1,1,0\n")
    with pytest.raises(GridError, match="lines 3 and 4 both give 1 Hz: a duplicated row"):
        fcsv.read(p)


def test_other_version_and_no_rows(tmp_path):
    p = tmp_path / "v.csv"
    p.write_text("# hybridfbsm-csv: 2\nfreq_hz,output,input,real,imag\n1,1:+X,1:+X,1,0\n")
    with pytest.raises(FormatError, match="version 2"):
        fcsv.read(p, kind="mobility")
    p.write_text("freq_hz,output,input,real,imag\n")
    with pytest.raises(FormatError, match="no data rows"):
        fcsv.read(p, kind="mobility")


def test_missing_pairs_written_and_atomic(tmp_path):
    frf = make_frf()
    data = frf.data.copy()
    data[:, 1, 2] = np.nan
    p = tmp_path / "w.csv"
    fcsv.write(frf.replace(data=data), p)
    assert "5:-Z" not in "".join(x for x in p.read_text().splitlines() if "hull/2:-Z" in x)
    assert np.isnan(fcsv.read(p, allow_missing=True).data[:, 1, 2]).all()
    data[0, 0, 0] = np.inf
    with pytest.raises(FormatError, match="infinite"):
        fcsv.write(frf.replace(data=data), p)
    assert sorted(q.name for q in tmp_path.iterdir()) == ["w.csv"]


def test_header_key_given_twice_is_refused_naming_both_lines(tmp_path):
    """Two '# units:' lines used to take the last one silently (a factor 9.81 error)."""
    p = tmp_path / "twice.csv"
    p.write_text("# kind: accelerance\n# units: g/N\n# units: (m/s^2)/N\nfreq_hz,output,input,real,imag\n"
                 "1,1:+X,1:+X,1,0\n")
    with pytest.raises(FormatError, match=r"twice.csv: line 3: header key 'units' is given twice \(first on line 2\)"):
        fcsv.read(p)
    with pytest.raises(FormatError, match="line 3"):
        importers.summary(p)


def test_unknown_header_key_is_refused_listing_the_known_ones(tmp_path):
    """'# unit: g/N' (a typo) used to leave the units unknown without a word."""
    p = tmp_path / "typo.csv"
    p.write_text("# kind: accelerance\n# unit: g/N\nfreq_hz,output,input,real,imag\n1,1:+X,1:+X,1,0\n")
    with pytest.raises(FormatError) as err:
        fcsv.read(p)
    msg = str(err.value)
    assert "typo.csv: line 2: unknown header key 'unit'" in msg
    assert all(k in msg for k in fcsv.HEADER_KEYS)


def test_free_comments_and_repeated_comment_keys_are_accepted(tmp_path):
    p = tmp_path / "notes.csv"
    p.write_text("# Hull test, shaft removed\n# comment: run 3\n# comment: tap tip: steel\n# kind: mobility\n"
                 "# units: (m/s)/N\nfreq_hz,output,input,real,imag\n1,1:+X,1:+X,2,0\n")
    frf = fcsv.read(p)
    assert frf.units == "SI" and frf.data[0, 0, 0] == 2
