"""The job's uncertainty stage: the measured hull FRFs' variance through the coupling (``[uncertainty]``).

The variance of each measured entry comes from its coherence and the number
of averages, or from the job's noise model (``docs/uncertainty.md`` s. 1). It
is carried to first order (always; cheap) into bands on the predicted FRFs,
the bearing forces and path shares and the predicted peaks, and, when
``method`` is ``"monte_carlo"`` or ``"both"``, by a seeded Monte Carlo on
local processes or the Dask scheduler the job names, which checks the first
order (agreement figures on values with SNR > 10).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from ... import uncertainty as unc
from ...errors import ConfigError, DofMismatchError, FormatError, GridError
from ..settings import N_FIRST_ORDER, UNCERTAINTY_METHODS

METHODS = UNCERTAINTY_METHODS
LEVEL = 0.95
Z95 = 1.959963984540054  # two-sided 95 % normal quantile
#: relative window pairing a sample's peak (or the job's fitted peak) with a nominal half-power peak
PEAK_WINDOW = 0.05


# ----------------------------------------------------------------------------- the stage's result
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
        A test FRF drawn as its magnitude (SI).
    title, ylabel : str
        Axes title and y label.
    ax : matplotlib Axes, optional
        Axes to draw on (default: a new figure from :func:`hybridfbsm.plots.new_figure`).
    """
    from ...plots import _axes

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



def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)


def settings(job) -> dict | None:
    """The ``[uncertainty]`` table checked and with defaults (``job.settings.uncertainty`` as a dict, parsed
    when the job was read); None when it is absent or not enabled."""
    cfg = job.settings.uncertainty
    return None if cfg is None else cfg.as_dict()


def _coherence_from(job, hull, path) -> np.ndarray:
    """The coherence of the hull FRFs from a companion file with the same channels and FRFs."""
    from ... import importers

    sub = {}
    if importers.detect_format(path) == "hdf5":  # only the hull's lines and channels (a large file: issue 20)
        sub = {"band": (hull.freq[0] - 1e-6, hull.freq[-1] + 1e-6), "outputs": tuple(hull.outputs.labels),
               "inputs": tuple(hull.inputs.labels)}
    try:
        other = importers.read(path, **sub)
    except DofMismatchError as exc:
        raise DofMismatchError(f"{path}: the coherence file lacks a channel of the hull FRFs: {exc}") from None
    except GridError:
        raise FormatError(f"{path}: its lines do not include the hull FRFs' lines "
                          f"{hull.freq[0]:g}-{hull.freq[-1]:g} Hz") from None
    if other.coherence is None:
        raise FormatError(f"{path}: [uncertainty] coherence_file has no coherence (HDF5 'coherence' dataset, "
                          "UFF function type 6 or a CSV 'coherence' column)")
    try:
        other = other.sel(outputs=hull.outputs.labels, inputs=hull.inputs.labels)
    except DofMismatchError as exc:
        raise DofMismatchError(f"{path}: the coherence file lacks a channel of the hull FRFs: {exc}") from None
    k = np.searchsorted(other.freq, hull.freq)
    k = np.clip(k, 0, len(other.freq) - 1)
    if not np.allclose(other.freq[k], hull.freq, rtol=0, atol=1e-6):
        raise FormatError(f"{path}: its lines do not include the hull FRFs' lines "
                          f"{hull.freq[0]:g}-{hull.freq[-1]:g} Hz")
    if other.units != "SI":
        raise FormatError(f"{path}: the coherence file gives no units; it must be a copy of {hull.source} with units")
    data = other.to_kind(hull.kind).data[k]
    if np.max(np.abs(data - hull.data)) > 1e-4 * np.max(np.abs(hull.data)):
        raise FormatError(f"{path}: its FRFs differ from the hull file's {hull.source}: the coherence must belong "
                          "to the same measurement")
    return other.coherence[k]


def measured_variance(res, cfg: dict):
    """The hull FRF (with its coherence when weighting) and ``E|dH|^2`` of each entry."""
    hull = res.inputs.hull_frf
    if cfg["weighting"]:
        if cfg["coherence_file"]:
            path = res.job.file("uncertainty", "coherence_file")
            hull = hull.replace(coherence=_coherence_from(res.job, hull, path))
            var = unc.frf_variance(hull.replace(source=str(path)), n_averages=cfg["n_averages"], dataset="coherence")
        else:
            var = unc.frf_variance(hull, n_averages=cfg["n_averages"], dataset="coherence")
        return hull, var, f"coherence, {cfg['n_averages']} averages"
    noise = cfg["noise"]
    var = unc.frf_variance(hull, relative=float(noise.get("relative", 0.0)), floor=float(noise.get("floor", 0.0)))
    return hull, var, f"noise model: relative {noise.get('relative', 0):g}, floor {noise.get('floor', 0):g} SI"


def peak_estimator(job, n_inputs: int) -> unc.PickPeaks:
    """The job's peak picker (first two CMIF curves, its prominence), refined from the indicator (half power).

    The job's own refinement (a rational-fraction fit, about 2 s a call)
    is too slow to repeat per sample; the half-power estimate of the same
    peaks costs milliseconds.
    """
    prominence = job.settings.peaks.prominence
    return unc.PickPeaks("cmif", (("n_curves", min(2, n_inputs)), ("prominence", prominence), ("refine", "halfpower")))


def explain_modes(correlation, peaks: unc.PeakBands) -> list[dict]:
    """Per paired mode: |frequency error| against the 95 % half-width of the predicted frequency.

    The half-width is ``1.96 std`` of the predicted peak's frequency over
    the samples (first order or Monte Carlo); the job's fitted peak is
    matched to the nearest sampled estimator's peak within 5 %.
    """
    if correlation is None:  # a prediction-only job pairs nothing
        return []
    table = correlation.to_frame()
    if table is None:
        table = correlation.frf_frame()
    out = []
    for row in table.to_dict(orient="records"):
        f_m = float(row["model_freq_hz"])
        j = int(np.argmin(np.abs(peaks.frequency - f_m))) if len(peaks.frequency) else -1
        near = j >= 0 and abs(peaks.frequency[j] - f_m) <= PEAK_WINDOW * f_m
        half = 100 * Z95 * peaks.frequency_std[j] / f_m if near else np.nan
        err = float(row["error_percent"])
        out.append({"tag": row["tag"], "test_freq_hz": float(row["test_freq_hz"]), "model_freq_hz": f_m,
                    "error_percent": err, "half_width_percent": float(half) if np.isfinite(half) else None,
                    "explained": bool(np.isfinite(half) and abs(err) <= half),
                    "share_explained": float(min(1.0, half / abs(err))) if np.isfinite(half) and err else None,
                    "found_fraction": float(peaks.found[j]) if near else 0.0})
    return out


class _JobStatistic:
    """Monte Carlo statistic: predicted FRFs (complex64), their peaks, and the bearing forces of one sample."""

    def __init__(self, outputs, inputs, kind, estimator):
        self.outputs, self.inputs, self.kind, self.estimator = list(outputs), list(inputs), kind, estimator

    def __call__(self, model, measured):
        frf = model.couple(self.outputs, self.inputs, self.kind, measured)
        forces = unc.connector_forces(model, self.inputs, measured)[1]
        return frf.data.astype(np.complex64), self.estimator(frf), forces


def _monte_carlo(model, var, cfg, outs, ins, kind, estimator, client, lin, forces, test) -> dict:
    t0 = time.perf_counter()
    stat = _JobStatistic(outs, ins, kind, estimator)
    samples = unc.monte_carlo(model, var, stat, cfg["n_samples"], cfg["seed"], workers=cfg["workers"],
                              scheduler=client, progress=True)
    frfs = np.array([s[0] for s in samples]).astype(np.complex128)
    f_samples = np.array([s[2] for s in samples])
    f0, z0 = estimator(model.couple(outs, ins, kind))
    band = unc.sample_band(lin.freq, lin.value, frfs, LEVEL)
    shares0 = unc.path_shares(forces.value)
    shares = np.array([unc.path_shares(s) for s in f_samples])
    q = np.percentile(shares, [50 * (1 - LEVEL), 50 * (1 + LEVEL)], axis=0)
    return {"agreement": unc.agreement(lin.std, unc.sample_std(frfs), lin.value),
            "robust_agreement": unc.agreement(lin.std, unc.robust_std(frfs), lin.value),
            "force_agreement": unc.agreement(forces.std, unc.sample_std(f_samples), forces.value),
            "band": band, "coverage": _coverage(band, test),
            "shares": {"shares": shares0, "share_band": q, "share_std": shares.std(axis=0)},
            "peaks": unc.bands._peak_stats(f0, z0, [s[1] for s in samples], PEAK_WINDOW, LEVEL),
            "seconds": time.perf_counter() - t0}


def _coverage(band, test) -> dict:
    if test is None:
        return {"fraction": None, "n": 0, "note": "prediction-only job: no test to cover"}
    if test.coherence is None:
        return {"fraction": None, "n": 0, "note": f"{test.source}: no coherence; coverage not computed"}
    cov = unc.band_coverage(band, test, min_coherence=0.9)
    return {"fraction": cov["fraction"], "n": cov["n"]}


def uncertainty(res) -> UncertaintyResult | None:
    """The ``[uncertainty]`` stage (None when the job has no enabled ``[uncertainty]`` table)."""
    cfg = settings(res.job)  # res.job.settings.uncertainty, as a dict
    if cfg is None:
        return None
    mc = cfg["method"] != "linear"
    client, own = None, False
    if mc and cfg["scheduler"]:
        # connect before any work: an unreachable scheduler fails within the timeout
        client, own = unc.montecarlo._connect(cfg["scheduler"], 5.0)
    try:
        return _run(res, cfg, client)
    finally:
        if own:
            client.close()


def _run(res, cfg, client) -> UncertaintyResult:
    out, model, var = _first_order_part(res, cfg)
    _finish(out, res)
    if cfg["method"] != "linear":
        st = res.setup
        outs, ins = [d.full_label for d in st.test_outputs], [d.full_label for d in st.test_inputs]
        out.mc = _monte_carlo(model, var, cfg, outs, ins, res.prediction.frf.kind, peak_estimator(res.job, len(ins)),
                              client, out.frf, out.forces, res.inputs.test_frf)
        if cfg["method"] == "monte_carlo":  # the Monte Carlo peaks explain the errors
            out.modes = explain_modes(res.correlation, out.mc["peaks"])
    return out


def _first_order_part(res, cfg):
    """Everything of the stage but the Monte Carlo and the pairing with the test's modes.

    Needs only the job, inputs, setup and prediction of ``res``. Returns the
    result (``modes`` empty), the model and the variance.
    """
    st, inp = res.setup, res.inputs
    hull, var, source = measured_variance(res, cfg)
    # the prediction's coupling is the nominal: selected from, not coupled again
    model = replace(unc.HybridModel.from_setup(inp, st), measured=hull,
                    nominal=getattr(res.prediction, "coupled", None))
    kind = res.prediction.frf.kind
    outs = [d.full_label for d in st.test_outputs]
    ins = [d.full_label for d in st.test_inputs]
    first = unc.first_order(model, var, outs, ins, kind)
    lin = unc.LinearResult(first.freq, first.value, first.variance(), first.outputs, first.inputs, kind)
    band = unc.linear_band(lin, LEVEL)
    ff = unc.first_order_forces(model, var, ins)
    forces = unc.LinearResult(ff.freq, ff.value, ff.variance(), ff.outputs, ff.inputs, "force")
    n, seed = cfg["n_samples"], cfg["seed"]
    estimator = peak_estimator(res.job, len(ins))
    peaks, shares = unc.linear_peak_and_share_bands(first, ff, res.prediction.frf, n, seed,
                                                    estimator=estimator, window=PEAK_WINDOW, level=LEVEL)
    names = [res.input_names[d.label] for d in st.test_inputs]
    where = "linear" if cfg["method"] == "linear" else (cfg["scheduler"] or f"{cfg['workers'] or 'all'} local workers")
    out = UncertaintyResult({"method": cfg["method"], "variance_from": source, "n_samples": n, "seed": seed,
                             "level": LEVEL, "where": where},
                            lin, band, unc.noise_dominated(band), _coverage(band, inp.test_frf), forces, shares,
                            peaks, [], names)
    return out, model, var


def _finish(out: UncertaintyResult, res):
    """Pair the first-order peak bands with the test's modes (needs the correlation stage)."""
    out.modes = explain_modes(res.correlation, out.peaks)


# ----------------------------------------------------------------------------- ahead, in a worker
def start(res, pool):
    """Start the stage's first-order part in ``pool`` as soon as the prediction exists.

    Returns a future for :func:`finish`, or None when the stage has nothing
    to start early (no ``[uncertainty]``, a Monte Carlo, a settings error:
    these run in the stage itself). The inputs, setup and prediction are
    pickled here, so later stages cannot change what the worker sees.
    """
    import pickle

    try:
        cfg = settings(res.job)
    except ConfigError:
        return None  # reported by the stage, in its turn
    if pool is None or cfg is None or cfg["method"] != "linear":
        return None
    # without the input hashes: the worker needs none, and pickling them would wait for the background
    # hash of every input file (about 1 s for a 1.3 GB hull) before the worker could start
    inputs = replace(res.inputs, hashes={})
    parts = (res.job, res.version, inputs, res.setup, res.prediction)
    return pool.submit(_worker, pickle.dumps(parts, protocol=pickle.HIGHEST_PROTOCOL))


def _worker(payload: bytes):
    """In a worker process: the first-order part and the warnings it raised."""
    import pickle
    import warnings

    from ..result import JobResult

    job, version, inputs, setup, prediction = pickle.loads(payload)
    res = JobResult(job, version)
    res.inputs, res.setup, res.prediction = inputs, setup, prediction
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = _first_order_part(res, settings(job))[0]
    return out, [(str(w.message), w.category) for w in caught]


def finish(res, future) -> UncertaintyResult | None:
    """The stage's result: from the ``future`` of :func:`start` when there is one, else computed here.

    The worker's warnings are raised again here; a worker that died is
    replaced by computing the stage in this process.
    """
    import warnings
    from concurrent.futures.process import BrokenProcessPool

    if future is None:
        return uncertainty(res)
    try:
        out, caught = future.result()
    except BrokenProcessPool:
        return uncertainty(res)
    for message, category in caught:
        warnings.warn(message, category, stacklevel=2)
    _finish(out, res)
    return out


run = uncertainty

__all__ = ["UncertaintyResult", "plot_band", "uncertainty", "run", "start", "finish", "settings", "measured_variance",
           "peak_estimator", "explain_modes", "METHODS", "N_FIRST_ORDER"]
