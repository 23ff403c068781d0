"""Issue 19 (the user contract, round two): measured-data files and CLI options that were accepted,
silently dropped or reported badly (items 8, 15, 16).

Each case is run as a user would (``python -m hybridfbsm ...``) where the message on stderr is the
point, and checks one line naming the file and the record/channel/frequency at fault.
"""
import os
import re
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from hybridfbsm import FRF, importers
from hybridfbsm.errors import DofMismatchError, DroppedDataNote, FormatError, GridError, KindError

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"
HEAD = "# kind: receptance\n# units: m/N\n"


def _cli(*args, cwd=ROOT):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}  # the worktree's package, from any folder
    return subprocess.run([sys.executable, "-m", "hybridfbsm", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=300)


def _one_error_line(r, command, pattern):
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert re.fullmatch(f"hybridfbsm {command}: " + pattern + r"[^\n]*\n", r.stderr), r.stderr


# ----------------------------------------------------------------------------- item 8: silent drops
def test_extra_csv_columns_are_noted_on_stderr(tmp_path):
    src = tmp_path / "x.csv"
    src.write_text(HEAD + "freq_hz,output,input,real,imag,comment\n1,1:+X,1:+X,1,0,a\n2,1:+X,1:+X,2,0,b\n")
    with pytest.warns(DroppedDataNote, match=r"column\(s\) \['comment'\] are not FRF columns .*not read"):
        frf = importers.read(src)
    assert frf.data[:, 0, 0].tolist() == [1, 2]
    r = _cli("convert", src, tmp_path / "x.h5")
    assert r.returncode == 0, r.stderr
    assert re.fullmatch(r"note: " + re.escape(str(src)) + r": column\(s\) \['comment'\] are not FRF columns[^\n]*"
                        r"not read\n", r.stderr), r.stderr


@pytest.mark.parametrize("fmt", ["csv", "h5"])
def test_coherence_above_one_is_refused_naming_file_channel_and_frequency(tmp_path, fmt):
    freq = np.array([1.0, 2.0, 3.0])
    coh = np.full((3, 1, 2), 0.9)
    coh[1, 0, 1] = 1.2
    frf = FRF(freq, np.ones((3, 1, 2), complex), ["1:+X"], ["1:+X", "2:+Y"], "receptance", "SI", coh)
    src = tmp_path / f"coh.{fmt}"
    importers.write(frf, src)
    with pytest.raises(FormatError, match=re.escape(str(src)) + r".*coherence 1.2 of 1:\+X / 2:\+Y at 2 Hz is "
                       r"outside \[0, 1\]"):
        importers.read(src)
    r = _cli("convert", src, tmp_path / f"out.{'uff' if fmt == 'h5' else 'h5'}")
    _one_error_line(r, "convert", re.escape(str(src)) + r".*coherence 1.2 of 1:\+X / 2:\+Y at 2 Hz is outside")
    assert not list(tmp_path.glob("out.*"))


def test_a_value_that_overflows_on_conversion_to_si_names_the_record(tmp_path):
    """1e308 g/N is finite in the file but inf in SI (m/s^2/N): it was written to HDF5 as inf."""
    frf = FRF(np.array([1.0, 2.0, 3.0]), np.ones((3, 1, 1), complex), ["1:+X"], ["2:+X"], "accelerance", "SI")
    one = tmp_path / "one.uff"
    importers.write(frf, one)
    text = one.read_text()
    si, g = "Acceleration         m/s^2               ", "Acceleration         g                   "
    values = "  1.000000000000e+00  0.000000000000e+00  1.000000000000e+00  0.000000000000e+00\n"
    assert si in text and values in text
    src = tmp_path / "g.uff"
    src.write_text(text.replace(si, g).replace(values, values.replace("1.000000000000e+00  0.0000000000"
                                                                      "00e+00\n", "1.000000000000e+308  0.0e+00\n")))
    with pytest.raises(FormatError, match=re.escape(str(src)) + r": record \d+ \(dataset 58, FRF 1:1 / 2:1\): value "
                       r"1e\+308\+0j at 2 Hz overflows when converted to SI \(x 9.80665\)"):
        importers.read(src)
    r = _cli("convert", src, tmp_path / "g.h5")
    _one_error_line(r, "convert", re.escape(str(src)) + r": record \d+ .*overflows when converted to SI")
    assert not (tmp_path / "g.h5").exists()


def test_csv_values_that_overflow_in_si_are_refused(tmp_path):
    src = tmp_path / "g.csv"
    src.write_text("# kind: accelerance\n# units: g/N\nfreq_hz,output,input,real,imag\n1,1:+X,1:+X,1e308,0\n"
                   "2,1:+X,1:+X,1,0\n")
    with pytest.raises(FormatError, match=re.escape(str(src)) + r": value 1e\+308\+0j at 1 Hz overflows"):
        importers.read(src)


@pytest.mark.parametrize("args", [("modes", SAMPLE / "propeller_shaft.toml", "--fmax", "nan"),
                                  ("plot", SAMPLE / "assembly_test.csv", "--fmin", "inf"),
                                  ("modal", SAMPLE / "assembly_test.uff", "--band", "2", "nan"),
                                  ("frf", SAMPLE / "propeller_shaft.toml", "--out", "x.h5", "--fmin", "1", "--fmax",
                                   "10", "--df=-inf")])
def test_non_finite_numeric_options_are_refused(tmp_path, args):
    r = _cli(*args, cwd=tmp_path)
    assert r.returncode == 2 and r.stdout == "", (r.returncode, r.stdout)
    _one_error_line(r, args[0], r"--[\w-]+ [^:]*-?(nan|inf): expected a finite number")
    assert not list(tmp_path.iterdir())


# ----------------------------------------------------------------------------- item 15: tracebacks
def _h5_variant(tmp_path, edit):
    import h5py

    path = tmp_path / "bad.h5"
    shutil.copy(SAMPLE / "hull_measured.h5", path)
    with h5py.File(path, "r+") as f:
        edit(f)
    return path


def _string_freq(f):
    n = len(f["freq_hz"])
    del f["freq_hz"]
    f["freq_hz"] = np.array([b"f%d" % i for i in range(n)])


def _bad_axis(f):
    rows = f["outputs"][()]
    rows["axis"][0] = 7
    f["outputs"][...] = rows


def _bad_kind(f):
    f.attrs["kind"] = "acceleration"


@pytest.mark.parametrize("edit,error,words", [
    (_string_freq, FormatError, r"/freq_hz holds \|S\d+ values; expected numbers \(Hz\)"),
    (_bad_axis, FormatError, r"DOF table /outputs row 0: DOF axis must be 0..5"),
    (_bad_kind, KindError, r"attribute 'kind': unknown FRF kind 'acceleration'"),
])
def test_hdf5_faults_name_the_file(tmp_path, edit, error, words):
    path = _h5_variant(tmp_path, edit)
    with pytest.raises(error, match=re.escape(str(path)) + ": " + words):
        importers.read(path)
    _one_error_line(_cli("convert", path, tmp_path / "out.uff"), "convert", re.escape(str(path)) + ": " + words)


def test_an_image_suffix_matplotlib_cannot_write_is_refused_before_any_work(tmp_path, monkeypatch):
    from hybridfbsm import quicklook

    monkeypatch.setattr(importers, "read", lambda *a, **k: pytest.fail("read before checking the suffix"))
    with pytest.raises(Exception, match=r"x.csv: --out must name an image file; matplotlib writes .*\.png.*not "
                       r"\.csv"):
        quicklook.quicklook(SAMPLE / "assembly_test.csv", out=tmp_path / "x.csv")
    r = _cli("modal", SAMPLE / "assembly_test.uff", "--plot", tmp_path / "x.txt")
    _one_error_line(r, "modal", re.escape(str(tmp_path / "x.txt")) + r": --plot must name an image file")
    assert "modes in" not in r.stdout and not (tmp_path / "x.txt").exists()


# ----------------------------------------------------------------------------- item 16: messages
def test_a_duplicated_csv_row_is_named(tmp_path):
    src = tmp_path / "d.csv"
    rows = ["1,1:+X,1:+X,1,0", "2,1:+X,1:+X,1,0", "1,1:+X,2:+X,1,0", "2,1:+X,2:+X,1,0"]
    src.write_text(HEAD + "freq_hz,output,input,real,imag\n" + "\n".join(rows + [rows[1]]) + "\n")
    with pytest.raises(DofMismatchError, match=re.escape(str(src)) + r": pair 1:\+X / 1:\+X appears twice at 2 Hz "
                       r"\(lines 5 and 8\): a duplicated row"):
        importers.read(src)
    wide = tmp_path / "w.csv"
    wide.write_text(HEAD + "freq_hz,re(1:+X;1:+X),im(1:+X;1:+X)\n1,1,0\n2,1,0\n2,1,0\n3,1,0\n")
    with pytest.raises(GridError, match=re.escape(str(wide)) + r": lines 5 and 6 both give 2 Hz: a duplicated row"):
        importers.read(wide)


def test_warnings_print_as_one_line_each(tmp_path):
    """A UFF record repeated with the same data is skipped with a warning: one line, no source location."""
    frf = FRF(np.array([1.0, 2.0]), np.ones((2, 1, 1), complex), ["1:+X"], ["2:+X"], "accelerance", "SI")
    src = tmp_path / "twice.uff"
    importers.write(frf, src)
    text = src.read_text()
    block = text[text.index("    -1\n    58"):]
    src.write_text(text + block)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert importers.read(src).data.shape == (2, 1, 1)
    r = _cli("convert", src, tmp_path / "twice.h5")
    assert r.returncode == 0, r.stderr
    assert re.fullmatch(r"hybridfbsm: warning: " + re.escape(str(src)) + r": record \d+ repeats record \d+ "
                        r"[^\n]*it is skipped\n", r.stderr), r.stderr
