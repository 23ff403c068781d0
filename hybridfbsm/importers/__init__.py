"""File formats in and out: UFF (58/58b, 55, geometry), CSV, HDF5 and modal fits.

UFF datasets 2414 (analysis data: :func:`read_analysis`,
:func:`frequency_response`) and 82 (trace lines: :func:`read_traces`) are
read through pyuff, under the same one-line error contract.

One module per format, each with a reader and its writer; this module picks
the right one by content (HDF5 signature, UFF ``-1`` delimiter) and suffix:

>>> import os, tempfile
>>> import numpy as np
>>> from hybridfbsm.frf import frf_example
>>> frf = frf_example("accelerance")              # 2-DOF closed form, 120 lines
>>> path = os.path.join(tempfile.mkdtemp(), "chain.uff")
>>> write(frf, path)                              # format from the suffix
>>> back = read(path)
>>> bool(np.allclose(back.data, frf.data, rtol=1e-12)), summary(path)["n_freq"]   # summary: headers only
(True, 120)

Every reader returns an :class:`hybridfbsm.FRF` in SI units (or with
``units="unknown"`` when the file gives none); every writer writes to a
temporary file and renames it, so a failed write leaves nothing behind.
"""
from __future__ import annotations

from pathlib import Path

from hybridfbsm.errors import FormatError
from hybridfbsm.frf import FRF
from hybridfbsm.modal import ModalModel

from . import csv, hdf5, modal_fit, uff
from ._io import check_file
from ._uff_pyuff import AnalysisData, NodalResponse, TraceLine, frequency_response, read_analysis, read_traces

__all__ = ["read", "write", "summary", "read_modal", "write_modal", "detect_format", "uff", "csv", "hdf5",
           "modal_fit", "SUFFIXES", "read_analysis", "frequency_response", "read_traces", "AnalysisData",
           "NodalResponse", "TraceLine"]

#: file suffix -> format name
SUFFIXES = {".uff": "uff", ".unv": "uff", ".uf": "uff", ".csv": "csv", ".h5": "hdf5", ".hdf5": "hdf5",
            ".hdf": "hdf5"}
_HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"
_MODULES = {"uff": uff, "csv": csv, "hdf5": hdf5}


def _by_suffix(path: Path) -> str | None:
    return SUFFIXES.get(path.suffix.lower())


def detect_format(path) -> str:
    """``"uff"``, ``"csv"`` or ``"hdf5"`` from the file's first bytes, else its suffix.

    Parameters
    ----------
    path : str or Path
        The file (it is opened for its first bytes when it exists).

    Raises
    ------
    FormatError
        Neither the content nor the suffix tells.
    """
    path = check_file(path)
    with open(path, "rb") as fh:
        head = fh.read(4096)
    if head.startswith(_HDF5_MAGIC):
        return "hdf5"
    first = next((ln.strip() for ln in head.splitlines() if ln.strip()), b"")
    if first == b"-1":
        return "uff"
    fmt = _by_suffix(path)
    if fmt:
        return fmt
    if b"," in first or first.startswith(b"# hybridfbsm-csv"):
        return "csv"
    raise FormatError(f"{path}: cannot tell the file format from its content or suffix {path.suffix!r}; expected "
                      "UFF (.uff/.unv), CSV (.csv) or HDF5 (.h5/.hdf5)")


def read(path, *, kind=None, units=None, band=None, outputs=None, inputs=None, allow_missing=False,
         **opts) -> FRF:
    """Read an FRF matrix from UFF, CSV or HDF5 (chosen by content and suffix).

    Parameters
    ----------
    path : path-like
    kind : {"receptance", "mobility", "accelerance"}, optional
        Needed only when the file does not tell; must agree when it does.
    units : str, optional
        Unit of the values when the file gives none (``"g/N"``, ``"SI"``;
        ``"unknown"`` keeps them as read).
    band : (f_min_hz, f_max_hz), optional
        Read only these lines (HDF5 and 58b read only those bytes).
    outputs, inputs : sequence of DOF labels, optional
        Read only these DOFs, in this order and with these signs.
    allow_missing : bool
        Fill absent output/input pairs with NaN instead of refusing them.
    **opts
        Format-specific options: UFF ``geometry``, ``local_cs``,
        ``zero_direction``, ``group``; CSV ``layout``.

    Returns
    -------
    FRF
    """
    fmt = detect_format(path)
    return _MODULES[fmt].read(path, kind=kind, units=units, band=band, outputs=outputs, inputs=inputs,
                              allow_missing=allow_missing, **opts)


def _write_format(path: Path) -> str:
    fmt = _by_suffix(path)
    if fmt is None:
        raise FormatError(f"{path}: cannot tell which format to write from the suffix {path.suffix!r}; use .uff, "
                          ".unv, .csv, .h5 or .hdf5")
    return fmt


def write(frf: FRF, path, **opts) -> None:
    """Write an FRF in the format of the suffix (atomically).

    Parameters
    ----------
    frf : FRF
    path : path-like
        ``.uff``/``.unv``, ``.csv`` or ``.h5``/``.hdf5``.
    **opts
        UFF: ``binary``, ``precision``, ``coherence``, ``description``;
        CSV: ``layout``, ``values``, ``phase_unit``, ``digits``;
        HDF5: ``dtype``, ``compression``, ``block_lines``.
    """
    path = Path(path)
    _MODULES[_write_format(path)].write(frf, path, **opts)


def summary(path) -> dict:
    """Summary of an FRF file, reading headers only where the format allows.

    Parameters
    ----------
    path : str or Path
        The FRF file (UFF, CSV or HDF5).

    Returns
    -------
    dict
        At least ``format, path, n_freq, f_min_hz, f_max_hz, kind, units,
        outputs, inputs, n_functions, problem`` (labels "node:dir"; ``problem``
        says why :func:`read` would refuse the file, or is None).
    """
    fmt = detect_format(path)
    out = _MODULES[fmt].summary(path)
    out["path"] = str(path)
    return out


def read_modal(path, *, shapes=None, **opts) -> ModalModel:
    """Read a modal model: UFF dataset 55 records, or a modal table CSV with shapes.

    Parameters
    ----------
    path : path-like
        ``.uff``/``.unv`` (mode shapes, frequencies and damping from dataset
        55) or a modal table ``.csv``.
    shapes : path-like, optional
        For a table: the shapes CSV or UFF 55 file (default
        ``<stem>_shapes.csv``).
    **opts
        ``group``; for a table also ``freq_tol``.
    """
    fmt = detect_format(path)
    if fmt == "uff":
        if shapes is not None:
            raise TypeError("shapes= goes with a modal table CSV; a UFF file carries its own shapes")
        return uff.read_modal(path, **opts)
    if fmt == "csv":
        return modal_fit.read(path, shapes, **opts)
    raise FormatError(f"{path}: modal models are read from UFF (dataset 55) or a modal table CSV, not {fmt}")


def write_modal(model: ModalModel, path, **opts) -> None:
    """Write a modal model as UFF dataset 55 (``.uff``/``.unv``) or as a table + shapes CSV (``.csv``).

    Parameters
    ----------
    model : ModalModel
    path : str or Path
        Target file; its suffix picks the format.
    **opts
        Options of the format's writer (:func:`hybridfbsm.importers.uff.write_modal`,
        :func:`hybridfbsm.importers.modal_fit.write`).
    """
    path = Path(path)
    fmt = _write_format(path)
    if fmt == "uff":
        uff.write_modal(model, path, **opts)
    elif fmt == "csv":
        modal_fit.write(model, path, **opts)
    else:
        raise FormatError(f"{path}: modal models are written as UFF (dataset 55) or CSV, not {fmt}")
