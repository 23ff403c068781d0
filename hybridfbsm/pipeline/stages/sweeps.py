"""The sweeps stage: every ``[[sweep]]`` of the job (:func:`sweeps` -> a list of :class:`SweepStudy`)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...dofs import Dof
from ...errors import ConfigError
from ..result import JobResult, Setup, sweeps_summary  # noqa: F401  (sweeps_summary: the sweeps' part of summary.json)
from .bearings import _row_stiffness

#: least share of the swept values a peak track must cover to be reported
TRACK_MIN_SHARE = 0.6


def is_decade(v: float) -> bool:
    """True for a stiffness that is a power of ten (to round-off)."""
    return bool(np.isclose(np.log10(v), np.round(np.log10(v)), rtol=0.0, atol=1e-9))



@dataclass
class SweepTrack:
    """One peak followed over a sweep: Hz per swept value, NaN where it has no peak."""

    freq_hz: np.ndarray

    @property
    def start(self) -> float:
        """First peak of the track, Hz."""
        return float(self.freq_hz[np.isfinite(self.freq_hz)][0])

    @property
    def end(self) -> float:
        """Last peak of the track, Hz."""
        return float(self.freq_hz[np.isfinite(self.freq_hz)][-1])

    @property
    def shift_percent(self) -> float:
        """100 (end - start) / start."""
        return 100 * (self.end - self.start) / self.start

    def coverage(self) -> float:
        """Share of the swept values at which the track has a peak."""
        return float(np.isfinite(self.freq_hz).mean())


@dataclass
class SweepStudy:
    """One ``[[sweep]]``: peaks of the coupled FRFs per value of a bearing stiffness.

    Parameters
    ----------
    name, bearing, directions, input : str, str, list of str, str
        As in the job; ``input`` is the excitation's name.
    values : (n_v,) array
        Swept stiffness values, N/m (sorted).
    peaks : list of (n_p,) arrays
        Peak frequencies (Hz) per value.
    tracks : list of SweepTrack
        Every track of :func:`hybridfbsm.peaks.track_peaks` (followed: those
        spanning 60 % of the swept range in log value, :meth:`followed`).
    result : SweepResult
        The coupled FRFs per value.
    condition : dict
        Swept value (N/m) -> (largest interface condition number, its warnings),
        at the first and the last value (from the sweep's own blocks: ``condition_at``).
    """

    name: str
    bearing: str
    directions: list
    input: str
    values: np.ndarray
    peaks: list
    tracks: list
    result: object
    condition: dict

    def followed(self, min_share: float = TRACK_MIN_SHARE) -> list[SweepTrack]:
        """Tracks spanning ``min_share`` of the swept range or more (in log value, so not the sample count)."""
        x = np.log(np.asarray(self.values, float))
        width = x[-1] - x[0] if len(x) > 1 else 0.0
        out = []
        for t in self.tracks:
            k = np.flatnonzero(np.isfinite(t.freq_hz))
            span = (x[k[-1]] - x[k[0]]) / width if width > 0 else 1.0
            if len(k) and span >= min_share - 1e-9:
                out.append(t)
        return out

    def peaks_frame(self):
        """Every peak at every swept value (value N/m, peak Hz), tracked or not."""
        import pandas as pd

        rows = [{"stiffness_N_per_m": float(v), "peak_hz": float(f)}
                for v, p in zip(self.values, self.peaks, strict=True) for f in np.atleast_1d(p)]
        return pd.DataFrame(rows, columns=["stiffness_N_per_m", "peak_hz"])

    def to_frame(self):
        """The followed tracks: start, end, shift (%) and the frequency at each decade value."""
        import pandas as pd

        rows = [{"track_start_hz": t.start, "track_end_hz": t.end, "shift_percent": t.shift_percent,
                 **{f"f_at_{v:.0e}": f for v, f in zip(self.values, t.freq_hz, strict=True) if is_decade(v)}}
                for t in self.followed()]
        return pd.DataFrame(rows).sort_values("track_start_hz") if rows else pd.DataFrame()

    def plot(self, ax=None):
        """Followed peak tracks against the swept stiffness (log x); returns the figure."""
        return plot_sweep(*self.figure_data(), ax=ax)

    def figure_data(self) -> tuple:
        """The arguments of :func:`plot_sweep` for this study (small: no FRFs)."""
        return (self.values, [t.freq_hz for t in self.followed()], self.peaks, self.bearing, self.directions,
                self.name, self.input)


def plot_sweep(values, tracks, peaks, bearing, directions, name, input, ax=None):
    """The figure of one sweep: followed tracks (Hz per value) labelled by their median, and every peak.

    The one builder of this figure: :meth:`SweepStudy.plot` and the report's sweeps section.
    """
    labelled = [(f"{np.nanmedian(t):.0f} Hz", t) for t in tracks]
    return draw_sweep(values, labelled, peaks, xlabel=f"{bearing} {'/'.join(directions)} stiffness (N/m)",
                      title=f"{name}: peaks of the {input} response", ax=ax)


def draw_sweep(values, labelled, peaks, *, xlabel, title="", ax=None):
    """Followed tracks as lines over every peak of every value as grey dots; never blank while peaks exist."""
    from ... import plots

    fig = plots.plot_peak_tracks(values, labelled, xlabel=xlabel, title=title, ax=ax)
    axes = fig.axes[0] if ax is None else ax
    xs = [v for v, p in zip(values, peaks, strict=True) for _ in np.atleast_1d(p)]
    ys = [f for p in peaks for f in np.atleast_1d(p)]
    if xs:
        axes.semilogx(xs, ys, ".", color="0.6", ms=4, zorder=0, label="peaks at each value")
        axes.legend(fontsize=7, ncol=2)
    return fig


def sweep_study(st: Setup, job, k: int, inputs_by_name: dict) -> SweepStudy:
    """The ``k``-th [[sweep]] of the job: coupled FRFs per value, peaks and peak tracks."""
    from ...peaks import pick_peaks, track_peaks

    sw = job.settings.sweep[k]
    where = f"{job.path}: [[sweep]] #{k + 1}"
    con = next((c for c in st.connectors if c.name == sw.bearing), None)
    if con is None:
        raise ConfigError(f"{where}: bearing {sw.bearing!r} is not connected")
    dirs = [d.upper() for d in sw.directions]
    rows = [st.interface_rows[con.name].index(d) for d in dirs if d in st.interface_rows[con.name]]
    if len(rows) != len(dirs) or not rows:
        raise ConfigError(f"{where}: directions {dirs} not all among the bearing's {st.interface_rows[con.name]}")
    lo, hi = sw.range
    values = np.unique(np.concatenate([np.geomspace(lo, hi, sw.n), sw.also]))
    inp_name = sw.input
    if inp_name not in inputs_by_name:
        raise ConfigError(f"{where}: input {inp_name!r} is not one of {sorted(inputs_by_name)}")
    inp = inputs_by_name[inp_name]
    outputs = getattr(st, "sweep_outputs", {}).get(k) or [Dof.parse(x) for x in sw.outputs] or [inp]
    # a swept stiffness replaces the row's complex stiffness: keep each row's loss factor
    base = _row_stiffness(con)[rows]
    eta = base.imag / np.where(base.real != 0, base.real, 1.0)
    swept = [v * (1 + 1j * eta) if np.any(eta) else v for v in values]
    ends = (0, len(values) - 1)
    res = st.assembly.sweep(con.name, "stiffness", swept, outputs, [inp], kind="receptance", directions=rows,
                            condition_at=ends)
    prominence = job.settings.peaks.prominence
    peaks = [pick_peaks(f, method="sum", refine="halfpower", prominence=prominence).frequency_hz for f in res.frfs]
    cond = {float(values[j]): (float(np.nanmax(res.condition[j])), list(res.condition_warnings[j])) for j in ends}
    return SweepStudy(con.name if sw.name is None else sw.name, con.name, dirs, inp_name, values, peaks,
                      [SweepTrack(t) for t in track_peaks(peaks, values=values)], res, cond)


def sweeps(res: JobResult) -> list[SweepStudy]:
    """Every [[sweep]] of the job."""
    by_name = {res.input_names[d.label]: d for d in res.setup.test_inputs}
    return [sweep_study(res.setup, res.job, k, by_name) for k in range(len(res.job.settings.sweep))]



run = sweeps
