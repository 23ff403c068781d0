"""Interference diagram over 50 speeds against one full job run: time per speed and peak memory.

Baseline: one full run of the standstill sample job (every stage of
sample_data/shaft_hull_job.toml, then its report), in this process. Then the
interference diagram of sample_data/shaft_hull_speed_job.toml with
``n_speeds`` speeds (default 50): its inputs and setup (hull FRFs, virtual
points, connectors) are read once and reused; per speed only the shaft FRFs
at the interface and hub DOFs (state-space solve with the gyroscopic matrix),
the interface solve and the modal identification of the coupled hub FRFs run.
Prints the seconds per speed (and their split), the ratio per speed / full
job (target <= 0.1), and the peak memory (resident set of this process and
the traced peak of the diagram). BLAS on one thread, as in the CLI.

    python benchmarks/bench_speed.py [--n-speeds N]
"""
from __future__ import annotations

import argparse
import resource
import shutil
import tempfile
import time
import tracemalloc
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET_RATIO = 0.1


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n-speeds", type=int, default=50)
    args = p.parse_args()
    from hybridfbsm.cli import single_thread_blas

    single_thread_blas()
    from hybridfbsm.pipeline.job import load_job
    from hybridfbsm.pipeline.result import JobResult
    from hybridfbsm.pipeline.runner import run
    from hybridfbsm.pipeline.stages import campbell
    from hybridfbsm.pipeline.stages.inputs import read_inputs
    from hybridfbsm.pipeline.stages.setup import setup
    from hybridfbsm.report import render
    from hybridfbsm.shaftline.speed import ShaftAtSpeed

    # baseline: one full job run (compute + report)
    t0 = time.perf_counter()
    res = run(ROOT / "sample_data" / "shaft_hull_job.toml")
    tmp = Path(tempfile.mkdtemp())
    render(res, tmp / "report")
    full = time.perf_counter() - t0
    shutil.rmtree(tmp, ignore_errors=True)
    rss_job = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

    job = load_job(ROOT / "sample_data" / "shaft_hull_speed_job.toml")
    job.spec["operation"]["n_speeds"] = args.n_speeds
    r = JobResult(job)
    t0 = time.perf_counter()
    r.inputs = read_inputs(job)
    r.setup = setup(r.inputs)
    once = time.perf_counter() - t0

    # split of one speed
    family = ShaftAtSpeed(r.inputs.shaft_cfg)
    t0 = time.perf_counter()
    H = campbell.hub_receptance(r, family, 150.0)
    t_frf = time.perf_counter() - t0
    t0 = time.perf_counter()
    campbell.identify_at_speed(H, (float(r.inputs.freq[0]), float(r.inputs.freq[-1])))
    t_id = time.perf_counter() - t0

    tracemalloc.start()
    t0 = time.perf_counter()
    out = campbell.run(r)
    total = time.perf_counter() - t0
    _, traced = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    per = total / args.n_speeds
    print(f"full standstill job (all stages + report)     {full:8.2f} s")
    print(f"speed job inputs + setup (once, reused)       {once:8.2f} s")
    print(f"interference diagram, {args.n_speeds} speeds               {total:8.2f} s")
    print(f"  per speed                                   {per:8.3f} s   per speed / full job = {per / full:.3f} "
          f"(target <= {TARGET_RATIO})")
    print(f"  split of one speed: shaft FRFs + coupling {t_frf:.3f} s, modal identification {t_id:.3f} s")
    print(f"  {len(out.modes)} coupled modes, {len(out.critical_speeds)} critical speeds")
    print(f"peak memory: resident {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB "
          f"(after the full job {rss_job:.0f} MB); traced peak of the diagram {traced / 2**20:.0f} MB")


if __name__ == "__main__":
    main()
