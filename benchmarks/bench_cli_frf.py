"""Peak memory of ``hybridfbsm frf`` against the size of the FRF it writes (issue 9, item 17).

Two cases on the sample shaft (``sample_data/propeller_shaft.toml``), 1
output x 1 input, ``--df`` lines from 1 Hz, written to HDF5, each in a fresh
process:

- baseline: what the command did before, one ``shaftline.model_frf`` call
  over the whole grid (the modal superposition builds a (lines x modes)
  complex array, several times the output) and ``importers.write``;
- chunked: :func:`hybridfbsm.cli_tools.model_frf_to_file`, as the command
  does now: chunks of about ``CHUNK_BYTES`` written block by block.

Peak memory is the tracemalloc peak of the computation (numpy reports its
buffers to tracemalloc) above what was allocated before it, and the process's
peak RSS growth over the same step. Output size = lines x 16 bytes (complex128).
Printed: both peaks, their ratios to the output size and chunked / baseline.

Run: ``PYTHONPATH=. python benchmarks/bench_cli_frf.py [--lines N]``
(default 10^5 lines; the issue's case is ``--lines 1000000``, about 8 GB for
the baseline: add ``--skip-baseline`` on a small machine).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "sample_data" / "propeller_shaft.toml"

_CHILD = r"""
import json, resource, sys, time, tracemalloc
import numpy as np
sys.path.insert(0, {root!r})
from hybridfbsm import importers, shaftline, cli_tools
case, n, out = {case!r}, {n}, {out!r}
freq = 1.0 + 0.001 * np.arange(n)
cfg = cli_tools.load_shaft_config({config!r})
shaftline.build(cfg).eigen()          # warm imports and caches outside the measured step
rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
tracemalloc.start()
base = tracemalloc.get_traced_memory()[0]
t0 = time.perf_counter()
if case == "baseline":
    frf = shaftline.model_frf(cfg, ["propeller:+Y"], ["propeller:+Y"], freq)
    importers.write(frf, out)
    del frf
else:
    cli_tools.model_frf_to_file(cfg, out, ["propeller:+Y"], ["propeller:+Y"], freq, progress=False)
dt = time.perf_counter() - t0
peak = tracemalloc.get_traced_memory()[1] - base
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 - rss0
print(json.dumps(dict(case=case, seconds=dt, traced_peak=peak, rss_growth=rss)))
"""


def measure(case: str, n: int) -> dict:
    """Run one case in a fresh interpreter; its JSON result."""
    with tempfile.TemporaryDirectory() as tmp:
        code = _CHILD.format(root=str(ROOT), case=case, n=n, out=str(Path(tmp) / "f.h5"), config=str(CONFIG))
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if r.returncode:
        raise SystemExit(f"{case} failed:\n{r.stderr}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> None:
    """Measure both cases and print peaks, ratios to the output size and the chunked / baseline ratio."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", type=int, default=100_000, help="frequency lines (default 10^5)")
    ap.add_argument("--skip-baseline", action="store_true", help="measure the chunked command only")
    args = ap.parse_args()
    size = 16 * args.lines
    mb = 2.0 ** 20
    print(f"hybridfbsm frf, {args.lines} lines x 1 x 1: output {size / mb:.1f} MiB (complex128)")
    results = {}
    for case in (["chunked"] if args.skip_baseline else ["baseline", "chunked"]):
        r = measure(case, args.lines)
        results[case] = r
        print(f"  {case:8s}: {r['seconds']:6.1f} s, traced peak {r['traced_peak'] / mb:8.1f} MiB "
              f"({r['traced_peak'] / size:6.2f} x output), RSS growth {r['rss_growth'] / mb:8.1f} MiB "
              f"({r['rss_growth'] / size:6.2f} x output)")
    if "baseline" in results:
        b, c = results["baseline"], results["chunked"]
        print(f"  chunked / baseline: traced peak {c['traced_peak'] / b['traced_peak']:.3f}, "
              f"time {c['seconds'] / b['seconds']:.2f}")


if __name__ == "__main__":
    main()
