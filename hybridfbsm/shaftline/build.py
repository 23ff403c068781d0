"""Shaft model from a configuration: mesh, propeller, motor, bearings; FRFs of the model."""
from __future__ import annotations

from collections.abc import Iterable
from functools import partial
from pathlib import Path
from typing import Literal

import numpy as np

from ..coupling.bearing import BearingSpec
from ..dofs import AXES, Dof, DofLike
from ..errors import ConfigError
from ..fe import beam as _beam
from ..fe import lumped as _lumped
from ..fe.assembly import ModelBuilder
from ..fe.config import ConfigReader, damping_from
from ..fe.model import FEModel
from ..frf import FRF, KINDS
from .config import GROUP, _as_config, _dir6, _layout, _matrix6, bearing_position


def _mesh(cfg: dict, pts: dict[str, float]) -> np.ndarray:
    """Node x positions: every key point is a node; spans share the elements."""
    c = ConfigReader(cfg, cfg["_source"])
    sh = cfg["shaft"]
    keys = set(np.round(list(pts.values()), 12))
    for i, seg in enumerate(sh.get("segment", [])):
        for k in ("from", "to"):
            keys.add(round(c.get(k, ..., float, seg, f"shaft.segment[{i}]."), 12))
    keys = np.array(sorted(keys))
    spans = np.diff(keys)
    spans_ok = spans > 1e-9
    keys = np.concatenate([[keys[0]], keys[1:][spans_ok]])
    spans = np.diff(keys)
    if "max_element_length" in sh:
        h = c.positive("max_element_length", sh, "shaft.")
        counts = np.maximum(1, np.ceil(spans / h - 1e-9)).astype(int)
    else:
        n = c.get("n_elements", 17, int, sh, "shaft.")
        if n < len(spans):
            raise c.err("shaft.n_elements", f"{n} elements cannot cover {len(spans)} spans between key points")
        ideal = n * spans / spans.sum()
        counts = np.maximum(1, np.floor(ideal)).astype(int)
        while counts.sum() < n:   # largest remainder
            counts[np.argmax(ideal - counts)] += 1
        while counts.sum() > n:
            j = np.argmax(np.where(counts > 1, counts - ideal, -np.inf))
            counts[j] -= 1
    xs = [keys[0]]
    for a, b, m in zip(keys[:-1], keys[1:], counts, strict=True):
        xs.extend(np.linspace(a, b, m + 1)[1:])
    return np.array(xs)


def _section_at(cfg: dict, xm: float) -> _beam.Section:
    c = ConfigReader(cfg, cfg["_source"])
    sh = cfg["shaft"]
    d, di = sh["diameter"], c.get("inner_diameter", 0.0, float, sh, "shaft.")
    where = "shaft"
    for i, seg in enumerate(sh.get("segment", [])):
        if seg["from"] <= xm <= seg["to"]:
            d = c.positive("diameter", seg, f"shaft.segment[{i}].")
            di = c.get("inner_diameter", 0.0, float, seg, f"shaft.segment[{i}].")
            where = f"shaft.segment[{i}]"
    if not (0 <= di < d):
        raise c.err(f"{where}.inner_diameter", f"is {di:g} m; expected 0 <= inner_diameter < diameter = {d:g} m")
    kappa = sh.get("shear_coefficient", "cowper")
    if not (kappa == "cowper" or (isinstance(kappa, (int, float)) and 0 < kappa <= 1)):
        raise c.err("shaft.shear_coefficient", f"must be 'cowper' or a number in (0, 1], got {kappa!r}")
    return _beam.circular_section(d, sh["youngs_modulus"], sh["density"], sh.get("poisson_ratio", 0.3), di, kappa)


# ---------------------------------------------------------------------------- propeller
def blade_array(cfg: dict):
    """The :class:`~hybridfbsm.fe.blade.BladeArray` of a harmonic propeller."""
    from ..fe.blade import BladeArray, blade_from_table3

    c = ConfigReader(cfg, cfg["_source"])
    p = cfg["propeller"]
    n_el = c.get("n_elements", 10, int, p, "propeller.")
    n_blades = c.get("n_blades", ..., int, p, "propeller.")
    if n_blades < 2:
        raise c.err("propeller.n_blades", f"must be an integer >= 2 (blades of the propeller), got {n_blades!r}")
    if n_el < 1:
        raise c.err("propeller.n_elements", f"must be an integer >= 1 (elements per blade), got {n_el!r}")
    if c.positive("hub_radius", p, "propeller.") >= c.positive("tip_radius", p, "propeller."):
        raise c.err("propeller.hub_radius", f"must be below tip_radius ({p['tip_radius']!r} m), got "
                    f"{p['hub_radius']!r} m")
    sec = blade_from_table3(n_elements=n_el, radius=c.positive("tip_radius", p, "propeller."),
                            thickness_scale=c.positive("thickness_scale", p, "propeller."),
                            rho=c.positive("density", p, "propeller."),
                            E=c.positive("youngs_modulus", p, "propeller."),
                            pitch=c.positive("pitch", p, "propeller."),
                            r_hub=c.positive("hub_radius", p, "propeller."),
                            nu=c.get("poisson_ratio", 0.3, float, p, "propeller."))
    torsion = c.get("torsion", True, None, p, "propeller.")
    if not isinstance(torsion, bool):
        raise c.err("propeller.torsion", f"must be true or false, got {torsion!r}")
    return BladeArray(n_blades, sec, n_el, torsion=torsion)


def propeller_split(cfg: dict) -> dict:
    """Whole-propeller values, the blades' own share and the lumped hub remainder."""
    c = ConfigReader(cfg, cfg["_source"])
    p = cfg["propeller"]
    m = c.positive("mass", p, "propeller.")
    J = c.get("inertia", ..., "vec3", p, "propeller.")
    how = c.get("diametral_inertia", "mean", str, p, "propeller.")
    if how not in ("mean", "as_printed"):
        raise c.err("propeller.diametral_inertia", f"must be 'mean' or 'as_printed', got {how!r}")
    Jy, Jz = (float(J[1]), float(J[2])) if how == "as_printed" else (float(J[1] + J[2]) / 2,) * 2
    out = {"whole": {"mass": m, "Jx": float(J[0]), "Jy": Jy, "Jz": Jz}}
    if c.get("model", "rigid", str, p, "propeller.") == "rigid":
        out["blades"] = {"mass": 0.0, "Jx": 0.0, "Jd": 0.0}
        out["hub"] = dict(out["whole"])
        return out
    arr = blade_array(cfg)
    N = arr.n_blades
    mb = N * arr.blade_mass()
    jx, jd = arr.polar_moment(), arr.diametral_moment()
    out["blades"] = {"mass": mb, "Jx": jx, "Jd": jd, "one_blade_mass": arr.blade_mass()}
    hub = {"mass": m - mb, "Jx": float(J[0]) - jx, "Jy": Jy - jd, "Jz": Jz - jd}
    for k, v in hub.items():
        if v <= 0:
            raise c.err("propeller.mass" if k == "mass" else "propeller.inertia",
                        f"the blades alone ({out['blades']}) exceed the whole-propeller value: hub {k} = {v:.4g}")
    out["hub"] = hub
    return out


# ---------------------------------------------------------------------------- build
def _shaft_nodes(cfg):
    pts = _layout(cfg)
    xs = _mesh(cfg, pts)
    node_of = {}
    for name, x in pts.items():
        i = int(np.argmin(np.abs(xs - x)))
        node_of[name] = i + 1
    return pts, xs, node_of


def _node_ref(c: ConfigReader, at, node_of: dict, xs: np.ndarray, key: str) -> int:
    if isinstance(at, str):
        if at not in node_of:
            raise c.err(key, f"names no layout point; known: {', '.join(sorted(node_of))}")
        return node_of[at]
    if isinstance(at, (int, float)) and not isinstance(at, bool):
        i = int(np.argmin(np.abs(xs - at)))
        if abs(xs[i] - at) > 1e-6:
            raise c.err(key, f"x = {at:g} m is not a node (nearest {xs[i]:g} m); name it in [layout.points]")
        return i + 1
    raise c.err(key, f"must be a layout point name or an x position in m, got {at!r}")


def build(config_or_path, bearings: Literal["grounded", "free"] = "grounded",
          speed_rpm: float | None = None) -> FEModel:
    """Build the propeller-shaft FE model.

    Parameters
    ----------
    config_or_path : dict or path
        A configuration (from :func:`load_config`) or its TOML file.
    bearings : {"grounded", "free"}
        ``"grounded"``: the bearings are springs to ground (the stand-alone
        subsystem of the study). ``"free"``: no bearing springs, for
        coupling through :func:`connectors` (the motor keeps its mounts
        unless ``motor.mount = "connector"``).
    speed_rpm : float, optional
        Shaft speed (rpm, >= 0; default the configuration's ``[shaft]
        speed_rpm``, else standstill). The shaft, the lumped rigid bodies
        and the propeller spin at it: the model gets the gyroscopic matrix
        ``G`` (per rad/s) and ``spin`` (rad/s), harmonic blades their spin
        stiffening (docs/shaft_model.md, "The shaft line at speed"); bearings
        tabulated against speed (``table``, see :mod:`.bearing_table`) are
        taken at it. A bearing tabulated against frequency cannot be
        grounded in an FE model (its stiffness changes per line): couple it
        instead.

    Returns
    -------
    FEModel
        DOFs of group ``"shaft"``; ``named_nodes`` maps names (propeller,
        stern_bearing, intermediate_bearing, rigid_coupling, thrust_bearing,
        driven_coupling, shaft_end, motor, ...) to node ids; ``config`` and
        ``propeller`` (the mass split) are attached.
    """
    if bearings not in ("grounded", "free"):
        raise ConfigError(f"bearings must be 'grounded' or 'free', got {bearings!r}")
    cfg = _as_config(config_or_path)
    speed_rpm = shaft_speed(cfg, speed_rpm)
    spin = 0.0 if speed_rpm is None else 2 * np.pi * speed_rpm / 60.0
    model = _assemble(cfg, bearings, speed_rpm, spin)
    if spin:
        # modal damping is the structure's: the modes of the model without its spin terms (at standstill
        # unless a bearing is tabulated against speed), not those of the spinning model
        try:
            model.modal_C = _assemble(cfg, bearings, speed_rpm, 0.0).modal_damping_matrix()
        except ConfigError:
            pass  # massless DOFs: no modal damping matrix; a direct solve of the model says so
    return model


def _assemble(cfg: dict, bearings: str, speed_rpm: float | None, spin: float) -> FEModel:
    """:func:`build` with the propeller spinning at ``spin`` rad/s and the bearings' tables read at ``speed_rpm``."""
    c = ConfigReader(cfg, cfg["_source"])
    pts, xs, node_of = _shaft_nodes(cfg)
    asm = ModelBuilder(axial_axis=0)
    for i, x in enumerate(xs):
        asm.add_node(i + 1, (x, 0.0, 0.0))
    for i in range(len(xs) - 1):
        asm.add_beam(i + 1, i + 2, _section_at(cfg, 0.5 * (xs[i] + xs[i + 1])), name=f"shaft {i + 1}-{i + 2}")
    named = dict(node_of)
    n_shaft = len(xs)
    extra = 100 * (n_shaft // 100 + 1)       # motor and off-axis points: 100, 101, ...
    _add_lumped(c, asm, node_of, xs, named)
    prop_info = None
    if "propeller" in cfg:
        prop_info, extra = _add_propeller(c, asm, node_of, xs, named, extra, spin)
    if "motor" in cfg:
        _add_motor(c, asm, node_of, xs, named, extra, pts, bearings)
    grounded = _bearings(cfg, node_of, xs, speed_rpm) if bearings == "grounded" else []
    if bearings == "grounded":
        for b in grounded:
            if callable(b["K"]):
                raise c.err(f"bearing.{b['name']}.table", "is tabulated against frequency; a grounded FE model "
                            "needs constant matrices (couple the free shaft through connectors())")
            asm.add_spring(b["node"], None, b["K"], b["C"], offset_a=b["offset"], name=b["name"])

    damping = damping_from(c)
    title = cfg.get("model", {}).get("name", Path(cfg["_source"]).stem)
    group = cfg.get("model", {}).get("group", GROUP)
    model = asm.build(group=group, damping=damping, named_nodes=named, name=f"{title} ({bearings} bearings)")
    _add_skew_parts(model, grounded)
    model.spin = spin
    model.config = cfg
    model.propeller = prop_info
    model.layout = pts
    model.shaft_nodes = list(range(1, n_shaft + 1))
    return model


def _add_skew_parts(model: FEModel, grounded: list):
    """Add the non-symmetric part of grounded bearings' K and C (the FE assembly keeps the symmetric part only).

    Oil-film journal bearings have cross-coupled terms with ``k_yz != k_zy``;
    :class:`~hybridfbsm.fe.ModelBuilder` symmetrises its matrices, so the
    skew part ``(A - A^T) / 2`` of each grounded bearing (through its rigid
    offset) is added to the built matrices here. Such a model has no real
    modes: ``FEModel.frf`` ("auto") takes the state-space or direct solve
    and ``FEModel.complex_modes`` gives its modes (issue 19 item 2).
    """
    import scipy.sparse as sp

    for b in grounded:
        T = _lumped.offset_transform(b["offset"]) if b["offset"] is not None else np.eye(6)
        parts = {"K": (T.T @ b["K"].real @ T), "H": (T.T @ b["K"].imag @ T),
                 "C": None if b["C"] is None else T.T @ b["C"] @ T}
        idx, _ = model.dofs.locate([Dof(b["node"], a, 1, model.dofs[0].group) for a in range(6)])
        for name, A in parts.items():
            skew = None if A is None else 0.5 * (A - A.T)
            if skew is None or not np.any(np.abs(skew) > 1e-12 * max(np.abs(A).max(), 1.0)):
                continue
            add = sp.coo_matrix((skew.ravel(), (np.repeat(idx, 6), np.tile(idx, 6))), shape=model.K.shape)
            old = getattr(model, name)
            setattr(model, name, (add if old is None else old + add).tocsr())


def _add_lumped(c: ConfigReader, asm: ModelBuilder, node_of: dict, xs: np.ndarray, named: dict):
    """The ``[[lumped]]`` rigid bodies (couplings, thrust plate) on their shaft nodes."""
    for i, item in enumerate(c.data.get("lumped", [])):
        key = f"lumped[{i}]"
        name = c.get("name", f"lumped{i}", str, item, f"{key}.")
        node = _node_ref(c, item.get("at"), node_of, xs, f"{key}.at")
        off = c.get("offset", None, "vec3", item, f"{key}.")
        asm.add_mass(node, c.positive("mass", item, f"{key}.", allow_zero=True),
                     c.get("inertia", np.zeros(3), "vec3", item, f"{key}."), offset=off, name=name, spin=True)
        named.setdefault(name, node)


def _propeller_orders(c: ConfigReader, p: dict) -> list[int]:
    orders = p.get("orders", [0, 1])
    if not (isinstance(orders, list) and orders and all(isinstance(o, int) for o in orders)):
        raise c.err("propeller.orders", f"must be a list of harmonic orders such as [0, 1], got {orders!r}")
    if sorted(set(orders)) != sorted(orders) or not {0, 1} <= set(orders):
        raise c.err("propeller.orders", "must contain 0 and 1 (the orders that carry the blade mass "
                    f"into the hub) once each, got {orders!r}")
    return orders


def _add_propeller(c: ConfigReader, asm: ModelBuilder, node_of: dict, xs: np.ndarray, named: dict,
                   extra: int, spin: float = 0.0) -> tuple[dict, int]:
    """Hub mass (and blade superelements at spin ``spin`` rad/s); returns the mass split and the next free node id."""
    cfg, p = c.data, c.data["propeller"]
    hub_node = _node_ref(c, p.get("at", "propeller"), node_of, xs, "propeller.at")
    off = c.get("offset", None, "vec3", p, "propeller.")
    if off is not None and np.any(off != 0):
        hub = extra
        extra += 1
        asm.add_node(hub, np.array([xs[hub_node - 1], 0, 0]) + off, name="propeller_hub")
        asm.add_rigid_link(hub_node, hub)
        hub_node = hub
    prop_info = propeller_split(cfg)
    h = prop_info["hub"]
    asm.add_mass(hub_node, h["mass"], (h["Jx"], h["Jy"], h["Jz"]), name="propeller hub", spin=True)
    if "added_mass" in p:
        water = entrained_water(c, p["added_mass"], prop_info["whole"])
        asm.add_superelement(np.diag(water), np.zeros((6, 6)), [(hub_node, a) for a in range(6)],
                             name="entrained water", category="mass")
        prop_info["entrained_water"] = dict(zip(("X", "Y", "Z", "RX", "RY", "RZ"), water.tolist(), strict=True))
    if c.get("model", "rigid", str, p, "propeller.") == "harmonic":
        arr = blade_array(cfg)
        for o in _propeller_orders(c, p):
            M, K, names = arr.superelement(o, spin)
            G = arr.gyroscopic(o, 1.0) if spin else None      # per rad/s, like the shaft's
            dofs = [(hub_node, a) for a in range(6)] + names[6:]
            asm.add_superelement(M, K, dofs, name=f"blade k{o}", category=f"blade:k{o}", G=G)
        prop_info["array"] = arr
    named["propeller"] = hub_node
    return prop_info, extra


#: [propeller] added_mass keys: factors of the dry whole propeller, or values (kg, kg m^2)
_WATER_FACTORS = ("axial", "lateral", "polar", "diametral")
_WATER_VALUES = ("axial_kg", "lateral_kg", "polar_kg_m2", "diametral_kg_m2")


def entrained_water(c: ConfigReader, table, whole: dict) -> np.ndarray:
    """Added mass and inertia of the water entrained by the propeller, diagonal (X, Y, Z, RX, RY, RZ).

    ``table`` gives factors of the dry propeller's mass and inertia
    (``axial`` for X, ``lateral`` for Y and Z, ``polar`` for RX,
    ``diametral`` for RY and RZ) or values (``axial_kg``, ``lateral_kg``,
    ``polar_kg_m2``, ``diametral_kg_m2``); keys left out add nothing
    (docs/operating.md says where typical values come from).
    """
    key = "propeller.added_mass"
    if not isinstance(table, dict) or not table:
        raise c.err(key, "must be a table of factors (axial, lateral, polar, diametral) or values (axial_kg, "
                    f"lateral_kg, polar_kg_m2, diametral_kg_m2), got {table!r}")
    unknown = set(table) - set(_WATER_FACTORS + _WATER_VALUES + ("note",))
    if unknown:
        raise c.err(key, f"unknown keys {sorted(unknown)}; expected factors {list(_WATER_FACTORS)} or values "
                    f"{list(_WATER_VALUES)}")
    given = {k: v for k, v in table.items() if k != "note"}
    if any(k in _WATER_FACTORS for k in given) and any(k in _WATER_VALUES for k in given):
        raise c.err(key, "give factors or values, not both")
    for k, v in given.items():
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not np.isfinite(v) or v < 0:
            raise c.err(f"{key}.{k}", f"must be a number >= 0, got {v!r}")
    if any(k in _WATER_FACTORS for k in given):
        f = {k: float(given.get(k, 0.0)) for k in _WATER_FACTORS}
        return np.array([f["axial"] * whole["mass"], f["lateral"] * whole["mass"], f["lateral"] * whole["mass"],
                         f["polar"] * whole["Jx"], f["diametral"] * whole["Jy"], f["diametral"] * whole["Jz"]])
    v = {k: float(given.get(k, 0.0)) for k in _WATER_VALUES}
    return np.array([v["axial_kg"], v["lateral_kg"], v["lateral_kg"], v["polar_kg_m2"], v["diametral_kg_m2"],
                     v["diametral_kg_m2"]])


def _add_motor(c: ConfigReader, asm: ModelBuilder, node_of: dict, xs: np.ndarray, named: dict, extra: int,
               pts: dict, bearings: str):
    """Motor mass on node ``extra``, the k1 coupling to the shaft and (unless a connector) the k2 mounts."""
    mo = c.data["motor"]
    mnode = extra
    mname = c.get("name", "motor", str, mo, "motor.")
    pos = c.get("position", np.array([pts["shaft_end"], 0, 0]), "vec3", mo, "motor.")
    asm.add_node(mnode, pos, name=mname)
    named[mname] = mnode
    asm.add_mass(mnode, c.positive("mass", mo, "motor."), c.get("inertia", np.zeros(3), "vec3", mo, "motor."),
                 name=mname)
    to = _node_ref(c, mo.get("coupled_to", "driven_coupling"), node_of, xs, "motor.coupled_to")
    k1 = _dir6(c, mo.get("coupling_stiffness", {}), "motor.coupling_stiffness")
    c1 = _dir6(c, mo.get("coupling_damping", {}), "motor.coupling_damping") if "coupling_damping" in mo else None
    off_a = pos - asm.nodes[to].xyz
    asm.add_spring(mnode, to, k1, c1, offset_b=off_a if np.any(off_a) else None, name="k1 flexible coupling")
    mount = c.get("mount", "ground", str, mo, "motor.")
    if mount not in ("ground", "connector"):
        raise c.err("motor.mount", f"must be 'ground' or 'connector', got {mount!r}")
    if mount == "ground" or bearings == "grounded":
        k2 = _dir6(c, mo.get("mount_stiffness", {}), "motor.mount_stiffness")
        c2 = _dir6(c, mo.get("mount_damping", {}), "motor.mount_damping") if "mount_damping" in mo else None
        asm.add_spring(mnode, None, k2, c2, name="k2 motor mount")


def shaft_speed(cfg: dict, speed_rpm=None) -> float | None:
    """The shaft speed (rpm): ``speed_rpm`` when given, else the configuration's ``[shaft] speed_rpm``, else None.

    Raises ConfigError for a negative or non-finite speed (the spin is about
    +x; a reversed shaft is a mirrored model, not a negative speed).
    """
    where = "speed_rpm"
    if speed_rpm is None:
        speed_rpm = cfg["shaft"].get("speed_rpm")
        where = "shaft.speed_rpm"
    if speed_rpm is None:
        return None
    if isinstance(speed_rpm, bool) or not isinstance(speed_rpm, (int, float, np.floating, np.integer)) \
            or not np.isfinite(speed_rpm) or speed_rpm < 0:
        raise ConfigError(f"{cfg['_source']}: {where}: the shaft speed must be a finite number >= 0 rpm, "
                          f"got {speed_rpm!r}")
    return float(speed_rpm)


def _bearings(cfg, node_of, xs, speed_rpm=None) -> list[dict]:
    """Each ``[[bearing]]``: name, node, spring point, offset, complex 6x6 K and viscous C (or None).

    A bearing with a ``table`` tabulated against speed gets its matrices at
    ``speed_rpm``; one against frequency gets callables of frequency (Hz)
    for K and C, and ``"active"``: the entries that may be non-zero.
    """
    c = ConfigReader(cfg, cfg["_source"])
    out = []
    for i, b in enumerate(cfg.get("bearing", [])):
        name = c.get("name", ..., str, b, f"bearing[{i}].")
        key = f"bearing.{name}"
        node = _node_ref(c, b.get("at", name), node_of, xs, f"{key}.at")
        x_node = np.array([xs[node - 1], 0.0, 0.0])
        pos = bearing_position(c, b, key, float(xs[node - 1]))
        offset = pos - x_node
        for full, per in (("matrix", "stiffness"), ("damping_matrix", "damping")):
            if full in b and per in b:  # one would be dropped without a word
                raise c.err(f"{key}.{full}", f"give '{full}' (6x6) or '{per}' (per direction), not both")
        if "matrix" in b:
            K = _matrix6(c, b["matrix"], f"{key}.matrix")
        else:
            K = _lumped.diagonal6(_dir6(c, b.get("stiffness", {}), f"{key}.stiffness"))
        if "damping_matrix" in b:
            C = _matrix6(c, b["damping_matrix"], f"{key}.damping_matrix", complex_ok=False).real
        else:
            C = _lumped.diagonal6(_dir6(c, b.get("damping", {}), f"{key}.damping")).real
        active = (K != 0) | (C != 0)
        if "table" in b:
            K, C, active = _tabled(c, b, key, K, C, speed_rpm)
        if not active.any():  # e.g. a typo'd or empty table: the bearing would vanish from the model
            given = next((k for k in ("matrix", "stiffness", "table") if k in b), "stiffness")
            raise c.err(f"{key}.{given}", "the bearing acts in no direction (every stiffness and damping value "
                        "is 0); give a non-zero value, or remove the bearing")
        out.append({"name": name, "node": node, "position": pos, "offset": offset if np.any(offset) else None,
                    "K": K, "C": C if callable(C) or np.any(C) else None, "active": active})
    return out


def _tabled(c: ConfigReader, b: dict, key: str, K0: np.ndarray, C0: np.ndarray, speed_rpm):
    """K, C (and the entries that may be active) of a bearing with a coefficient ``table``."""
    from .bearing_table import read_table

    rel = c.get("table", ..., str, b, f"{key}.")
    tbl = read_table(_table_path(c.source, rel), b["name"])
    active = (K0 != 0) | (C0 != 0) | tbl.given[0] | tbl.given[1]
    if tbl.axis == "speed_rpm":
        K, C = tbl.merged(K0, C0, *tbl.at_speed(speed_rpm))
        return K, C, active
    # partials of a module function, not lambdas: the job pickles its inputs for the worker processes
    return partial(_table_at, tbl, K0, C0, 0), partial(_table_at, tbl, K0, C0, 1), active


def _table_at(tbl, K0: np.ndarray, C0: np.ndarray, which: int, f) -> np.ndarray:
    """K (``which = 0``) or C (1) of a frequency table merged into ``K0``, ``C0``, on the lines ``f`` (Hz)."""
    return tbl.merged(K0, C0, *tbl.at_freq(f))[which]


def _table_path(source, rel: str) -> Path:
    """A bearing ``table`` file name: relative to the configuration file's folder unless absolute."""
    return Path(rel) if Path(rel).is_absolute() else Path(source).parent / rel


def table_files(config) -> dict:
    """Bearing name -> the coefficient ``table`` file it names (resolved path; not read), for each such bearing."""
    cfg = _as_config(config)
    return {b["name"]: _table_path(cfg["_source"], b["table"]).resolve() for b in cfg.get("bearing", [])
            if isinstance(b.get("table"), str) and isinstance(b.get("name"), str)}


def connectors(config, speed_rpm: float | None = None) -> list[BearingSpec]:
    """The shaft's side of each bearing, for coupling to a hull.

    ``speed_rpm`` (rpm) picks the coefficients of bearings tabulated against
    shaft speed (see :mod:`.bearing_table`); bearings tabulated against
    frequency get matrices that are callables of frequency (Hz).

    Parameters
    ----------
    config : dict or path
        A configuration from :func:`load_config`, or its file.
    speed_rpm : float, optional
        Shaft speed (rev/min); default: the configuration's ``[shaft] speed_rpm``, if any.

    Returns
    -------
    list of BearingSpec
        One per ``[[bearing]]`` (and the motor mount when ``motor.mount =
        "connector"``): the shaft node's six DOFs (group of the model, with
        coordinates), the spring point and its offset from the node, the
        complex 6x6 stiffness and the viscous 6x6 damping at the spring
        point, and the active directions (rows or columns of either matrix
        that are not all zero). :meth:`Connector.from_bearing
        <hybridfbsm.coupling.Connector.from_bearing>` makes the coupling
        connector.
    """
    cfg = _as_config(config)
    speed_rpm = shaft_speed(cfg, speed_rpm)
    pts, xs, node_of = _shaft_nodes(cfg)
    group = cfg.get("model", {}).get("group", GROUP)
    out = []
    for b in _bearings(cfg, node_of, xs, speed_rpm):
        C = b["C"] if b["C"] is not None else np.zeros((6, 6))
        xyz = (float(xs[b["node"] - 1]), 0.0, 0.0)
        out.append(_spec(b["name"], b["node"], xyz, group, b["position"], b["K"], C, b["active"]))
    mo = cfg.get("motor")
    if mo and mo.get("mount", "ground") == "connector":
        c = ConfigReader(cfg, cfg["_source"])
        model = build(cfg, "free")
        mname = mo.get("name", "motor")
        mnode = model.named_nodes[mname]
        k2 = _lumped.diagonal6(_dir6(c, mo.get("mount_stiffness", {}), "motor.mount_stiffness"))
        c2 = _lumped.diagonal6(_dir6(c, mo.get("mount_damping", {}), "motor.mount_damping")).real
        xyz = tuple(float(v) for v in model.nodes[mnode])
        out.append(_spec(f"{mname}_mount", mnode, xyz, group, np.array(xyz), k2, c2, (k2 != 0) | (c2 != 0)))
    return out


def _spec(name, node, xyz, group, position, K, C, active) -> BearingSpec:
    """A :class:`BearingSpec` at ``node`` (coordinates ``xyz``) from 6x6 K (complex) and C at ``position``.

    ``active`` (6, 6) bool marks the entries that may be non-zero; K and C
    may be callables of frequency (a table against frequency).
    """
    axes = [a for a in range(6) if active[a].any() or active[:, a].any()]
    node_dofs = tuple(Dof(node, a, 1, group, coord=xyz) for a in range(6))
    K = K if callable(K) else np.asarray(K).astype(complex)
    C = C if callable(C) else np.asarray(C, float)
    return BearingSpec(name, node_dofs, position, np.asarray(position, float) - np.asarray(xyz), K, C,
                       tuple(AXES[a] for a in axes))


# ---------------------------------------------------------------------------- FRFs
def frf_request(config) -> dict:
    """Default FRF request of a configuration (``[frf]``): outputs, inputs, freq, kind, method."""
    cfg = _as_config(config)
    c = ConfigReader(cfg, cfg["_source"])
    f = cfg.get("frf", {})
    f_min = c.get("f_min", 1.0, float, f, "frf.")
    f_max = c.get("f_max", 250.0, float, f, "frf.")
    df = c.positive("df", f, "frf.", default=0.25)
    if not (0 <= f_min < f_max):
        raise c.err("frf.f_max", f"need 0 <= f_min < f_max, got {f_min:g}, {f_max:g}")
    kind = c.get("kind", "receptance", str, f, "frf.")
    if kind not in KINDS:
        raise c.err("frf.kind", f"must be one of {', '.join(KINDS)}, got {kind!r}")
    return {"outputs": f.get("outputs", ["propeller:+X", "propeller:+Y", "stern_bearing:+Y",
                                         "thrust_bearing:+X"]),
            "inputs": f.get("inputs", ["propeller:+X", "propeller:+Y"]),
            "freq": np.arange(f_min, f_max + 0.5 * df, df), "kind": kind, "method": f.get("method", "auto")}


def model_frf(config_path, outputs: Iterable[DofLike] | None = None, inputs: Iterable[DofLike] | None = None,
              freq=None, kind: str | None = None, bearings: str = "grounded") -> FRF:
    """FRFs of the configured model at the chosen DOFs.

    DOF labels may use node ids (``"3:+Y"``) or layout names
    (``"stern_bearing:+Y"``). Defaults come from ``[frf]``.
    """
    cfg = _as_config(config_path)
    req = frf_request(cfg)
    model = build(cfg, bearings)
    frf = model.frf(req["freq"] if freq is None else freq, req["outputs"] if outputs is None else outputs,
                    req["inputs"] if inputs is None else inputs, kind=kind or req["kind"], method=req["method"])
    return frf.replace(source=cfg["_source"])
