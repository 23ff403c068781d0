"""The modes stage: modes of the test and of the prediction (:func:`identify_modes_stage` -> :class:`ModalResult`).

Also the job's ``[modal]`` settings (:func:`modal_settings`) and the mode tags
(T<k>, P<k>) every later stage, table and figure uses.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..result import JobResult
from ..settings import ModalSettings
from .predict import coupled_frf, reference_dofs  # noqa: F401  (reference_dofs: the old place)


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
        from ... import plots

        est, who = {"test": (self.test, "test FRFs"), "predicted": (self.predicted, "predicted FRFs")}[which]
        return plots.plot_stabilisation(est.diagram, title=f"Stabilisation diagram: {who}", ax=ax)

    def summary(self) -> dict:
        """``test_modes`` and ``predicted_modes``: tag, frequency_hz, damping, mpc, mpd_deg each."""
        return {"test_modes": _mode_records(self.test, self.test_tags),
                "predicted_modes": _mode_records(self.predicted, self.predicted_tags),
                "revisited_peaks": {"test": list(self.test.extra.get("revisited", [])),
                                    "prediction": list(self.predicted.extra.get("revisited", []))},
                "weak_poles": {"test": list(self.test.extra.get("weak_poles", [])),
                               "prediction": list(self.predicted.extra.get("weak_poles", []))}}



#: modal identification settings of a job ([modal] table, docs/job.md; defaults: pipeline.settings.ModalSettings)
MODAL_DEFAULTS = {"max_order": ModalSettings.max_order, "weighting": ModalSettings.weighting,
                  "close": ModalSettings.close}


def modal_settings(job) -> dict:
    """The job's ``[modal]`` settings with defaults (``job.settings.modal`` as a dict, parsed when the job
    was read; parsed here for an object with only ``table`` and ``path``); a ConfigError names the key."""
    parsed = getattr(job, "settings", None)
    if parsed is not None:
        return parsed.modal.as_dict()
    return ModalSettings.parse(job.table("modal"), job.path, job.table("test")).as_dict()


def identify_modes_stage(res: JobResult) -> ModalResult:
    """Modes of the test FRFs and of the predicted FRFs in the job's band (:mod:`hybridfbsm.modal_id`).

    The test keeps the default selection (a mode must carry a quarter of the
    whole measured response at its frequency). The prediction is noise-free
    and its extra references exist to excite modes the others do not, so its
    weak-mode rule is judged per reference
    (``SelectionRules(contribution_per_reference=True)``): a mode one
    reference excites is not dropped beside a large mode of another, and a
    predicted close pair keeps both poles (docs/modal_id.md, "Test and
    prediction in a job").

    On both sides, an FRF peak of the peaks stage with no mode near it is
    refitted in its own band, or kept as a mode estimate
    (:func:`hybridfbsm.modal_id.revisit.revisit_peaks`).
    """
    from ...modal_id import SelectionRules, identify_modes, merge_modes
    from ...modal_id.revisit import revisit_peaks

    s = res.job.settings.modal.as_dict()
    test = res.inputs.test_frf
    band = (float(res.inputs.freq[0]), float(res.inputs.freq[-1]))
    test_est = identify_modes(test, band=band, max_order=s["max_order"], weighting=s["weighting"],
                              window_decay=s["window_decay"])
    refs = reference_dofs(res.setup)
    kind = res.job.settings.output.kind
    pred = res.prediction.frf
    per_ref = SelectionRules(contribution_per_reference=True)
    pred_est = identify_modes(pred, band=band, max_order=s["max_order"], weighting="rms", rules=per_ref)
    if len(refs) > len(res.setup.test_inputs):  # more references; keep the modes only the test's own show
        wide = coupled_frf(res, res.setup.test_outputs, refs, kind)  # from the prediction's coupling
        wide_est = identify_modes(wide, band=band, max_order=s["max_order"], weighting="rms", rules=per_ref)
        pred_est = merge_modes(wide, wide_est, pred_est, band, freq_tol=s["close"])
        pred = wide
    if res.peaks is not None:  # a clear peak without a mode is looked at again (docs/modal_id.md)
        pk = res.peaks
        test_est = revisit_peaks(test, test_est, pk.test.frequency_hz, pk.test.damping, band,
                                 window_decay=s["window_decay"])
        pred_est = revisit_peaks(pred, pred_est, pk.predicted.frequency_hz, pk.predicted.damping, band)
    return ModalResult(test_est, pred_est, band, s["weighting"])



run = identify_modes_stage
