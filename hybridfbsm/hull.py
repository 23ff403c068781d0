"""The hull stand-in: a free-free stepped, stiffened thin-walled beam model of the study's hull.

The study measured its hull (an 18.58 m, 1.85 m diameter stiffened shell:
six 2.25 m cylinders of 6 mm plate and one 5.08 m cone of 5 mm plate). This
module builds an FE stand-in for it from a TOML file
(``sample_data/hull_standin.toml``), used to make the sample "measured" data
and to test the coupling against a monolithic model.

Hull frame: z longitudinal from the stern (z = 0) to the bow (z = 18.58 m),
y vertical (up), x lateral. The model is a chain of Timoshenko beam elements
along the z axis (nodes 1..n from the stern), each element a thin-walled
tube of the local plate thickness and (for the cone) the diameter at its
middle, plus

- smeared longitudinal stiffeners: their area is added to the axial and
  bending stiffness (times an effectiveness factor) and to the mass, but not
  to the torsion constant of the closed section; the ineffective part is
  carried as non-structural mass;
- ring stiffeners at the segment joints and end bulkheads: lumped masses with
  the inertia of a ring / a disc;
- smeared equipment mass (outfitting, ballast): lumped at the nodes by
  tributary length, with a radius of gyration about the hull axis;
- a motor seat and an off-centre equipment item: lumped masses off the axis
  (they, and the shaft line below the axis, make the hull asymmetric, so a
  longitudinal force also drives lateral response);
- three bearing seats on the shaft line (hull x = 0, y = -0.25 m): nodes 91
  (stern), 92 (intermediate) and 93 (thrust) carrying the bearing-house mass
  and inertia, joined to the hull beam node at the same z by a stiff rigid-
  offset link (a 6x6 spring whose connection point is the seat centre).

Shaft frame (the propeller-shaft model): x along the shaft, from the stern
end; the relation is ``hull = R @ shaft`` with :data:`R_SHAFT_TO_HULL`, and
shaft coordinate x_s sits at hull z = ``shaft_origin_z + x_s``.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from .errors import ConfigError
from .fe.assembly import ModelBuilder
from .fe.beam import Section, circular_section
from .fe.config import ConfigReader, damping_from, read_toml
from .fe.model import Damping, FEModel

#: hull = R @ shaft (shaft x -> hull z, shaft y -> hull x, shaft z -> hull y)
R_SHAFT_TO_HULL = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])

SEAT_NODES = {"stern": 91, "intermediate": 92, "thrust": 93}


@dataclass(frozen=True)
class Station:
    """One hull beam element: from z1 to z2 with its plate and diameter."""

    z1: float
    z2: float
    diameter: float
    thickness: float
    segment: int
    n_long: int          # number of longitudinal stiffeners around the circumference

    @property
    def length(self) -> float:
        return self.z2 - self.z1


# ----------------------------------------------------------------------------- config
def load_config(config_or_path) -> dict:
    """The hull configuration as a dict (a path to a TOML file, or a dict).

    The result carries ``"_source"`` (the file path, or ``"<config>"`` for a
    dict without one), which error messages name.
    """
    if isinstance(config_or_path, dict):
        cfg = copy.deepcopy(config_or_path)
    else:
        cfg = read_toml(config_or_path)
        cfg["_source"] = str(config_or_path)
    cfg.setdefault("_source", "<config>")
    return cfg


def _reader(cfg: dict) -> ConfigReader:
    return ConfigReader(cfg, cfg.get("_source", "<config>"))


def _table(c: ConfigReader, key: str) -> dict:
    """A required top-level table such as ``[material]``."""
    t = c.data.get(key)
    if not isinstance(t, dict):
        raise c.err(key, f"the [{key}] table is required")
    return t


def _segments(c: ConfigReader) -> list[dict]:
    segs = c.data.get("segment")
    if not segs:
        raise c.err("segment", "at least one [[segment]] is required")
    return segs


def _segment_geometry(c: ConfigReader, i: int, seg: dict) -> tuple[float, float, float]:
    """Length, start and end mid-surface diameters of segment ``i`` (m)."""
    where = f"segment[{i}]."
    L = c.positive("length", seg, where)
    d = c.get("diameter", None, float, seg, where)
    d1 = c.get("d_start", d, float, seg, where)
    d2 = c.get("d_end", d, float, seg, where)
    for key, v in (("d_start", d1), ("d_end", d2)):
        if v is None or v <= 0:
            raise c.err(f"{where}{key}", f"needs 'diameter' or 'd_start'/'d_end' > 0 (m), got {v!r}")
    return L, d1, d2


def _seat_node(c: ConfigReader, i: int, seat: dict) -> int:
    """Node id of a seat: its ``node`` key, else the default of its name (:data:`SEAT_NODES`)."""
    name = c.get("name", ..., str, seat, f"seat[{i}].")
    if "node" in seat:
        return c.get("node", ..., int, seat, f"seat[{i}].")
    if name not in SEAT_NODES:
        raise c.err(f"seat[{i}].node", f"is required for a seat named {name!r} (defaults exist only for "
                    f"{', '.join(SEAT_NODES)})")
    return SEAT_NODES[name]


def _shaft_line_xy(cfg: dict) -> tuple[float, float]:
    """Hull x, y of the shaft axis (m)."""
    sl = cfg.get("shaft_line", {})
    return float(sl.get("x", 0.0)), float(sl.get("y", -0.25))


def shaft_to_hull(x_shaft, cfg: dict | None = None) -> np.ndarray:
    """Hull-frame position of a point given in shaft coordinates (m).

    The shaft origin (its stern end, on its axis) sits at hull
    ``(shaft_line.x, shaft_line.y, shaft_line.origin_z)``.
    """
    cfg = cfg or {}
    origin = np.array([*_shaft_line_xy(cfg), cfg.get("shaft_line", {}).get("origin_z", 0.5)])
    return R_SHAFT_TO_HULL @ np.asarray(x_shaft, float) + origin


# ----------------------------------------------------------------------------- geometry
def stations(cfg: dict) -> list[Station]:
    """The beam elements: each segment cut into elements, with nodes forced
    at every position in ``mesh.required_z`` and at the seats, masses and
    joints."""
    c = _reader(cfg)
    mesh = cfg.get("mesh", {})
    h = c.positive("element_length", mesh, "mesh.", default=0.45)
    min_gap = c.positive("min_gap", mesh, "mesh.", default=0.12, allow_zero=True)
    spacing = c.positive("longitudinal_spacing", _table(c, "stiffeners"), "stiffeners.")
    required = set(float(z) for z in mesh.get("required_z", []))
    for kind in ("seat", "mass"):
        for i, item in enumerate(cfg.get(kind, [])):
            required.add(c.get("z", ..., float, item, f"{kind}[{i}]."))
    out: list[Station] = []
    z0 = 0.0
    for i, seg in enumerate(_segments(c)):
        L, d1, d2 = _segment_geometry(c, i, seg)
        t = c.positive("thickness", seg, f"segment[{i}].")
        z1 = z0 + L
        n = max(1, int(round(L / h)))
        base = list(np.linspace(z0, z1, n + 1))
        req = sorted(z for z in required if z0 + 1e-9 < z < z1 - 1e-9)
        pts = [z0, z1] + req
        pts += [b for b in base[1:-1] if all(abs(b - r) >= min_gap for r in req)]
        pts = sorted(pts)
        for a, b in zip(pts[:-1], pts[1:], strict=True):
            zm = 0.5 * (a + b)
            d = d1 + (d2 - d1) * (zm - z0) / L           # stepped cone: diameter at the element middle
            n_long = max(1, int(round(np.pi * d / spacing)))
            out.append(Station(a, b, d, t, i, n_long))
        z0 = z1
    return out


def node_positions(cfg: dict) -> np.ndarray:
    """z of the hull beam nodes 1..n (m)."""
    st = stations(cfg)
    return np.array([st[0].z1] + [s.z2 for s in st])


def section(st: Station, cfg: dict) -> tuple[Section, float]:
    """Beam section of a station (shell + effective stiffeners) and its
    non-structural mass per length (ineffective stiffener part), kg/m."""
    c = _reader(cfg)
    mat = _table(c, "material")
    E, rho = c.positive("E", mat, "material."), c.positive("rho", mat, "material.")
    nu = c.get("nu", 0.3, float, mat, "material.")
    stf = _table(c, "stiffeners")
    a_st = c.positive("longitudinal_area", stf, "stiffeners.", allow_zero=True)
    eff = float(stf.get("effectiveness", 1.0))
    shear = cfg.get("beam", {}).get("shear_coefficient", "cowper")
    shear_factor = float(cfg.get("beam", {}).get("shear_factor", 1.0))
    d_out = st.diameter + st.thickness            # diameter is the plate mid-surface diameter
    d_in = st.diameter - st.thickness
    shell = circular_section(d_out, E, rho, nu, d_in=d_in, shear_coefficient=shear)
    A_st = st.n_long * a_st
    r_st = 0.5 * st.diameter - float(stf.get("longitudinal_depth", 0.0)) / 2   # centroid radius of the bars
    I_st = A_st * r_st ** 2 / 2                   # stiffeners spread evenly round the ring
    A = shell.A + eff * A_st
    I_sec = shell.Iy + eff * I_st
    k = shell.ky * shear_factor * shell.A / A     # the bars carry no shear: keep k G A of the shell only
    sec = Section(A=A, Iy=I_sec, Iz=I_sec, J=shell.J, E=E, G=shell.G, rho=rho, ky=k, kz=k, Ip=shell.Ip + eff * 2 * I_st)
    return sec, rho * (1 - eff) * A_st


# ----------------------------------------------------------------------------- lumped parts
def _ring_inertia(m, r):
    return (m * r * r / 2, m * r * r / 2, m * r * r)          # Jx, Jy (diametral), Jz (polar)


def _disc_inertia(m, r):
    return (m * r * r / 4, m * r * r / 4, m * r * r / 2)


def lumped_parts(cfg: dict) -> list[dict]:
    """Every lumped item: ``{name, kind, z, mass, inertia, offset, node}``.

    ``node`` is ``"beam"`` (the hull beam node at ``z``) or a seat node id.
    """
    st = stations(cfg)
    zs = node_positions(cfg)
    mat = cfg["material"]
    rho = float(mat["rho"])
    parts: list[dict] = []
    # ring stiffeners at the segment joints (and ends when asked)
    rings = cfg["stiffeners"]
    ring_area = float(rings.get("ring_area", 0.0))
    if ring_area > 0:
        ends = np.cumsum([0.0] + [float(s["length"]) for s in cfg["segment"]])
        where = ends if rings.get("rings_at_ends", False) else ends[1:-1]
        for z in where:
            d = diameter_at(cfg, z)
            r = 0.5 * d - float(rings.get("ring_depth", 0.0)) / 2
            m = rho * ring_area * 2 * np.pi * r
            parts.append(dict(name=f"ring z={z:.2f}", kind="ring", z=float(z), mass=m,
                              inertia=_ring_inertia(m, r), offset=(0.0, 0.0, 0.0), node="beam"))
    # bulkheads
    for b in cfg.get("bulkhead", []):
        z = float(b["z"])
        r = 0.5 * diameter_at(cfg, z)
        m = float(b.get("mass", rho * float(b.get("thickness", 0.0)) * np.pi * r * r))
        parts.append(dict(name=b.get("name", f"bulkhead z={z:.2f}"), kind="bulkhead", z=z, mass=m,
                          inertia=_disc_inertia(m, r), offset=(0.0, 0.0, 0.0), node="beam"))
    # smeared equipment + ineffective stiffener mass, lumped by tributary length
    eq = cfg.get("equipment", {})
    mu = float(eq.get("mass_per_length", 0.0))
    rg = float(eq.get("radius_of_gyration", 0.0))
    trib = np.zeros(len(zs))
    extra = np.zeros(len(zs))
    extra_r2 = np.zeros(len(zs))
    for i, s in enumerate(st):
        _, ns = section(s, cfg)
        for j in (i, i + 1):
            trib[j] += s.length / 2
            extra[j] += ns * s.length / 2
            extra_r2[j] += ns * s.length / 2 * (0.5 * s.diameter) ** 2
    for j, z in enumerate(zs):
        m = mu * trib[j]
        if m > 0:
            parts.append(dict(name=f"equipment node {j + 1}", kind="equipment", z=float(z), mass=m,
                              inertia=(m * rg * rg / 2, m * rg * rg / 2, m * rg * rg), offset=(0.0, 0.0, 0.0),
                              node="beam"))
        if extra[j] > 0:
            r2 = extra_r2[j] / extra[j]
            parts.append(dict(name=f"stiffeners (non-structural) node {j + 1}", kind="stiffener", z=float(z),
                              mass=extra[j], inertia=(extra[j] * r2 / 2, extra[j] * r2 / 2, extra[j] * r2),
                              offset=(0.0, 0.0, 0.0), node="beam"))
    # named masses (motor seat, off-centre items)
    for m in cfg.get("mass", []):
        parts.append(dict(name=m["name"], kind="mass", z=float(m["z"]), mass=float(m["mass"]),
                          inertia=tuple(float(v) for v in m.get("inertia", (0.0, 0.0, 0.0))),
                          offset=tuple(float(v) for v in m.get("offset", (0.0, 0.0, 0.0))), node="beam"))
    # bearing houses on the seats
    c = _reader(cfg)
    for i, s in enumerate(cfg.get("seat", [])):
        parts.append(dict(name=f"{s['name']} bearing house", kind="bearing_house", z=float(s["z"]),
                          mass=c.positive("mass", s, f"seat[{i}].", allow_zero=True),
                          inertia=tuple(float(v) for v in s.get("inertia", (0, 0, 0))),
                          offset=(0.0, 0.0, 0.0), node=_seat_node(c, i, s)))
    return parts


def diameter_at(cfg: dict, z: float) -> float:
    """Mid-surface diameter of the hull profile at ``z`` (the larger one at a joint), m."""
    c = _reader(cfg)
    z0, best = 0.0, None
    for i, seg in enumerate(_segments(c)):
        L, d1, d2 = _segment_geometry(c, i, seg)
        if z0 - 1e-9 <= z <= z0 + L + 1e-9:
            d = d1 + (d2 - d1) * min(max((z - z0) / L, 0.0), 1.0)
            best = d if best is None else max(best, d)
        z0 += L
    if best is None:
        raise ConfigError(f"{c.source}: z = {z} m is outside the hull (0..{z0:g} m)")
    return best


def mass_budget(config_or_path) -> dict[str, float]:
    """Mass of each kind of part (kg): shell+effective stiffeners (beam), rings,
    bulkheads, equipment, non-structural stiffener part, named masses, bearing
    houses; and ``"total"``."""
    cfg = load_config(config_or_path)
    out = {"beam": 0.0}
    for s in stations(cfg):
        sec, _ = section(s, cfg)
        out["beam"] += sec.rho * sec.A * s.length
    for p in lumped_parts(cfg):
        out[p["kind"]] = out.get(p["kind"], 0.0) + p["mass"]
    out["total"] = sum(out.values())
    return out


# ----------------------------------------------------------------------------- build
def build(config_or_path, damping: Damping | None = None) -> FEModel:
    """Free-free FE model of the hull stand-in.

    Parameters
    ----------
    config_or_path : str, Path or dict
        The TOML configuration (the repository's ``sample_data/hull_standin.toml``
        is one; an installed package carries no configuration, so there is no default).
    damping : Damping, optional
        Overrides the ``[damping]`` table of the configuration.

    Returns
    -------
    FEModel
        Hull frame (z longitudinal, y up); DOF group from ``[model] group``;
        beam nodes 1..n from the stern, seat nodes 91/92/93; names in
        ``model.named_nodes`` (``stern_end``, ``bow_end``, ``stern_seat``,
        ``intermediate_seat``, ``thrust_seat``, ``stern_beam`` ...). The
        configuration and parts are kept in ``model.config`` and
        ``model.parts``.
    """
    cfg = load_config(config_or_path)
    c = _reader(cfg)
    st = stations(cfg)
    zs = node_positions(cfg)
    seats = cfg.get("seat", [])
    seat_ids = [_seat_node(c, i, s) for i, s in enumerate(seats)]
    if seat_ids and len(zs) >= min(seat_ids):
        raise ConfigError(f"{c.source}: the hull mesh has {len(zs)} beam nodes, which would collide with the "
                          f"seat node {min(seat_ids)}: use a longer [mesh] element_length or other seat node ids")
    asm = ModelBuilder(axial_axis=2)
    names = {1: "stern_end", len(zs): "bow_end"}
    for j, z in enumerate(zs):
        asm.add_node(j + 1, (0.0, 0.0, z), names.get(j + 1))
    for i, s in enumerate(st):
        sec, _ = section(s, cfg)
        asm.add_beam(i + 1, i + 2, sec, ref=(0.0, 1.0, 0.0), name=f"hull beam {i + 1} (segment {s.segment + 1})")

    def beam_node(z):
        j = int(np.argmin(np.abs(zs - z)))
        if abs(zs[j] - z) > 1e-6:
            raise ConfigError(f"{c.source}: no hull beam node at z = {z:g} m (nearest {zs[j]:g})")
        return j + 1

    named = {}
    link = cfg.get("seat_link", {})
    k_lin = float(link.get("translation", 1e12))
    k_rot = float(link.get("rotation", 1e12))
    x_axis, y_axis = _shaft_line_xy(cfg)
    for nid, s in zip(seat_ids, seats, strict=True):
        z = float(s["z"])
        xyz = np.array([x_axis, y_axis, z])
        asm.add_node(nid, xyz, f"{s['name']}_seat")
        bn = beam_node(z)
        named[f"{s['name']}_beam"] = bn
        asm.add_spring(nid, bn, stiffness=[k_lin] * 3 + [k_rot] * 3, offset_b=xyz - np.array([0, 0, z]),
                       name=f"{s['name']} seat link", category="seat_link")
    parts = lumped_parts(cfg)
    for p in parts:
        node = beam_node(p["z"]) if p["node"] == "beam" else p["node"]
        off = p["offset"] if np.any(p["offset"]) else None
        asm.add_mass(node, p["mass"], p["inertia"], offset=off, name=p["name"])
    if damping is None:
        damping = damping_from(c, kind="modal", ratio=0.01)
    group = cfg.get("model", {}).get("group", "hull")
    model = asm.build(group=group, damping=damping, named_nodes=named, name=cfg.get("model", {}).get("name", "hull"))
    model.config = cfg
    model.parts = parts
    return model


def classify_modes(model: FEModel, n: int = 20, fmax: float | None = None) -> list[dict]:
    """Flexible modes with their dominant strain-energy family.

    Returns a list of ``{"freq_hz", "family", "fractions"}`` where family is
    bending / torsion / axial (longitudinal), for modes above 0 Hz.
    """
    e = model.eigen()
    sel = np.flatnonzero(e.freq_hz > 0)
    if fmax is not None:
        sel = sel[e.freq_hz[sel] <= fmax]
    sel = sel[:n]
    fr = model.energy_fractions(e.shapes[:, sel])
    out = []
    for k, m in enumerate(sel):
        fam = {c: float(fr[c][k]) for c in ("bending", "torsion", "axial") if c in fr}
        out.append({"freq_hz": float(e.freq_hz[m]), "family": max(fam, key=fam.get), "fractions": fam})
    return out


def table5_pairs(model: FEModel) -> dict[str, float]:
    """Model frequencies of the first two bending, first torsion and first
    longitudinal modes (Hz), keyed like table 5's tags a, b, c, e."""
    modes = classify_modes(model, n=40)
    bend = []
    for m in modes:
        if m["family"] == "bending":
            # each bending order appears twice (x-z and y-z planes, nearly equal): keep distinct orders
            if not bend or m["freq_hz"] > bend[-1] * 1.08:
                bend.append(m["freq_hz"])
    tors = [m["freq_hz"] for m in modes if m["family"] == "torsion"]
    axial = [m["freq_hz"] for m in modes if m["family"] == "axial"]
    return {"a": bend[0], "b": bend[1], "c": tors[0], "e": axial[0], "d": bend[2] if len(bend) > 2 else np.nan,
            "f": axial[1] if len(axial) > 1 else np.nan}
