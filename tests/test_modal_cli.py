"""``hybridfbsm modal``: modes of any FRF file, JSON keys, diagram and shapes files, one-line errors.

Independent truths: the sample assembly truth's modes (assembly_truth.json,
never seen by the estimator), and a round trip of the written shapes through
``importers.read_modal``.
"""
import json
from pathlib import Path

import numpy as np
import pytest

from hybridfbsm import importers
from hybridfbsm.cli import main

ROOT = Path(__file__).resolve().parents[1]
TEST_FILE = ROOT / "sample_data" / "assembly_test.uff"
BAND = ("90", "130")  # three modes of the sample: 100.1, 113.3, 121.7 Hz (a short band keeps the test quick)
KEYS = {"mode", "frequency_hz", "damping", "mpc", "mpd_deg", "cluster_size", "participation"}


@pytest.fixture(scope="module")
def modal_run(tmp_path_factory):
    """One run of the command with --json, --plot and --shapes (CSV) on the sample test."""
    import contextlib
    import io

    out = tmp_path_factory.mktemp("modal")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["modal", str(TEST_FILE), "--band", *BAND, "--json", "--plot", str(out / "diagram.png"),
                   "--shapes", str(out / "fit.csv")])
    return rc, buf.getvalue(), out


def test_json_lists_the_modes_with_the_documented_keys(modal_run):
    rc, stdout, _ = modal_run
    assert rc == 0
    rows = json.loads(stdout)
    assert rows and all(set(r) >= KEYS for r in rows)
    truth = json.loads((ROOT / "sample_data" / "assembly_truth.json").read_text())
    true_hz = np.array([f for f in truth["test_visible_modes_hz"] if 90 <= f <= 130])
    found = np.array([r["frequency_hz"] for r in rows])
    assert len(found) == len(true_hz)
    np.testing.assert_allclose(found, true_hz, rtol=1e-3)  # within 0.1 % of the truth
    assert all(0.005 < r["damping"] < 0.03 and 0.9 < r["mpc"] <= 1 for r in rows)


def test_diagram_and_shapes_are_written_and_read_back(modal_run):
    _, stdout, out = modal_run
    rows = json.loads(stdout)
    assert (out / "diagram.png").stat().st_size > 10_000
    assert not list(out.glob(".*tmp*"))  # nothing half-written left behind
    model = importers.read_modal(out / "fit.csv")
    np.testing.assert_allclose(model.freq_hz, [r["frequency_hz"] for r in rows], rtol=1e-12)
    np.testing.assert_allclose(model.damping, [r["damping"] for r in rows], rtol=1e-12)


def test_uff_shapes_round_trip(tmp_path, capsys):
    assert main(["modal", str(TEST_FILE), "--band", "95", "105", "--shapes", str(tmp_path / "fit.uff")]) == 0
    text = capsys.readouterr().out
    assert "1 modes in 95-105 Hz" in text and "wrote shapes" in text
    model = importers.read_modal(tmp_path / "fit.uff")
    assert model.n_modes == 1 and model.freq_hz[0] == pytest.approx(100.1074, rel=1e-3)


@pytest.mark.parametrize("args, words", [
    (["--band", "130", "90"], "--band 130 90: expected 0 <= LO < HI"),
    (["--band", "nan", "90"], "--band nan 90: expected a finite number"),
    (["--band", "300", "400"], "outside the file's lines 0-250 Hz"),
    (["--max-order", "1"], "--max-order 1: expected 2-100"),
    (["--shapes", "fit.txt"], "--shapes writes .uff/.unv"),
])
def test_bad_options_give_one_line_and_exit_2(args, words, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["modal", str(TEST_FILE), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("hybridfbsm modal: ") and words in err


def test_bad_files_give_one_line_and_exit_2(tmp_path, capsys):
    missing = tmp_path / "nope.uff"
    assert main(["modal", str(missing)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and str(missing) in err
    bad = tmp_path / "bad.csv"
    bad.write_text("not,an,frf\n1,2,3\n")
    assert main(["modal", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "bad.csv" in err


def test_existing_outputs_and_the_input_are_never_overwritten(tmp_path, capsys):
    keep = tmp_path / "diagram.png"
    keep.write_text("mine")
    assert main(["modal", str(TEST_FILE), "--band", *BAND, "--plot", str(keep)]) == 2
    assert keep.read_text() == "mine" and "--force" in capsys.readouterr().err
    assert main(["modal", str(TEST_FILE), "--shapes", str(TEST_FILE), "--force"]) == 2
    assert "names the input file" in capsys.readouterr().err
