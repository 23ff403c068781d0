"""The prediction stage: coupled FRFs at the test's DOFs (:func:`predict` -> :class:`Prediction`).

The stage couples once for every row and column the job's later stages ask
of the same assembly on the same grid (:func:`coupling_request`): the modal
stage's extra references, the connector DOFs of the load paths, power flow
and uncertainty, the export's extra outputs. They select from
:attr:`Prediction.coupled` (:func:`coupled_frf`) instead of coupling again.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ...coupling.results import CoupledResult
from ...dofs import Dof
from ...errors import IllConditionedWarning
from ..result import JobResult, Setup


@dataclass
class Prediction:
    """The coupled FRFs at the test's DOFs (a coupling ``CoupledResult``) and the interface warnings.

    ``coupled`` is the one coupling of the job's assembly (a receptance
    ``CoupledResult``, m/N, with its input ``sets``) at the rows and input
    sets of :func:`coupling_request`; ``result`` its
    selection at the test's outputs and inputs in the job's kind, with the
    interface condition number per line.
    """

    result: object
    cond_messages: list
    coupled: object = None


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



def reference_dofs(st: Setup) -> list[Dof]:
    """The test's inputs plus every other translation of their node(s) that the shaft model has.

    A prediction costs nothing more at another hub direction; an extra
    reference lets the estimator separate modes that the test's own inputs
    excite alike (the two bending planes).
    """
    shaft = st.assembly.subs["shaft"]
    have = {(d.node, d.axis) for d in shaft.inputs}
    refs = list(st.test_inputs)
    for node in dict.fromkeys(d.node for d in st.test_inputs):
        for axis in range(3):
            if (node, axis) in have and not any(d.node == node and d.axis == axis for d in refs):
                refs.append(Dof(node, axis, 1, "shaft"))
    return refs


def coupling_request(res: JobResult) -> tuple[list, list]:
    """Outputs and input sets (global DOFs) of the job's one coupling of its assembly on its grid.

    Outputs: the test's, the connector DOFs (for the connector forces) and
    the ``[output] export`` DOFs named with their substructure, each
    coordinate once. Input sets, each solved on its own (so a stage's
    selection equals a coupling of its own inputs to the last bit): the
    test's inputs; the modal stage's references (:func:`reference_dofs`)
    when they are more; the connector DOFs when the job has an enabled
    ``[uncertainty]`` (its first-order propagation needs the coupled
    receptance there).
    """
    st = res.setup
    side = _unique([d for c in st.assembly.connectors for s in "ab" for row in c.terms(s) for d, _ in row])
    export = []
    for x in res.job.settings.output.export:
        try:
            d = Dof.parse(x)
        except Exception:  # noqa: BLE001 - reported by the export stage
            continue
        if d.group:
            export.append(d)
    sets = [list(st.test_inputs)]
    if "shaft" in st.assembly.subs and res.inputs.test_frf is not None:
        refs = reference_dofs(st)
        if len(refs) > len(st.test_inputs):
            sets.append(refs)
    if res.job.settings.uncertainty is not None:      # [uncertainty] present and enabled
        sets.append(side)
    return _unique(list(st.test_outputs) + side + export), sets


def _unique(dofs: list) -> list:
    """``dofs`` with each coordinate (group, node, axis) once, the first kept."""
    first = {}
    for d in dofs:
        first.setdefault(d.key, d)
    return list(first.values())


def coupled_frf(res: JobResult, outputs, inputs, kind: str = "receptance"):
    """Coupled FRF of the job's assembly at ``outputs`` x ``inputs`` (an FRF of ``kind``).

    Selected from the prediction's coupling when it holds them, else
    coupled here (without diagnostics).
    """
    pred = res.prediction
    got = pred.coupled.select(outputs, inputs) if pred is not None and pred.coupled is not None else None
    if got is not None:
        return got.to_kind(kind)
    return res.setup.assembly.couple(outputs, inputs, kind=kind, diagnostics=False).frf


def predict(res: JobResult) -> Prediction:
    """Coupled FRFs at the test's outputs and inputs, in the job's kind; interface warnings kept.

    One coupling for the rows and columns of :func:`coupling_request`.
    """
    st = res.setup
    kind = res.job.settings.output.kind
    outs, sets = coupling_request(res)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IllConditionedWarning)
        coupled = st.assembly.couple(outs, sets[0], kind="receptance", input_sets=sets[1:])
    frf = coupled.frf.sel(st.test_outputs, st.test_inputs).to_kind(kind)
    pred = CoupledResult(frf, coupled.cond, coupled.warnings, coupled.connectors)
    msgs = [str(w.message) for w in caught if issubclass(w.category, IllConditionedWarning)]
    for w in caught:  # record=True captures every warning: pass the others on
        if not issubclass(w.category, IllConditionedWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return Prediction(pred, msgs, coupled)



run = predict
