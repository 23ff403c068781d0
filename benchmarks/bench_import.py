"""Importer benchmarks, each a ratio against a baseline measured in the same run.

1. UFF read: a file of 1,000 FRFs of 4,000 lines (complex double, ASCII 58
   and binary 58b) read into one FRF by ``importers.read``, against pyuff's
   own ``UFF(path).read_sets()`` of the same file. Target: ratio <= 1.3.
2. ``importers.summary`` (what ``hybridfbsm inspect`` calls) on a UFF file of
   1 GB: headers only. Target: a few seconds. pyuff's full read is
   extrapolated from case 1 (s/GB).
3. HDF5 band read: 1,000 lines from a 2 GB file, in a fresh process; peak
   memory against the band's size. Target: < 2x.

Files are generated into ``benchmarks/_data/`` (gitignored) and kept for the
next run; ``--clean`` removes them afterwards. ``--quick`` uses ~10x smaller
sizes.

Run: ``PYTHONPATH=. python benchmarks/bench_import.py [--quick] [--clean]``
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hybridfbsm import FRF, importers  # noqa: E402
from hybridfbsm.importers import hdf5, uff  # noqa: E402

DATA = ROOT / "benchmarks" / "_data"


def _timed(fn, repeat: int = 1) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def _warm(path: Path) -> None:
    """Read a file once so both readers find it in the page cache."""
    with open(path, "rb") as fh:
        while fh.read(1 << 24):
            pass


def _synthetic_frf(n_f: int, n_o: int, n_i: int, seed: int = 0) -> FRF:
    """Modal-looking accelerances (a few damped modes plus noise) on n_o x n_i DOFs."""
    rng = np.random.default_rng(seed)
    f = np.arange(n_f) * 0.25
    fn = np.array([37.0, 141.0, 288.0, 455.0, 702.0, 910.0])
    phi_o, phi_i = rng.normal(size=(n_o, fn.size)), rng.normal(size=(n_i, fn.size))
    w, wn = 2 * np.pi * f, 2 * np.pi * fn
    h = -w[:, None] ** 2 / (wn ** 2 - w[:, None] ** 2 + 2j * 0.02 * wn * w[:, None])
    data = np.einsum("fm,om,im->foi", h, phi_o, phi_i)
    data += 1e-3 * (rng.normal(size=data.shape) + 1j * rng.normal(size=data.shape))
    return FRF(f, data, [f"{k + 1}:+Z" for k in range(n_o)], [f"{101 + k}:+Z" for k in range(n_i)], "accelerance")


# ------------------------------------------------------------- case 1
def bench_uff_read(n_funcs: int, n_lines: int) -> list[float]:
    n_o = 20 if n_funcs >= 20 else 1
    frf = _synthetic_frf(n_lines, n_o, n_funcs // n_o)
    ratios = []
    for binary in (False, True):
        path = DATA / f"uff_{n_funcs}x{n_lines}{'_58b' if binary else '_58'}.uff"
        if not path.exists():
            t, _ = _timed(lambda p=path, b=binary: uff.write(frf, p, binary=b))
            print(f"  generated {path.name} ({path.stat().st_size / 1e6:.0f} MB) in {t:.1f} s")
        _warm(path)
        import pyuff

        t_ours, ours = _timed(lambda p=path: importers.read(p), repeat=2)
        t_pyuff, sets = _timed(lambda p=path: pyuff.UFF(str(p)).read_sets())
        ref = {(s["rsp_node"], s["ref_node"]): s["data"] for s in sets if s["type"] == 58}
        same = all(np.array_equal(ours.data[:, i, j], ref[(o.node, r.node)])
                   for i, o in enumerate(ours.outputs) for j, r in enumerate(ours.inputs))
        ratio = t_ours / t_pyuff
        ratios.append(ratio)
        print(f"  {'58b binary' if binary else '58 ASCII  '}: {n_funcs} FRFs x {n_lines} lines "
              f"({path.stat().st_size / 1e6:.0f} MB): importers.read {t_ours:.2f} s, pyuff read_sets "
              f"{t_pyuff:.2f} s -> ratio {ratio:.2f} (target <= 1.3), values identical to pyuff: {same}")
        if not binary:
            per_gb = t_pyuff / (path.stat().st_size / 1e9)
    return ratios + [per_gb]


# ------------------------------------------------------------- case 2
def _make_big_uff(path: Path, target_bytes: int, n_lines: int = 4000) -> None:
    """ASCII 58 file of about ``target_bytes`` (n x n FRFs of ``n_lines`` lines), by ``importers.write``."""
    per_function = n_lines // 2 * 81 + 13 * 81
    n = max(1, int(round(np.sqrt(target_bytes / per_function))))
    importers.write(_synthetic_frf(n_lines, n, n, seed=1), path)


def bench_inspect(target_bytes: int, pyuff_s_per_gb: float) -> float:
    path = DATA / f"inspect_{target_bytes // 10**6}MB.uff"
    if not path.exists():
        t, _ = _timed(lambda: _make_big_uff(path, target_bytes))
        print(f"  generated {path.name} ({path.stat().st_size / 1e9:.2f} GB) in {t:.1f} s")
    size_gb = path.stat().st_size / 1e9
    t_cold, s = _timed(lambda: importers.summary(path))
    t_warm, _ = _timed(lambda: importers.summary(path))
    print(f"  summary (hybridfbsm inspect) of {size_gb:.2f} GB UFF, {s['n_functions']} FRFs x {s['n_freq']} "
          f"lines: {t_cold:.2f} s first call, {t_warm:.2f} s again (target: a few seconds); a full pyuff read "
          f"would take about {pyuff_s_per_gb * size_gb:.0f} s (from case 1: {pyuff_s_per_gb:.1f} s/GB) -> ratio "
          f"{t_cold / (pyuff_s_per_gb * size_gb):.4f}")
    return t_cold


# ------------------------------------------------------------- case 3
_CHILD = r"""
import json, sys, time, tracemalloc
from hybridfbsm import importers
def status(key):
    with open("/proc/self/status") as fh:
        return next(int(l.split()[1]) * 1024 for l in fh if l.startswith(key))
path, f0, f1 = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
importers.summary(path)                     # imports and file metadata outside the measurement
try:                                        # reset the peak-RSS mark (VmHWM) to the current RSS
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")
except OSError:
    pass
before = status("VmRSS:")
tracemalloc.start()
t = time.perf_counter()
frf = importers.read(path, band=(f0, f1))
dt = time.perf_counter() - t
traced = tracemalloc.get_traced_memory()[1]
tracemalloc.stop()
print(json.dumps({"seconds": dt, "band_bytes": frf.data.nbytes, "n_lines": len(frf.freq),
                  "rss_increase": status("VmHWM:") - before, "traced_peak": traced}))
"""


def _make_big_h5(path: Path, n_f: int, n: int) -> None:
    freq = np.arange(n_f) * 0.5
    outs, ins = [f"{k + 1}:+Z" for k in range(n)], [f"{k + 1}:+X" for k in range(n)]
    rng = np.random.default_rng(5)
    base = rng.normal(size=(1, n, n)) + 1j * rng.normal(size=(1, n, n))
    with hdf5.Writer(path, freq, outs, ins, "accelerance") as w:
        step = 500
        for s in range(0, n_f, step):
            k = np.arange(s, min(s + step, n_f))
            w.write(s, base * np.exp(1j * 1e-3 * k)[:, None, None])


def bench_hdf5_band(n_f: int, n: int, band_lines: int = 1000) -> float:
    path = DATA / f"band_{n_f}x{n}x{n}.h5"
    if not path.exists():
        t, _ = _timed(lambda: _make_big_h5(path, n_f, n))
        print(f"  generated {path.name} ({path.stat().st_size / 1e9:.2f} GB) in {t:.1f} s")
    f0 = 0.5 * (n_f // 3)
    f1 = f0 + 0.5 * (band_lines - 1)
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = subprocess.run([sys.executable, "-c", _CHILD, str(path), str(f0), str(f1)], capture_output=True,
                         text=True, env=env, check=True)
    r = json.loads(out.stdout)
    ratio = r["rss_increase"] / r["band_bytes"]
    print(f"  band of {r['n_lines']} lines from a {path.stat().st_size / 1e9:.2f} GB HDF5 file: "
          f"{r['seconds']:.2f} s, band {r['band_bytes'] / 1e6:.0f} MB, peak RSS increase "
          f"{r['rss_increase'] / 1e6:.0f} MB -> {ratio:.2f}x the band (target < 2x); numpy peak (tracemalloc) "
          f"{r['traced_peak'] / 1e6:.0f} MB = {r['traced_peak'] / r['band_bytes']:.2f}x")
    return ratio


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="about 10x smaller files")
    ap.add_argument("--clean", action="store_true", help="delete the generated files afterwards")
    args = ap.parse_args(argv)
    DATA.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    n_funcs = 100 if args.quick else 1000
    print("1. UFF read into one FRF vs pyuff (same file, same run)")
    r_ascii, r_bin, pyuff_per_gb = bench_uff_read(n_funcs, 4000)
    print("2. header-only summary of a large UFF (hybridfbsm inspect)")
    t_inspect = bench_inspect(10**8 if args.quick else 10**9, pyuff_per_gb)
    print("3. HDF5 band read, peak memory")
    n = 80
    n_f = (2 * 10**8 if args.quick else 2 * 10**9) // (n * n * 16)
    r_mem = bench_hdf5_band(n_f, n)
    ok = r_ascii <= 1.3 and r_bin <= 1.3 and t_inspect < 5 and r_mem < 2
    print(f"summary: read ratio ASCII {r_ascii:.2f}, 58b {r_bin:.2f}; inspect {t_inspect:.2f} s; "
          f"band memory {r_mem:.2f}x -> {'all targets met' if ok else 'TARGET MISSED'} "
          f"(total {time.perf_counter() - t0:.0f} s)")
    if args.clean:
        for p in DATA.glob("*"):
            p.unlink()
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
