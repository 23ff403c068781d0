"""UFF units (164), nodes (15/2411) and coordinate systems (18/2420).

Part of :mod:`hybridfbsm.importers.uff`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from hybridfbsm.errors import DofMismatchError, FormatError

from . import _io
from ._uff_records import Record, _File, _floats, _int, _scan


# ===================================================================== units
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
    where = rec.where(f.path)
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

    def merge(self, other: Geometry) -> Geometry:
        """This geometry completed by ``other`` (this one wins where both define a node or system).

        When both files give a dataset 164 with different length factors,
        ``other``'s coordinates are converted to this file's length unit first.
        """
        if self.units is not None and other.units is not None and self.units.length != other.units.length:
            other = other._scaled(self.units.length / other.units.length)
        return Geometry({**other.nodes, **self.nodes}, {**other.systems, **self.systems},
                        self.units or other.units, self.source or other.source)

    def _scaled(self, s: float) -> Geometry:
        """This geometry with lengths times ``s``: origins, cartesian xyz, cylindrical r and z, spherical r."""
        systems = {n: replace(cs, origin=cs.origin * s) for n, cs in self.systems.items()}
        nodes = {}
        for n, (xyz, def_cs, disp_cs) in self.nodes.items():
            kind = self.systems[def_cs].type if def_cs in self.systems else 0
            mask = {1: (s, 1.0, s), 2: (s, 1.0, 1.0)}.get(kind, (s, s, s))
            nodes[n] = (tuple(v * m for v, m in zip(xyz, mask, strict=True)), def_cs, disp_cs)
        return Geometry(nodes, systems, self.units, self.source)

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
        raise FormatError(f"{rec.where(f.path)}: {len(nums)} numbers is not a whole number of nodes (7 each: "
                          "node, 2 systems, color, x, y, z)")
    v = np.array(nums).reshape(-1, 7)
    return {int(r[0]): ((r[4], r[5], r[6]), int(r[1]), int(r[2])) for r in v}


def _parse_18(f: _File, rec: Record) -> dict:
    """Dataset 18: systems given by origin, a point on +x and a point in the +xz plane."""
    lines = _body_lines(f, rec)
    where = rec.where(f.path)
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
    where = rec.where(f.path)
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


