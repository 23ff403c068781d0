"""The CLI contract of issue 9: no lost files, one-line errors (exit 2), no silent surprises.

Each test runs the command as a user would (``cli.main([...])`` in-process, or a
subprocess where start-up matters) and checks the exit code, the one stderr
line and the files left behind against an independent truth (the reader, the
model's own FRF, the file sizes).
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hybridfbsm import cli, importers

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"
CONFIG = SAMPLE / "propeller_shaft.toml"


def run(capsys, *args):
    code = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(code, err, *needles):
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for n in needles:
        assert str(n) in lines[0], lines[0]
    return lines[0]


# ------------------------------------------------------------------ item 2: convert never overwrites silently
def test_convert_refuses_an_existing_output_unless_force(tmp_path, capsys):
    out = tmp_path / "out.csv"
    out.write_text("x\n")
    code, _, err = run(capsys, "convert", SAMPLE / "hull_measured.h5", out)
    one_line_error(code, err, "out.csv", "--force")
    assert out.read_text() == "x\n"
    code, _, err = run(capsys, "convert", SAMPLE / "hull_measured.h5", out, "--force")
    assert code == 0, err
    back, src = importers.read(out), importers.read(SAMPLE / "hull_measured.h5")
    np.testing.assert_allclose(back.data, src.data, rtol=1e-7)


# ------------------------------------------------------------------ item 6: a binary file given as a configuration
@pytest.mark.parametrize("command", [["modes"], ["frf", "--out", "{tmp}/f.h5"], ["dofs"]])
@pytest.mark.parametrize("name", ["hull_measured.uff", "hull_measured.h5"])
def test_an_frf_file_given_as_configuration_is_one_line(tmp_path, capsys, command, name):
    bad = SAMPLE / name
    if command[0] == "dofs":  # dofs takes FRF files too: a binary file with a .toml name must be refused
        bad = tmp_path / "looks_like.toml"
        bad.write_bytes((SAMPLE / name).read_bytes())
    args = [command[0], bad] + [a.format(tmp=tmp_path) for a in command[1:]]
    code, _, err = run(capsys, *args)
    one_line_error(code, err, bad.name, "not a shaft configuration")
    assert not (tmp_path / "f.h5").exists()


def test_non_utf8_text_given_as_configuration_is_one_line(tmp_path, capsys):
    bad = tmp_path / "latin.toml"
    bad.write_bytes(b"[shaft]\nname = \"h\xe9lice\"\n")
    code, _, err = run(capsys, "modes", bad)
    one_line_error(code, err, "latin.toml", "UTF-8")


# ------------------------------------------------------------------ item 7: the frf grid options
@pytest.mark.parametrize("fmin, fmax, df, needle", [
    ("nan", "100", "1", "--fmin nan"), ("1", "inf", "1", "--fmax inf"), ("1", "100", "-1", "--df -1"),
    ("1", "100", "0", "--df 0"), ("100", "100", "1", "below --fmax"), ("150", "100", "1", "below --fmax"),
    ("-5", "100", "1", "--fmin -5"), ("0", "1e6", "1e-6", "more than the limit"), ("1", "100", "nan", "--df nan")])
def test_frf_grid_options_are_checked(tmp_path, capsys, fmin, fmax, df, needle):
    out = tmp_path / "f.h5"
    code, _, err = run(capsys, "frf", CONFIG, "--out", out, "--fmin", fmin, "--fmax", fmax, "--df", df)
    one_line_error(code, err, needle)
    assert list(tmp_path.iterdir()) == []


def test_frf_output_problems_are_found_before_the_computation(tmp_path, capsys, monkeypatch):
    from hybridfbsm import shaftline

    def no_build(*a, **k):
        raise AssertionError("the model was built before the output was checked")

    monkeypatch.setattr(shaftline, "build", no_build)
    code, _, err = run(capsys, "frf", CONFIG, "--out", tmp_path / "f.txt")
    one_line_error(code, err, "f.txt", "suffix")
    code, _, err = run(capsys, "frf", CONFIG, "--out", tmp_path / "nofolder" / "f.h5")
    one_line_error(code, err, "nofolder", "does not exist")


# ------------------------------------------------------------------ item 14: convert tells about the 0 Hz line
def test_convert_to_receptance_says_the_zero_line_is_dropped(tmp_path, capsys):
    out = tmp_path / "rec.h5"
    code, _, err = run(capsys, "convert", SAMPLE / "hull_measured.h5", out, "--kind", "receptance")
    assert code == 0
    assert "0 Hz line is dropped" in err and "1000 of 1001 lines" in err
    assert importers.read(out).freq[0] > 0


def test_convert_without_a_zero_line_says_nothing(tmp_path, capsys):
    src = tmp_path / "nz.h5"
    importers.write(importers.read(SAMPLE / "hull_measured.h5", band=(1, 250)), src)
    code, _, err = run(capsys, "convert", src, tmp_path / "rec.h5", "--kind", "receptance")
    assert code == 0 and err == ""


# ------------------------------------------------------------------ item 15: convert keeps binary/precision
def test_convert_keeps_58b_single_precision(tmp_path, capsys):
    src = SAMPLE / "hull_measured.uff"
    info = importers.summary(src)
    assert info["binary"] and info["precision"] == ["single"]
    out = tmp_path / "copy.uff"
    code, stdout, err = run(capsys, "convert", src, out)
    assert code == 0, err
    new = importers.summary(out)
    assert new["binary"] and new["precision"] == ["single"]
    # same payload: 882 records x 1001 lines x 8 bytes (complex float32); headers differ by a few kB
    assert abs(out.stat().st_size - src.stat().st_size) < 0.02 * src.stat().st_size, out.stat().st_size
    a, b = importers.read(src), importers.read(out)
    assert a.outputs == b.outputs and a.inputs == b.inputs
    # the file stores g/N in float32; ours stores SI in float32: one float32 rounding apart
    np.testing.assert_allclose(b.data, a.data, rtol=2 ** -23, atol=0)


def test_convert_options_choose_ascii_double(tmp_path, capsys):
    src = SAMPLE / "hull_measured.uff"
    out = tmp_path / "ascii.uff"
    code, _, err = run(capsys, "convert", src, out, "--uff-format", "ascii", "--precision", "double")
    assert code == 0, err
    new = importers.summary(out)
    assert not new["binary"] and new["precision"] == ["double"]
    assert out.stat().st_size > 4 * src.stat().st_size  # the 36 MB the issue saw, now only on request
    np.testing.assert_allclose(importers.read(out).data, importers.read(src).data, rtol=1e-11)


def test_convert_single_uff_to_hdf5_stays_single(tmp_path, capsys):
    out = tmp_path / "h.h5"
    code, stdout, err = run(capsys, "convert", SAMPLE / "hull_measured.uff", out)
    assert code == 0 and "complex64" in stdout
    assert importers.summary(out)["dtype"] == "complex64"
    code, _, err = run(capsys, "convert", SAMPLE / "hull_measured.uff", tmp_path / "x.h5", "--uff-format", "binary")
    one_line_error(code, err, "x.h5", "--uff-format")


def test_convert_double_ascii_round_trips_exactly_through_58b(tmp_path, capsys):
    """Double-precision ASCII in, 58b double out: the stored E20.12 values come back unchanged."""
    src = tmp_path / "d.uff"
    importers.uff.write(importers.read(SAMPLE / "hull_measured.h5", band=(0, 20)), src, precision="double")
    assert not importers.summary(src)["binary"]
    out = tmp_path / "b.uff"
    code, _, err = run(capsys, "convert", src, out, "--uff-format", "binary")
    assert code == 0, err
    assert importers.summary(out)["precision"] == ["double"]
    a, b = importers.read(src, units="SI"), importers.read(out, units="SI")
    np.testing.assert_array_equal(b.data, a.data)


# ------------------------------------------------------------------ item 16: inspect shows the file's unit
def test_inspect_shows_the_files_own_unit_beside_si(capsys):
    code, out, _ = run(capsys, "inspect", SAMPLE / "hull_measured.uff")
    assert code == 0
    assert "accelerance (SI; the file says g/N)" in out.splitlines()[0]
    code, out, _ = run(capsys, "inspect", SAMPLE / "hull_measured.uff", "--json")
    assert json.loads(out)["file_unit_label"] == "g/N"
    code, out, _ = run(capsys, "inspect", SAMPLE / "assembly_test.csv")
    assert "(SI; the file says (m/s^2)/N)" in out.splitlines()[0]


# ------------------------------------------------------------------ item 17: chunked frf equals the model's
@pytest.mark.parametrize("suffix", [".h5", ".uff"])
def test_chunked_frf_equals_the_unchunked_model_frf(tmp_path, capsys, monkeypatch, suffix):
    from hybridfbsm import cli_tools, shaftline

    monkeypatch.setattr(cli_tools, "CHUNK_BYTES", 200_000)  # forces ~8 chunks on this grid
    out = tmp_path / f"f{suffix}"
    code, _, err = run(capsys, "frf", CONFIG, "--out", out, "--outputs", "propeller:+Y,stern_bearing:+Y",
                       "--inputs", "propeller:+Y", "--fmin", "1", "--fmax", "250", "--df", "0.5",
                       "--kind", "accelerance")
    assert code == 0, err
    assert "chunks (100%)" in err and "remaining" in err
    truth = shaftline.model_frf(CONFIG, ["propeller:+Y", "stern_bearing:+Y"], ["propeller:+Y"],
                                np.arange(1, 250.25, 0.5), kind="accelerance")
    got = importers.read(out)
    np.testing.assert_allclose(got.freq, truth.freq, rtol=1e-12)
    rtol = 1e-15 if suffix == ".h5" else 1e-11  # ASCII UFF keeps 13 digits
    np.testing.assert_allclose(got.data, truth.data, rtol=rtol * 10, atol=rtol * np.abs(truth.data).max())


def test_chunk_size_follows_the_budget():
    from hybridfbsm.cli_tools import chunk_lines

    assert chunk_lines(261, 1, 1, budget=261 * 32 * 100) == 100
    assert chunk_lines(10**9, 1, 1) == 1


# ------------------------------------------------------------------ item 20: help, version, plot, progress
def test_every_argument_has_help_and_every_command_an_example():
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert set(sub.choices) >= {"run", "inspect", "convert", "plot", "modes", "frf", "dofs"}
    for name, p in sub.choices.items():
        assert "examples:" in (p.epilog or "") and f"hybridfbsm {name} " in p.epilog, name
        for action in p._actions:
            assert action.help and action.help.strip(), f"{name} {action.dest} has no help"


def test_version_is_the_package_version(capsys):
    import hybridfbsm

    with pytest.raises(SystemExit) as stop:
        cli.main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.strip() == f"hybridfbsm {hybridfbsm.__version__}"


def test_the_parser_imports_no_numpy():
    """``hybridfbsm --help`` stays fast: the CLI module and the package import only the standard library."""
    code = ("import sys, hybridfbsm.cli as c; c.build_parser().format_help(); "
            "print(sorted(m for m in ('numpy', 'scipy', 'pandas', 'h5py', 'matplotlib') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stdout + r.stderr


def test_plot_writes_a_png_with_coherence(tmp_path, capsys):
    out = tmp_path / "fig.png"
    code, stdout, err = run(capsys, "plot", SAMPLE / "assembly_test.csv", "--outputs", "1:+X,15:+X", "--inputs",
                            "1:+X", "--out", out)
    assert code == 0, err
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from hybridfbsm.quicklook import _figure

    frf = importers.read(SAMPLE / "assembly_test.csv", outputs=["1:+X", "15:+X"], inputs=["1:+X"])
    fig = _figure(frf, "t")
    assert len(fig.axes) == 3  # magnitude, phase, coherence
    line = fig.axes[0].get_lines()[1]
    np.testing.assert_allclose(line.get_ydata(), np.abs(frf.data[:, 1, 0]))


def test_plot_refuses_too_many_curves_and_unknown_dofs(tmp_path, capsys):
    code, _, err = run(capsys, "plot", SAMPLE / "hull_measured.h5", "--out", tmp_path / "a.png")
    one_line_error(code, err, "hull_measured.h5", "--outputs")
    code, _, err = run(capsys, "plot", SAMPLE / "hull_measured.h5", "--outputs", "999:+X", "--out",
                       tmp_path / "a.png")
    one_line_error(code, err, "999:+X")
    assert list(tmp_path.iterdir()) == []


def test_progress_lines_give_total_elapsed_and_remaining():
    import io

    from hybridfbsm.progress import Progress, format_seconds

    t = [0.0]
    buf = io.StringIO()
    bar = Progress(4, "frf", unit="chunks", stream=buf, interval=0.0, clock=lambda: t[0])
    t[0] = 2.0
    bar.advance()
    t[0] = 8.0
    bar.advance(3)
    lines = buf.getvalue().splitlines()
    assert lines == ["frf: 1/4 chunks (25%), elapsed 2.0 s, remaining 6.0 s",
                     "frf: 4/4 chunks (100%), elapsed 8.0 s, remaining 0.0 s"]
    assert format_seconds(125) == "2 min 05 s" and format_seconds(3725) == "1 h 02 min"
    quiet = io.StringIO()
    Progress(2, "x", stream=quiet, enabled=False).advance(2)
    assert quiet.getvalue() == ""


# ------------------------------------------------------------------ dofs
def test_dofs_of_a_configuration_names_the_layout_points(capsys):
    from hybridfbsm import shaftline

    code, out, err = run(capsys, "dofs", CONFIG, "--json")
    assert code == 0, err
    info = json.loads(out)
    model = shaftline.build(CONFIG)
    by_node = {n["node"]: n for n in info["nodes"]}
    cfg = shaftline.load_config(CONFIG)
    for name, x in model.layout.items():
        node = model.named_nodes[name]
        assert name in by_node[node]["names"]
        assert by_node[node]["x"] == pytest.approx(x, abs=1e-9)  # the layout position, metres
    assert by_node[model.named_nodes["stern_bearing"]]["directions"][:3] == ["+X", "+Y", "+Z"]
    assert info["named"]["stern_bearing"] == model.named_nodes["stern_bearing"]
    assert cfg["_source"] == info["source"]
    code, text, _ = run(capsys, "dofs", CONFIG)
    assert code == 0 and "stern_bearing" in text


def test_dofs_of_an_frf_file_lists_outputs_inputs_and_coordinates(capsys):
    code, out, err = run(capsys, "dofs", SAMPLE / "hull_measured.uff", "--json")
    assert code == 0, err
    info = json.loads(out)
    frf = importers.read(SAMPLE / "hull_measured.uff")
    assert [r["label"] for r in info["outputs"]] == frf.outputs.full_labels
    assert [r["label"] for r in info["inputs"]] == frf.inputs.full_labels
    xyz = np.array([[r["x"], r["y"], r["z"]] for r in info["outputs"]], float)
    np.testing.assert_allclose(xyz, frf.outputs.coords)


def test_every_command_is_in_the_command_table_of_the_cli_doc():
    """docs/cli.md's table lists every subcommand the parser has (operate and campbell were missing)."""
    import argparse
    from pathlib import Path

    from hybridfbsm.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    table = (Path(__file__).resolve().parents[1] / "docs" / "cli.md").read_text()
    listed = {line.split("`")[1].split()[0] for line in table.splitlines() if line.startswith("| `")}
    assert set(sub.choices) <= listed, f"not in docs/cli.md: {sorted(set(sub.choices) - listed)}"
