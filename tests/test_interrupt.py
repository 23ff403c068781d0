"""Ctrl-C during a job: one line on stderr, exit 130 within 5 s, nothing left behind (issue 19, item 14).

The command runs in its own session and gets SIGINT on its whole process
group, as a terminal's Ctrl-C does (the figure workers get it too). It is
interrupted in the figure stage at several delays after the stage's
progress line, and once while the uncertainty stage's first-order part
computes in a forked worker. The truths: the exit status, the stderr lines
after the progress lines, the folder's listing (no report, no temporary
folder) and the process group (no process left in it).

To keep the time modest (about 50 s), the sample job itself is interrupted
once, while the other tries run beside it; they use a copy of it without
its [test] and [[sweep]] tables (a prediction-only job: same hull, shaft,
virtual points, connections and [uncertainty]), which reaches the figure
stage in about a third of the time.
"""
from __future__ import annotations

import contextlib
import os
import re
import selectors
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"
JOB = SAMPLE / "shaft_hull_job.toml"
PROGRESS = re.compile(r"^\[\d+/\d+\]\s+[\d.]+ s  ")
#: the sample's stages warn of its non-passive measured hull on every run (docs/operating.md): not an interrupt's
WARNED = re.compile(r"^hybridfbsm: warning: non-passive power flow ")
FIGURES = "figures and tables"
UNCERTAINTY = "measurement uncertainty"

pytestmark = pytest.mark.skipif(not hasattr(os, "killpg"), reason="process groups are POSIX")


def _prediction_only_job(folder: Path) -> Path:
    """The sample job without [test] and [[sweep]] (inputs at the hub), its paths made absolute."""
    text = JOB.read_text()
    text = re.sub(r'^(file|config|coherence_file) = "([^"]+)"', lambda m: f'{m[1]} = "{SAMPLE / m[2]}"', text,
                  flags=re.M)
    text = text[:text.index("[[sweep]]")]
    test = text.index("[test]")
    text = text[:test] + '[prediction]\ninputs = ["propeller:+X", "propeller:+Y"]\n\n' + text[text.index("[peaks]"):]
    path = folder / "job.toml"
    path.write_text(text)
    return path


def _interrupt(job: Path, folder: Path, marker: str, delay: float):
    """Run ``hybridfbsm run job --out folder/report``, SIGINT its process group ``delay`` s after the progress
    line holding ``marker``. Returns the exit status (None if still running 5 s later), the seconds from SIGINT
    to exit, the stderr lines other than progress lines, whether the marker was reached, the process group."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-m", "hybridfbsm", "run", str(job), "--out", str(folder / "report")],
                            cwd=folder, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    lines, buf, reached = [], b"", False
    sel = selectors.DefaultSelector()
    sel.register(proc.stderr, selectors.EVENT_READ)

    def read(until: float):
        nonlocal buf
        while time.monotonic() < until:
            if not sel.select(timeout=max(0.0, min(0.05, until - time.monotonic()))):
                if proc.poll() is not None:
                    return
                continue
            chunk = os.read(proc.stderr.fileno(), 65536)
            if not chunk:
                return
            buf += chunk
            *done, buf = buf.split(b"\n")
            new = [x.decode(errors="replace") for x in done]
            lines.extend(new)
            if not reached and any(marker in x for x in new):
                return

    read(time.monotonic() + 120)
    reached = any(marker in x for x in lines)
    read(time.monotonic() + delay)  # go on reading, so that the pipe never blocks the job
    os.killpg(proc.pid, signal.SIGINT)
    t0 = time.monotonic()
    try:
        proc.wait(timeout=5.0)
        elapsed = time.monotonic() - t0
        read(time.monotonic() + 1.0)
        code = proc.returncode
    except subprocess.TimeoutExpired:
        code, elapsed = None, time.monotonic() - t0
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    if buf:
        lines.append(buf.decode(errors="replace"))
    proc.stderr.close()
    sel.close()
    return code, elapsed, [x for x in lines if not (PROGRESS.match(x) or WARNED.match(x))], reached, proc.pid


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _check(folder: Path, code, elapsed, other, reached, pgid, what):
    assert reached, f"{what}: the job ended before the stage: {other}"
    assert code == 130, f"{what}: exit {code} after {elapsed:.1f} s; stderr: {other}"
    assert other == ["hybridfbsm: interrupted"], f"{what}: stderr after the progress lines: {other}"
    deadline = time.monotonic() + 2.0  # a killed worker is reaped by init, which may take a moment
    while _group_alive(pgid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _group_alive(pgid), f"{what}: processes of the command are still alive"
    left = sorted(p.name for p in folder.iterdir() if p.name != "job.toml")
    assert left == [], f"{what}: left behind: {left}"


def _try(tmp_path: Path, k: int, which: str, marker: str, delay: float):
    folder = tmp_path / f"try{k}"
    folder.mkdir()
    job = JOB if which == "sample" else _prediction_only_job(folder)
    code, elapsed, other, reached, pgid = _interrupt(job, folder, marker, delay)
    _check(folder, code, elapsed, other, reached, pgid, f"{which} job, {delay} s after '{marker}'")


def test_ctrl_c_in_the_figure_stage_exits_130_with_one_line_and_leaves_nothing(tmp_path, sigint_default):
    from concurrent.futures import ThreadPoolExecutor

    # the prediction-only job's figure stage lasts about 1.5 s: every delay falls inside it
    tries = [("prediction", FIGURES, d) for d in (0.0, 0.3, 0.6)] + [("prediction", UNCERTAINTY, 1.0)]
    with ThreadPoolExecutor(1) as beside:  # the sample job computes while the shorter tries run
        sample = beside.submit(_try, tmp_path, 0, "sample", FIGURES, 0.5)
        for k, t in enumerate(tries, start=1):
            _try(tmp_path, k, *t)
        sample.result()


def _ended(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/status").read_text().split("State:")[1].split()[0]
    except (FileNotFoundError, IndexError):
        return True
    return state in ("Z", "X")  # a zombie has ended; its new parent reaps it


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the parent-death signal is Linux's")
def test_workers_that_ignore_ctrl_c_end_with_a_parent_killed_outright():
    code = ("import sys, time; from hybridfbsm.pools import new_pool; p = new_pool(2); "
            "print(*p._processes, flush=True); time.sleep(60)")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        workers = [int(x) for x in proc.stdout.readline().split()]
        assert len(workers) == 2
        proc.kill()
        proc.wait()
        deadline = time.monotonic() + 5.0
        while not all(_ended(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert all(_ended(w) for w in workers), "a worker outlived its killed parent"
    finally:
        proc.stdout.close()
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
