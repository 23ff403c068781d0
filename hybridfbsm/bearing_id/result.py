"""Typed results of a bearing identification: estimates, verdicts, before/after FRFs."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Estimate", "BandFit", "IdentifyResult", "plot_history", "ci95_method"]


def ci95_method(settings: dict, instrument: bool, model_form: bool = False) -> str:
    """How the 95 % intervals were made (``instrument``: with the instrument term; ``model_form``: with the shaft
    tolerance), for summary.json and the report."""
    out = f"cluster-robust (sandwich) covariance of the Jacobian over frequency blocks of {settings['block_hz']:g} Hz"
    if model_form:
        out += (f", plus the shaft model's stated frequency tolerance ({100 * settings['shaft_tolerance']:g} %, "
                "shaft_tolerance) propagated to first order")
    if not instrument:
        return out + ("; the instrument tolerances are left out (all zero, no draws, or no bootstrap given)"
                      + ("" if model_form else ": residual scatter only"))
    return (out + ", plus the instrument tolerances of both tests (sensors {orientation_deg:g} deg rms and "
            "{position_mm:g} mm, hits {tilt_deg:g} deg and {impact_position_mm:g} mm) by a first-order parametric "
            "bootstrap of {instrument_draws} draws (seed {instrument_seed}); docs/bearing_id.md").format(**settings)


@dataclass
class Estimate:
    """One bearing direction: its stiffness estimate (N/m) and 95 % interval, or why it has none.

    ``value``/``ci95_*`` are None when ``identifiable`` is False; ``reason``
    then says why. ``loss_factor``/``loss_ci95`` are set when the loss
    factor was estimated. ``sd_log`` splits the standard deviation of
    ``log(value)`` into its ``residual`` (sandwich), ``instrument``
    (tolerances) and ``model_form`` (stated shaft-model tolerance) parts; the
    interval is ``value x exp(+-1.96 sqrt(sum of squares))``.
    """

    bearing: str
    direction: str
    nominal: float
    identifiable: bool
    reason: str = ""
    value: float | None = None
    ci95_low: float | None = None
    ci95_high: float | None = None
    sensitivity: float = 0.0
    loss_factor: float | None = None
    loss_ci95: tuple | None = None
    band_hz: tuple | None = None
    sd_log: dict | None = None

    @property
    def factor(self) -> float | None:
        """Estimate over nominal."""
        return None if self.value is None else self.value / self.nominal

    def summary(self) -> dict:
        """The entry of ``summary.json``'s ``identified`` list."""
        out = {"bearing": self.bearing, "direction": self.direction, "value": self.value,
               "ci95_low": self.ci95_low, "ci95_high": self.ci95_high, "identifiable": self.identifiable,
               "nominal": self.nominal, "factor": self.factor,
               "factor_ci95": None if self.value is None else [self.ci95_low / self.nominal,
                                                                self.ci95_high / self.nominal]}
        if not self.identifiable:
            out["reason"] = self.reason
        if self.loss_factor is not None:
            out["loss_factor"] = self.loss_factor
            out["loss_factor_ci95"] = list(self.loss_ci95)
        if self.band_hz is not None:
            out["band_hz"] = list(self.band_hz)
        if self.sd_log is not None:
            out["sd_log"] = dict(self.sd_log)
        return out


@dataclass
class BandFit:
    """The fit over one frequency band: estimates, correlation, convergence and before/after misfit."""

    band_hz: tuple
    estimates: list
    correlation: np.ndarray
    labels: list
    converged: bool
    message: str
    history: list
    cost_nominal: float
    cost_final: float
    rms_nominal: float
    rms_final: float
    n_points: int
    n_blocks: int
    rounds: int
    predicted_nominal: object = None
    predicted_updated: object = None
    singular_values: np.ndarray | None = None
    round_starts: list = field(default_factory=list)

    def summary(self) -> dict:
        """Fit statistics for ``summary.json``."""
        return {"band_hz": list(self.band_hz), "converged": self.converged, "evaluations": len(self.history),
                "cost_nominal": self.cost_nominal, "cost_final": self.cost_final,
                "rms_log_misfit_nominal": self.rms_nominal, "rms_log_misfit_final": self.rms_final,
                "points": self.n_points, "frequency_blocks": self.n_blocks, "rounds": self.rounds,
                "singular_values_relative": [] if self.singular_values is None
                else [float(x) for x in self.singular_values],
                "correlation": {"parameters": self.labels, "matrix": np.round(self.correlation, 4).tolist()}}


@dataclass
class IdentifyResult:
    """Every band's fit, the pairs used and left out, the settings, the warnings."""

    fits: list
    pairs_used: list
    pairs_left_out: list
    settings: dict
    test: object = None
    warnings: list = field(default_factory=list)
    seconds: float = 0.0
    instrument: bool = False
    model_form: bool = False

    @property
    def estimates(self) -> list:
        """Every estimate of every band, in order."""
        return [e for f in self.fits for e in f.estimates]

    def summary(self) -> dict:
        """``identified`` (the list of estimates) and ``identify`` (fit statistics) for ``summary.json``."""
        return {"identified": [e.summary() for e in self.estimates],
                "identify": {"fits": [f.summary() for f in self.fits], "pairs_used": len(self.pairs_used),
                             "pairs_left_out": [list(p) for p in self.pairs_left_out],
                             "settings": dict(self.settings), "warnings": list(self.warnings),
                             "seconds": round(self.seconds, 3),
                             "ci95": ci95_method(self.settings, self.instrument, self.model_form)}}

    def to_frame(self):
        """The estimates as a table (pandas)."""
        import pandas as pd

        rows = []
        for e in self.estimates:
            band = "" if e.band_hz is None else f"{e.band_hz[0]:g}-{e.band_hz[1]:g}"
            rows.append({"bearing": e.bearing, "direction": e.direction, "band_hz": band,
                         "nominal_N_per_m": e.nominal, "estimate_N_per_m": e.value,
                         "ci95_low_N_per_m": e.ci95_low, "ci95_high_N_per_m": e.ci95_high, "factor": e.factor,
                         "factor_ci95_low": None if e.value is None else e.ci95_low / e.nominal,
                         "factor_ci95_high": None if e.value is None else e.ci95_high / e.nominal,
                         "sd_log_residual": None if e.sd_log is None else e.sd_log["residual"],
                         "sd_log_instrument": None if e.sd_log is None else e.sd_log["instrument"],
                         "sd_log_model_form": None if e.sd_log is None else e.sd_log.get("model_form", 0.0),
                         "loss_factor": e.loss_factor,
                         "loss_ci95_low": None if e.loss_ci95 is None else e.loss_ci95[0],
                         "loss_ci95_high": None if e.loss_ci95 is None else e.loss_ci95[1],
                         "sensitivity": e.sensitivity, "identifiable": e.identifiable, "reason": e.reason})
        frame = pd.DataFrame(rows)
        return frame.drop(columns="band_hz") if not any(r["band_hz"] for r in rows) else frame

    def pair_frame(self, fit: int = 0):
        """RMS log misfit (nominal and updated) per output/input pair used, worst nominal first (pandas)."""
        import pandas as pd

        f = self.fits[fit]
        test = self.test
        rows = []
        for o_label, i_label in self.pairs_used:
            o, i = test.outputs.labels.index(o_label), test.inputs.labels.index(i_label)
            band = (test.freq >= f.band_hz[0] - 1e-9) & (test.freq <= f.band_hz[1] + 1e-9)
            t = test.data[band, o, i]
            nom = np.log(f.predicted_nominal.data[band, o, i] / t)
            upd = np.log(f.predicted_updated.data[band, o, i] / t)
            rows.append({"output": o_label, "input": i_label, "rms_log_nominal": float(np.sqrt(np.mean(abs(nom) ** 2))),
                         "rms_log_updated": float(np.sqrt(np.mean(abs(upd) ** 2)))})
        out = pd.DataFrame(rows)
        return out.sort_values("rms_log_nominal", ascending=False, ignore_index=True) if len(out) else out

    def comparison_panels(self, fit: int = 0, n: int = 4) -> list:
        """Test, nominal and updated FRF magnitudes of the ``n`` pairs the update improved most.

        Returns panels for :func:`hybridfbsm.plots.plot_frf_panels`: (title, [(label, freq, values)]).
        """
        f, test = self.fits[fit], self.test
        table = self.pair_frame(fit)
        if not len(table):
            return []
        table = table.assign(gain=table.rms_log_nominal - table.rms_log_updated).sort_values("gain", ascending=False)
        panels = []
        for _, row in table.head(n).iterrows():
            o, i = test.outputs.labels.index(row.output), test.inputs.labels.index(row.input)
            # the test as a wide grey band under thin prediction lines: the identified curve follows it
            # closely, and neither may hide the other
            panels.append((f"{row.input} -> {row.output}", [
                ("test", test.freq, test.data[:, o, i], {"color": "0.55", "lw": 3.0, "alpha": 0.6}),
                ("nominal", f.predicted_nominal.freq, f.predicted_nominal.data[:, o, i],
                 {"color": "C1", "lw": 0.9, "ls": "--"}),
                ("identified", f.predicted_updated.freq, f.predicted_updated.data[:, o, i],
                 {"color": "C0", "lw": 1.0})]))
        return panels

    def plot(self, ax=None):
        """Convergence history: misfit cost per evaluation, each band (matplotlib Figure)."""
        return plot_history(self.histories(), ax=ax)

    def histories(self) -> list:
        """(band label, misfit per evaluation, index of each round's first evaluation) of each fit."""
        return [(f"{f.band_hz[0]:g}-{f.band_hz[1]:g} Hz", [h[0] for h in f.history], list(f.round_starts))
                for f in self.fits]


def plot_history(histories, ax=None):
    """Misfit per evaluation, one curve per band: ``histories`` is a list of (label, costs[, round starts]).

    A new round (after a verdict, with the unidentifiable directions set back to their nominal
    values, so the misfit jumps up) starts at a dotted line.
    """
    from ..plots import _axes

    fig, ax = _axes(ax)
    for label, costs, *starts in histories:
        ax.semilogy(np.arange(1, len(costs) + 1), costs, marker="o", ms=3, label=label)
        for k, s in enumerate((starts[0] if starts else [])[1:], start=2):
            ax.axvline(s + 0.5, color="0.5", lw=0.8, ls=":")
            ax.text(s + 1, 0.97, f"round {k}: unidentifiable directions at nominal", rotation=90, va="top",
                    fontsize=7, color="0.35", transform=ax.get_xaxis_transform())
    ax.set_xlabel("misfit evaluation")
    ax.set_ylabel("misfit (half sum of squares)")
    ax.set_title("Bearing identification: convergence", fontsize=10)
    ax.grid(True, which="both", lw=0.3, alpha=0.6)
    ax.legend(fontsize=8)
    return fig
