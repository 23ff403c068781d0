"""Typed result of the job's uncertainty stage (:func:`hybridfbsm.stage_uncertainty.uncertainty`).

The measured hull FRFs' random error carried through the virtual points and
the coupling: 95 % bands on the predicted FRFs, the bearing forces and path
shares and the predicted peak frequencies and damping, first order always
and by Monte Carlo when the job asks. Numbers only: ``summary()`` gives the
``uncertainty`` part of ``summary.json``, ``to_frame()`` the per-mode table,
``plot()`` a predicted FRF with its band and the test on top.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class UncertaintyResult:
    """Bands of the prediction from the measured FRFs' variance.

    Attributes
    ----------
    settings : dict
        ``method``, ``variance_from`` (text), ``n_samples``, ``seed``, ``level``, ``where`` (MC workers).
    frf : hybridfbsm.uncertainty.LinearResult
        First-order variance of the predicted FRFs at the test's outputs and inputs.
    band : hybridfbsm.uncertainty.Band
        First-order 95 % band on their magnitudes.
    noise_dominated : (n_f, n_out, n_in) bool
        The 95 % band's half-width reaches the value (the band spans 0).
    coverage : dict
        ``fraction`` of the test values with coherence > 0.9 inside the band, ``n`` counted.
    forces : LinearResult
        First-order variance of the bearing forces per unit input force (rows "bearing:dir").
    shares : dict
        First-order path shares: ``shares`` (m, n_in), ``share_band`` (2, m, n_in), ``share_std``.
    peaks : hybridfbsm.uncertainty.PeakBands
        First-order bands on the predicted peaks (the job's CMIF picker, half-power refinement).
    modes : list of dict
        Per paired mode: tag, test and model frequency (Hz), error %, 95 % half-width % of the
        predicted frequency, ``explained`` (|error| within it), ``share_explained`` (min(1, half-width/|error|)).
    input_names : list of str
        Names of the inputs (columns).
    mc : dict or None
        With Monte Carlo: ``agreement`` and ``robust_agreement`` (median, p95, max of
        |sigma_MC / sigma_lin - 1| on values with SNR > 10), ``force_agreement``, ``band``,
        ``coverage``, ``shares``, ``peaks``, ``seconds``.
    """

    settings: dict
    frf: object
    band: object
    noise_dominated: np.ndarray
    coverage: dict
    forces: object
    shares: dict
    peaks: object
    modes: list
    input_names: list
    mc: dict | None = None

    def to_frame(self):
        """Paired modes: frequency error against the predicted frequency's 95 % half-width."""
        import pandas as pd

        return pd.DataFrame(self.modes)

    def share_frame(self):
        """Path shares per input with their first-order (and Monte Carlo) 95 % intervals."""
        import pandas as pd

        rows = []
        for j, name in enumerate(self.input_names):
            for r, path in enumerate(self.forces.outputs):
                row = {"excitation": name, "bearing:direction": path, "share": self.shares["shares"][r, j],
                       "share_low": self.shares["share_band"][0, r, j],
                       "share_high": self.shares["share_band"][1, r, j]}
                if self.mc is not None:
                    row.update(mc_share_low=self.mc["shares"]["share_band"][0, r, j],
                               mc_share_high=self.mc["shares"]["share_band"][1, r, j])
                rows.append(row)
        return pd.DataFrame(rows)

    def worst(self) -> dict | None:
        """The paired mode with the largest |frequency error| (None without pairs)."""
        return max(self.modes, key=lambda m: abs(m["error_percent"])) if self.modes else None

    def plot(self, output: int, input: int, test=None, ax=None, title: str = ""):
        """Predicted |FRF| with its 95 % band (and the test's |FRF| on top); returns the figure."""
        b = self.band
        curve = test.data[:, output, input] if test is not None else None
        return plot_band(b.freq, b.value[:, output, input], b.lower[:, output, input], b.upper[:, output, input],
                         curve, title=title or f"{self.frf.outputs[output]} per {self.frf.inputs[input]}", ax=ax)

    def summary(self) -> dict:
        """``uncertainty``: settings, noise-dominated share, band coverage, per-mode explanation, agreement."""
        worst = self.worst()
        out = {"method": self.settings["method"], "variance_from": self.settings["variance_from"],
               "level": self.settings["level"],
               "noise_dominated_fraction": float(self.noise_dominated.mean()),
               "band_coverage": {"fraction": self.coverage["fraction"], "n": self.coverage["n"]},
               "modes": self.modes,
               "n_explained": int(sum(m["explained"] for m in self.modes)),
               "worst_error_percent": worst["error_percent"] if worst else None,
               "worst_half_width_percent": worst["half_width_percent"] if worst else None,
               "worst_share_explained": worst["share_explained"] if worst else None,
               "path_shares": {name: {p: [float(self.shares["share_band"][0, r, j]), float(self.shares["shares"][r, j]),
                                          float(self.shares["share_band"][1, r, j])]
                                      for r, p in enumerate(self.forces.outputs)}
                               for j, name in enumerate(self.input_names)}}
        if self.mc is not None:
            out["monte_carlo"] = {"n_samples": self.settings["n_samples"], "seed": self.settings["seed"],
                                  "agreement": self.mc["agreement"], "robust_agreement": self.mc["robust_agreement"],
                                  "force_agreement": self.mc["force_agreement"],
                                  "band_coverage": {"fraction": self.mc["coverage"]["fraction"],
                                                    "n": self.mc["coverage"]["n"]}}
        return {"uncertainty": out}


def plot_band(freq, value, lower, upper, test=None, title: str = "", ylabel: str = "|H| (SI)", ax=None):
    """A magnitude with its band (shaded) and, optionally, a test curve on top; log y; returns the figure.

    Parameters
    ----------
    freq : (n_f,) Hz
    value, lower, upper : (n_f,) magnitudes (SI)
    test : (n_f,) complex or None
    """
    from .plots import _axes

    fig, ax = _axes(ax)
    floor = np.maximum(lower, 1e-3 * np.nanmin(value[value > 0]) if np.any(value > 0) else 1e-30)
    ax.fill_between(freq, floor, upper, color="#8c8", alpha=0.5, lw=0, label="95 % band (measurement noise)")
    ax.semilogy(freq, value, color="#262", lw=1.0, label="prediction")
    if test is not None:
        ax.semilogy(freq, np.abs(test), color="#c30", lw=0.8, label="test")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, loc="best")
    return fig


__all__ = ["UncertaintyResult", "plot_band"]
