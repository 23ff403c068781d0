"""How far the virtual-point DOFs of a measured seat can be trusted.

Per seat and per virtual-point DOF, from the data alone:

* **noise-to-signal ratio** (NSR, per line): the channel noise is estimated
  from the coherence when the file has it (``var H = (1 - g^2) / g^2 |H|^2``,
  one average: a conservative bound), else from the residual of the rigid
  fit (the part of the measured channels the rigid interface modes cannot
  explain, ``e = (I - R T) y``, with the degrees-of-freedom correction
  ``n / (n - n_dof)``). Channel noise is taken as independent, so the noise
  variance of DOF ``k`` is ``sum_s T_ks^2 sigma_s^2``; the signal is the
  measured reduced motion ``|T y|^2`` (true motion plus noise, so the NSR
  tends to 1, not beyond, when noise dominates); the NSR is the square root
  of their ratio, averaged over excitations. Both sides are assessed (sensors -> motion DOFs,
  impacts -> load DOFs) and the larger NSR is kept.
* **reciprocity** of the virtual point's driving-point block ``Y_vp``: per
  pair ``|Y_kj - Y_jk| / (|Y_kj| + |Y_jk|)`` (0 for a reciprocal pair, 1
  when the two are unrelated; each pair normalised on its own, so the mixed
  units of translations and rotations do not matter), median over the band
  and over ``j != k``.

A connector row that uses a DOF whose median NSR over the band exceeds
:data:`NSR_MAX` (0.3, i.e. noise at 30 % of the signal amplitude, the level
where a coupled stiffness term is as much noise as data; ``[reliability]
nsr_max`` in the job changes it) gets an
:class:`~hybridfbsm.errors.UnreliableDofWarning` naming connector, seat and DOF.

Improving them: :func:`noise_weights` gives per-channel weights (1 / noise
variance) for the weighted pseudo-inverse of the virtual point
(``weights = "noise"`` on a ``[[hull.virtual_points]]``); the sensor set is
chosen by the point's ``sensors`` list; ``translations_only = true`` on a
``[[connection]]`` joins translations only (see docs/coupling.md).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .dofs import AXES
from .frf import FRF
from .interface import VirtualPoint

#: median noise-to-signal ratio over the band above which a used DOF is flagged
NSR_MAX = 0.3


def _channel_noise(y: np.ndarray, R: np.ndarray, T: np.ndarray, axis: int, coh: np.ndarray | None) -> np.ndarray:
    """Noise variance per line and channel, (n_f, n_ch), of the block ``y`` along ``axis`` (1: outputs, 2: inputs)."""
    if coh is not None:
        g2 = np.clip(coh, 1e-12, 1.0)
        var = (1 - g2) / g2 * np.abs(y) ** 2
        return var.mean(axis=3 - axis)
    P = R @ T
    e = y - (P @ y if axis == 1 else y @ P.T)
    n_ch = R.shape[0]
    dof_corr = n_ch / (n_ch - R.shape[1]) if n_ch > R.shape[1] else np.nan
    return (np.abs(e) ** 2).mean(axis=3 - axis) * dof_corr


def _nsr(y: np.ndarray, R: np.ndarray, T: np.ndarray, axis: int, coh=None) -> np.ndarray:
    """NSR per line and virtual-point DOF, (n_f, n_dof)."""
    var = _channel_noise(y, R, T, axis, coh)
    noise = var @ (T ** 2).T
    x = T[None] @ y if axis == 1 else y @ T.T[None]
    signal = (np.abs(x) ** 2).mean(axis=3 - axis)
    return np.sqrt(np.divide(noise, signal, out=np.full_like(noise, np.inf), where=signal > 0))


def _blocks(frf: FRF, vp: VirtualPoint):
    out = {}
    if vp.sensors:
        io, so = frf.outputs.locate([c.dof for c in vp.sensors])
        y = frf.data[:, io, :] * so[None, :, None]
        coh = None if frf.coherence is None else frf.coherence[:, io, :]
        out["sensors"] = (y, vp.R_u, vp.T_u, 1, coh)
    if vp.impacts:
        ii, si = frf.inputs.locate([c.dof for c in vp.impacts])
        y = frf.data[:, :, ii] * si[None, None, :]
        coh = None if frf.coherence is None else frf.coherence[:, :, ii]
        out["impacts"] = (y, vp.R_f, vp.T_f, 2, coh)
    return out


@dataclass(eq=False)
class SeatReliability:
    """Reliability figures of one virtual point.

    Attributes
    ----------
    seat : str
    node : int
    dofs : list of str
        Virtual-point DOF labels (hull frame), e.g. ``"93:+RY"``.
    freq : (n_f,) array
        Hz.
    nsr : (n_f, n_dof) array
        Noise-to-signal ratio per line (larger of the sensor and impact sides).
    reciprocity : (n_dof,) array
        Median non-reciprocity of the DOF's pairs in the driving-point block (NaN when
        the point has no sensors or no impacts).
    source : str
        "coherence" or "rigid-fit residual".
    """

    seat: str
    node: int
    dofs: list
    freq: np.ndarray
    nsr: np.ndarray
    reciprocity: np.ndarray
    source: str

    @property
    def nsr_median(self) -> np.ndarray:
        """Median NSR over the band per DOF."""
        return np.median(self.nsr, axis=0)

    def flagged(self, threshold: float = NSR_MAX) -> list[str]:
        """DOF labels whose median NSR exceeds ``threshold``."""
        return [d for d, v in zip(self.dofs, self.nsr_median, strict=True) if not v <= threshold]


def seat_reliability(frf: FRF, vp: VirtualPoint, reduced: FRF | None = None) -> SeatReliability:
    """Per-DOF NSR and reciprocity of one virtual point of a measured FRF.

    Parameters
    ----------
    frf : FRF
        The measured FRF (channels as the point lists them).
    vp : VirtualPoint
    reduced : FRF, optional
        The FRF after :func:`~hybridfbsm.interface.apply_virtual_points`
        (for the reciprocity of the driving-point block).
    """
    nsr = None
    for y, R, T, axis, coh in _blocks(frf, vp).values():
        part = _nsr(y, R, T, axis, coh)
        nsr = part if nsr is None else np.fmax(nsr, part)
    dofs = list(vp.dofs())
    rec = np.full(vp.n_dof, np.nan)
    if reduced is not None and vp.sensors and vp.impacts:
        io, _ = reduced.outputs.locate([d.with_group(reduced.outputs[0].group) for d in dofs])
        ii, _ = reduced.inputs.locate([d.with_group(reduced.inputs[0].group) for d in dofs])
        Y = reduced.data[:, io][:, :, ii]
        Yt = np.swapaxes(Y, 1, 2)
        size = np.abs(Y) + np.abs(Yt)
        pair = np.divide(np.abs(Y - Yt), size, out=np.zeros(Y.shape), where=size > 0)  # unit-safe, per pair
        off = ~np.eye(vp.n_dof, dtype=bool)
        rec = np.array([np.median(pair[:, k, off[k]]) for k in range(vp.n_dof)])
    return SeatReliability(vp.name, vp.node, [d.label for d in dofs], frf.freq, nsr, rec,
                           "coherence" if frf.coherence is not None else "rigid-fit residual")


def noise_weights(frf: FRF, vp: VirtualPoint) -> VirtualPoint:
    """``vp`` with sensor and impact weights 1 / (channel noise variance, median over the band).

    The noise is estimated as in :func:`seat_reliability` from the unweighted
    fit; channels with more noise count less in the weighted pseudo-inverse
    ``(R^T W R)^-1 R^T W``. The weights are normalised to a mean of 1.
    """
    base = replace(vp, sensor_weights=None, impact_weights=None)
    kw = {}
    for side, (y, R, T, axis, coh) in _blocks(frf, base).items():
        var = np.median(_channel_noise(y, R, T, axis, coh), axis=0)
        if not np.all(np.isfinite(var)) or np.any(var <= 0):
            continue  # no redundancy (or exact data): keep the plain fit
        w = 1.0 / var
        kw["sensor_weights" if side == "sensors" else "impact_weights"] = tuple(w / w.mean())
    return replace(base, **kw)


def _axis_name(label: str) -> str:
    return label.split(":", 1)[1].lstrip("+-")


@dataclass(eq=False)
class ReliabilityResult:
    """The reliability stage: per-seat figures, the flagged connector rows and the translations-only notes."""

    seats: dict
    threshold: float
    flagged: list = field(default_factory=list)   # dicts: connector, seat, dof, nsr
    notes: list = field(default_factory=list)

    def to_frame(self):
        """One row per seat and DOF: median NSR, reciprocity, flagged, used by a connector."""
        import pandas as pd

        used = {(f["seat"], f["dof"]) for f in self.flagged}
        rows = []
        for s in self.seats.values():
            for d, v, r in zip(s.dofs, s.nsr_median, s.reciprocity, strict=True):
                rows.append({"seat": s.seat, "dof": d, "nsr_median": float(v), "non_reciprocity": float(r),
                             "above_threshold": bool(not v <= self.threshold),
                             "used_and_flagged": (s.seat, d) in used, "noise_from": s.source})
        return pd.DataFrame(rows)

    def plot(self, seat: str, ax=None):
        """NSR per line of every DOF of one seat, with the threshold; returns the figure."""
        from . import plots

        s = self.seats[seat]
        if ax is None:
            fig, axes = plots.new_figure()
            ax = axes[0]
        else:
            fig = ax.figure
        for j, d in enumerate(s.dofs):
            ax.semilogy(s.freq, s.nsr[:, j], label=d, ls="-" if _axis_name(d) in AXES[:3] else "--")
        ax.axhline(self.threshold, color="k", lw=0.8, ls=":")
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("noise-to-signal ratio (-)")
        ax.set_title(f"{seat}: noise-to-signal per virtual-point DOF ({s.source})")
        ax.legend(ncol=3, fontsize=7)
        return fig

    def summary(self) -> dict:
        """JSON part: flagged rows and the threshold."""
        return {"vp_reliability": {"nsr_max": self.threshold,
                                   "flagged": [f"{f['connector']}:{f['seat']}:{f['dof']}" for f in self.flagged]}}
