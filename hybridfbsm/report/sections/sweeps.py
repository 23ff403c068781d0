"""Report section of the sweeps stage: peak tracks against each swept bearing stiffness."""
from __future__ import annotations

from ...pipeline.result import JobResult
from ...pipeline.stages.sweeps import plot_sweep
from ..document import Report


def _sweep_section(rep: Report, res: JobResult):
    if not res.sweeps:
        return
    rep.heading("Bearing stiffness sweeps")
    for k, sw in enumerate(res.sweeps):
        vals = sw.values
        name = f"sweep_{k + 1}_{sw.bearing}"  # two sweeps may vary one bearing
        rep.figure(name, plot_sweep, "Each line follows one peak over the sweep; grey dots are every peak at "
                   "every value.", *sw.figure_data())
        table = sw.to_frame()
        rep.table(name, table, f"Peak tracks against {sw.bearing} stiffness ({vals[0]:.0e}-{vals[-1]:.0e} N/m)")
        rep.table(f"{name}_peaks", sw.peaks_frame(), "Every peak at every swept value", float_format="{:.5g}",
                  inline=False)
        if len(table):
            big = table.loc[table["shift_percent"].abs().idxmax()]
            rep.text(f"{sw.name}: the most sensitive peak moves from {big.track_start_hz:.1f} to "
                     f"{big.track_end_hz:.1f} Hz ({big.shift_percent:+.0f} %); the median shift of all tracks is "
                     f"{table['shift_percent'].abs().median():.1f} %.")
        else:
            rep.text(f"{sw.name}: no peak could be followed over 60 % of the swept range; every peak at every "
                     f"value is in tables/{name}_peaks.csv.", "warn")
        _sweep_condition(rep, sw)


def _sweep_condition(rep: Report, sw):
    """Interface conditioning at the extreme values of a sweep, with any warnings."""
    parts = [f"{c:.3g} at {v:.3g} N/m" for v, (c, _) in sw.condition.items()]
    msgs = [m for _, (_, ms) in sw.condition.items() for m in ms]
    rep.text(f"{sw.name}: largest interface condition number " + ", ".join(parts) + "."
             + (" " + "; ".join(msgs) if msgs else ""), "warn" if msgs else "note")
