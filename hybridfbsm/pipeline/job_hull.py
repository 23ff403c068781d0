"""Read of a job's hull FRFs: from an HDF5 file only the lines of the band and the channels the job uses.

A hull test can be far larger than what a job couples (600 channels x 60
impacts x 3,200 lines is about 1 GB on disk and 1.8 GB in complex128,
while the coupling uses the virtual points' channels and the test's hull
channels). The stages then hold, reduce and weight only those.
"""
from __future__ import annotations

import numpy as np


def _node(label) -> int | None:
    """Node number of a DOF label such as ``"hull/1005:+Z"`` or ``"101:+X"``; None when it has none."""
    text = str(label).rpartition("/")[2].rpartition(":")[0].strip()
    try:
        return int(text)
    except ValueError:
        return None


def used_nodes(job) -> set[int] | None:
    """Hull nodes a job refers to: virtual-point sensors and impacts, connection nodes, the test file's
    hull channels (``[test] hull_nodes``) and the DOF labels of ``[[sweep]] outputs``, ``[output] export``
    and ``[prediction] outputs``.

    None when a value or the test file cannot be read here: every channel is then read, and the stage
    that uses the value names the fault.
    """
    from hybridfbsm import importers
    from hybridfbsm.errors import HybridFBSMError

    cfg = job.settings
    try:
        nodes = set()
        for vp in cfg.hull.virtual_points:
            nodes.update(int(n) for n in (*vp.sensors, *vp.impacts))
            nodes.add(vp.node)
        nodes.update(c.hull_node for c in cfg.connection)
        labels = [*cfg.output.export, *(cfg.prediction.outputs if cfg.prediction is not None else ())]
        labels += [x for sw in cfg.sweep for x in sw.outputs]
        if cfg.test is not None:
            lo, hi = cfg.test.hull_nodes
            s = importers.summary(job.file("test", "frf"))
            labels += [x for x in (*s["outputs"], *s["inputs"]) if lo <= (_node(x) or -1) <= hi]
    except (HybridFBSMError, ValueError, TypeError, KeyError, OSError):
        return None
    nodes.update(n for n in map(_node, labels) if n is not None)
    return nodes


def read_hull(job, path):
    """The hull FRF of a job.

    An HDF5 file gives only the channels at :func:`used_nodes` (in the file's
    order; all of them when the job has a ``[tpa]`` or ``[[identify]]``) and the
    lines of ``[band]``, with the line below ``f_min`` and the one above
    ``f_max`` when an end falls between two lines (so that the caller's cover
    check and band cut see the same lines as on the whole file; when both ends
    are lines the cut keeps everything and copies nothing). Other formats are
    read whole.

    Parameters
    ----------
    job : hybridfbsm.jobs.Job
    path : Path
        The ``[hull] file``.

    Returns
    -------
    FRF
        Values exactly as :func:`hybridfbsm.importers.read` gives them for these
        lines and channels.
    """
    from hybridfbsm import importers
    from hybridfbsm.importers import hdf5

    if importers.detect_format(path) != "hdf5":
        return importers.read(path)
    f_min, f_max = job.settings.band.f_min, job.settings.band.f_max
    freq, outputs, inputs = hdf5.tables(path)
    if freq[0] > f_min + 1e-9 or freq[-1] < f_max - 1e-9:  # read_inputs refuses it, naming the file's lines
        return importers.read(path)
    i0 = max(int(np.searchsorted(freq, f_min, side="right")) - 1, 0)
    i1 = min(int(np.searchsorted(freq, f_max, side="left")), len(freq) - 1)
    lines = (freq[i0], freq[max(i0, i1)])
    if job.settings.tpa is not None or job.settings.identify.tables:  # their stages use channels named nowhere
        return importers.read(path, band=lines)
    nodes = used_nodes(job)
    if nodes is None:
        return importers.read(path, band=lines)
    outs = tuple(d.full_label for d in outputs if d.node in nodes)
    ins = tuple(d.full_label for d in inputs if d.node in nodes)
    if not outs or not ins:  # the job's own checks name what is missing
        return importers.read(path, band=lines)
    return importers.read(path, band=lines, outputs=None if len(outs) == len(outputs) else outs,
                          inputs=None if len(ins) == len(inputs) else ins)
