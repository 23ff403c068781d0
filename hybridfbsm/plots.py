"""Figures for FRFs, peaks, MAC matrices, sweeps and conditioning.

Each function draws on ``ax`` when given (else a new figure) and returns the
figure. Only matplotlib's non-interactive Agg backend is used, so plotting
works on machines with no screen; nothing here is imported by the maths.
"""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _axes(ax, figsize=(8.0, 4.0)):
    if ax is None:
        fig, ax = plt.subplots(figsize=figsize, layout="constrained")
    return ax.figure, ax


def plot_frf_magnitudes(curves, *, title="", ylabel="|H|", peaks=None, ax=None, logx=False):
    """Magnitudes of several FRFs on one log axis.

    Parameters
    ----------
    curves : list of (label, freq_hz, values)
        ``values`` complex or real, one per line of ``freq_hz``.
    peaks : list of (freq_hz, tag), optional
        Vertical markers with tags (a, b, ...) above the curves.
    """
    fig, ax = _axes(ax)
    for label, freq, values in curves:
        ax.semilogy(freq, np.abs(values), lw=1.1, label=label)
    if peaks:
        for f, tag in peaks:
            ax.axvline(f, color="0.6", lw=0.6, ls=":")
            ax.text(f, 0.98, tag, ha="center", va="top", fontsize=8, transform=ax.get_xaxis_transform())
    if logx:
        ax.set_xscale("log")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", lw=0.3, alpha=0.6)
    if len(curves) > 1:
        ax.legend(fontsize=8, loc="lower right")
    return fig


def plot_mac(mac, row_labels, col_labels, *, title="MAC", ax=None):
    """MAC matrix as a heat map with the values printed."""
    mac = np.asarray(mac, float)
    fig, ax = _axes(ax, figsize=(1.0 + 0.55 * mac.shape[1], 1.0 + 0.5 * mac.shape[0]))
    im = ax.imshow(mac, vmin=0, vmax=1, cmap="viridis")
    ax.set_xticks(range(mac.shape[1]), col_labels, rotation=60, fontsize=7)
    ax.set_yticks(range(mac.shape[0]), row_labels, fontsize=7)
    for i in range(mac.shape[0]):
        for j in range(mac.shape[1]):
            ax.text(j, i, f"{mac[i, j]:.2f}", ha="center", va="center", fontsize=6,
                    color="black" if mac[i, j] > 0.5 else "white")
    ax.set_xlabel("model")
    ax.set_ylabel("test")
    ax.set_title(title, fontsize=10)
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
    """
    fig, ax = _axes(ax, figsize=(6.5, 4.0))
    for label, f in tracks:
        ax.semilogx(values, f, "o-", ms=3, lw=1, label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("peak frequency (Hz)")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", lw=0.3, alpha=0.6)
    if tracks:
        ax.legend(fontsize=7, ncol=2)
    return fig


def plot_condition(freq, cond, *, threshold=None, title="Interface condition number", ax=None):
    """Condition number of the interface matrix per line."""
    fig, ax = _axes(ax, figsize=(8.0, 3.0))
    ax.semilogy(freq, cond, lw=1)
    if threshold:
        ax.axhline(threshold, color="r", lw=0.8, ls="--", label=f"warning above {threshold:.0e}")
        ax.legend(fontsize=8)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("cond")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", lw=0.3, alpha=0.6)
    return fig
