"""Report section of the prediction stage: coupled FRFs against the test, the bearing-side responses,
interface conditioning."""
from __future__ import annotations

import numpy as np

from ... import plots
from ...pipeline.result import JobResult
from ..document import Report
from .common import _file_label, _show_outputs, _ylabel
from .modal import _modal_section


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
    if cor.level_offset_db is not None:
        rep.text(cor.level_note or f"Level of the test's FRFs over the prediction's: {cor.level_offset_db:+.1f} dB "
                 "(median over the lines and the output-input pairs).", "warn" if cor.level_note else "note")
    rep.table("peak_pairs", cor.frf_frame(), "FRF peaks of the test paired with predicted peaks by frequency "
              "(error % = 100 (model - test) / test); tag / model_tag: the identified test (T<k>) / predicted "
              "(P<k>) mode within 1 % of the peak")
    _modal_section(rep, res)

def _mode_marks(freq_hz, tags, close: float = 0.01) -> list[tuple[float, str]]:
    """Figure marks of modes: one per group of close modes ("P1-P3" at their mean frequency)."""
    from ...correlate import close_groups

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

def _condition_section(rep: Report, res: JobResult):
    pred = res.prediction.result
    rep.heading("Interface conditioning")
    if pred.cond is not None:
        rep.figure("condition", plots.plot_condition, "", pred.freq, pred.cond, threshold=1e8)
    msgs = res.prediction.cond_messages
    rep.text("; ".join(msgs) if msgs else "No line exceeded the condition-number threshold (1e8).",
             "warn" if msgs else "note")
