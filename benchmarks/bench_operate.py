"""Operating response of the sample job: 200 speeds x 3 orders, against coupling the full grid at each speed.

Baseline (same process): at each speed, couple the job's whole band (993
lines) plus that speed's order lines, then take the order lines (the
shaft's FRFs on the whole band from its state-space modes at that speed).
Timed:

* ``stage``: the stage's path: the spinning shaft's FRFs at each speed's
  three lines (a direct solve per uncoupled DOF block), every speed's lines
  coupled in one call (the connectors are the same at every speed);
* ``per speed``: the same shaft FRFs, one coupling per speed;
* the Dask engine (a local in-process cluster), which must equal the local run.

Each timing is the best of ``--repeat`` interleaved rounds, as CPU time of
this process (the machine is shared; wall time printed too).
Prints seconds, ratios, the largest difference against the baseline
(relative to the largest value) and the peak memory of this process.

    python benchmarks/bench_operate.py [--speeds 200] [--baseline-speeds 20] [--repeat 3]
"""
from __future__ import annotations

import argparse
import os
import resource
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from hybridfbsm.pipeline.job import load_job  # noqa: E402
from hybridfbsm.pipeline.result import JobResult  # noqa: E402
from hybridfbsm.pipeline.stages import operate  # noqa: E402
from hybridfbsm.pipeline.stages.inputs import read_inputs  # noqa: E402
from hybridfbsm.pipeline.stages.setup import setup  # noqa: E402


class _PerSpeed:
    """The job's shaft, coupled speed by speed (no grouping)."""

    def __init__(self, shaft):
        self.shaft = shaft

    def __call__(self, rpm, freq):
        return self.shaft(rpm, freq)


def _baseline(om, speeds, grid):
    """Full-grid coupling at each speed; the order lines picked out."""
    n_s, n_o = len(speeds), len(om.orders)
    out = {"response": np.full((n_s, n_o, len(om.outputs)), np.nan + 0j), "power": None}
    for k, rpm in enumerate(speeds):
        f = om.lines(rpm)
        ok = np.flatnonzero(np.isfinite(f))
        full = np.unique(np.round(np.concatenate([grid, f[ok]]), 12))
        cf = om.couple(rpm, full)
        lc = cf.select(np.searchsorted(full, np.round(f[ok], 12))).loaded(om.loads(rpm)[ok])
        out["response"][k, ok] = lc.response[:, :, 0]
        if out["power"] is None:
            out["power"] = np.full((n_s, n_o, len(cf.rows)), np.nan)
        out["power"][k, ok] = lc.power_into_a()[:, :, 0]
    return out


def _diff(a, b):
    ok = np.isfinite(b)
    return float(np.max(np.abs(a[ok] - b[ok])) / np.max(np.abs(b[ok])))


def main():
    """Run the bench and print the comparison."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", type=int, default=200)
    ap.add_argument("--baseline-speeds", type=int, default=20, help="speeds timed for the baseline (scaled up)")
    ap.add_argument("--repeat", type=int, default=3, help="interleaved rounds (the best of each timing is kept)")
    args = ap.parse_args()
    job = load_job(ROOT / "sample_data" / "shaft_hull_job.toml")
    res = JobResult(job)
    res.inputs = read_inputs(job)
    res.setup = setup(res.inputs)
    lo, hi = job.operating.operation.speeds_rpm[0], job.operating.operation.speeds_rpm[-1]
    speeds = np.linspace(lo, hi, args.speeds)
    settings = operate.OperatingSettings(operate.parse_operation({"speed_rpm": [lo, hi], "n_speeds": args.speeds},
                                                                 job.path), job.operating.excitations,
                                         job.operating.response)
    t0 = time.perf_counter()
    om = operate.build_model(res.inputs, res.setup, settings)
    om.shaft(lo, np.array([om.band[0]]))   # the shaft at any speed (ShaftAtSpeed: builds, standstill modes), once
    t_build = time.perf_counter() - t0
    grid = res.inputs.freq
    # the baseline's hull holds the whole band and the order lines (interpolated there only, as in the stage)
    hull = operate.hull_on_lines(res.setup.assembly.subs["hull"], res.setup, om.outputs,
                                 np.concatenate([grid] + [om.lines(s) for s in speeds]))
    base_om = operate.OperatingModel(hull, om.shaft, om.shaft_labels, om.inputs, om.outputs, om.excitations,
                                     om.band, om.exc_index)
    print(f"orders {[float(o) for o in om.orders]}, {len(speeds)} speeds {lo:g}-{hi:g} rpm, {len(om.outputs)} outputs; "
          f"model built (hull interpolated onto the lines, the shaft's speed family) in {t_build:.3f} s")

    per = operate.OperatingModel(om.hull, _PerSpeed(om.shaft), om.shaft_labels, om.inputs, om.outputs,
                                 om.excitations, om.band, om.exc_index)
    nb = min(args.baseline_speeds, len(speeds))
    pick = np.linspace(0, len(speeds) - 1, nb).round().astype(int)
    runs = {"stage": lambda: operate.evaluate_speeds(om, speeds, chunk=len(speeds)),
            "per speed": lambda: operate.evaluate_speeds(per, speeds, chunk=len(speeds)),
            "baseline": lambda: _baseline(base_om, speeds[pick], grid)}
    # interleaved rounds, the best of each kept: the machine is shared, and each round sees the same load
    out, cpu, wall = {}, dict.fromkeys(runs, np.inf), dict.fromkeys(runs, np.inf)
    for _ in range(args.repeat):
        for name, fn in runs.items():
            c0, t0 = time.process_time(), time.perf_counter()
            out[name] = fn()
            cpu[name] = min(cpu[name], time.process_time() - c0)
            wall[name] = min(wall[name], time.perf_counter() - t0)
    stage, each, base = out["stage"], out["per speed"], out["baseline"]
    scale = len(speeds) / nb
    print(f"baseline (full grid of {len(grid)} lines + the order lines, per speed): {cpu['baseline'] * scale:.2f} s "
          f"CPU ({wall['baseline'] * scale:.2f} s wall) for {len(speeds)} speeds (timed on {nb}, scaled)")
    print(f"stage (shaft FRFs per speed on its {len(om.orders)} lines, {np.isfinite(stage['freq']).sum()} lines "
          f"coupled in one call): {cpu['stage']:.3f} s CPU ({wall['stage']:.3f} s wall)   "
          f"ratio {cpu['baseline'] * scale / cpu['stage']:.0f}x")
    print(f"per speed (one coupling per speed): {cpu['per speed']:.3f} s CPU ({wall['per speed']:.3f} s wall)   "
          f"ratio {cpu['baseline'] * scale / cpu['per speed']:.1f}x")
    print(f"(best of {args.repeat} interleaved rounds each; CPU time of this process, the machine being shared)")
    for name, got in (("stage", stage), ("per speed", each)):
        print(f"max |difference| / max against the baseline, {name}: response "
              f"{_diff(got['response'][pick], base['response']):.1e}, bearing power "
              f"{_diff(got['power'][pick], base['power']):.1e}")
    try:
        from dask.distributed import Client
    except ImportError:
        print("dask.distributed not installed: Dask run skipped")
    else:
        with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as client:
            t0 = time.perf_counter()
            remote = operate.evaluate_speeds(om, speeds, chunk=50, scheduler=client)
            t_dask = time.perf_counter() - t0
        same = all(np.array_equal(remote[k], stage[k], equal_nan=True) for k in ("response", "force", "power",
                                                                                   "injected"))
        print(f"Dask (local in-process cluster, chunks of 50 speeds): {t_dask:.3f} s; identical to local: {same}")
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak memory of this process: {peak:.0f} MB")


if __name__ == "__main__":
    main()
