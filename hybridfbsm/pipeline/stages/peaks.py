"""The peaks stage: peaks of the predicted and the test FRFs (:func:`find_peaks` -> :class:`PeakResult`)."""
from __future__ import annotations

from dataclasses import dataclass

from ...frf import FRF
from ..result import JobResult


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



def _cmif_peaks(frf: FRF, prominence: float):
    from ...peaks import pick_peaks

    return pick_peaks(frf, method="cmif", n_curves=min(2, len(frf.inputs)), prominence=prominence)


def find_peaks(res: JobResult) -> PeakResult:
    """Peaks of the predicted and of the test FRFs (first two CMIF curves)."""
    from ...peaks import PeakTable

    prominence = res.job.settings.peaks.prominence
    test = res.inputs.test_frf
    return PeakResult(_cmif_peaks(res.prediction.frf, prominence),
                      _cmif_peaks(test, prominence) if test is not None else PeakTable.empty())



run = find_peaks
