"""The coupled prediction and the bearing forces, written where a lab's own tools can read them.

The report folder holds:

* ``predicted.uff``: the coupled FRFs (the job's ``[output] kind``, SI) at
  the test's outputs and inputs plus the ``[output] export`` extra outputs,
  as UFF datasets 151, 164, 2411 (node geometry, global frame, m) and one
  dataset 58 per output/input pair;
* ``predicted.h5``: the same FRFs in our HDF5 schema (docs/formats.md);
* ``bearing_forces.csv``: the force through each bearing row per unit
  input force (N/N; N m/N for a rotational row), one column pair (real,
  imaginary) per row and input; the same data as the report's load paths.

``hybridfbsm inspect predicted.uff`` and ``pyuff.UFF("predicted.uff")`` read
them back.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .dofs import Dof, DofTable
from .errors import ConfigError
from .frf import FRF


@dataclass(eq=False)
class Export:
    """Predicted FRFs and bearing forces to write.

    Attributes
    ----------
    predicted : FRF
    forces : dict
        'bearing:dir' -> (n_f, n_in) complex (N/N).
    inputs : list of str
        Names of the force columns.
    """

    predicted: FRF
    forces: dict
    inputs: list

    def write(self, folder) -> list[Path]:
        """Write predicted.uff, predicted.h5 and bearing_forces.csv into ``folder``; returns the paths."""
        from . import importers

        folder = Path(folder)
        paths = [folder / "predicted.uff", folder / "predicted.h5", folder / "bearing_forces.csv"]
        importers.write(self.predicted, paths[0], description="hybridfbsm coupled prediction")
        importers.write(self.predicted, paths[1])
        self._forces_csv(paths[2])
        return paths

    def _forces_csv(self, path: Path):
        freq = self.predicted.freq
        cols, head = [freq], ["freq_hz"]
        for k, v in self.forces.items():
            for j, name in enumerate(self.inputs):
                cols += [v[:, j].real, v[:, j].imag]
                head += [f"{k} per {name} re", f"{k} per {name} im"]
        tmp = path.with_name(f".{path.name}.tmp")
        np.savetxt(tmp, np.column_stack(cols), delimiter=",", header=",".join(head), comments="",
                   fmt="%.12e")
        tmp.replace(path)

    def summary(self) -> dict:
        """JSON part: what is exported."""
        return {"export": {"files": ["predicted.uff", "predicted.h5", "bearing_forces.csv"],
                           "outputs": self.predicted.outputs.labels, "inputs": self.predicted.inputs.labels}}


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
    from .stages import bearing_forces

    st, inp = res.setup, res.inputs
    kind = res.job.table("output").get("kind", "accelerance")
    extra = []
    for x in res.job.table("output").get("export", []):
        try:
            extra.append(Dof.parse(x))
        except Exception as exc:
            raise ConfigError(f"{res.job.path}: [output] export: {x!r} is not a DOF label such as "
                              f"'shaft/5:+Y' ({exc})") from None
    outs = list(dict.fromkeys(list(st.test_outputs) + extra))
    if len(outs) == len(st.test_outputs):
        frf = res.prediction.frf
    else:
        frf = st.assembly.couple(outs, st.test_inputs, kind=kind, diagnostics=False).frf
    frf = replace(frf, outputs=DofTable([_with_coord(d, inp) for d in frf.outputs]),
                  inputs=DofTable([_with_coord(d, inp) for d in frf.inputs]), source="hybridfbsm prediction")
    names = res.input_names
    forces = res.load_paths.forces if res.load_paths is not None else bearing_forces(st, st.test_inputs)
    return Export(frf, forces, [names[d.label] for d in st.test_inputs])
