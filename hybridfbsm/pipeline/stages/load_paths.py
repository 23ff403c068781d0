"""The load-paths stage: the force through each bearing direction per unit input force.

:func:`load_paths` -> :class:`LoadPaths`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..result import JobResult, Setup


@dataclass
class LoadPaths:
    """Force through each bearing direction per unit input force.

    ``forces`` maps 'bearing:dir' to an (n_f, n_in) complex array (N/N);
    ``inputs`` names the columns (the test's input names).
    """

    freq: np.ndarray
    forces: dict
    inputs: list
    connector_forces: object | None = None  # coupling.forces.ConnectorForces they came from (reused by power)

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
        j = self.inputs.index(input) if isinstance(input, str) else int(input)
        return plot_bearing_forces(self.freq, self.forces, j,
                                   title=title or f"Bearing forces per unit {self.inputs[j]} force", ax=ax)

    def summary(self) -> dict:
        """``dominant_path``."""
        return {"dominant_path": self.dominant()}



def plot_bearing_forces(freq, forces: dict, input: int, *, title: str = "", ax=None):
    """Magnitude of every path's force (``"bearing:dir"`` -> (n_f, n_in)) for input column ``input``; the figure.

    The one builder of this figure: :meth:`LoadPaths.plot` and the report's load-paths section.
    """
    from ... import plots

    curves = [(k, freq, v[:, input]) for k, v in forces.items()]
    return plots.plot_frf_magnitudes(curves, title=title, ylabel="|F_bearing / F_in| (-)", ax=ax)


def bearing_forces(st: Setup, inputs: list) -> dict:
    """Force through each bearing direction per unit input force.

    The force of a connector row is ``Z (T_a u_a - T_b u_b)``: the relative
    motion of its two sides at the spring point (through the rigid offset
    when the spring point is off the shaft node), cross terms of a full
    impedance matrix included. Rigid rows (no impedance) give no force here.

    Returns
    -------
    dict
        'bearing:dir' -> (n_f, n_in) complex array, N/N (N m/N for a rotational row).
    """
    from ...coupling.forces import connector_forces

    return connector_forces(st.assembly, inputs).by_row()


def load_paths(res: JobResult) -> LoadPaths:
    """Bearing forces per unit force of each test input."""
    from ...coupling.forces import connector_forces

    st = res.setup
    names = res.input_names
    coupled = res.prediction.coupled if res.prediction is not None else None
    cf = connector_forces(st.assembly, st.test_inputs, coupled=coupled)  # selected from the prediction's coupling
    return LoadPaths(res.inputs.freq, cf.by_row(), [names[d.label] for d in st.test_inputs], cf)



run = load_paths
