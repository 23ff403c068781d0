"""Time split of the sample job: read, virtual points, couple, peaks, sweeps, report; and the whole CLI run.

Runs the stages of sample_data/shaft_hull_job.toml once, then writes the
report twice: figures drawn in this process (the baseline) and in the
default worker pool. Prints seconds per stage, the ratio report/compute for
both, and the peak memory of this process. Then times the whole command
``hybridfbsm run JOB --out TMP`` in a subprocess (best and median of
``--repeat`` runs) against the 8 s target; that run overlaps the
uncertainty stage with the others and the figures with nothing else, so it
is less than import + compute + report above. BLAS runs on one thread, as
in the CLI (unless the environment sets it).

    python benchmarks/bench_job.py [JOB] [--out DIR] [--repeat N]
"""
from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this checkout's package (the stage split runs in this process), as the CLI runs below
#: wall-time target of the whole sample job (issue 8), s
TARGET_S = 8.0

#: bench line -> stage fields of hybridfbsm.pipeline.runner.STAGES it sums
_SPLIT = {"read": ["inputs"], "virtual points": ["setup"], "couple": ["prediction"],
          "peaks": ["peaks", "correlation", "load_paths"], "modal identification": ["modes"],
          "power flow, operating response": ["power", "operate"],
          "sweeps": ["sweeps"], "uncertainty": ["uncertainty"],
          "reliability, export, identify": ["reliability", "export", "identify"]}


def main():
    """Run the bench and print the split."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("job", nargs="?", default=str(ROOT / "sample_data" / "shaft_hull_job.toml"))
    p.add_argument("--out", default=None, help="report folder (default: a temporary folder, removed)")
    p.add_argument("--repeat", type=int, default=3, help="runs of the whole CLI command (default 3; 0: none)")
    args = p.parse_args()
    from hybridfbsm.cli import single_thread_blas

    single_thread_blas()  # as the CLI does, before numpy loads
    t0 = time.perf_counter()
    from hybridfbsm.pipeline.runner import run
    from hybridfbsm.report import render
    t_import = time.perf_counter() - t0

    res = run(args.job)
    tmp = Path(tempfile.mkdtemp())
    out = Path(args.out) if args.out else tmp / "report"
    times = {}
    for label, workers in (("report, 1 process (baseline)", 1), ("report, worker pool", None)):
        t0 = time.perf_counter()
        render(res, out, workers=workers)
        times[label] = time.perf_counter() - t0
    shutil.rmtree(tmp, ignore_errors=True)

    split = {k: sum(res.timings.get(f, 0.0) for f in fields) for k, fields in _SPLIT.items()}
    missed = set(res.timings) - {f for fields in _SPLIT.values() for f in fields}
    if missed:  # a new stage: count it, and say so
        split["other stages (" + ", ".join(sorted(missed)) + ")"] = sum(res.timings[f] for f in missed)
    compute = sum(split.values())
    print(f"import pipeline.runner {t_import:7.3f} s")
    for k, v in split.items():
        print(f"{k:<22s} {v:7.3f} s")
    print(f"{'compute (sum)':<22s} {compute:7.3f} s")
    for k, v in times.items():
        print(f"{k:<30s} {v:7.3f} s   report/compute = {v / compute:5.2f}")
    print(f"pool / baseline report time = {times['report, worker pool'] / times['report, 1 process (baseline)']:.2f}")
    print(f"peak memory (this process) {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
    if args.repeat > 0:
        walls = cli_wall_times(args.job, args.repeat)
        print(f"whole job, hybridfbsm run JOB --out TMP: best {min(walls):.2f} s, median "
              f"{statistics.median(walls):.2f} s of {len(walls)} ({', '.join(f'{w:.2f}' for w in walls)}); "
              f"target {TARGET_S:g} s: {'met' if min(walls) <= TARGET_S else 'NOT met'} (best / target = "
              f"{min(walls) / TARGET_S:.2f})")


def cli_wall_times(job: str, repeat: int) -> list[float]:
    """Wall seconds of ``python -m hybridfbsm run JOB --out TMP --quiet`` (this checkout first on the path)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT)] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
    walls = []
    for _ in range(repeat):
        tmp = Path(tempfile.mkdtemp())
        try:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "hybridfbsm", "run", job, "--out", str(tmp / "report"), "--quiet"],
                           check=True, env=env, stdout=subprocess.DEVNULL)
            walls.append(time.perf_counter() - t0)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    return walls


if __name__ == "__main__":
    main()
