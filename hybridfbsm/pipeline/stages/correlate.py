"""The correlation stage: pair the peaks and modes of the test and the prediction.

:func:`correlate` -> :class:`CorrelationResult`.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from ...errors import DofMismatchError, HybridFBSMWarning
from ...frf import FRF
from ..result import Inputs, JobResult
from .modal import ModalResult, mode_tags, nearest_tags


@dataclass
class CorrelationResult:
    """Test against prediction: FRF peaks by frequency, identified modes by frequency and MAC.

    Parameters
    ----------
    test_freq, test_damping : (n_t,) arrays
        FRF peaks of the test (Hz, damping ratio).
    model_freq : (n_m,) array
        Predicted FRF peaks (Hz).
    frf_pairs : (n, 2) int array
        (test peak, predicted peak) pairs by frequency.
    peak_tags, model_peak_tags : lists of str
        Tag (T<k> / P<k>) of the identified mode each test / predicted peak
        lies on ("" when none within 1 %).
    modes : ModalResult or None
        The identified test and predicted modes.
    mac : (n_T, n_P) array or None
        MAC of the identified test shapes against the predicted ones.
    mode_pairs : (n, 2) int array or None
        (test mode, predicted mode) pairs
        (:func:`hybridfbsm.correlate.pair_modes_global`).
    pair_score : (n,) array or None
        Shape score of each pair (:func:`hybridfbsm.correlate.close_mode_scores`:
        the MAC for isolated modes, the angle to the other side's close-mode span).
    automac_test, automac_predicted : arrays or None
    file_modes : ModalModel or None
        Modes of the job's modal file in the band, at the test outputs.
    file_mac, file_pairs, file_score : arrays or None
        The modal file's modes against the identified test modes.
    note : str
        Why a pairing was not done, when it was not.
    unpaired : list of dict
        Every identified mode left unpaired: ``side`` ("test" or
        "prediction"), ``tag``, ``freq_hz`` and ``reason`` (no partner in
        window, MAC below threshold, claimed by a closer partner).
    level_offset_db : float or None
        Level of the test's FRFs over the prediction's (dB): per output and
        input pair the median over the lines of ``20 log10 |test| / |prediction|``,
        then the median over the pairs (:func:`level_offset_db`).
    level_note : str
        The warning given when that offset exceeds :data:`LEVEL_WARN_DB`.
    """

    test_freq: np.ndarray
    test_damping: np.ndarray
    model_freq: np.ndarray
    frf_pairs: np.ndarray
    peak_tags: list = field(default_factory=list)
    model_peak_tags: list = field(default_factory=list)
    modes: ModalResult | None = None
    mac: np.ndarray | None = None
    mode_pairs: np.ndarray | None = None
    pair_score: np.ndarray | None = None
    automac_test: np.ndarray | None = None
    automac_predicted: np.ndarray | None = None
    file_modes: object | None = None
    file_mac: np.ndarray | None = None
    file_pairs: np.ndarray | None = None
    file_score: np.ndarray | None = None
    note: str = ""
    unpaired: list = field(default_factory=list)
    level_offset_db: float | None = None
    level_note: str = ""

    def frf_frame(self):
        """Test FRF peaks paired with predicted peaks (error % = 100 (model - test) / test), mode tags."""
        from ...correlate import paired_table

        tags = self.peak_tags or [""] * len(self.test_freq)
        table = paired_table(self.test_freq, self.test_damping, self.model_freq, self.frf_pairs, tags=tags)
        model_tags = self.model_peak_tags or [""] * len(self.model_freq)
        table.insert(table.columns.get_loc("model_mode"), "model_tag",
                     [model_tags[j] for j in table["model_mode"]])
        return table

    def to_frame(self):
        """Paired identified modes: tags, frequencies, damping, error %, MAC, subspace MAC; None without modes."""
        if self.mode_pairs is None:
            return None
        m = self.modes
        return _pair_table(m.test, m.predicted, self.mode_pairs, self.mac, self.pair_score, m.test_tags,
                           m.predicted_tags)

    def file_frame(self):
        """The modal file's modes (F<k>) paired with the identified test modes (T<k>); None without a file."""
        if self.file_pairs is None:
            return None
        from ...correlate import paired_table

        fm = self.file_modes
        table = paired_table(fm.freq_hz, fm.damping, self.modes.test.frequency_hz, self.file_pairs, self.file_mac,
                             tags=mode_tags(fm.n_modes, "F"))
        table.insert(table.columns.get_loc("model_mode"), "test_tag",
                     [self.modes.test_tags[j] for j in table["model_mode"]])
        table = table.rename(columns={"test_mode": "file_mode", "test_freq_hz": "file_freq_hz",
                                      "test_damping": "file_damping", "model_mode": "test_mode",
                                      "model_freq_hz": "test_freq_hz"})
        table["test_damping"] = self.modes.test.damping[table["test_mode"].to_numpy(int)]
        table["subspace_mac"] = _score_column(table["file_mode"], self.file_pairs, self.file_score)
        return table.drop(columns=["file_mode", "test_mode"])  # 0-based indices; the F<k> and T<k> tags name them

    def plot(self, ax=None):
        """The MAC of the identified test modes against the predicted modes; returns the figure."""
        from ... import plots

        return plots.plot_mac(self.mac, *self.mac_labels(), title="MAC: identified test vs predicted modes",
                              ax=ax)

    def mac_labels(self) -> tuple[list[str], list[str]]:
        """Row (T<k> and Hz) and column (P<k> and Hz) labels of the MAC."""
        m = self.modes
        return ([f"{t} {f:.1f}" for t, f in zip(m.test_tags, m.test.frequency_hz, strict=True)],
                [f"{t} {f:.1f}" for t, f in zip(m.predicted_tags, m.predicted.frequency_hz, strict=True)])

    def errors(self) -> np.ndarray:
        """|frequency error| (%) of the mode pairs."""
        table = self.to_frame()
        return np.abs(table["error_percent"].to_numpy(float)) if table is not None and len(table) else np.array([])

    def summary(self) -> dict:
        """``frf_peak_pairs``, ``test_level_offset_db`` and, with identified modes, the paired modes, their
        counts and worst figures."""
        out = {"frf_peak_pairs": self.frf_frame().to_dict(orient="records")}
        if self.level_offset_db is not None:
            out["test_level_offset_db"] = self.level_offset_db
        if self.mode_pairs is None:
            return out
        table, err = self.to_frame(), self.errors()
        out.update({"paired_modes": table.to_dict(orient="records"), "n_test_modes": int(self.modes.test.n_modes),
                    "n_predicted_modes": int(self.modes.predicted.n_modes), "n_paired": int(len(self.mode_pairs)),
                    "max_abs_error_percent": float(err.max()) if len(err) else None,
                    "min_pair_subspace_mac": float(table["subspace_mac"].min()) if len(table) else None,
                    "unpaired_modes": [r for r in self.unpaired if r["side"] == "test"]})
        files = self.file_frame()
        if files is not None:
            out.update({"modal_file_pairs": files.to_dict(orient="records"),
                        "n_modal_file_modes": int(self.file_modes.n_modes), "n_modal_file_paired": len(files)})
        return out


def _score_column(index_column, pairs, score) -> list:
    by_test = {int(i): float(s) for (i, _), s in zip(pairs, score, strict=True)}
    return [by_test[int(i)] for i in index_column]


def _pair_table(test, model, pairs, mac_matrix, score, test_tags, model_tags):
    """Paired identified modes: tag, test_freq_hz, test_damping, model_tag, model_freq_hz, model_damping,
    error_percent, mac, subspace_mac (by test frequency; the T<k> and P<k> tags name the modes)."""
    from ...correlate import paired_table

    table = paired_table(test.frequency_hz, test.damping, model.frequency_hz, pairs, mac_matrix, tags=test_tags)
    table.insert(table.columns.get_loc("model_mode"), "model_tag", [model_tags[j] for j in table["model_mode"]])
    table.insert(table.columns.get_loc("model_freq_hz") + 1, "model_damping",
                 model.damping[table["model_mode"].to_numpy(int)])
    table["subspace_mac"] = _score_column(table["test_mode"], pairs, score)
    return table.drop(columns=["test_mode", "model_mode"])



def svd_shapes(frf: FRF, peak_freqs) -> np.ndarray:
    """First left singular vector of the FRF matrix at each peak line (n_out, n_peaks)."""
    out = []
    for f in peak_freqs:
        k = int(np.argmin(np.abs(frf.freq - f)))
        u, _, _ = np.linalg.svd(frf.data[k], full_matrices=False)
        out.append(u[:, 0])
    return np.array(out).T if out else np.zeros((len(frf.outputs), 0))


def _file_shapes(modal, inp: Inputs) -> np.ndarray:
    """Shapes of the job's modal file on the rows (and signs) of the test FRF outputs, (n_out, n_modes)."""
    try:
        idx, sign = modal.dofs.locate(inp.test_frf.outputs)
    except DofMismatchError as exc:
        raise DofMismatchError(f"{inp.files['test_modal']}: the modal fit lacks a DOF of the test FRFs "
                               f"{inp.files['test']}: {exc}") from None
    return modal.shapes[idx] * sign[:, None]


#: |test level - prediction level| (dB, median over pairs) above which the job warns: a factor 2, far above
#: a coupling's typical level error (0.3 dB on the sample) and far below a unit slip (g for m/s^2: 19.8 dB)
LEVEL_WARN_DB = 6.0


def level_offset_db(test: FRF, pred: FRF) -> float | None:
    """Level of ``test`` over ``pred`` (dB): the median over output and input pairs of the median over the
    lines of ``20 log10 |test| / |pred|`` (lines where either is zero or not finite left out).

    Medians, so that resonances, anti-resonances and cross-axis pairs near the noise floor do not
    decide it. None when the shapes differ or no line is usable.
    """
    a, b = np.abs(test.data), np.abs(pred.data)
    if a.shape != b.shape:
        return None
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where((a > 0) & (b > 0) & np.isfinite(a) & np.isfinite(b), 20 * np.log10(a / b), np.nan)
    ok = ~np.all(np.isnan(r), axis=0)
    if not ok.any():
        return None
    return float(np.median(np.nanmedian(r[:, ok], axis=0)))


def _level_check(out: CorrelationResult, res: JobResult):
    """Set the test's level offset and warn, naming the test file, when it is larger than a coupling gives."""
    test = res.inputs.test_frf
    out.level_offset_db = level_offset_db(test, res.prediction.frf)
    if out.level_offset_db is None or abs(out.level_offset_db) <= LEVEL_WARN_DB:
        return
    out.level_note = (f"{res.inputs.files.get('test', test.source)}: the test's FRFs are {out.level_offset_db:+.1f} "
                      f"dB from the prediction's (median over {test.data.shape[1] * test.data.shape[2]} pairs): "
                      "check the test file's units (g/N read as (m/s^2)/N is +19.8 dB, mm/N as m/N +60 dB); "
                      "the frequencies and MAC do not show a level error")
    warnings.warn(out.level_note, HybridFBSMWarning, stacklevel=2)


def correlate(res: JobResult) -> CorrelationResult:
    """Pair FRF peaks by frequency; pair identified test modes with identified predicted modes.

    Modes pair one-to-one over the band by frequency and MAC, close modes
    by their angle to the other side's close-mode span
    (:func:`hybridfbsm.correlate.pair_modes_global`); every mode left
    unpaired gets its reason (``CorrelationResult.unpaired``). The modal
    file of the job, when given, is paired with the identified test modes
    the same way.
    """
    from ...correlate import automac, mac, pair_frequencies, pair_modes_global

    settings = res.job.settings.peaks
    window, mac_min = settings.freq_window, settings.mac_min
    close = res.job.settings.modal.close
    p_test, p_pred = res.peaks.test, res.peaks.predicted
    pf = pair_frequencies(p_test.frequency_hz, p_pred.frequency_hz, freq_window=window)
    out = CorrelationResult(p_test.frequency_hz, p_test.damping, p_pred.frequency_hz, pf)
    if getattr(res.inputs, "test_frf", None) is not None and res.prediction is not None:  # not for peaks alone
        _level_check(out, res)
    modes = res.modes
    if modes is None:
        return out
    out.modes = modes
    out.peak_tags = nearest_tags(p_test.frequency_hz, modes.test.frequency_hz, modes.test_tags)
    out.model_peak_tags = nearest_tags(p_pred.frequency_hz, modes.predicted.frequency_hz, modes.predicted_tags)
    t, p = modes.test, modes.predicted
    if t.n_modes == 0 or p.n_modes == 0:
        out.note = (f"No mode identified in the {'test' if t.n_modes == 0 else 'prediction'} in "
                    f"{modes.band[0]:g}-{modes.band[1]:g} Hz: no mode pairing.")
        return out
    out.mac, out.automac_test, out.automac_predicted = mac(t.shapes, p.shapes), automac(t.shapes), automac(p.shapes)
    pairing = pair_modes_global(t.frequency_hz, t.shapes, p.frequency_hz, p.shapes, mac_min=mac_min,
                                freq_window=window, close=close, test_tags=modes.test_tags,
                                model_tags=modes.predicted_tags)
    out.mode_pairs, out.pair_score = pairing.pairs, pairing.score
    out.unpaired = _unpaired_rows(pairing, modes)
    _pair_file(out, res, window, mac_min, close)
    return out


def _unpaired_rows(pairing, modes) -> list[dict]:
    """One row per unpaired test or predicted mode: side, tag, frequency (Hz) and the reason."""
    rows = []
    for side, est, tags, reasons in (("test", modes.test, modes.test_tags, pairing.test_reason),
                                     ("prediction", modes.predicted, modes.predicted_tags, pairing.model_reason)):
        rows += [{"side": side, "tag": tags[k], "freq_hz": float(est.frequency_hz[k]), "reason": r}
                 for k, r in enumerate(reasons) if r]
    return rows


def _pair_file(out: CorrelationResult, res: JobResult, window: float, mac_min: float, close: float):
    """The job's modal file in the band, paired with the identified test modes."""
    from ...correlate import mac, pair_mode_groups

    modal, (lo, hi) = res.inputs.test_modal, out.modes.band
    if modal is None:
        return
    keep = (modal.freq_hz >= lo) & (modal.freq_hz <= hi)
    if not keep.any():
        out.note = (f"No mode of the modal file {res.inputs.files['test_modal']} lies in the band "
                    f"{lo:g}-{hi:g} Hz: it is not compared.")
        return
    modal = modal.select(np.flatnonzero(keep))
    phi_f, t = _file_shapes(modal, res.inputs), out.modes.test
    out.file_modes, out.file_mac = modal, mac(phi_f, t.shapes)
    out.file_pairs, out.file_score = pair_mode_groups(modal.freq_hz, phi_f, t.frequency_hz, t.shapes,
                                                      mac_min=mac_min, freq_window=window, close=close)



run = correlate
