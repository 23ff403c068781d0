"""UFF (universal file format) reader and writer.

Reads datasets 58 (ASCII) and 58b (binary) functions, 164 units, 15/2411
nodes, 18/2420 coordinate systems, 151 headers and 55 mode shapes; writes
151, 164, 2411, 58/58b and 55 so that pyuff and other tools read them back.

Dataset 58/58b is parsed here with numpy (pyuff parses ASCII numbers one by
one in Python, which is slow on lab-sized files): a file is opened as a
memory map, records are found by their ``    -1`` delimiters, each 58 record's
11 header lines are parsed, and its data block is located by computing its
length (58b: the byte count in its header, never by lines; ASCII: the number
of lines from the point count and the format), and checked to end with a
``    -1`` line. pyuff remains the peer the tests check against.

Conventions (see ``docs/formats.md``):

- function type 4 = FRF, 6 = coherence; ordinate spec type 8/11/12
  (displacement/velocity/acceleration) over 13 (force) gives
  receptance/mobility/accelerance.
- direction codes +-1..6 = X, Y, Z, RX, RY, RZ; a negative code is the
  negative axis (its data are negated into the positive one's row).
- dataset 164 gives factors with ``SI = file value / factor``.
"""
from __future__ import annotations

import datetime
import math
import mmap
import os
import re
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from hybridfbsm.dofs import AXES, Dof, DofTable
from hybridfbsm.errors import DofMismatchError, FormatError, GridError, KindError
from hybridfbsm.frf import FRF, KINDS, check_grid, check_kind, unit_factor
from hybridfbsm.modal import ModalModel

from . import _io

FUNCTION_TYPES = {
    0: "general", 1: "time response", 2: "auto spectrum", 3: "cross spectrum", 4: "FRF",
    5: "transmissibility", 6: "coherence", 7: "auto correlation", 8: "cross correlation",
    9: "power spectral density", 10: "energy spectral density", 11: "probability density function",
    12: "spectrum", 13: "cumulative frequency distribution", 14: "peaks valley", 15: "stress/cycles",
    16: "strain/cycles", 17: "orbit", 18: "mode indicator function", 19: "force pattern",
    20: "partial power", 21: "partial coherence", 22: "eigenvalue", 23: "eigenvector",
    24: "shock response spectrum", 25: "finite impulse response filter", 26: "multiple coherence",
    27: "order function", 28: "phase compensation"}
FRF_TYPE, COHERENCE_TYPE = 4, 6
#: ordinate specific data type -> FRF kind (over force, spec type 13)
SPEC_KIND = {8: "receptance", 11: "mobility", 12: "accelerance"}
KIND_SPEC = {v: k for k, v in SPEC_KIND.items()}
FORCE_SPEC, FREQUENCY_SPEC, TIME_SPEC = 13, 18, 17
#: ordinate data type -> (complex, double precision)
ORD_TYPES = {2: (False, False), 4: (False, True), 5: (True, False), 6: (True, True)}
#: (complex, double, even abscissa) -> ASCII field widths of one data line
_WIDTHS = {(False, False, True): (13,) * 6, (False, False, False): (13,) * 6,
           (True, False, True): (13,) * 6, (True, False, False): (13,) * 6,
           (False, True, True): (20,) * 4, (False, True, False): (13, 20, 13, 20),
           (True, True, True): (20,) * 4, (True, True, False): (13, 20, 20)}
_NONE = {"", "none", "null", "n/a", "-"}
_D_TO_E = bytes.maketrans(b"Dd", b"Ee")
_NUM = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[EeDd][-+]?\d+)?")
_NUM_B = re.compile(rb"[-+]?(?:\d+\.?\d*|\.\d+)(?:[EeDd][-+]?\d+)?")
_DELIM = b"    -1"
_DELIM_LINE = re.compile(rb"(?m)^[ \t]*-1[ \t]*\r?$")
#: specific data types of dataset 58 axes (for messages)
SPEC_NAMES = {0: "unknown", 1: "general", 2: "stress", 3: "strain", 5: "temperature", 6: "heat flux",
              8: "displacement", 9: "reaction force", 11: "velocity", 12: "acceleration", 13: "excitation force",
              15: "pressure", 16: "mass", 17: "time", 18: "frequency", 19: "rpm", 20: "order",
              21: "sound pressure", 22: "sound intensity", 23: "sound power"}
_MOTION_OR_GENERAL = {0, 1, 8, 11, 12}
_FORCE_OR_GENERAL = {0, 1, 9, 13}


# ====================================================================== file
class _File:
    """A UFF file opened read-only as a memory map (closed by ``with``)."""

    def __init__(self, path):
        self.path = _io.check_file(path)
        self._fh = open(self.path, "rb")
        self.buf = mmap.mmap(self._fh.fileno(), 0, access=mmap.ACCESS_READ)
        self.size = len(self.buf)
        self.notes: list[tuple] = []

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.buf.close()
        self._fh.close()

    def line(self, pos: int) -> tuple[bytes, int]:
        """The line at byte ``pos`` (without its line end) and where the next starts."""
        nl = self.buf.find(b"\n", pos)
        end = self.size if nl < 0 else nl
        raw = self.buf[pos:end]
        if raw.endswith(b"\r"):
            raw = raw[:-1]
        return raw, (self.size if nl < 0 else nl + 1)

    def skip_blank(self, pos: int) -> int:
        while pos < self.size:
            raw, nxt = self.line(pos)
            if raw.strip():
                return pos
            pos = nxt
        return pos

    def is_delimiter(self, pos: int) -> bool:
        return pos < self.size and self.line(pos)[0].strip() == b"-1"

    def find_delimiter(self, pos: int) -> int | None:
        """Offset of the next ``    -1`` line at or after ``pos`` (None if none).

        Lines with another indentation (``-1``, ``  -1``) are found too, by a
        slower regular-expression search once the fast search fails.
        """
        start = pos
        while True:
            k = self.buf.find(_DELIM, pos)
            if k < 0:
                m = _DELIM_LINE.search(self.buf, start)
                return None if m is None else m.start()
            if (k == 0 or self.buf[k - 1] in b"\r\n") and self.line(k)[0].strip() == b"-1":
                return k
            pos = k + 1


# =================================================================== headers
@dataclass(frozen=True)
class Axis:
    """One axis of a dataset-58 function (records 8-11)."""

    spec: int
    len_exp: int
    force_exp: int
    temp_exp: int
    label: str
    unit: str


@dataclass(frozen=True)
class FunctionHeader:
    """Header of one dataset 58/58b function, as stored in the file."""

    record: int
    binary: bool
    ids: tuple
    func_type: int
    func_id: int
    version: int
    load_case: int
    rsp_entity: str
    rsp_node: int
    rsp_dir: int
    ref_entity: str
    ref_node: int
    ref_dir: int
    ord_type: int
    n_pts: int
    even: bool
    x_min: float
    dx: float
    z_value: float
    abscissa: Axis
    ordinate: Axis
    denominator: Axis
    z_axis: Axis
    byte_order: str = "<"
    n_bytes: int = 0
    data_start: int = 0
    data_end: int = 0

    @property
    def type_name(self) -> str:
        return FUNCTION_TYPES.get(self.func_type, f"function type {self.func_type}")

    @property
    def is_complex(self) -> bool:
        return ORD_TYPES[self.ord_type][0]

    @property
    def is_double(self) -> bool:
        return ORD_TYPES[self.ord_type][1]

    @property
    def values_per_point(self) -> int:
        return (2 if self.is_complex else 1) + (0 if self.even else 1)

    @property
    def n_values(self) -> int:
        return self.n_pts * self.values_per_point

    @property
    def widths(self) -> tuple:
        return _WIDTHS[(self.is_complex, self.is_double, self.even)]

    def where(self, path) -> str:
        """Text naming this record for messages: file, record number, type and DOFs."""
        return f"{path}: record {self.record} (dataset 58{'b' if self.binary else ''}, {self.type_name} " \
               f"{self.rsp_node}:{self.rsp_dir} / {self.ref_node}:{self.ref_dir})"


@dataclass(frozen=True)
class Record:
    """One dataset of a UFF file: its number (1-based), type and byte span."""

    number: int
    dataset: int
    binary: bool
    start: int
    end: int
    function: FunctionHeader | None = None


def _int(text: str, default: int = 0) -> int:
    text = text.strip()
    return default if not text else int(text)


def _floats(text: str) -> list[float]:
    """Numbers of a header line; handles Fortran D exponents and touching fields."""
    return [float(t.replace("D", "E").replace("d", "e")) for t in _NUM.findall(text)]


def _dataset_type(raw: bytes, where: str) -> tuple[int, bool]:
    m = re.match(rb"\s*(\d+)\s*([bB]?)", raw)
    if not m:
        raise FormatError(f"{where}: the line after '    -1' must give the dataset number, found "
                          f"{_io.decode(raw[:40])!r}")
    return int(m[1]), bool(m[2])


def _parse_58b_line(raw: bytes, where: str) -> tuple[str, int]:
    """Byte order and byte count of a ``58b`` type line."""
    tok = raw.split()
    try:
        order, fp, n_lines, n_bytes = (int(t) for t in tok[1:5])
    except (ValueError, IndexError):
        raise FormatError(f"{where}: the 58b line must give byte order, float format, ASCII line count and "
                          f"byte count, found {_io.decode(raw)!r}") from None
    if order not in (1, 2) or fp != 2 or n_lines != 11:
        raise FormatError(f"{where}: unsupported 58b layout (byte order {order}, float format {fp}, "
                          f"{n_lines} ASCII lines); expected byte order 1 or 2, IEEE format 2 and 11 lines")
    return ("<" if order == 1 else ">"), n_bytes


def _rec6(text: str, where: str) -> dict:
    """Record 6: function type, ids, response and reference node/direction."""
    try:
        return dict(func_type=_int(text[0:5]), func_id=_int(text[5:15]), version=_int(text[15:20]),
                    load_case=_int(text[20:30]), rsp_entity=text[31:41].strip(), rsp_node=_int(text[41:51]),
                    rsp_dir=_int(text[51:55]), ref_entity=text[56:66].strip(), ref_node=_int(text[66:76]),
                    ref_dir=_int(text[76:80]))
    except ValueError:
        tok = text.split()
        if len(tok) == 10:
            try:
                v = [int(tok[i]) for i in (0, 1, 2, 3, 5, 6, 8, 9)]
                return dict(func_type=v[0], func_id=v[1], version=v[2], load_case=v[3], rsp_entity=tok[4],
                            rsp_node=v[4], rsp_dir=v[5], ref_entity=tok[7], ref_node=v[6], ref_dir=v[7])
            except ValueError:
                pass
    raise FormatError(f"{where}: header line 6 (function type, nodes, directions) cannot be read: {text!r}")


def _rec7(text: str, where: str) -> dict:
    """Record 7: ordinate data type, point count, spacing, abscissa min and step."""
    try:
        ints = [_int(text[0:10]), _int(text[10:20]), _int(text[20:30])]
        nums = _floats(text[30:])
    except ValueError:
        nums = _floats(text)
        ints, nums = [int(v) for v in nums[:3]], nums[3:]
    if len(ints) < 3 or len(nums) < 2:
        raise FormatError(f"{where}: header line 7 (data type, points, spacing, abscissa) cannot be read: {text!r}")
    ord_type, n_pts, spacing = ints
    if ord_type not in ORD_TYPES:
        raise FormatError(f"{where}: ordinate data type {ord_type} is not one of 2 (real single), 4 (real double), "
                          "5 (complex single), 6 (complex double)")
    if n_pts <= 0:
        raise FormatError(f"{where}: the header gives {n_pts} points; a function needs at least one")
    if spacing not in (0, 1):
        raise FormatError(f"{where}: abscissa spacing {spacing} must be 0 (uneven) or 1 (even)")
    even = spacing == 1
    x_min, dx = nums[0], nums[1]
    if even and not dx > 0:
        raise GridError(f"{where}: even abscissa with increment {dx:g}: it must be > 0")
    return dict(ord_type=ord_type, n_pts=n_pts, even=even, x_min=x_min, dx=dx,
                z_value=nums[2] if len(nums) > 2 else 0.0)


def _axis(text: str, where: str, k: int) -> Axis:
    """Records 8-11: specific data type, unit exponents, label, unit label."""
    try:
        return Axis(_int(text[0:10]), _int(text[10:15]), _int(text[15:20]), _int(text[20:25]),
                    text[26:46].strip(), text[47:67].strip())
    except ValueError:
        tok = text.split()
        try:
            return Axis(*(int(t) for t in tok[:4]), " ".join(tok[4:5]), " ".join(tok[5:6]))
        except (ValueError, TypeError):
            raise FormatError(f"{where}: header line {k} (axis data type, unit exponents, labels) cannot be "
                              f"read: {text!r}") from None


def _function_header(f: _File, type_line: bytes, pos: int, number: int, binary: bool) -> tuple[FunctionHeader, int]:
    """Parse the 11 header lines of a 58 record and locate its data; returns header and end delimiter offset."""
    where = f"{f.path}: record {number} (dataset 58{'b' if binary else ''})"
    order, n_bytes = _parse_58b_line(type_line, where) if binary else ("<", 0)
    lines = []
    for k in range(11):
        if pos >= f.size:
            raise FormatError(f"{where}: the file ends inside the 11-line function header")
        raw, pos = f.line(pos)
        lines.append(_io.decode(raw))
    fields = dict(_rec6(lines[5], where), **_rec7(lines[6], where))
    axes = [_axis(lines[7 + k], where, 8 + k) for k in range(4)]
    head = FunctionHeader(number, binary, tuple(s.strip() for s in lines[:5]), abscissa=axes[0],
                          ordinate=axes[1], denominator=axes[2], z_axis=axes[3], byte_order=order,
                          n_bytes=n_bytes, data_start=pos, **fields)
    end = _binary_end(f, head, where) if binary else _ascii_end(f, head, where)
    return replace(head, data_end=end[0]), end[1]


def _binary_end(f: _File, h: FunctionHeader, where: str) -> tuple[int, int]:
    """End of a 58b data block (by its byte count) and offset of its closing delimiter.

    A byte count that disagrees with the point count is accepted only when
    the closing ``-1`` line follows exactly after the bytes the points need
    (pyuff writes ``n_pts * 8`` for complex data, half the real size); the
    record is then noted in ``f.notes``.
    """
    need = h.n_values * (8 if h.is_double else 4)
    end = h.data_start + need
    if end > f.size:
        raise FormatError(f"{where}: the header promises {h.n_pts} points ({need} bytes) but the file ends "
                          f"{end - f.size} bytes early: it is truncated")
    pos = _after_eol(f, end)
    if not f.is_delimiter(pos):
        count = "" if h.n_bytes == need else f" (its header's byte count {h.n_bytes} does not fit either)"
        raise FormatError(f"{where}: after the {need} data bytes of its {h.n_pts} points there is no '    -1' "
                          f"line (found {f.buf[pos:pos + 20]!r}){count}; the record is damaged")
    if h.n_bytes != need:
        f.notes.append((h.record, h.n_bytes, need))
    return end, pos


def _after_eol(f: _File, pos: int) -> int:
    while pos < f.size and f.buf[pos] in b"\r\n":
        pos += 1
    return pos


def _ascii_end(f: _File, h: FunctionHeader, where: str) -> tuple[int, int]:
    """End of an ASCII data block, computed from the point count; searched if lines vary."""
    per_line = len(h.widths)
    n_lines = -(-h.n_values // per_line)
    _, second = f.line(h.data_start)
    last = h.data_start + (n_lines - 1) * (second - h.data_start)
    if last < f.size and (n_lines == 1 or f.buf[last - 1] == 0x0A):
        raw, after = f.line(last)
        if raw.strip() and raw.strip() != b"-1" and f.is_delimiter(after):
            return after, after
    end = f.find_delimiter(h.data_start)
    if end is None:
        raise FormatError(f"{where}: no closing '    -1' line after the data: the file is truncated")
    if f.buf[h.data_start:end].count(b"\n") < n_lines:  # fewer lines than the format needs: count values
        _ascii_values(f.buf[h.data_start:end], h, where)
    return end, end


def _scan(f: _File) -> list[Record]:
    """All records of a file; dataset 58 headers parsed, data skipped."""
    recs: list[Record] = []
    pos = f.skip_blank(0)
    while pos < f.size:
        raw, nxt = f.line(pos)
        if raw.strip() != b"-1":
            after = f"after record {len(recs)}" if recs else "at the start of the file"
            raise FormatError(f"{f.path}: expected a '    -1' record delimiter {after} (byte {pos}), found "
                              f"{_io.decode(raw[:40])!r}; this is not a UFF file or a record is damaged")
        number = len(recs) + 1
        type_line, body = f.line(nxt)
        dataset, binary = _dataset_type(type_line, f"{f.path}: record {number}")
        head = None
        if dataset == 58:
            head, end = _function_header(f, type_line, body, number, binary)
        else:
            end = f.find_delimiter(body)
            if end is None:
                raise FormatError(f"{f.path}: record {number} (dataset {dataset}) has no closing '    -1' line: "
                                  "the file is truncated")
        recs.append(Record(number, dataset, binary, body, end, head))
        pos = f.skip_blank(f.line(end)[1])
    if not recs:
        raise FormatError(f"{f.path}: holds no UFF record")
    if f.notes:
        r = [str(n[0]) for n in f.notes]
        warnings.warn(f"{f.path}: {len(r)} 58b record(s) ({', '.join(r[:5])}{', ...' if len(r) > 5 else ''}) give "
                      f"a byte count ({f.notes[0][1]}) that is not their data size ({f.notes[0][2]}); the closing "
                      "'-1' follows after the data size, so it is used (pyuff writes such counts for complex data)",
                      stacklevel=3)
    return recs


# ====================================================================== data
def _ascii_values(block: bytes, h: FunctionHeader, where: str) -> np.ndarray:
    """Numbers of an ASCII data block; exactly ``h.n_values`` of them or an error."""
    if b"D" in block or b"d" in block:
        block = block.translate(_D_TO_E)
    try:
        v = np.fromstring(block, dtype=float, sep=" ")
    except ValueError:
        v = None
    if v is None or len(v) != h.n_values:
        v = _ascii_values_slow(block, h.widths, where)
    if len(v) < h.n_values:
        vals = f" ({h.n_values} values)" if h.n_values != h.n_pts else ""
        raise FormatError(f"{where}: the header promises {h.n_pts} points{vals} but only {len(v)} values "
                          "follow: the record is truncated")
    if len(v) > h.n_values:
        raise FormatError(f"{where}: holds {len(v)} values, more than the {h.n_values} its header promises "
                          f"({h.n_pts} points)")
    return v


def _ascii_values_slow(block: bytes, widths: tuple, where: str) -> np.ndarray:
    """Line by line: whitespace, then fixed-width fields, then touching numbers."""
    out: list[float] = []
    for k, raw in enumerate(block.splitlines(), 1):
        line = raw.rstrip()
        if not line.strip():
            continue
        try:
            out.extend(float(t) for t in line.split())
            continue
        except ValueError:
            pass
        out.extend(_line_fields(line, widths, f"{where}: data line {k}"))
    return np.array(out, dtype=float)


def _line_fields(line: bytes, widths: tuple, where: str) -> list[float]:
    vals, p, i = [], 0, 0
    try:
        while p < len(line):
            w = widths[i % len(widths)]
            fld, p, i = line[p:p + w], p + w, i + 1
            if fld.strip():
                vals.append(float(fld))
        return vals
    except ValueError:
        pass
    toks = _NUM_B.findall(line)
    if b"".join(toks) == b"".join(line.split()):
        return [float(t) for t in toks]
    bad = next((t for t in line.split() if not _NUM_B.fullmatch(t)), line.strip())
    raise FormatError(f"{where} holds {_io.decode(bad[:30])!r}, which is not a number")


def _load(f: _File, h: FunctionHeader, where: str, lines: slice | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Abscissa and ordinate of one function (``lines`` selects points).

    Returns float64 abscissa and float64 or complex128 ordinate (copies, file
    units). 58b files with an even abscissa read only the selected bytes.
    """
    partial = h.binary and h.even and lines is not None
    if h.binary:
        v = _binary_values(f, h, lines if partial else None)
    else:
        v = _ascii_values(f.buf[h.data_start:h.data_end], h, where)
    if h.even:
        y = v.view(np.complex128) if h.is_complex else v
        if lines is not None and not partial:
            y = y[lines]
        k0 = 0 if lines is None else lines.start
        return h.x_min + h.dx * np.arange(k0, k0 + len(y)), y
    pts = v.reshape(-1, h.values_per_point)
    x = pts[:, 0].copy()
    y = pts[:, 1] + 1j * pts[:, 2] if h.is_complex else pts[:, 1].copy()
    if lines is not None:
        x, y = x[lines], y[lines]
    return x, y


def _binary_values(f: _File, h: FunctionHeader, lines: slice | None) -> np.ndarray:
    """Values of a 58b block read by byte count (a slice of points when even)."""
    dt = np.dtype(h.byte_order + ("f8" if h.is_double else "f4"))
    vpp = h.values_per_point
    first, count = 0, h.n_values
    if lines is not None and h.even:
        first, count = lines.start * vpp, (lines.stop - lines.start) * vpp
    raw = np.frombuffer(f.buf, dtype=dt, count=count, offset=h.data_start + first * dt.itemsize)
    out = raw.astype(np.float64)
    del raw
    return out


# ================================================================= small sets
@dataclass(frozen=True)
class Units:
    """Dataset 164: factors with ``SI value = file value / factor``."""

    code: int
    description: str
    temp_mode: int
    length: float
    force: float
    temp: float
    temp_offset: float

    @property
    def frf_factor(self) -> float:
        """Multiply a (length/force) FRF in file units by this to get SI."""
        return self.force / self.length

    @property
    def is_si(self) -> bool:
        return math.isclose(self.length, 1.0, rel_tol=1e-12) and math.isclose(self.force, 1.0, rel_tol=1e-12)


def _body_lines(f: _File, rec: Record) -> list[str]:
    return [_io.decode(x.rstrip(b"\r")) for x in f.buf[rec.start:rec.end].split(b"\n")][:-1]


def _parse_164(f: _File, rec: Record) -> Units:
    where = f"{f.path}: record {rec.number} (dataset 164)"
    lines = _body_lines(f, rec)
    if len(lines) < 2:
        raise FormatError(f"{where}: too short; expected a units line and the factors")
    head = lines[0]
    try:
        code, desc, mode = _int(head[0:10]), head[10:30].strip(), _int(head[30:40], 2)
    except ValueError:
        raise FormatError(f"{where}: the units line cannot be read: {head!r}") from None
    nums = _floats(" ".join(lines[1:]))
    if len(nums) < 4:
        raise FormatError(f"{where}: expected 4 factors (length, force, temperature, offset), found {len(nums)}")
    if nums[0] <= 0 or nums[1] <= 0:
        raise FormatError(f"{where}: length and force factors must be > 0, got {nums[0]:g}, {nums[1]:g}")
    return Units(code, desc, mode, *nums[:4])


@dataclass(frozen=True)
class CoordSystem:
    """A coordinate system: ``global = origin + rotation @ local`` (cartesian)."""

    number: int
    type: int  # 0 cartesian, 1 cylindrical, 2 spherical
    rotation: np.ndarray
    origin: np.ndarray
    reference: int = 0
    name: str = ""


@dataclass
class Geometry:
    """Nodes (15/2411) and coordinate systems (18/2420) of a UFF file.

    ``nodes`` maps a node number to (coordinates in its definition system,
    definition system, displacement system). Coordinates are in file units;
    :meth:`position` gives metres when a dataset 164 is known.
    """

    nodes: dict = field(default_factory=dict)
    systems: dict = field(default_factory=dict)
    units: Units | None = None
    source: str = ""

    def merge(self, other: "Geometry") -> "Geometry":
        """This geometry completed by ``other`` (this one wins where both define a node or system)."""
        return Geometry({**other.nodes, **self.nodes}, {**other.systems, **self.systems},
                        self.units or other.units, self.source or other.source)

    def _global(self, number: int, seen=()) -> tuple[np.ndarray, np.ndarray, int]:
        """Rotation, origin (global) and type of system ``number``."""
        if number == 0:
            return np.eye(3), np.zeros(3), 0
        cs = self.systems.get(number)
        if cs is None:
            raise DofMismatchError(f"{self.source}: coordinate system {number} is used but not defined "
                                   "(no dataset 18 or 2420 gives it)")
        if number in seen:
            raise FormatError(f"{self.source}: coordinate systems {seen + (number,)} refer to each other in a loop")
        r_ref, o_ref, _ = self._global(cs.reference, seen + (number,))
        return r_ref @ cs.rotation, r_ref @ cs.origin + o_ref, cs.type

    def position(self, node: int) -> tuple | None:
        """Global position of ``node`` in metres (file units if no dataset 164), or None."""
        if node not in self.nodes:
            return None
        xyz, def_cs, _ = self.nodes[node]
        rot, origin, kind = self._global(def_cs)
        local = _cartesian(np.asarray(xyz, float), kind, f"{self.source}: node {node}")
        g = origin + rot @ local
        if self.units is not None:
            g = g / self.units.length
        return tuple(float(v) for v in g)

    def rotation(self, node: int) -> tuple[np.ndarray | None, int]:
        """Rotation local->global of the node's displacement system (None if global) and its number."""
        if node not in self.nodes:
            return None, 0
        disp = self.nodes[node][2]
        if disp == 0:
            return None, 0
        rot, _, kind = self._global(disp)
        if kind != 0:
            raise DofMismatchError(f"{self.source}: node {node} displaces in coordinate system {disp}, which is "
                                   f"{'cylindrical' if kind == 1 else 'spherical'}: only cartesian systems can be "
                                   "rotated; pass local_cs='keep' to keep the local directions")
        if np.allclose(rot, np.eye(3), atol=1e-9):
            return None, disp
        return rot, disp


def _cartesian(xyz: np.ndarray, kind: int, where: str) -> np.ndarray:
    if kind == 0:
        return xyz
    if kind == 1:  # r, theta (deg), z
        t = np.radians(xyz[1])
        return np.array([xyz[0] * np.cos(t), xyz[0] * np.sin(t), xyz[2]])
    if kind == 2:  # r, theta (deg, from z), phi (deg)
        t, p = np.radians(xyz[1]), np.radians(xyz[2])
        return xyz[0] * np.array([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)])
    raise FormatError(f"{where}: coordinate system type {kind} is not 0, 1 or 2")


def _parse_nodes(f: _File, rec: Record) -> dict:
    """Datasets 15 and 2411: node, definition system, displacement system, color, x, y, z."""
    text = " ".join(_body_lines(f, rec))
    nums = _floats(text)
    if len(nums) % 7:
        raise FormatError(f"{f.path}: record {rec.number} (dataset {rec.dataset}): {len(nums)} numbers is not a "
                          "whole number of nodes (7 each: node, 2 systems, color, x, y, z)")
    v = np.array(nums).reshape(-1, 7)
    return {int(r[0]): ((r[4], r[5], r[6]), int(r[1]), int(r[2])) for r in v}


def _parse_18(f: _File, rec: Record) -> dict:
    """Dataset 18: systems given by origin, a point on +x and a point in the +xz plane."""
    lines = [x for x in _body_lines(f, rec)]
    where = f"{f.path}: record {rec.number} (dataset 18)"
    if len(lines) % 4:
        raise FormatError(f"{where}: {len(lines)} lines is not a whole number of systems (4 lines each)")
    out = {}
    for k in range(0, len(lines), 4):
        ints = [int(v) for v in _floats(lines[k])]
        pts = _floats(lines[k + 2]) + _floats(lines[k + 3])
        if len(ints) < 3 or len(pts) != 9:
            raise FormatError(f"{where}: system at body line {k + 1} is incomplete")
        o, px, pxz = (np.array(pts[i:i + 3]) for i in (0, 3, 6))
        out[ints[0]] = CoordSystem(ints[0], ints[1], _axes_from_points(o, px, pxz, where), o, ints[2],
                                   lines[k + 1].strip())
    return out


def _axes_from_points(o, px, pxz, where) -> np.ndarray:
    """Columns: local x (towards ``px``), y (normal to the xz plane), z (in it, towards ``pxz``)."""
    ex = px - o
    ey = np.cross(pxz - o, ex)
    if np.linalg.norm(ex) == 0 or np.linalg.norm(ey) == 0:
        raise FormatError(f"{where}: a coordinate system's defining points are collinear")
    ex, ey = ex / np.linalg.norm(ex), ey / np.linalg.norm(ey)
    return np.column_stack([ex, ey, np.cross(ex, ey)])


def _parse_2420(f: _File, rec: Record) -> dict:
    """Dataset 2420: per system a label line, a name and a 4x3 matrix (3 axis rows, origin row)."""
    lines = _body_lines(f, rec)[2:]
    where = f"{f.path}: record {rec.number} (dataset 2420)"
    if len(lines) % 6:
        raise FormatError(f"{where}: {len(lines)} lines is not a whole number of systems (6 lines each)")
    out = {}
    for k in range(0, len(lines), 6):
        ints = [int(v) for v in _floats(lines[k])]
        m = np.array(_floats(" ".join(lines[k + 2:k + 6])))
        if len(ints) < 2 or m.size != 12:
            raise FormatError(f"{where}: system at body line {k + 3} is incomplete")
        m = m.reshape(4, 3)
        out[ints[0]] = CoordSystem(ints[0], ints[1], m[:3].T.copy(), m[3].copy(), 0, lines[k + 1].strip())
    return out


def _geometry(f: _File, recs: list[Record]) -> Geometry:
    geo = Geometry(source=str(f.path))
    for rec in recs:
        if rec.dataset in (15, 2411):
            geo.nodes.update(_parse_nodes(f, rec))
        elif rec.dataset == 18:
            geo.systems.update(_parse_18(f, rec))
        elif rec.dataset == 2420:
            geo.systems.update(_parse_2420(f, rec))
        elif rec.dataset == 164 and geo.units is None:
            geo.units = _parse_164(f, rec)
    return geo


def read_geometry(path) -> Geometry:
    """Nodes, coordinate systems and units of a UFF file (datasets 15, 2411, 18, 2420, 164).

    Parameters
    ----------
    path : path-like
        A UFF file.

    Returns
    -------
    Geometry
        Use :meth:`Geometry.position` (metres) and :meth:`Geometry.rotation`.
    """
    with _File(path) as f:
        return _geometry(f, _scan(f))


def read_units(path) -> Units | None:
    """The first dataset 164 of a file (None when it has none)."""
    with _File(path) as f:
        for rec in _scan(f):
            if rec.dataset == 164:
                return _parse_164(f, rec)
    return None


# ================================================================ functions
@dataclass(frozen=True)
class Function:
    """One dataset-58 function as stored: header, abscissa and ordinate (file units)."""

    header: FunctionHeader
    x: np.ndarray
    y: np.ndarray


def read_functions(path, unique: bool = True) -> list[Function]:
    """Every dataset 58/58b function of a file, of any type, as stored.

    Parameters
    ----------
    path : path-like
    unique : bool
        Refuse two functions of the same type with the same response and
        reference DOF and different data (the error names both records).

    Returns
    -------
    list of Function
    """
    out = []
    with _File(path) as f:
        for rec in _scan(f):
            if rec.function is not None:
                h = rec.function
                x, y = _load(f, h, h.where(f.path))
                out.append(Function(h, x, y))
    if unique:
        _check_unique(out, path)
    return out


def _check_unique(funcs: list[Function], path) -> None:
    seen: dict[tuple, Function] = {}
    for fn in funcs:
        h = fn.header
        key = (h.func_type, h.rsp_node, abs(h.rsp_dir), h.ref_node, abs(h.ref_dir), h.load_case)
        if key in seen:
            first = seen[key]
            sign = np.sign(h.rsp_dir * h.ref_dir * first.header.rsp_dir * first.header.ref_dir) or 1
            same = len(first.y) == len(fn.y) and np.array_equal(first.y, sign * fn.y)
            if not same:
                raise DofMismatchError(
                    f"{path}: records {first.header.record} and {h.record} both hold the {h.type_name} of "
                    f"response {h.rsp_node}:{h.rsp_dir} / reference {h.ref_node}:{h.ref_dir} with different data")
        else:
            seen[key] = fn


def read_headers(path) -> list[FunctionHeader]:
    """Headers of every dataset 58/58b function; data blocks are skipped, not read."""
    with _File(path) as f:
        return [r.function for r in _scan(f) if r.function is not None]


# ======================================================================= units
def _label_unit(h: FunctionHeader) -> str | None:
    """FRF unit from the function's own unit labels, e.g. ``"(m/s^2)/(N)"``; None if absent."""
    num = h.ordinate.unit.strip()
    den = h.denominator.unit.strip()
    if num.lower() in _NONE:
        return None
    if den.lower() in _NONE or den == "1":
        return num
    return f"({num})/({den})"


def _unit_kind(unit: str) -> tuple[str, float] | None:
    """Kind and factor of an FRF unit string, or None if it is not one."""
    for kind in KINDS:
        try:
            return kind, unit_factor(unit, kind)
        except KindError:
            continue
    return None


@dataclass(frozen=True)
class _Meaning:
    kind: str | None
    factor: float | None
    how: str


def _meaning(h: FunctionHeader, units: Units | None, where: str) -> _Meaning:
    """FRF kind and unit factor of one function from its spec types, labels and dataset 164."""
    o, d = h.ordinate.spec, h.denominator.spec
    if o not in _MOTION_OR_GENERAL or d not in _FORCE_OR_GENERAL:
        raise KindError(f"{where}: this FRF is {SPEC_NAMES.get(o, f'spec {o}')} over "
                        f"{SPEC_NAMES.get(d, f'spec {d}')}, not a motion over force (receptance, mobility or "
                        "accelerance)")
    spec_kind = SPEC_KIND.get(h.ordinate.spec) if h.denominator.spec == FORCE_SPEC else None
    label = _label_unit(h)
    parsed = _unit_kind(label) if label else None
    if label and parsed is None and h.denominator.unit.strip().lower() not in _NONE:
        raise KindError(f"{where}: unit labels {h.ordinate.unit!r} over {h.denominator.unit!r} are not an FRF unit "
                        "this reader knows (such as 'g/N' or '(m/s^2)/N'); pass units= to declare them")
    if parsed and spec_kind and parsed[0] != spec_kind:
        raise KindError(f"{where}: inconsistent units: the spec types {h.ordinate.spec}/{h.denominator.spec} say "
                        f"{spec_kind}, but the unit label {label!r} is a {parsed[0]} unit")
    if parsed:
        return _Meaning(parsed[0], parsed[1], f"unit label {label!r}")
    if spec_kind and units is not None:
        return _Meaning(spec_kind, units.frf_factor, f"dataset 164 ({units.description or units.code})")
    return _Meaning(spec_kind, None, "no units")


def _resolve(meanings: list[tuple[FunctionHeader, _Meaning]], kind, units, source) -> tuple[str, str, list]:
    """One kind and units for all functions; per-function factors."""
    kinds = {m.kind for _, m in meanings if m.kind}
    if len(kinds) > 1:
        ex = {m.kind: h.record for h, m in meanings if m.kind}
        raise KindError(f"{source}: the FRFs are of different kinds: " +
                        ", ".join(f"record {r} is {k}" for k, r in ex.items()) + "; read them separately")
    file_kind = kinds.pop() if kinds else None
    if kind is not None:
        check_kind(kind)
        if file_kind and kind != file_kind:
            raise KindError(f"{source}: the file holds {file_kind} FRFs but kind={kind!r} was given; read without "
                            "kind= and convert with FRF.to_kind")
    kind = file_kind or kind
    if kind is None:
        h = meanings[0][0]
        raise KindError(f"{source}: cannot tell the FRF kind (record {h.record}: ordinate spec type "
                        f"{h.ordinate.spec} over {h.denominator.spec}, unit label {h.ordinate.unit!r}); pass "
                        "kind='receptance', 'mobility' or 'accelerance'")
    return kind, *_resolve_units(meanings, kind, units, source)


def _resolve_units(meanings, kind, units, source) -> tuple[str, list]:
    if units is not None and str(units).lower() == "unknown":
        return "unknown", [1.0] * len(meanings)
    given = None if units is None else (1.0 if str(units).upper() == "SI" else unit_factor(units, kind))
    factors = [m.factor for _, m in meanings]
    if given is not None:
        for (h, m) in meanings:
            if m.factor is not None and not math.isclose(m.factor, given, rel_tol=1e-9):
                raise KindError(f"{source}: inconsistent units: record {h.record} gives {m.how} (factor "
                                f"{m.factor:g} to SI) but units={units!r} (factor {given:g}) was given")
        return "SI", [given] * len(meanings)
    known = [f is not None for f in factors]
    if all(known):
        return "SI", factors
    if not any(known):
        return "unknown", [1.0] * len(meanings)
    a = next(h.record for (h, _), k in zip(meanings, known) if k)
    b = next(h.record for (h, _), k in zip(meanings, known) if not k)
    raise KindError(f"{source}: inconsistent units: record {a} has units but record {b} has none; pass units= "
                    "to declare them for all")


# ================================================================== assembly
def _dof(node: int, code: int, what: str, where: str, zero_direction, group: str) -> Dof:
    if code == 0:
        if zero_direction is None:
            raise FormatError(f"{where}: {what} direction code 0 (a scalar, no direction) at node {node}; an FRF "
                              "needs directions +-1..6: pass zero_direction='+Z' (for example) to read it so")
        return Dof.parse(f"{node}:{zero_direction}", group)
    if abs(code) > 6:
        raise FormatError(f"{where}: {what} direction code {code} at node {node} is not one of +-1..6")
    return Dof.from_uff(node, code, group)


def _abscissa_scale(h: FunctionHeader, where: str) -> float:
    """Factor to Hz of a function's abscissa."""
    unit = h.abscissa.unit.strip().lower()
    if h.abscissa.spec == TIME_SPEC or unit in ("s", "sec", "ms"):
        raise GridError(f"{where}: the abscissa is time ({h.abscissa.unit or 'spec 17'}), not frequency")
    if unit in ("rad/s", "rad/sec"):
        return 1.0 / (2 * np.pi)
    if unit in ("khz",):
        return 1e3
    return 1.0


def _grid(f: _File, heads: list[FunctionHeader]) -> np.ndarray:
    """Common frequency axis (Hz) of functions; every function must have it."""
    first = heads[0]
    ref = _axis_of(f, first)
    scale = _abscissa_scale(first, first.where(f.path))
    for h in heads[1:]:
        same_even = h.even and first.even and (h.n_pts, h.x_min, h.dx) == (first.n_pts, first.x_min, first.dx)
        if same_even and _abscissa_scale(h, h.where(f.path)) == scale:
            continue
        x = _axis_of(f, h)
        if len(x) != len(ref) or not np.allclose(x, ref, rtol=1e-9, atol=1e-12 * max(1.0, abs(ref[-1]))):
            raise GridError(f"{f.path}: frequency axes differ: record {h.record} has {len(x)} lines "
                            f"{x[0]:g}-{x[-1]:g} Hz, record {first.record} has {len(ref)} lines "
                            f"{ref[0]:g}-{ref[-1]:g} Hz")
    return ref


def _axis_of(f: _File, h: FunctionHeader) -> np.ndarray:
    where = h.where(f.path)
    scale = _abscissa_scale(h, where)
    x = h.x_min + h.dx * np.arange(h.n_pts) if h.even else _load(f, h, where)[0]
    return check_grid(x * scale, where=where)


@dataclass
class _Plan:
    head: FunctionHeader
    out: Dof
    inp: Dof
    meaning: _Meaning | None = None


def _plans(f: _File, heads, zero_direction, group) -> list[_Plan]:
    out = []
    for h in heads:
        where = h.where(f.path)
        out.append(_Plan(h, _dof(h.rsp_node, h.rsp_dir, "response", where, zero_direction, group),
                         _dof(h.ref_node, h.ref_dir, "reference", where, zero_direction, group)))
    return out


def _wanted(plans: list[_Plan], outputs, inputs, by_node: bool) -> list[_Plan]:
    def keys(req):
        if req is None:
            return None
        dofs = [Dof.parse(d) for d in ([req] if isinstance(req, str) else req)]
        return {(d.node,) if by_node else (d.node, d.axis) for d in dofs}

    ko, ki = keys(outputs), keys(inputs)

    def hit(d, k):
        return k is None or ((d.node,) if by_node else (d.node, d.axis)) in k

    return [p for p in plans if hit(p.out, ko) and hit(p.inp, ki)]


def _fill(f: _File, plans: list[_Plan], lines: slice, factors, allow_missing) -> tuple:
    """FRF matrix from the planned functions: data, have-mask, tables."""
    outs, ins = _io.DofCollector(), _io.DofCollector()
    pos = [(outs.add(p.out), ins.add(p.inp)) for p in plans]
    n_f = lines.stop - lines.start
    data = np.empty((n_f, len(outs), len(ins)), np.complex128)
    owner = -np.ones((len(outs), len(ins)), int)
    for k, (p, ((i, si), (j, sj))) in enumerate(zip(plans, pos)):
        where = p.head.where(f.path)
        _, y = _load(f, p.head, where, lines)
        _io.check_values(y, where, allow_nan=allow_missing)
        y = y * (factors[k] * si * sj)
        if owner[i, j] >= 0:
            _duplicate(f.path, plans[owner[i, j]], p, data[:, i, j], y)
            continue
        data[:, i, j] = y
        owner[i, j] = k
    return data, owner, outs.table(), ins.table()


def _duplicate(path, first: _Plan, again: _Plan, have: np.ndarray, new: np.ndarray) -> None:
    if np.array_equal(have, new):
        warnings.warn(f"{path}: record {again.head.record} repeats record {first.head.record} "
                      f"({_io.pair_label(again.out, again.inp)}) with the same data; it is skipped", stacklevel=4)
        return
    raise DofMismatchError(f"{path}: records {first.head.record} and {again.head.record} both hold the FRF "
                           f"{_io.pair_label(first.out, first.inp)} with different data")


def _coherence(f: _File, heads, outs: DofTable, ins: DofTable, freq, lines, opts) -> np.ndarray | None:
    """Coherence beside the FRF matrix (NaN where a pair has none), or None."""
    if not heads:
        return None
    grid = _grid(f, heads)
    if len(grid) != len(freq) or not np.allclose(grid, freq, rtol=1e-9):
        raise GridError(f"{f.path}: the coherence (record {heads[0].record}, {len(grid)} lines) has another "
                        f"frequency axis than the FRFs ({len(freq)} lines)")
    coh = np.full((lines.stop - lines.start, len(outs), len(ins)), np.nan)
    for p in _plans(f, heads, opts["zero_direction"], opts["group"]):
        if outs.contains(p.out) and ins.contains(p.inp):
            i, j = outs.locate([p.out])[0][0], ins.locate([p.inp])[0][0]
            coh[:, i, j] = np.real(_load(f, p.head, p.head.where(f.path), lines)[1])
    return coh


def _with_coords(table: DofTable, geo: Geometry | None) -> DofTable:
    if geo is None or not geo.nodes:
        return table
    return DofTable([replace(d, coord=geo.position(d.node)) if d.node in geo.nodes else d for d in table])


def _skip_warning(path, others: list[FunctionHeader]) -> None:
    if not others:
        return
    counts: dict[str, list[int]] = {}
    for h in others:
        counts.setdefault(h.type_name, []).append(h.record)
    text = "; ".join(f"{len(r)} {name} (record{'s' if len(r) > 1 else ''} {', '.join(map(str, r[:5]))}"
                     f"{', ...' if len(r) > 5 else ''})" for name, r in counts.items())
    warnings.warn(f"{path}: skipped functions that are not FRFs: {text}", stacklevel=3)


def _no_frf_message(path, recs: list[Record]) -> str:
    funcs = [r.function for r in recs if r.function is not None]
    if funcs:
        counts: dict[str, int] = {}
        for h in funcs:
            counts[h.type_name] = counts.get(h.type_name, 0) + 1
        kinds = ", ".join(f"{n} {name}" for name, n in counts.items())
        return (f"{path}: holds no FRF (dataset 58 function type 4): its {len(funcs)} function(s) are {kinds}; "
                "read them with importers.uff.read_functions")
    sets = ", ".join(dict.fromkeys(str(r.dataset) for r in recs))
    hint = " (geometry: read it with importers.uff.read_geometry)" if {15, 2411} & {r.dataset for r in recs} else ""
    hint = " (mode shapes: read it with importers.read_modal)" if 55 in {r.dataset for r in recs} else hint
    return f"{path}: holds no FRF (no dataset 58); it has datasets {sets}{hint}"


def read(path, *, kind=None, units=None, band=None, outputs=None, inputs=None, allow_missing=False,
         geometry=None, local_cs="error", zero_direction=None, group="") -> FRF:
    """Read the FRFs of a UFF file (datasets 58/58b) into one FRF matrix.

    Parameters
    ----------
    path : path-like
        A ``.uff``/``.unv`` file.
    kind : {"receptance", "mobility", "accelerance"}, optional
        Needed only when the file does not tell (spec types, unit labels).
        A kind that contradicts the file is an error (convert with
        :meth:`FRF.to_kind` instead).
    units : str, optional
        FRF unit of the values (e.g. ``"g/N"``, ``"SI"``) when the file gives
        none; ``"unknown"`` keeps the values unconverted.
    band : (f_min_hz, f_max_hz), optional
        Keep only these lines (58b files read only those bytes).
    outputs, inputs : DOF labels, optional
        Keep only these DOFs (in this order, with these signs).
    allow_missing : bool
        Fill output/input pairs that the file lacks with NaN instead of
        refusing them (NaN values are then accepted too).
    geometry : path-like or Geometry, optional
        Nodes and coordinate systems from another file.
    local_cs : {"error", "keep", "global"}
        What to do with nodes whose displacement coordinate system is not the
        global one: refuse, keep the local directions (warning), or rotate the
        FRFs to global directions (needs all three directions of the node).
    zero_direction : str, optional
        Direction (e.g. ``"+Z"``) given to functions with direction code 0.
    group : str
        Group (substructure) name given to every DOF.

    Returns
    -------
    FRF
        SI units when the file gives them, else ``units="unknown"``.
    """
    if local_cs not in ("error", "keep", "global"):
        raise ValueError(f"local_cs must be 'error', 'keep' or 'global', got {local_cs!r}")
    with _File(path) as f:
        recs = _scan(f)
        heads = [r.function for r in recs if r.function is not None]
        frfs = [h for h in heads if h.func_type == FRF_TYPE]
        if not frfs:
            raise FormatError(_no_frf_message(f.path, recs))
        _skip_warning(f.path, [h for h in heads if h.func_type not in (FRF_TYPE, COHERENCE_TYPE)])
        geo = _geometry(f, recs)
        if geometry is not None:
            geo = geo.merge(geometry if isinstance(geometry, Geometry) else read_geometry(geometry))
        frf = _assemble(f, recs, frfs, [h for h in heads if h.func_type == COHERENCE_TYPE], geo,
                        dict(kind=kind, units=units, band=band, outputs=outputs, inputs=inputs,
                             allow_missing=allow_missing, local_cs=local_cs, zero_direction=zero_direction,
                             group=group))
    return frf


def _units_for(recs: list[Record], f: _File) -> dict[int, Units | None]:
    """Dataset 164 that applies to each record (the latest one before it)."""
    out, cur = {}, None
    for r in recs:
        if r.dataset == 164:
            cur = _parse_164(f, r)
        out[r.number] = cur
    return out


def _assemble(f, recs, frfs, cohs, geo, o) -> FRF:
    plans = _plans(f, frfs, o["zero_direction"], o["group"])
    rotated = _rotated_nodes(plans, geo, o["local_cs"], f.path)
    plans = _wanted(plans, o["outputs"], o["inputs"], by_node=bool(rotated))
    if not plans:
        raise DofMismatchError(f"{f.path}: no FRF has the requested outputs {o['outputs']} and inputs {o['inputs']}")
    units_at = _units_for(recs, f)
    meanings = [(p.head, _meaning(p.head, units_at[p.head.record], p.head.where(f.path))) for p in plans]
    kind, units, factors = _resolve(meanings, o["kind"], o["units"], str(f.path))
    freq = _grid(f, [p.head for p in plans])
    lines = _io.band_slice(freq, o["band"], str(f.path))
    data, owner, outs, ins = _fill(f, plans, lines, factors, o["allow_missing"])
    if (owner < 0).any():
        if not o["allow_missing"]:
            raise _io.missing_pairs_error(str(f.path), outs, ins, owner >= 0)
        data[:, owner < 0] = np.nan
    coh = _coherence(f, cohs, outs, ins, freq, lines, o)
    frf = FRF(freq[lines], data, _with_coords(outs, geo), _with_coords(ins, geo), kind, units, coh, str(f.path))
    if rotated:
        frf = _to_global(frf, rotated)
    if o["outputs"] is not None or o["inputs"] is not None:
        frf = frf.sel(outputs=o["outputs"], inputs=o["inputs"])
    return frf


# ============================================================ local systems
def _rotated_nodes(plans, geo: Geometry, policy: str, path) -> dict:
    """Nodes whose displacement system is not global: node -> rotation (local -> global)."""
    out = {}
    for n in dict.fromkeys([p.out.node for p in plans] + [p.inp.node for p in plans]):
        if policy == "keep" and n in geo.nodes and geo.nodes[n][2] != 0:
            warnings.warn(f"{path}: node {n} displaces in local coordinate system {geo.nodes[n][2]}: its "
                          "directions are kept local (local_cs='keep')", stacklevel=4)
            continue
        rot, cs = geo.rotation(n)
        if rot is None:
            continue
        if policy == "error":
            raise DofMismatchError(f"{path}: node {n} displaces in local coordinate system {cs}, so its +X/+Y/+Z "
                                   "are not the global directions; pass local_cs='global' to rotate its FRFs "
                                   "(needs all three directions) or local_cs='keep' to keep them local")
        out[n] = rot
    return out


def _to_global(frf: FRF, rotated: dict) -> FRF:
    """Rotate the rows and columns of the given nodes to global directions: H_g = R H_l R^T."""
    data = frf.data.copy()
    outs, ins = list(frf.outputs), list(frf.inputs)
    for n, rot in rotated.items():
        for base in (0, 3):
            idx = _triad(outs, n, base, frf.source)
            if idx is not None:
                s = np.array([outs[i].sign for i in idx], float)
                block = data[:, idx, :] * s[None, :, None]
                data[:, idx, :] = np.einsum("ab,fbj->faj", rot, block)
                for a, i in enumerate(idx):
                    outs[i] = replace(outs[i], axis=base + a, sign=1)
            idx = _triad(ins, n, base, frf.source)
            if idx is not None:
                s = np.array([ins[i].sign for i in idx], float)
                block = data[:, :, idx] * s[None, None, :]
                data[:, :, idx] = np.einsum("fib,ab->fia", block, rot)
                for a, i in enumerate(idx):
                    ins[i] = replace(ins[i], axis=base + a, sign=1)
    if frf.coherence is not None:
        warnings.warn(f"{frf.source}: coherence is dropped: it cannot be rotated to global directions", stacklevel=4)
    return frf.replace(data=data, outputs=DofTable(outs), inputs=DofTable(ins), coherence=None)


def _triad(dofs: list[Dof], node: int, base: int, source) -> list[int] | None:
    """Positions of node's axes base..base+2 (X, Y, Z order); None if it has none of them."""
    pos = {d.axis: i for i, d in enumerate(dofs) if d.node == node and base <= d.axis < base + 3}
    if not pos:
        return None
    if len(pos) < 3:
        have = ", ".join(AXES[a] for a in sorted(pos))
        raise DofMismatchError(f"{source}: cannot rotate node {node} to global directions: it has only {have}; "
                               "all three are needed (or pass local_cs='keep')")
    return [pos[base], pos[base + 1], pos[base + 2]]


# =================================================================== summary
def summary(path) -> dict:
    """Header-only summary of a UFF file (data blocks are skipped, not read).

    Returns
    -------
    dict
        ``format, n_records, datasets, function_types, n_functions, n_freq,
        f_min_hz, f_max_hz, kind, units, outputs, inputs, precision, binary,
        coherence, n_nodes`` and ``problem`` (why :func:`read` would refuse
        the file, or None). Labels of direction code 0 show as ``"node:0"``.
    """
    with _File(path) as f:
        recs = _scan(f)
        heads = [r.function for r in recs if r.function is not None]
        frfs = [h for h in heads if h.func_type == FRF_TYPE]
        out = _summary_base(recs, heads, frfs)
        try:
            out["n_nodes"] = len(_geometry(f, recs).nodes)
            _summary_frf(f, recs, frfs, out)
        except (FormatError, GridError, KindError, DofMismatchError) as exc:
            out["problem"] = str(exc)
    return out


def _summary_base(recs, heads, frfs) -> dict:
    datasets: dict[str, int] = {}
    for r in recs:
        key = f"{r.dataset}{'b' if r.binary else ''}"
        datasets[key] = datasets.get(key, 0) + 1
    types: dict[str, int] = {}
    for h in heads:
        types[h.type_name] = types.get(h.type_name, 0) + 1
    return {"format": "uff", "n_records": len(recs), "datasets": datasets, "function_types": types,
            "n_functions": len(frfs), "n_freq": None, "f_min_hz": None, "f_max_hz": None, "kind": None,
            "units": None, "outputs": [], "inputs": [],
            "precision": sorted({"double" if h.is_double else "single" for h in heads}),
            "binary": any(h.binary for h in heads),
            "coherence": any(h.func_type == COHERENCE_TYPE for h in heads), "n_nodes": 0, "problem": None}


def _raw_label(node: int, code: int) -> str:
    return Dof.from_uff(node, code).label if 1 <= abs(code) <= 6 else f"{node}:{code}"


def _summary_frf(f: _File, recs, frfs, out: dict) -> None:
    """Fill the FRF part of a summary in steps, so that a later problem keeps the earlier facts."""
    if not frfs:
        out["problem"] = _no_frf_message(f.path, recs)
        return
    out["outputs"] = list(dict.fromkeys(_raw_label(h.rsp_node, h.rsp_dir) for h in frfs))
    out["inputs"] = list(dict.fromkeys(_raw_label(h.ref_node, h.ref_dir) for h in frfs))
    h = frfs[0]
    if h.even:
        scale = _abscissa_scale(h, h.where(f.path))
        out.update(n_freq=h.n_pts, f_min_hz=h.x_min * scale, f_max_hz=(h.x_min + h.dx * (h.n_pts - 1)) * scale)
    else:
        x = _axis_of(f, h)
        out.update(n_freq=len(x), f_min_hz=float(x[0]), f_max_hz=float(x[-1]))
    pairs = {(g.rsp_node, abs(g.rsp_dir), g.ref_node, abs(g.ref_dir)) for g in frfs}
    out["duplicate_pairs"] = len(frfs) - len(pairs)
    out["missing_pairs"] = len(out["outputs"]) * len(out["inputs"]) - len(pairs)
    units_at = _units_for(recs, f)
    m = _meaning(h, units_at[h.record], h.where(f.path))
    out["kind"], out["units"] = m.kind, ("SI" if m.factor is not None else "unknown")
    _plans(f, frfs, None, "")  # direction problems
    _summary_checks(f, frfs, units_at)


def _summary_checks(f: _File, frfs: list[FunctionHeader], units_at) -> None:
    """Header-level checks that :func:`read` would also make: one grid, one kind."""
    first = frfs[0]
    for h in frfs[1:]:
        if (h.even, h.n_pts, h.x_min, h.dx) != (first.even, first.n_pts, first.x_min, first.dx) and h.even:
            raise GridError(f"{f.path}: frequency axes differ: record {h.record} has {h.n_pts} lines from "
                            f"{h.x_min:g} Hz step {h.dx:g}, record {first.record} has {first.n_pts} from "
                            f"{first.x_min:g} step {first.dx:g}")
    meanings = [(h, _meaning(h, units_at[h.record], h.where(f.path))) for h in frfs]
    if any(m.kind for _, m in meanings):  # without any kind, read() needs kind=: not a file problem
        _resolve(meanings, None, None, str(f.path))


# ==================================================================== writer
def _fmt_line(text: str) -> str:
    return f"{text[:80]:<80}\n"


def _now() -> datetime.datetime:
    """Time stamp of written files; SOURCE_DATE_EPOCH (seconds, UTC) fixes it for reproducible files."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if epoch:
        return datetime.datetime.fromtimestamp(int(epoch), datetime.timezone.utc)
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
    if len(freq) < 2:
        return True, float("%13.5e" % freq[0]), 1.0
    dx = (freq[-1] - freq[0]) / (len(freq) - 1)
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
                          "keep it exactly", stacklevel=4)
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
            if coherence and frf.coherence is not None and np.isfinite(frf.coherence[:, i, j]).all():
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


def _rec_fields(o: Dof, r: Dof, ftype, ord_type, axes, frf, even, x0, dx) -> dict:
    cplx, double = ORD_TYPES[ord_type]
    ids = [f"{FUNCTION_TYPES[ftype]} {o.full_label} / {r.full_label}", frf.source[-80:] or "NONE",
           _now().strftime("%d-%b-%y %H:%M:%S"), "hybridfbsm", "NONE"]
    return dict(ids=ids, type=ftype, rsp_ent=o.group or "NONE", rsp_node=o.node, rsp_dir=o.uff_code,
                ref_ent=r.group or "NONE", ref_node=r.node, ref_dir=r.uff_code, ord_type=ord_type,
                n_pts=len(frf.freq), even=even, x_min=x0, dx=dx, axes=axes, widths=_WIDTHS[(cplx, double, even)])


# ===================================================================== modes
def read_modal(path, *, group: str = "") -> ModalModel:
    """Mode shapes of dataset 55 records (normal or complex modes) as a ModalModel.

    Parameters
    ----------
    path : path-like
        A UFF file with one dataset 55 per mode.
    group : str
        Group name given to the DOFs.

    Returns
    -------
    ModalModel
        Frequencies (Hz), viscous damping ratios, shapes as stored (3 or 6
        values per node), modal masses when every mode gives one (a modal
        mass of 0 means "not given": shapes are then taken as
        mass-normalised). Mode numbers are in ``mode_numbers(path)``.
    """
    modes = _read_55(path)
    return _modal_model(modes, str(path), group)


def mode_numbers(path) -> list[int]:
    """Mode number of each dataset 55 (the record's own, or its 1-based position)."""
    return [m["number"] for m in _read_55(path)]


def _read_55(path) -> list[dict]:
    with _File(path) as f:
        recs = _scan(f)
        modes = [_parse_55(f, r) for r in recs if r.dataset == 55]
        if not modes:
            raise FormatError(_no_55_message(f.path, recs))
        units = next((_parse_164(f, r) for r in recs if r.dataset == 164), None)
    if units is not None and not units.is_si:
        warnings.warn(f"{path}: mode shapes are kept as stored; the dataset 164 factors are not applied to them",
                      stacklevel=3)
    numbers = [m["number"] for m in modes]
    if 0 in numbers or len(set(numbers)) != len(numbers):
        for k, m in enumerate(modes, 1):
            m["number"] = k
    return modes


def _no_55_message(path, recs) -> str:
    sets = ", ".join(dict.fromkeys(str(r.dataset) for r in recs))
    return f"{path}: holds no mode shape (dataset 55); it has datasets {sets}"


def _parse_55(f: _File, rec: Record) -> dict:
    where = f"{f.path}: record {rec.number} (dataset 55)"
    lines = _body_lines(f, rec)
    if len(lines) < 8:
        raise FormatError(f"{where}: too short for a dataset 55 header")
    try:
        model, analysis, data_ch, spec, dtype, ndv = (int(v) for v in lines[5].split()[:6])
        ints = [int(v) for v in lines[6].split()]
    except ValueError:
        raise FormatError(f"{where}: header lines 6-7 cannot be read: {lines[5]!r}, {lines[6]!r}") from None
    if analysis not in (2, 3, 7):
        raise FormatError(f"{where}: analysis type {analysis} is not a mode shape (2 normal, 3/7 complex modes)")
    if dtype not in (2, 5) or ndv not in (3, 6):
        raise FormatError(f"{where}: data type {dtype} with {ndv} values per node; expected 2 (real) or 5 (complex) "
                          "with 3 or 6 values per node")
    n_int, n_real = ints[0], ints[1]
    int_vals = ints[2:2 + n_int]
    nums = _floats(" ".join(lines[7:]))
    reals, rest = nums[:n_real], nums[n_real:]
    per = ndv * (2 if dtype == 5 else 1)
    if len(rest) % (per + 1):
        raise FormatError(f"{where}: node data hold {len(rest)} numbers, not a whole number of nodes "
                          f"({per} values and a node number each)")
    block = np.array(rest).reshape(-1, per + 1)
    vals = block[:, 1:]
    if dtype == 5:
        vals = vals[:, 0::2] + 1j * vals[:, 1::2]
    _io.check_values(vals, where)
    return dict(where=where, analysis=analysis, ndv=ndv, nodes=block[:, 0].astype(int), values=vals,
                number=int_vals[1] if len(int_vals) > 1 else 0, **_mode_scalars(analysis, reals, where))


def _mode_scalars(analysis: int, reals: list[float], where: str) -> dict:
    if analysis == 2:
        if len(reals) < 3:
            raise FormatError(f"{where}: a normal mode needs frequency, modal mass and damping, found {reals}")
        return dict(freq=reals[0], mass=reals[1], zeta=reals[2])
    if len(reals) < 2:
        raise FormatError(f"{where}: a complex mode needs its eigenvalue, found {reals}")
    lam = complex(reals[0], reals[1])
    wn = abs(lam)
    return dict(freq=wn / (2 * np.pi), mass=0.0, zeta=(-lam.real / wn) if wn > 0 else 0.0)


def _modal_model(modes: list[dict], source: str, group: str) -> ModalModel:
    first = modes[0]
    for m in modes[1:]:
        if not np.array_equal(m["nodes"], first["nodes"]) or m["ndv"] != first["ndv"]:
            raise DofMismatchError(f"{m['where']}: its nodes or values per node differ from those of the first "
                                   "mode; every mode must cover the same DOFs")
    dofs = DofTable([Dof(int(n), a, 1, group) for n in first["nodes"] for a in range(first["ndv"])])
    shapes = np.stack([m["values"].ravel() for m in modes], axis=1)
    masses = np.array([m["mass"] for m in modes])
    if np.any(masses > 0) and not np.all(masses > 0):
        raise FormatError(f"{source}: some modes give a modal mass and others 0 (not given); give all or none")
    return ModalModel(np.array([m["freq"] for m in modes]), np.array([m["zeta"] for m in modes]), shapes, dofs,
                      modal_mass=masses if np.all(masses > 0) else None, source=source)


def write_modal(model: ModalModel, path, *, numbers=None) -> None:
    """Write one dataset 55 per mode (normal modes, or complex modes for complex shapes).

    Parameters
    ----------
    model : ModalModel
    path : path-like
        Written atomically.
    numbers : sequence of int, optional
        Mode numbers (default 1..n).

    Notes
    -----
    Each node gets 3 values (translations) or 6 (when any DOF is a
    rotation); directions the model lacks are written as 0. Values are
    E13.5 (6 significant digits), the format other tools read.
    """
    numbers = list(range(1, model.n_modes + 1)) if numbers is None else list(numbers)
    nodes, table = _node_table(model)
    ndv = 6 if any(d.is_rotation for d in model.dofs) else 3
    with _io.atomic_write(path, "w", newline="\n") as fh:
        fh.write(_header_151(Path(path).stem, model.source or "mode shapes"))
        fh.write(_nodes_2411(list(model.dofs)))
        for k in range(model.n_modes):
            fh.write(_record_55(model, k, numbers[k], nodes, table, ndv))


def _node_table(model: ModalModel) -> tuple[list[int], dict]:
    nodes = list(dict.fromkeys(d.node for d in model.dofs))
    table = {(d.node, d.axis): (i, d.sign) for i, d in enumerate(model.dofs)}
    return nodes, table


def _record_55(model: ModalModel, k: int, number: int, nodes, table, ndv) -> str:
    cplx = np.iscomplexobj(model.shapes)
    f, z = model.freq_hz[k], model.damping[k]
    mass = 0.0 if model.modal_mass is None else model.modal_mass[k]
    ids = (f"mode {number}", model.source[-80:] or "NONE", "NONE", "NONE", "NONE")
    out = ["    -1\n", f"{55:6d}{'':74}\n"] + [_fmt_line(s) for s in ids]
    if cplx:
        wn = 2 * np.pi * f
        lam = complex(-z * wn, wn * np.sqrt(max(0.0, 1 - z * z)))
        out += [f"{1:10d}{3:10d}{3 if ndv == 6 else 2:10d}{8:10d}{5:10d}{ndv:10d}\n",
                f"{2:10d}{6:10d}{1:10d}{number:10d}\n",
                "%13.5e%13.5e%13.5e%13.5e%13.5e%13.5e\n" % (lam.real, lam.imag, 0, 0, 0, 0)]
    else:
        out += [f"{1:10d}{2:10d}{3 if ndv == 6 else 2:10d}{8:10d}{2:10d}{ndv:10d}\n",
                f"{2:10d}{4:10d}{1:10d}{number:10d}\n", "%13.5e%13.5e%13.5e%13.5e\n" % (f, mass, z, 0.0)]
    for n in nodes:
        vals = [model.shapes[table[(n, a)][0], k] * table[(n, a)][1] if (n, a) in table else 0.0 for a in range(ndv)]
        flat = [p for v in vals for p in ((v.real, v.imag) if cplx else (v,))]
        out.append(f"{n:10d}\n")
        out.append("".join("".join("%13.5e" % v for v in flat[i:i + 6]) + "\n" for i in range(0, len(flat), 6)))
    out.append("    -1\n")
    return "".join(out)
