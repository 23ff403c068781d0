"""Report section of the uncertainty stage: bands from the hull measurement noise."""
from __future__ import annotations

import numpy as np

from ...pipeline.result import JobResult
from ..document import Report
from .common import _file_label, _show_outputs, _ylabel


def _uncertainty_section(rep: Report, res: JobResult):
    """Bands from the hull FRFs' measurement noise: figures, noise-dominated values, coverage, modes, shares."""
    u = res.uncertainty
    if u is None:
        return
    from ...pipeline.stages.uncertainty import plot_band

    test, pred = res.inputs.test_frf, res.prediction.frf
    rep.heading("Measurement uncertainty through the coupling")
    s = u.settings
    rep.text(f"Variance of each measured hull FRF from the {s['variance_from']}, carried to first order through "
             f"the virtual points and the coupling (method: {s['method']}); 95 % bands. They cover the random "
             "error of the hull test only: bias errors (sensor mass, calibration, seat flexibility) and model "
             "errors of the shaft and bearings are not in them.", "note")
    src = test if test is not None else pred  # a prediction-only job: the bands without a test on top
    for j, d_in in enumerate(src.inputs):
        name = u.input_names[j]
        for o_label in _show_outputs(src, res.setup.test_outputs, d_in):
            io = src.outputs.labels.index(o_label)
            b = u.band
            rep.figure(f"band_{name}_{_file_label(o_label)}", plot_band, "Predicted FRF with its 95 % band from "
                       "the hull measurement noise" + (", test on top." if test is not None else "."), b.freq,
                       b.value[:, io, j], b.lower[:, io, j], b.upper[:, io, j],
                       None if test is None else test.data[:, io, j],
                       title=f"{name} excitation ({d_in.label}) -> {o_label}", ylabel=_ylabel(pred))
    nd = u.noise_dominated
    worst_rows = np.argsort(nd.mean(axis=(0, 2)))[::-1][:3]
    rep.text(f"{nd.mean():.1%} of the predicted values are noise-dominated (their 95 % band reaches the value "
             "itself); most at " + ", ".join(f"{u.frf.outputs[k]} ({nd[:, k].mean():.0%})" for k in worst_rows)
             + ".", "warn" if nd.mean() > 0.05 else "note")
    cov = u.coverage
    if cov["fraction"] is not None:
        rep.text(f"{cov['fraction']:.1%} of the {cov['n']} test values with coherence > 0.9 lie inside the predicted "
                 "95 % band: the measurement noise alone does not explain the difference between prediction and "
                 "test" + (" where the share is far below 95 %." if cov["fraction"] < 0.9 else "."))
    if u.modes:
        rep.table("uncertainty_modes", u.to_frame(), "Per paired mode: frequency error against the 95 % half-width "
                  "of the predicted frequency from the measurement noise (explained: |error| within it; share "
                  "explained: half-width / |error|, at most 1)")
        w = u.worst()
        rep.text(f"{sum(m['explained'] for m in u.modes)} of {len(u.modes)} paired modes have their frequency error "
                 f"within the measurement uncertainty. Worst: mode {w['tag']}, error {w['error_percent']:+.2f} %, "
                 f"95 % half-width {w['half_width_percent'] or float('nan'):.3f} %: the uncertainty explains "
                 f"{w['share_explained'] or 0:.0%} of it.")
    rep.table("uncertainty_shares", u.share_frame(), "Path shares with their 95 % intervals from the measurement noise")
    if u.mc is not None:
        a, r, f = u.mc["agreement"], u.mc["robust_agreement"], u.mc["force_agreement"]
        rep.text(f"Monte Carlo ({s['n_samples']} samples, seed {s['seed']}, {s['where']}, {u.mc['seconds']:.1f} s) "
                 f"against the first order, |sigma_MC / sigma_lin - 1| on the {a['n']} predicted values with SNR > 10: "
                 f"median {a['median']:.1%}, 95th percentile {a['p95']:.1%}, max {a['max']:.1%} (outlier-resistant "
                 f"std: max {r['max']:.1%}); bearing forces: median {f['median']:.1%}, max {f['max']:.1%}. Test values "
                 f"inside the Monte Carlo band: {u.mc['coverage']['fraction'] or float('nan'):.1%}.",
                 "note" if a["p95"] <= 0.1 else "warn")
