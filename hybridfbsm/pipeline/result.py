"""Typed results of the job's stages (see :mod:`hybridfbsm.stages`).

Each stage of a job returns one of the objects below; :class:`JobResult`
holds them all. They keep the numbers only: ``to_frame()`` gives a table
(pandas, imported when called), ``plot(ax=...)`` draws on a matplotlib
axes (imported when called), ``summary()`` gives the part of the job's
``summary.json`` the result owns. Nothing here writes files.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: least share of the swept values a peak track must cover to be reported
TRACK_MIN_SHARE = 0.6


def mode_tags(n: int, prefix: str) -> list[str]:
    """The tags of ``n`` modes: ``T1..Tn`` (prefix "T": identified test modes), ``P1..Pn`` (predicted).

    The one naming scheme of the figures, tables and summary: a figure marks
    the predicted modes P<k>, the tables name test modes T<k> and predicted
    modes P<k>, and an FRF peak carries the tag of the identified mode it
    falls on (:func:`nearest_tags`).
    """
    return [f"{prefix}{k + 1}" for k in range(n)]


def nearest_tags(peaks_hz, modes_hz, tags: list, rel_tol: float = 0.01) -> list[str]:
    """Tag of the identified mode nearest each peak, "" when none lies within ``rel_tol`` (relative)."""
    modes_hz = np.asarray(modes_hz, float)
    out = []
    for f in np.atleast_1d(np.asarray(peaks_hz, float)):
        if len(modes_hz) == 0:
            out.append("")
            continue
        k = int(np.argmin(np.abs(modes_hz - f)))
        out.append(tags[k] if abs(modes_hz[k] - f) <= rel_tol * f else "")
    return out


def is_decade(v: float) -> bool:
    """True for a stiffness that is a power of ten (to round-off)."""
    return bool(np.isclose(np.log10(v), np.round(np.log10(v)), rtol=0.0, atol=1e-9))


# ----------------------------------------------------------------------------- inputs and setup
@dataclass
class Inputs:
    """Everything read and checked before any computation that writes.

    ``freq`` is the job's band (Hz); ``bearings`` maps a bearing name to the
    shaft configuration's description of it; ``files`` maps a role
    ("hull", "shaft", "test", "test_modal", "coherence", "bearing_table:NAME")
    to the file read, ``hashes`` a role to its SHA-256.
    """

    job: object
    freq: np.ndarray
    hull_frf: object
    hull_frame: object
    points: list
    shaft_cfg: dict
    shaft_model: object
    bearings: dict
    test_frf: object
    test_modal: object | None
    files: dict
    hashes: dict = field(default_factory=dict)
    job_sha256: str = ""  # of the job file itself (its path is JobResult.job.path)


@dataclass
class Setup:
    """The coupling assembly and the DOF lists the job uses (global labels).

    ``interface_rows`` maps a connector name to its directions ("X", ...)
    in the order of its DOFs; ``vp_result`` is the virtual-point reduction
    of the hull (with its consistency indicators). ``test_outputs`` and
    ``test_inputs`` are the DOFs of the prediction (the test's, or those of
    ``[prediction]`` in a job without a test). ``notes`` are facts the user
    must see (e.g. a bearing left without ``[[connection]]``);
    ``input_names`` maps an input label to its name; ``sweep_outputs`` the
    index of a ``[[sweep]]`` to its output DOFs (layout names resolved);
    ``points`` the virtual points as applied (with the job's weights): every
    later stage that reduces the hull again takes them from here.
    """

    assembly: object
    connectors: list
    vp_result: object
    test_outputs: list
    test_inputs: list
    interface_rows: dict
    notes: list = field(default_factory=list)
    input_names: dict = field(default_factory=dict)
    sweep_outputs: dict = field(default_factory=dict)
    points: tuple = ()

    def connector_frame(self, f_hz: float):
        """Connectors as a table: one row per bearing direction, stiffness (N/m) at ``f_hz``."""
        import pandas as pd

        rows = []
        for c in self.connectors:
            z = c.impedance(np.array([f_hz]), resample=True)[0]
            k = z.real if z.ndim == 1 else np.diag(z).real
            # one entry per connector row on both sides: a spring point off its node reaches the shaft
            # through the rigid offset, so the shaft side of a row may be a sum of DOFs (Connector.terms)
            for d, kk, a, b in zip(c.row_directions(), k, c.row_labels("a"), c.row_labels("b"), strict=True):
                rows.append({"bearing": c.name, "direction (shaft frame)": d, "stiffness_N_per_m": kk,
                             "hull DOF": a, "shaft DOF": b})
        return pd.DataFrame(rows)

    def vp_frame(self):
        """Virtual-point consistency per seat (1 = the seat channels move exactly rigidly)."""
        import pandas as pd

        vp = self.vp_result
        rows = [{"virtual point": name, "sensor consistency (mean)": vp.sensor[name].mean,
                 "sensor consistency (min)": float(np.min(vp.sensor[name].overall)),
                 "impact consistency (mean)": vp.impact[name].mean if name in vp.impact else np.nan}
                for name in vp.sensor]
        return pd.DataFrame(rows)


# ----------------------------------------------------------------------------- prediction and peaks
@dataclass
class Prediction:
    """The coupled FRFs at the test's DOFs (a coupling ``CoupledResult``) and the interface warnings."""

    result: object
    cond_messages: list

    @property
    def frf(self):
        """The predicted FRF (kind of the job's ``[output] kind``)."""
        return self.result.frf

    def plot(self, ax=None, threshold: float = 1e8):
        """Interface condition number per line; returns the figure."""
        from . import plots

        return plots.plot_condition(self.result.freq, self.result.cond, threshold=threshold, ax=ax)

    def summary(self) -> dict:
        """``max_condition_number`` and ``condition_warnings``."""
        cond = self.result.cond
        return {"max_condition_number": float(np.nanmax(cond)) if cond is not None else None,
                "condition_warnings": list(self.cond_messages)}


@dataclass
class PeakResult:
    """Peaks of the prediction and of the test (:class:`hybridfbsm.peaks.PeakTable` each)."""

    predicted: object
    test: object

    def to_frame(self):
        """Both tables stacked, with a column ``source`` ("prediction" / "test")."""
        import pandas as pd

        a, b = self.predicted.to_frame(), self.test.to_frame()
        a.insert(0, "source", "prediction")
        b.insert(0, "source", "test")
        return pd.concat([a, b], ignore_index=True)

    def summary(self) -> dict:
        """``predicted_peaks_hz`` and ``test_peaks_hz``."""
        return {"predicted_peaks_hz": self.predicted.frequency_hz.tolist(),
                "test_peaks_hz": self.test.frequency_hz.tolist()}


# ----------------------------------------------------------------------------- identified modes
def _mode_records(est, tags: list) -> list[dict]:
    return [{"tag": t, "frequency_hz": float(f), "damping": float(z), "mpc": float(c), "mpd_deg": float(d)}
            for t, f, z, c, d in zip(tags, est.frequency_hz, est.damping, est.mpc, est.mpd, strict=True)]


def _found_by(est) -> list[str]:
    """Per mode: "selection", or how :func:`hybridfbsm.modal_id.revisit.revisit_peaks` added it."""
    how = {round(float(r["frequency_hz"]), 9): r["how"] for r in est.extra.get("revisited", [])}
    return [how.get(round(float(f), 9), "selection") for f in est.frequency_hz]


@dataclass
class ModalResult:
    """Modes identified from the test FRFs and from the predicted FRFs (:mod:`hybridfbsm.modal_id`).

    Parameters
    ----------
    test : ModalEstimate
        From the test FRFs in the job's band (shapes at the test outputs).
    predicted : ModalEstimate
        From the coupled FRFs at the test's outputs, with the test's inputs
        and every other translation of the excitation node as references.
    band : (lo_hz, hi_hz)
    weighting : str
        Equation weighting used for the test (the prediction has no noise
        estimate and uses per-output rms).
    """

    test: object
    predicted: object
    band: tuple
    weighting: str = "rms"

    @property
    def test_tags(self) -> list[str]:
        """T1..Tn, the identified test modes by frequency."""
        return mode_tags(self.test.n_modes, "T")

    @property
    def predicted_tags(self) -> list[str]:
        """P1..Pm, the identified predicted modes by frequency."""
        return mode_tags(self.predicted.n_modes, "P")

    def to_frame(self):
        """Both mode lists stacked: source, tag, frequency_hz, damping, mpc, mpd_deg."""
        import pandas as pd

        rows = [{"source": "test", **r, "found_by": h}
                for r, h in zip(_mode_records(self.test, self.test_tags), _found_by(self.test), strict=True)]
        rows += [{"source": "prediction", **r, "found_by": h}
                 for r, h in zip(_mode_records(self.predicted, self.predicted_tags), _found_by(self.predicted),
                                 strict=True)]
        return pd.DataFrame(rows, columns=["source", "tag", "frequency_hz", "damping", "mpc", "mpd_deg", "found_by"])

    def plot(self, which: str = "test", ax=None):
        """Stabilisation diagram of the test ("test") or of the prediction ("predicted"); returns the figure."""
        est = {"test": self.test, "predicted": self.predicted}[which]
        return est.diagram.plot(ax=ax).figure

    def summary(self) -> dict:
        """``test_modes`` and ``predicted_modes``: tag, frequency_hz, damping, mpc, mpd_deg each."""
        return {"test_modes": _mode_records(self.test, self.test_tags),
                "predicted_modes": _mode_records(self.predicted, self.predicted_tags),
                "revisited_peaks": {"test": list(self.test.extra.get("revisited", [])),
                                    "prediction": list(self.predicted.extra.get("revisited", []))},
                "weak_poles": {"test": list(self.test.extra.get("weak_poles", [])),
                               "prediction": list(self.predicted.extra.get("weak_poles", []))}}


# ----------------------------------------------------------------------------- correlation
@dataclass
class CorrelationResult:
    """Test against prediction: FRF peaks by frequency, identified modes by frequency and MAC.

    Parameters
    ----------
    test_freq, test_damping : (n_t,) arrays
        FRF peaks of the test (Hz, damping ratio).
    model_freq : (n_m,) array
        Predicted FRF peaks (Hz).
    frf_pairs : (n, 2) int array
        (test peak, predicted peak) pairs by frequency.
    peak_tags, model_peak_tags : lists of str
        Tag (T<k> / P<k>) of the identified mode each test / predicted peak
        lies on ("" when none within 1 %).
    modes : ModalResult or None
        The identified test and predicted modes.
    mac : (n_T, n_P) array or None
        MAC of the identified test shapes against the predicted ones.
    mode_pairs : (n, 2) int array or None
        (test mode, predicted mode) pairs
        (:func:`hybridfbsm.correlate.pair_modes_global`).
    pair_score : (n,) array or None
        Shape score of each pair (:func:`hybridfbsm.correlate.close_mode_scores`:
        the MAC for isolated modes, the angle to the other side's close-mode span).
    automac_test, automac_predicted : arrays or None
    file_modes : ModalModel or None
        Modes of the job's modal file in the band, at the test outputs.
    file_mac, file_pairs, file_score : arrays or None
        The modal file's modes against the identified test modes.
    note : str
        Why a pairing was not done, when it was not.
    unpaired : list of dict
        Every identified mode left unpaired: ``side`` ("test" or
        "prediction"), ``tag``, ``freq_hz`` and ``reason`` (no partner in
        window, MAC below threshold, claimed by a closer partner).
    """

    test_freq: np.ndarray
    test_damping: np.ndarray
    model_freq: np.ndarray
    frf_pairs: np.ndarray
    peak_tags: list = field(default_factory=list)
    model_peak_tags: list = field(default_factory=list)
    modes: ModalResult | None = None
    mac: np.ndarray | None = None
    mode_pairs: np.ndarray | None = None
    pair_score: np.ndarray | None = None
    automac_test: np.ndarray | None = None
    automac_predicted: np.ndarray | None = None
    file_modes: object | None = None
    file_mac: np.ndarray | None = None
    file_pairs: np.ndarray | None = None
    file_score: np.ndarray | None = None
    note: str = ""
    unpaired: list = field(default_factory=list)

    def frf_frame(self):
        """Test FRF peaks paired with predicted peaks (error % = 100 (model - test) / test), mode tags."""
        from .correlate import paired_table

        tags = self.peak_tags or [""] * len(self.test_freq)
        table = paired_table(self.test_freq, self.test_damping, self.model_freq, self.frf_pairs, tags=tags)
        model_tags = self.model_peak_tags or [""] * len(self.model_freq)
        table.insert(table.columns.get_loc("model_mode"), "model_tag",
                     [model_tags[j] for j in table["model_mode"]])
        return table

    def to_frame(self):
        """Paired identified modes: tags, frequencies, damping, error %, MAC, subspace MAC; None without modes."""
        if self.mode_pairs is None:
            return None
        m = self.modes
        return _pair_table(m.test, m.predicted, self.mode_pairs, self.mac, self.pair_score, m.test_tags,
                           m.predicted_tags)

    def file_frame(self):
        """The modal file's modes (F<k>) paired with the identified test modes (T<k>); None without a file."""
        if self.file_pairs is None:
            return None
        from .correlate import paired_table

        fm = self.file_modes
        table = paired_table(fm.freq_hz, fm.damping, self.modes.test.frequency_hz, self.file_pairs, self.file_mac,
                             tags=mode_tags(fm.n_modes, "F"))
        table.insert(table.columns.get_loc("model_mode"), "test_tag",
                     [self.modes.test_tags[j] for j in table["model_mode"]])
        table = table.rename(columns={"test_mode": "file_mode", "test_freq_hz": "file_freq_hz",
                                      "test_damping": "file_damping", "model_mode": "test_mode",
                                      "model_freq_hz": "test_freq_hz"})
        table["test_damping"] = self.modes.test.damping[table["test_mode"].to_numpy(int)]
        table["subspace_mac"] = _score_column(table["file_mode"], self.file_pairs, self.file_score)
        return table.drop(columns=["file_mode", "test_mode"])  # 0-based indices; the F<k> and T<k> tags name them

    def plot(self, ax=None):
        """The MAC of the identified test modes against the predicted modes; returns the figure."""
        from . import plots

        return plots.plot_mac(self.mac, *self.mac_labels(), title="MAC: identified test vs predicted modes",
                              ax=ax)

    def mac_labels(self) -> tuple[list[str], list[str]]:
        """Row (T<k> and Hz) and column (P<k> and Hz) labels of the MAC."""
        m = self.modes
        return ([f"{t} {f:.1f}" for t, f in zip(m.test_tags, m.test.frequency_hz, strict=True)],
                [f"{t} {f:.1f}" for t, f in zip(m.predicted_tags, m.predicted.frequency_hz, strict=True)])

    def errors(self) -> np.ndarray:
        """|frequency error| (%) of the mode pairs."""
        table = self.to_frame()
        return np.abs(table["error_percent"].to_numpy(float)) if table is not None and len(table) else np.array([])

    def summary(self) -> dict:
        """``frf_peak_pairs`` and, with identified modes, the paired modes, their counts and worst figures."""
        out = {"frf_peak_pairs": self.frf_frame().to_dict(orient="records")}
        if self.mode_pairs is None:
            return out
        table, err = self.to_frame(), self.errors()
        out.update({"paired_modes": table.to_dict(orient="records"), "n_test_modes": int(self.modes.test.n_modes),
                    "n_predicted_modes": int(self.modes.predicted.n_modes), "n_paired": int(len(self.mode_pairs)),
                    "max_abs_error_percent": float(err.max()) if len(err) else None,
                    "min_pair_subspace_mac": float(table["subspace_mac"].min()) if len(table) else None,
                    "unpaired_modes": [r for r in self.unpaired if r["side"] == "test"]})
        files = self.file_frame()
        if files is not None:
            out.update({"modal_file_pairs": files.to_dict(orient="records"),
                        "n_modal_file_modes": int(self.file_modes.n_modes), "n_modal_file_paired": len(files)})
        return out


def _score_column(index_column, pairs, score) -> list:
    by_test = {int(i): float(s) for (i, _), s in zip(pairs, score, strict=True)}
    return [by_test[int(i)] for i in index_column]


def _pair_table(test, model, pairs, mac_matrix, score, test_tags, model_tags):
    """Paired identified modes: tag, test_freq_hz, test_damping, model_tag, model_freq_hz, model_damping,
    error_percent, mac, subspace_mac (by test frequency; the T<k> and P<k> tags name the modes)."""
    from .correlate import paired_table

    table = paired_table(test.frequency_hz, test.damping, model.frequency_hz, pairs, mac_matrix, tags=test_tags)
    table.insert(table.columns.get_loc("model_mode"), "model_tag", [model_tags[j] for j in table["model_mode"]])
    table.insert(table.columns.get_loc("model_freq_hz") + 1, "model_damping",
                 model.damping[table["model_mode"].to_numpy(int)])
    table["subspace_mac"] = _score_column(table["test_mode"], pairs, score)
    return table.drop(columns=["test_mode", "model_mode"])


# ----------------------------------------------------------------------------- load paths
@dataclass
class LoadPaths:
    """Force through each bearing direction per unit input force.

    ``forces`` maps 'bearing:dir' to an (n_f, n_in) complex array (N/N);
    ``inputs`` names the columns (the test's input names).
    """

    freq: np.ndarray
    forces: dict
    inputs: list
    connector_forces: object | None = None  # coupling.forces.ConnectorForces they came from (reused by power)

    def rms(self) -> dict:
        """RMS over the band of each path's force ratio: {input: {path: value}}."""
        return {name: {k: float(np.sqrt(np.mean(np.abs(v[:, j]) ** 2))) for k, v in self.forces.items()}
                for j, name in enumerate(self.inputs)}

    def dominant(self) -> dict:
        """The path carrying the largest RMS force, per input."""
        return {name: max(r, key=r.get) for name, r in self.rms().items()}

    def to_frame(self):
        """One row per input and path: RMS force ratio and the path's share of the total."""
        import pandas as pd

        rows = []
        for name, r in self.rms().items():
            total = sum(r.values())
            rows += [{"excitation": name, "bearing:direction": k, "rms_force_ratio": v, "share": v / total}
                     for k, v in r.items()]
        return pd.DataFrame(rows)

    def plot(self, input: int | str = 0, ax=None, title: str = ""):
        """Magnitude of every path's force for one input (index or name); returns the figure."""
        from . import plots

        j = self.inputs.index(input) if isinstance(input, str) else int(input)
        curves = [(k, self.freq, v[:, j]) for k, v in self.forces.items()]
        return plots.plot_frf_magnitudes(curves, title=title or f"Bearing forces per unit {self.inputs[j]} force",
                                         ylabel="|F_bearing / F_in| (-)", ax=ax)

    def summary(self) -> dict:
        """``dominant_path``."""
        return {"dominant_path": self.dominant()}


# ----------------------------------------------------------------------------- sweeps
@dataclass
class SweepTrack:
    """One peak followed over a sweep: Hz per swept value, NaN where it has no peak."""

    freq_hz: np.ndarray

    @property
    def start(self) -> float:
        """First peak of the track, Hz."""
        return float(self.freq_hz[np.isfinite(self.freq_hz)][0])

    @property
    def end(self) -> float:
        """Last peak of the track, Hz."""
        return float(self.freq_hz[np.isfinite(self.freq_hz)][-1])

    @property
    def shift_percent(self) -> float:
        """100 (end - start) / start."""
        return 100 * (self.end - self.start) / self.start

    def coverage(self) -> float:
        """Share of the swept values at which the track has a peak."""
        return float(np.isfinite(self.freq_hz).mean())


@dataclass
class SweepStudy:
    """One ``[[sweep]]``: peaks of the coupled FRFs per value of a bearing stiffness.

    Parameters
    ----------
    name, bearing, directions, input : str, str, list of str, str
        As in the job; ``input`` is the excitation's name.
    values : (n_v,) array
        Swept stiffness values, N/m (sorted).
    peaks : list of (n_p,) arrays
        Peak frequencies (Hz) per value.
    tracks : list of SweepTrack
        Every track of :func:`hybridfbsm.peaks.track_peaks` (followed: those
        spanning 60 % of the swept range in log value, :meth:`followed`).
    result : SweepResult
        The coupled FRFs per value.
    condition : dict
        Swept value (N/m) -> (largest interface condition number, its warnings),
        at the first and the last value.
    """

    name: str
    bearing: str
    directions: list
    input: str
    values: np.ndarray
    peaks: list
    tracks: list
    result: object
    condition: dict

    def followed(self, min_share: float = TRACK_MIN_SHARE) -> list[SweepTrack]:
        """Tracks spanning ``min_share`` of the swept range or more (in log value, so not the sample count)."""
        x = np.log(np.asarray(self.values, float))
        width = x[-1] - x[0] if len(x) > 1 else 0.0
        out = []
        for t in self.tracks:
            k = np.flatnonzero(np.isfinite(t.freq_hz))
            span = (x[k[-1]] - x[k[0]]) / width if width > 0 else 1.0
            if len(k) and span >= min_share - 1e-9:
                out.append(t)
        return out

    def peaks_frame(self):
        """Every peak at every swept value (value N/m, peak Hz), tracked or not."""
        import pandas as pd

        rows = [{"stiffness_N_per_m": float(v), "peak_hz": float(f)}
                for v, p in zip(self.values, self.peaks, strict=True) for f in np.atleast_1d(p)]
        return pd.DataFrame(rows, columns=["stiffness_N_per_m", "peak_hz"])

    def to_frame(self):
        """The followed tracks: start, end, shift (%) and the frequency at each decade value."""
        import pandas as pd

        rows = [{"track_start_hz": t.start, "track_end_hz": t.end, "shift_percent": t.shift_percent,
                 **{f"f_at_{v:.0e}": f for v, f in zip(self.values, t.freq_hz, strict=True) if is_decade(v)}}
                for t in self.followed()]
        return pd.DataFrame(rows).sort_values("track_start_hz") if rows else pd.DataFrame()

    def plot(self, ax=None):
        """Followed peak tracks against the swept stiffness (log x); returns the figure."""

        labelled = [(f"{np.nanmedian(t.freq_hz):.0f} Hz", t.freq_hz) for t in self.followed()]
        return draw_sweep(self.values, labelled, self.peaks,
                          xlabel=f"{self.bearing} {'/'.join(self.directions)} stiffness (N/m)",
                          title=f"{self.name}: peaks of the {self.input} response", ax=ax)


def draw_sweep(values, labelled, peaks, *, xlabel, title="", ax=None):
    """Followed tracks as lines over every peak of every value as grey dots; never blank while peaks exist."""
    from . import plots

    fig = plots.plot_peak_tracks(values, labelled, xlabel=xlabel, title=title, ax=ax)
    axes = fig.axes[0] if ax is None else ax
    xs = [v for v, p in zip(values, peaks, strict=True) for _ in np.atleast_1d(p)]
    ys = [f for p in peaks for f in np.atleast_1d(p)]
    if xs:
        axes.semilogx(xs, ys, ".", color="0.6", ms=4, zorder=0, label="peaks at each value")
        axes.legend(fontsize=7, ncol=2)
    return fig


def sweeps_summary(sweeps: list[SweepStudy]) -> dict:
    """``sweeps`` (each study's table as records) and ``sweep_condition``; {} without sweeps."""
    if not sweeps:
        return {}
    return {"sweeps": {s.name: s.to_frame().to_dict(orient="records") for s in sweeps},
            "sweep_peaks_hz": {s.name: [np.atleast_1d(p).tolist() for p in s.peaks] for s in sweeps},
            "sweep_condition": {s.name: {f"{v:.3g}": c for v, (c, _) in s.condition.items()} for s in sweeps}}


# ----------------------------------------------------------------------------- the whole job
@dataclass
class JobResult:
    """Every stage's result of one job run; a stage not run yet is None.

    A new stage adds a field here and an entry to
    :data:`hybridfbsm.stages.STAGES`. ``timings`` holds the seconds each
    stage took.
    """

    job: object
    version: str = ""
    inputs: Inputs | None = None
    setup: Setup | None = None
    prediction: Prediction | None = None
    peaks: PeakResult | None = None
    modes: ModalResult | None = None
    correlation: CorrelationResult | None = None
    load_paths: LoadPaths | None = None
    power: object | None = None  # pipeline.stages.power.PowerFlow
    sweeps: list | None = None
    reliability: object | None = None   # hybridfbsm.reliability.ReliabilityResult
    export: object | None = None        # hybridfbsm.export.Export
    uncertainty: object | None = None  # results_uncertainty.UncertaintyResult
    identify: object | None = None  # bearing_id.IdentifyResult when the job has [[identify]]
    tpa: object | None = None  # pipeline.stages.tpa.TPAResult when the job has [tpa]
    campbell: object | None = None  # pipeline.stages.campbell.CampbellResult when the job has [operation]
    operate: object | None = None  # pipeline.stages.operate.OperatingResponse with [operation] + [[excitation]]
    timings: dict = field(default_factory=dict)

    @property
    def input_names(self) -> dict:
        """Test input label -> its name from ``[test] input_names`` (else the label)."""
        if self.setup.input_names:
            return dict(self.setup.input_names)
        names = self.job.table("test").get("input_names", {})
        return {d.label: names.get(d.label, d.label) for d in self.setup.test_inputs}

    def summary(self) -> dict:
        """The JSON summary of the run (what ``summary.json`` holds)."""
        inp = self.inputs
        out = {"job": str(self.job.path), "version": self.version, "hashes": dict(inp.hashes),
               "band_hz": [float(inp.freq[0]), float(inp.freq[-1])]}
        out.update({"job_sha256": inp.job_sha256, "shaft_speed_rpm": self.job.table("shaft").get("speed_rpm")})
        for part in (self.peaks, self.modes, self.correlation, self.load_paths, self.power, self.reliability,
                     self.uncertainty):
            if part is not None:
                out.update(part.summary())
        out.update(sweeps_summary(self.sweeps or []))
        if self.identify is not None:
            out.update(self.identify.summary())
        if self.tpa is not None:
            out.update(self.tpa.summary())
        if self.campbell is not None:
            out.update(self.campbell.summary())
        if self.operate is not None:
            out.update(self.operate.summary())
        if self.prediction is not None:
            out.update(self.prediction.summary())
        return out
