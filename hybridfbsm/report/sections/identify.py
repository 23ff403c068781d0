"""Report section of the identification stage: estimates, verdicts, convergence, before/after FRFs."""
from __future__ import annotations

from ... import plots
from ...pipeline.result import JobResult
from ..document import Report
from .common import _ylabel


def _identify_section(rep: Report, res: JobResult):
    """Bearing identification: estimates, verdicts, convergence and before/after FRFs (docs/bearing_id.md)."""
    idn = res.identify
    if idn is None:
        return
    from ...bearing_id.result import plot_history

    rep.heading("Bearing identification")
    for msg in idn.warnings:
        rep.text(msg, "warn")
    from ...bearing_id.result import ci95_method

    method = ci95_method(idn.settings, idn.instrument, idn.model_form)
    rep.table("identified", idn.to_frame(), "Estimated bearing stiffnesses (N/m), factor on the nominal and 95 % "
              f"interval: {method}. sd_log_* split the standard deviation of log(k) into the residual, instrument "
              "and model-form (shaft tolerance) parts. Directions the test cannot see have no value and "
              "a reason.")
    for k, f in enumerate(idn.fits):
        rep.text(f"{f.band_hz[0]:g}-{f.band_hz[1]:g} Hz: {'converged' if f.converged else 'NOT converged'} "
                 f"({f.message}) after {len(f.history)} evaluations in {f.rounds} round(s); RMS weighted log misfit "
                 f"{f.rms_nominal:.3g} (nominal) -> {f.rms_final:.3g} (identified) over {f.n_points} residuals.")
        if len(f.labels):
            import pandas as pd

            rep.table(f"identify_correlation_{k}", pd.DataFrame(f.correlation, index=f.labels, columns=f.labels),
                      "Correlation of the estimates", float_format="{:.3f}")
        panels = idn.comparison_panels(k)
        if panels:
            rep.figure(f"identify_frfs_{k}", plots.plot_frf_panels, "Test, nominal prediction and prediction with "
                       "the identified bearings, at the pairs the identification improved most.", panels,
                       suptitle="Before / after bearing identification", ylabel=_ylabel(f.predicted_updated))
    rep.figure("identify_history", plot_history, "Misfit at each evaluation (every round).", idn.histories())
    rep.table("identify_pairs", idn.pair_frame(), "RMS log misfit per test pair used, nominal and identified")
    if idn.pairs_left_out:
        rep.text(f"{len(idn.pairs_left_out)} test pairs left out: their median |log(prediction / test)| at the "
                 f"nominal exceeds {idn.settings['max_pair_misfit']:g} (cross-plane channels the nominal model "
                 "cannot represent): " + ", ".join(f"{o}/{i} ({m:g})" for o, i, m in idn.pairs_left_out) + ".", "note")
