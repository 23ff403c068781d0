"""The setup stage: virtual points, shaft FRFs, connectors and the assembly.

:func:`setup` -> :class:`~hybridfbsm.pipeline.result.Setup`.
"""
from __future__ import annotations

import warnings

import numpy as np

from ...coupling import Assembly, Substructure
from ...dofs import Dof, DofTable
from ...errors import ConfigError, DofMismatchError, HybridFBSMWarning
from ...interface import Frame, apply_virtual_points
from ...uncertainty.model import HybridModel
from ..result import Inputs, Setup
from .bearings import _bearing_connector, _points
from .inputs import _group_of, _Key, unconnected_bearings


# ----------------------------------------------------------------------------- frames and labels
def to_global(frame: Frame, dof: Dof, group: str) -> Dof:
    """Global DOF of a local DOF whose axis maps onto one global axis."""
    rot = dof.axis >= 3
    v = frame.rotation[:, dof.axis % 3] * dof.sign * (frame.handedness if rot else 1.0)
    k = int(np.argmax(np.abs(v)))
    if not np.isclose(abs(v[k]), 1.0, atol=1e-9):
        raise ConfigError(f"DOF {dof.label} of {group!r} is not along a global axis in the declared frame")
    return Dof(dof.node, k + 3 * rot, int(np.sign(v[k])), group)


# ----------------------------------------------------------------------------- stage 2: setup
def setup(inp: Inputs) -> Setup:
    """Virtual points on the hull, shaft FRFs at the DOFs needed, connectors, assembly.

    The outputs and inputs of the prediction are the test's (hull channels
    mapped to the global frame), or, in a prediction-only job (no
    ``[test]``), those of ``[prediction]``.
    """
    job = inp.job
    cfg = job.settings
    with _Key(job, "[[hull.virtual_points]]"):
        points = _points(inp)
        vp = apply_virtual_points(inp.hull_frf, points, keep_others=True)
    n_dof = {p.node: p.n_dof for p in points}
    cons, iface_shaft, rows = [], [], {}
    for k, spec in enumerate(cfg.connection):
        b = inp.bearings[spec.bearing]
        hull_node = spec.hull_node
        if not any(d.node == hull_node for d in vp.frf.outputs):
            raise DofMismatchError(f"{job.path}: [[connection]] #{k + 1} ({spec.bearing!r}): hull_node = "
                                   f"{hull_node} is neither a virtual point nor a measured node of the hull")
        with _Key(job, f"[[connection]] #{k + 1} ({spec.bearing!r})"):
            con, dirs, shaft_dofs = _bearing_connector(b, hull_node, inp.freq, spec.translations_only,
                                                       n_dof.get(hull_node))
        cons.append(con)
        rows[con.name] = dirs
        iface_shaft += shaft_dofs
    t_out, t_in = _test_dofs(inp) if inp.test_frf is not None else _prediction_dofs(inp, iface_shaft)
    model = inp.shaft_model
    wanted = [Dof.parse(x) if isinstance(x, str) else x for x in iface_shaft] + t_out + t_in
    wanted += [_shaft_dof(job, model, x, "[shaft] extra_dofs") for x in cfg.shaft.extra_dofs]
    wanted += [_shaft_dof(job, model, x, "[output] export", "shaft") for x in cfg.output.export]
    sweep_outputs = {k: [_shaft_dof(job, model, x, f"[[sweep]] #{k + 1} outputs") for x in sw.outputs]
                     for k, sw in enumerate(cfg.sweep)}
    wanted += [d for dofs in sweep_outputs.values() for d in dofs]
    shaft_dofs = DofTable(list(dict.fromkeys(d for d in wanted if d.group == "shaft")))
    labels = [d.label for d in shaft_dofs]
    with _Key(job, "[shaft] config"):
        shaft_frf = inp.shaft_model.frf(inp.freq, labels, labels, kind="receptance")
    shaft = Substructure("shaft", shaft_frf)
    subs = [Substructure("hull", vp.frf, frame=inp.hull_frame), shaft]
    notes = []
    free = unconnected_bearings(job, inp.bearings)
    if free:
        notes.append(f"{job.path}: bearing(s) {', '.join(free)} of {inp.files['shaft'].name} have no "
                     "[[connection]]: left free (not joined to the hull)")
        warnings.warn(notes[-1], HybridFBSMWarning, stacklevel=2)
    return Setup(Assembly(subs, cons), cons, vp, t_out, t_in, rows, notes=notes,
                 input_names=_input_names(job, model, t_in), sweep_outputs=sweep_outputs,
                 points=tuple(points), hybrid=HybridModel(inp.hull_frf, "hull", points, [shaft], cons, inp.hull_frame))


def _input_names(job, model, t_in: list) -> dict:
    """Input label -> name, from ``[test] input_names`` (or ``[prediction]``; keys may be layout names)."""
    table = "test" if job.settings.test is not None else "prediction"
    given = {_shaft_dof(job, model, k, f"[{table}] input_names", "shaft").label: v
             for k, v in getattr(job.settings, table).input_names.items()}
    return {d.label: given.get(d.label, d.label) for d in t_in}


def _shaft_dof(job, model, label, where: str, group: str = "") -> Dof:
    """A global DOF from a job label; a shaft node may be named by its layout name ("shaft/stern_bearing:+Y")."""
    with _Key(job, f"{where}: {label!r}"):
        text = str(label)
        grp, _, rest = text.rpartition("/")
        if (grp or group) == "shaft" or (not grp and rest.rpartition(":")[0].strip() in model.named_nodes):
            return model.dof(rest).with_group("shaft")
        return Dof.parse(text, group or None) if group else Dof.parse(text)


def _test_dofs(inp: Inputs) -> tuple[list[Dof], list[Dof]]:
    """Global outputs and inputs of the test FRF; ``[test] input_names`` must name test inputs."""
    job = inp.job
    t_out = [to_global(inp.hull_frame, d, "hull") if _group_of(job, d) == "hull" else d.with_group("shaft")
             for d in inp.test_frf.outputs]
    t_in = [d.with_group(_group_of(job, d)) for d in inp.test_frf.inputs]
    if any(d.group != "shaft" for d in t_in):
        raise ConfigError(f"{inp.files['test']}: test inputs must be on the shaft (got {[str(d) for d in t_in]})")
    labels = [d.label for d in t_in]
    for key in job.settings.test.input_names:
        label = _shaft_dof(job, inp.shaft_model, key, "[test] input_names", "shaft").label
        if label not in labels:
            raise ConfigError(f"{job.path}: [test] input_names: {key!r} is not an input of the test file "
                              f"{inp.files['test'].name}; its inputs are {labels}")
    return t_out, t_in


def _prediction_dofs(inp: Inputs, iface_shaft: list) -> tuple[list[Dof], list[Dof]]:
    """Outputs and inputs of a prediction-only job: ``[prediction] inputs`` (shaft) and ``outputs``.

    Outputs default to the inputs and the shaft side of every bearing.
    """
    job, model = inp.job, inp.shaft_model
    pt = job.settings.prediction
    t_in = [_shaft_dof(job, model, x, "[prediction] inputs", "shaft") for x in (pt.inputs if pt else ())]
    if not t_in:
        raise ConfigError(f"{job.path}: a job without [test] needs [prediction] inputs = [shaft DOF labels]")
    given = pt.outputs
    if given:
        t_out = [_shaft_dof(job, model, x, "[prediction] outputs") for x in given]
    else:
        t_out = list(dict.fromkeys(t_in + [Dof.parse(x) if isinstance(x, str) else x for x in iface_shaft]))
    return t_out, t_in



def run(res) -> Setup:
    """The stage entry: :func:`setup` of the job's inputs."""
    return setup(res.inputs)
