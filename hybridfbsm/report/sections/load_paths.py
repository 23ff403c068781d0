"""Report section of the load-paths stage: bearing forces per unit input force and path shares."""
from __future__ import annotations

from ... import plots
from ...pipeline.result import JobResult
from ..document import Report


def _bearing_section(rep: Report, res: JobResult):
    lp = res.load_paths
    rep.heading("Load paths through the bearings")
    for j, d_in in enumerate(res.setup.test_inputs):
        name = lp.inputs[j]
        curves = [(k, lp.freq, v[:, j]) for k, v in lp.forces.items()]
        rep.figure(f"bearing_forces_{name}", plots.plot_frf_magnitudes,
                   "Force through each bearing direction, k (u_hull - u_shaft).", curves,
                   title=f"Bearing forces per unit {name} force at the propeller ({d_in.label})",
                   ylabel="|F_bearing / F_in| (-)")
    rep.table("bearing_paths", lp.to_frame(), "RMS over the band of the bearing force per unit input force, "
              "and each path's share")
    rep.text("Dominant path: " + "; ".join(f"{k} excitation -> {v}" for k, v in lp.dominant().items()) + ".")
