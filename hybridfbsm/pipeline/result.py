"""The job's result: :class:`JobResult` holds every stage's result; :class:`Inputs` and :class:`Setup`.

Each stage of a job returns its own typed result (the result class lives in
the stage's module, :mod:`hybridfbsm.pipeline.stages`); :class:`JobResult`
holds them all. They keep the numbers only: ``to_frame()`` gives a table
(pandas, imported when called), ``plot(ax=...)`` draws on a matplotlib
axes (imported when called), ``summary()`` gives the part of the job's
``summary.json`` the result owns. Nothing here writes files.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # annotations only
    from .stages.correlate import CorrelationResult
    from .stages.load_paths import LoadPaths
    from .stages.modal import ModalResult
    from .stages.peaks import PeakResult
    from .stages.predict import Prediction
    from .stages.sweeps import SweepStudy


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
    ``hybrid`` is the job's :class:`~hybridfbsm.uncertainty.HybridModel`
    (the measured hull, those points, the shaft substructure and the
    connectors): the stages that perturb the hull or the connectors (the
    uncertainty stage, the identification's instrument bootstrap) start
    from it, with the prediction's coupling as the nominal where they need one.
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
    hybrid: object = None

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
    :data:`hybridfbsm.pipeline.runner.STAGES`. ``timings`` holds the seconds each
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
    uncertainty: object | None = None  # pipeline.stages.uncertainty.UncertaintyResult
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
        test = self.job.settings.test
        names = test.input_names if test is not None else {}
        return {d.label: names.get(d.label, d.label) for d in self.setup.test_inputs}

    def summary(self) -> dict:
        """The JSON summary of the run (what ``summary.json`` holds)."""
        inp = self.inputs
        out = {"job": str(self.job.path), "version": self.version, "hashes": dict(inp.hashes),
               "band_hz": [float(inp.freq[0]), float(inp.freq[-1])]}
        shaft = self.job.settings.shaft
        out.update({"job_sha256": inp.job_sha256, "shaft_speed_rpm": shaft.speed_rpm if shaft else None})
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
