"""Monte Carlo uncertainty of the sample job's coupling: speed against independent recouplings.

Run:  PYTHONPATH=. python benchmarks/bench_uncertainty.py [--samples 200] [--workers N]

The sample job (sample_data/shaft_hull_job.toml) is set up read-only with
``jobs.load_job``, ``jobs.read_inputs`` and ``jobs.setup``. The variance of the
measured hull FRFs (49 x 18 channels, 993 lines) comes from the coherence of
the HDF5 copy of the same measurement (``hull_measured.h5``, 5 averages).

(a) ``monte_carlo`` of ``--samples`` perturbed hull FRFs, each reduced to the
    virtual points and recoupled at the job's 37 test outputs x 2 inputs, on
    ``--workers`` local processes (default: the CPU count);
(b) the baseline: 5 independent runs of what a recoupling costs without the
    module (``apply_virtual_points`` on the perturbed FRF, a new
    ``Assembly``, ``couple`` with its diagnostics, as the job does), scaled to
    ``--samples``; printed as the ratio (a) / (b);
(c) the linearised variance of the same entries, its time, and its agreement
    with (a) on values with SNR > 10 (statistical scatter of a 200-sample std
    is about 5 %), and the fraction of the test's values (coherence > 0.9)
    inside the linearised 95 % band.
Peak memory: the resident high-water mark of this process and of its
largest worker.
"""
from __future__ import annotations

import argparse
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from hybridfbsm import importers  # noqa: E402
from hybridfbsm import uncertainty as unc  # noqa: E402
from hybridfbsm.coupling import Assembly, Substructure  # noqa: E402
from hybridfbsm.interface import apply_virtual_points  # noqa: E402
from hybridfbsm.pipeline.job import load_job  # noqa: E402
from hybridfbsm.pipeline.stages.inputs import read_inputs  # noqa: E402
from hybridfbsm.pipeline.stages.setup import setup  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args(argv)

    t0 = time.perf_counter()
    job = load_job(ROOT / "sample_data" / "shaft_hull_job.toml")
    inp = read_inputs(job)
    st = setup(inp)
    h5 = importers.read(ROOT / "sample_data" / "hull_measured.h5").band(inp.freq[0], inp.freq[-1])
    h5 = h5.sel(outputs=inp.hull_frf.outputs.labels, inputs=inp.hull_frf.inputs.labels)
    measured = inp.hull_frf.replace(coherence=h5.coherence)
    full = unc.HybridModel.from_setup(inp, st)
    model = unc.HybridModel(measured, full.name, full.points, full.others, full.connectors, full.frame)
    variance = unc.frf_variance(measured, n_averages=5, dataset="hull")
    kind = job.table("output").get("kind", "accelerance")
    outs = [d.full_label for d in st.test_outputs]
    ins = [d.full_label for d in st.test_inputs]
    print(f"set-up (read job, virtual points, shaft FRFs): {time.perf_counter() - t0:.1f} s; "
          f"{measured!r}; coupled {len(outs)} outputs x {len(ins)} inputs")

    # (b) baseline: independent recouplings
    rng = np.random.default_rng(0)
    n_base = 5
    t = time.perf_counter()
    for _ in range(n_base):
        noisy = unc.perturbed(model, variance, rng)
        vp = apply_virtual_points(noisy, inp.points, keep_others=True)
        asm = Assembly([Substructure("hull", vp.frf, frame=inp.hull_frame), *full.others], st.connectors)
        asm.couple(outs, ins, kind=kind)
    t_base = (time.perf_counter() - t) / n_base * args.samples

    # (a) Monte Carlo
    workers = args.workers or os.cpu_count() or 1
    t = time.perf_counter()
    samples = np.array(unc.monte_carlo(model, variance, unc.CoupledFRFs(tuple(outs), tuple(ins), kind),
                                       args.samples, seed=0, workers=workers, progress=True))
    t_mc = time.perf_counter() - t

    # (c) linearised
    t = time.perf_counter()
    lin = unc.linear_variance(model, variance, outs, ins, kind=kind)
    t_lin = time.perf_counter() - t
    agr = unc.agreement(lin.std, unc.sample_std(samples), lin.value)

    print(f"(a) Monte Carlo, {args.samples} samples on {workers} worker(s): {t_mc:.1f} s "
          f"({t_mc / args.samples * 1e3:.0f} ms per sample) [target < 60 s: {'met' if t_mc < 60 else 'MISSED'}]")
    print(f"(b) {args.samples} independent recouplings (from {n_base} timed): {t_base:.1f} s; "
          f"ratio (a)/(b) = {t_mc / t_base:.2f}")
    print(f"(c) linearised variance of the same {lin.value.size} values: {t_lin:.2f} s "
          f"({t_mc / t_lin:.0f}x faster than (a)); MC vs linear std on {agr['n']} values with SNR > 10: "
          f"median {agr['median']:.1%}, 95th percentile {agr['p95']:.1%}, max {agr['max']:.1%}")
    rob = unc.agreement(lin.std, unc.robust_std(samples), lin.value)
    print(f"    with the outlier-resistant std (robust_std): median {rob['median']:.1%}, "
          f"95th percentile {rob['p95']:.1%}, max {rob['max']:.1%}")
    band = unc.linear_band(lin)
    print(f"    noise-dominated predicted values (95 % band reaches 0): {unc.noise_dominated(band).mean():.1%}")
    test = inp.test_frf
    if test.coherence is not None:
        cov = unc.band_coverage(band, test)
        print(f"    test values (coherence > 0.9) inside the predicted 95 % band: {cov['fraction']:.1%} of {cov['n']} "
              "(the measurement noise alone; model and bearing errors are not in the band)")
    self_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    kids_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    print(f"load average (1 min) at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    print(f"peak resident memory: this process {self_mb:.0f} MB, largest worker {kids_mb:.0f} MB")


if __name__ == "__main__":
    main()
