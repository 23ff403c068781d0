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


@pytest.mark.parametrize("suffix", [".h5", ".csv"])
def test_frf_keeps_a_file_that_appears_at_out_while_it_computes(tmp_path, capsys, monkeypatch, suffix):
    from hybridfbsm import cli_tools

    out = tmp_path / f"shaft{suffix}"
    chunk = cli_tools._chunk

    def user_saves_meanwhile(*args):
        out.write_text("saved by the user meanwhile")
        return chunk(*args)

    monkeypatch.setattr(cli_tools, "_chunk", user_saves_meanwhile)
    code, _, err = run(capsys, "frf", CONFIG, "--out", out, *SMALL_GRID, "--quiet")
    refused(code, err, out, "appeared there while the output was computed")
    assert out.read_text() == "saved by the user meanwhile"
    assert sorted(p.name for p in tmp_path.iterdir()) == [out.name]  # no temporary file left
    code, _, err = run(capsys, "frf", CONFIG, "--out", out, *SMALL_GRID, "--quiet", "--force")
    assert code == 0, err                                            # --force replaces it
    assert importers.read(out).outputs.labels == ["1:+Y"]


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


# ----------------------------------------------------------------------------- items 12, 13: the report swap
def _draw_dropping(path, text):
    """A figure whose drawing puts a user's file into the old report folder (a file saved there meanwhile)."""
    from hybridfbsm.plots import new_figure

    Path(path).write_text(text)
    fig, ax = new_figure((2, 2))
    ax[0].plot([0, 1], [0, 1])
    return fig


def _report(tmp_path, *figure):
    from hybridfbsm.report import Report

    rep = Report("t")
    rep.text("x")
    if figure:
        rep.figure("late", _draw_dropping, "", *figure)
    return rep


def _siblings(tmp_path):
    return sorted(p.name for p in tmp_path.iterdir())


def test_a_file_added_to_the_old_report_while_the_new_one_is_written_is_kept(tmp_path):
    from hybridfbsm.errors import KeptFilesWarning
    from hybridfbsm.report import MANIFEST

    out = _report(tmp_path).write(tmp_path / "report", workers=1).parent
    with pytest.warns(KeptFilesWarning, match=r"'notes.txt' \(not written by the report\); kept in .*report.kept"):
        _report(tmp_path, out / "notes.txt", "my notes").write(out, workers=1)
    assert (tmp_path / "report.kept" / "notes.txt").read_text() == "my notes"
    assert sorted(p.name for p in (tmp_path / "report.kept").rglob("*")) == ["notes.txt"]  # only the user's file
    assert (out / "figures" / "late.png").is_file() and (out / MANIFEST).is_file()     # the new report is whole
    assert _siblings(tmp_path) == ["report", "report.kept"]                            # nothing hidden left
    with pytest.warns(KeptFilesWarning, match="report.kept-2"):                         # never over a kept folder
        _report(tmp_path, out / "figures" / "mine.png", "x").write(out, workers=1)
    assert (tmp_path / "report.kept-2" / "figures" / "mine.png").read_text() == "x"


def test_a_file_saved_into_the_old_report_while_the_job_computes_is_kept_not_fatal(tmp_path):
    """Refused by the check made before computing; once the job has computed, kept aside (it failed the run)."""
    from hybridfbsm.errors import ConfigError, KeptFilesWarning
    from hybridfbsm.report import check_target

    out = _report(tmp_path).write(tmp_path / "report", workers=1).parent
    check_target(out)                                      # the job's first check passes; it computes
    (out / "notes.txt").write_text("saved meanwhile")
    with pytest.raises(ConfigError, match="'notes.txt' was not written by the report"):
        check_target(out)                                  # a new run would be told before computing
    with pytest.warns(KeptFilesWarning, match=r"'notes.txt' \(not written by the report\); kept in .*report.kept"):
        _report(tmp_path).write(out, workers=1)
    assert (tmp_path / "report.kept" / "notes.txt").read_text() == "saved meanwhile"
    assert _siblings(tmp_path) == ["report", "report.kept"]


def test_a_read_only_empty_folder_is_not_replaced(tmp_path, monkeypatch):
    """It was replaced by a new writable folder; the mode is made to bind through os.access (tests may run as
    root, for whom a 0o555 folder is writable)."""
    from hybridfbsm.errors import ConfigError
    from hybridfbsm.report import check_target

    ro = tmp_path / "ro_out"
    ro.mkdir()
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, **k: not (Path(p) == ro and mode & os.W_OK)
                        and real_access(p, mode, **k))
    with pytest.raises(ConfigError, match="ro_out: the folder is not writable"):
        check_target(ro)
    assert check_target(tmp_path / "other") == tmp_path / "other"   # an empty writable one is fine


def test_an_undeletable_old_report_file_is_kept_visibly_and_the_next_run_succeeds(tmp_path, monkeypatch):
    """The old code left it in a hidden .report.old, and the next run failed after computing ("Directory not
    empty", naming the report folder); deletion is made to fail for one file (the tests may run as root)."""
    from hybridfbsm.errors import KeptFilesWarning

    out = _report(tmp_path).write(tmp_path / "report", workers=1).parent
    real_unlink, real_os_unlink = Path.unlink, os.unlink

    def stuck(path, dir_fd=None):
        where = os.readlink(f"/proc/self/fd/{dir_fd}") if dir_fd is not None else str(Path(path).resolve().parent)
        return Path(path).name == "report.html" and ".old" in where  # the earlier report, moved aside

    def unlink(self, missing_ok=False):
        if stuck(self):
            raise PermissionError(13, "Permission denied", str(self))
        return real_unlink(self, missing_ok=missing_ok)

    def os_unlink(path, *a, dir_fd=None, **k):
        if stuck(path, dir_fd):  # shutil.rmtree unlinks by name in a folder's descriptor
            raise PermissionError(13, "Permission denied", str(path))
        return real_os_unlink(path, *a, dir_fd=dir_fd, **k)

    monkeypatch.setattr(Path, "unlink", unlink)
    monkeypatch.setattr(os, "unlink", os_unlink)
    for _ in range(2):
        with pytest.warns(KeptFilesWarning, match="'report.html' .cannot be deleted: Permission denied"):
            assert _report(tmp_path).write(out, workers=1) == out / "report.html"
    assert _siblings(tmp_path) == ["report", "report.kept", "report.kept-2"]
    assert (tmp_path / "report.kept" / "report.html").is_file()


def test_an_old_report_that_cannot_be_deleted_is_refused_before_computing(tmp_path, monkeypatch):
    from hybridfbsm.errors import ConfigError
    from hybridfbsm.report import check_target

    out = _report(tmp_path).write(tmp_path / "report", workers=1).parent
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, **k: Path(p).name != "figures" and real_access(p, mode, **k))
    with pytest.raises(ConfigError, match=r"report: the earlier report cannot be replaced: its folder 'figures' is "
                                          "not writable"):
        check_target(out)
