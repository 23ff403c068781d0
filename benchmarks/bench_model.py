"""FRFs of the default propeller-shaft model: our path vs a per-line dense solve.

20 DOFs x 20 DOFs on 4,000 lines. Baseline: for every line, build the full
dynamic stiffness K - w^2 M + j w C and solve it densely for the 20 input
columns (numpy.linalg.solve). Ours: the model's modal path, i.e. one dense
eigen solve and a superposition of all modes that computes only the 20 x 20
block (one matrix product over all lines). Both use the same (modal) damping,
so they must agree to round-off. Prints both times, the ratio and the largest
difference.

BLAS runs single-threaded by default (``--threads`` to change; set before
numpy loads) so that both paths run under the same conditions: on a shared
machine a multi-threaded BLAS on 261 x 261 matrices is slower and erratic.

Run:  PYTHONPATH=. python benchmarks/bench_model.py [--lines 4000] [--repeat 3] [--threads 1]
"""
from __future__ import annotations

import argparse
import os
import sys
import time

if __name__ == "__main__":   # before numpy is imported
    _t = sys.argv[sys.argv.index("--threads") + 1] if "--threads" in sys.argv else "1"
    for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[_v] = _t
from pathlib import Path

import numpy as np

from hybridfbsm import shaftline

CONFIG = Path(__file__).resolve().parents[1] / "sample_data" / "propeller_shaft.toml"
DOFS = ["propeller:+X", "propeller:+Y", "propeller:+Z", "propeller:RX",
        "stern_bearing:+Y", "stern_bearing:+Z", "intermediate_bearing:+Y", "intermediate_bearing:+Z",
        "rigid_coupling:+X", "rigid_coupling:+Y", "rigid_coupling:+Z",
        "thrust_bearing:+X", "thrust_bearing:+Y", "thrust_bearing:+Z",
        "driven_coupling:+X", "driven_coupling:+Y", "driven_coupling:+Z",
        "motor:+X", "motor:+Y", "motor:+Z"]


def baseline(model, freq, dofs):
    """Per-line dense solve of the full model (the modal damping as a full C)."""
    M, K = model.dense()
    e = model.eigen()
    MP = M @ e.shapes
    wn = 2 * np.pi * e.freq_hz
    C = (MP * (2 * model.damping.ratios(wn) * wn)) @ MP.T
    idx, sign = model.dofs.locate(dofs)
    B = np.zeros((model.n_dof, len(idx)))
    B[idx, np.arange(len(idx))] = sign
    out = np.empty((len(freq), len(idx), len(idx)), complex)
    for k, w in enumerate(2 * np.pi * freq):
        X = np.linalg.solve(K - w * w * M + 1j * w * C, B)
        out[k] = sign[:, None] * X[idx]
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", type=int, default=4000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1, help="BLAS threads for both paths")
    a = ap.parse_args(argv)
    model = shaftline.build(CONFIG)
    dofs = [model.dof(d) for d in DOFS]
    freq = np.linspace(0.25, 1000.0, a.lines)
    print(f"model: {model!r}; {len(dofs)} x {len(dofs)} FRFs on {len(freq)} lines "
          f"({freq[0]:g}-{freq[-1]:g} Hz), damping {model.damping.kind} {model.damping.ratio}, "
          f"BLAS threads {os.environ.get('OPENBLAS_NUM_THREADS', 'default')}")

    def ours():
        model._eig = None      # include the eigen solve in our time
        return model.frf(freq, dofs, dofs, method="modal").data

    t_ours, t_base = [], []
    for _ in range(a.repeat):
        t0 = time.perf_counter()
        y_ours = ours()
        t_ours.append(time.perf_counter() - t0)
    for _ in range(max(1, a.repeat // 2)):
        model._eig = None
        t0 = time.perf_counter()
        y_base = baseline(model, freq, dofs)
        t_base.append(time.perf_counter() - t0)
    to, tb = min(t_ours), min(t_base)
    diff = np.abs(y_ours - y_base).max() / np.abs(y_base).max()
    print(f"baseline (dense solve per line, full model): {tb:8.3f} s")
    print(f"ours (all-mode superposition, 20x20 block) : {to:8.3f} s   (eigen solve included)")
    print(f"ratio baseline / ours                       : {tb / to:8.1f} x")
    print(f"max |difference| / max |FRF|                : {diff:.2e}")
    return tb / to, diff


if __name__ == "__main__":
    main()
