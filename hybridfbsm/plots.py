"""Figures for FRFs, peaks, MAC matrices, sweeps and conditioning.

Each function draws on ``ax`` when given (else on a new figure) and returns
the figure. A new figure is a :class:`matplotlib.figure.Figure` with its
own Agg canvas: no pyplot, no global backend setting, no figure manager, so
plotting works on machines with no screen and leaves the caller's
matplotlib state alone. matplotlib is imported when a figure is made,
never by the maths modules. Layout is fixed (``subplots_adjust``), not
constrained, and titles are placed at a fixed height: both are much cheaper
to draw on log axes.
"""
from __future__ import annotations

import numpy as np

#: figure margins (fractions of the figure) of a single-axes figure
_MARGINS = dict(left=0.1, right=0.97, bottom=0.13, top=0.91)


def new_figure(figsize=(8.0, 4.0), ncols: int = 1, sharey: bool = False, margins: dict | None = None):
    """A figure on its own Agg canvas with ``ncols`` axes; returns (figure, axes array)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, ncols, sharey=sharey, squeeze=False)[0]
    fig.subplots_adjust(**(margins or _MARGINS))
    return fig, axes


def check_image_path(path, option: str) -> str:
    """The image format of ``path`` from its suffix; a ConfigError when matplotlib cannot write it.

    Called before anything is read or computed, so that a wrong suffix
    (``--out x.csv``) costs nothing. Returns the format (e.g. ``"png"``).
    """
    from pathlib import Path

    from matplotlib.backend_bases import FigureCanvasBase

    from .errors import ConfigError

    fmt = Path(path).suffix.lstrip(".").lower() or "png"  # no suffix: PNG, matplotlib's default
    kinds = FigureCanvasBase.get_supported_filetypes()
    if fmt not in kinds:
        shown = ", ".join(f".{k}" for k in sorted(kinds))
        raise ConfigError(f"{path}: {option} must name an image file; matplotlib writes {shown}, not .{fmt}")
    return fmt


def _axes(ax, figsize=(8.0, 4.0), margins=None):
    if ax is None:
        fig, axes = new_figure(figsize, margins=margins)
        ax = axes[0]
    return ax.figure, ax


def _log_minor(axis):
    """Minor ticks of a log axis at 2 and 5 of each decade only, unlabelled: fewer artists to draw."""
    from matplotlib.ticker import LogLocator, NullFormatter

    axis.set_minor_locator(LogLocator(subs=(2.0, 5.0)))
    axis.set_minor_formatter(NullFormatter())


def _title(ax, text: str):
    ax.set_title(text, fontsize=10, y=1.0)  # an explicit y skips matplotlib's automatic title placement


def plot_frf_magnitudes(curves, *, title="", ylabel="|H|", peaks=None, ax=None, logx=False):
    """Magnitudes of several FRFs on one log axis.

    Parameters
    ----------
    curves : list of (label, freq_hz, values) or (label, freq_hz, values, style)
        ``values`` complex or real, one per line of ``freq_hz``; ``style`` a dict of
        matplotlib line properties (default: line width 1.1, the next colour).
    title, ylabel : str
        Axes title and y label.
    peaks : list of (freq_hz, tag), optional
        Vertical markers with tags (a, b, ...) above the curves.
    ax : matplotlib Axes, optional
        Axes to draw on (default: a new figure from :func:`new_figure`).
    logx : bool
        Log frequency axis as well.
    """
    fig, ax = _axes(ax)
    for label, freq, values, *style in curves:
        ax.semilogy(freq, np.abs(values), **{"lw": 1.1, "label": label, **(style[0] if style else {})})
    if peaks:
        span = max(float(np.ptp([c[1][-1] for c in curves] + [c[1][0] for c in curves])), 1e-12)
        last = [-np.inf] * 4  # the right end of the last tag in each of 4 rows (Hz)
        for f, tag in sorted(peaks):
            ax.axvline(f, color="0.6", lw=0.6, ls=":")
            width = 0.011 * span * len(str(tag))  # about one character per 1.1 % of the axis
            row = next((r for r in range(4) if f - width / 2 > last[r]), 3)  # stagger tags that would overlap
            last[row] = f + width / 2
            ax.text(f, 0.98 - 0.055 * row, tag, ha="center", va="top", fontsize=8, transform=ax.get_xaxis_transform())
    _log_minor(ax.yaxis)
    if logx:
        ax.set_xscale("log")
        _log_minor(ax.xaxis)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel(ylabel)
    _title(ax, title)
    ax.grid(True, which="both", lw=0.3, alpha=0.6)
    if len(curves) > 1:
        ax.legend(fontsize=8, loc="lower right")
    return fig


def plot_frf_panels(panels, *, suptitle="", ylabel="|H|", width=4.0, height=3.4):
    """Side-by-side FRF magnitude plots sharing the y axis.

    Parameters
    ----------
    panels : list of (title, curves)
        ``curves`` as in :func:`plot_frf_magnitudes`.
    suptitle, ylabel : str
        Figure title and the y label of the first panel.
    width, height : float
        Size of one panel (inches); the figure is ``n`` panels wide.
    """
    n = len(panels)
    fig, axes = new_figure((width * n, height), ncols=n, sharey=True,
                           margins=dict(left=0.8 / (width * n), right=0.99, bottom=0.15, top=0.82, wspace=0.08))
    for ax, (title, curves) in zip(axes, panels, strict=True):
        plot_frf_magnitudes(curves, title=title, ylabel=ylabel if ax is axes[0] else "", ax=ax)
    fig.suptitle(suptitle, fontsize=10)
    return fig


def plot_mac(mac, row_labels, col_labels, *, title="MAC", ax=None):
    """MAC matrix as a heat map with the values of 0.05 and above printed."""
    mac = np.asarray(mac, float)
    size = (1.6 + 0.55 * mac.shape[1], 1.3 + 0.5 * mac.shape[0])
    fig, ax = _axes(ax, figsize=size, margins=dict(left=1.0 / size[0], right=1 - 1.1 / size[0],
                                                   bottom=0.75 / size[1], top=1 - 0.35 / size[1]))
    im = ax.imshow(mac, vmin=0, vmax=1, cmap="viridis", aspect="auto")  # fill the fixed axes box
    ax.set_xticks(range(mac.shape[1]), col_labels, rotation=60, fontsize=7)
    ax.set_yticks(range(mac.shape[0]), row_labels, fontsize=7)
    for i, j in zip(*np.nonzero(mac >= 0.05), strict=True):  # near-zero cells stay blank (dark): fewer texts to draw
        ax.text(j, i, f"{mac[i, j]:.2f}", ha="center", va="center", fontsize=6,
                color="black" if mac[i, j] > 0.5 else "white")
    ax.set_xlabel("model")
    ax.set_ylabel("test")
    _title(ax, title)
    fig.colorbar(im, ax=ax, shrink=0.8)
    return fig


def plot_peak_tracks(values, tracks, *, xlabel, title="", ax=None):
    """Peak frequencies against a swept parameter (log x).

    Parameters
    ----------
    values : (n_v,) array
        Swept values (e.g. stiffness in N/m).
    tracks : list of (label, (n_v,) array of Hz)
        One per track, NaN where the track has no peak; labels may repeat.
    xlabel, title : str
        X label (the swept parameter and its unit) and axes title.
    ax : matplotlib Axes, optional
        Axes to draw on (default: a new figure from :func:`new_figure`).
    """
    fig, ax = _axes(ax, figsize=(6.5, 4.0), margins=dict(left=0.11, right=0.97, bottom=0.13, top=0.91))
    for label, f in tracks:
        ax.semilogx(values, f, "o-", ms=3, lw=1, label=label)
    _log_minor(ax.xaxis)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("peak frequency (Hz)")
    _title(ax, title)
    ax.grid(True, which="both", lw=0.3, alpha=0.6)
    if tracks:
        ax.legend(fontsize=7, ncol=2)
    return fig


def plot_condition(freq, cond, *, threshold=None, title="Interface condition number", ax=None):
    """Condition number of the interface matrix per line."""
    fig, ax = _axes(ax, figsize=(8.0, 3.0), margins=dict(left=0.1, right=0.97, bottom=0.17, top=0.88))
    ax.semilogy(freq, cond, lw=1)
    _log_minor(ax.yaxis)
    if threshold:
        ax.axhline(threshold, color="r", lw=0.8, ls="--", label=f"warning above {threshold:.0e}")
        ax.legend(fontsize=8)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("cond")
    _title(ax, title)
    ax.grid(True, which="both", lw=0.3, alpha=0.6)
    return fig


def plot_stabilisation(diagram, *, title: str = "", ax=None):
    """A stabilisation diagram (:class:`hybridfbsm.modal_id.StabilisationDiagram`) with a title; returns the figure."""
    fig, ax = _axes(ax, figsize=(9, 5.5))
    diagram.plot(ax=ax)
    if title:
        _title(ax, title)
    return fig
