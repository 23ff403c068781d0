"""Modal fits: a modal table (mode, frequency, damping, optional modal mass) plus shapes.

Table CSV::

    # hybridfbsm-modal: 1
    mode,freq_hz,damping,modal_mass_kg
    1,52.1,0.012,0.83

``damping`` is the viscous ratio (``damping_pct`` in percent is accepted);
``modal_mass_kg`` is optional (without it the shapes are mass-normalised).

Shapes come from a CSV (a ``dof`` column, then one column per mode named
by its number, and ``<n>_im`` for the imaginary part of complex shapes)::

    dof,1,2
    101:+X,0.12,-0.40
    101:+Z,0.98,0.05

or from a UFF file of dataset 55 records (matched by mode number, and
checked against the table's frequencies).
"""
from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hybridfbsm.dofs import Dof, DofTable
from hybridfbsm.errors import DofMismatchError, FormatError, HybridFBSMWarning
from hybridfbsm.modal import ModalModel

from . import _io

VERSION = 1
_MODE = ("mode", "mode_number", "mode_no", "n")
_FREQ = ("freq_hz", "frequency_hz", "frequency", "freq", "f_hz")
_ZETA = ("damping", "zeta", "damping_ratio")
_ZETA_PCT = ("damping_pct", "damping_percent", "zeta_pct")
_MASS = ("modal_mass_kg", "modal_mass", "mass")
_SHAPE_COL = re.compile(r"^\s*(?:mode\s*_?)?(\d+)(?:\s*_?(re|im))?\s*$", re.IGNORECASE)


@dataclass(frozen=True)
class ModalTable:
    """Modes of a fit: numbers, frequencies (Hz), damping ratios, modal masses (kg) or None."""

    modes: np.ndarray
    freq_hz: np.ndarray
    damping: np.ndarray
    modal_mass: np.ndarray | None
    source: str = ""


def _frame(path: Path):
    import pandas as pd

    try:
        return pd.read_csv(path, comment="#", skipinitialspace=True, dtype=str, keep_default_na=False)
    except (ValueError, pd.errors.ParserError) as exc:
        raise FormatError(f"{path}: cannot be read as CSV: {' '.join(str(exc).split())}") from None


def _pick(frame, aliases) -> str | None:
    low = {c.strip().lower(): c for c in frame.columns}
    return next((low[a] for a in aliases if a in low), None)


def _column(frame, name: str, path: Path) -> np.ndarray:
    out = np.empty(len(frame))
    for k, cell in enumerate(frame[name]):
        try:
            out[k] = float(cell)
        except ValueError:
            raise FormatError(f"{path}: row {k + 1}, column {name!r}: {cell!r} is not a number") from None
        if not np.isfinite(out[k]):
            raise FormatError(f"{path}: row {k + 1}, column {name!r}: {cell!r} is not finite")
    return out


def read_table(path) -> ModalTable:
    """Read a modal table CSV (mode, freq_hz, damping, optional modal_mass_kg)."""
    path = _io.check_file(path)
    frame = _frame(path)
    cols = {k: _pick(frame, a) for k, a in (("mode", _MODE), ("freq", _FREQ), ("zeta", _ZETA),
                                            ("pct", _ZETA_PCT), ("mass", _MASS))}
    missing = [n for n, k in (("mode", "mode"), ("freq_hz", "freq")) if cols[k] is None]
    if cols["zeta"] is None and cols["pct"] is None:
        missing.append("damping")
    if missing:
        raise FormatError(f"{path}: missing columns {missing}; a modal table needs mode, freq_hz, damping "
                          f"(and optionally modal_mass_kg); it has {list(frame.columns)}")
    if frame.empty:
        raise FormatError(f"{path}: the modal table has no rows")
    modes = _column(frame, cols["mode"], path)
    if np.any(modes != np.round(modes)) or len(set(modes)) != len(modes):
        raise FormatError(f"{path}: mode numbers must be distinct integers, got {modes.tolist()}")
    zeta = _column(frame, cols["zeta"], path) if cols["zeta"] else _column(frame, cols["pct"], path) / 100
    freq = _column(frame, cols["freq"], path)
    _check_modes(path, modes, freq, zeta)
    mass = _column(frame, cols["mass"], path) if cols["mass"] else None
    if mass is not None and np.any(mass <= 0):
        raise FormatError(f"{path}: modal masses must be > 0 kg (mode {int(modes[np.argmax(mass <= 0)])})")
    return ModalTable(modes.astype(int), freq, zeta, mass, str(path))


def _check_modes(path, modes, freq, zeta) -> None:
    if np.any(freq < 0):
        raise FormatError(f"{path}: mode {int(modes[np.argmax(freq < 0)])} has a negative frequency")
    if np.any((zeta < 0) | (zeta >= 1)):
        k = int(np.argmax((zeta < 0) | (zeta >= 1)))
        raise FormatError(f"{path}: mode {int(modes[k])} has damping ratio {zeta[k]:g}; expected 0 <= zeta < 1 "
                          "(use a damping_pct column for percent)")


def read_shapes(path, group: str = "") -> tuple[DofTable, np.ndarray, list[int]]:
    """Read a shapes CSV: DOF table, shapes (n_dof, n_modes) and the mode numbers of the columns."""
    path = _io.check_file(path)
    frame = _frame(path)
    dcol = _pick(frame, ("dof", "label", "dof_label"))
    if dcol is None:
        raise FormatError(f"{path}: missing the 'dof' column of a shapes table; it has {list(frame.columns)}")
    parts: dict[int, dict] = {}
    for c in frame.columns:
        if c == dcol:
            continue
        m = _SHAPE_COL.match(c)
        if not m:
            raise FormatError(f"{path}: column {c!r} is not a mode number (such as '3' or '3_im')")
        parts.setdefault(int(m[1]), {})[(m[2] or "re").lower()] = c
    if not parts:
        raise FormatError(f"{path}: the shapes table has no mode columns")
    try:
        dofs = DofTable([Dof.parse(x, group) for x in frame[dcol].str.strip()])
    except DofMismatchError as exc:
        raise DofMismatchError(f"{path}: {exc}") from None
    numbers = list(parts)
    cplx = any("im" in p for p in parts.values())
    shapes = np.zeros((len(dofs), len(numbers)), complex if cplx else float)
    for k, n in enumerate(numbers):
        if "re" not in parts[n]:
            raise FormatError(f"{path}: mode {n} has an imaginary column but no real one")
        shapes[:, k] = _column(frame, parts[n]["re"], path)
        if "im" in parts[n]:
            shapes[:, k] += 1j * _column(frame, parts[n]["im"], path)
    return dofs, shapes, numbers


def _shapes_from(path, group) -> tuple[DofTable, np.ndarray, list[int], np.ndarray | None]:
    p = Path(path)
    if p.suffix.lower() in (".uff", ".unv", ".uf"):
        from . import uff

        model = uff.read_modal(p, group=group)
        return model.dofs, model.shapes, uff.mode_numbers(p), model.freq_hz
    dofs, shapes, numbers = read_shapes(p, group)
    return dofs, shapes, numbers, None


def read(table, shapes=None, *, freq_tol: float = 0.01, group: str = "") -> ModalModel:
    """Modal model from a modal table and its shapes.

    Parameters
    ----------
    table : path-like
        Modal table CSV.
    shapes : path-like, optional
        Shapes CSV or UFF (dataset 55). Default: ``<table stem>_shapes.csv``
        beside the table.
    freq_tol : float
        Largest relative difference between a table frequency and the
        frequency a UFF 55 record gives for the same mode.
    group : str
        Group name given to the DOFs.

    Returns
    -------
    ModalModel
        Frequencies and damping from the table; modal masses when the table
        has them (else shapes are taken as mass-normalised).
    """
    tab = read_table(table)
    if shapes is None:
        shapes = Path(table).with_name(Path(table).stem + "_shapes.csv")
        if not shapes.exists():
            raise FileNotFoundError(f"{table}: no shapes given and no {shapes.name} beside it; pass shapes=")
    dofs, phi, numbers, f55 = _shapes_from(shapes, group)
    cols = []
    for k, n in enumerate(tab.modes):
        if n not in numbers:
            raise DofMismatchError(f"{shapes}: has no shape for mode {n} of the table {table} (it has modes "
                                   f"{numbers})")
        c = numbers.index(n)
        if f55 is not None and abs(f55[c] - tab.freq_hz[k]) > freq_tol * max(abs(tab.freq_hz[k]), 1e-9):
            raise FormatError(f"{shapes}: mode {n} is at {f55[c]:g} Hz but the table {table} gives "
                              f"{tab.freq_hz[k]:g} Hz (tolerance {freq_tol:.0%})")
        cols.append(c)
    extra = sorted(set(numbers) - set(tab.modes.tolist()))
    if extra:
        warnings.warn(f"{shapes}: shapes of modes {extra} are not in the table {table} and are left out",
                      HybridFBSMWarning, stacklevel=2)
    return ModalModel(tab.freq_hz, tab.damping, phi[:, cols], dofs, tab.modal_mass, source=str(table))


def write_table(model: ModalModel, path, numbers=None) -> None:
    """Write the modal table CSV of a model (atomically)."""
    numbers = list(range(1, model.n_modes + 1)) if numbers is None else list(numbers)
    head = "mode,freq_hz,damping" + (",modal_mass_kg" if model.modal_mass is not None else "") + "\n"
    rows = []
    for k in range(model.n_modes):
        vals = [repr(float(model.freq_hz[k])), repr(float(model.damping[k]))]
        if model.modal_mass is not None:
            vals.append(repr(float(model.modal_mass[k])))
        rows.append(f"{numbers[k]}," + ",".join(vals) + "\n")
    with _io.atomic_write(path, "w", newline="\n") as fh:
        fh.write(f"# hybridfbsm-modal: {VERSION}\n" + head + "".join(rows))


def write_shapes(model: ModalModel, path, numbers=None) -> None:
    """Write the shapes CSV of a model (atomically); complex shapes get ``<n>_im`` columns."""
    numbers = list(range(1, model.n_modes + 1)) if numbers is None else list(numbers)
    cplx = np.iscomplexobj(model.shapes)
    names = ["dof"] + [c for n in numbers for c in ((f"{n}", f"{n}_im") if cplx else (f"{n}",))]
    lines = [",".join(names) + "\n"]
    for i, d in enumerate(model.dofs):
        vals = [v for k in range(model.n_modes) for v in
                ((model.shapes[i, k].real, model.shapes[i, k].imag) if cplx else (model.shapes[i, k],))]
        lines.append(d.full_label + "," + ",".join(repr(float(v)) for v in vals) + "\n")
    with _io.atomic_write(path, "w", newline="\n") as fh:
        fh.write("".join(lines))


def write(model: ModalModel, path, shapes_path=None) -> Path:
    """Write a modal table and its shapes CSV (default ``<stem>_shapes.csv``); returns the shapes path."""
    shapes_path = Path(path).with_name(Path(path).stem + "_shapes.csv") if shapes_path is None else Path(shapes_path)
    write_shapes(model, shapes_path)
    write_table(model, path)
    return shapes_path
