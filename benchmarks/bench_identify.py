"""Bearing identification: one misfit evaluation by the low-rank update against recoupling from scratch.

Run:  PYTHONPATH=. python benchmarks/bench_identify.py [--repeat 20]

On the sample job ``sample_data/shaft_hull_identify_job.toml`` (7 bearing
directions of 3 bearings free, 37 outputs x 2 inputs, 993 lines, the pairs
and lines the identification keeps):

(a) the weighted log-FRF residuals at a new set of stiffnesses and loss
    factors: ``Misfit.residuals`` (a 7 x 7 update per line) against a new
    ``Assembly`` with the changed connectors, ``couple`` at the test DOFs
    (no diagnostics) and the same residuals. The two residual vectors are
    compared (they must agree to round-off);
    The same for one free direction (the thrust bearing's axial stiffness,
    a scalar update per line), and against the pipeline's own way to a
    prediction for other bearings: ``stages.setup`` (virtual points, shaft
    FRFs, connectors from the bearing specs) and the coupling;
(b) residuals with the analytic Jacobian (``Misfit.evaluate``, rank-1
    formula) against residuals plus a forward-difference Jacobian by
    recoupling (1 + 14 couplings);
(c) the whole identification (every stage before it excluded) in seconds.

Times are medians of ``--repeat`` runs in this process, with one BLAS thread as
in the CLI; peak memory is the additional tracemalloc peak of one evaluation.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import tracemalloc
from dataclasses import replace

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from hybridfbsm.cli import single_thread_blas  # noqa: E402

single_thread_blas()  # as the CLI does, before numpy loads

import numpy as np  # noqa: E402

from hybridfbsm.bearing_id import Misfit, identify_bearings, parse_identify, reduced_model, weights  # noqa: E402
from hybridfbsm.bearing_id.estimate import _ordered, _screen  # noqa: E402
from hybridfbsm.bearing_id.fit import weighted_log_ratio  # noqa: E402
from hybridfbsm.coupling import Assembly  # noqa: E402
from hybridfbsm.pipeline.job import load_job  # noqa: E402
from hybridfbsm.pipeline.stages.inputs import read_inputs  # noqa: E402
from hybridfbsm.pipeline.stages.setup import setup  # noqa: E402

JOB = os.path.join(os.path.dirname(__file__), "..", "sample_data", "shaft_hull_identify_job.toml")


def _median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _peak_mb(fn) -> float:
    tracemalloc.start()
    fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 2 ** 20


def main(argv=None) -> int:
    """Run the benchmark and print the ratios."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20)
    args = ap.parse_args(argv)
    job = load_job(JOB)
    inp = read_inputs(job)
    st = setup(inp)
    spec = parse_identify(job, st)
    params = _ordered(spec)
    s = spec.settings
    model, nominal = reduced_model(st.assembly, spec.rows, st.test_outputs, st.test_inputs, freq=inp.freq)
    test = inp.test_frf.to_kind("receptance")
    w = np.broadcast_to(weights(test.coherence, s["n_averages"], s["floor"], s["min_coherence"]), test.data.shape)
    w, _, _ = _screen(model, nominal, test, w.copy(), s["max_pair_misfit"])
    misfit = Misfit(model, nominal, test.data, w, [p.loss for p in params])
    k = len(params)
    p = np.concatenate([np.log([1.07, 1.1, 0.95, 0.92, 1.04, 1.08, 0.97]), np.full(k, 0.03)])
    d, _ = misfit.impedance(p)

    def recouple(dv):
        new = []
        for c in st.connectors:
            z = np.array(c.stiffness, complex)
            for j, par in enumerate(params):
                if par.bearing == c.name:
                    z[par.row] = dv[0, j]
            new.append(replace(c, stiffness=z))
        asm = Assembly(list(st.assembly.subs.values()), new)
        Y = asm.couple(st.test_outputs, st.test_inputs, kind="receptance", freq=inp.freq, diagnostics=False).data
        return weighted_log_ratio(Y[misfit.mask] / misfit.test_kept, misfit.w)

    r_fast, r_full = misfit.residuals(p), recouple(d)
    diff = np.max(np.abs(r_fast - r_full)) / np.max(np.abs(r_full))
    t_fast = _median_time(lambda: misfit.residuals(p), args.repeat)
    t_full = _median_time(lambda: recouple(d), max(3, args.repeat // 4))
    print(f"sample job: {k} free bearing directions, {misfit.n_residuals} real residuals "
          f"({int(misfit.mask.sum())} kept line x pair points of {misfit.mask.size})")
    print(f"(a) misfit evaluation: low-rank {1e3 * t_fast:.2f} ms, lean recoupling of the prepared substructures "
          f"(new Assembly + couple) {1e3 * t_full:.2f} ms: ratio {t_full / t_fast:.1f}x; residuals agree to "
          f"{diff:.1e} (relative)")
    print(f"    peak memory of one evaluation: low-rank {_peak_mb(lambda: misfit.residuals(p)):.1f} MB, "
          f"recoupling {_peak_mb(lambda: recouple(d)):.1f} MB")

    # one free direction: thrust X (row 0 of the thrust bearing)
    m1, n1 = reduced_model(st.assembly, {"thrust_bearing": [0]}, st.test_outputs, st.test_inputs, freq=inp.freq)
    one = Misfit(m1, n1, test.data, w, [True])
    p1 = np.array([np.log(1.04), 0.02])
    d1 = d.copy()
    d1[:] = nominal
    j_x = next(j for j, par in enumerate(params) if (par.bearing, par.direction) == ("thrust_bearing", "X"))
    d1[:, j_x] = one.impedance(p1)[0][:, 0]
    diff1 = np.max(np.abs(one.residuals(p1) - recouple(d1))) / np.max(np.abs(recouple(d1)))
    t1 = _median_time(lambda: one.residuals(p1), args.repeat)
    print(f"    one free direction (thrust X): low-rank {1e3 * t1:.2f} ms against {1e3 * t_full:.2f} ms: ratio "
          f"{t_full / t1:.1f}x; residuals agree to {diff1:.1e}")

    def pipeline(dv):
        bearings = dict(inp.bearings)
        for j, par in enumerate(params):
            b = bearings[par.bearing]
            K = np.array(b.stiffness, complex)
            a = b.axes[par.row]
            K[a, a] = dv[0, j]
            bearings[par.bearing] = replace(b, stiffness=K)
        st2 = setup(replace(inp, bearings=bearings))
        Y = st2.assembly.couple(st2.test_outputs, st2.test_inputs, kind="receptance", diagnostics=False).data
        return weighted_log_ratio(Y[misfit.mask] / misfit.test_kept, misfit.w)

    diff2 = np.max(np.abs(pipeline(d) - r_full)) / np.max(np.abs(r_full))
    t_pipe = _median_time(lambda: pipeline(d), 3)
    print(f"    against recoupling from scratch (the pipeline: setup with the new bearings + coupling) "
          f"{1e3 * t_pipe:.0f} ms: ratio {t_pipe / t_fast:.0f}x (7 free), {t_pipe / t1:.0f}x (1 free); target 20x; "
          f"residuals agree to {diff2:.1e}")

    def jac_fd():
        base = recouple(d)
        out = []
        for j in range(k):
            dj = d.copy()
            dj[:, j] *= 1 + 1e-6
            out.append(recouple(dj) - base)
        for j in range(k):
            dj = d.copy()
            dj[:, j] += 1j * 1e-6 * d[:, j].real
            out.append(recouple(dj) - base)
        return out

    def jac_fast():
        misfit._cache = (None, None, None)
        misfit.evaluate(p)

    t_jf = _median_time(jac_fast, args.repeat)
    t_jfd = _median_time(jac_fd, 2)
    print(f"(b) residuals + Jacobian: rank-1 analytic {1e3 * t_jf:.1f} ms, finite differences by recoupling "
          f"({2 * k + 1} couplings) {1e3 * t_jfd:.0f} ms: ratio {t_jfd / t_jf:.1f}x")
    t0 = time.perf_counter()
    res = identify_bearings(st.assembly, st.test_outputs, st.test_inputs, inp.test_frf, spec)
    print(f"(c) whole identification: {time.perf_counter() - t0:.2f} s, {sum(len(f.history) for f in res.fits)} "
          f"misfit evaluations, converged: {all(f.converged for f in res.fits)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
