"""Modal identification speed: 49 outputs x 18 references x 1,000 lines, against sdypy-EMA's LSCF.

Run: python benchmarks/bench_modal.py [--orders 60] [--poly-orders 60]

Data: 24 modes (two close pairs) synthesised by modal superposition with
1 % noise. Timed in this process:

* ours, poly-reference: ``identify`` (pLSCF poles for orders 1..N, with the
  18 references compressed to 6 for the pole fit (docs/modal_id.md, "Many
  references"), stabilisation, clustering, LSFD on all 18 references),
  N = --poly-orders (60); the same, poles only;
* ours, uncompressed: the same identification with the full 18 x 18 matrix
  denominator at orders 1..--full-orders (18; orders up to 60 take ~85 s),
  the baseline the compression is measured against;
* ours, common denominator: the same estimator on the 882 FRFs as 882
  outputs x 1 reference, scalar denominator of orders 1..--orders (poles
  only, and the full identification);
* sdypy-EMA ``Model.get_poles('lscf')`` on the same 882 FRFs, a common
  (scalar) denominator of orders 2, 4, ..., --orders (sdypy's LSCF is
  single-denominator; it takes no references). Like for like is the
  poles-only common-denominator pair; the printed ratio is sdypy / ours.
  Also printed: sdypy's poles against our whole poly-reference
  identification at orders up to 60 (more work on our side).

Peak memory (tracemalloc) is printed for our identification.
"""
from __future__ import annotations

import os

# The machine is shared by several processes on 2 cores: multi-threaded BLAS on the many small
# eigenvalue problems is then much slower than one thread (measured 18x on a 144 x 144 eigvals).
# One thread for both contestants; pass --threads to change it.
if "--threads" not in " ".join(os.sys.argv):
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse
import time
import tracemalloc
import warnings

import numpy as np

from hybridfbsm.modal import ModalModel
from hybridfbsm.modal_id import default_max_order, equation_weights, identify, lscf
from hybridfbsm.modal_id.lscf import poles_by_order


def make_data(n_out=49, n_in=18, n_f=1000, seed=0):
    """Receptance FRFs (n_f, n_out, n_in), 2-1000 Hz, of 24 modes with 1 % noise; returns freq, data, modes."""
    rng = np.random.default_rng(seed)
    f = np.sort(np.concatenate([rng.uniform(40, 950, 20), [300.0, 300.6, 610.0, 611.0]]))
    z = rng.uniform(0.003, 0.02, len(f))
    dofs = [f"{k + 1}:+X" for k in range(n_out)]
    model = ModalModel(f, z, rng.standard_normal((n_out, len(f))), dofs)
    freq = np.linspace(2, 1000, n_f)
    data = model.frf(freq, dofs, dofs[:n_in]).data
    rms = np.sqrt(np.mean(np.abs(data) ** 2, axis=0))
    data = data + 0.01 * rms * (rng.standard_normal(data.shape) + 1j * rng.standard_normal(data.shape)) / np.sqrt(2)
    return freq, data, f, z


def _accuracy(est, truth, zeta):
    """True modes found within 0.05 % (frequency) and 10 % (damping) of the nearest identified mode, worst errors."""
    if not est.n_modes:
        return f"0/{len(truth)} true modes"
    k = np.array([np.argmin(np.abs(est.frequency_hz - f)) for f in truth])
    df = np.abs(est.frequency_hz[k] - truth) / truth
    dz = np.abs(est.damping[k] - zeta) / zeta
    ok = int(np.sum((df < 5e-4) & (dz < 0.10)))
    return (f"{ok}/{len(truth)} true modes within 0.05 % / 10 % damping (worst {100 * df.max():.3f} % freq, "
            f"{100 * dz.max():.1f} % damping)")


def _time(fn, repeat=1):
    best = np.inf
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--orders", type=int, default=60, help="highest scalar (common-denominator) order")
    ap.add_argument("--poly-orders", type=int, default=60,
                    help="highest matrix-polynomial order with 18 (compressed) references")
    ap.add_argument("--full-orders", type=int, default=18,
                    help="highest order of the uncompressed 18-reference baseline (0: skip it)")
    ap.add_argument("--no-peer", action="store_true", help="skip sdypy-EMA")
    ap.add_argument("--threads", action="store_true", help="keep the BLAS thread settings of the environment")
    args = ap.parse_args()
    freq, data, truth, zeta = make_data()
    n_f, n_out, n_in = data.shape
    p_poly = args.poly_orders or default_max_order(min(n_in, lscf.MAX_REFERENCES))
    n_v = lscf.reference_basis(data, equation_weights(data)).shape[1]
    print(f"data: {n_out} outputs x {n_in} references x {n_f} lines, {len(truth)} modes")

    t_poly, est = _time(lambda: identify(freq, data, max_order=p_poly))
    tracemalloc.start()  # a separate run: tracing slows the timed one
    identify(freq, data, max_order=p_poly)
    peak = tracemalloc.get_traced_memory()[1] / 2 ** 20
    tracemalloc.stop()
    w = equation_weights(data)
    t_poly_poles, _ = _time(lambda: poles_by_order(freq, data, w, range(1, p_poly + 1), (freq[0], freq[-1])))
    print(f"ours poly-reference identify, {n_in} references compressed to {n_v}, orders 1..{p_poly} "
          f"({p_poly * n_v} poles at the top): {t_poly:.2f} s (poles only {t_poly_poles:.2f} s), "
          f"peak memory {peak:.0f} MiB, {est.n_modes} modes; {_accuracy(est, truth, zeta)}")
    if args.full_orders:
        full_refs = lscf.MAX_REFERENCES
        lscf.MAX_REFERENCES = n_in  # no compression
        try:
            t_full, est_full = _time(lambda: identify(freq, data, max_order=args.full_orders))
        finally:
            lscf.MAX_REFERENCES = full_refs
        print(f"ours poly-reference uncompressed ({n_in} x {n_in} denominator), orders 1..{args.full_orders}: "
              f"{t_full:.2f} s, {est_full.n_modes} modes; {_accuracy(est_full, truth, zeta)}")
        print(f"ratio uncompressed orders 1..{args.full_orders} / compressed orders 1..{p_poly}: "
              f"{t_full / t_poly:.1f}x")

    flat = data.reshape(n_f, n_out * n_in, 1)
    w = equation_weights(flat)
    t_cd, _ = _time(lambda: poles_by_order(freq, flat, w, range(1, args.orders + 1), (freq[0], freq[-1])))
    t_cd_full, est_cd = _time(lambda: identify(freq, flat, max_order=args.orders))
    found = sum(np.min(np.abs(est_cd.frequency_hz - f)) / f < 1e-3 for f in truth) if est_cd.n_modes else 0
    print(f"ours common denominator, {n_out * n_in} FRFs, orders 1..{args.orders}: poles {t_cd:.2f} s, "
          f"full identify {t_cd_full:.2f} s ({est_cd.n_modes} modes, {found}/{len(truth)} true modes)")
    if args.no_peer:
        return
    try:
        from sdypy import EMA
    except ImportError:
        print("sdypy-EMA not installed (pip install sdypy-ema): no peer ratio")
        return

    def peer():
        m = EMA.Model(frf=flat[:, :, 0].T, freq=freq, lower=freq[0], upper=freq[-1],
                      pol_order_high=args.orders // 2, frf_form="receptance")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            m.get_poles(show_progress=False)
        return m

    t_peer, _ = _time(peer)
    print(f"sdypy-EMA get_poles('lscf'), {n_out * n_in} FRFs, orders 2..{args.orders}: {t_peer:.2f} s")
    print(f"ratio sdypy / ours (poles only, common denominator, like for like): {t_peer / t_cd:.1f}x")
    print(f"ratio sdypy poles-only (orders 2..{args.orders}) / ours full poly-reference identification "
          f"(orders 1..{p_poly}): {t_peer / t_poly:.1f}x")


if __name__ == "__main__":
    main()
