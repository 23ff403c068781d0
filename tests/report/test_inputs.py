"""What went in, in the report (issue 19, item 17): every file read, the job file itself, the shaft speed.

A copy of the sample job (prediction-only, to be quick) whose stern bearing
takes its coefficients from a journal-bearing table against speed, run at
``[shaft] speed_rpm = 600`` with the sample's coherence file. The truths:
``hashlib`` on the files themselves, and the written report read back
(``summary.json``, ``tables/inputs.csv``).
"""
from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

import pandas as pd
import pytest

from hybridfbsm.pipeline.runner import run_job

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "sample_data"
JOURNAL = "speed_rpm,k_yy,k_zz\n300,1.0e7,1.0e7\n1200,1.2e7,1.2e7\n"  # near the sample's 1.1e7 N/m


def _sha(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    folder = tmp_path_factory.mktemp("provenance")
    (folder / "journal.csv").write_text(JOURNAL)
    shaft = (SAMPLE / "propeller_shaft.toml").read_text()
    shaft = shaft.replace('name = "stern_bearing"\n', 'name = "stern_bearing"\ntable = "journal.csv"\n', 1)
    (folder / "shaft.toml").write_text(shaft)
    text = (SAMPLE / "shaft_hull_job.toml").read_text()
    text = re.sub(r'^(file|coherence_file) = "([^"]+)"', lambda m: f'{m[1]} = "{SAMPLE / m[2]}"', text, flags=re.M)
    text = re.sub(r'^config = "[^"]+"', 'config = "shaft.toml"\nspeed_rpm = 600.0', text, flags=re.M)
    text = text[:text.index("[[sweep]]")]
    prediction = '[prediction]\ninputs = ["propeller:+X", "propeller:+Y"]\n\n'
    text = text[:text.index("[test]")] + prediction + text[text.index("[peaks]"):]
    job = folder / "job.toml"
    job.write_text(text)
    html = run_job(job, out_dir=folder / "report", progress=False)
    return folder, job, html.parent


def test_summary_json_names_every_input_with_its_hash_the_job_hash_and_the_speed(written):
    folder, job, out = written
    summary = json.loads((out / "summary.json").read_text())
    assert summary["job_sha256"] == _sha(job)
    assert summary["shaft_speed_rpm"] == 600.0
    assert summary["hashes"] == {"hull": _sha(SAMPLE / "hull_measured.uff"), "shaft": _sha(folder / "shaft.toml"),
                                 "bearing_table:stern_bearing": _sha(folder / "journal.csv"),
                                 "coherence": _sha(SAMPLE / "hull_measured.h5")}


def test_the_report_inputs_table_lists_the_job_the_tables_the_coherence_file_and_the_speed(written):
    folder, job, out = written
    table = pd.read_csv(out / "tables" / "inputs.csv", keep_default_na=False)
    rows = {r["role"]: r for r in table.to_dict(orient="records")}
    assert list(rows) == ["job", "hull", "shaft", "bearing_table:stern_bearing", "coherence", "shaft speed"]
    for role, path in [("job", job), ("bearing_table:stern_bearing", folder / "journal.csv"),
                       ("coherence", SAMPLE / "hull_measured.h5")]:
        assert Path(rows[role]["file"]) == path.resolve()
        assert rows[role]["sha256"] == _sha(path)[:16] + "..."
    assert rows["shaft speed"]["file"] == "600 rpm ([shaft] speed_rpm)"
    assert "journal.csv" in (out / "report.html").read_text()


def test_background_digests_equal_hashlib_and_pickle_as_a_dict(tmp_path):
    import pickle

    from hybridfbsm.pipeline.stages.inputs import Digests

    a, b = tmp_path / "a.bin", tmp_path / "b.bin"
    a.write_bytes(bytes(range(256)) * 40_000)
    b.write_bytes(b"coherence")
    files = {"hull": a, "coherence": a, "test": b}
    d = Digests(files)
    truth = {k: hashlib.sha256(p.read_bytes()).hexdigest() for k, p in files.items()}
    assert dict(d) == truth and list(d) == list(files)
    copy = pickle.loads(pickle.dumps(d))
    assert type(copy) is dict and copy == truth
    gone = Digests({"hull": tmp_path / "missing.h5"})
    with pytest.raises(FileNotFoundError, match="missing.h5"):
        gone["hull"]
