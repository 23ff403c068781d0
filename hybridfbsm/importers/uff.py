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

This module reads FRFs and summaries; the record scanner (``_uff_records``),
units and geometry (``_uff_geometry``), the writer (``_uff_write``) and
dataset 55 (``_uff_modes``) live beside it, and every public name is
importable from here.

Conventions (see ``docs/formats.md``):

- function type 4 = FRF, 6 = coherence; ordinate spec type 8/11/12
  (displacement/velocity/acceleration) over 13 (force) gives
  receptance/mobility/accelerance.
- direction codes +-1..6 = X, Y, Z, RX, RY, RZ; a negative code is the
  negative axis (its data are negated into the positive one's row).
- dataset 164 gives factors with ``SI = file value / factor``.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace

import numpy as np

from hybridfbsm.dofs import AXES, Dof, DofTable
from hybridfbsm.errors import DofMismatchError, FormatError, GridError, HybridFBSMWarning, KindError
from hybridfbsm.frf import FRF, KINDS, check_grid, check_kind, uneven_spacing, unit_factor

from . import _io
from ._uff_geometry import CoordSystem, Geometry, Units, _geometry, _parse_164, read_geometry, read_units
from ._uff_modes import mode_numbers, read_modal, write_modal
from ._uff_records import (
    _FORCE_OR_GENERAL,
    _MOTION_OR_GENERAL,
    _NONE,
    COHERENCE_TYPE,
    FORCE_SPEC,
    FREQUENCY_SPEC,
    FRF_TYPE,
    FUNCTION_TYPES,
    KIND_SPEC,
    ORD_TYPES,
    SPEC_KIND,
    SPEC_NAMES,
    TIME_SPEC,
    Axis,
    FunctionHeader,
    Record,
    _File,
    _load,
    _record_list,
    _scan,
)
from ._uff_write import write

__all__ = ["read", "write", "summary", "read_functions", "read_headers", "read_geometry", "read_units",
           "read_modal", "write_modal", "mode_numbers", "Function", "FunctionHeader", "Axis", "Record", "Geometry",
           "CoordSystem", "Units", "FUNCTION_TYPES", "FRF_TYPE", "COHERENCE_TYPE", "SPEC_KIND", "KIND_SPEC",
           "SPEC_NAMES", "ORD_TYPES", "FORCE_SPEC", "FREQUENCY_SPEC", "TIME_SPEC"]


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
    a = next(h.record for (h, _), k in zip(meanings, known, strict=True) if k)
    b = next(h.record for (h, _), k in zip(meanings, known, strict=True) if not k)
    raise KindError(f"{source}: inconsistent units: record {a} has units but record {b} has none; pass units= "
                    "to declare them for all")


# ================================================================== assembly
def _dof(node: int, code: int, what: str, where: str, zero_direction, group: str) -> Dof:
    if code == 0:
        if zero_direction is None:
            raise FormatError(f"{where}: {what} direction code 0 (a scalar, no direction) at node {node}; an FRF "
                              "needs directions +-1..6: read it with importers.read(..., zero_direction='+Z') "
                              "(for example)")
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
    for k, (p, ((i, si), (j, sj))) in enumerate(zip(plans, pos, strict=True)):
        where = p.head.where(f.path)
        x, y = _load(f, p.head, where, lines)
        _io.check_values(y, where, allow_nan=allow_missing, freq=x)
        _io.check_scaled(y, factors[k], where, x)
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
                      f"({_io.pair_label(again.out, again.inp)}) with the same data; it is skipped", HybridFBSMWarning,
                      stacklevel=4)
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
    text = "; ".join(f"{len(r)} {name} (record{'s' if len(r) > 1 else ''} {_record_list(r)})"
                     for name, r in counts.items())
    warnings.warn(f"{path}: skipped functions that are not FRFs: {text}", HybridFBSMWarning, stacklevel=3)


def _no_frf_message(path, recs: list[Record]) -> str:
    funcs = [r.function for r in recs if r.function is not None]
    if funcs:
        counts: dict[str, int] = {}
        for h in funcs:
            counts[h.type_name] = counts.get(h.type_name, 0) + 1
        kinds = ", ".join(f"{n} {name}" for name, n in counts.items())
        return (f"{path}: holds no FRF (no dataset 58 record of function type 4); its {len(funcs)} "
                f"function(s): {kinds}; read them with hybridfbsm.importers.uff.read_functions")
    sets = ", ".join(dict.fromkeys(str(r.dataset) for r in recs))
    geometry = {15, 2411} & {r.dataset for r in recs}
    hint = " (geometry: read it with hybridfbsm.importers.uff.read_geometry)" if geometry else ""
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
            last = max(plans, key=lambda p: p.head.record)
            raise _io.missing_pairs_error(
                str(f.path), outs, ins, owner >= 0, "the file has no FRF record (dataset 58) for them (its last FRF "
                f"record is number {last.head.record}, {_io.pair_label(last.out, last.inp)}: a file cut short or an "
                "incomplete export?); export the missing functions into the file")
        data[:, owner < 0] = np.nan
    _io.check_plausible(data, freq[lines], outs, ins, str(f.path))
    coh = _io.check_coherence(_coherence(f, cohs, outs, ins, freq, lines, o), freq[lines], outs, ins,
                              f"{f.path}: coherence records")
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
                          "directions are kept local (local_cs='keep')", HybridFBSMWarning, stacklevel=4)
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
            _rotate_side(data, outs, 1, n, base, rot, frf.source)
            _rotate_side(data, ins, 2, n, base, rot, frf.source)
    if frf.coherence is not None:
        warnings.warn(f"{frf.source}: coherence is dropped: it cannot be rotated to global directions",
                      HybridFBSMWarning, stacklevel=4)
    return frf.replace(data=data, outputs=DofTable(outs), inputs=DofTable(ins), coherence=None)


def _rotate_side(data: np.ndarray, dofs: list[Dof], side: int, node: int, base: int, rot: np.ndarray,
                 source) -> None:
    """Rotate, in place, the rows (side 1) or columns (side 2) of one node's triad; its DOFs become +X/+Y/+Z."""
    idx = _triad(dofs, node, base, source)
    if idx is None:
        return
    block = np.moveaxis(data.take(idx, axis=side), side, -1)  # (n_f, other side, 3), triad last
    block = block * np.array([dofs[i].sign for i in idx], float)
    rotated = block @ rot.T  # local -> global on the triad axis: R h for rows, h R^T for columns
    idx_slice = (slice(None),) * side + (idx,)
    data[idx_slice] = np.moveaxis(rotated, -1, side)
    for a, i in enumerate(idx):
        dofs[i] = replace(dofs[i], axis=base + a, sign=1)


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
            "coherence": any(h.func_type == COHERENCE_TYPE for h in heads), "n_nodes": 0, "uneven_lines": None,
            "problem": None}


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
        out.update(n_freq=len(x), f_min_hz=float(x[0]), f_max_hz=float(x[-1]), uneven_lines=uneven_spacing(x))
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


