"""Peaks the automatic selection left out, looked at again (docs/modal_id.md, "Peaks without a mode").

A clear peak of the FRFs (by :func:`hybridfbsm.peaks.pick_peaks`) with no
identified mode near it is refitted in its own band: pLSCF and the
selection on the lines within a few half-power bandwidths of the peak, the
weak-mode rule judged per reference (a mode one reference excites is not
measured against another reference's response). A peak "has a mode" when
one lies within two half-power half-widths of it (``2 zeta f``, at least
0.5 %). A local mode within half a half-width of the peak (``0.5 zeta f``,
at least 0.5 %) joins the others ("local refit"); when there is none the
peak itself, its frequency and damping, is kept as a mode estimate ("peak
estimate"). All modes are then one LSFD fit of the whole band, so the shapes
of the old and the new modes are consistent.
"""
from __future__ import annotations

import numpy as np

from hybridfbsm.errors import GridError
from hybridfbsm.frf import FRF, KIND_POWER

from .estimate import ModalEstimate
from .lsfd import lsfd, mpc, mpd
from .selection import SelectionRules

#: how a mode added by :func:`revisit_peaks` was found
LOCAL_REFIT, PEAK_ESTIMATE = "local refit", "peak estimate"


def _reach(f_peak: float, zeta: float, rel: float) -> float:
    """Largest distance (Hz) at which a mode counts as the peak's: two half-power half-widths, at least ``rel``."""
    z = zeta if np.isfinite(zeta) and zeta > 0 else 0.0
    return max(2.0 * z, rel) * f_peak


def _agree(f_peak: float, zeta: float, rel: float) -> float:
    """Largest distance (Hz) at which a local refit confirms the peak: half a half-power half-width, at least ``rel``.

    Farther, the local fit has split or moved the peak (a close pair fitted
    as one pole beside a spurious one); the peak is then the better estimate.
    """
    z = zeta if np.isfinite(zeta) and zeta > 0 else 0.0
    return max(0.5 * z, rel) * f_peak


def missing_peaks(mode_hz, peak_hz, peak_damping, rel: float = 0.005) -> list[int]:
    """Indices of the peaks with no mode within their reach (:func:`_reach`)."""
    f = np.asarray(mode_hz, float)
    return [k for k, (fp, zp) in enumerate(zip(peak_hz, peak_damping, strict=True))
            if not np.any(np.abs(f - fp) <= _reach(fp, zp, rel))]


def revisit_peaks(frf: FRF, est: ModalEstimate, peak_hz, peak_damping, band=None, *, window_decay: float = 0.0,
                  rel: float = 0.005, max_order: int = 20) -> ModalEstimate:
    """``est`` with a mode for every peak that has none (local refit, else the peak kept as an estimate).

    Parameters
    ----------
    frf : FRF
        The FRF ``est`` was identified from.
    est : ModalEstimate
        Its modes (window-corrected when ``window_decay`` > 0).
    peak_hz, peak_damping : (n_peaks,) arrays
        Peaks of the same FRF (Hz, damping ratio; NaN damping allowed).
    band : (lo_hz, hi_hz), optional
        The band ``est`` was identified in.
    window_decay : float
        Decay rate (1/s) of the test's exponential window, as given to
        :func:`hybridfbsm.modal_id.identify_modes`.
    rel : float
        Least reach of a peak, relative (see :func:`missing_peaks`).
    max_order : int
        Highest order of the local fits.

    Returns
    -------
    ModalEstimate
        ``est`` itself when no peak lacks a mode; else all modes refitted,
        by frequency, with ``extra["revisited"]``: one dict per added mode
        (``peak_hz``, ``frequency_hz``, ``damping``, ``how``: "local refit"
        or "peak estimate").
    """
    from . import identify_modes

    lo, hi = (frf.freq[0], frf.freq[-1]) if band is None else band
    peak_hz, peak_damping = np.asarray(peak_hz, float), np.asarray(peak_damping, float)
    inside = (peak_hz >= lo) & (peak_hz <= hi)
    todo = [k for k in missing_peaks(est.frequency_hz, peak_hz, peak_damping, rel) if inside[k]]
    if not todo:
        return est
    added, notes = [], []
    for k in todo:
        fp, zp = peak_hz[k], peak_damping[k]
        z = zp if np.isfinite(zp) and zp > 0 else 0.01
        half = max(4 * z, 0.03) * fp
        pole, how = None, PEAK_ESTIMATE
        try:
            local = identify_modes(frf, band=(max(lo, fp - half), min(hi, fp + half)), max_order=max_order,
                                   weighting="rms", rules=SelectionRules(contribution_per_reference=True),
                                   window_decay=window_decay)
        except (GridError, ValueError, np.linalg.LinAlgError):
            local = None
        if local is not None and local.n_modes:
            j = int(np.argmin(np.abs(local.frequency_hz - fp)))
            if abs(local.frequency_hz[j] - fp) <= _agree(fp, zp, rel):
                pole, how = local.poles[j], LOCAL_REFIT
        if pole is None:  # the peak is of the windowed data: its pole moves by the window's decay
            w = 2 * np.pi * fp
            pole = -z * w + 1j * w * np.sqrt(1 - z * z) + window_decay
        added.append(pole)
        notes.append({"peak_hz": float(fp), "frequency_hz": float(abs(pole) / (2 * np.pi)),
                      "damping": float(-pole.real / abs(pole)), "how": how})
    return _refit(frf, est, np.array(added), (lo, hi), window_decay, notes)


def _refit(frf: FRF, est: ModalEstimate, added, band, window_decay, notes) -> ModalEstimate:
    """All poles of ``est`` plus ``added`` (window-corrected), one LSFD fit of the band."""
    poles = np.concatenate([est.poles, added])
    order = np.argsort(np.abs(poles), kind="stable")
    poles = poles[order]
    size = np.concatenate([est.cluster_size, np.zeros(len(added), int)])[order]
    sub = frf.band(*band)
    keep = sub.freq > 0
    freq, data = sub.freq[keep], sub.data[keep]
    fit = lsfd(freq, data, poles - window_decay, power=KIND_POWER[frf.kind])  # the data carry the window
    longer = fit.shapes if data.shape[1] >= data.shape[2] else fit.participation
    new = ModalEstimate(frequency_hz=np.abs(poles) / (2 * np.pi), damping=-poles.real / np.abs(poles), poles=poles,
                        shapes=fit.shapes, participation=fit.participation, mpc=mpc(longer), mpd=mpd(longer),
                        residues=fit.residues, upper_residual=fit.upper_residual,
                        lower_residual=fit.lower_residual, cluster_size=size, diagram=est.diagram,
                        extra={**est.extra, "revisited": est.extra.get("revisited", []) + notes})
    if est.diagram is not None:
        est.diagram.selected_hz = new.frequency_hz
    return new.with_dofs(frf.outputs, frf.inputs, frf.kind, frf.units, frf.source)
