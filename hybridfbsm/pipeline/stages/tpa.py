"""Job stage ``tpa``: operational forces at the bearing seats by matrix inversion (``[tpa]``, docs/tpa.md).

The operational spectra (``[tpa] operational``) at the inversion channels,
the hull's measured FRFs from the seats' virtual points (impacts reduced to
the seat centres, sensors kept as measured) to those channels, and
:func:`hybridfbsm.tpa.invert` per line (a speed and an order). Then the
path contributions at the targets, the prediction of the indicator
channels (left out of the inversion), and the forward cross-check: the hub
forces that best explain the inverted forces through the coupled model's
load paths, and the bearing forces they give.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from hybridfbsm.dofs import Dof, DofTable
from hybridfbsm.errors import ConfigError, DofMismatchError, PoorlyPosedWarning
from hybridfbsm.importers import operational as opio
from hybridfbsm.pipeline.settings import TPA_KEYS
from hybridfbsm.tpa import Contributions, Inversion, band_rms, contributions, fit_sources, invert

KEYS = TPA_KEYS


@dataclass
class TPAResult:
    """Forces, contributions and checks of a ``[tpa]`` run (arrays are lines first: speed-major, then order).

    Attributes
    ----------
    data : OperationalData
        The operational file as read.
    rows : list of str
        Force rows, hull-frame seat DOFs ("91:+X"); ``row_names`` the bearing and shaft direction of each.
    channels, targets, indicators : list of str
        Inversion channels, target channels, indicator channels.
    inversion : Inversion
    targets_c, indicators_c : Contributions
    forward : dict
        ``hub`` (n_l, n_in) fitted hub forces, ``refit`` (n_l, n_r) their bearing forces, ``inputs`` names.
    """

    file: Path
    data: object
    rows: list
    row_names: list
    channels: list
    targets: list
    indicators: list
    inversion: Inversion
    targets_c: Contributions
    indicators_c: Contributions
    settings: dict
    forward: dict | None = None
    notes: list = field(default_factory=list)

    # ------------------------------------------------------------------ lines
    @property
    def speeds(self) -> np.ndarray:
        """Speed of each line (n_l,), rpm."""
        d = self.data
        return np.repeat(d.speeds_rpm, len(d.x))

    @property
    def x(self) -> np.ndarray:
        """Order (or frequency) of each line (n_l,)."""
        d = self.data
        return np.tile(d.x, len(d.speeds_rpm))

    @property
    def freq(self) -> np.ndarray:
        """Frequency of each line (n_l,), Hz."""
        return self.data.freq_hz.ravel()

    def line_names(self) -> list[str]:
        """"420 rpm, order 5 (35 Hz)" per line."""
        what = "order" if self.data.axis == "order" else "line"
        return [f"{s:g} rpm, {what} {x:g} ({f:.4g} Hz)" for s, x, f in zip(self.speeds, self.x, self.freq,
                                                                         strict=True)]

    def indicator_within(self) -> np.ndarray:
        """True per line and indicator where the measured value is inside the prediction's band."""
        c, k = self.indicators_c, self.settings["band_sigma"]
        var = self.indicators_c.variance + self._var(self.indicators)
        return np.abs(c.synthesis - c.measured) <= k * np.sqrt(var)

    def _var(self, chans) -> np.ndarray:
        d = self.data
        if d.variance is None:
            return np.zeros((len(self.freq), len(chans)))
        return d.sel(chans).variance.reshape(len(self.freq), len(chans))

    # ------------------------------------------------------------------ outputs
    def summary(self) -> dict:
        """``tpa`` block of summary.json."""
        inv = self.inversion
        F = inv.forces
        rms = band_rms(F)
        share = rms ** 2 / max((rms ** 2).sum(), 1e-300)
        top = {}
        rank = self.targets_c.ranking()
        for t, name in enumerate(self.targets):
            counts = np.bincount(rank[:, t, 0], minlength=len(self.rows))
            top[name] = self.rows[int(np.argmax(counts))]
        out = {"file": self.file.name, "lines": len(self.freq), "speeds_rpm": self.data.speeds_rpm.tolist(),
               "axis": self.data.axis, "x": self.data.x.tolist(), "rows": self.rows, "channels": len(self.channels),
               "targets": self.targets, "indicators": self.indicators,
               "regularisation": inv.method, "parameter_rule": inv.rule,
               "overdetermination_ratio": inv.ratio, "condition_max": float(inv.condition.max()),
               "condition_median": float(np.median(inv.condition)),
               "force_rms_N": dict(zip(self.rows, rms.tolist(), strict=True)),
               "force_share": dict(zip(self.rows, share.tolist(), strict=True)),
               "force_rms_std_N": dict(zip(self.rows, np.sqrt(inv.variance.mean(0)).tolist(), strict=True)),
               "synthesis_error_median": dict(zip(self.targets, np.median(self.targets_c.error, 0).tolist(),
                                                  strict=True)),
               "indicator_error_median": dict(zip(self.indicators, np.median(self.indicators_c.error, 0).tolist(),
                                                  strict=True)) if self.indicators else {},
               "indicator_within_band": float(self.indicator_within().mean()) if self.indicators else None,
               "dominant_path": top, "warnings": list(inv.warnings)}
        if self.forward is not None:
            out["forward_refit_error"] = dict(zip(self.rows, self.forward["error"].tolist(), strict=True))
        return {"tpa": out}

    def to_frame(self):
        """Contributions table: one row per line, target and path (``tables/tpa_contributions.csv``)."""
        import pandas as pd

        c = self.targets_c
        share, rank = c.share, np.argsort(np.argsort(-np.abs(c.paths), axis=-1), axis=-1) + 1
        recs = []
        for k, (s, x, f) in enumerate(zip(self.speeds, self.x, self.freq, strict=True)):
            for t, target in enumerate(self.targets):
                for r, row in enumerate(self.rows):
                    p = c.paths[k, t, r]
                    recs.append({"speed_rpm": s, self.data.axis: x, "freq_hz": f, "target": target, "path": row,
                                 "bearing": self.row_names[r], "re": p.real, "im": p.imag, "magnitude": abs(p),
                                 "share": share[k, t, r], "rank": int(rank[k, t, r]),
                                 "synthesis_magnitude": abs(c.synthesis[k, t]),
                                 "measured_magnitude": abs(c.measured[k, t]), "synthesis_error": c.error[k, t]})
        return pd.DataFrame(recs)

    def forces_frame(self):
        """Forces per line and row with their first-order standard deviation (and the forward refit)."""
        import pandas as pd

        inv = self.inversion
        recs = []
        for k, (s, x, f) in enumerate(zip(self.speeds, self.x, self.freq, strict=True)):
            for r, row in enumerate(self.rows):
                rec = {"speed_rpm": s, self.data.axis: x, "freq_hz": f, "row": row, "bearing": self.row_names[r],
                       "force_re_N": inv.forces[k, r].real, "force_im_N": inv.forces[k, r].imag,
                       "force_N": abs(inv.forces[k, r]), "std_frf_N": np.sqrt(inv.var_from_frf[k, r]),
                       "std_data_N": np.sqrt(inv.var_from_data[k, r]), "condition": inv.condition[k],
                       "parameter": inv.parameter[k]}
                if self.forward is not None:
                    rec["forward_N"] = abs(self.forward["refit"][k, r])
                recs.append(rec)
        return pd.DataFrame(recs)

    def plot(self, target: int | str = 0, ax=None):
        """Contribution plot of one target (see :func:`plot_contributions`)."""
        t = self.targets.index(target) if isinstance(target, str) else int(target)
        return plot_contributions(self._panel(t), ax=ax)

    def _panel(self, t: int) -> dict:
        c = self.targets_c
        n_s, n_x = len(self.data.speeds_rpm), len(self.data.x)
        return {"target": self.targets[t], "speeds": self.data.speeds_rpm, "x": self.data.x, "axis": self.data.axis,
                "rows": [f"{r} ({n})" for r, n in zip(self.rows, self.row_names, strict=True)],
                "parts": (np.abs(c.synthesis[:, t, None]) * c.share[:, t]).reshape(n_s, n_x, -1),
                "measured": np.abs(c.measured[:, t]).reshape(n_s, n_x),
                "synthesis": np.abs(c.synthesis[:, t]).reshape(n_s, n_x), "unit": "m/s^2"}


def plot_contributions(panel: dict, ax=None):
    """Stacked bars per speed, one panel per order: each path's part of the synthesised target magnitude.

    A bar's height is ``|sum of paths|``, split by each path's share of ``sum |c_r|^2``; black dots are the
    measured magnitude. Returns the figure.
    """
    from hybridfbsm import plots

    n_x = len(panel["x"])
    if ax is None:
        fig, axes = plots.new_figure((min(3.2 * n_x + 1.6, 14.0), 3.8), ncols=n_x,
                                     margins=dict(left=0.07, right=0.83, bottom=0.15, top=0.86, wspace=0.32))
    else:
        fig, axes = ax.figure, [ax]
    colours = [f"C{k}" for k in range(len(panel["rows"]))]
    s = panel["speeds"]
    width = 0.8 * (np.min(np.diff(s)) if len(s) > 1 else 1.0)
    for j, a in enumerate(axes[:n_x] if ax is None else axes):
        bottom = np.zeros(len(s))
        for r, name in enumerate(panel["rows"]):
            h = panel["parts"][:, j, r]
            a.bar(s, h, width, bottom=bottom, color=colours[r], label=name if j == 0 else None)
            bottom += h
        a.plot(s, panel["measured"][:, j], "o", color="k", ms=3.5, label="measured" if j == 0 else None)
        what = f"order {panel['x'][j]:g}" if panel["axis"] == "order" else f"{panel['x'][j]:g} Hz"
        plots._title(a, what)
        a.set_xlabel("shaft speed (rpm)")
        if j == 0:
            a.set_ylabel(f"|{panel['target']}| ({panel['unit']})")
    fig.suptitle(f"Path contributions to {panel['target']}", fontsize=11)
    if ax is None:
        fig.legend(loc="center right", fontsize=8, frameon=False)
    return fig


# ----------------------------------------------------------------------------- settings
def settings(job) -> dict:
    """The ``[tpa]`` table checked (``job.settings.tpa`` as a dict, parsed when the job was read); a
    ConfigError when the job has none."""
    if job.settings.tpa is None:
        raise ConfigError(f"{job.path}: the job has no [tpa] table (see docs/tpa.md)")
    return job.settings.tpa.as_dict()


# ----------------------------------------------------------------------------- the stage
def _rows(res) -> tuple[list[Dof], list[str]]:
    """Force rows: each connector's hull DOFs, in the hull file's frame (the virtual points' DOFs)."""
    R = res.inputs.hull_frame.rotation                 # columns: hull axes in the global frame
    rows, names = [], []
    for c in res.setup.connectors:
        for d, direction in zip(c.dofs_a, res.setup.interface_rows[c.name], strict=True):
            rot = d.axis >= 3
            col = R[d.axis % 3] * d.sign               # the global axis in hull coordinates
            k = int(np.argmax(np.abs(col)))
            rows.append(Dof(d.node, k + 3 * rot, int(np.sign(col[k]))))
            names.append(f"{c.name}:{direction}")
    return rows, names


def _frf_at_seats(res, cfg: dict):
    """Hull FRFs with the impacts reduced to the seat centres (outputs as measured), and their variance."""
    from hybridfbsm.interface import _side_transform, apply_virtual_points
    from hybridfbsm.pipeline.stages.bearings import _points

    points = [replace(p, sensors=()) for p in _points(res.inputs)]
    hull = res.inputs.hull_frf
    vp = apply_virtual_points(hull, points, keep_others=True).frf
    var = None
    if cfg["coherence_file"] and cfg["n_averages"]:
        from hybridfbsm.pipeline.stages.uncertainty import _coherence_from
        from hybridfbsm.uncertainty import frf_variance

        path = res.job.file(*cfg["coherence_file"])
        coh = hull.replace(coherence=_coherence_from(res.job, hull, path))
        T, _, used = _side_transform(hull.inputs, points, "impacts")
        rest = [i for i in range(len(hull.inputs)) if i not in used]
        E = np.zeros((len(rest), len(hull.inputs)))
        E[np.arange(len(rest)), rest] = 1.0
        T = np.vstack([T, E])
        var = frf_variance(coh, n_averages=cfg["n_averages"], dataset="coherence") @ (np.abs(T.T) ** 2)
    return vp, var


def _at_lines(freq: np.ndarray, grid: np.ndarray, data: np.ndarray, where: str) -> np.ndarray:
    """``data`` (n_f, ...) linearly interpolated at ``freq`` (exact on grid lines)."""
    if freq.min() < grid[0] - 1e-9 or freq.max() > grid[-1] + 1e-9:
        raise ConfigError(f"{where}: operating lines {freq.min():.4g}-{freq.max():.4g} Hz are outside the hull FRFs' "
                          f"band {grid[0]:g}-{grid[-1]:g} Hz (the job's [band])")
    k = np.clip(np.searchsorted(grid, freq) - 1, 0, len(grid) - 2)
    t = ((freq - grid[k]) / (grid[k + 1] - grid[k])).reshape((-1,) + (1,) * (data.ndim - 1))
    return data[k] * (1 - t) + data[k + 1] * t


def _labels(table: DofTable, wanted: list[str], what: str, where: str) -> list[Dof]:
    out = []
    for text in wanted:
        d = Dof.parse(text)
        try:
            table.locate([d])
        except DofMismatchError:
            raise DofMismatchError(f"{where}: {what} {text!r} is not a channel of it; it has "
                                   f"{', '.join(table.labels[:8])}{' ...' if len(table) > 8 else ''}") from None
        out.append(d)
    return out


def run(res) -> TPAResult:
    """The ``tpa`` stage of a job with a ``[tpa]`` table."""
    job = res.job
    cfg = job.settings.tpa.as_dict()
    path = job.file("tpa", "operational")
    data = opio.read(path)
    data.require_phase("transfer path analysis")
    if data.quantity != "acceleration":
        raise ConfigError(f"{path}: operational {data.quantity} spectra; the hull FRFs are accelerance, so the "
                          "responses must be accelerations")
    vp, var = _frf_at_seats(res, cfg)
    hull_kind = vp.to_kind("accelerance") if vp.kind != "accelerance" else vp
    rows, row_names = _rows(res)
    where = f"{job.path}: [tpa]"
    measured = DofTable([d for d in hull_kind.outputs])
    targets = _labels(data.channels, cfg["targets"], "target", str(path))
    indicators = _labels(data.channels, cfg["indicators"], "indicator", str(path))
    left_out = {d.label for d in targets + indicators}
    if cfg["channels"]:
        chans = _labels(data.channels, cfg["channels"], "channel", str(path))
        clash = [d.label for d in chans if d.label in left_out]
        if clash:
            raise ConfigError(f"{where}: channels {clash} are also targets or indicators; those are left out of "
                              "the inversion")
    else:
        chans = [d for d in data.channels if d.label not in left_out and d.key in {m.key for m in measured}]
    for d in chans + targets + indicators:
        _labels(measured, [d.label], "channel", f"{job.file('hull', 'file')} (the hull FRFs)")
    n_l = data.data.shape[0] * data.data.shape[1]
    freq = data.freq_hz.ravel()

    def H_of(sel):
        io, so = hull_kind.outputs.locate(sel)
        ii, si = hull_kind.inputs.locate(rows)
        block = hull_kind.data[:, io][:, :, ii] * so[None, :, None] * si[None, None, :]
        v = None if var is None else var[:, io][:, :, ii]
        return (_at_lines(freq, hull_kind.freq, block, where),
                None if v is None else _at_lines(freq, hull_kind.freq, v, where))

    def a_of(sel):
        s = data.sel(sel)
        return s.data.reshape(n_l, -1), None if s.variance is None else s.variance.reshape(n_l, -1)

    H, Hv = H_of(chans)
    a, av = a_of(chans)
    names = [f"{s:g} rpm, {'order' if data.axis == 'order' else 'line'} {x:g} ({f:.4g} Hz)"
             for s, x, f in zip(np.repeat(data.speeds_rpm, len(data.x)), np.tile(data.x, len(data.speeds_rpm)),
                                freq, strict=True)]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PoorlyPosedWarning)
        inv = invert(H, a, method=cfg["regularisation"], parameter=cfg["parameter"], H_var=Hv, a_var=av,
                     line_names=names, row_names=[f"{r.label} ({n})" for r, n in zip(rows, row_names, strict=True)],
                     min_ratio=cfg["min_ratio"], max_condition=cfg["max_condition"])
    for w in caught:  # pass every warning on (the result keeps the PoorlyPosedWarning messages too)
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    parts = []
    for group in (targets, indicators):
        Hg, Hgv = H_of(group) if group else (np.zeros((n_l, 0, len(rows))), None)
        ag, _ = a_of(group) if group else (np.zeros((n_l, 0)), None)
        parts.append(contributions(Hg, inv.forces, ag, force_var=inv.variance, H_var=Hgv))
    out = TPAResult(path, data, [r.label for r in rows], row_names, [d.label for d in chans],
                    [d.label for d in targets], [d.label for d in indicators], inv, parts[0], parts[1], cfg)
    if cfg["cross_check"] and res.load_paths is not None:
        out.forward = _forward(res, out)
    return out


def _forward(res, out: TPAResult) -> dict:
    """Least-squares hub forces through the coupled load paths, and the bearing forces they give.

    The load paths give the connector force ``Z (u_hull - u_shaft)``, the force on the shaft; the force on the
    hull is its negative.
    """
    lp = res.load_paths
    T = np.stack([-lp.forces[n] for n in out.row_names], axis=1)          # (n_f, n_r, n_in)
    Tl = _at_lines(out.freq, lp.freq, T, f"{res.job.path}: [tpa] cross_check")
    hub, refit = fit_sources(Tl, out.inversion.forces)
    err = band_rms(refit - out.inversion.forces) / np.maximum(band_rms(out.inversion.forces), 1e-300)
    return {"hub": hub, "refit": refit, "inputs": list(lp.inputs), "error": err}


def tpa_job(path) -> TPAResult:
    """Read a job file's inputs and run only what the TPA needs (what ``hybridfbsm tpa`` prints).

    Stages: inputs, setup, load paths (for the forward cross-check) and ``tpa``.

    Raises
    ------
    ConfigError
        The job has no ``[tpa]`` table, or a key of it is wrong.
    """
    from hybridfbsm.pipeline.job import load_job
    from hybridfbsm.pipeline.result import JobResult
    from hybridfbsm.pipeline.stages.inputs import read_inputs
    from hybridfbsm.pipeline.stages.load_paths import load_paths
    from hybridfbsm.pipeline.stages.setup import setup

    job = load_job(path)
    if job.settings.tpa is None:
        raise ConfigError(f"{job.path}: the job has no [tpa] table (see docs/tpa.md)")
    res = JobResult(job)                               # its values were checked when the job was read
    res.inputs = read_inputs(job)
    res.setup = setup(res.inputs)
    if job.settings.tpa.cross_check:
        res.load_paths = load_paths(res)
    return run(res)


def plot_forces(panel: dict):
    """Inverted force magnitude against speed, one panel per order: each main row with its +-2 sigma band,
    and the forward cross-check's refit as open circles. Returns the figure."""
    from hybridfbsm import plots

    n_x = len(panel["x"])
    fig, axes = plots.new_figure((min(3.2 * n_x + 1.6, 14.0), 3.6), ncols=n_x,
                                 margins=dict(left=0.07, right=0.83, bottom=0.15, top=0.86, wspace=0.32))
    s = panel["speeds"]
    for j, a in enumerate(axes):
        for r, name in enumerate(panel["rows"]):
            F, sd = panel["force"][:, j, r], panel["std"][:, j, r]
            a.fill_between(s, np.maximum(F - 2 * sd, 0), F + 2 * sd, color=f"C{r}", alpha=0.2, lw=0)
            a.plot(s, F, "-", color=f"C{r}", label=name if j == 0 else None)
            if panel["refit"] is not None:
                a.plot(s, panel["refit"][:, j, r], "o", mfc="none", color=f"C{r}", ms=4)
        plots._title(a, f"order {panel['x'][j]:g}" if panel["axis"] == "order" else f"{panel['x'][j]:g} Hz")
        a.set_xlabel("shaft speed (rpm)")
        if j == 0:
            a.set_ylabel("|F| (N)")
    fig.suptitle("Bearing forces on the hull (lines: inversion +- 2 sigma; circles: forward refit)", fontsize=11)
    fig.legend(loc="center right", fontsize=8, frameon=False)
    return fig


def report_section(rep, res) -> None:
    """The TPA section of the job report: forces, contributions per target, validation, cross-check."""
    t = res.tpa
    if t is None:
        return
    import pandas as pd

    s = t.summary()["tpa"]
    inv = t.inversion
    rep.heading("Transfer path analysis (operational forces)")
    rep.text(f"{t.file.name}: {s['lines']} lines ({len(t.data.speeds_rpm)} speeds x {len(t.data.x)} "
             f"{t.data.axis}s), {len(t.channels)} inversion channels for {len(t.rows)} force rows "
             f"(over-determination {inv.ratio:.3g}); {inv.method} with the {inv.rule} rule; condition number "
             f"median {s['condition_median']:.3g}, max {s['condition_max']:.3g}. Force variance: first order from "
             "the FRFs' coherence and the operational data's variance (docs/tpa.md).")
    for msg in inv.warnings:
        rep.text(msg, "warn")
    main = [r for r, v in enumerate(s["force_share"].values()) if v >= 0.05] or list(range(len(t.rows)))
    n_s, n_x = len(t.data.speeds_rpm), len(t.data.x)
    for k, target in enumerate(t.targets):
        rep.figure(f"tpa_contributions_{k}", plot_contributions,
                   f"Path contributions to {target}: bar height |sum of the paths|, split by each path's share of "
                   "the summed squared contributions; dots: measured. Median synthesis error "
                   f"{s['synthesis_error_median'][target]:.3g}.", t._panel(k))
    panel = {"speeds": t.data.speeds_rpm, "x": t.data.x, "axis": t.data.axis,
             "rows": [f"{t.rows[r]} ({t.row_names[r]})" for r in main],
             "force": np.abs(inv.forces[:, main]).reshape(n_s, n_x, -1),
             "std": inv.std[:, main].reshape(n_s, n_x, -1),
             "refit": None if t.forward is None else np.abs(t.forward["refit"][:, main]).reshape(n_s, n_x, -1)}
    rep.figure("tpa_forces", plot_forces, "Bearing forces carrying at least 5 % of the force power.", panel)
    rows = [{"row": r, "bearing": n, "rms_N": s["force_rms_N"][r], "std_N": s["force_rms_std_N"][r],
             "share": s["force_share"][r], **({"forward_misfit": s["forward_refit_error"][r]} if t.forward else {})}
            for r, n in zip(t.rows, t.row_names, strict=True)]
    rep.table("tpa_forces", pd.DataFrame(rows), "Band RMS of the forces over every line, their first-order "
              "standard deviation, share of the force power and the forward cross-check's band-RMS misfit "
              "(refit - inversion) / inversion")
    if t.indicators:
        ind = pd.DataFrame({"indicator": t.indicators, "median_error": np.median(t.indicators_c.error, 0),
                            "within_band": t.indicator_within().mean(0)})
        rep.table("tpa_indicators", ind, f"Indicator channels (left out of the inversion): median |predicted - "
                  f"measured| / |measured| and share of lines inside the prediction +- {t.settings['band_sigma']:g} "
                  "sigma (the band holds the FRFs' and the data's noise, not model errors)")
    rep.table("tpa_contributions", t.to_frame(), "Path contributions per line, target and path (rank 1 = largest)")
