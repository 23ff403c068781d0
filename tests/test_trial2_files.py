"""Files from a new user's second trial of the FRF file commands: a CSV row that lost a field, ``inspect``
agreeing with the readers, and output paths that cannot be written (run through ``cli.main`` as a user would)."""
from __future__ import annotations

from pathlib import Path

import pytest

from hybridfbsm import cli, importers
from hybridfbsm.errors import FormatError
from hybridfbsm.importers import csv as fcsv

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data"


def run(capsys, *args):
    code = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def one_line(code, err, *needles):
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1, err
    for n in needles:
        assert n in lines[0], (n, lines[0])


def _data_line(lines: list[str], k: int) -> int:
    """Index of the k-th data row (after the ``#`` lines and the column names)."""
    return [i for i, ln in enumerate(lines) if ln and not ln.startswith("#")][k + 1]


# ------------------------------------------------------------------ 1: a row missing its last field
def test_convert_refuses_a_csv_row_missing_its_last_field(tmp_path, capsys):
    lines = (SAMPLE / "assembly_test.csv").read_text().split("\n")
    i = _data_line(lines, 2)
    names = lines[_data_line(lines, 0) - 1].split(",")
    lines[i] = lines[i].rsplit(",", 1)[0]  # cut the final ",coh" value
    src, out = tmp_path / "cut.csv", tmp_path / "o.h5"
    src.write_text("\n".join(lines))
    code, _, err = run(capsys, "convert", src, out)
    one_line(code, err, "cut.csv", f"line {i + 1}", repr(names[-1]), "missing")
    assert not out.exists()


def test_a_short_long_layout_row_is_refused_but_an_empty_cell_is_not(tmp_path):
    p = tmp_path / "l.csv"
    head = "# kind: mobility\n# units: SI\nfreq_hz,output,input,real,imag,coherence\n"
    p.write_text(head + "1,1:+X,1:+X,1,0,0.9\n2,1:+X,1:+X,1,0,\n3,1:+X,1:+X,1,0\n")
    with pytest.raises(FormatError, match=r"l\.csv: line 6: 5 of 6 fields: column 'coherence'"):
        fcsv.read(p)
    p.write_text(head + "1,1:+X,1:+X,1,0,0.9\n2,1:+X,1:+X,1,0,\n3,1:+X,1:+X,1,0,0.8\n")
    frf = fcsv.read(p)  # an empty coherence cell is "none for that line", as documented
    assert frf.coherence[0, 0, 0] == 0.9 and frf.coherence[1, 0, 0] != frf.coherence[1, 0, 0]
    assert importers.read(p).data.shape == (3, 1, 1)


# ------------------------------------------------------------------ 3: outputs that cannot be written
@pytest.fixture
def no_reading(monkeypatch):
    """Fail if the input is read: the output's problems must be found before any work."""
    def read(*a, **k):
        raise AssertionError("the input was read before the output was checked")

    monkeypatch.setattr(importers, "read", read)


def test_convert_into_a_missing_folder_names_the_output(tmp_path, capsys, no_reading):
    out = tmp_path / "nofolder" / "o.h5"
    code, _, err = run(capsys, "convert", SAMPLE / "hull_measured.h5", out)
    one_line(code, err, str(out), "nofolder does not exist")
    assert ".tmp" not in err and "Errno" not in err


def test_convert_into_a_folder_that_refuses_files_names_the_output(tmp_path, capsys, monkeypatch, no_reading):
    """As /proc does for root: the permission bits say writable, creating a file fails (ENOENT)."""
    import tempfile

    from hybridfbsm.importers import _io

    real = tempfile.mkstemp
    locked = tmp_path / "locked"
    locked.mkdir()

    def mkstemp(*a, dir=None, **k):
        if Path(dir) == locked:
            raise FileNotFoundError(2, "No such file or directory", str(Path(dir) / ".o.h5.x.tmp"))
        return real(*a, dir=dir, **k)

    monkeypatch.setattr(_io.tempfile, "mkstemp", mkstemp)
    out = locked / "o.h5"
    code, _, err = run(capsys, "convert", SAMPLE / "hull_measured.h5", out)
    one_line(code, err, str(out), "is not writable")
    assert ".tmp" not in err and "Errno" not in err


@pytest.mark.parametrize("force", [[], ["--force"]])
def test_convert_onto_a_folder_says_it_is_a_folder(tmp_path, capsys, no_reading, force):
    out = tmp_path / "v2.h5"
    out.mkdir()
    code, _, err = run(capsys, "convert", SAMPLE / "hull_measured.h5", out, *force)
    one_line(code, err, str(out), "is a folder")
    assert ".tmp" not in err and out.is_dir() and not any(out.iterdir())


def test_frf_out_onto_a_folder_says_it_is_a_folder(tmp_path, capsys):
    out = tmp_path / "v2.h5"
    out.mkdir()
    code, _, err = run(capsys, "frf", SAMPLE / "propeller_shaft.toml", "--out", out, "--force")
    one_line(code, err, str(out), "names a folder")


# ------------------------------------------------------------------ 2: inspect says what the readers refuse
def _header_edit(tmp_path, key: str, value: str) -> Path:
    text = (SAMPLE / "assembly_test.csv").read_text()
    lines = [f"# {key}: {value}" if ln.startswith(f"# {key}:") else ln for ln in text.split("\n")]
    p = tmp_path / f"{key}.csv"
    p.write_text("\n".join(lines))
    return p


def _inspect_and_convert(capsys, tmp_path, src):
    """inspect's text, its exit code and convert's one-line error for the same file."""
    code, out, err = run(capsys, "inspect", src)
    assert code == 0, err
    c2, _, err2 = run(capsys, "convert", src, tmp_path / "o.h5")
    one_line(c2, err2)
    return out.splitlines(), err2.strip().split("convert: ", 1)[1]


@pytest.mark.parametrize(("key", "value", "needle"), [("units", "furlongs/N", "furlongs"),
                                                      ("kind", "inertance", "inertance")])
def test_inspect_shows_the_csv_header_problem_convert_refuses(tmp_path, capsys, key, value, needle):
    src = _header_edit(tmp_path, key, value)
    lines, refused = _inspect_and_convert(capsys, tmp_path, src)
    assert lines[0] == f"{src}: csv, not readable: {refused}" and needle in refused and src.name in refused
    assert "SI" not in lines[0].split("not readable")[0] and not any(ln.startswith("  problem:") for ln in lines)
    assert importers.summary(src)["problem"] == refused


def test_inspect_shows_an_hdf5_units_attribute_the_reader_refuses(tmp_path, capsys):
    import h5py

    src = tmp_path / "fur.h5"
    src.write_bytes((SAMPLE / "hull_measured.h5").read_bytes())
    with h5py.File(src, "a") as f:
        f.attrs["units"] = "furlongs"
    lines, refused = _inspect_and_convert(capsys, tmp_path, src)
    assert lines[0] == f"{src}: hdf5, not readable: {refused}" and "'furlongs'" in refused
    assert importers.summary(src)["problem"] == refused
    assert importers.summary(SAMPLE / "hull_measured.h5")["problem"] is None


def test_inspect_of_a_csv_cut_mid_line_gives_the_readers_error(tmp_path, capsys):
    text = (SAMPLE / "assembly_test.csv").read_text()
    src = tmp_path / "cut.csv"
    src.write_text(text[:text.index(",", text.index("\n", 30000) + 200) + 3])  # ends "...,-4"
    code, out, err = run(capsys, "inspect", src)
    one_line(code, err, "cut.csv", "fields", "missing")
    assert "problem: None" not in out
    c2, _, err2 = run(capsys, "convert", src, tmp_path / "o.h5")
    assert c2 == 2 and err2.split(": ", 1)[1] == err.split(": ", 1)[1]
