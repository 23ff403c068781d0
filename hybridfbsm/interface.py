"""Aligning substructures: frames, DOF matching and virtual points.

Three tools live here, all used by :mod:`hybridfbsm.coupling` but usable
alone:

* :class:`Frame` - the orientation (and origin) of a substructure's own axes
  in the global frame, and :func:`frame_map`, which writes global DOFs as
  combinations of local DOFs (``u_global = T u_local``). Translations and
  rotations rotate alike; a mirror (det = -1) also flips the rotation
  pseudovectors.
* :func:`dofs_at` - DOFs of a table found by position within a tolerance.
* :class:`VirtualPoint` - sensors and impacts around a bearing seat mapped
  to 3 or 6 DOFs at its centre by the rigid interface-displacement modes,
  with a consistency figure telling how rigid the measured motion is.
"""
from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from .dofs import AXES, Dof, DofTable
from .errors import ConfigError, DofMismatchError
from .frf import FRF

_ZERO = 1e-12  # rotation entries below this are treated as exact zeros
_AXIS_VEC = {"X": 0, "Y": 1, "Z": 2}


# --------------------------------------------------------------------- frames
def _axis_vector(text: str) -> np.ndarray:
    m = re.fullmatch(r"\s*([+-]?)\s*([XYZ])\s*", str(text).upper())
    if not m:
        raise ConfigError(f"frame axis {text!r} must be a signed global axis such as '+Z' or '-X'")
    v = np.zeros(3)
    v[_AXIS_VEC[m[2]]] = -1.0 if m[1] == "-" else 1.0
    return v


@dataclass(frozen=True, eq=False)
class Frame:
    """Orientation and origin of a substructure's axes in the global frame.

    A point or vector written in the substructure's own (local) axes maps
    to global ones as ``x_global = rotation @ x_local + origin``.

    Parameters
    ----------
    rotation : (3, 3) array
        Orthogonal matrix whose columns are the local x, y, z axes written
        in global coordinates. det = -1 (a mirror) is allowed.
    origin : (3,) array
        Global position (m) of the local origin.
    """

    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self):
        R = np.asarray(self.rotation, float)
        o = np.asarray(self.origin, float).reshape(-1)
        if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-9):
            raise ConfigError(f"frame rotation must be an orthogonal 3 x 3 matrix, got {R.tolist()}")
        if o.shape != (3,):
            raise ConfigError(f"frame origin must have 3 coordinates, got {o.tolist()}")
        object.__setattr__(self, "rotation", R)
        object.__setattr__(self, "origin", o)

    @classmethod
    def from_axes(cls, x: str | None = None, y: str | None = None, z: str | None = None,
                  origin=(0.0, 0.0, 0.0)) -> Frame:
        """Frame from the global directions of the local axes.

        ``Frame.from_axes(x="+Z", y="+Y")`` says "the local x axis is the
        global +Z axis, local y is global +Y"; the missing axis completes a
        right-handed set. Give all three to describe a mirror.

        Parameters
        ----------
        x, y, z : str, optional
            Global direction of each local axis, e.g. "+Z" or "-X"; at least two.
        origin : (3,) sequence
            The local origin in the global frame (m).
        """
        given = {k: _axis_vector(v) for k, v in (("x", x), ("y", y), ("z", z)) if v is not None}
        if len(given) < 2:
            raise ConfigError("Frame.from_axes needs at least two of x, y, z")
        if "x" not in given:
            given["x"] = np.cross(given["y"], given["z"])
        if "y" not in given:
            given["y"] = np.cross(given["z"], given["x"])
        if "z" not in given:
            given["z"] = np.cross(given["x"], given["y"])
        return cls(np.column_stack([given["x"], given["y"], given["z"]]), origin)

    @classmethod
    def from_dict(cls, spec: dict) -> Frame:
        """From a job-file table: ``{x="+Z", y="+Y", origin=[...]}`` or ``{rotation=[[...]]}``."""
        spec = dict(spec)
        origin = spec.pop("origin", (0.0, 0.0, 0.0))
        if "rotation" in spec:
            rot = spec.pop("rotation")
            if spec:
                raise ConfigError(f"frame: unknown keys {sorted(spec)} beside 'rotation'")
            return cls(np.asarray(rot, float), origin)
        unknown = set(spec) - {"x", "y", "z"}
        if unknown:
            raise ConfigError(f"frame: unknown keys {sorted(unknown)}; expected x, y, z, rotation, origin")
        return cls.from_axes(origin=origin, **spec)

    @property
    def is_identity(self) -> bool:
        """True when the local axes are the global ones (the origin may differ)."""
        return bool(np.array_equal(self.rotation, np.eye(3)))

    @property
    def handedness(self) -> float:
        """+1 for a rotation, -1 for a mirror."""
        return float(np.sign(np.linalg.det(self.rotation)))

    def point_to_global(self, p) -> np.ndarray:
        """Global position (m) of local point(s) ``p`` (..., 3)."""
        return np.asarray(p, float) @ self.rotation.T + self.origin

    def point_to_local(self, x) -> np.ndarray:
        """Local position (m) of global point(s) ``x`` (..., 3)."""
        return (np.asarray(x, float) - self.origin) @ self.rotation

    def vector_to_global(self, v) -> np.ndarray:
        """Global components of local vector(s) ``v`` (..., 3)."""
        return np.asarray(v, float) @ self.rotation.T


def frame_map(frame: Frame | None, dofs: Iterable[Dof]) -> tuple[list[Dof], np.ndarray]:
    """Write global DOFs as combinations of local DOFs.

    Parameters
    ----------
    frame : Frame or None
        The substructure's frame (None: local = global).
    dofs : iterable of Dof
        Global DOFs (signed) of one substructure.

    Returns
    -------
    local : list of Dof
        Distinct local DOFs (positive sign, same group) the global ones need.
    T : (n_global, n_local) array
        ``u_global = T @ u_local``; forces map the same way, so a receptance
        becomes ``T_out @ Y_local @ T_in.T``.
    """
    dofs = list(dofs)
    R = np.eye(3) if frame is None else frame.rotation
    det = 1.0 if frame is None else frame.handedness
    axis = np.array([d.axis for d in dofs], int)
    rot = axis >= 3
    coeffs = R[axis - 3 * rot] * np.where(rot, det, 1.0)[:, None] * np.array([d.sign for d in dofs], float)[:, None]
    g_idx, b_idx = np.nonzero(np.abs(coeffs.reshape(len(dofs), 3)) > _ZERO)  # row by row, as the DOFs come
    local: dict[tuple, int] = {}
    nodes = [d.node for d in dofs]
    cols = [local.setdefault((nodes[g], int(b) + 3 * int(rot[g])), len(local))
            for g, b in zip(g_idx.tolist(), b_idx.tolist(), strict=True)]
    T = np.zeros((len(dofs), len(local)))
    T[g_idx, cols] = coeffs.reshape(len(dofs), 3)[g_idx, b_idx]
    group = dofs[0].group if dofs else ""
    local_dofs = [Dof(node, axis, 1, group) for node, axis in local]
    return local_dofs, T


def parse_directions(directions: str | Sequence[str]) -> list[tuple[int, int]]:
    """``"XYZ"``, ``"+X-Y RZ"`` or ``["+X", "RZ"]`` -> list of (axis, sign)."""
    if isinstance(directions, str):
        directions = re.findall(r"[+-]?R?[XYZ]", directions.upper())
    out = []
    for t in directions:
        t = str(t).strip().upper()
        sign = -1 if t.startswith("-") else 1
        name = t.lstrip("+-")
        if name not in AXES:
            raise ConfigError(f"direction {t!r} is not one of {', '.join(AXES)} (with optional sign)")
        out.append((AXES.index(name), sign))
    if not out:
        raise ConfigError("no direction given (expected e.g. 'XYZ' or ['+X', 'RZ'])")
    return out


def dofs_at(tables: DofTable | Sequence[DofTable], point, directions, tol: float,
            frame: Frame | None = None, group: str = "") -> list[Dof]:
    """DOFs of the node nearest to a point, within a tolerance.

    Parameters
    ----------
    tables : DofTable or list of DofTable
        Tables searched in order (e.g. a measured FRF's outputs, then its
        inputs); the first table holding a node within ``tol`` wins.
    point : (3,) array
        Position in the global frame (m).
    directions : str or list of str
        Global directions wanted, e.g. ``"XYZ"``.
    tol : float
        Largest distance accepted (m).
    frame : Frame, optional
        Frame of the tables' coordinates (None: global).
    group : str
        Group given to the returned DOFs.

    Raises
    ------
    DofMismatchError
        No node lies within ``tol`` (the message gives the nearest one).
    """
    tables = [tables] if isinstance(tables, DofTable) else list(tables)
    local = np.asarray(point, float) if frame is None else frame.point_to_local(point)
    errors = []
    for table in tables:
        try:
            i = int(table.match_coordinates(local[None, :], tol)[0])
        except DofMismatchError as exc:
            errors.append(str(exc))
            continue
        node = table[i].node
        return [Dof(node, axis, sign, group or table[i].group, tuple(np.asarray(point, float)))
                for axis, sign in parse_directions(directions)]
    where = f" of {group}" if group else ""
    raise DofMismatchError(f"no node{where} matches point {tuple(np.round(local, 6))}: " + "; ".join(errors))


# ------------------------------------------------------------- virtual points
@dataclass(frozen=True)
class Channel:
    """A sensor or impact: its DOF, position (m) and unit direction.

    ``dof`` is the channel's DOF in the measured FRF (with its sign); the
    FRF's rows or columns are looked up by it, never by a label string.
    """

    dof: Dof
    position: tuple
    direction: tuple

    @property
    def label(self) -> str:
        """The DOF label (e.g. ``"301:+X"``), for reports."""
        return self.dof.label

    @classmethod
    def make(cls, spec) -> Channel:
        """From a Channel, a (dof, position, direction) tuple or a dict with those keys.

        ``dof`` may be a :class:`~hybridfbsm.dofs.Dof` or a label (a dict may
        call it ``label``).
        """
        if isinstance(spec, Channel):
            return spec
        if isinstance(spec, dict):
            spec = (spec["dof"] if "dof" in spec else spec["label"], spec["position"], spec["direction"])
        dof, pos, dirn = spec
        p = np.asarray(pos, float).reshape(-1)
        d = np.asarray(dirn, float).reshape(-1)
        if p.shape != (3,) or d.shape != (3,) or not np.linalg.norm(d) > 0:
            raise ConfigError(f"channel {str(dof)!r}: position and direction must be 3-vectors (direction non-zero)")
        return cls(Dof.parse(dof), tuple(p), tuple(d / np.linalg.norm(d)))


def interface_modes(channels: Sequence[Channel], centre, n_dof: int = 6) -> np.ndarray:
    """Rigid interface-displacement modes (IDM) of a set of channels.

    Row ``i`` gives channel ``i`` for unit rigid motions of the centre:
    ``y_i = e_i . (u + theta x (p_i - c)) = e_i . u + (r_i x e_i) . theta``.

    Returns
    -------
    (n_channels, n_dof) array; columns ux, uy, uz (and rx, ry, rz).
    """
    if n_dof not in (3, 6):
        raise ConfigError(f"a virtual point has 3 or 6 DOFs, not {n_dof}")
    c = np.asarray(centre, float)
    e = np.array([ch.direction for ch in channels], float).reshape(-1, 3)
    r = np.array([ch.position for ch in channels], float).reshape(-1, 3) - c
    R = e if n_dof == 3 else np.hstack([e, np.cross(r, e)])
    return R


def _weighted_pinv(R: np.ndarray, weights) -> np.ndarray:
    """(R^T W R)^-1 R^T W, i.e. the weighted least-squares inverse."""
    if weights is None:
        return np.linalg.pinv(R)
    w = np.asarray(weights, float)
    return np.linalg.solve(R.T @ (w[:, None] * R), R.T * w[None, :])


@dataclass(frozen=True, eq=False)
class VirtualPoint:
    """Sensors and impacts around a bearing seat reduced to its centre.

    Parameters
    ----------
    name : str
        Name used in reports.
    node : int
        Node number given to the virtual point's DOFs.
    centre : (3,) array
        Position of the bearing centre (m), same frame as the channels.
    sensors, impacts : sequences of Channel or (dof, position, direction)
        Response channels (FRF outputs) and excitations (FRF inputs) of the
        measured FRF; ``dof`` is its DOF (a Dof or a label), ``position`` (m) and
        ``direction`` (unit vector of a positive reading) in the frame of
        ``centre``. Either may be empty (then that side is not reduced).
    n_dof : {6, 3}
        6: three translations and three rotations; 3: translations only.
    sensor_weights, impact_weights : sequences of float, optional
        Weights of the least-squares fit (e.g. 1 / noise variance).
    group : str
        Group of the virtual point's DOFs (default: the channels' own).

    Notes
    -----
    With ``R_u`` and ``R_f`` the interface modes of sensors and impacts,
    ``T_u = pinv(R_u)`` maps channel motion to the centre's motion and
    ``T_f = pinv(R_f)`` spreads a centre load over the impacts, so
    ``Y_vp = T_u Y T_f^T``. At least ``n_dof`` independent channels are
    needed on each side that is reduced.
    """

    name: str
    node: int
    centre: tuple
    sensors: tuple = ()
    impacts: tuple = ()
    n_dof: int = 6
    sensor_weights: tuple | None = None
    impact_weights: tuple | None = None
    group: str = ""

    def __post_init__(self):
        object.__setattr__(self, "centre", tuple(np.asarray(self.centre, float).reshape(3)))
        object.__setattr__(self, "sensors", tuple(Channel.make(s) for s in self.sensors))
        object.__setattr__(self, "impacts", tuple(Channel.make(s) for s in self.impacts))
        if self.n_dof not in (3, 6):
            raise ConfigError(f"virtual point {self.name!r}: n_dof must be 3 or 6, not {self.n_dof}")
        for side, chans in (("sensors", self.sensors), ("impacts", self.impacts)):
            if not chans:
                continue
            R = interface_modes(chans, self.centre, self.n_dof)
            rank = np.linalg.matrix_rank(R)
            if rank < self.n_dof:
                raise DofMismatchError(
                    f"virtual point {self.name!r}: its {len(chans)} {side} determine only {rank} of "
                    f"{self.n_dof} rigid motions; add channels in other directions or positions")
        if not self.sensors and not self.impacts:
            raise ConfigError(f"virtual point {self.name!r} has neither sensors nor impacts")

    @classmethod
    def from_dict(cls, spec: dict) -> VirtualPoint:
        """From a job-file table (keys as the constructor's arguments)."""
        allowed = {"name", "node", "centre", "sensors", "impacts", "n_dof", "sensor_weights",
                   "impact_weights", "group"}
        unknown = set(spec) - allowed - {"substructure"}
        if unknown:
            raise ConfigError(f"virtual point: unknown keys {sorted(unknown)}; expected {sorted(allowed)}")
        return cls(**{k: v for k, v in spec.items() if k in allowed})

    @classmethod
    def from_nodes(cls, name: str, node: int, centre, frf: FRF, sensors: Sequence[int] = (),
                   impacts: Sequence[int] = (), n_dof: int = 6, **kw) -> VirtualPoint:
        """Virtual point whose channels are all translational DOFs of the given nodes of an FRF.

        Positions come from the DOF coordinates of ``frf.outputs`` (sensors)
        and ``frf.inputs`` (impacts); a channel's direction is its axis times
        its sign. Rotational channels at those nodes are ignored.

        Parameters
        ----------
        name : str
        node : int
            Node id of the virtual point.
        centre : (3,) array
            Its position (m, the FRF's frame).
        frf : FRF
            The FRF whose DOF coordinates give the channel positions.
        sensors, impacts : sequences of int
            Nodes whose translational outputs (sensors) and inputs (impacts) are used.
        n_dof : {6, 3}
            DOFs of the virtual point.
        **kw
            Further fields of :class:`VirtualPoint` (``sensor_weights``, ``impact_weights``, ``group``).

        Raises
        ------
        DofMismatchError
            A node has no translational channel, or a channel has no coordinates.
        """
        def channels(table: DofTable, nodes, side):
            out = []
            for n in nodes:
                found = [d for d in table if d.node == int(n) and d.axis < 3]
                if not found:
                    raise DofMismatchError(f"virtual point {name!r}: node {n} has no translational {side} channel "
                                           f"in {frf.source or 'the FRF'}")
                for d in found:
                    if d.coord is None:
                        raise DofMismatchError(f"virtual point {name!r}: channel {d.full_label} has no coordinates; "
                                               "the file must give the node geometry")
                    out.append((d, d.coord, d.sign * np.eye(3)[d.axis]))
            return out

        return cls(name, node, centre, channels(frf.outputs, sensors, "output"),
                   channels(frf.inputs, impacts, "input"), n_dof=n_dof, **kw)

    def dofs(self, group: str | None = None) -> DofTable:
        """The virtual point's DOFs: node ``node``, axes X, Y, Z (, RX, RY, RZ)."""
        g = self.group if group is None else group
        return DofTable([Dof(self.node, a, 1, g, self.centre) for a in range(self.n_dof)])

    @property
    def R_u(self) -> np.ndarray:
        """Interface modes of the sensors, (n_sensors, n_dof)."""
        return interface_modes(self.sensors, self.centre, self.n_dof)

    @property
    def R_f(self) -> np.ndarray:
        """Interface modes of the impacts, (n_impacts, n_dof)."""
        return interface_modes(self.impacts, self.centre, self.n_dof)

    @property
    def T_u(self) -> np.ndarray:
        """Channel motion -> centre motion, (n_dof, n_sensors)."""
        return _weighted_pinv(self.R_u, self.sensor_weights)

    @property
    def T_f(self) -> np.ndarray:
        """Centre load -> impact forces is ``T_f.T``; T_f is (n_dof, n_impacts)."""
        return _weighted_pinv(self.R_f, self.impact_weights)


@dataclass(frozen=True, eq=False)
class Consistency:
    """How well measured channels follow the rigid motion of a virtual point.

    For a block ``y`` of measured channels and its rigid projection
    ``y~ = R T y``:

    * ``overall`` (n_f,): ``sum |y~|^2 / sum |y|^2`` on each line, summed
      over the channels of the point and all excitations (responses). With
      the unweighted fit ``R T`` is an orthogonal projector, so the figure
      lies in [0, 1]: 1 when the channels move exactly rigidly, falling as
      flexible motion or noise adds parts the rigid modes cannot explain.
    * ``channel`` (n_ch,): for each channel the correlation over all lines
      and excitations, ``|sum conj(y~) y|^2 / (sum |y~|^2 sum |y|^2)`` in
      [0, 1] (the FRAC of the measured against the rigid-projected FRF).
    """

    overall: np.ndarray
    channel: np.ndarray
    labels: tuple

    @property
    def mean(self) -> float:
        """Average of ``overall`` over the lines."""
        return float(np.mean(self.overall))


def _consistency(y: np.ndarray, P: np.ndarray, labels, axis: int) -> Consistency:
    """Consistency of ``y`` (n_f, a, b) under the projector ``P`` along ``axis`` (1 or 2)."""
    yp = P @ y if axis == 1 else y @ P.T
    other = 2 if axis == 1 else 1
    num = np.sum(np.abs(yp) ** 2, axis=(1, 2))
    den = np.sum(np.abs(y) ** 2, axis=(1, 2))
    overall = np.divide(num, den, out=np.ones_like(num), where=den > 0)
    cross = np.abs(np.sum(np.conj(yp) * y, axis=(0, other))) ** 2
    norms = np.sum(np.abs(yp) ** 2, axis=(0, other)) * np.sum(np.abs(y) ** 2, axis=(0, other))
    channel = np.divide(cross, norms, out=np.ones_like(cross), where=norms > 0)
    return Consistency(overall, channel, tuple(labels))


@dataclass(frozen=True, eq=False)
class VirtualPointResult:
    """FRF reduced to virtual points, with consistency per point.

    Attributes
    ----------
    frf : FRF
        Outputs: virtual point DOFs (points with sensors) followed by the
        output channels no point used; inputs likewise.
    sensor : dict name -> Consistency
    impact : dict name -> Consistency
    """

    frf: FRF
    sensor: dict
    impact: dict


def apply_virtual_points(frf: FRF, points: Sequence[VirtualPoint], keep_others: bool = True) -> VirtualPointResult:
    """Reduce sensors and impacts of a measured FRF to virtual points.

    Parameters
    ----------
    frf : FRF
        Measured FRFs with the points' sensors among its outputs and their
        impacts among its inputs (labels as given in each point).
    points : list of VirtualPoint
    keep_others : bool
        Keep channels no point uses (as they are), after the points' DOFs.

    Returns
    -------
    VirtualPointResult
    """
    T_out, out_dofs, used_out = _side_transform(frf.outputs, points, "sensors")
    T_in, in_dofs, used_in = _side_transform(frf.inputs, points, "impacts")
    if keep_others:
        T_out, out_dofs = _keep(frf.outputs, T_out, out_dofs, used_out)
        T_in, in_dofs = _keep(frf.inputs, T_in, in_dofs, used_in)
    data = transform(frf.data, T_out, T_in)
    sensor, impact = {}, {}
    for vp in points:
        if vp.sensors:
            io, so = frf.outputs.locate([c.dof for c in vp.sensors])
            y = frf.data[:, io, :] * so[None, :, None]
            sensor[vp.name] = _consistency(y, vp.R_u @ vp.T_u, [c.label for c in vp.sensors], axis=1)
        if vp.impacts:
            ii, si = frf.inputs.locate([c.dof for c in vp.impacts])
            y = frf.data[:, :, ii] * si[None, None, :]
            impact[vp.name] = _consistency(y, vp.R_f @ vp.T_f, [c.label for c in vp.impacts], axis=2)
    out = replace(frf, data=data, outputs=DofTable(out_dofs), inputs=DofTable(in_dofs), coherence=None)
    return VirtualPointResult(out, sensor, impact)


def transform(data: np.ndarray, T_out: np.ndarray, T_in: np.ndarray) -> np.ndarray:
    """``T_out @ data @ T_in.T`` at every line, rows of T that pick one channel taken as a selection.

    A kept channel (:func:`apply_virtual_points` with ``keep_others``) is a
    unit row of T: it is copied, not multiplied, and a point's rows multiply
    only the channels they use, so the cost is that of the points' channels
    and not of the whole test.

    Parameters
    ----------
    data : (n_f, n_out, n_in) array
    T_out : (m_out, n_out) array
    T_in : (m_in, n_in) array

    Returns
    -------
    (n_f, m_out, m_in) array
    """
    return _apply_rows(_apply_rows(data, T_out, 1), T_in, 2)


def _apply_rows(data: np.ndarray, T: np.ndarray, axis: int) -> np.ndarray:
    """``T`` applied along ``axis`` (1: T @ data, 2: data @ T.T) of a 3-D array."""
    nz = T != 0
    unit = (nz.sum(axis=1) == 1) & (T.max(axis=1, initial=0.0) == 1.0)
    shape = list(data.shape)
    shape[axis] = T.shape[0]
    out = np.empty(shape, np.result_type(data, T))
    pick, mult = np.flatnonzero(unit), np.flatnonzero(~unit)
    src = np.argmax(nz[pick], axis=1) if len(pick) else pick
    cols = np.flatnonzero(nz[mult].any(axis=0)) if len(mult) else mult
    Tm = T[np.ix_(mult, cols)]
    if axis == 1:
        out[:, pick, :] = data[:, src, :]
        if len(mult):
            out[:, mult, :] = Tm[None] @ data[:, cols, :]
    else:
        out[:, :, pick] = data[:, :, src]
        if len(mult):
            out[:, :, mult] = data[:, :, cols] @ Tm.T[None]
    return out


def _side_transform(table: DofTable, points, side: str):
    """Stack the points' T matrices for one side (outputs or inputs)."""
    rows, dofs, used = [], [], set()
    for vp in points:
        chans = getattr(vp, side)
        if not chans:
            continue
        try:
            idx, sign = table.locate([c.dof for c in chans])
        except DofMismatchError as exc:
            what = "outputs" if side == "sensors" else "inputs"
            raise DofMismatchError(f"virtual point {vp.name!r}: a channel is not among the FRF {what}: {exc}") from None
        if len(set(idx.tolist())) < len(idx):  # block[:, idx] = ... would keep only one of the repeats
            twice = next(i for i in idx.tolist() if idx.tolist().count(i) > 1)
            raise DofMismatchError(f"virtual point {vp.name!r} lists channel {table[twice].full_label} twice "
                                   f"among its {side}")
        clash = used.intersection(idx.tolist())
        if clash:
            raise DofMismatchError(f"virtual point {vp.name!r} reuses channel {table[min(clash)].full_label} "
                                   "already taken by another point")
        used.update(idx.tolist())
        T = vp.T_u if side == "sensors" else vp.T_f
        block = np.zeros((vp.n_dof, len(table)))
        block[:, idx] = T * sign[None, :]
        rows.append(block)
        group = vp.group or table[int(idx[0])].group
        dofs += list(vp.dofs(group))
    T = np.vstack(rows) if rows else np.zeros((0, len(table)))
    return T, dofs, used


def _keep(table: DofTable, T: np.ndarray, dofs: list, used: set):
    rest = [i for i in range(len(table)) if i not in used]
    E = np.zeros((len(rest), len(table)))
    E[np.arange(len(rest)), rest] = 1.0
    return np.vstack([T, E]), dofs + [table[i] for i in rest]
