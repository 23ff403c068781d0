"""No command replaces a user's file unasked, or an input at all (issue 19, items 9-13).

The convention (docs/cli.md, "The contract"): an output file that exists is
refused with a one-line error unless ``--force``; an output that is one of the
command's inputs (same path, a link, or a derived name such as ``modal
--shapes X.csv``'s ``X_shapes.csv``) is refused even with ``--force``. The
truth of each test is the bytes of the user's file before and after.
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from hybridfbsm import cli, importers

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"
CONFIG = SAMPLE / "propeller_shaft.toml"
SMALL_GRID = ["--outputs", "propeller:+Y", "--inputs", "propeller:+Y", "--fmin", "1", "--fmax", "5", "--df", "1"]


def run(capsys, *args):
    code = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def refused(code, err, *needles):
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    for n in needles:
        assert str(n) in lines[0], lines[0]


# ----------------------------------------------------------------------------- item 9: frf --out
def test_frf_refuses_to_replace_an_existing_file_unless_force(tmp_path, capsys):
    mine = tmp_path / "measured.h5"
    shutil.copyfile(SAMPLE / "hull_measured.h5", mine)
    before = mine.read_bytes()
    code, _, err = run(capsys, "frf", CONFIG, "--out", mine, *SMALL_GRID, "--quiet")
    refused(code, err, mine, "--force")
    assert mine.read_bytes() == before
    code, out, err = run(capsys, "frf", CONFIG, "--out", mine, *SMALL_GRID, "--quiet", "--force")
    assert code == 0, err
    frf = importers.read(mine)  # replaced, on request, by the model's FRFs
    assert frf.outputs.labels == ["1:+Y"] and len(frf.freq) == 5


def test_frf_never_writes_over_its_configuration_or_a_bearing_table(tmp_path, capsys):
    cfg = tmp_path / "shaft.toml"
    text = CONFIG.read_text().replace('name = "stern_bearing"\n', 'name = "stern_bearing"\ntable = "journal.csv"\n', 1)
    cfg.write_text(text)
    table = tmp_path / "journal.csv"
    table.write_text("speed_rpm,k_yy,k_zz\n300,1e7,1e7\n1200,2e7,2e7\n")
    before = table.read_bytes()
    code, _, err = run(capsys, "frf", cfg, "--out", table, *SMALL_GRID, "--quiet", "--force")
    refused(code, err, table, "names the input file")
    assert table.read_bytes() == before


# ----------------------------------------------------------------------------- item 10: modal --shapes
MODAL = ["--band", "90", "130", "--max-order", "20"]


def test_modal_csv_shapes_never_replace_the_input_through_the_derived_name(tmp_path, capsys):
    src = tmp_path / "x_shapes.csv"
    shutil.copyfile(SAMPLE / "assembly_test.csv", src)
    before = src.read_bytes()
    code, _, err = run(capsys, "modal", src, *MODAL, "--shapes", tmp_path / "x.csv", "--force")
    refused(code, err, "x_shapes.csv", "names the input file")
    assert src.read_bytes() == before and not (tmp_path / "x.csv").exists()


def test_modal_csv_shapes_refuse_an_existing_derived_file_unless_force(tmp_path, capsys):
    mine = tmp_path / "fit_shapes.csv"
    mine.write_text("my own shapes\n")
    code, _, err = run(capsys, "modal", SAMPLE / "assembly_test.csv", *MODAL, "--shapes", tmp_path / "fit.csv")
    refused(code, err, mine, "--force")
    assert mine.read_text() == "my own shapes\n" and not (tmp_path / "fit.csv").exists()


def test_modal_plot_and_shapes_may_not_name_the_same_file(tmp_path, capsys):
    code, _, err = run(capsys, "modal", SAMPLE / "assembly_test.csv", *MODAL, "--plot", tmp_path / "a_shapes.csv",
                       "--shapes", tmp_path / "a.csv")
    refused(code, err, "name the same file")


def test_modal_refuses_an_output_that_is_a_hard_link_to_the_input(tmp_path, capsys):
    src = tmp_path / "test.csv"
    shutil.copyfile(SAMPLE / "assembly_test.csv", src)
    os.link(src, tmp_path / "fit.csv")
    before = src.read_bytes()
    code, _, err = run(capsys, "modal", src, *MODAL, "--shapes", tmp_path / "fit.csv", "--force")
    refused(code, err, "names the input file")
    assert src.read_bytes() == before


# ----------------------------------------------------------------------------- item 11: plot
@pytest.mark.parametrize("explicit", [True, False])
def test_plot_refuses_to_replace_an_existing_image_unless_force(tmp_path, capsys, monkeypatch, explicit):
    monkeypatch.chdir(tmp_path)
    image = tmp_path / ("fig.png" if explicit else "assembly_test.png")  # the default name: <stem>.png here
    image.write_bytes(b"my figure")
    opts = ["--out", image] if explicit else []
    args = ["plot", SAMPLE / "assembly_test.csv", "--outputs", "1:+X", "--inputs", "1:+X", *opts]
    code, _, err = run(capsys, *args)
    refused(code, err, image.name, "--force")
    assert image.read_bytes() == b"my figure"
    code, _, err = run(capsys, *args, "--force")
    assert code == 0, err
    assert image.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_never_writes_over_its_input(tmp_path, capsys):
    src = tmp_path / "h.csv"
    shutil.copyfile(SAMPLE / "assembly_test.csv", src)
    before = src.read_bytes()
    code, _, err = run(capsys, "plot", src, "--outputs", "1:+X", "--inputs", "1:+X", "--out", src, "--force")
    refused(code, err, "names the input file")
    assert src.read_bytes() == before
