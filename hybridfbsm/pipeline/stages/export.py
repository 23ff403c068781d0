"""The export stage: the coupled prediction and the bearing forces of a job run, as a :class:`hybridfbsm.export.Export`.

The stage adapter between the job and :mod:`hybridfbsm.export` (which knows no job).
"""
from __future__ import annotations

from dataclasses import replace

from ...dofs import Dof, DofTable
from ...errors import ConfigError
from ...export import Export
from ..result import JobResult
from .load_paths import bearing_forces
from .predict import coupled_frf


def export(res: JobResult):
    """The coupled prediction at the test DOFs (and ``[output] export`` extra outputs), and the bearing forces.

    Returns
    -------
    hybridfbsm.export.Export
    """
    return prediction_export(res)


def _with_coord(d: Dof, inp) -> Dof:
    """``d`` with global coordinates (m): hull DOFs from the test file's geometry, shaft DOFs from the model."""
    if d.group == "shaft":
        xyz = inp.shaft_model.nodes.get(d.node)
        return d if xyz is None else replace(d, coord=tuple(float(v) for v in xyz))
    for t in list(inp.test_frf.outputs) + list(inp.hull_frf.outputs):
        if t.node == d.node and t.coord is not None:
            return replace(d, coord=tuple(float(v) for v in inp.hull_frame.point_to_global(t.coord)))
    return d




def prediction_export(res) -> Export:
    """The :class:`Export` of a job run (stages up to load paths run)."""

    st, inp = res.setup, res.inputs
    kind = res.job.settings.output.kind
    extra = []
    for x in res.job.settings.output.export:
        try:
            extra.append(Dof.parse(x))
        except Exception as exc:
            raise ConfigError(f"{res.job.path}: [output] export: {x!r} is not a DOF label such as "
                              f"'shaft/5:+Y' ({exc})") from None
    outs = list(dict.fromkeys(list(st.test_outputs) + extra))
    if len(outs) == len(st.test_outputs):
        frf = res.prediction.frf
    else:
        frf = coupled_frf(res, outs, st.test_inputs, kind)
    frf = replace(frf, outputs=DofTable([_with_coord(d, inp) for d in frf.outputs]),
                  inputs=DofTable([_with_coord(d, inp) for d in frf.inputs]), source="hybridfbsm prediction")
    names = res.input_names
    forces = res.load_paths.forces if res.load_paths is not None else bearing_forces(st, st.test_inputs)
    return Export(frf, forces, [names[d.label] for d in st.test_inputs])


run = export
