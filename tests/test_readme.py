"""The README's quick start and worked example, and the docs' first examples, stay true."""
import os
import re
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _block(after: str, lang: str) -> str:
    section = README.split(after, 1)[1]
    return re.search(rf"```{lang}\n(.*?)```", section, re.S).group(1)


def test_quick_start_is_two_complete_commands():
    lines = _block("## Quick start", "bash").strip().splitlines()
    assert len(lines) == 2
    assert lines[0].startswith("pip install . && hybridfbsm run sample_data/")
    assert "pytest" in lines[1] and ".[test]" in lines[1]
    job = lines[0].split("hybridfbsm run ")[1].split()[0]
    assert (ROOT / job).is_file()


def test_worked_example_runs_and_shows_the_thrust_sweep(capsys):
    code = _block("## Worked example", "python")
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        scope = {}
        exec(compile(code, "README.md", "exec"), scope)
    finally:
        os.chdir(cwd)
    sweep, pick = scope["sweep"], scope["pick_peaks"]
    first = [pick(f, method="single").frequency_hz for f in sweep.frfs]
    # softest bearing: the shaft's axial mode is far below the hull's 105 Hz mode; stiffest: far above
    assert first[0].max() < 60.0 and first[2].max() > 180.0
    assert np.isfinite(scope["res"].cond).all()


@pytest.mark.parametrize("doc", ["formats", "modal_id"])
def test_the_first_example_of_a_doc_runs_on_the_sample_files(doc, tmp_path, monkeypatch):
    """The API sketch at the top of docs/formats.md and docs/modal_id.md runs as written, from a folder that
    has the sample files (it read a hammer.uff nobody has), and writes the files it says it writes."""
    block = re.search(r"```python\n(.*?)```", (ROOT / "docs" / f"{doc}.md").read_text(), re.S).group(1)
    (tmp_path / "sample_data").symlink_to(ROOT / "sample_data")
    monkeypatch.chdir(tmp_path)
    exec(compile(block, f"docs/{doc}.md", "exec"), {})
    written = {"formats": {"hull.h5", "modes.uff"}, "modal_id": {"diagram.png", "fit.uff"}}[doc]
    assert written <= {p.name for p in tmp_path.iterdir()}
