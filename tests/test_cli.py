"""The command line: inspect, convert, frf and the one-line errors (run as a user would)."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from hybridfbsm import importers

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"
REAL = ROOT / "tests" / "data" / "real"


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "hybridfbsm", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd or ROOT)


def test_inspect_json_has_the_documented_keys():
    r = cli("inspect", SAMPLE / "hull_measured.uff", "--json")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    for key in ("n_freq", "f_min_hz", "f_max_hz", "kind", "outputs", "inputs"):
        assert key in info
    frf = importers.read(SAMPLE / "hull_measured.uff")
    assert info["n_freq"] == len(frf.freq) and info["outputs"] == frf.outputs.labels
    assert info["f_max_hz"] == frf.freq[-1] and info["kind"] == "accelerance"


def test_convert_round_trip_through_hdf5_and_csv(tmp_path):
    src = REAL / "pyuff-beam-frf" / "measurement_lf.uff"
    assert src.is_file(), f"missing real data folder {REAL}"
    h5, csv = tmp_path / "m.h5", tmp_path / "m.csv"
    assert cli("convert", src, h5).returncode == 0
    assert cli("convert", h5, csv).returncode == 0
    a, b = importers.read(src, units="(m/s^2)/N"), importers.read(csv)
    np.testing.assert_allclose(b.data, a.data, rtol=1e-12, atol=1e-12 * np.abs(a.data).max())


def test_convert_to_another_kind_drops_the_zero_line(tmp_path):
    """The sample HDF5 is complex64: kept single by default (one float32 rounding), exact with --precision double."""
    acc = importers.read(SAMPLE / "hull_measured.h5")
    for extra, rtol in (([], 2 ** -23), (["--precision", "double"], 1e-12)):
        out = tmp_path / f"rec{len(extra)}.h5"
        r = cli("convert", SAMPLE / "hull_measured.h5", out, "--kind", "receptance", *extra)
        assert r.returncode == 0, r.stderr
        rec = importers.read(out)
        assert rec.kind == "receptance" and rec.freq[0] > 0
        w2 = (2 * np.pi * rec.freq) ** 2
        np.testing.assert_allclose(-w2[:, None, None] * rec.data, acc.data[1:], rtol=rtol)


def test_failing_command_prints_one_line_naming_the_file():
    bad = REAL / "pyuff-quirks" / "dataset_milestone_in_header.uff"
    r = cli("inspect", bad)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and bad.name in lines[0] and "truncated" in lines[0]
    assert "Traceback" not in r.stderr
    r = cli("convert", ROOT / "no_such_file.uff", ROOT / "x.h5")
    assert r.returncode == 2 and "no_such_file.uff" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (ROOT / "x.h5").exists()


def test_frf_command_writes_the_model_frfs(tmp_path):
    out = tmp_path / "shaft.uff"
    r = cli("frf", SAMPLE / "propeller_shaft.toml", "--out", out, "--outputs", "1:+X,15:+X",
            "--inputs", "1:+X", "--fmin", "1", "--fmax", "200", "--df", "0.5")
    assert r.returncode == 0, r.stderr
    frf = importers.read(out)
    assert frf.outputs.labels == ["1:+X", "15:+X"] and frf.inputs.labels == ["1:+X"]
    assert frf.kind == "receptance" and len(frf.freq) == 399


def test_run_with_a_missing_job_file_fails_cleanly(tmp_path):
    r = cli("run", tmp_path / "nojob.toml", "--out", tmp_path / "rep")
    assert r.returncode == 2 and "nojob.toml" in r.stderr and not (tmp_path / "rep").exists()


def test_convert_refuses_to_overwrite_its_input(tmp_path):
    src = tmp_path / "a.h5"
    src.write_bytes((SAMPLE / "hull_measured.h5").read_bytes())
    before = src.read_bytes()
    r = cli("convert", src, tmp_path / "." / "a.h5", "--kind", "receptance")
    assert r.returncode == 2 and "overwrite the input" in r.stderr and src.read_bytes() == before


def test_inspect_text_on_a_file_without_frfs():
    r = cli("inspect", REAL / "pyuff-quirks" / "Sample_UFF58_ascii.uff")
    assert r.returncode == 0 and "no FRF" in r.stdout and "time response" in r.stdout


def test_a_closed_pipe_is_no_error(monkeypatch, capsys):
    """``hybridfbsm inspect ... | head``: a BrokenPipeError (an OSError) exits 0 without a message."""
    from hybridfbsm import cli as cli_module

    def closed_pipe(args):
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(cli_module, "_cmd_inspect", closed_pipe)
    monkeypatch.setattr(sys, "stdout", sys.stdout)  # main() swaps stdout for devnull; restored afterwards
    assert cli_module.main(["inspect", str(SAMPLE / "assembly_test.uff")]) == 0
    assert capsys.readouterr().err == ""
