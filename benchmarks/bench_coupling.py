"""Coupling benchmarks: subset evaluation, the pyFBS recipe, sweeps, the solve floor.

Run:  PYTHONPATH=. python benchmarks/bench_coupling.py [--lines 2000] [--values 200]

Two 200-DOF substructures given as full FRF matrices (receptance synthesised
from 200 random mass-normalised modes, 1 % damping), 40 interface DOFs on
each side (40 connector rows), 20 outputs (10 per substructure) x 6 inputs
(3 per substructure), ``--lines`` frequency lines.

(a) subset coupling (Assembly.couple on the FRF substructures) against the
    full-matrix LM-FBS formula in numpy, Y - Y B^T (B Y B^T)^-1 B Y over all
    400 DOFs: time ratio and additional peak memory (beyond the inputs,
    measured with tracemalloc, which numpy reports to).
(b) the same job by the recipe of pyFBS's coupling example: block-diagonal Y,
    then Y - Y B^T pinv(B Y B^T) B Y evaluated left to right for all DOFs:
    max difference of the results and speed ratio.
(c) a sweep of one bearing's stiffness (3 rows of the 40) over ``--values``
    values against as many independent couplings.
(d) the subset job against the floor of one batched numpy.linalg.solve of
    the same 40 x 40 interface system with 6 right-hand sides.
The baselines of (a) and (b) hold several full (n_f, 400, 400) arrays, about
16 GB at 2,000 lines; when the machine has less memory free they run on
fewer lines and their time and memory are scaled up linearly (printed so).
"""
from __future__ import annotations

import argparse
import gc
import os
import sys
import time
import tracemalloc

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from hybridfbsm.coupling import Assembly, Connector, Substructure, couple_reduced, interface_system  # noqa: E402
from hybridfbsm.frf import FRF  # noqa: E402

N_DOF, N_IFACE, N_OUT, N_IN = 200, 40, 20, 6


def modal_frf(freq, n, seed):
    """Symmetric receptance (n_f, n, n) of n random mass-normalised modes (m/N)."""
    rng = np.random.default_rng(seed)
    phi = rng.standard_normal((n, n)) / np.sqrt(n)
    fn = np.sort(rng.uniform(5.0, 1.2 * freq[-1], n))
    wn, w = 2 * np.pi * fn, 2 * np.pi * freq
    d = 1.0 / (wn[None] ** 2 - w[:, None] ** 2 + 2j * 0.01 * wn[None] * w[:, None])
    Y = np.empty((len(freq), n, n), complex)
    for a in range(0, len(freq), 100):
        dd = d[a:a + 100, None, :]
        Y[a:a + 100] = (phi[None] * dd.real) @ phi.T + 1j * ((phi[None] * dd.imag) @ phi.T)
    return Y


def build(n_lines):
    freq = np.linspace(1.0, 500.0, n_lines)
    YA, YB = modal_frf(freq, N_DOF, 1), modal_frf(freq, N_DOF, 2)
    labels = [f"{k + 1}:+X" for k in range(N_DOF)]
    iface = np.arange(0, N_DOF, N_DOF // N_IFACE)[:N_IFACE]           # every 5th DOF
    rest = np.setdiff1d(np.arange(N_DOF), iface)
    outs_a, outs_b = rest[:N_OUT // 2], rest[-(N_OUT // 2):]
    ins_a, ins_b = rest[N_OUT // 2:N_OUT // 2 + N_IN // 2], rest[-(N_OUT // 2) - N_IN // 2:-(N_OUT // 2)]
    return dict(freq=freq, YA=YA, YB=YB, labels=labels, iface=iface, outs=(outs_a, outs_b), ins=(ins_a, ins_b))


def assembly(job, stiffness=None):
    """The FRF substructures and their 40 connector rows (rigid, or elastic bearings of 3 rows + 1)."""
    sa = Substructure("A", FRF(job["freq"], job["YA"], job["labels"], job["labels"]))
    sb = Substructure("B", FRF(job["freq"], job["YB"], job["labels"], job["labels"]))
    cons = []
    iface = job["iface"]
    for b, start in enumerate(range(0, N_IFACE, 3)):
        rows = iface[start:start + 3]
        a = [f"A/{r + 1}:+X" for r in rows]
        bb = [f"B/{r + 1}:+X" for r in rows]
        if stiffness is None:
            cons.append(Connector(f"joint{b}", a, bb, rigid=True))
        else:
            k = stiffness if b == 0 else 1e7
            cons.append(Connector(f"bearing{b}", a, bb, stiffness=k, damping=50.0))
    return Assembly([sa, sb], cons)


def requests(job):
    (oa, ob), (ia, ib) = job["outs"], job["ins"]
    outs = [f"A/{k + 1}:+X" for k in oa] + [f"B/{k + 1}:+X" for k in ob]
    ins = [f"A/{k + 1}:+X" for k in ia] + [f"B/{k + 1}:+X" for k in ib]
    return outs, ins


def global_index(job):
    (oa, ob), (ia, ib) = job["outs"], job["ins"]
    rows = np.r_[oa, N_DOF + ob]
    cols = np.r_[ia, N_DOF + ib]
    B = np.zeros((N_IFACE, 2 * N_DOF))
    B[np.arange(N_IFACE), job["iface"]] = 1.0
    B[np.arange(N_IFACE), N_DOF + job["iface"]] = -1.0
    return rows, cols, B


def blockdiag(YA, YB):
    n_f, n = YA.shape[0], YA.shape[1]
    Y = np.zeros((n_f, 2 * n, 2 * n), complex)
    Y[:, :n, :n] = YA
    Y[:, n:, n:] = YB
    return Y


def full_lmfbs(YA, YB, B, rows, cols):
    """The full-matrix LM-FBS formula in numpy (all DOFs), then the asked entries."""
    Y = blockdiag(YA, YB)
    YBt = Y @ B.T
    Yc = Y - YBt @ np.linalg.solve(B @ YBt, B @ Y)
    return Yc[:, rows][:, :, cols]


def pyfbs_recipe(YA, YB, B, rows, cols):
    """pyFBS's LM-FBS example recipe: block-diagonal Y, pinv, left to right, all DOFs."""
    Y = blockdiag(YA, YB)
    Y_int = B @ Y @ B.T
    Yc = Y - Y @ B.T @ np.linalg.pinv(Y_int) @ B @ Y
    return Yc[:, rows][:, :, cols]


def gather_floor(job):
    """Just reading the needed entries of both full matrices (the memory-access floor of the job)."""
    (oa, ob), (ia, ib) = job["outs"], job["ins"]
    out = []
    for Y, o, i in ((job["YA"], oa, ia), (job["YB"], ob, ib)):
        rows, cols = np.r_[o, job["iface"]], np.r_[job["iface"], i]
        flat = Y.reshape(Y.shape[0], -1)
        out.append(np.take(flat, (rows[:, None] * Y.shape[2] + cols[None, :]).ravel(), axis=1))
    return out


def timed(fn, repeat=1):
    best, out = np.inf, None
    for _ in range(repeat):
        gc.collect()
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def peak_mb(fn):
    """Additional peak memory (MB) of fn beyond what exists when it starts."""
    gc.collect()
    tracemalloc.start()
    tracemalloc.reset_peak()
    base = tracemalloc.get_traced_memory()[0]
    t = time.perf_counter()
    out = fn()
    dt = time.perf_counter() - t
    peak = tracemalloc.get_traced_memory()[1] - base
    tracemalloc.stop()
    return peak / 2 ** 20, dt, out


def available_gb():
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable"):
                    return int(line.split()[1]) / 2 ** 20
    except OSError:
        pass
    return np.inf


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", type=int, default=2000)
    ap.add_argument("--values", type=int, default=200)
    args = ap.parse_args(argv)
    n_f = args.lines
    t0 = time.perf_counter()
    job = build(n_f)
    print(f"setup: 2 x {N_DOF}-DOF full FRF matrices, {n_f} lines, {N_IFACE} interface DOFs per side, "
          f"{N_OUT} outputs x {N_IN} inputs; inputs {2 * job['YA'].nbytes / 2 ** 30:.2f} GB "
          f"(built in {time.perf_counter() - t0:.1f} s)")
    outs, ins = requests(job)
    rows, cols, B = global_index(job)
    asm = assembly(job)

    def subset():
        return asm.couple(outs, ins, diagnostics=False).data

    t_sub, Ysub = timed(subset, repeat=3)
    mem_sub, _, _ = peak_mb(subset)
    t_diag, res = timed(lambda: asm.couple(outs, ins))
    print(f"\nsubset coupling (Assembly.couple, rigid, 40 rows): {t_sub * 1e3:.1f} ms, additional peak "
          f"{mem_sub:.1f} MB; with condition numbers per line: {t_diag * 1e3:.1f} ms "
          f"(max cond {np.nanmax(res.cond):.3g})")

    # ---- baselines, on fewer lines when memory is short
    need_gb = 3.3 * (2 * N_DOF) ** 2 * 16 * n_f / 2 ** 30  # Y, the product and the result
    free = available_gb()
    n_b = n_f if free > need_gb + 1.0 else max(50, int(n_f * (free - 1.0) / need_gb))
    scale = n_f / n_b
    note = "" if n_b == n_f else f"  [run on {n_b} lines, time and memory x{scale:.2f}]"
    YA_b, YB_b = job["YA"][:n_b], job["YB"][:n_b]
    mem_full, t_full, Yfull = peak_mb(lambda: full_lmfbs(YA_b, YB_b, B, rows, cols))
    t_full *= scale
    mem_full *= scale
    d_full = np.abs(Yfull - Ysub[:n_b]).max() / np.abs(Ysub[:n_b]).max()
    del Yfull
    gc.collect()
    print(f"\n(a) full-matrix LM-FBS formula (numpy, all {2 * N_DOF} DOFs): {t_full:.2f} s, additional peak "
          f"{mem_full / 1024:.2f} GB{note}")
    print(f"    speed ratio full / subset = {t_full / t_sub:.0f}x   (required >= 20x)")
    print(f"    memory ratio subset / full = {mem_sub / mem_full:.2e}   (required < 0.1)")
    print(f"    max relative difference = {d_full:.2e}")

    mem_py, t_py, Ypy = peak_mb(lambda: pyfbs_recipe(YA_b, YB_b, B, rows, cols))
    t_py *= scale
    mem_py *= scale
    d_py = np.abs(Ypy - Ysub[:n_b]).max()
    d_py_rel = d_py / np.abs(Ysub[:n_b]).max()
    del Ypy
    gc.collect()
    print(f"\n(b) pyFBS example recipe (block-diagonal Y, pinv, left to right): {t_py:.2f} s, additional peak "
          f"{mem_py / 1024:.2f} GB{note}")
    print(f"    max |difference| = {d_py:.3e} m/N  ({d_py_rel:.2e} of max |Y_c|: round-off)")
    print(f"    speed ratio pyFBS recipe / subset = {t_py / t_sub:.0f}x")

    # ---- (c) sweep of one bearing's stiffness
    n_v = args.values
    values = list(np.logspace(6, 9, n_v))
    easm = assembly(job, stiffness=1e7)
    t_sw, sw = timed(lambda: easm.sweep("bearing0", "stiffness", values, outs, ins), repeat=2)
    mem_sw, _, _ = peak_mb(lambda: easm.sweep("bearing0", "stiffness", values, outs, ins))

    def independent():
        out = []
        for v in values:
            out.append(assembly(job, stiffness=v).couple(outs, ins, diagnostics=False).data)
        return out

    t_ind, ind = timed(independent)
    d_sw = max(np.abs(sw.frfs[v].data - ind[v]).max() / np.abs(ind[v]).max() for v in range(n_v))
    print(f"\n(c) sweep of one bearing's stiffness (3 of 40 rows), {n_v} values: {t_sw:.2f} s "
          f"(additional peak {mem_sw:.0f} MB, of which results {n_v * Ysub.nbytes / 2 ** 20:.0f} MB)")
    print(f"    {n_v} independent couplings: {t_ind:.2f} s")
    print(f"    speed ratio independent / sweep = {t_ind / t_sw:.0f}x   (required >= 20x)")
    print(f"    max relative difference sweep vs independent = {d_sw:.2e}")
    del ind, sw
    gc.collect()

    # ---- (d) floor: one batched solve of the same interface system
    Yoi, P, G, Q = asm._blocks(asm._plan(outs, ins, None, False), slice(0, n_f))
    A, rhs = interface_system(G, Q)
    t_floor, _ = timed(lambda: np.linalg.solve(A, rhs), repeat=5)
    t_kernel, _ = timed(lambda: couple_reduced(Yoi, P, G, Q), repeat=5)
    t_gather, _ = timed(lambda: gather_floor(job), repeat=5)
    t_sub2, _ = timed(subset, repeat=3)
    t_sub = min(t_sub, t_sub2)
    print(f"\n(d) floor, one batched numpy.linalg.solve ({n_f} x {N_IFACE}x{N_IFACE}, {N_IN} rhs): "
          f"{t_floor * 1e3:.1f} ms")
    print(f"    subset job / floor = {t_sub / t_floor:.2f}x   (aim 2x)")
    print(f"    of which: reading the {2 * (N_IFACE + N_OUT // 2) * (N_IFACE + N_IN // 2)} needed entries per line "
          f"out of the two full matrices (one np.take each) {t_gather * 1e3:.1f} ms = {t_gather / t_floor:.2f}x "
          f"the solve; the kernel alone (blocks given) / floor = {t_kernel / t_floor:.2f}x")
    print(f"\ntotal benchmark time {time.perf_counter() - t0:.0f} s; load average {os.getloadavg()[0]:.1f} on "
          f"{os.cpu_count()} CPUs (other jobs share the machine: ratios are from the same run)")


if __name__ == "__main__":
    main()
