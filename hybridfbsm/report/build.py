"""The sections of a job's validation report, drawn from a :class:`~hybridfbsm.results.JobResult`.

:func:`build_report` turns the stage results into a
:class:`hybridfbsm.report.Report` (figures, tables, text); it computes
nothing but a few driving-point curves for display, and the summary comes
from :meth:`JobResult.summary`.
"""
from __future__ import annotations

import platform

import numpy as np

from . import plots
from .report import Report
from .results import JobResult, draw_sweep, is_decade

_decade = is_decade  # the name earlier code and tests use


def _inputs_section(rep: Report, res: JobResult):
    import pandas as pd
    import scipy

    inp = res.inputs
    rep.heading("What went in")
    rows = [{"role": "job", "file": str(res.job.path), "sha256": inp.job_sha256[:16] + "..."}]
    rows += [{"role": k, "file": str(p), "sha256": inp.hashes[k][:16] + "..."} for k, p in inp.files.items()]
    speed = res.job.table("shaft").get("speed_rpm")
    rows.append({"role": "shaft speed", "file": "not given ([shaft] speed_rpm)" if speed is None else
                 f"{speed:g} rpm ([shaft] speed_rpm)", "sha256": ""})
    rep.table("inputs", pd.DataFrame(rows), "Input files and their SHA-256 hashes (in full in summary.json); the "
              "shaft speed picks the coefficients of bearing tables against speed")
    rep.table("connectors", res.setup.connector_frame(inp.freq[0]),
              "Bearing connectors (nominal stiffness of the shaft configuration)")
    rep.text(f"Band {inp.freq[0]:g}-{inp.freq[-1]:g} Hz, {len(inp.freq)} lines; result kind "
             f"{res.prediction.frf.kind}. hybridfbsm {res.version}, numpy {np.__version__}, scipy "
             f"{scipy.__version__}, Python {platform.python_version()}. Job: {res.job.path}.", "note")


def _vp_section(rep: Report, res: JobResult):
    rep.heading("Virtual points at the bearing seats")
    rep.table("virtual_points", res.setup.vp_frame(),
              "Share of the measured seat channels explained by rigid seat motion (1 = perfectly rigid)")


def _substructure_section(rep: Report, res: JobResult):
    st, freq = res.setup, res.inputs.freq
    w2 = (2 * np.pi * freq) ** 2
    curves = []
    hull = st.assembly.subs["hull"]
    for c in st.connectors:
        d = c.dofs_a[0]
        y = hull.receptance(freq, None, [d], [d])[:, 0, 0]
        curves.append((f"hull seat {d.full_label} (measured, VP)", freq, w2 * y))
    shaft = st.assembly.subs["shaft"]
    for d in _shaft_driving_points(st):
        y = shaft.receptance(freq, None, [d], [d])[:, 0, 0]
        curves.append((f"shaft {d.full_label} (model, free)", freq, w2 * y))
    rep.heading("Substructure FRFs")
    rep.figure("substructures", plots.plot_frf_magnitudes, "Hull: measured FRFs reduced to the bearing-seat virtual "
               "points (global frame); shaft: FE model with free bearings.", curves,
               title="Driving-point accelerance of the substructures", ylabel="|A| ((m/s^2)/N)")


def _shaft_driving_points(st) -> list:
    """The shaft's driving points to show: the prediction's shaft inputs, else each bearing's first shaft DOF."""
    dofs = [d for d in st.test_inputs if d.group == "shaft"]
    if not dofs:
        dofs = [c.dofs_b[0] for c in st.connectors if c.dofs_b and c.dofs_b[0].group == "shaft"]
    return list(dict.fromkeys(dofs))[:4]


def _ylabel(frf) -> str:
    return f"|H| ({frf.unit_label})"


def _file_label(label: str) -> str:
    return label.replace(":", "_").replace("+", "p").replace("-", "m").replace(" ", "_")


def _coupled_section(rep: Report, res: JobResult):
    test, pred = res.inputs.test_frf, res.prediction.frf
    rep.heading("Coupled prediction against the test of the assembly")
    names = res.input_names
    marks = _mode_marks(res.modes.predicted.frequency_hz, res.modes.predicted_tags) if res.modes is not None else []
    for j, d_in in enumerate(test.inputs):
        name = names[res.setup.test_inputs[j].label]
        for o_label in _show_outputs(test, res.setup.test_outputs, d_in):
            io = test.outputs.labels.index(o_label)
            curves = [("test", test.freq, test.data[:, io, j]),
                      ("hybrid FBS prediction", pred.freq, pred.data[:, io, j])]
            rep.figure(f"coupled_{name}_{_file_label(o_label)}", plots.plot_frf_magnitudes,
                       "P<k> marks the identified predicted modes (tables below; test modes are T<k>).", curves,
                       title=f"{name} excitation ({d_in.label}) -> {o_label}", ylabel=_ylabel(pred), peaks=marks)
        _bearing_responses(rep, res, j, d_in, name)
    cor = res.correlation
    rep.table("peak_pairs", cor.frf_frame(), "FRF peaks of the test paired with predicted peaks by frequency "
              "(error % = 100 (model - test) / test); tag / model_tag: the identified test (T<k>) / predicted "
              "(P<k>) mode within 1 % of the peak")
    _modal_section(rep, res)


def _mode_marks(freq_hz, tags, close: float = 0.01) -> list[tuple[float, str]]:
    """Figure marks of modes: one per group of close modes ("P1-P3" at their mean frequency)."""
    from .correlate import close_groups

    marks = []
    for g in close_groups(freq_hz, close) if len(freq_hz) else []:
        label = tags[g[0]] if len(g) == 1 else f"{tags[g[0]]}-{tags[g[-1]]}" if g == list(range(g[0], g[-1] + 1)) \
            else ",".join(tags[k] for k in g)
        marks.append((float(np.mean(np.asarray(freq_hz)[g])), label))
    return marks


def _bearing_responses(rep: Report, res: JobResult, j: int, d_in, name: str):
    """Test and prediction at the shaft node of each bearing, side by side, in the input's direction."""
    test, pred = res.inputs.test_frf, res.prediction.frf
    nodes = [(c.name, c.dofs_b[0].node) for c in res.setup.connectors]
    labels = test.outputs.labels
    shown = [(n, f"{node}:{d_in.direction}") for n, node in nodes if f"{node}:{d_in.direction}" in labels]
    if not shown:
        return
    panels = []
    for bearing, label in shown:
        io = labels.index(label)
        panels.append((f"{bearing} ({label})", [("test", test.freq, test.data[:, io, j]),
                                                ("prediction", pred.freq, pred.data[:, io, j])]))
    rep.figure(f"bearings_{name}", plots.plot_frf_panels,
               "Shaft-side response at each bearing node, in the excitation's direction.", panels,
               suptitle=f"{name} excitation at the propeller ({d_in.label}): response at the bearings",
               ylabel=_ylabel(pred))


def _show_outputs(test, test_outputs, d_in) -> list[str]:
    """Collocated output and the middle hull output, when present.

    ``test_outputs`` are the global DOFs of ``test.outputs`` (same order);
    their group says which channels are on the hull.
    """
    labels = test.outputs.labels
    picks = [d_in.label] if d_in.label in labels else []
    hull = [d.label for d, g in zip(test.outputs, test_outputs, strict=True) if g.group == "hull"]
    if hull:
        picks.append(hull[len(hull) // 2])
    return picks


def _modal_section(rep: Report, res: JobResult):
    cor, modes = res.correlation, res.modes
    if modes is None:
        return
    rep.heading("Identified modes: test against prediction")
    rep.text(f"Modes identified (pLSCF, automatic selection, LSFD; docs/modal_id.md) in {modes.band[0]:g}-"
             f"{modes.band[1]:g} Hz from the test FRFs (T<k>, {modes.weighting} weighting) and from the predicted "
             f"FRFs at the test's outputs (P<k>), with references "
             f"{', '.join(d.label for d in modes.predicted.inputs)}.", "note")
    for which, est, who in (("test", modes.test, "test FRFs"), ("predicted", modes.predicted, "predicted FRFs")):
        rep.figure(f"stabilisation_{which}", plots.plot_stabilisation, "Poles per model order, by stability "
                   "label; selected modes as vertical lines.", est.diagram, title=f"Stabilisation diagram: {who}")
    table = modes.to_frame()
    rep.table("identified_modes", table, "Identified modes: frequency, damping ratio, MPC (1 = real mode), MPD; "
              "found_by: the automatic selection, or a peak without a mode looked at again (docs/modal_id.md)")
    weak = [(who, w) for who, est in (("test", modes.test), ("prediction", modes.predicted))
            for w in est.extra.get("weak_poles", [])]
    if weak:
        rep.text("Weak poles set aside (not modes): " + "; ".join(
            f"{who} {w['frequency_hz']:.2f} Hz ({w['reason']})" for who, w in weak) + ".", "note")
    if cor.note:
        rep.text(cor.note, "warn")
    if cor.mode_pairs is None:
        return
    pairs = cor.to_frame()
    rep.table("paired_modes", pairs, "Identified test modes paired one-to-one with identified predicted modes "
              "within the frequency window, over the whole band (the most pairs, then the best shapes); "
              "subspace_mac is the shape score a pair was admitted with: the MAC for isolated modes, for close "
              "modes (within the [modal] close gap) cos^2 of the angle to the other side's close-mode span; mac is "
              "the single-vector MAC")
    rep.figure("mac", plots.plot_mac, "", cor.mac, *cor.mac_labels(), title="MAC: identified test vs predicted modes")
    rows, cols = cor.mac_labels()
    rep.figure("automac_test", plots.plot_mac, "", cor.automac_test, rows, rows, title="AutoMAC: test modes")
    rep.figure("automac_predicted", plots.plot_mac, "", cor.automac_predicted, cols, cols,
               title="AutoMAC: predicted modes")
    err = cor.errors()
    unpaired = [t for t in modes.test_tags if t not in set(pairs["tag"])]
    rep.text(f"{len(cor.mode_pairs)} of {modes.test.n_modes} identified test modes pair with an identified predicted "
             f"mode; largest |frequency error| {err.max() if len(err) else float('nan'):.2f} %, smallest subspace "
             f"MAC {pairs['subspace_mac'].min() if len(pairs) else float('nan'):.3f}"
             + (f"; unpaired: {', '.join(unpaired)}." if unpaired else "."), "warn" if unpaired else "")
    if cor.unpaired:
        import pandas as pd

        rep.table("unpaired_modes", pd.DataFrame(cor.unpaired), "Identified modes left unpaired and why: no "
                  "partner in the frequency window, MAC below threshold (the shapes say another mode), or claimed "
                  "by a closer partner (the candidate went to another mode)")
    files = cor.file_frame()
    if files is not None:
        rep.table("modal_file_vs_test", files, "Modes of the job's modal file (F<k>) paired with the identified "
                  "test modes (T<k>)")


def _bearing_section(rep: Report, res: JobResult):
    lp = res.load_paths
    rep.heading("Load paths through the bearings")
    for j, d_in in enumerate(res.setup.test_inputs):
        name = lp.inputs[j]
        curves = [(k, lp.freq, v[:, j]) for k, v in lp.forces.items()]
        rep.figure(f"bearing_forces_{name}", plots.plot_frf_magnitudes,
                   "Force through each bearing direction, k (u_hull - u_shaft).", curves,
                   title=f"Bearing forces per unit {name} force at the propeller ({d_in.label})",
                   ylabel="|F_bearing / F_in| (-)")
    rep.table("bearing_paths", lp.to_frame(), "RMS over the band of the bearing force per unit input force, "
              "and each path's share")
    rep.text("Dominant path: " + "; ".join(f"{k} excitation -> {v}" for k, v in lp.dominant().items()) + ".")


def _sweep_section(rep: Report, res: JobResult):
    if not res.sweeps:
        return
    rep.heading("Bearing stiffness sweeps")
    for k, sw in enumerate(res.sweeps):
        vals = sw.values
        name = f"sweep_{k + 1}_{sw.bearing}"  # two sweeps may vary one bearing
        labelled = [(f"{np.nanmedian(t.freq_hz):.0f} Hz", t.freq_hz) for t in sw.followed()]
        rep.figure(name, draw_sweep, "Each line follows one peak over the sweep; grey dots are every peak at "
                   "every value.", vals, labelled, sw.peaks,
                   xlabel=f"{sw.bearing} {'/'.join(sw.directions)} stiffness (N/m)",
                   title=f"{sw.name}: peaks of the {sw.input} response")
        table = sw.to_frame()
        rep.table(name, table, f"Peak tracks against {sw.bearing} stiffness ({vals[0]:.0e}-{vals[-1]:.0e} N/m)")
        rep.table(f"{name}_peaks", sw.peaks_frame(), "Every peak at every swept value", float_format="{:.5g}",
                  inline=False)
        if len(table):
            big = table.loc[table["shift_percent"].abs().idxmax()]
            rep.text(f"{sw.name}: the most sensitive peak moves from {big.track_start_hz:.1f} to "
                     f"{big.track_end_hz:.1f} Hz ({big.shift_percent:+.0f} %); the median shift of all tracks is "
                     f"{table['shift_percent'].abs().median():.1f} %.")
        else:
            rep.text(f"{sw.name}: no peak could be followed over 60 % of the swept range; every peak at every "
                     f"value is in tables/{name}_peaks.csv.", "warn")
        _sweep_condition(rep, sw)


def _sweep_condition(rep: Report, sw):
    """Interface conditioning at the extreme values of a sweep, with any warnings."""
    parts = [f"{c:.3g} at {v:.3g} N/m" for v, (c, _) in sw.condition.items()]
    msgs = [m for _, (_, ms) in sw.condition.items() for m in ms]
    rep.text(f"{sw.name}: largest interface condition number " + ", ".join(parts) + "."
             + (" " + "; ".join(msgs) if msgs else ""), "warn" if msgs else "note")


def _condition_section(rep: Report, res: JobResult):
    pred = res.prediction.result
    rep.heading("Interface conditioning")
    if pred.cond is not None:
        rep.figure("condition", plots.plot_condition, "", pred.freq, pred.cond, threshold=1e8)
    msgs = res.prediction.cond_messages
    rep.text("; ".join(msgs) if msgs else "No line exceeded the condition-number threshold (1e8).",
             "warn" if msgs else "note")


def vp_reliability_section(rep: Report, res: JobResult):
    """Per seat: the reliability of the virtual-point DOFs (table + figure) and the flagged connector rows."""
    rel = res.reliability
    if rel is None:
        return
    rep.heading("Reliability of the virtual-point DOFs")
    rep.table("vp_reliability", rel.to_frame(),
              f"Per seat and DOF: median noise-to-signal ratio over the band (noise from the coherence, else the "
              f"rigid-fit residual), non-reciprocity of the driving-point block (0 = reciprocal), and whether a "
              f"connector row uses a DOF above the threshold {rel.threshold:g}")
    for seat in rel.seats:
        rep.figure(f"vp_reliability_{_file_label(seat)}", rel.plot(seat),
                   f"{seat}: noise-to-signal ratio per virtual-point DOF (dashed: rotations); dotted line: "
                   "the threshold")
    for f in rel.flagged:
        rep.text(f"Connector {f['connector']} row {f['row']} uses {f['dof']} of {f['seat']}: noise-to-signal "
                 f"{f['nsr']:.3g} > {rel.threshold:g}. Its coupled terms are mostly noise.", "warn")
    for note in rel.notes:
        rep.text(note, "note")


def export_section(rep: Report, res: JobResult):
    """The exported prediction files (written into the report folder)."""
    ex = res.export
    if ex is None:
        return
    rep.heading("Exported prediction")
    rep.text(f"predicted.uff (UFF 151/164/2411/58) and predicted.h5 hold the coupled {ex.predicted.kind} at "
             f"{len(ex.predicted.outputs)} outputs x {len(ex.predicted.inputs)} inputs; bearing_forces.csv the "
             f"{len(ex.forces)} bearing-row forces per unit input force.", "note")
    u = res.uncertainty
    if u is not None:
        rep.text("predicted.h5 also holds the first-order bands per value: std (standard deviation of the complex "
                 "value), lower_95 and upper_95 (the 95 % band on its magnitude), NaN where there is no band "
                 "(docs/formats.md); mode_frequency_bands.csv and peak_frequency_bands.csv give the 95 % "
                 "frequency bands per paired mode and per predicted peak.", "note")
    rep.attach("export", lambda folder: ex.write(folder, u))


def _uncertainty_section(rep: Report, res: JobResult):
    """Bands from the hull FRFs' measurement noise: figures, noise-dominated values, coverage, modes, shares."""
    u = res.uncertainty
    if u is None:
        return
    from .results_uncertainty import plot_band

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


def _identify_section(rep: Report, res: JobResult):
    """Bearing identification: estimates, verdicts, convergence and before/after FRFs (docs/bearing_id.md)."""
    idn = res.identify
    if idn is None:
        return
    from .bearing_id.result import plot_history

    rep.heading("Bearing identification")
    for msg in idn.warnings:
        rep.text(msg, "warn")
    from .bearing_id.result import ci95_method

    method = ci95_method(idn.settings, idn.instrument, idn.model_form)
    rep.table("identified", idn.to_frame(), "Estimated bearing stiffnesses (N/m), factor on the nominal and 95 % "
              f"interval: {method}. sd_log_* split the standard deviation of log(k) into the residual, instrument "
              "and model-form (shaft tolerance) parts. Directions the test cannot see have no value and "
              "a reason.")
    for k, f in enumerate(idn.fits):
        rep.text(f"{f.band_hz[0]:g}-{f.band_hz[1]:g} Hz: {'converged' if f.converged else 'NOT converged'} "
                 f"({f.message}) after {len(f.history)} evaluations in {f.rounds} round(s); RMS weighted log misfit "
                 f"{f.rms_nominal:.3g} (nominal) -> {f.rms_final:.3g} (identified) over {f.n_points} residuals.")
        if len(f.labels):
            import pandas as pd

            rep.table(f"identify_correlation_{k}", pd.DataFrame(f.correlation, index=f.labels, columns=f.labels),
                      "Correlation of the estimates", float_format="{:.3f}")
        panels = idn.comparison_panels(k)
        if panels:
            rep.figure(f"identify_frfs_{k}", plots.plot_frf_panels, "Test, nominal prediction and prediction with "
                       "the identified bearings, at the pairs the identification improved most.", panels,
                       suptitle="Before / after bearing identification", ylabel=_ylabel(f.predicted_updated))
    rep.figure("identify_history", plot_history, "Misfit at each evaluation (every round).", idn.histories())
    rep.table("identify_pairs", idn.pair_frame(), "RMS log misfit per test pair used, nominal and identified")
    if idn.pairs_left_out:
        rep.text(f"{len(idn.pairs_left_out)} test pairs left out: their median |log(prediction / test)| at the "
                 f"nominal exceeds {idn.settings['max_pair_misfit']:g} (cross-plane channels the nominal model "
                 "cannot represent): " + ", ".join(f"{o}/{i} ({m:g})" for o, i, m in idn.pairs_left_out) + ".", "note")


def _power_section(rep: Report, res: JobResult):
    from .pipeline.stages import power

    power.report_section(rep, res)


def _operate_section(rep: Report, res: JobResult):
    from .pipeline.stages import operate

    operate.report_section(rep, res)


def build_report(res: JobResult) -> Report:
    """The report of a job run from its stage results (see :func:`hybridfbsm.report.render`)."""
    rep = Report(res.job.spec.get("title", "hybridfbsm validation report"))
    _inputs_section(rep, res)
    _vp_section(rep, res)
    _substructure_section(rep, res)
    if res.inputs.test_frf is not None:
        _coupled_section(rep, res)
    else:
        rep.heading("Coupled prediction")
        rep.text("A prediction-only job, without a test: no comparison. Predicted peaks (Hz): "
                 + ", ".join(f"{f:.2f}" for f in res.peaks.predicted.frequency_hz) + ".")
    for note in res.setup.notes:
        rep.text(note, "warn")
    _bearing_section(rep, res)
    _power_section(rep, res)
    _sweep_section(rep, res)
    _condition_section(rep, res)
    vp_reliability_section(rep, res)
    export_section(rep, res)
    _uncertainty_section(rep, res)
    _identify_section(rep, res)
    if getattr(res, "tpa", None) is not None:
        from .pipeline.stages.tpa import report_section

        report_section(rep, res)
    if getattr(res, "campbell", None) is not None:
        from .pipeline.stages.campbell import report_section as campbell_section

        campbell_section(rep, res)
    _operate_section(rep, res)
    rep.summary = res.summary()
    return rep
