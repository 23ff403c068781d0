"""Report section of the setup stage: the virtual points and the substructures' driving points."""
from __future__ import annotations

import numpy as np

from ... import plots
from ...pipeline.result import JobResult
from ..document import Report


def _vp_section(rep: Report, res: JobResult):
    rep.heading("Virtual points at the bearing seats")
    rep.table("virtual_points", res.setup.vp_frame(),
              "Share of the measured seat channels explained by rigid seat motion (1 = perfectly rigid)")


def _substructure_section(rep: Report, res: JobResult):
    st, freq = res.setup, res.inputs.freq
    w2 = (2 * np.pi * freq) ** 2
    curves = []
    hull = st.assembly.subs["hull"]
    for c in st.connectors:
        d = c.dofs_a[0]
        y = hull.receptance(freq, None, [d], [d])[:, 0, 0]
        curves.append((f"hull seat {d.full_label} (measured, VP)", freq, w2 * y))
    shaft = st.assembly.subs["shaft"]
    for d in _shaft_driving_points(st):
        y = shaft.receptance(freq, None, [d], [d])[:, 0, 0]
        curves.append((f"shaft {d.full_label} (model, free)", freq, w2 * y))
    rep.heading("Substructure FRFs")
    rep.figure("substructures", plots.plot_frf_magnitudes, "Hull: measured FRFs reduced to the bearing-seat virtual "
               "points (global frame); shaft: FE model with free bearings.", curves,
               title="Driving-point accelerance of the substructures", ylabel="|A| ((m/s^2)/N)")


def _shaft_driving_points(st) -> list:
    """The shaft's driving points to show: the prediction's shaft inputs, else each bearing's first shaft DOF."""
    dofs = [d for d in st.test_inputs if d.group == "shaft"]
    if not dofs:
        dofs = [c.dofs_b[0] for c in st.connectors if c.dofs_b and c.dofs_b[0].group == "shaft"]
    return list(dict.fromkeys(dofs))[:4]
