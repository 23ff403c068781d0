"""The validation report of a job: figures, tables and the JSON summary.

:func:`build_report` turns the results gathered by :func:`hybridfbsm.jobs.run_job`
into a :class:`hybridfbsm.report.Report`; it computes nothing expensive.
"""
from __future__ import annotations

import platform
import string

import numpy as np
import pandas as pd
import scipy

from . import plots
from .correlate import mac, pair_frequencies, pair_modes, paired_table
from .dofs import Dof
from .errors import DofMismatchError
from .report import Report


def _tags(n: int) -> list[str]:
    letters = string.ascii_lowercase
    return [letters[i] if i < 26 else letters[i // 26 - 1] + letters[i % 26] for i in range(n)]


def _inputs_section(rep: Report, ctx: dict):
    job, inp, st = ctx["job"], ctx["inputs"], ctx["setup"]
    rep.heading("What went in")
    rows = [{"role": k, "file": str(p), "sha256": ctx["hashes"][k][:16] + "..."} for k, p in inp.files.items()]
    rep.table("inputs", pd.DataFrame(rows), "Input files and their SHA-256 hashes")
    cons = []
    for c in st.connectors:
        z = c.impedance(np.array([inp.freq[0]]))[0]
        k = z.real if z.ndim == 1 else np.diag(z).real
        for d, kk, a, b in zip(st.interface_rows[c.name], k, c.dofs_a, c.dofs_b):
            cons.append({"bearing": c.name, "direction (shaft frame)": d, "stiffness_N_per_m": kk,
                         "hull DOF": a.full_label, "shaft DOF": b.full_label})
    rep.table("connectors", pd.DataFrame(cons), "Bearing connectors (nominal stiffness of the shaft configuration)")
    rep.text(f"Band {inp.freq[0]:g}-{inp.freq[-1]:g} Hz, {len(inp.freq)} lines; result kind "
             f"{ctx['pred'].frf.kind}. hybridfbsm {ctx['version']}, numpy {np.__version__}, scipy "
             f"{scipy.__version__}, Python {platform.python_version()}. Job: {job.path}.", "note")


def _vp_section(rep: Report, ctx: dict):
    vp = ctx["setup"].vp_result
    rows = []
    for name in vp.sensor:
        rows.append({"virtual point": name, "sensor consistency (mean)": vp.sensor[name].mean,
                     "sensor consistency (min)": float(np.min(vp.sensor[name].overall)),
                     "impact consistency (mean)": vp.impact[name].mean if name in vp.impact else np.nan})
    rep.heading("Virtual points at the bearing seats")
    rep.table("virtual_points", pd.DataFrame(rows),
              "Share of the measured seat channels explained by rigid seat motion (1 = perfectly rigid)")


def _substructure_section(rep: Report, ctx: dict):
    st, inp = ctx["setup"], ctx["inputs"]
    freq = inp.freq
    w2 = (2 * np.pi * freq) ** 2
    curves = []
    hull = st.assembly.subs["hull"]
    for c in st.connectors:
        d = c.dofs_a[0]
        y = hull.receptance(freq, None, [d], [d])[:, 0, 0]
        curves.append((f"hull seat {d.full_label} (measured, VP)", freq, w2 * y))
    shaft = st.assembly.subs["shaft"]
    for lab in ("shaft/1:+X", "shaft/1:+Y"):
        d = Dof.parse(lab)
        y = shaft.receptance(freq, None, [d], [d])[:, 0, 0]
        curves.append((f"shaft {lab} (model, free)", freq, w2 * y))
    rep.heading("Substructure FRFs")
    rep.figure("substructures", plots.plot_frf_magnitudes(curves, title="Driving-point accelerance of the substructures",
                                                          ylabel="|A| ((m/s^2)/N)"),
               "Hull: measured FRFs reduced to the bearing-seat virtual points (global frame); shaft: FE model "
               "with free bearings.")


def _ylabel(frf) -> str:
    return f"|H| ({frf.unit_label})"


def _coupled_section(rep: Report, ctx: dict, peaks_fn, shapes_fn) -> dict:
    inp, pred = ctx["inputs"], ctx["pred"].frf
    test = inp.test_frf
    settings = ctx["job"].table("peaks")
    p_pred = peaks_fn(pred, settings)
    out = {"predicted_peaks_hz": p_pred.frequency_hz.tolist()}
    rep.heading("Coupled prediction against the test of the assembly")
    p_test = peaks_fn(test, settings)
    out["test_peaks_hz"] = p_test.frequency_hz.tolist()
    names = ctx["input_names"]
    for j, d_in in enumerate(test.inputs):
        name = names.get(ctx["setup"].test_inputs[j].label, d_in.label)
        for o_label in _show_outputs(test, ctx["setup"].test_outputs, d_in):
            io = test.outputs.labels.index(o_label)
            curves = [("test", test.freq, test.data[:, io, j]), ("hybrid FBS prediction", pred.freq, pred.data[:, io, j])]
            tags = list(zip(p_pred.frequency_hz, _tags(len(p_pred))))
            fig = plots.plot_frf_magnitudes(curves, title=f"{name} excitation ({d_in.label}) -> {o_label}",
                                            ylabel=_ylabel(pred), peaks=tags)
            rep.figure(f"coupled_{name}_{o_label.replace(':', '_').replace('+', 'p').replace('-', 'm')}", fig,
                       "Peak tags mark the predicted peaks (table below).")
        _bearing_responses(rep, ctx, test, pred, j, d_in, name)
    pf = pair_frequencies(p_test.frequency_hz, p_pred.frequency_hz,
                          freq_window=float(settings.get("freq_window", 0.1)))
    table = paired_table(p_test.frequency_hz, p_test.damping, p_pred.frequency_hz, pf, tags=_tags(len(p_test)))
    rep.table("peak_pairs", table, "FRF peaks of the test paired with predicted peaks by frequency "
              "(error % = 100 (model - test) / test)")
    out["frf_peak_pairs"] = table.to_dict(orient="records")
    out.update(_modal_section(rep, ctx, pred, p_pred, shapes_fn, settings))
    return out


def _bearing_responses(rep: Report, ctx: dict, test, pred, j: int, d_in, name: str):
    """Test and prediction at the shaft node of each bearing, side by side, in the input's direction."""
    import matplotlib.pyplot as plt

    nodes = [(c.name, c.dofs_b[0].node) for c in ctx["setup"].connectors]
    labels = test.outputs.labels
    shown = [(n, f"{node}:{d_in.direction}") for n, node in nodes if f"{node}:{d_in.direction}" in labels]
    if not shown:
        return
    fig, axes = plt.subplots(1, len(shown), figsize=(4.0 * len(shown), 3.4), sharey=True, layout="constrained")
    for ax, (bearing, label) in zip(np.atleast_1d(axes), shown):
        io = labels.index(label)
        plots.plot_frf_magnitudes([("test", test.freq, test.data[:, io, j]),
                                   ("prediction", pred.freq, pred.data[:, io, j])],
                                  title=f"{bearing} ({label})", ylabel=_ylabel(pred), ax=ax)
    fig.suptitle(f"{name} excitation at the propeller ({d_in.label}): response at the bearings", fontsize=10)
    rep.figure(f"bearings_{name}", fig, "Shaft-side response at each bearing node, in the excitation's direction.")


def _show_outputs(test, test_outputs, d_in) -> list[str]:
    """Collocated output and the middle hull output, when present.

    ``test_outputs`` are the global DOFs of ``test.outputs`` (same order);
    their group says which channels are on the hull.
    """
    labels = test.outputs.labels
    picks = [d_in.label] if d_in.label in labels else []
    hull = [d.label for d, g in zip(test.outputs, test_outputs) if g.group == "hull"]
    if hull:
        picks.append(hull[len(hull) // 2])
    return picks


def _modal_section(rep: Report, ctx: dict, pred, p_pred, shapes_fn, settings) -> dict:
    modal = ctx["inputs"].test_modal
    if modal is None or len(p_pred) == 0:
        return {}
    keep = (modal.freq_hz >= pred.freq[0]) & (modal.freq_hz <= pred.freq[-1])
    if not keep.any():
        rep.text(f"No mode of the modal fit {ctx['inputs'].files['test_modal']} lies in the band "
                 f"{pred.freq[0]:g}-{pred.freq[-1]:g} Hz: no mode pairing.", "warn")
        return {"n_test_modes": 0, "n_paired": 0}
    modal = modal.select(np.flatnonzero(keep))
    phi_t = _test_shapes(modal, ctx["inputs"])
    phi_m = shapes_fn(pred, p_pred.frequency_hz)
    m = mac(phi_t, phi_m)
    pairs = pair_modes(modal.freq_hz, phi_t, p_pred.frequency_hz, phi_m,
                       mac_min=float(settings.get("mac_min", 0.6)), freq_window=float(settings.get("freq_window", 0.1)))
    tags = _tags(modal.n_modes)
    table = paired_table(modal.freq_hz, modal.damping, p_pred.frequency_hz, pairs, m, tags=tags)
    rep.table("paired_modes", table,
              "Test modes (experimental modal fit) paired one-to-one with predicted peaks by MAC within the "
              "frequency window; model shapes are the first singular vector of the predicted FRFs at the peak")
    rep.figure("mac", plots.plot_mac(m, [f"{t} {f:.1f}" for t, f in zip(tags, modal.freq_hz)],
                                     [f"{f:.1f}" for f in p_pred.frequency_hz], title="MAC: test modes vs prediction"))
    err = np.abs(table["error_percent"].to_numpy(float)) if len(table) else np.array([])
    rep.text(f"{len(pairs)} of {modal.n_modes} test modes in the band pair with a predicted peak; "
             f"largest |frequency error| {err.max() if len(err) else float('nan'):.2f} %, mean MAC of the pairs "
             f"{table['mac'].mean() if len(table) else float('nan'):.3f}.")
    return {"paired_modes": table.to_dict(orient="records"), "n_test_modes": int(modal.n_modes),
            "n_paired": int(len(pairs)), "max_abs_error_percent": float(err.max()) if len(err) else None}


def _test_shapes(modal, inp) -> np.ndarray:
    """Test mode shapes on the rows (and signs) of the test FRF outputs, (n_out, n_modes)."""
    try:
        idx, sign = modal.dofs.locate(inp.test_frf.outputs)
    except DofMismatchError as exc:
        raise DofMismatchError(f"{inp.files['test_modal']}: the modal fit lacks a DOF of the test FRFs "
                               f"{inp.files['test']}: {exc}") from None
    return modal.shapes[idx] * sign[:, None]


def _bearing_section(rep: Report, ctx: dict) -> dict:
    forces = ctx["forces"]
    freq = ctx["inputs"].freq
    names = ctx["input_names"]
    rep.heading("Load paths through the bearings")
    rows, out = [], {}
    for j, d_in in enumerate(ctx["setup"].test_inputs):
        name = names.get(d_in.label, d_in.label)
        curves = [(k, freq, v[:, j]) for k, v in forces.items()]
        rep.figure(f"bearing_forces_{name}", plots.plot_frf_magnitudes(
            curves, title=f"Bearing forces per unit {name} force at the propeller ({d_in.label})",
            ylabel="|F_bearing / F_in| (-)"), "Force through each bearing direction, k (u_hull - u_shaft).")
        rms = {k: float(np.sqrt(np.mean(np.abs(v[:, j]) ** 2))) for k, v in forces.items()}
        total = sum(rms.values())
        for k, v in rms.items():
            rows.append({"excitation": name, "bearing:direction": k, "rms_force_ratio": v, "share": v / total})
        out[name] = max(rms, key=rms.get)
    rep.table("bearing_paths", pd.DataFrame(rows), "RMS over the band of the bearing force per unit input force, "
              "and each path's share")
    rep.text("Dominant path: " + "; ".join(f"{k} excitation -> {v}" for k, v in out.items()) + ".")
    return {"dominant_path": out}


def _sweep_section(rep: Report, ctx: dict) -> dict:
    out = {}
    if not ctx["sweeps"]:
        return out
    rep.heading("Bearing stiffness sweeps")
    for k, sw in enumerate(ctx["sweeps"]):
        vals = sw["values"]
        name = f"sweep_{k + 1}_{sw['bearing']}"  # two sweeps may vary one bearing
        tracks = [t for t in sw["tracks"] if np.isfinite(t).sum() >= 0.6 * len(vals)]
        labelled = [(f"{np.nanmedian(t):.0f} Hz", t) for t in tracks]
        rep.figure(name, plots.plot_peak_tracks(
            vals, labelled, xlabel=f"{sw['bearing']} {'/'.join(sw['directions'])} stiffness (N/m)",
            title=f"{sw['name']}: peaks of the {sw['input']} response"), "Each line follows one peak over the sweep.")
        rows = []
        for t in tracks:
            lo, hi = t[np.isfinite(t)][[0, -1]]
            rows.append({"track_start_hz": lo, "track_end_hz": hi, "shift_percent": 100 * (hi - lo) / lo,
                         **{f"f_at_{v:.0e}": f for v, f in zip(vals, t) if _decade(v)}})
        table = pd.DataFrame(rows).sort_values("track_start_hz") if rows else pd.DataFrame()
        rep.table(name, table, f"Peak tracks against {sw['bearing']} stiffness "
                  f"({vals[0]:.0e}-{vals[-1]:.0e} N/m)")
        if len(table):
            big = table.loc[table["shift_percent"].abs().idxmax()]
            rep.text(f"{sw['name']}: the most sensitive peak moves from {big.track_start_hz:.1f} to "
                     f"{big.track_end_hz:.1f} Hz ({big.shift_percent:+.0f} %); the median shift of all tracks is "
                     f"{table['shift_percent'].abs().median():.1f} %.")
        else:
            rep.text(f"{sw['name']}: no peak could be followed over 60 % of the swept values.", "warn")
        _sweep_condition(rep, sw)
        out[sw["name"]] = table.to_dict(orient="records")
    return {"sweeps": out, "sweep_condition": {sw["name"]: {f"{v:.3g}": c for v, (c, _) in sw["condition"].items()}
                                               for sw in ctx["sweeps"]}}


def _sweep_condition(rep: Report, sw: dict):
    """Interface conditioning at the extreme values of a sweep, with any warnings."""
    parts = [f"{c:.3g} at {v:.3g} N/m" for v, (c, _) in sw["condition"].items()]
    msgs = [m for _, (_, ms) in sw["condition"].items() for m in ms]
    rep.text(f"{sw['name']}: largest interface condition number " + ", ".join(parts) + "."
             + (" " + "; ".join(msgs) if msgs else ""), "warn" if msgs else "note")


def _decade(v: float) -> bool:
    """True for a stiffness that is a power of ten (to round-off)."""
    return bool(np.isclose(np.log10(v), np.round(np.log10(v)), rtol=0.0, atol=1e-9))


def _condition_section(rep: Report, ctx: dict) -> dict:
    pred = ctx["pred"]
    rep.heading("Interface conditioning")
    if pred.cond is not None:
        rep.figure("condition", plots.plot_condition(pred.freq, pred.cond, threshold=1e8))
    msgs = ctx["cond_messages"]
    rep.text("; ".join(msgs) if msgs else "No line exceeded the condition-number threshold (1e8).",
             "warn" if msgs else "note")
    return {"max_condition_number": float(np.nanmax(pred.cond)) if pred.cond is not None else None,
            "condition_warnings": msgs}


def build_report(ctx: dict, peaks_fn, shapes_fn) -> Report:
    """Assemble the report of a job run from its results (see ``run_job``)."""
    rep = Report(ctx["job"].spec.get("title", "hybridfbsm validation report"))
    summary = {"job": str(ctx["job"].path), "version": ctx["version"], "hashes": ctx["hashes"],
               "band_hz": [float(ctx["inputs"].freq[0]), float(ctx["inputs"].freq[-1])]}
    _inputs_section(rep, ctx)
    _vp_section(rep, ctx)
    _substructure_section(rep, ctx)
    summary.update(_coupled_section(rep, ctx, peaks_fn, shapes_fn))
    summary.update(_bearing_section(rep, ctx))
    summary.update(_sweep_section(rep, ctx))
    summary.update(_condition_section(rep, ctx))
    rep.summary = summary
    return rep
