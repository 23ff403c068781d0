"""Operational data: complex order or narrowband spectra per channel, at one or more shaft speeds.

What a lab exports from a sea trial or a rig run at speed, read into one
typed object, :class:`OperationalData`, for transfer path analysis
(:mod:`hybridfbsm.tpa`). Three formats (layouts in ``docs/tpa.md``):

- **UFF 58** (ASCII, through pyuff): one record per channel and speed.
  Function type 27 (order function, abscissa type 20 "order") or 12
  (spectrum, abscissa type 18 "frequency") are complex linear spectra; 3
  (cross spectrum) is a narrowband spectrum whose phase is that of the
  reference named in the record (fields 8-10); 2 (auto spectrum) and 9
  (PSD) are autopower (real, no phase). The speed is the Z-axis value
  (record 7 field 6) with Z-axis type 19 (rpm); the unit is the ordinate
  units label (record 9 field 6: ``g``, ``m/s^2``, ``m/s``, ``mm/s``, ``m``).
- **CSV**: ``# key = value`` header lines (``quantity``, ``unit``,
  ``spectrum``, ``reference``), then columns ``speed_rpm``, ``order`` or
  ``frequency_hz``, ``channel``, ``re``, ``im`` (or ``autopower``) and an
  optional ``variance`` (unit squared).
- **HDF5**: schema ``hybridfbsm.operational`` version 1: ``/speeds_rpm``,
  ``/x`` (attr ``axis``), ``/channels`` (labels), ``/data`` (n_speeds, n_x,
  n_channels) complex, optional ``/variance``; root attrs ``quantity``,
  ``unit``, ``spectrum``, ``reference``, ``source``.

Values are stored in SI inside (m/s^2, m/s or m); channels are labels as in
the hull FRF file ("1005:+Y"). An autopower spectrum is read (it can be
looked at) but :meth:`OperationalData.require_phase` refuses it for an
inversion: a phase reference is needed.
"""
from __future__ import annotations

import csv as _csv
import io
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from hybridfbsm.dofs import Dof, DofTable
from hybridfbsm.errors import FormatError

from . import _io

SCHEMA = "hybridfbsm.operational"
VERSION = 1
#: accepted units -> (quantity, factor to SI)
UNITS = {"g": ("acceleration", 9.80665), "m/s^2": ("acceleration", 1.0), "m/s2": ("acceleration", 1.0),
         "mm/s^2": ("acceleration", 1e-3), "m/s": ("velocity", 1.0), "mm/s": ("velocity", 1e-3),
         "m": ("displacement", 1.0), "mm": ("displacement", 1e-3), "um": ("displacement", 1e-6)}
SI = {"acceleration": "m/s^2", "velocity": "m/s", "displacement": "m"}
SPECTRA = ("order", "spectrum", "cross", "autopower")
# UFF 58 function types and the abscissa type each needs
_UFF_SPECTRUM = {27: "order", 12: "spectrum", 3: "cross", 2: "autopower", 9: "autopower"}
_UFF_FTYPE = {"order": 27, "spectrum": 12, "cross": 3, "autopower": 2}
_UFF_ORDINATE = {"acceleration": 12, "velocity": 11, "displacement": 8}


@dataclass(frozen=True, eq=False)
class OperationalData:
    """Operating spectra of a set of channels at one or more shaft speeds.

    Parameters
    ----------
    speeds_rpm : (n_s,) array
        Shaft speeds, rev/min.
    axis : {"order", "frequency"}
        What ``x`` holds.
    x : (n_x,) array
        Orders (multiples of the shaft rate) or frequencies (Hz), the same at every speed.
    channels : DofTable
        Response channels, labelled as in the hull FRF file.
    data : (n_s, n_x, n_ch) complex array
        Spectra in SI (``quantity``'s unit), complex amplitudes (real for autopower).
    quantity : {"acceleration", "velocity", "displacement"}
    spectrum : {"order", "spectrum", "cross", "autopower"}
        Linear order spectrum, linear narrowband spectrum, cross spectrum
        against ``reference`` (phase referenced) or autopower (no phase).
    unit : str
        The unit the file gave (the data are SI whatever it was).
    reference : str
        Phase reference channel (cross spectra), "" if none.
    variance : (n_s, n_x, n_ch) array, optional
        Variance of ``data`` (SI squared), e.g. from the averages of the run.
    source : str
        The file read ("" if built in memory).
    info : dict, optional
        Free-form metadata (e.g. the file's header entries); not used by the computations.
    """

    speeds_rpm: np.ndarray
    axis: str
    x: np.ndarray
    channels: DofTable
    data: np.ndarray
    quantity: str = "acceleration"
    spectrum: str = "order"
    unit: str = "m/s^2"
    reference: str = ""
    variance: np.ndarray | None = None
    source: str = ""
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        s = np.atleast_1d(np.asarray(self.speeds_rpm, float))
        x = np.atleast_1d(np.asarray(self.x, float))
        ch = self.channels if isinstance(self.channels, DofTable) else DofTable([Dof.parse(c) for c in self.channels])
        object.__setattr__(self, "speeds_rpm", s)
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "channels", ch)
        where = self.source or "operational data"
        if self.axis not in ("order", "frequency"):
            raise FormatError(f"{where}: axis must be 'order' or 'frequency', not {self.axis!r}")
        if self.spectrum not in SPECTRA:
            raise FormatError(f"{where}: spectrum must be one of {SPECTRA}, not {self.spectrum!r}")
        if self.quantity not in SI:
            raise FormatError(f"{where}: quantity must be one of {sorted(SI)}, not {self.quantity!r}")
        data = np.asarray(self.data, complex)
        if data.shape != (len(s), len(x), len(ch)):
            raise FormatError(f"{where}: data has shape {data.shape}, expected (speeds, {self.axis}s, channels) = "
                              f"{(len(s), len(x), len(ch))}")
        if not np.all(np.isfinite(data)):
            k = np.argwhere(~np.isfinite(data))[0]
            raise FormatError(f"{where}: non-finite value at {s[k[0]]:g} rpm, {self.axis} {x[k[1]]:g}, "
                              f"channel {ch[int(k[2])].label}")
        if np.any(s <= 0):
            raise FormatError(f"{where}: speeds must be > 0 rpm, got {s.tolist()}")
        object.__setattr__(self, "data", data)
        if self.variance is not None:
            v = np.asarray(self.variance, float)
            if v.shape != data.shape or np.any(v < 0) or not np.all(np.isfinite(v)):
                raise FormatError(f"{where}: variance must be finite, >= 0 and of shape {data.shape}")
            object.__setattr__(self, "variance", v)

    @property
    def freq_hz(self) -> np.ndarray:
        """Line frequencies (n_s, n_x), Hz: order x rpm / 60, or ``x`` at every speed."""
        if self.axis == "order":
            return self.speeds_rpm[:, None] / 60.0 * self.x[None, :]
        return np.broadcast_to(self.x[None, :], (len(self.speeds_rpm), len(self.x))).copy()

    @property
    def shape(self) -> tuple:
        """``(n_speeds, n_x, n_channels)``."""
        return self.data.shape

    def require_phase(self, what: str = "the inversion") -> None:
        """Raise :class:`FormatError` when the spectra carry no phase (autopower)."""
        if self.spectrum == "autopower":
            raise FormatError(f"{self.source or 'operational data'}: autopower spectra have no phase; {what} needs "
                              "complex spectra with a phase reference (order spectra, linear spectra or cross "
                              "spectra against a reference channel)")

    def sel(self, channels) -> OperationalData:
        """The same data for the given channels (labels or Dofs), in that order.

        A channel asked for in the opposite direction to the stored one gets
        its data negated and keeps the requested sign in :attr:`channels`.
        """
        idx, sign, picked = self.channels.pick([Dof.parse(c) if isinstance(c, str) else c for c in channels])
        var = None if self.variance is None else self.variance[..., idx]
        return replace(self, channels=picked, data=self.data[..., idx] * sign, variance=var)

    def __repr__(self):
        return (f"OperationalData({len(self.speeds_rpm)} speeds, {len(self.x)} {self.axis}s, "
                f"{len(self.channels)} channels, {self.quantity}, {self.spectrum})")


# ----------------------------------------------------------------------------- helpers
def _unit(unit: str, where: str) -> tuple[str, float]:
    key = str(unit).strip().replace(" ", "").replace("²", "^2")
    if key not in UNITS:
        raise FormatError(f"{where}: unit {unit!r} is not known; expected one of {sorted(UNITS)}")
    return UNITS[key]


def _channel(text: str, where: str) -> Dof:
    try:
        return Dof.parse(str(text).strip())
    except Exception as exc:
        raise FormatError(f"{where}: channel {text!r} is not a DOF label like '1005:+Y' ({exc})") from None


def _suffix(path: Path) -> str:
    s = path.suffix.lower()
    if s in (".uff", ".unv", ".uf"):
        return "uff"
    if s == ".csv":
        return "csv"
    if s in (".h5", ".hdf5", ".hdf"):
        return "hdf5"
    raise FormatError(f"{path}: operational data must be .uff/.unv, .csv or .h5/.hdf5, not {path.suffix!r}")


def read(path) -> OperationalData:
    """Read operational spectra from UFF 58, CSV or HDF5 (by the file's suffix).

    Raises
    ------
    FormatError
        A record, column or dataset is missing or inconsistent (the message names it).
    """
    path = _io.check_file(path)
    fmt = _suffix(path)
    return {"uff": _read_uff, "csv": _read_csv, "hdf5": _read_hdf5}[fmt](path)


def write(op: OperationalData, path, unit: str | None = None) -> None:
    """Write operational spectra (format by suffix), in ``unit`` (default: ``op.unit``), atomically."""
    path = Path(path)
    fmt = _suffix(path)
    unit = unit or op.unit
    q, factor = _unit(unit, str(path))
    if q != op.quantity:
        raise FormatError(f"{path}: unit {unit!r} is a {q} unit, the data are {op.quantity}")
    {"uff": _write_uff, "csv": _write_csv, "hdf5": _write_hdf5}[fmt](op, path, unit, factor)


def _grid(speeds: list, xs: list, chans: list, values: dict, variances: dict, where: str):
    """Arrange ``values[(speed, x, channel)]`` into (n_s, n_x, n_ch); every combination must be present."""
    s_u, x_u, c_u = sorted(set(speeds)), sorted(set(xs)), list(dict.fromkeys(chans))
    data = np.empty((len(s_u), len(x_u), len(c_u)), complex)
    var = np.empty(data.shape) if variances else None
    for i, s in enumerate(s_u):
        for j, x in enumerate(x_u):
            for k, c in enumerate(c_u):
                key = (s, x, c)
                if key not in values:
                    raise FormatError(f"{where}: no value for channel {c} at {s:g} rpm, abscissa {x:g}; every "
                                      "channel needs every speed and every order/frequency")
                data[i, j, k] = values[key]
                if var is not None:
                    if key not in variances:
                        raise FormatError(f"{where}: variance missing for channel {c} at {s:g} rpm, {x:g}")
                    var[i, j, k] = variances[key]
    return np.array(s_u), np.array(x_u), c_u, data, var


# ----------------------------------------------------------------------------- UFF 58
def _read_uff(path: Path) -> OperationalData:
    import pyuff

    try:
        sets = pyuff.UFF(str(path)).read_sets()
    except Exception as exc:
        raise FormatError(f"{path}: not a readable UFF file ({exc})") from None
    sets = [sets] if isinstance(sets, dict) else sets
    recs = [d for d in sets if int(d.get("type", 0)) == 58]
    if not recs:
        raise FormatError(f"{path}: no dataset 58 (function at nodal DOF) records; operational spectra expected")
    values, variances, speeds, xs, chans = {}, {}, [], [], []
    kinds, units, refs = set(), set(), set()
    axis = None
    for n, d in enumerate(recs, start=1):
        where = f"{path}: dataset 58 #{n} ({str(d.get('id1', '')).strip()})"
        ftype = int(d["func_type"])
        if ftype not in _UFF_SPECTRUM:
            raise FormatError(f"{where}: function type {ftype} is not an operating spectrum; expected 27 (order "
                              "function), 12 (spectrum), 3 (cross spectrum), 2 (auto spectrum) or 9 (PSD)")
        spec = _UFF_SPECTRUM[ftype]
        a_type = int(d.get("abscissa_spec_data_type", 0))
        this_axis = {20: "order", 18: "frequency"}.get(a_type)
        if this_axis is None or (spec != "autopower" and (spec == "order") != (this_axis == "order")):
            raise FormatError(f"{where}: abscissa type {a_type}; an order function needs 20 (order), a spectrum "
                              "18 (frequency)")
        axis = axis or this_axis
        if this_axis != axis:
            raise FormatError(f"{where}: abscissa {this_axis} mixed with {axis} in one file")
        if int(d.get("z_axis_spec_data_type", 0)) != 19:
            raise FormatError(f"{where}: the speed must be the Z-axis value with Z-axis type 19 (rpm), got type "
                              f"{int(d.get('z_axis_spec_data_type', 0))}")
        speed = float(d["z_axis_value"])
        unit = str(d.get("ordinate_axis_units_lab", "")).strip()
        q, factor = _unit(unit, where)
        kinds.add((spec, q))
        units.add(unit)
        if int(d["rsp_dir"]) == 0:
            raise FormatError(f"{where}: response direction 0 (scalar); a channel needs a direction")
        label = Dof.from_uff(d["rsp_node"], d["rsp_dir"]).label
        if spec == "cross":
            refs.add(Dof.from_uff(d["ref_node"], d["ref_dir"]).label)
        x = np.round(np.asarray(d["x"], float), 9)
        y = np.asarray(d["data"])
        if spec == "autopower":
            y = y.real * factor ** 2
        else:
            if not np.iscomplexobj(y):
                raise FormatError(f"{where}: a {spec} record must hold complex values (ordinate type 5 or 6)")
            y = y * factor
        is_var = str(d.get("id4", "")).strip().lower().startswith("variance")
        for xv, yv in zip(x.tolist(), y.tolist(), strict=True):
            key = (speed, xv, label)
            target = variances if is_var else values
            if key in target:
                raise FormatError(f"{where}: channel {label} at {speed:g} rpm given twice")
            target[key] = yv.real * factor if is_var else yv   # y was scaled by factor: variance needs factor^2
        if not is_var:
            speeds += [speed] * len(x)
            xs += x.tolist()
            chans += [label] * len(x)
    if len(kinds) > 1 or len(units) > 1:
        raise FormatError(f"{path}: records mix spectrum types or units {sorted(kinds)} {sorted(units)}; one "
                          "kind and unit per file expected")
    (spec, q), = kinds
    s, x, c, data, var = _grid(speeds, xs, chans, values, variances, str(path))
    if len(refs) > 1:
        raise FormatError(f"{path}: cross spectra against several references {sorted(refs)}; one phase reference "
                          "per file expected")
    ref = refs.pop() if refs else ""
    return OperationalData(s, axis, x, DofTable([_channel(t, str(path)) for t in c]), data, quantity=q,
                           spectrum=spec, unit=units.pop(), reference=ref, variance=var, source=str(path))


def _record_58(ids: list, ftype: int, rsp: Dof, ref: Dof | None, a_type: int, a_unit: str, o_type: int,
               unit: str, rpm: float, x: np.ndarray, y: np.ndarray) -> str:
    """One ASCII dataset 58 record, complex double precision, uneven abscissa (pyuff writes only some types)."""
    head = ["    -1", "    58"] + [f"{t[:80]:<80}" for t in ids]
    rn, rc = (ref.node, ref.uff_code) if ref else (0, 0)
    head.append(f"{ftype:5d}{1:10d}{0:5d}{0:10d} {'NONE':>10s}{rsp.node:10d}{rsp.uff_code:4d} "
                f"{'NONE':>10s}{rn:10d}{rc:4d}")
    head.append(f"{6:10d}{len(x):10d}{0:10d}{0.0:13.5e}{0.0:13.5e}{rpm:13.5e}")
    for t, lab, u in ((a_type, "NONE", a_unit), (o_type, "NONE", unit), (0, "NONE", "NONE"), (19, "Speed", "rpm")):
        head.append(f"{t:10d}{0:5d}{0:5d}{0:5d} {lab:<20s} {u:<20s}")
    body = [f"{xv:13.5e}{yv.real:20.12e}{yv.imag:20.12e}" for xv, yv in zip(x, y, strict=True)]
    return "\n".join(head + body + ["    -1"]) + "\n"


def _write_uff(op: OperationalData, path: Path, unit: str, factor: float) -> None:
    ref = Dof.parse(op.reference) if op.reference else None
    a_type, a_unit = (20, "NONE") if op.axis == "order" else (18, "Hz")
    ftype, o_type = _UFF_FTYPE[op.spectrum], _UFF_ORDINATE[op.quantity]
    scale = factor ** 2 if op.spectrum == "autopower" else factor
    parts = []
    for i, rpm in enumerate(op.speeds_rpm):
        for k, ch in enumerate(op.channels):
            ids = [f"{op.spectrum} {ch.label} {rpm:g} rpm", op.source or "NONE", "NONE", "NONE", "NONE"]
            parts.append(_record_58(ids, ftype, ch, ref, a_type, a_unit, o_type, unit, float(rpm), op.x,
                                    op.data[i, :, k] / scale))
            if op.variance is not None:   # variance in unit^2 as a record of its own, ID line 4 "variance"
                ids[3] = "variance"
                parts.append(_record_58(ids, ftype, ch, ref, a_type, a_unit, o_type, unit, float(rpm), op.x,
                                        op.variance[i, :, k] / factor ** 2 + 0j))
    with _io.atomic_write(path, "w", encoding="ascii", newline="\n") as fh:
        fh.write("".join(parts))


# ----------------------------------------------------------------------------- CSV
def _read_csv(path: Path) -> OperationalData:
    meta, body = {}, []
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            if line.startswith("#"):
                k, sep, v = line[1:].partition("=")
                if sep:
                    meta[k.strip().lower()] = v.strip()
            elif line.strip():
                body.append(line)
    if not body:
        raise FormatError(f"{path}: no header row and no data; expected columns speed_rpm, order or frequency_hz, "
                          "channel, re, im (or autopower)")
    rows = list(_csv.reader(io.StringIO("".join(body))))
    head = [h.strip().lower() for h in rows[0]]
    axis = "order" if "order" in head else "frequency" if "frequency_hz" in head else None
    need = ["speed_rpm", "channel"]
    missing = [c for c in need if c not in head]
    if axis is None or missing:
        raise FormatError(f"{path}: header {rows[0]} lacks {missing or ['order or frequency_hz']}")
    spectrum = meta.get("spectrum", "autopower" if "autopower" in head else "order" if axis == "order" else "spectrum")
    cols = ["autopower"] if spectrum == "autopower" else ["re", "im"]
    if any(c not in head for c in cols):
        raise FormatError(f"{path}: a {spectrum} file needs columns {cols}; header is {rows[0]}")
    unit = meta.get("unit", "")
    if not unit:
        raise FormatError(f"{path}: no '# unit = ...' header line; expected one of {sorted(UNITS)}")
    q, factor = _unit(unit, f"{path}: '# unit'")
    ix = {c: head.index(c) for c in need + cols + (["variance"] if "variance" in head else [])}
    xi = head.index("order" if axis == "order" else "frequency_hz")
    values, variances, speeds, xs, chans = {}, {}, [], [], []
    for n, r in enumerate(rows[1:], start=2 + sum(1 for _ in meta)):
        where = f"{path}: row {n}"
        try:
            s, x = float(r[ix["speed_rpm"]]), round(float(r[xi]), 9)
            c = _channel(r[ix["channel"]], where).label
            v = float(r[ix["autopower"]]) * factor ** 2 if spectrum == "autopower" else \
                complex(float(r[ix["re"]]), float(r[ix["im"]])) * factor
            if "variance" in ix:
                variances[(s, x, c)] = float(r[ix["variance"]]) * factor ** 2
        except (ValueError, IndexError):
            raise FormatError(f"{where}: {r} is not speed, {axis}, channel and numbers") from None
        if (s, x, c) in values:
            raise FormatError(f"{where}: channel {c} at {s:g} rpm, {axis} {x:g} given twice")
        values[(s, x, c)] = v
        speeds.append(s)
        xs.append(x)
        chans.append(c)
    s, x, c, data, var = _grid(speeds, xs, chans, values, variances, str(path))
    return OperationalData(s, axis, x, DofTable([Dof.parse(t) for t in c]), data, quantity=q, spectrum=spectrum,
                           unit=unit, reference=meta.get("reference", ""), variance=var,
                           source=meta.get("source", str(path)))


def _write_csv(op: OperationalData, path: Path, unit: str, factor: float) -> None:
    xname = "order" if op.axis == "order" else "frequency_hz"
    vals = ["autopower"] if op.spectrum == "autopower" else ["re", "im"]
    head = ["speed_rpm", xname, "channel"] + vals + (["variance"] if op.variance is not None else [])
    lines = [f"# hybridfbsm operational data, schema {SCHEMA} {VERSION}", f"# quantity = {op.quantity}",
             f"# unit = {unit}", f"# spectrum = {op.spectrum}"]
    lines += [f"# reference = {op.reference}"] if op.reference else []
    lines += [f"# source = {op.source}"] if op.source else []
    lines.append(",".join(head))
    for i, s in enumerate(op.speeds_rpm):
        for j, x in enumerate(op.x):
            for k, ch in enumerate(op.channels):
                y = op.data[i, j, k]
                parts = [repr(float(y.real) / factor ** 2)] if op.spectrum == "autopower" else \
                    [repr(float(y.real) / factor), repr(float(y.imag) / factor)]
                if op.variance is not None:
                    parts.append(repr(float(op.variance[i, j, k]) / factor ** 2))
                lines.append(",".join([repr(float(s)), repr(float(x)), ch.label] + parts))
    with _io.atomic_write(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write("\n".join(lines) + "\n")


# ----------------------------------------------------------------------------- HDF5
def _read_hdf5(path: Path) -> OperationalData:
    import h5py

    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise FormatError(f"{path}: not an HDF5 file ({exc})") from None
    with f:
        if f.attrs.get("schema") != SCHEMA:
            raise FormatError(f"{path}: root attribute schema is {f.attrs.get('schema')!r}, expected {SCHEMA!r}")
        if int(f.attrs.get("version", 0)) != VERSION:
            raise FormatError(f"{path}: schema version {f.attrs.get('version')!r}; this reader knows {VERSION}")
        for name in ("speeds_rpm", "x", "channels", "data"):
            if name not in f:
                raise FormatError(f"{path}: dataset /{name} missing (schema {SCHEMA})")
        unit = str(f.attrs.get("unit", ""))
        q, factor = _unit(unit, f"{path}: attribute unit")
        spectrum = str(f.attrs.get("spectrum", "order"))
        data = f["data"][()]
        data = data.real * factor ** 2 if spectrum == "autopower" else data * factor
        var = f["variance"][()] * factor ** 2 if "variance" in f else None
        chans = [c.decode() if isinstance(c, bytes) else str(c) for c in f["channels"][()]]
        return OperationalData(f["speeds_rpm"][()], str(f["x"].attrs.get("axis", "order")), f["x"][()],
                               DofTable([_channel(c, str(path)) for c in chans]), data, quantity=q,
                               spectrum=spectrum, unit=unit, reference=str(f.attrs.get("reference", "")),
                               variance=var, source=str(f.attrs.get("source", str(path))))


def _write_hdf5(op: OperationalData, path: Path, unit: str, factor: float) -> None:
    import h5py

    with _io.atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            f.attrs.update(schema=SCHEMA, version=VERSION, quantity=op.quantity, unit=unit, spectrum=op.spectrum,
                           reference=op.reference, source=op.source)
            f.create_dataset("speeds_rpm", data=op.speeds_rpm).attrs["units"] = "rpm"
            f.create_dataset("x", data=op.x).attrs["axis"] = op.axis
            f.create_dataset("channels", data=np.array(op.channels.labels, dtype=h5py.string_dtype("utf-8")))
            d = op.data.real / factor ** 2 if op.spectrum == "autopower" else op.data / factor
            f.create_dataset("data", data=d).attrs["units"] = unit
            if op.variance is not None:
                f.create_dataset("variance", data=op.variance / factor ** 2).attrs["units"] = f"({unit})^2"
