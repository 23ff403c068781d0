"""The reliability stage: how reliable the virtual-point DOFs are that each connector row uses.

:func:`reliability` -> :class:`hybridfbsm.reliability.ReliabilityResult` (the result class is the domain's).
"""
from __future__ import annotations

import warnings

from ...reliability import ReliabilityResult
from ..result import JobResult
from .bearings import _points, neglected_by_translations_only


def reliability(res: JobResult):
    """Per-seat reliability of the virtual-point DOFs; warns on connector rows that use noisy DOFs.

    Returns
    -------
    hybridfbsm.reliability.ReliabilityResult
    """
    from ...errors import UnreliableDofWarning
    from ...interface import frame_map
    from ...reliability import ReliabilityResult, seat_reliability

    inp, st = res.inputs, res.setup
    threshold = res.job.settings.reliability.nsr_max
    points = st.points or _points(inp)
    seats = {vp.name: seat_reliability(inp.hull_frf, vp, st.vp_result.frf) for vp in points}
    by_node = {vp.node: vp.name for vp in points}
    out = ReliabilityResult(seats, threshold)
    band = f"{inp.freq[0]:g}-{inp.freq[-1]:g} Hz"
    for c in st.connectors:
        for r, terms in enumerate(c.terms("a")):
            hull = [d for d, w in terms if d.group == "hull" and w != 0]
            local, _ = frame_map(inp.hull_frame, hull)
            for d in local:
                seat = by_node.get(d.node)
                if seat is None:
                    continue
                s = seats[seat]
                v = float(s.nsr_median[s.dofs.index(d.label)])
                if v <= threshold:
                    continue
                out.flagged.append({"connector": c.name, "row": st.interface_rows[c.name][r], "seat": seat,
                                    "dof": d.label, "nsr": v})
                warnings.warn(f"connector {c.name!r} row {st.interface_rows[c.name][r]} uses DOF {d.label} of seat "
                              f"{seat!r}: noise-to-signal {v:.3g} (median over {band}) > {threshold:g}; weight the "
                              "virtual point (weights = 'noise'), add sensors, or couple translations only",
                              UnreliableDofWarning, stacklevel=2)
    for spec in res.job.settings.connection:
        if spec.translations_only:
            out.notes.append(neglected_by_translations_only(inp.bearings[spec.bearing], inp.freq))
    return out




run = reliability

__all__ = ["reliability", "run", "ReliabilityResult"]
