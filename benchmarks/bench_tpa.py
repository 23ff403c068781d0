"""Matrix-inversion TPA: 40 orders x 10 speeds x 50 channels in one batched call against per-line loops.

Run:  PYTHONPATH=. python benchmarks/bench_tpa.py [--rows 18] [--repeat 5]

A random complex problem of 400 lines (40 orders x 10 speeds), 50 channels and
``--rows`` force rows (18 = six DOFs at three seats), with noise and variances
on both the FRFs and the responses:

(a) ``hybridfbsm.tpa.invert`` on all lines at once (one batched SVD, GCV for a
    truncated SVD over 60 trial values per line, both first-order variances);
(b) the same call line by line (the loop a per-line implementation makes):
    ratio (b) / (a) (issue 24 asks for >= 20);
(c) the bare minimum per line, ``numpy.linalg.lstsq`` (forces only: no
    regularisation, no variance): ratio (c) / (a), for scale;
(d) plain least squares (no regularisation, no variances), batched and line by line;
(e) the floor: the batched ``eigh`` of the 400 Gram matrices ``H^H H`` alone (every singular value and
    right vector of every line, which the truncated SVD with GCV needs), and the ceiling of (b)/(a) it
    sets: (b)/(e).
Checks: (a) and (b) give the same forces (1e-10). Peak memory: tracemalloc's
peak of (a) and the process's resident high-water mark.
"""
from __future__ import annotations

import argparse
import os
import resource
import sys
import time
import tracemalloc
import warnings

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from hybridfbsm.tpa import invert, invert_loop  # noqa: E402


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=18)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    n_o, n_s, n_c, n_r = 40, 10, 50, args.rows
    n_l = n_o * n_s
    rng = np.random.default_rng(0)
    H = rng.standard_normal((n_l, n_c, n_r)) + 1j * rng.standard_normal((n_l, n_c, n_r))
    F = rng.standard_normal((n_l, n_r)) + 1j * rng.standard_normal((n_l, n_r))
    a = np.einsum("lcr,lr->lc", H, F) + 0.01 * (rng.standard_normal((n_l, n_c)) + 1j * rng.standard_normal((n_l, n_c)))
    H_var, a_var = (0.01 * np.abs(H)) ** 2, np.full(a.shape, 2e-4)
    kw = dict(method="tsvd", parameter="gcv", H_var=H_var, a_var=a_var)
    warnings.simplefilter("ignore")

    t_batch, res = best(lambda: invert(H, a, **kw), args.repeat)

    def per_line():
        return np.concatenate([invert(H[k:k + 1], a[k:k + 1], method="tsvd", parameter="gcv", H_var=H_var[k:k + 1],
                                      a_var=a_var[k:k + 1]).forces for k in range(n_l)])

    t_loop, loop = best(per_line, max(1, args.repeat // 2))
    t_plain, _ = best(lambda: invert(H, a), args.repeat)
    t_plain_loop, _ = best(lambda: [invert(H[k:k + 1], a[k:k + 1]) for k in range(n_l)], max(1, args.repeat // 2))
    t_lstsq, _ = best(lambda: invert_loop(H, a), args.repeat)
    G = H.conj().transpose(0, 2, 1) @ H
    t_eigh, _ = best(lambda: np.linalg.eigh(G), args.repeat)
    t_gram, _ = best(lambda: H.conj().transpose(0, 2, 1) @ H, args.repeat)
    tracemalloc.start()
    invert(H, a, **kw)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    same = np.abs(loop - res.forces).max() / np.abs(res.forces).max()
    print(f"problem: {n_o} orders x {n_s} speeds = {n_l} lines, {n_c} channels, {n_r} rows "
          f"(H {H.nbytes / 1e6:.1f} MB)")
    print(f"(a) batched invert, tsvd + GCV + variances: {t_batch * 1e3:8.2f} ms")
    print(f"(b) the same, line by line:                 {t_loop * 1e3:8.2f} ms   "
          f"ratio (b)/(a) = {t_loop / t_batch:6.1f}x")
    print(f"(c) numpy.linalg.lstsq per line (forces):   {t_lstsq * 1e3:8.2f} ms   "
          f"ratio (c)/(a) = {t_lstsq / t_batch:6.1f}x")
    print(f"(d) plain least squares (no regularisation, no variance): batched {t_plain * 1e3:.2f} ms, line by line "
          f"{t_plain_loop * 1e3:.2f} ms: ratio {t_plain_loop / t_plain:.1f}x; lstsq loop / batched "
          f"{t_lstsq / t_plain:.1f}x")
    print(f"(e) floor: batched eigh of the Gram matrices {t_eigh * 1e3:.2f} ms ({t_eigh / n_l * 1e6:.0f} us per line; "
          f"the Gram products {t_gram * 1e3:.2f} ms): ceiling of (b)/(a) = (b)/(e) = {t_loop / t_eigh:.1f}x; "
          f"(a) spends {t_eigh / t_batch:.0%} of its time in it")
    print(f"max |(b) - (a)| / max |F| = {same:.2e}; peak traced memory of (a) {peak / 1e6:.1f} MB; "
          f"process high-water mark {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3:.0f} MB")
    assert same < 1e-10
    return t_loop / t_batch


if __name__ == "__main__":
    main()
