"""UFF writer: 151, 164, 2411 and one dataset 58/58b per output/input pair.

Part of :mod:`hybridfbsm.importers.uff`.
"""
from __future__ import annotations

import datetime
import os
import warnings
from pathlib import Path

import numpy as np

from hybridfbsm.dofs import Dof
from hybridfbsm.errors import FormatError, GridError, HybridFBSMWarning
from hybridfbsm.frf import FRF

from . import _io
from ._uff_records import (
    _WIDTHS,
    COHERENCE_TYPE,
    FORCE_SPEC,
    FREQUENCY_SPEC,
    FRF_TYPE,
    FUNCTION_TYPES,
    KIND_SPEC,
    ORD_TYPES,
)


# ==================================================================== writer
def _fmt_line(text: str) -> str:
    return f"{text[:80]:<80}\n"


def _now() -> datetime.datetime:
    """Time stamp of written files; SOURCE_DATE_EPOCH (seconds, UTC) fixes it for reproducible files."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if epoch:
        return datetime.datetime.fromtimestamp(int(epoch), datetime.UTC)
    return datetime.datetime.now()


def _header_151(name: str, description: str) -> str:
    now = _now()
    d, t = now.strftime("%d-%b-%y"), now.strftime("%H:%M:%S")
    from hybridfbsm import __version__
    prog = f"hybridfbsm {__version__}"
    return ("    -1\n   151\n" + _fmt_line(name) + _fmt_line(description or "NONE") + _fmt_line(prog)
            + f"{d:<10}{t:<10}{0:10d}{0:10d}{0:10d}\n" + f"{d:<10}{t:<10}\n" + _fmt_line(prog)
            + f"{d:<10}{t:<10}\n    -1\n")


def _header_164() -> str:
    nums = "%25.16e%25.16e%25.16e\n%25.16e\n" % (1.0, 1.0, 1.0, 273.15)
    return "    -1\n   164\n" + f"{1:10d}{'SI - mks (Newton)':<20}{2:10d}\n" + nums.replace("e", "D") + "    -1\n"


def _nodes_2411(dofs: list[Dof]) -> str:
    seen: dict[int, tuple] = {}
    for d in dofs:
        if d.coord is not None and d.node not in seen:
            seen[d.node] = d.coord
    if not seen:
        return ""
    body = "".join(f"{n:10d}{0:10d}{0:10d}{11:10d}\n" + "%25.16e%25.16e%25.16e\n" % tuple(c)
                   for n, c in seen.items())
    return "    -1\n  2411\n" + body + "    -1\n"


_AXIS_TEXT = {"receptance": ("Displacement", "m"), "mobility": ("Velocity", "m/s"),
              "accelerance": ("Acceleration", "m/s^2")}


def _axis_line(spec, len_exp, force_exp, label, unit) -> str:
    return f"{spec:10d}{len_exp:5d}{force_exp:5d}{0:5d} {label[:20]:<20} {unit[:20]:<20}\n"


def _grid_fields(freq: np.ndarray, binary: bool) -> tuple[bool, float, float]:
    """Even spacing (and x_min, dx) when the header's E13.5 fields reproduce the grid."""
    # one line: dx 1 is a placeholder; an x_min that E13.5 would round goes uneven like any other grid
    dx = (freq[-1] - freq[0]) / (len(freq) - 1) if len(freq) > 1 else 1.0
    x0s, dxs = float("%13.5e" % freq[0]), float("%13.5e" % dx)
    if np.abs(x0s + dxs * np.arange(len(freq)) - freq).max() <= 1e-9 * max(abs(freq[-1]), dx):
        return True, x0s, dxs
    if not binary:
        xs = np.array([float("%13.5e" % v) for v in freq])
        if np.any(np.diff(xs) <= 0):
            raise GridError("cannot write this frequency grid to ASCII UFF: its uneven abscissa is E13.5 (6 digits) "
                            "and rounding makes lines coincide; write binary=True or HDF5")
        err = float(np.abs(xs - freq).max())
        if err > 1e-12 * abs(freq[-1]):
            warnings.warn(f"the frequency grid is not exactly representable in UFF 58 ASCII (E13.5 abscissa "
                          f"fields): it is written with up to {err:.3g} Hz rounding; write binary=True or HDF5 to "
                          "keep it exactly", HybridFBSMWarning, stacklevel=4)
    return False, 0.0, 0.0


def _function_text(h: dict, values: np.ndarray, binary: bool, double: bool) -> bytes:
    """One dataset 58/58b record; ``values`` are the flat data values."""
    n_bytes = values.size * (8 if double else 4)
    type_line = (f"{58:6d}b{1:6d}{2:6d}{11:12d}{n_bytes:12d}{0:6d}{0:6d}{0:12d}{0:12d}\n" if binary
                 else f"{58:6d}{'':74}\n")
    head = ("    -1\n" + type_line + "".join(_fmt_line(s) for s in h["ids"])
            + f"{h['type']:5d}{0:10d}{0:5d}{0:10d} {h['rsp_ent'][:10]:<10}{h['rsp_node']:10d}{h['rsp_dir']:4d} "
              f"{h['ref_ent'][:10]:<10}{h['ref_node']:10d}{h['ref_dir']:4d}\n"
            + f"{h['ord_type']:10d}{h['n_pts']:10d}{int(h['even']):10d}{h['x_min']:13.5e}{h['dx']:13.5e}"
              f"{0.0:13.5e}\n" + "".join(h["axes"]))
    if binary:
        body = values.astype("<f8" if double else "<f4").tobytes() + b"\n"
    else:
        body = _ascii_block(values, h["widths"]).encode("ascii")
    return head.encode("latin-1", "replace") + body + b"    -1\n"


def _ascii_block(values: np.ndarray, widths: tuple) -> str:
    fmts = ["%13.5e" if w == 13 else "%20.12e" for w in widths]
    per = len(fmts)
    n_full = values.size // per
    line = "".join(fmts) + "\n"
    text = (line * n_full) % tuple(values[:n_full * per].tolist())
    rest = values[n_full * per:]
    if rest.size:
        text += ("".join(fmts[:rest.size]) + "\n") % tuple(rest.tolist())
    return text


def _flat(x: np.ndarray, y: np.ndarray, even: bool) -> np.ndarray:
    cols = ([] if even else [x]) + ([y.real, y.imag] if np.iscomplexobj(y) else [y])
    return np.column_stack(cols).ravel() if len(cols) > 1 else np.asarray(cols[0], float)


def write(frf: FRF, path, *, binary: bool = False, precision: str = "double", coherence: bool = True,
          description: str = "") -> None:
    """Write an FRF matrix as UFF: 151, 164 (if SI), 2411 (if coordinates), one 58/58b per pair.

    Parameters
    ----------
    frf : FRF
    path : path-like
        Written atomically (temporary file, then rename).
    binary : bool
        Write 58b (binary, exact) instead of ASCII 58.
    precision : {"double", "single"}
        Ordinate precision (ASCII: E20.12 or E13.5 fields).
    coherence : bool
        Also write the coherence (function type 6) when the FRF has one.
    description : str
        Text for the 151 header.

    Notes
    -----
    Pairs that are NaN on every line (missing) are not written; a pair with
    some NaN lines is refused.
    """
    if precision not in ("double", "single"):
        raise ValueError(f"precision must be 'double' or 'single', got {precision!r}")
    double = precision == "double"
    even, x0, dx = _grid_fields(frf.freq, binary)
    with _io.atomic_write(path, "wb") as fh:
        fh.write(_header_151(Path(path).stem, description or frf.source).encode("latin-1", "replace"))
        if frf.units == "SI":
            fh.write(_header_164().encode())
        fh.write(_nodes_2411(list(frf.outputs) + list(frf.inputs)).encode())
        for rec in _records(frf, even, x0, dx, binary, double, coherence):
            fh.write(rec)


def _records(frf: FRF, even, x0, dx, binary, double, coherence):
    known = frf.units == "SI"
    lab, unit = _AXIS_TEXT[frf.kind]
    axes = [_axis_line(FREQUENCY_SPEC, 0, 0, "Frequency", "Hz"),
            _axis_line(KIND_SPEC[frf.kind], 1, 0, lab, unit if known else "NONE"),
            _axis_line(FORCE_SPEC, 0, 1, "Force", "N" if known else "NONE"),
            _axis_line(0, 0, 0, "NONE", "NONE")]
    coh_axes = axes[:1] + [_axis_line(0, 0, 0, "Coherence", "NONE")] + [_axis_line(0, 0, 0, "NONE", "NONE")] * 2
    for i, o in enumerate(frf.outputs):
        for j, r in enumerate(frf.inputs):
            y = frf.data[:, i, j]
            if _missing(y, frf, o, r):
                continue
            h = _rec_fields(o, r, FRF_TYPE, 6 if double else 5, axes, frf, even, x0, dx)
            yield _function_text(h, _flat(frf.freq, y, even), binary, double)
            if coherence and frf.coherence is not None and _coherence_written(frf.coherence[:, i, j], frf, o, r):
                h = _rec_fields(o, r, COHERENCE_TYPE, 4 if double else 2, coh_axes, frf, even, x0, dx)
                yield _function_text(h, _flat(frf.freq, frf.coherence[:, i, j], even), binary, double)


def _missing(y: np.ndarray, frf: FRF, o: Dof, r: Dof) -> bool:
    bad = ~np.isfinite(y)
    if bad.all():
        return True
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise FormatError(f"cannot write {_io.pair_label(o, r)} to UFF: it is not finite at {frf.freq[k]:g} Hz "
                          "(UFF has no missing values); drop the pair or write HDF5")
    return False


def _coherence_written(c: np.ndarray, frf: FRF, o: Dof, r: Dof) -> bool:
    """Whether a pair's coherence can be written; a partly missing one is left out with a warning."""
    bad = ~np.isfinite(c)
    if bad.any() and not bad.all():
        k = int(np.flatnonzero(bad)[0])
        warnings.warn(f"the coherence of {_io.pair_label(o, r)} is not finite at {frf.freq[k]:g} Hz (UFF has no "
                      "missing values): it is not written", HybridFBSMWarning, stacklevel=5)
    return not bad.any()


def _rec_fields(o: Dof, r: Dof, ftype, ord_type, axes, frf, even, x0, dx) -> dict:
    cplx, double = ORD_TYPES[ord_type]
    ids = [f"{FUNCTION_TYPES[ftype]} {o.full_label} / {r.full_label}", frf.source[-80:] or "NONE",
           _now().strftime("%d-%b-%y %H:%M:%S"), "hybridfbsm", "NONE"]
    return dict(ids=ids, type=ftype, rsp_ent=o.group or "NONE", rsp_node=o.node, rsp_dir=o.uff_code,
                ref_ent=r.group or "NONE", ref_node=r.node, ref_dir=r.uff_code, ord_type=ord_type,
                n_pts=len(frf.freq), even=even, x_min=x0, dx=dx, axes=axes, widths=_WIDTHS[(cplx, double, even)])


