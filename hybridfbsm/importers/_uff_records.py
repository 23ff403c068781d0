"""UFF records: the memory-mapped file, dataset 58/58b headers and data blocks.

Records are found by their ``    -1`` delimiters; each 58 record's 11 header
lines are parsed and its data block located by computing its length (58b:
the byte count, ASCII: the line count from the point count and format).
Part of :mod:`hybridfbsm.importers.uff`; see its docstring for the conventions.
"""
from __future__ import annotations

import mmap
import re
import warnings
from dataclasses import dataclass, replace

import numpy as np

from hybridfbsm.errors import FormatError, GridError, HybridFBSMWarning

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

        Lines with another indentation (``-1``, ``  -1``) are found too: the
        span before the first ``    -1`` line is searched for them by a
        slower regular expression, since files joined from several tools mix
        indentations.
        """
        start = pos
        while True:
            k = self.buf.find(_DELIM, pos)
            if k < 0:
                k = self.size
            elif not ((k == 0 or self.buf[k - 1] in b"\r\n") and self.line(k)[0].strip() == b"-1"):
                pos = k + 1
                continue
            m = _DELIM_LINE.search(self.buf, start, k)
            if m is not None:
                return m.start()
            return None if k == self.size else k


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

    def where(self, path) -> str:
        """Text naming this record for messages: file, record number and dataset."""
        return f"{path}: record {self.number} (dataset {self.dataset}{'b' if self.binary else ''})"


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
    for _ in range(11):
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
        _warn_byte_counts(f)
    return recs


def _warn_byte_counts(f: _File) -> None:
    r = [n[0] for n in f.notes]
    warnings.warn(f"{f.path}: {len(r)} 58b record(s) ({_record_list(r)}) give a byte count ({f.notes[0][1]}) that "
                  f"is not their data size ({f.notes[0][2]}); the closing '-1' follows after the data size, so it "
                  "is used (pyuff writes such counts for complex data)", HybridFBSMWarning, stacklevel=4)


def _record_list(numbers: list[int]) -> str:
    """``"3, 5, 8, 9, 12, ..."``: the first five of a list of record numbers."""
    return ", ".join(str(n) for n in numbers[:5]) + (", ..." if len(numbers) > 5 else "")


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


