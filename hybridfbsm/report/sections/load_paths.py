"""Report section of the load-paths stage: bearing forces per unit input force and path shares."""
from __future__ import annotations

from ...pipeline.result import JobResult
from ...pipeline.stages.load_paths import plot_bearing_forces
from ..document import Report


def _bearing_section(rep: Report, res: JobResult):
    lp = res.load_paths
    rep.heading("Load paths through the bearings")
    for j, d_in in enumerate(res.setup.test_inputs):
        name = lp.inputs[j]
        rep.figure(f"bearing_forces_{name}", plot_bearing_forces,
                   "Force through each bearing direction, k (u_hull - u_shaft).", lp.freq, lp.forces, j,
                   title=f"Bearing forces per unit {name} force at the propeller ({d_in.label})")
    rep.table("bearing_paths", lp.to_frame(), "RMS over the band of the bearing force per unit input force, "
              "and each path's share")
    rep.text("Dominant path: " + "; ".join(f"{k} excitation -> {v}" for k, v in lp.dominant().items()) + ".")
