"""A quick look at any FRF file: magnitude, phase and (where present) coherence, one figure.

Used by ``hybridfbsm plot``. matplotlib is imported only here and only when
a figure is drawn; the figure is built with :class:`matplotlib.figure.Figure`
on the Agg canvas (no pyplot, no display needed).
"""
from __future__ import annotations

from pathlib import Path

from .errors import ConfigError

#: most curves drawn in one figure (each is one output/input pair)
MAX_CURVES = 36


def _labels(text: str | None) -> list[str] | None:
    return None if text is None else [s.strip() for s in text.split(",") if s.strip()]


def quicklook(path, outputs: str | None = None, inputs: str | None = None, out=None, band=None) -> Path:
    """Draw the FRF file ``path`` and save the figure.

    Parameters
    ----------
    path : path-like
        Any FRF file :func:`hybridfbsm.importers.read` reads.
    outputs, inputs : str, optional
        Comma-separated DOF labels (e.g. ``"101:+X,102:+Y"``); default all
        (refused above :data:`MAX_CURVES` pairs: choose some).
    out : path-like, optional
        Image file (suffix picks the format: .png, .pdf, .svg); default
        ``<file stem>.png`` in the current folder.
    band : (f_min_hz, f_max_hz), optional
        Lines to draw.

    Returns
    -------
    pathlib.Path
        The image written (atomically: temporary name, then rename).
    """
    from . import importers
    from .plots import check_image_path

    out = Path(out) if out is not None else Path(Path(path).stem + ".png")
    fmt = check_image_path(out, "--out")  # before reading: a wrong suffix costs nothing
    frf = importers.read(path, outputs=_labels(outputs), inputs=_labels(inputs), band=band, allow_missing=True)
    n = frf.data.shape[1] * frf.data.shape[2]
    if n > MAX_CURVES:
        raise ConfigError(f"{path}: {frf.data.shape[1]} outputs x {frf.data.shape[2]} inputs are {n} curves, more "
                          f"than {MAX_CURVES}; choose some with --outputs and --inputs")
    fig = _figure(frf, Path(path).name)
    from .importers._io import atomic_path

    with atomic_path(out) as tmp:
        fig.savefig(tmp, format=fmt, dpi=110)
    return out


def _figure(frf, title: str):
    import numpy as np
    from matplotlib.figure import Figure

    coh = frf.coherence is not None and np.isfinite(frf.coherence).any()
    rows = 3 if coh else 2
    fig = Figure(figsize=(8, 2.6 * rows), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True)
    f = frf.freq
    for i, o in enumerate(frf.outputs):
        for j, r in enumerate(frf.inputs):
            y = frf.data[:, i, j]
            name = f"{o.full_label} / {r.full_label}"
            axes[0].semilogy(f, np.abs(y), lw=0.9, label=name)
            axes[1].plot(f, np.degrees(np.angle(y)), lw=0.9)
            if coh:
                axes[2].plot(f, frf.coherence[:, i, j], lw=0.9)
    axes[0].set_ylabel(f"|H| ({frf.unit_label})")
    axes[0].set_title(f"{title}: {frf.kind}")
    axes[1].set_ylabel("phase (deg)")
    axes[1].set_ylim(-180, 180)
    axes[1].set_yticks([-180, -90, 0, 90, 180])
    if coh:
        axes[2].set_ylabel("coherence")
        axes[2].set_ylim(0, 1.05)
    axes[-1].set_xlabel("frequency (Hz)")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    if frf.data.shape[1] * frf.data.shape[2] <= 12:
        axes[0].legend(fontsize="small", loc="best")
    return fig
