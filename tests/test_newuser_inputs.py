"""A new user's trial (findings_newuser): input files that were read wrongly or reported badly.

Each case corrupts a copy of a bundled sample file in a known place (a record cut, a cell
emptied, a frequency row deleted, a node dropped) and checks that the message names that
place, in the file's own terms, and no Python argument.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from hybridfbsm import importers
from hybridfbsm.dofs import Dof
from hybridfbsm.errors import DofMismatchError, FormatError, GridError
from hybridfbsm.importers import uff
from hybridfbsm.pipeline.job import load_job
from hybridfbsm.pipeline.stages.inputs import read_inputs

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"
JOB = SAMPLE / "shaft_hull_job.toml"
FILES = ("hull_measured.uff", "hull_measured.h5", "propeller_shaft.toml", "assembly_test.uff", "assembly_test.csv",
         "assembly_modal.uff", "assembly_modal.csv")


def _job(tmp_path, replace: dict, name="job.toml") -> Path:
    """The sample job with each key of ``replace`` replaced by its value (once), files by absolute paths."""
    text = JOB.read_text()
    for old, new in replace.items():
        assert old in text, old
        text = text.replace(old, new, 1)
    for f in FILES:
        text = text.replace(f'"{f}"', f'"{(SAMPLE / f).as_posix()}"')
    path = tmp_path / name
    path.write_text(text)
    return path


def _csv_lines(src: Path):
    lines = src.read_text().splitlines(keepends=True)
    head = next(k for k, t in enumerate(lines) if t.startswith("freq_hz"))
    return lines, head


# ------------------------------------------------------------------ item 11: missing values, no Python argument
def test_uff_cut_at_a_record_boundary_names_the_pair_and_the_last_record(tmp_path):
    test = importers.read(SAMPLE / "assembly_test.uff")
    full = tmp_path / "full.uff"
    importers.write(test, full, coherence=False)
    text = full.read_bytes()
    cut = tmp_path / "cut.uff"
    cut.write_bytes(text[:text.rindex(b"    -1\n    58 ")])  # the last record gone, the file still well formed
    gone, last = uff.read_headers(full)[-1], uff.read_headers(cut)[-1]
    pair = f"{Dof.from_uff(gone.rsp_node, gone.rsp_dir).label} / {Dof.from_uff(gone.ref_node, gone.ref_dir).label}"
    with pytest.raises(DofMismatchError) as exc:
        importers.read(cut)
    msg = str(exc.value)
    assert f"lacks 1 output/input pair(s): {pair};" in msg and f"last FRF record is number {last.record}," in msg
    assert "allow_missing" not in msg and "export the missing functions" in msg and "\n" not in msg


def test_csv_empty_cell_says_which_line_and_column_to_fill(tmp_path):
    lines, head = _csv_lines(SAMPLE / "assembly_test.csv")
    col = lines[head].rstrip("\n").split(",").index("im(shaft/1:+X;shaft/1:+Y)")
    cells = lines[head + 10].rstrip("\n").split(",")
    cells[col] = ""
    lines[head + 10] = ",".join(cells) + "\n"
    bad = tmp_path / "empty.csv"
    bad.write_text("".join(lines))
    with pytest.raises(FormatError) as exc:
        importers.read(bad)
    msg = str(exc.value)
    assert msg.startswith(f"{bad}: line {head + 11}, column 'im(shaft/1:+X;shaft/1:+Y)': the cell is empty")
    assert "allow_missing" not in msg and "give it a number" in msg


def test_missing_pairs_in_a_job_say_what_to_fix_in_the_file(tmp_path):
    test = importers.read(SAMPLE / "assembly_test.uff")
    full = tmp_path / "full.uff"
    importers.write(test, full, coherence=False)
    text = full.read_bytes()
    (tmp_path / "cut.uff").write_bytes(text[:text.rindex(b"    -1\n    58 ")])
    job = load_job(_job(tmp_path, {'frf = "assembly_test.uff"': f'frf = "{(tmp_path / "cut.uff").as_posix()}"'}))
    with pytest.raises(DofMismatchError, match=re.escape(f"{job.path}: [test] frf: {tmp_path / 'cut.uff'}: ")) as e:
        read_inputs(job)
    assert "allow_missing" not in str(e.value)


# ------------------------------------------------------------------ item 12: a deleted frequency row
def _without_row(tmp_path, freq: str) -> Path:
    lines, head = _csv_lines(SAMPLE / "assembly_test.csv")
    row = next(k for k in range(head + 1, len(lines)) if lines[k].split(",", 1)[0] == freq)
    out = tmp_path / "missrow.csv"
    out.write_text("".join(lines[:row] + lines[row + 1:]))
    return out


def test_deleted_csv_row_named_when_the_job_reads_its_inputs(tmp_path):
    bad = _without_row(tmp_path, "49.75")
    job = load_job(_job(tmp_path, {'frf = "assembly_test.uff"': f'frf = "{bad.as_posix()}"',
                                   'modal = "assembly_modal.uff"': 'modal = "assembly_modal.csv"'}))
    with pytest.raises(GridError) as exc:
        read_inputs(job)
    assert str(exc.value).startswith(f"{job.path}: [test] frf: {bad}: line(s) 49.75 Hz of the band are missing")


def test_inspect_warns_of_uneven_lines(tmp_path):
    from hybridfbsm.cli import main

    bad = _without_row(tmp_path, "49.75")
    assert importers.summary(SAMPLE / "assembly_test.csv")["uneven_lines"] is None
    assert "line(s) missing at 49.75 Hz" in importers.summary(bad)["uneven_lines"]
    h5 = tmp_path / "missrow.h5"
    importers.write(importers.read(bad), h5)
    assert "line(s) missing at 49.75 Hz" in importers.summary(h5)["uneven_lines"]
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["inspect", str(bad)]) == 0
    assert "  warning: uneven line spacing: the step is 0.25 Hz" in out.getvalue()


def test_band_coverage_names_the_line_the_test_lacks():
    import numpy as np

    from hybridfbsm import FRF
    from hybridfbsm.uncertainty.bands import Band, band_coverage

    freq = np.arange(1.0, 3.01, 0.25)
    ones = np.ones((len(freq), 1, 1))
    band = Band(freq, ones, 0.5 * ones, 2 * ones)
    test = FRF(np.delete(freq, 3), np.ones((len(freq) - 1, 1, 1)), ["1:+X"], ["1:+X"], source="t.csv")
    with pytest.raises(GridError, match=r"t.csv: its 8 lines differ from the prediction's 9: it lacks the "
                                        r"prediction's line\(s\) 1.75 Hz"):
        band_coverage(band, test, min_coherence=None)


# ------------------------------------------------------------------ item 6: the bundled CSV test file in the job
def _summary_of(path) -> dict:
    import json

    from hybridfbsm.pipeline.runner import run
    from hybridfbsm.report import _strict

    return json.loads(json.dumps(_strict(run(path).summary()), default=lambda o: o.item()))


def _close(got, ref, where=""):
    """Same keys, lengths, strings and integers; floats to 1e-4 (the CSV keeps 6 significant digits)."""
    import math

    if isinstance(ref, dict):
        assert sorted(got) == sorted(ref), where
        for k in ref:
            _close(got[k], ref[k], f"{where}/{k}")
    elif isinstance(ref, list):
        assert len(got) == len(ref), where
        for i, (g, r) in enumerate(zip(got, ref, strict=True)):
            _close(g, r, f"{where}[{i}]")
    elif isinstance(ref, float):
        assert math.isclose(got, ref, rel_tol=1e-4, abs_tol=1e-5), f"{where}: {got} != {ref}"
    else:
        assert got == ref, f"{where}: {got!r} != {ref!r}"


def test_csv_test_file_gives_the_uff_jobs_summary(tmp_path):
    import json

    ref = json.loads((ROOT / "tests" / "data" / "sample_summary_reference.json").read_text())  # the UFF test file
    got = _summary_of(_job(tmp_path, {'frf = "assembly_test.uff"': 'frf = "assembly_test.csv"'}))
    for key in ("job", "job_sha256"):
        got.pop(key, None), ref.pop(key, None)
    got["hashes"].pop("test"), ref["hashes"].pop("test")
    assert got["n_paired"] == ref["n_paired"] == 13 and got["n_modal_file_paired"] == ref["n_modal_file_paired"]
    _close(got, ref)


def test_csv_groups_are_matched_like_the_uff_labels(tmp_path):
    for modal in ("assembly_modal.uff", "assembly_modal.csv"):
        inp = read_inputs(load_job(_job(tmp_path, {'frf = "assembly_test.uff"': 'frf = "assembly_test.csv"',
                                                   'modal = "assembly_modal.uff"': f'modal = "{modal}"'})))
        uff_inp = read_inputs(load_job(_job(tmp_path, {'modal = "assembly_modal.uff"': f'modal = "{modal}"'},
                                            name="uff.toml")))
        assert inp.test_frf.outputs == uff_inp.test_frf.outputs and inp.test_frf.inputs == uff_inp.test_frf.inputs
        inp.test_modal.dofs.locate(inp.test_frf.outputs)  # the modal fit holds every test output


def test_csv_group_against_hull_nodes_is_refused(tmp_path):
    text = (SAMPLE / "assembly_test.csv").read_text()
    bad = tmp_path / "grouped.csv"
    bad.write_text(text.replace("(shaft/11:+X;", "(hull/11:+X;"))
    job = load_job(_job(tmp_path, {'frf = "assembly_test.uff"': f'frf = "{bad.as_posix()}"'}))
    with pytest.raises(Exception, match=re.escape(f"{bad}: channel hull/11:+X: the file puts it in group 'hull', "
                                                  "but [test] hull_nodes = [1000, 1999] makes node 11 a "
                                                  "shaft node")):
        read_inputs(job)


# ------------------------------------------------------------------ item 10: a hull file without a test channel
def test_hull_file_without_a_test_channel_is_named_when_inputs_are_read(tmp_path):
    hull = importers.read(SAMPLE / "hull_measured.uff")
    short = tmp_path / "hull_no1015.uff"
    importers.write(hull.sel(outputs=[d for d in hull.outputs if d.node != 1015]), short, binary=True)
    job = load_job(_job(tmp_path, {'file = "hull_measured.uff"': f'file = "{short.as_posix()}"'}))
    with pytest.raises(DofMismatchError) as exc:
        read_inputs(job)
    assert str(exc.value).startswith(
        f"{job.path}: [test] frf: {SAMPLE / 'assembly_test.uff'}: hull channel 1015:+X (node 1015 is in [test] "
        f"hull_nodes = [1000, 1999]) is not an output of the [hull] file {short} (no channel at that node)")


def test_sweep_output_at_a_node_the_hull_lacks_names_the_key(tmp_path):
    job = load_job(_job(tmp_path, {'"hull/1015:+Y"]': '"hull/1999:+Y"]'}))
    with pytest.raises(DofMismatchError, match=re.escape(
            f"{job.path}: [[sweep]] #2 outputs: 'hull/1999:+Y': the [hull] file {SAMPLE / 'hull_measured.uff'} has "
            "no channel at node 1999")):
        read_inputs(job)


# ------------------------------------------------------------------ item 14 and D10: the wrong file given
@pytest.mark.parametrize("name,kind", [("hull_measured.uff", "a UFF"), ("hull_measured.h5", "an HDF5"),
                                       ("assembly_test.csv", "a CSV")])
def test_data_file_given_as_the_job(name, kind):
    from hybridfbsm.errors import ConfigError

    with pytest.raises(ConfigError, match=re.escape(f"{SAMPLE / name}: not a job file (TOML): it looks like {kind} "
                                                    "data file")):
        load_job(SAMPLE / name)


def test_folder_given_as_the_job(tmp_path):
    from hybridfbsm.errors import ConfigError

    with pytest.raises(ConfigError, match=re.escape(f"{tmp_path}: is a folder; give a job file (.toml)")):
        load_job(tmp_path)
    with pytest.raises(ConfigError, match=re.escape(f"{SAMPLE}: is a folder; give a job file (.toml) such as "
                                                    f"{SAMPLE / 'shaft_hull_identify_job.toml'}")):
        load_job(SAMPLE)


def test_empty_out_is_refused_before_anything(tmp_path, capsys):
    from hybridfbsm.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["run", str(JOB), "--out", ""])
    assert exc.value.code == 2 and "argument --out: an empty path" in capsys.readouterr().err
    assert not (SAMPLE / "report").exists()


@pytest.mark.parametrize("name,words", [("hull_standin.toml", "is a hull stand-in FE model (hybridfbsm.hull.build)"),
                                        ("shaft_hull_job.toml", "is a job file (hybridfbsm run)")])
def test_other_toml_given_as_a_shaft_configuration(name, words, capsys):
    from hybridfbsm.cli import main

    assert main(["modes", str(SAMPLE / name)]) == 2
    err = capsys.readouterr().err
    assert f"{SAMPLE / name}: {words}, not a shaft configuration" in err and "unknown key" not in err


def test_hdf5_nan_names_the_pair_and_frequency(tmp_path):
    h = importers.read(SAMPLE / "hull_measured.h5")
    data = h.data.copy()
    data[240, 5, 2] = complex("nan")
    p = tmp_path / "nan.h5"
    importers.write(h.replace(data=data), p)
    pair = f"{h.outputs[5].full_label} / {h.inputs[2].full_label}"
    with pytest.raises(FormatError, match=re.escape(f"{p}: /data: {pair} at {h.freq[240]:g} Hz: value (nan")) as e:
        importers.read(p)
    assert "allow_missing" not in str(e.value) and "give every value in the file" in str(e.value)


@pytest.mark.parametrize("name,words", [("propeller_shaft.toml", "is a shaft configuration"),
                                        ("hull_standin.toml", "is a hull stand-in FE model")])
def test_other_toml_given_as_the_job(name, words):
    from hybridfbsm.errors import ConfigError

    with pytest.raises(ConfigError, match=re.escape(f"{SAMPLE / name}: {words}")) as exc:
        load_job(SAMPLE / name)
    assert "not a job file" in str(exc.value) and "unknown top-level keys" not in str(exc.value)


def test_test_file_on_another_grid_is_not_taken_for_deleted_lines(tmp_path):
    from hybridfbsm.pipeline.stages.inputs import check_test_lines

    hull = importers.read(SAMPLE / "hull_measured.h5").band(2.0, 250.0).replace(coherence=None)
    files = {"test": tmp_path / "t.csv", "hull": SAMPLE / "hull_measured.h5"}
    job = load_job(JOB)
    coarse = hull.replace(freq=hull.freq[::2], data=hull.data[::2])  # every other line: a grid of its own
    check_test_lines(job, coarse, hull, files)
    cut = hull.replace(freq=hull.freq[np.r_[0:100, 103:len(hull.freq)]], data=hull.data[np.r_[0:100, 103:993]])
    with pytest.raises(GridError, match=re.escape("line(s) 27, 27.25, 27.5 Hz of the band are missing")):
        check_test_lines(job, cut, hull, files)
