"""The repository stands on its own: no tracked file points outside it, and its data is complete.

A user's clone has nothing beside it, so no code, test, doc or CI file may
refer to the developers' ``shared`` folder; the data the tests need lives in
``tests/data`` with source and licence notes; the version lives in one place.
"""
from __future__ import annotations

import csv
import re
import shutil
import subprocess
import tomllib
from importlib import metadata
from pathlib import Path

import pytest

import hybridfbsm

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
# built from pieces so that this file does not match itself
_SHARED = re.compile("|".join([r"\.\./" + "shared", "/work/" + "shared"]))


def tracked_files(root: Path = ROOT) -> list[Path]:
    """Files tracked by git in ``root`` (the test fails when git cannot tell)."""
    if shutil.which("git") is None:
        pytest.fail("git is needed to list the tracked files")
    r = subprocess.run(["git", "ls-files", "-z"], cwd=root, capture_output=True)
    if r.returncode != 0:
        pytest.fail(f"git ls-files failed in {root}: {r.stderr.decode(errors='replace').strip()}")
    return [root / p for p in r.stdout.decode().split("\0") if p]


def references_outside(files: list[Path]) -> list[str]:
    """``path:line`` of every line that points at the developers' shared folder."""
    hits = []
    for path in files:
        if not path.is_file():
            continue
        text = path.read_bytes().decode("utf-8", errors="replace")
        for n, line in enumerate(text.splitlines(), 1):
            if _SHARED.search(line):
                hits.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()[:100]}")
    return hits


def test_no_tracked_file_points_outside_the_repository():
    files = tracked_files()
    assert any(p.name == "README.md" for p in files) and len(files) > 20
    hits = references_outside(files)
    assert not hits, "files refer to the shared folder beside the repository:\n" + "\n".join(hits)


#: a quoted absolute POSIX path of two or more parts, as a generated file would hold one ("/home/u/x.toml")
_ABSOLUTE = re.compile(r'"/(?:[\w.-]+/)+[\w.-]+"')


def absolute_paths(files: list[Path]) -> list[str]:
    """``path:line`` of every quoted absolute path in the JSON, TOML and CSV data files among ``files``."""
    hits = []
    for path in files:
        if path.suffix not in (".json", ".toml", ".csv") or not path.is_file():
            continue
        for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if _ABSOLUTE.search(line):
                hits.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()[:100]}")
    return hits


def test_no_data_file_holds_an_absolute_path():
    """A stored summary or job written on a developer's machine must not carry that machine's paths."""
    hits = absolute_paths(tracked_files())
    assert not hits, "data files hold absolute paths of the machine they were made on:\n" + "\n".join(hits)
    assert _ABSOLUTE.search('  "job": "/home/lab/jobs/shaft_hull_job.toml",')  # the check can fail
    assert not _ABSOLUTE.search('  "job": "sample_data/shaft_hull_job.toml",')


def test_the_check_finds_a_planted_reference(tmp_path):
    """The scan must be able to fail: a file of a throwaway repository that refers to the folder is found."""
    repo = tmp_path / "r"
    repo.mkdir()
    subprocess.run(["git", "init", "-q"], cwd=repo, check=True)
    (repo / "ok.md").write_text("nothing here\n")
    (repo / "bad.py").write_text("DATA = '../" + "shared/data/real'\n")
    (repo / "bad2.md").write_text("see /work/" + "shared/design\n")
    subprocess.run(["git", "add", "-A"], cwd=repo, check=True)
    files = tracked_files(repo)
    found = [h for p in files for h in _hits(p)]
    assert sorted(found) == ["bad.py", "bad2.md"]


def _hits(path: Path) -> list[str]:
    return [path.name for line in path.read_text().splitlines() if _SHARED.search(line)]


def test_every_data_folder_has_a_readme_with_source_and_licence():
    folders = [p for p in (DATA / "real").iterdir() if p.is_dir()] + [DATA / "reference"]
    assert len(folders) == 4
    for folder in folders:
        readme = folder / "README.md"
        assert readme.is_file(), f"{folder} has no README.md"
        text = readme.read_text()
        if folder.parent.name == "real":
            assert "**Source**" in text and "MIT" in text and re.search(r"\b[0-9a-f]{40}\b", text), readme
        else:
            assert "doi:10.1016/j.jsv.2018.11.053" in text


def test_every_file_listed_in_a_readme_exists():
    for readme in (DATA / "real").rglob("README.md"):
        for name in re.findall(r"^\| `([^`]+\.uff)`", readme.read_text(), flags=re.M):
            assert (readme.parent / name).is_file(), f"{readme}: lists {name}, which is not there"


def _table(name: str) -> list[dict]:
    with open(DATA / "reference" / name, newline="") as fh:
        return list(csv.DictReader(fh))


def test_sample_shaft_config_quotes_table4_as_published():
    """The shaft configuration's ``[[reference.table4]]`` equals the study's Table 4 (file copy)."""
    published = {r["mode"]: (float(r["harmonic_model_hz"]), float(r["abaqus_hz"]))
                 for r in _table("table4_shaft_modes.csv")}
    cfg = tomllib.loads((ROOT / "sample_data" / "propeller_shaft.toml").read_text())
    quoted = {r["mode"]: (r["harmonic_hz"], r["abaqus_hz"]) for r in cfg["reference"]["table4"]}
    assert quoted == published


def test_version_in_one_place():
    text = (ROOT / "pyproject.toml").read_text()
    project = tomllib.loads(text)["project"]
    assert "version" not in project and "version" in project["dynamic"]
    assert re.fullmatch(r"\d+\.\d+\.\d+", hybridfbsm.__version__)
    assert metadata.version("hybridfbsm") == hybridfbsm.__version__


def test_licence_file_matches_the_metadata():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license"] == "MIT" and project["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "Copyright (c) 2026 the hybridfbsm developers" in text
