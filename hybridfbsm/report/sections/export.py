"""Report section of the export stage: the exported prediction files."""
from __future__ import annotations

from ...pipeline.result import JobResult
from ..document import Report


def export_section(rep: Report, res: JobResult):
    """The exported prediction files (written into the report folder)."""
    ex = res.export
    if ex is None:
        return
    rep.heading("Exported prediction")
    rep.text(f"predicted.uff (UFF 151/164/2411/58) and predicted.h5 hold the coupled {ex.predicted.kind} at "
             f"{len(ex.predicted.outputs)} outputs x {len(ex.predicted.inputs)} inputs; bearing_forces.csv the "
             f"{len(ex.forces)} bearing-row forces per unit input force.", "note")
    u = res.uncertainty
    if u is not None:
        rep.text("predicted.h5 also holds the first-order bands per value: std (standard deviation of the complex "
                 "value), lower_95 and upper_95 (the 95 % band on its magnitude), NaN where there is no band "
                 "(docs/formats.md); mode_frequency_bands.csv and peak_frequency_bands.csv give the 95 % "
                 "frequency bands per paired mode and per predicted peak.", "note")
    rep.attach("export", lambda folder: ex.write(folder, u))
