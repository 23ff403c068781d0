"""The truth behind the sample data: a richer model than the prediction uses.

The prediction couples the *measured* hull to the *modelled* shaft with
nominal, undamped bearings. The truth that the "tests" measure adds what a
real structure and a real test have (sizes in ``docs/sample_data.md``):

- a flexible seat structure at each bearing seat: the sensors and impact
  points sit on nodes of a small frame of steel bars around the seat centre
  (the bearing point), not on rigid links;
- accelerometer masses at the true sensor positions (different sensors, so
  different masses, in the hull test and in the assembly test);
- structural (hysteretic) damping: hull, shaft and seat loss factors, and a
  loss factor in every bearing direction (joint damping);
- bearing stiffnesses off their nominal values, per bearing and direction.

The model is assembled from the public FE layer (element and connector
matrices of :mod:`hybridfbsm.fe`, the hull and shaft models' M and K) into
plain sparse matrices, and its FRFs are computed by a direct sparse solve of
the full model at every line, so every mode (in band and far above it) is in.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from hybridfbsm import hull, shaftline
from hybridfbsm.dofs import Dof
from hybridfbsm.fe.beam import beam_global, circular_section
from hybridfbsm.fe.lumped import offset_transform, point_mass

# seat structure: every seat sensor and impact point is a node joined to the seat centre (spoke) and to its
# nearest neighbours by steel tubes; each point node carries a share of the housing mass
SEAT = {"bar_diameter_m": 0.065, "bar_inner_diameter_m": 0.050, "neighbours": 2, "point_mass_kg": 0.4,
        "E_pa": 2.06e11, "rho_kg_m3": 7850.0, "nu": 0.3}
# structural damping of the truth (the prediction's shaft model has 1 % modal viscous damping instead)
LOSS = {"hull": 0.03, "shaft": 0.02, "seat": 0.004}
# the test's bearings: nominal stiffness (propeller_shaft.toml) x factor, complex with the loss factor
BEARINGS = {
    "stern_bearing": {"Y": {"factor": 1.08, "loss": 0.03}, "Z": {"factor": 1.13, "loss": 0.03}},
    "intermediate_bearing": {"Y": {"factor": 0.94, "loss": 0.04}, "Z": {"factor": 0.90, "loss": 0.04}},
    "thrust_bearing": {"X": {"factor": 1.05, "loss": 0.02}, "Y": {"factor": 1.10, "loss": 0.03},
                       "Z": {"factor": 0.96, "loss": 0.03}},
}
SEAT_OF_BEARING = {"stern_bearing": 91, "intermediate_bearing": 92, "thrust_bearing": 93}
_AXES = ("X", "Y", "Z", "RX", "RY", "RZ")


@dataclass
class TruthModel:
    """Sparse M and complex K of the truth, with its DOF order and node positions.

    ``keys`` lists ``(group, node, axis)`` per DOF; ``xyz[(group, node)]``
    is a node's position in its group's frame (hull or shaft), m.
    """

    M: sp.csc_matrix
    K: sp.csc_matrix
    keys: list
    xyz: dict
    info: dict = field(default_factory=dict)

    @property
    def n_dof(self) -> int:
        """Number of DOFs."""
        return len(self.keys)

    def index(self, group: str, node: int, axes=range(6)) -> np.ndarray:
        """Positions of a node's DOFs (``axes``) in the model's order."""
        lookup = self._lookup()
        return np.array([lookup[(group, int(node), a)] for a in axes], dtype=int)

    def has(self, group: str, node: int, axis: int) -> bool:
        """True when the model holds that DOF."""
        return (group, int(node), axis) in self._lookup()

    def _lookup(self):
        if "_lookup" not in self.info:
            self.info["_lookup"] = {k: i for i, k in enumerate(self.keys)}
        return self.info["_lookup"]

    def point_row(self, group: str, node: int, point, direction) -> np.ndarray:
        """Row giving the motion of ``point`` along unit ``direction``, rigidly offset from ``node``.

        A node without rotational DOFs gives the node's translation.
        """
        row = np.zeros(self.n_dof)
        e = np.asarray(direction, float)
        if self.has(group, node, 3):
            T = offset_transform(np.asarray(point, float) - np.asarray(self.xyz[(group, node)], float))
            row[self.index(group, node)] = e @ T[:3]
        else:
            row[self.index(group, node, range(3))] = e
        return row


class _Builder:
    """Collects DOFs and COO triplets of M and K."""

    def __init__(self):
        self.keys, self.lookup, self.xyz = [], {}, {}
        self.r, self.c, self.m, self.k = [], [], [], []

    def node(self, group, node, xyz, n_axes=6):
        self.xyz[(group, int(node))] = np.asarray(xyz, float)
        for a in range(n_axes):
            key = (group, int(node), a)
            if key not in self.lookup:
                self.lookup[key] = len(self.keys)
                self.keys.append(key)

    def block(self, idx, M=None, K=None):
        idx = np.asarray(idx)
        rr, cc = np.meshgrid(idx, idx, indexing="ij")
        zero = np.zeros((len(idx), len(idx)))
        self.r.append(rr.ravel())
        self.c.append(cc.ravel())
        self.m.append((zero if M is None else np.asarray(M)).ravel())
        self.k.append((zero if K is None else np.asarray(K)).ravel().astype(complex))

    def idx(self, group, node, axes=range(6)):
        return [self.lookup[(group, int(node), a)] for a in axes]

    def fe_model(self, model, loss):
        """A whole FE model (its DOFs, M and K times 1 + i loss)."""
        for d in model.dofs:
            key = (model.group, d.node, d.axis)
            if key not in self.lookup:
                self.lookup[key] = len(self.keys)
                self.keys.append(key)
        for n, p in model.nodes.items():
            self.xyz[(model.group, int(n))] = np.asarray(p, float)
        where = np.array([self.lookup[(model.group, d.node, d.axis)] for d in model.dofs])
        M, K = model.M.tocoo(), model.K.tocoo()
        for A, mv, kv in ((M, M.data, np.zeros(M.nnz, complex)), (K, np.zeros(K.nnz), K.data * (1 + 1j * loss))):
            self.r.append(where[A.row])
            self.c.append(where[A.col])
            self.m.append(mv)
            self.k.append(kv)

    def build(self, info) -> TruthModel:
        n = len(self.keys)
        r, c = np.concatenate(self.r), np.concatenate(self.c)
        M = sp.coo_matrix((np.concatenate(self.m).real, (r, c)), shape=(n, n)).tocsc()
        K = sp.coo_matrix((np.concatenate(self.k), (r, c)), shape=(n, n)).tocsc()
        return TruthModel(M, K, list(self.keys), dict(self.xyz), info)


def seat_edges(points: dict, neighbours: int) -> list[tuple[int, int]]:
    """Bars between each seat point and its ``neighbours`` nearest other points (each pair once)."""
    ids = sorted(points)
    edges = set()
    for a in ids:
        d = sorted((np.linalg.norm(np.asarray(points[a]) - np.asarray(points[b])), b) for b in ids if b != a)
        for _, b in d[:neighbours]:
            edges.add((min(a, b), max(a, b)))
    return sorted(edges)


def _bar(b: _Builder, group, n1, n2, section, loss):
    x1, x2 = b.xyz[(group, n1)], b.xyz[(group, n2)]
    ex = (x2 - x1) / np.linalg.norm(x2 - x1)
    ref = np.array([0.0, 1.0, 0.0]) if abs(ex[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    M, K, _ = beam_global(x1, x2, section, ref=ref)
    b.block(b.idx(group, n1) + b.idx(group, n2), M, K * (1 + 1j * loss))


def add_seats(b: _Builder, group: str, seat_points: dict, seat=SEAT, loss=LOSS["seat"]) -> dict:
    """Seat frames: ``seat_points[centre] = {point node: xyz}``; returns the bars per seat."""
    sec = circular_section(seat["bar_diameter_m"], seat["E_pa"], seat["rho_kg_m3"], seat["nu"],
                           d_in=seat["bar_inner_diameter_m"])
    bars = {}
    for centre, pts in seat_points.items():
        for n, p in pts.items():
            b.node(group, n, p)
            b.block(b.idx(group, n), point_mass(seat["point_mass_kg"]))
        edges = [(centre, n) for n in sorted(pts)] + seat_edges(pts, seat["neighbours"])
        for n1, n2 in edges:
            _bar(b, group, n1, n2, sec, loss)
        length = sum(np.linalg.norm(b.xyz[(group, n1)] - b.xyz[(group, n2)]) for n1, n2 in edges)
        bars[int(centre)] = {"bars": [list(e) for e in edges], "bar_length_m": round(float(length), 4),
                             "mass_kg": round(float(length * sec.A * seat["rho_kg_m3"]
                                                    + len(pts) * seat["point_mass_kg"]), 3)}
    return bars


def add_sensor_masses(b: _Builder, sensors: list[dict]):
    """Accelerometer point masses at their true positions (``group, attach, position, mass_kg``)."""
    for s in sensors:
        key = (s["group"], int(s["attach"]))
        if (s["group"], int(s["attach"]), 3) in b.lookup:
            Mb = point_mass(s["mass_kg"], offset=np.asarray(s["position"]) - b.xyz[key])
            b.block(b.idx(*key), Mb)
        else:
            b.block(b.idx(*key, axes=range(3)), s["mass_kg"] * np.eye(3))


def add_bearings(b: _Builder, hull_model, shaft_model, bearings=BEARINGS) -> list[dict]:
    """Complex bearing springs between the shaft bearing nodes and the seat centres.

    A bearing along shaft axis a joins shaft DOF a to the seat centre's
    motion along ``R[:, a]`` (hull = R @ shaft).
    """
    R6 = np.kron(np.eye(2), hull.R_SHAFT_TO_HULL)
    info = []
    for con in shaftline.connectors(shaft_model.config):
        seat = SEAT_OF_BEARING[con.name]
        Ts = offset_transform(np.asarray(con.offset, float))
        node = con.node[0].node
        K = np.asarray(con.stiffness)
        idx = b.idx(shaft_model.group, node) + b.idx(hull_model.group, seat)
        used = []
        for dname in con.directions:
            a = _AXES.index(dname)
            k = float(K[a, a].real)
            spec = bearings[con.name][dname]
            kc = spec["factor"] * k * (1 + 1j * spec["loss"])
            v = np.concatenate([Ts[a], -R6[:, a]])
            b.block(idx, None, kc * np.outer(v, v))
            used.append({"direction_shaft": dname, "nominal": k, "factor": spec["factor"],
                         "loss_factor": spec["loss"], "used": spec["factor"] * k})
        info.append({"bearing": con.name, "shaft_node": node, "hull_seat_node": seat,
                     "position_shaft": np.asarray(con.position, float).tolist(),
                     "position_hull": hull.shaft_to_hull(con.position, hull_model.config).tolist(),
                     "stiffness": used})
    return info


def build_truth(hull_model, seat_points: dict, sensors: list[dict], shaft_model=None, bearings=BEARINGS,
                seat=SEAT, loss=LOSS) -> TruthModel:
    """The truth model of one test.

    Parameters
    ----------
    hull_model : FEModel
        ``hull.build(...)``; its K gets the hull loss factor.
    seat_points : dict
        ``{seat centre node: {point node: xyz (hull frame, m)}}``.
    sensors : list of dict
        Accelerometers mounted in this test (``group``, ``attach``,
        ``position``, ``mass_kg``).
    shaft_model : FEModel, optional
        The free shaft (assembly test); joined by the bearings.
    """
    b = _Builder()
    b.fe_model(hull_model, loss["hull"])
    bars = add_seats(b, hull_model.group, seat_points, seat, loss["seat"])
    info = {"seat_bars": bars}
    if shaft_model is not None:
        b.fe_model(shaft_model, loss["shaft"])
        info["connectors"] = add_bearings(b, hull_model, shaft_model, bearings)
    add_sensor_masses(b, sensors)
    return b.build(info)


def accelerance(model: TruthModel, S_out: np.ndarray, S_in: np.ndarray, freq, sigma: float = 0.0) -> np.ndarray:
    """Accelerance (SI) by a direct sparse solve of the full model at every line.

    ``sigma`` (1/s) evaluates the transfer function at ``s = i w + sigma``:
    this is exactly the FRF of an exponentially windowed impulse response
    ``h(t) exp(-sigma t)`` (the window model, docs/sample_data.md); with
    ``sigma > 0`` the 0 Hz line of a free-free model is finite.
    """
    B = np.asarray(S_in, float).T.astype(complex)
    So = np.asarray(S_out, float)
    out = np.empty((len(freq), So.shape[0], B.shape[1]), complex)
    for k, f in enumerate(np.asarray(freq, float)):
        s = 2j * np.pi * f + sigma
        lu = spla.splu((model.K + (s * s) * model.M).tocsc())
        # one column at a time: SuperLU's multi-column solve is ~30x slower here (scipy 1.x)
        X = np.column_stack([lu.solve(np.ascontiguousarray(B[:, j])) for j in range(B.shape[1])])
        out[k] = (s * s) * (So @ X)
    return out


def undamped_modes(model: TruthModel, f_rigid_hz: float = 0.05):
    """All undamped modes of the truth (dense), with the loss-factor damping ratio of each.

    Returns ``(lam, phi, zeta)``: ``lam = wn^2`` (0 for mechanisms below
    ``f_rigid_hz``), mass-normalised shapes, ``zeta = phi^T Im(K) phi / (2 wn^2)``.
    """
    import scipy.linalg as sla

    M, K = model.M.toarray(), model.K.toarray()
    lam, phi = sla.eigh(K.real, M)
    rigid = lam < (2 * np.pi * f_rigid_hz) ** 2
    lam = np.where(rigid, 0.0, lam)
    kim = np.einsum("ij,ik,kj->j", phi, K.imag, phi)
    zeta = np.divide(kim, 2 * lam, out=np.zeros_like(lam), where=lam > 0)
    return lam, phi, zeta


def dof(group: str, node: int, axis: int) -> Dof:
    """Convenience: a positive DOF."""
    return Dof(int(node), axis, 1, group)
