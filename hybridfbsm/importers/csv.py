"""CSV reader and writer: a long and a wide layout, real/imaginary or magnitude/phase.

Optional ``# key: value`` lines at the top declare the layout, kind and
units; a ``units=``/``kind=`` argument does the same and must agree.

Long layout, one row per frequency line and output/input pair::

    # hybridfbsm-csv: 1
    # kind: accelerance
    # units: g/N
    freq_hz,output,input,real,imag[,coherence]
    0.0,101:+X,201:+Y,1.25e-3,-4.0e-4

(``magnitude,phase_deg`` or ``magnitude,phase_rad`` instead of
``real,imag``). Wide layout, one row per frequency line and a column pair
per output/input pair::

    freq_hz,re(101:+X;201:+Y),im(101:+X;201:+Y),coh(101:+X;201:+Y)

(``mag(..)`` with ``phase_deg(..)``/``phase_rad(..)`` instead of
``re``/``im``). See ``docs/formats.md``.
"""
from __future__ import annotations

import csv as _csv
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hybridfbsm.dofs import Dof, DofTable
from hybridfbsm.errors import DofMismatchError, DroppedDataNote, FormatError, GridError, KindError
from hybridfbsm.frf import FRF, SI_UNITS, check_grid, check_kind, uneven_spacing, unit_factor

from . import _io

VERSION = 1
_FREQ = ("freq_hz", "frequency_hz", "frequency", "freq", "f_hz", "f")
_OUT = ("output", "out", "response", "rsp")
_IN = ("input", "in", "reference", "ref")
_LONG_VALUES = {"real": "re", "re": "re", "imag": "im", "im": "im", "imaginary": "im", "magnitude": "mag",
                "mag": "mag", "abs": "mag", "phase_deg": "phase_deg", "phase_rad": "phase_rad", "phase": "phase",
                "coherence": "coh", "coh": "coh"}
_WIDE = re.compile(r"^\s*(re|im|real|imag|mag|magnitude|phase_deg|phase_rad|phase|coh|coherence)\s*[(\[]\s*"
                   r"(.+?)\s*[;,]\s*(.+?)\s*[)\]]\s*$", re.IGNORECASE)


@dataclass
class _Table:
    """A CSV file parsed into a matrix, before kind and units are applied."""

    path: Path
    meta: dict
    layout: str
    freq: np.ndarray
    outputs: DofTable
    inputs: DofTable
    data: np.ndarray
    have: np.ndarray
    coherence: np.ndarray | None = None
    notes: list = field(default_factory=list)


#: header keys of ``# key: value`` lines; any other key (a typo such as ``unit``) is refused
HEADER_KEYS = ("hybridfbsm-csv", "layout", "kind", "units", "values", "phase", "source", "comment")
#: keys that may appear on several lines (free text)
_REPEATABLE = ("comment",)
_KEY = re.compile(r"^[A-Za-z0-9_.-]+$")


# =================================================================== header
def _header_line(path: Path, n: int, line: str, meta: dict, seen: dict) -> None:
    """Record one ``# key: value`` line; a comment without a one-word key before a colon is free text."""
    key, sep, value = line[1:].partition(":")
    key = key.strip().lower()
    if not sep or not _KEY.match(key):
        return
    if key not in HEADER_KEYS:
        raise FormatError(f"{path}: line {n}: unknown header key {key!r}; known keys: {', '.join(HEADER_KEYS)} "
                          "(write free text as '# comment: ...')")
    if key in seen and key not in _REPEATABLE:
        raise FormatError(f"{path}: line {n}: header key {key!r} is given twice (first on line {seen[key]}); "
                          "each key may appear once")
    seen.setdefault(key, n)
    meta[key] = value.strip() if key not in _REPEATABLE else (meta.get(key, "") + " " + value.strip()).strip()


def _preamble(path: Path) -> tuple[dict, list[str], int]:
    """``# key: value`` lines, column names and the number of lines before the data."""
    meta, seen, n = {}, {}, 0
    with open(path, newline="", encoding="utf-8-sig", errors="replace") as fh:
        for raw in fh:
            n += 1
            line = raw.strip()
            if not line:
                continue
            if line.startswith("#"):
                _header_line(path, n, line, meta, seen)
                continue
            names = next(_csv.reader([line]))
            return meta, [c.strip() for c in names], n
    raise FormatError(f"{path}: has no column header line (expected e.g. 'freq_hz,output,input,real,imag')")


def _col(names: list[str], aliases) -> int | None:
    low = [c.lower() for c in names]
    for a in aliases:
        if a in low:
            return low.index(a)
    return None


def _layout(path, names, meta, layout) -> str:
    declared = layout or meta.get("layout")
    if declared and declared not in ("long", "wide"):
        raise FormatError(f"{path}: layout {declared!r} is not 'long' or 'wide'")
    if _col(names, _FREQ) is None:
        raise FormatError(f"{path}: missing the frequency column (one of {', '.join(_FREQ)}); columns are {names}")
    if declared:
        return declared
    if _col(names, _OUT) is not None or _col(names, _IN) is not None:
        return "long"
    if any(_WIDE.match(c) for c in names):
        return "wide"
    raise FormatError(f"{path}: missing columns: neither the long layout (freq_hz, output, input, real, imag) nor "
                      f"the wide one (freq_hz, re(OUT;IN), im(OUT;IN)); columns are {names}")


# ===================================================================== cells
def _read_frame(path: Path, names: list[str], skip: int, label_cols: list[int]):
    import pandas as pd

    dtypes = {names[i]: str for i in label_cols}
    try:
        frame = pd.read_csv(path, skiprows=skip, header=None, names=names, dtype=dtypes, comment=None,
                            skipinitialspace=True, skip_blank_lines=True, encoding="utf-8-sig",
                            keep_default_na=False, na_values=["", "nan", "NaN", "NAN"])
    except (ValueError, pd.errors.ParserError) as exc:
        raise FormatError(f"{path}: cannot be read as CSV: {' '.join(str(exc).split())}") from None
    _check_row_lengths(path, frame, names, skip)
    return frame


def _check_row_lengths(path: Path, frame, names: list[str], skip: int) -> None:
    """Refuse a row with fewer fields than columns (pandas fills them with NaN: a cut line, a lost value).

    Only rows whose last cell is NaN can be short, so a complete file is not read a second time.
    """
    suspect = set(np.flatnonzero(frame[names[-1]].isna().to_numpy()).tolist())
    if not suspect:
        return
    k = -1
    with open(path, newline="", encoding="utf-8-sig", errors="replace") as fh:
        for n, raw in enumerate(fh, 1):
            if n <= skip or not raw.strip():
                continue
            k += 1
            if k not in suspect:
                continue
            got = len(next(_csv.reader([raw.rstrip("\r\n")])))
            if got < len(names):
                more = f" and {len(names) - got - 1} after it" if len(names) - got > 1 else ""
                raise FormatError(f"{path}: line {n}: {got} of {len(names)} fields: column {names[got]!r}{more} "
                                  "missing (a cut line?); every row needs a cell for each column, empty if none")


def _numbers(frame, name: str, path: Path, skip: int, allow_missing: bool) -> np.ndarray:
    """A numeric column; non-numeric cells and (unless allowed) empty cells are errors naming the line."""
    import pandas as pd

    col = frame[name]
    if col.dtype.kind in "fiu":
        v = col.to_numpy(float)
    else:
        v = pd.to_numeric(col, errors="coerce").to_numpy(float)
        bad = np.flatnonzero(np.isnan(v) & col.notna().to_numpy())
        if len(bad):
            k = int(bad[0])
            raise FormatError(f"{path}: line {skip + k + 1}, column {name!r}: {col.iloc[k]!r} is not a number")
    miss = np.flatnonzero(np.isnan(v))
    if len(miss) and not allow_missing:
        k = int(miss[0])
        raise FormatError(f"{path}: line {skip + k + 1}, column {name!r}: the cell is empty or NaN; give it "
                          "a number (every value cell must be filled)")
    inf = np.flatnonzero(np.isinf(v))
    if len(inf):
        k = int(inf[0])
        raise FormatError(f"{path}: line {skip + k + 1}, column {name!r}: {v[k]} is not finite")
    return v


def _complex(parts: dict, path, what: str, meta: dict) -> np.ndarray:
    """Complex values from re/im or mag/phase arrays."""
    if "re" in parts or "im" in parts:
        if not ("re" in parts and "im" in parts):
            raise FormatError(f"{path}: {what} has {'real' if 're' in parts else 'imaginary'} parts only; "
                              "real and imaginary columns go together")
        return parts["re"] + 1j * parts["im"]
    if "mag" not in parts:
        raise FormatError(f"{path}: {what} has no values: give real+imag or magnitude+phase_deg columns")
    phase = _phase(parts, path, what, meta)
    return parts["mag"] * np.exp(1j * phase)


def _phase(parts: dict, path, what: str, meta: dict) -> np.ndarray:
    if "phase_deg" in parts:
        return np.radians(parts["phase_deg"])
    if "phase_rad" in parts:
        return parts["phase_rad"]
    if "phase" in parts:
        unit = meta.get("phase", "").lower()
        if unit in ("deg", "degree", "degrees"):
            return np.radians(parts["phase"])
        if unit in ("rad", "radian", "radians"):
            return parts["phase"]
        raise FormatError(f"{path}: {what}: a 'phase' column needs '# phase: deg' or '# phase: rad' (or name it "
                          "phase_deg / phase_rad)")
    raise FormatError(f"{path}: {what} has a magnitude but no phase column (phase_deg or phase_rad)")


# ====================================================================== long
def _parse_dofs(labels, path, what) -> list[Dof]:
    out = []
    for lab in labels:
        try:
            out.append(Dof.parse(lab))
        except DofMismatchError as exc:
            raise FormatError(f"{path}: {what} {lab!r}: {exc}") from None
    return out


def _long(path, names, meta, skip, allow_missing) -> _Table:
    import pandas as pd

    io_, ii_ = _col(names, _OUT), _col(names, _IN)
    if io_ is None or ii_ is None:
        raise FormatError(f"{path}: missing columns: the long layout needs 'output' and 'input'; columns are {names}")
    comps = {_LONG_VALUES[c.lower()]: c for c in names if c.lower() in _LONG_VALUES}
    used = {names[_col(names, _FREQ)], names[io_], names[ii_], *comps.values()}
    extra = [c for c in names if c not in used]
    if extra:
        warnings.warn(f"{path}: column(s) {extra} are not FRF columns of the long layout (freq_hz, output, input, "
                      "real, imag / magnitude, phase, coherence): not read", DroppedDataNote, stacklevel=4)
    frame = _read_frame(path, names, skip, [io_, ii_])
    if frame.empty:
        raise FormatError(f"{path}: has a header but no data rows")
    freq = _numbers(frame, names[_col(names, _FREQ)], path, skip, False)
    parts = {k: _numbers(frame, c, path, skip, allow_missing) for k, c in comps.items() if k != "coh"}
    values = _complex(parts, path, "the long layout", meta)
    coh = _numbers(frame, comps["coh"], path, skip, True) if "coh" in comps else None
    for c in (io_, ii_):
        if frame[names[c]].isna().any():
            k = int(np.flatnonzero(frame[names[c]].isna().to_numpy())[0])
            raise FormatError(f"{path}: line {skip + k + 1}, column {names[c]!r}: the DOF label is empty")
    oc, ou = pd.factorize(frame[names[io_]].str.strip())
    ic, iu = pd.factorize(frame[names[ii_]].str.strip())
    return _long_matrix(path, meta, skip, freq, values, coh, oc, _parse_dofs(ou, path, "output"), ic,
                        _parse_dofs(iu, path, "input"), allow_missing)


def _long_matrix(path, meta, skip, freq, values, coh, oc, odofs, ic, idofs, allow_missing) -> _Table:
    outs, ins = _io.DofCollector(), _io.DofCollector()
    omap = np.array([outs.add(d) for d in odofs]).reshape(-1, 2)
    imap = np.array([ins.add(d) for d in idofs]).reshape(-1, 2)
    oi, os_ = omap[oc, 0], omap[oc, 1]
    ii, is_ = imap[ic, 0], imap[ic, 1]
    n_o, n_i = len(outs), len(ins)
    pair = oi * n_i + ii
    order = np.argsort(pair, kind="stable")
    counts = np.bincount(pair, minlength=n_o * n_i)
    present = np.flatnonzero(counts)
    n_f = counts[present[0]]
    otab, itab = outs.table(), ins.table()
    _check_long_grid(path, skip, freq, pair, order, counts, present, otab, itab, n_i)
    rows = order.reshape(len(present), n_f)  # rows of each present pair, file order
    grid = check_grid(freq[rows[0]], where=str(path))
    data = np.full((n_f, n_o, n_i), np.nan, np.complex128)
    cdata = None if coh is None else np.full((n_f, n_o, n_i), np.nan)
    for p, r in zip(present, rows, strict=True):
        i, j = divmod(int(p), n_i)
        data[:, i, j] = values[r] * (os_[r] * is_[r])
        if cdata is not None:
            cdata[:, i, j] = coh[r]
    have = (counts > 0).reshape(n_o, n_i)
    return _Table(path, meta, "long", grid, otab, itab, data, have, cdata)


def _check_long_grid(path, skip, freq, pair, order, counts, present, otab, itab, n_i) -> None:
    def name(p):
        return _io.pair_label(otab[int(p) // n_i], itab[int(p) % n_i])

    first = present[0]
    by = np.lexsort((np.arange(len(freq)), freq, pair))  # pair, then frequency, then file order
    same = np.flatnonzero((np.diff(pair[by]) == 0) & (np.diff(freq[by]) == 0))
    if len(same):  # before the line counts: a repeated row would read as a count mismatch
        a, b = sorted((int(by[same[0]]), int(by[same[0] + 1])))
        raise DofMismatchError(f"{path}: pair {name(pair[a])} appears twice at {freq[a]:g} Hz (lines "
                               f"{skip + a + 1} and {skip + b + 1}): a duplicated row, or a duplicate output/input "
                               "pair")
    for p in present:
        if counts[p] != counts[first]:
            raise GridError(f"{path}: pair {name(p)} has {counts[p]} lines but {name(first)} has {counts[first]}: "
                            "every pair needs the same frequency axis")
    rows = order.reshape(len(present), counts[first])
    f = freq[rows]
    step = np.diff(f, axis=1)
    if (step == 0).any():
        p, k = np.argwhere(step == 0)[0]
        raise DofMismatchError(f"{path}: pair {name(present[p])} appears twice at {f[p, k]:g} Hz (lines "
                               f"{skip + rows[p, k] + 1} and {skip + rows[p, k + 1] + 1}): duplicate output/input "
                               "pair")
    if (step < 0).any():
        p, k = np.argwhere(step < 0)[0]
        raise GridError(f"{path}: the frequencies of pair {name(present[p])} are not increasing at line "
                        f"{skip + rows[p, k + 1] + 1} ({f[p, k]:g} Hz then {f[p, k + 1]:g} Hz)")
    diff = np.abs(f - f[0]).max(axis=1) > 1e-12 * max(1.0, np.abs(f[0]).max())
    if diff.any():
        p = int(np.flatnonzero(diff)[0])
        raise GridError(f"{path}: pair {name(present[p])} has another frequency axis than {name(first)}")


# ====================================================================== wide
def _wide_columns(path, names) -> dict:
    """Pair (output label, input label) -> {component: column name}."""
    fcol = names[_col(names, _FREQ)]
    pairs: dict[tuple, dict] = {}
    for c in names:
        if c == fcol:
            continue
        m = _WIDE.match(c)
        if not m:
            raise FormatError(f"{path}: column {c!r} is not a wide-layout column such as 're(101:+X;201:+Y)'")
        comp = _LONG_VALUES[m[1].lower()]
        key = (m[2], m[3])
        slot = pairs.setdefault(key, {})
        if comp in slot:
            raise DofMismatchError(f"{path}: columns {slot[comp]!r} and {c!r} both give {m[1]} of {key[0]} / "
                                   f"{key[1]}: duplicate output/input pair")
        slot[comp] = c
    if not pairs:
        raise FormatError(f"{path}: missing columns: no value columns after {fcol!r}")
    return pairs


def _wide(path, names, meta, skip, allow_missing) -> _Table:
    if len(set(names)) != len(names):
        dup = next(c for c in names if names.count(c) > 1)
        raise DofMismatchError(f"{path}: column {dup!r} appears twice: duplicate output/input pair")
    pairs = _wide_columns(path, names)
    frame = _read_frame(path, names, skip, [])
    if frame.empty:
        raise FormatError(f"{path}: has a header but no data rows")
    freq = _numbers(frame, names[_col(names, _FREQ)], path, skip, False)
    twice = np.flatnonzero(np.diff(freq) == 0)
    if len(twice):
        k = int(twice[0])
        raise GridError(f"{path}: lines {skip + k + 1} and {skip + k + 2} both give {freq[k]:g} Hz: a duplicated "
                        "row (each frequency once)")
    freq = check_grid(freq, where=str(path))
    outs, ins = _io.DofCollector(), _io.DofCollector()
    placed = []
    for (lo, li), cols in pairs.items():
        (i, si), (j, sj) = outs.add(_parse_dofs([lo], path, "output")[0]), ins.add(_parse_dofs([li], path, "input")[0])
        parts = {k: _numbers(frame, c, path, skip, allow_missing) for k, c in cols.items() if k != "coh"}
        vals = _complex(parts, path, f"pair {lo} / {li}", meta) * (si * sj)
        coh = _numbers(frame, cols["coh"], path, skip, True) if "coh" in cols else None
        placed.append((i, j, vals, coh, (lo, li)))
    return _wide_matrix(path, meta, freq, outs, ins, placed)


def _wide_matrix(path, meta, freq, outs, ins, placed) -> _Table:
    n_o, n_i = len(outs), len(ins)
    data = np.full((len(freq), n_o, n_i), np.nan, np.complex128)
    have = np.zeros((n_o, n_i), bool)
    any_coh = any(p[3] is not None for p in placed)
    coh = np.full(data.shape, np.nan) if any_coh else None
    for i, j, vals, c, (lo, li) in placed:
        if have[i, j]:
            raise DofMismatchError(f"{path}: the pair {lo} / {li} is given twice (as the same DOFs with other "
                                   "spellings or signs): duplicate output/input pair")
        data[:, i, j], have[i, j] = vals, True
        if c is not None:
            coh[:, i, j] = c
    return _Table(path, meta, "wide", freq, outs.table(), ins.table(), data, have, coh)


# ================================================================== read API
def _load_table(path, layout=None, allow_missing=False) -> _Table:
    path = _io.check_file(path)
    meta, names, skip = _preamble(path)
    version = meta.get("hybridfbsm-csv")
    if version is not None and version.strip() != str(VERSION):
        raise FormatError(f"{path}: hybridfbsm-csv version {version}; this reader knows version {VERSION}")
    lay = _layout(path, names, meta, layout)
    reader = _long if lay == "long" else _wide
    return reader(path, names, meta, skip, allow_missing)


def _kind_units(t: _Table, kind, units) -> tuple[str, float, str]:
    hk = t.meta.get("kind") or None
    if hk is not None:
        try:
            check_kind(hk)
        except KindError as exc:
            raise KindError(f"{t.path}: the header: '# kind: {hk}': {exc}") from None
    if kind is not None:
        check_kind(kind)
        if hk and hk != kind:
            raise KindError(f"{t.path}: the header says kind {hk!r} but kind={kind!r} was given")
    kind = kind or hk
    if kind is None:
        raise KindError(f"{t.path}: the FRF kind is not declared: add '# kind: accelerance' (or receptance, "
                        "mobility) to the file or pass kind=")
    hu = t.meta.get("units") or None
    f_h, f_a = _factor(hu, kind, t.path, "the header"), _factor(units, kind, t.path, "units=")
    if f_h is not None and f_a is not None and abs(f_h - f_a) > 1e-12 * max(abs(f_h), abs(f_a)):
        raise KindError(f"{t.path}: inconsistent units: the header says {hu!r} but units={units!r} was given")
    factor = f_a if f_a is not None else f_h
    return kind, (1.0 if factor is None else factor), ("unknown" if factor is None else "SI")


def _factor(unit, kind, path, what) -> float | None:
    if unit is None or str(unit).strip().lower() in ("unknown", "none", ""):
        return None
    if str(unit).strip().upper() == "SI":
        return 1.0
    try:
        return unit_factor(str(unit), kind)
    except KindError as exc:
        raise KindError(f"{path}: {what}: {exc}") from None


def read(path, *, kind=None, units=None, band=None, outputs=None, inputs=None, allow_missing=False,
         layout=None) -> FRF:
    """Read an FRF matrix from CSV (long or wide layout).

    Parameters
    ----------
    path : path-like
    kind : str, optional
        FRF kind when the file's header does not declare it (must agree).
    units : str, optional
        Unit of the values (e.g. ``"g/N"``, ``"SI"``) when the header does not
        declare it (must agree); without any, ``units="unknown"``.
    band : (f_min_hz, f_max_hz), optional
    outputs, inputs : DOF labels, optional
    allow_missing : bool
        Fill absent pairs and empty cells with NaN instead of refusing them.
    layout : {"long", "wide"}, optional
        Override the detected layout.
    """
    t = _load_table(path, layout, allow_missing)
    if not t.have.all() and not allow_missing:
        raise _io.missing_pairs_error(str(t.path), t.outputs, t.inputs, t.have, "add their columns (wide "
                                      "layout) or rows (long layout) to the file")
    kind, factor, units_ = _kind_units(t, kind, units)
    _io.check_scaled(t.data, factor, str(t.path), t.freq)
    _io.check_plausible(t.data, t.freq, t.outputs, t.inputs, str(t.path))
    coh = _io.check_coherence(t.coherence, t.freq, t.outputs, t.inputs, f"{t.path}: column 'coherence'")
    frf = FRF(t.freq, t.data * factor if factor != 1.0 else t.data, t.outputs, t.inputs, kind, units_,
              coh, str(t.path))
    if band is not None:
        lines = _io.band_slice(frf.freq, band, str(t.path))
        coh = None if frf.coherence is None else frf.coherence[lines]
        frf = frf.replace(freq=frf.freq[lines], data=frf.data[lines], coherence=coh)
    if outputs is not None or inputs is not None:
        frf = frf.sel(outputs=outputs, inputs=inputs)
    return frf


def summary(path) -> dict:
    """Summary of a CSV FRF file (CSV has no header counts: the file is parsed)."""
    t = _load_table(path, allow_missing=True)
    hk = t.meta.get("kind") or None
    units = t.meta.get("units")
    problem = _header_problem(t)
    return {"format": "csv", "layout": t.layout, "n_freq": len(t.freq), "f_min_hz": float(t.freq[0]),
            "f_max_hz": float(t.freq[-1]), "kind": hk,
            "units": None if units is None or problem else ("unknown" if units.lower() == "unknown" else "SI"),
            "unit_label": units, "outputs": t.outputs.labels, "inputs": t.inputs.labels,
            "n_functions": int(t.have.sum()), "missing_pairs": int((~t.have).sum()),
            "coherence": t.coherence is not None, "uneven_lines": uneven_spacing(t.freq), "problem": problem}


def _header_problem(t: _Table) -> str | None:
    """Why :func:`read` would refuse the declared kind or units, or None (no kind declared is no problem)."""
    if not t.meta.get("kind"):
        return None
    try:
        _kind_units(t, None, None)
    except KindError as exc:
        return str(exc)
    return None


# ==================================================================== writer
def _num(values: np.ndarray, digits: int | None) -> list[str]:
    """Text of each value; NaN (missing) becomes an empty cell."""
    if digits is None:
        return [repr(v) if v == v else "" for v in values.tolist()]
    return [f"{v:.{digits}g}" if v == v else "" for v in values.tolist()]


def _parts(y: np.ndarray, values: str, phase_unit: str) -> list[np.ndarray]:
    if values == "real_imag":
        return [y.real, y.imag]
    ph = np.angle(y)
    return [np.abs(y), np.degrees(ph) if phase_unit == "deg" else ph]


def _header_lines(frf: FRF, layout: str, values: str, phase_unit: str) -> str:
    unit = SI_UNITS[frf.kind] if frf.units == "SI" else "unknown"
    lines = [f"hybridfbsm-csv: {VERSION}", f"layout: {layout}", f"kind: {frf.kind}", f"units: {unit}",
             f"values: {values}"]
    if values == "mag_phase":
        lines.append(f"phase: {phase_unit}")
    if frf.source:
        lines.append(f"source: {frf.source}")
    return "".join(f"# {s}\n" for s in lines)


def write(frf: FRF, path, *, layout: str = "long", values: str = "real_imag", phase_unit: str = "deg",
          digits: int | None = None) -> None:
    """Write an FRF matrix as CSV (atomically).

    Parameters
    ----------
    frf : FRF
    path : path-like
    layout : {"long", "wide"}
    values : {"real_imag", "mag_phase"}
    phase_unit : {"deg", "rad"}
        Phase unit of the ``mag_phase`` variant.
    digits : int, optional
        Significant digits; default: the shortest text that reads back to
        the same double (exact round trip).

    Notes
    -----
    Pairs that are NaN on every line (missing) are left out of the long
    layout; the wide layout writes them as empty cells.
    """
    if layout not in ("long", "wide"):
        raise ValueError(f"layout must be 'long' or 'wide', got {layout!r}")
    if values not in ("real_imag", "mag_phase"):
        raise ValueError(f"values must be 'real_imag' or 'mag_phase', got {values!r}")
    if phase_unit not in ("deg", "rad"):
        raise ValueError(f"phase_unit must be 'deg' or 'rad', got {phase_unit!r}")
    if np.isinf(frf.data).any():
        raise FormatError(f"cannot write {frf!r} to CSV: it holds infinite values")
    body = _long_text if layout == "long" else _wide_text
    with _io.atomic_write(path, "w", newline="\n") as fh:
        fh.write(_header_lines(frf, layout, values, phase_unit))
        for chunk in body(frf, values, phase_unit, digits):
            fh.write(chunk)


def _value_names(values: str, phase_unit: str) -> list[str]:
    return ["real", "imag"] if values == "real_imag" else ["magnitude", f"phase_{phase_unit}"]


def _long_text(frf: FRF, values, phase_unit, digits):
    coh = frf.coherence is not None
    names = ["freq_hz", "output", "input"] + _value_names(values, phase_unit) + (["coherence"] if coh else [])
    yield ",".join(names) + "\n"
    fs = _num(frf.freq, digits)
    for i, o in enumerate(frf.outputs):
        for j, r in enumerate(frf.inputs):
            y = frf.data[:, i, j]
            if np.isnan(y).all():
                continue
            cols = [fs] + [_num(p, digits) for p in _parts(y, values, phase_unit)]
            if coh:
                cols.append(_num(frf.coherence[:, i, j], digits))
            pre = f",{o.full_label},{r.full_label},"
            yield "".join(c[0] + pre + ",".join(c[1:]) + "\n" for c in zip(*cols, strict=True))


def _wide_text(frf: FRF, values, phase_unit, digits):
    a, b = ("re", "im") if values == "real_imag" else ("mag", f"phase_{phase_unit}")
    names, cols = ["freq_hz"], [_num(frf.freq, digits)]
    for i, o in enumerate(frf.outputs):
        for j, r in enumerate(frf.inputs):
            key = f"({o.full_label};{r.full_label})"
            names += [a + key, b + key]
            cols += [_num(p, digits) for p in _parts(frf.data[:, i, j], values, phase_unit)]
            if frf.coherence is not None:
                names.append("coh" + key)
                cols.append(_num(frf.coherence[:, i, j], digits))
    yield ",".join(names) + "\n"
    for k in range(0, len(frf.freq), 2048):
        yield "".join(",".join(c[n] for c in cols) + "\n" for n in range(k, min(k + 2048, len(frf.freq))))
