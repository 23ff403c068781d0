"""Typed results of the job's stages (see :mod:`hybridfbsm.stages`).

Each stage of a job returns one of the objects below; :class:`JobResult`
holds them all. They keep the numbers only: ``to_frame()`` gives a table
(pandas, imported when called), ``plot(ax=...)`` draws on a matplotlib
axes (imported when called), ``summary()`` gives the part of the job's
``summary.json`` the result owns. Nothing here writes files.
"""
from __future__ import annotations

import string
from dataclasses import dataclass, field

import numpy as np

#: least share of the swept values a peak track must cover to be reported
TRACK_MIN_SHARE = 0.6


def tags(n: int) -> list[str]:
    """Letters a, b, ..., z, aa, ab, ... naming ``n`` peaks or modes."""
    letters = string.ascii_lowercase
    return [letters[i] if i < 26 else letters[i // 26 - 1] + letters[i % 26] for i in range(n)]


def is_decade(v: float) -> bool:
    """True for a stiffness that is a power of ten (to round-off)."""
    return bool(np.isclose(np.log10(v), np.round(np.log10(v)), rtol=0.0, atol=1e-9))


# ----------------------------------------------------------------------------- inputs and setup
@dataclass
class Inputs:
    """Everything read and checked before any computation that writes.

    ``freq`` is the job's band (Hz); ``bearings`` maps a bearing name to the
    shaft configuration's description of it; ``files`` maps a role
    ("hull", "shaft", "test", "test_modal") to the file read.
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
    index of a ``[[sweep]]`` to its output DOFs (layout names resolved).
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

    def connector_frame(self, f_hz: float):
        """Connectors as a table: one row per bearing direction, stiffness (N/m) at ``f_hz``."""
        import pandas as pd

        rows = []
        for c in self.connectors:
            z = c.impedance(np.array([f_hz]))[0]
            k = z.real if z.ndim == 1 else np.diag(z).real
            for d, kk, a, b in zip(self.interface_rows[c.name], k, c.dofs_a, c.dofs_b):
                rows.append({"bearing": c.name, "direction (shaft frame)": d, "stiffness_N_per_m": kk,
                             "hull DOF": a.full_label, "shaft DOF": b.full_label})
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

    @property
    def tags(self) -> list[str]:
        """Tags (a, b, ...) of the predicted peaks, as marked in the figures."""
        return tags(len(self.predicted))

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


# ----------------------------------------------------------------------------- correlation
@dataclass
class CorrelationResult:
    """Test against prediction: peak pairs by frequency, and modes paired by MAC.

    Parameters
    ----------
    test_freq, test_damping : (n_t,) arrays
        FRF peaks of the test (Hz, damping ratio).
    model_freq : (n_m,) array
        Predicted peaks (Hz).
    frf_pairs : (n, 2) int array
        (test peak, predicted peak) pairs by frequency.
    modes : ModalModel or None
        Test modes of the modal fit in the band (None without a fit, or when
        no mode or no predicted peak lies in the band).
    mac : (n_modes, n_m) array or None
        MAC of the test shapes against the model shapes (first singular
        vector of the predicted FRF matrix at each peak).
    mode_pairs : (n, 2) int array or None
        (test mode, predicted peak) pairs by MAC within the window.
    note : str
        Why no mode pairing was done, when it was not.
    """

    test_freq: np.ndarray
    test_damping: np.ndarray
    model_freq: np.ndarray
    frf_pairs: np.ndarray
    modes: object | None = None
    mac: np.ndarray | None = None
    mode_pairs: np.ndarray | None = None
    note: str = ""
    modal_given: bool = False

    def frf_frame(self):
        """Test FRF peaks paired with predicted peaks (error % = 100 (model - test) / test)."""
        from .correlate import paired_table

        return paired_table(self.test_freq, self.test_damping, self.model_freq, self.frf_pairs,
                            tags=tags(len(self.test_freq)))

    def to_frame(self):
        """Paired test modes (frequency error %, MAC); None without a mode pairing."""
        from .correlate import paired_table

        if self.mode_pairs is None:
            return None
        return paired_table(self.modes.freq_hz, self.modes.damping, self.model_freq, self.mode_pairs, self.mac,
                            tags=tags(self.modes.n_modes))

    def plot(self, ax=None):
        """The MAC matrix as a heat map; returns the figure."""
        from . import plots

        return plots.plot_mac(self.mac, *self.mac_labels(), title="MAC: test modes vs prediction", ax=ax)

    def mac_labels(self) -> tuple[list[str], list[str]]:
        """Row (tag and Hz of each test mode) and column (Hz of each predicted peak) labels of the MAC."""
        rows = [f"{t} {f:.1f}" for t, f in zip(tags(self.modes.n_modes), self.modes.freq_hz)]
        return rows, [f"{f:.1f}" for f in self.model_freq]

    def errors(self) -> np.ndarray:
        """|frequency error| (%) of the mode pairs."""
        table = self.to_frame()
        return np.abs(table["error_percent"].to_numpy(float)) if table is not None and len(table) else np.array([])

    def summary(self) -> dict:
        """``frf_peak_pairs`` and, with a modal fit, the paired modes and their counts."""
        out = {"frf_peak_pairs": self.frf_frame().to_dict(orient="records")}
        if not self.modal_given or len(self.model_freq) == 0:
            return out
        if self.mode_pairs is None:
            return {**out, "n_test_modes": 0, "n_paired": 0}
        err = self.errors()
        return {**out, "paired_modes": self.to_frame().to_dict(orient="records"),
                "n_test_modes": int(self.modes.n_modes), "n_paired": int(len(self.mode_pairs)),
                "max_abs_error_percent": float(err.max()) if len(err) else None}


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

        rows = [{"stiffness_N_per_m": float(v), "peak_hz": float(f)} for v, p in zip(self.values, self.peaks)
                for f in np.atleast_1d(p)]
        return pd.DataFrame(rows, columns=["stiffness_N_per_m", "peak_hz"])

    def to_frame(self):
        """The followed tracks: start, end, shift (%) and the frequency at each decade value."""
        import pandas as pd

        rows = [{"track_start_hz": t.start, "track_end_hz": t.end, "shift_percent": t.shift_percent,
                 **{f"f_at_{v:.0e}": f for v, f in zip(self.values, t.freq_hz) if is_decade(v)}}
                for t in self.followed()]
        return pd.DataFrame(rows).sort_values("track_start_hz") if rows else pd.DataFrame()

    def plot(self, ax=None):
        """Followed peak tracks against the swept stiffness (log x); returns the figure."""
        from . import plots

        labelled = [(f"{np.nanmedian(t.freq_hz):.0f} Hz", t.freq_hz) for t in self.followed()]
        return draw_sweep(self.values, labelled, self.peaks,
                          xlabel=f"{self.bearing} {'/'.join(self.directions)} stiffness (N/m)",
                          title=f"{self.name}: peaks of the {self.input} response", ax=ax)


def draw_sweep(values, labelled, peaks, *, xlabel, title="", ax=None):
    """Followed tracks as lines over every peak of every value as grey dots; never blank while peaks exist."""
    from . import plots

    fig = plots.plot_peak_tracks(values, labelled, xlabel=xlabel, title=title, ax=ax)
    axes = fig.axes[0] if ax is None else ax
    xs = [v for v, p in zip(values, peaks) for _ in np.atleast_1d(p)]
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
    correlation: CorrelationResult | None = None
    load_paths: LoadPaths | None = None
    sweeps: list | None = None
    reliability: object | None = None   # hybridfbsm.reliability.ReliabilityResult
    export: object | None = None        # hybridfbsm.export.Export
    uncertainty: object | None = None  # results_uncertainty.UncertaintyResult
    identify: object | None = None  # bearing_id.IdentifyResult when the job has [[identify]]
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
        for part in (self.peaks, self.correlation, self.load_paths, self.reliability, self.uncertainty):
            if part is not None:
                out.update(part.summary())
        out.update(sweeps_summary(self.sweeps or []))
        if self.identify is not None:
            out.update(self.identify.summary())
        if self.prediction is not None:
            out.update(self.prediction.summary())
        return out
