"""The prediction stage: coupled FRFs at the test's DOFs (:func:`predict` -> :class:`Prediction`)."""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ...errors import IllConditionedWarning
from ..result import JobResult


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
        from ... import plots

        return plots.plot_condition(self.result.freq, self.result.cond, threshold=threshold, ax=ax)

    def summary(self) -> dict:
        """``max_condition_number`` and ``condition_warnings``."""
        cond = self.result.cond
        return {"max_condition_number": float(np.nanmax(cond)) if cond is not None else None,
                "condition_warnings": list(self.cond_messages)}



def predict(res: JobResult) -> Prediction:
    """Coupled FRFs at the test's outputs and inputs, in the job's kind; interface warnings kept."""
    st = res.setup
    kind = res.job.settings.output.kind
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IllConditionedWarning)
        pred = st.assembly.couple(st.test_outputs, st.test_inputs, kind=kind)
    msgs = [str(w.message) for w in caught if issubclass(w.category, IllConditionedWarning)]
    for w in caught:  # record=True captures every warning: pass the others on
        if not issubclass(w.category, IllConditionedWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return Prediction(pred, msgs)



run = predict
