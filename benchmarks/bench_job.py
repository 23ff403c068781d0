"""Time split of the sample job: read, virtual points, couple, peaks, sweeps, report.

Runs the stages of sample_data/shaft_hull_job.toml once, then writes the
report twice: figures drawn in this process (the baseline) and in the
default worker pool. Prints seconds per stage, the ratio report/compute for
both, and the peak memory of this process.

    python benchmarks/bench_job.py [JOB] [--out DIR]
"""
from __future__ import annotations

import argparse
import resource
import shutil
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: bench line -> stage fields of hybridfbsm.stages.STAGES it sums
_SPLIT = {"read": ["inputs"], "virtual points": ["setup"], "couple": ["prediction"],
          "peaks": ["peaks", "correlation", "load_paths"], "modal identification": ["modes"],
          "sweeps": ["sweeps"], "uncertainty": ["uncertainty"],
          "reliability, export, identify": ["reliability", "export", "identify"]}


def main():
    """Run the bench and print the split."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("job", nargs="?", default=str(ROOT / "sample_data" / "shaft_hull_job.toml"))
    p.add_argument("--out", default=None, help="report folder (default: a temporary folder, removed)")
    args = p.parse_args()
    t0 = time.perf_counter()
    from hybridfbsm import jobs
    from hybridfbsm.report import render
    t_import = time.perf_counter() - t0

    res = jobs.run(args.job)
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
    print(f"import hybridfbsm.jobs  {t_import:7.3f} s")
    for k, v in split.items():
        print(f"{k:<22s} {v:7.3f} s")
    print(f"{'compute (sum)':<22s} {compute:7.3f} s")
    for k, v in times.items():
        print(f"{k:<30s} {v:7.3f} s   report/compute = {v / compute:5.2f}")
    print(f"pool / baseline report time = {times['report, worker pool'] / times['report, 1 process (baseline)']:.2f}")
    print(f"peak memory (this process) {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


if __name__ == "__main__":
    main()
