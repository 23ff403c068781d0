"""Report section of the reliability stage: reliability of the virtual-point DOFs."""
from __future__ import annotations

from ...pipeline.result import JobResult
from ..document import Report
from .common import _file_label


def vp_reliability_section(rep: Report, res: JobResult):
    """Per seat: the reliability of the virtual-point DOFs (table + figure) and the flagged connector rows."""
    rel = res.reliability
    if rel is None:
        return
    rep.heading("Reliability of the virtual-point DOFs")
    rep.table("vp_reliability", rel.to_frame(),
              f"Per seat and DOF: median noise-to-signal ratio over the band (noise from the coherence, else the "
              f"rigid-fit residual), non-reciprocity of the driving-point block (0 = reciprocal), and whether a "
              f"connector row uses a DOF above the threshold {rel.threshold:g}")
    for seat in rel.seats:
        rep.figure(f"vp_reliability_{_file_label(seat)}", rel.plot(seat),
                   f"{seat}: noise-to-signal ratio per virtual-point DOF (dashed: rotations); dotted line: "
                   "the threshold")
    for f in rel.flagged:
        rep.text(f"Connector {f['connector']} row {f['row']} uses {f['dof']} of {f['seat']}: noise-to-signal "
                 f"{f['nsr']:.3g} > {rel.threshold:g}. Its coupled terms are mostly noise.", "warn")
    for note in rel.notes:
        rep.text(note, "note")
