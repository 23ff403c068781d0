"""UFF dataset 55 (mode shapes): reader and writer.

Part of :mod:`hybridfbsm.importers.uff`.
"""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from hybridfbsm.dofs import Dof, DofTable
from hybridfbsm.errors import DofMismatchError, FormatError, HybridFBSMWarning
from hybridfbsm.modal import ModalModel

from . import _io
from ._uff_geometry import _body_lines, _parse_164
from ._uff_records import Record, _File, _floats, _scan
from ._uff_write import _fmt_line, _header_151, _nodes_2411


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
                      HybridFBSMWarning, stacklevel=3)
    numbers = [m["number"] for m in modes]
    if 0 in numbers or len(set(numbers)) != len(numbers):
        for k, m in enumerate(modes, 1):
            m["number"] = k
    return modes


def _no_55_message(path, recs) -> str:
    sets = ", ".join(dict.fromkeys(str(r.dataset) for r in recs))
    return f"{path}: holds no mode shape (dataset 55); it has datasets {sets}"


def _parse_55(f: _File, rec: Record) -> dict:
    where = rec.where(f.path)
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
