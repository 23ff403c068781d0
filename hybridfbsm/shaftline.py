"""The study's propeller-shaft line, built from a TOML configuration.

A solid (or stepped) Timoshenko shaft along +x from the propeller hub, the
lumped rigid coupling, thrust plate and driven coupling, the motor mass on
its mounts (k2) joined to the shaft end through the flexible coupling (k1),
the bearings (stern, intermediate, thrust), and the propeller: either rigid
(Table 3's whole-propeller mass and inertia at the hub) or harmonic blade
arrays of orders 0 and 1 (:mod:`hybridfbsm.fe.blade`) plus the lumped hub
remainder (Table 3 minus the blades' own mass and inertia).

The bearings have two roles: grounded springs for the stand-alone subsystem
(``build(cfg, bearings="grounded")``) and connector definitions for coupling
to a hull (``build(cfg, bearings="free")`` plus :func:`connectors`).

Public API: :func:`load_config`, :func:`build`, :func:`connectors`,
:func:`modes_rows`, :func:`model_frf`, :func:`frf_request`,
:func:`mode_table`, :func:`gap_analysis`. The configuration format is
documented in ``docs/shaft_model.md`` and by ``sample_data/propeller_shaft.toml``.
"""
from __future__ import annotations

import copy
from pathlib import Path
from typing import Iterable, Literal

import numpy as np

from .dofs import AXES, DofLike
from .errors import ConfigError
from .fe import beam as _beam
from .fe import lumped as _lumped
from .fe.assembly import Assembly, FEModel
from .fe.config import ConfigReader, damping_from, read_toml
from .frf import FRF, KINDS

GROUP = "shaft"
LABELS = ("bending", "longitudinal", "torsion", "blade")

# ---------------------------------------------------------------------------- configuration schema
# allowed keys per table (a "note" key is allowed everywhere for the reason of a choice)
_SCHEMA = {
    "": {"title", "model", "shaft", "layout", "propeller", "lumped", "motor", "bearing", "damping", "frf",
         "modes", "reference", "note"},
    "model": {"name", "group", "note"},
    "shaft": {"length", "diameter", "inner_diameter", "density", "youngs_modulus", "poisson_ratio",
              "shear_coefficient", "n_elements", "max_element_length", "segment", "note"},
    "shaft.segment": {"from", "to", "diameter", "inner_diameter", "note"},
    "layout": {"propeller", "propeller_to_stern", "stern_to_intermediate", "intermediate_to_thrust",
               "rigid_coupling", "driven_coupling", "points", "note"},
    "propeller": {"model", "at", "offset", "n_blades", "hub_radius", "tip_radius", "density", "youngs_modulus",
                  "poisson_ratio", "expanded_area_ratio", "pre_twist_deg", "pitch", "mass", "inertia",
                  "diametral_inertia", "thickness_scale", "n_elements", "orders", "torsion", "note"},
    "lumped": {"name", "at", "mass", "inertia", "offset", "note"},
    "motor": {"name", "mass", "inertia", "position", "coupled_to", "coupling_stiffness", "coupling_damping",
              "mount_stiffness", "mount_damping", "mount", "note"},
    "bearing": {"name", "at", "position", "stiffness", "damping", "matrix", "note"},
    "damping": {"kind", "ratio", "alpha", "beta", "eta", "note"},
    "frf": {"outputs", "inputs", "f_min", "f_max", "df", "kind", "method", "note"},
    "modes": {"fmax", "note"},
    "reference": {"table4", "note"},
    "reference.table4": {"mode", "label", "order", "harmonic_order", "harmonic_hz", "abaqus_hz", "note"},
}


def _check_keys(data: dict, source: str):
    def walk(table, path):
        allowed = _SCHEMA.get(path)
        if allowed is None:
            return
        for k, v in table.items():
            full = f"{path}.{k}" if path else k
            if k not in allowed:
                raise ConfigError(f"{source}: unknown key '{full}' (allowed in [{path or 'top level'}]: "
                                  f"{', '.join(sorted(allowed))})")
            sub = full
            if isinstance(v, dict):
                walk(v, sub)
            elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
                for x in v:
                    walk(x, sub)

    walk(data, "")


def load_config(path: str | Path) -> dict:
    """Read and validate a propeller-shaft configuration (TOML).

    Returns the parsed dict with ``"_source"`` (the file path) and
    ``"_dir"`` added. Raises :class:`~hybridfbsm.errors.ConfigError` naming
    the file and the key that is missing, unknown or wrong.
    """
    data = read_toml(path)
    _check_keys(data, str(path))
    data["_source"] = str(path)
    _validate(data)
    return data


def _as_config(config_or_path) -> dict:
    if isinstance(config_or_path, dict):
        if "_source" not in config_or_path:
            cfg = dict(config_or_path)
            cfg["_source"] = "<config>"
            _check_keys({k: v for k, v in cfg.items() if not k.startswith("_")}, "<config>")
            _validate(cfg)
            return cfg
        return config_or_path
    return load_config(config_or_path)


def _validate(cfg: dict):
    """Build-independent checks; :func:`_layout` and :func:`build` check the rest."""
    c = ConfigReader(cfg, cfg["_source"])
    if "shaft" not in cfg:
        raise c.err("shaft", "the [shaft] table is required")
    sh = cfg["shaft"]
    for k in ("length", "diameter", "density", "youngs_modulus"):
        c.positive(k, sh, "shaft.")
    nu = c.get("poisson_ratio", 0.3, float, sh, "shaft.")
    if not (-1 < nu < 0.5):
        raise c.err("shaft.poisson_ratio", f"must lie in (-1, 0.5), got {nu}")
    prop = cfg.get("propeller")
    if prop is not None:
        model = c.get("model", "rigid", str, prop, "propeller.")
        if model not in ("rigid", "harmonic"):
            raise c.err("propeller.model", f"must be 'rigid' or 'harmonic', got {model!r}")
    damping_from(c)
    for b in cfg.get("bearing", []):
        if "name" not in b:
            raise c.err("bearing", "every [[bearing]] needs a name")
        if "stiffness" not in b and "matrix" not in b:
            raise c.err(f"bearing.{b['name']}", "needs 'stiffness' (per direction) or 'matrix' (6x6)")
    _layout(cfg)


# ---------------------------------------------------------------------------- layout and mesh
def _layout(cfg: dict) -> dict[str, float]:
    """Named x positions along the shaft (m)."""
    c = ConfigReader(cfg, cfg["_source"])
    lay = cfg.get("layout", {})
    L = c.positive("length", cfg["shaft"], "shaft.")
    x0 = c.get("propeller", 0.0, float, lay, "layout.")
    pts = {"propeller": x0}
    if "propeller_to_stern" in lay:
        pts["stern_bearing"] = x0 + c.positive("propeller_to_stern", lay, "layout.")
        if "stern_to_intermediate" in lay:
            pts["intermediate_bearing"] = pts["stern_bearing"] + c.positive("stern_to_intermediate", lay,
                                                                             "layout.")
            if "intermediate_to_thrust" in lay:
                pts["thrust_bearing"] = pts["intermediate_bearing"] + c.positive("intermediate_to_thrust", lay,
                                                                                 "layout.")
    for k in ("rigid_coupling", "driven_coupling"):
        if k in lay:
            pts[k] = c.get(k, None, float, lay, "layout.")
    for k, v in lay.get("points", {}).items():
        if not isinstance(v, (int, float)):
            raise c.err(f"layout.points.{k}", f"must be a number (x in m), got {v!r}")
        pts[k] = float(v)
    pts["shaft_end"] = x0 + L
    for k, v in pts.items():
        if not (x0 - 1e-12 <= v <= x0 + L + 1e-12):
            raise c.err(f"layout.{k}", f"x = {v:g} m lies outside the shaft ({x0:g} .. {x0 + L:g} m)")
    return pts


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
    for a, b, m in zip(keys[:-1], keys[1:], counts):
        xs.extend(np.linspace(a, b, m + 1)[1:])
    return np.array(xs)


def _section_at(cfg: dict, xm: float) -> _beam.Section:
    c = ConfigReader(cfg, cfg["_source"])
    sh = cfg["shaft"]
    d, di = sh["diameter"], sh.get("inner_diameter", 0.0)
    for i, seg in enumerate(sh.get("segment", [])):
        if seg["from"] <= xm <= seg["to"]:
            d = c.positive("diameter", seg, f"shaft.segment[{i}].")
            di = c.get("inner_diameter", 0.0, float, seg, f"shaft.segment[{i}].")
    kappa = sh.get("shear_coefficient", "cowper")
    if not (kappa == "cowper" or (isinstance(kappa, (int, float)) and 0 < kappa <= 1)):
        raise c.err("shaft.shear_coefficient", f"must be 'cowper' or a number in (0, 1], got {kappa!r}")
    return _beam.circular_section(d, sh["youngs_modulus"], sh["density"], sh.get("poisson_ratio", 0.3), di, kappa)


def _dir6(c: ConfigReader, value, key: str) -> dict:
    if not isinstance(value, dict):
        raise c.err(key, f"must be a table of directions such as {{ y = 1.1e7, z = 1.1e7 }}, got {value!r}")
    out = {}
    for k, v in value.items():
        if k.lower() not in _lumped.AXES:
            raise c.err(f"{key}.{k}", f"unknown direction; expected one of {', '.join(_lumped.AXES)}")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or v < 0:
            raise c.err(f"{key}.{k}", f"must be a number >= 0, got {v!r}")
        out[k.lower()] = float(v)
    return out


def _matrix6(c: ConfigReader, value, key: str) -> np.ndarray:
    """A 6x6 matrix from a TOML table {re = [[..]], im = [[..]]} or a nested list."""
    if isinstance(value, dict):
        re = np.asarray(value.get("re", np.zeros((6, 6))), float)
        im = np.asarray(value.get("im", np.zeros((6, 6))), float)
        a = re + 1j * im
    else:
        a = np.asarray(value, float)
    if a.shape != (6, 6):
        raise c.err(key, f"must be a 6x6 matrix (rows x, y, z, rx, ry, rz), got shape {a.shape}")
    return a


# ---------------------------------------------------------------------------- propeller
def blade_array(cfg: dict):
    """The :class:`~hybridfbsm.fe.blade.BladeArray` of a harmonic propeller."""
    from .fe.blade import BladeArray, blade_from_table3

    c = ConfigReader(cfg, cfg["_source"])
    p = cfg["propeller"]
    n_el = c.get("n_elements", 10, int, p, "propeller.")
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
    return BladeArray(c.get("n_blades", ..., int, p, "propeller."), sec, n_el, torsion=torsion)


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


def build(config_or_path, bearings: Literal["grounded", "free"] = "grounded") -> FEModel:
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
    c = ConfigReader(cfg, cfg["_source"])
    pts, xs, node_of = _shaft_nodes(cfg)
    asm = Assembly(axial_axis=0)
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
        prop_info, extra = _add_propeller(c, asm, node_of, xs, named, extra)
    if "motor" in cfg:
        _add_motor(c, asm, node_of, xs, named, extra, pts, bearings)
    if bearings == "grounded":
        for b in _bearings(cfg, node_of, xs):
            asm.add_spring(b["node"], None, b["K"], b["C"], offset_a=b["offset"], name=b["name"])

    damping = damping_from(c)
    title = cfg.get("model", {}).get("name", Path(cfg["_source"]).stem)
    group = cfg.get("model", {}).get("group", GROUP)
    model = asm.build(group=group, damping=damping, named_nodes=named, name=f"{title} ({bearings} bearings)")
    model.config = cfg
    model.propeller = prop_info
    model.layout = pts
    model.shaft_nodes = list(range(1, n_shaft + 1))
    return model


def _add_lumped(c: ConfigReader, asm: Assembly, node_of: dict, xs: np.ndarray, named: dict):
    """The ``[[lumped]]`` rigid bodies (couplings, thrust plate) on their shaft nodes."""
    for i, item in enumerate(c.data.get("lumped", [])):
        key = f"lumped[{i}]"
        name = c.get("name", f"lumped{i}", str, item, f"{key}.")
        node = _node_ref(c, item.get("at"), node_of, xs, f"{key}.at")
        off = c.get("offset", None, "vec3", item, f"{key}.")
        asm.add_mass(node, c.positive("mass", item, f"{key}.", allow_zero=True),
                     c.get("inertia", np.zeros(3), "vec3", item, f"{key}."), offset=off, name=name)
        named.setdefault(name, node)


def _propeller_orders(c: ConfigReader, p: dict) -> list[int]:
    orders = p.get("orders", [0, 1])
    if not (isinstance(orders, list) and orders and all(isinstance(o, int) for o in orders)):
        raise c.err("propeller.orders", f"must be a list of harmonic orders such as [0, 1], got {orders!r}")
    if sorted(set(orders)) != sorted(orders) or not {0, 1} <= set(orders):
        raise c.err("propeller.orders", "must contain 0 and 1 (the orders that carry the blade mass "
                    f"into the hub) once each, got {orders!r}")
    return orders


def _add_propeller(c: ConfigReader, asm: Assembly, node_of: dict, xs: np.ndarray, named: dict,
                   extra: int) -> tuple[dict, int]:
    """Hub mass (and blade superelements); returns the mass split and the next free node id."""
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
    asm.add_mass(hub_node, h["mass"], (h["Jx"], h["Jy"], h["Jz"]), name="propeller hub")
    if c.get("model", "rigid", str, p, "propeller.") == "harmonic":
        arr = blade_array(cfg)
        for o in _propeller_orders(c, p):
            M, K, names = arr.superelement(o)
            dofs = [(hub_node, a) for a in range(6)] + names[6:]
            asm.add_superelement(M, K, dofs, name=f"blade k{o}", category=f"blade:k{o}")
        prop_info["array"] = arr
    named["propeller"] = hub_node
    return prop_info, extra


def _add_motor(c: ConfigReader, asm: Assembly, node_of: dict, xs: np.ndarray, named: dict, extra: int,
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


def _bearings(cfg, node_of, xs) -> list[dict]:
    """Each ``[[bearing]]``: name, node, spring point, offset, complex 6x6 K and viscous C (or None)."""
    c = ConfigReader(cfg, cfg["_source"])
    out = []
    for i, b in enumerate(cfg.get("bearing", [])):
        name = c.get("name", ..., str, b, f"bearing[{i}].")
        key = f"bearing.{name}"
        node = _node_ref(c, b.get("at", name), node_of, xs, f"{key}.at")
        x_node = np.array([xs[node - 1], 0.0, 0.0])
        pos = c.get("position", x_node, "vec3", b, f"{key}.")
        offset = pos - x_node
        if "matrix" in b:
            K = _matrix6(c, b["matrix"], f"{key}.matrix")
        else:
            K = _lumped.diagonal6(_dir6(c, b["stiffness"], f"{key}.stiffness"))
        C = _lumped.diagonal6(_dir6(c, b.get("damping", {}), f"{key}.damping")).real
        out.append({"name": name, "node": node, "position": pos, "offset": offset if np.any(offset) else None,
                    "K": K, "C": C if np.any(C) else None})
    return out


def connectors(config) -> list[dict]:
    """The shaft's side of each bearing, for coupling to a hull.

    Returns
    -------
    list of dict
        One per bearing (and the motor mount when ``motor.mount =
        "connector"``): ``name``; ``node`` (shaft node id); ``position``
        (x, y, z of the spring point, m); ``directions`` (e.g. ``["Y", "Z"]``);
        ``dofs`` (shaft DOF labels with group, e.g. ``"shaft/3:+Y"``, one per
        direction, at the node; an off-axis spring point is reached through
        ``offset``); ``offset`` (spring point minus node, m);
        ``stiffness`` (N/m or N m/rad per direction); ``damping``
        (N s/m per direction); ``matrix`` (the full complex 6x6 when given).
    """
    cfg = _as_config(config)
    pts, xs, node_of = _shaft_nodes(cfg)
    group = cfg.get("model", {}).get("group", GROUP)
    out = []
    for b in _bearings(cfg, node_of, xs):
        K, C = b["K"], b["C"] if b["C"] is not None else np.zeros((6, 6))
        active = [a for a in range(6) if np.any(K[a] != 0) or np.any(K[:, a] != 0) or C[a, a] != 0]
        diag = np.allclose(K, np.diag(np.diag(K)))
        out.append({"name": b["name"], "node": b["node"], "position": b["position"].tolist(),
                    "offset": None if b["offset"] is None else b["offset"].tolist(),
                    "directions": [AXES[a] for a in active],
                    "dofs": [f"{group}/{b['node']}:+{AXES[a]}" for a in active],
                    "stiffness": [float(K[a, a].real) for a in active],
                    "loss": [float(K[a, a].imag) for a in active],
                    "damping": [float(C[a, a]) for a in active],
                    "matrix": None if diag else K.tolist()})
    mo = cfg.get("motor")
    if mo and mo.get("mount", "ground") == "connector":
        c = ConfigReader(cfg, cfg["_source"])
        model = build(cfg, "free")
        mname = mo.get("name", "motor")
        mnode = model.named_nodes[mname]
        k2 = _dir6(c, mo.get("mount_stiffness", {}), "motor.mount_stiffness")
        c2 = _dir6(c, mo.get("mount_damping", {}), "motor.mount_damping") if "mount_damping" in mo else {}
        dirs = [d for d in _lumped.AXES if d in k2]
        out.append({"name": f"{mname}_mount", "node": mnode, "position": model.nodes[mnode].tolist(),
                    "offset": None, "directions": [d.upper() for d in dirs],
                    "dofs": [f"{group}/{mnode}:+{d.upper()}" for d in dirs],
                    "stiffness": [k2[d] for d in dirs], "loss": [0.0] * len(dirs),
                    "damping": [c2.get(d, 0.0) for d in dirs], "matrix": None})
    return out


# ---------------------------------------------------------------------------- modes and labels
def mode_table(model: FEModel, fmax: float | None = None, n: int | None = None) -> list[dict]:
    """Modes of a built model with labels from their energy.

    Each row: ``index`` (1-based), ``frequency_hz``, ``label`` (bending,
    longitudinal, torsion or blade: the largest strain-energy share; rigid
    modes by kinetic energy), ``energy`` (strain-energy fractions),
    ``body`` (shaft, motor or blade: where most kinetic energy is),
    ``plane`` for bending (xy or xz), ``harmonic_order`` for blade modes,
    ``rigid`` (bool), and ``ordinal``: the count of this kind of mode
    (bending per plane, shaft-body modes only; blade per harmonic order).
    """
    e = model.eigen(n=n, fmax=fmax)
    phi = e.shapes
    se = model.strain_energy(phi)
    tot = sum(se.values())
    cats = {"bending": se.get("bending", 0 * tot), "longitudinal": se.get("axial", 0 * tot),
            "torsion": se.get("torsion", 0 * tot)}
    blade_keys = sorted(k for k in se if k.startswith("blade:"))
    cats["blade"] = sum((se[k] for k in blade_keys), 0 * tot)
    # kinetic energy by direction/body (for rigid modes and body/plane)
    Mp = model.M @ phi
    ke = phi * Mp
    real = np.array([d.node not in model.virtual_nodes for d in model.dofs])
    axis = np.array([d.axis for d in model.dofs])
    motor_nodes = {model.named_nodes.get(model.config.get("motor", {}).get("name", "motor"), -1)} \
        if hasattr(model, "config") else set()
    motor = np.array([d.node in motor_nodes for d in model.dofs])
    kin_tot = ke.sum(axis=0)
    kin_dir = {"longitudinal": ke[real & (axis == 0)].sum(0), "torsion": ke[real & (axis == 3)].sum(0),
               "bending": ke[real & np.isin(axis, (1, 2, 4, 5))].sum(0), "blade": ke[~real].sum(0)}
    ky = ke[real & np.isin(axis, (1, 5))].sum(0)
    kz = ke[real & np.isin(axis, (2, 4))].sum(0)
    kmotor = ke[motor].sum(0) / kin_tot
    from .fe.blade import classify_blade_mode

    is_phi = np.array([":phi@" in model.dof_names.get(d.key, "") for d in model.dofs])
    blade_torsion = ke[is_phi].sum(0) / np.where(kin_dir["blade"] != 0, kin_dir["blade"], 1.0)
    rows, counters = [], {}
    for m in range(len(e.freq_hz)):
        rigid = bool(e.freq_hz[m] == 0)
        src = kin_dir if rigid or tot[m] <= 0 else cats
        den = sum(v[m] for v in src.values())
        frac = {k: float(v[m] / den) if den > 0 else 0.0 for k, v in src.items()}
        label = max(LABELS, key=lambda k: frac.get(k, 0.0))
        energy = {k: float(v[m] / tot[m]) if tot[m] > 0 else 0.0 for k, v in cats.items()}
        row = {"index": m + 1, "frequency_hz": float(e.freq_hz[m]), "label": label, "energy": energy,
               "rigid": rigid, "motor_kinetic": float(kmotor[m])}
        if label == "blade":
            per = {k: float(se[k][m]) for k in blade_keys}
            k_dom = max(per, key=per.get) if per else "blade:k0"
            row["harmonic_order"] = int(k_dom.split(":k")[1])
            row["body"] = "blade"
            row["blade_kind"] = classify_blade_mode(float(blade_torsion[m]))   # bending/torsion/coupled
            row["blade_torsion_share"] = float(blade_torsion[m])
            key = ("blade", row["harmonic_order"])
        else:
            row["body"] = "motor" if kmotor[m] > 0.5 else "shaft"
            key = (label,)
            if label == "bending":
                row["plane"] = "xy" if ky[m] >= kz[m] else "xz"
                key = ("bending", row["plane"])
            if row["body"] == "motor":
                key = key + ("motor",)
        if not rigid:
            counters[key] = counters.get(key, 0) + 1
            row["ordinal"] = counters[key]
        rows.append(row)
    return rows


_ORD = {"1st": 1, "2nd": 2, "3rd": 3}


def _table4(cfg) -> list[dict]:
    out = []
    for i, r in enumerate(cfg.get("reference", {}).get("table4", [])):
        c = ConfigReader(cfg, cfg["_source"])
        label = c.get("label", ..., str, r, f"reference.table4[{i}].")
        if label not in LABELS:
            raise c.err(f"reference.table4[{i}].label", f"must be one of {', '.join(LABELS)}, got {label!r}")
        out.append({"mode": r.get("mode", f"{label} {r.get('order')}"), "label": label,
                    "order": c.get("order", ..., int, r, f"reference.table4[{i}]."),
                    "harmonic_order": r.get("harmonic_order", 0),
                    "harmonic_hz": c.get("harmonic_hz", None, float, r, f"reference.table4[{i}]."),
                    "abaqus_hz": c.get("abaqus_hz", None, float, r, f"reference.table4[{i}].")})
    return out


def _match(ref: dict, row: dict) -> bool:
    if row.get("rigid") or row["label"] != ref["label"] or row.get("ordinal") != ref["order"]:
        return False
    if ref["label"] == "blade":
        return row.get("harmonic_order") == ref["harmonic_order"]
    return row.get("body") == "shaft"


def attach_table4(rows: list[dict], cfg: dict) -> list[dict]:
    """Add ``table4_mode``, ``table4_hz``, ``abaqus_hz``, ``diff_percent`` where a counterpart exists.

    Bending modes match per plane (both planes of the n-th bending mode get
    the n-th Table 4 value); motor-dominated modes are not matched.
    """
    for ref in _table4(cfg):
        for row in rows:
            if _match(ref, row):
                row["table4_mode"] = ref["mode"]
                row["table4_hz"] = ref["harmonic_hz"]
                row["abaqus_hz"] = ref["abaqus_hz"]
                if ref["harmonic_hz"]:
                    row["diff_percent"] = 100.0 * (row["frequency_hz"] - ref["harmonic_hz"]) / ref["harmonic_hz"]
    return rows


def modes_rows(config_path, fmax: float | None = None) -> list[dict]:
    """Rows for ``hybridfbsm modes``: the grounded model's modes up to ``fmax``.

    ``fmax`` defaults to ``[modes] fmax`` of the configuration (else all
    modes). Each row has ``index``, ``frequency_hz``, ``label``, ``energy``
    and the fields of :func:`mode_table`; rows with a Table 4 counterpart
    (``[[reference.table4]]``) carry ``table4_mode``, ``table4_hz``,
    ``abaqus_hz`` and ``diff_percent`` (100 (f_model - f_table4) / f_table4).
    A Table 4 counterpart above ``fmax`` is appended with
    ``beyond_fmax = True`` so that every Table 4 value is shown.
    """
    cfg = _as_config(config_path)
    if fmax is None:
        fmax = cfg.get("modes", {}).get("fmax")
    model = build(cfg, "grounded")
    rows = attach_table4(mode_table(model), cfg)
    if fmax is None:
        return rows
    out = [r for r in rows if r["frequency_hz"] <= fmax]
    for r in rows:
        if r["frequency_hz"] > fmax and "table4_hz" in r:
            r["beyond_fmax"] = True
            out.append(r)
    return out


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


# ---------------------------------------------------------------------------- Table 4 gap analysis
#: single parameters varied by :func:`gap_analysis`: name -> (description, list of (path, mode))
GAP_PARAMETERS = {
    "shaft E": ("shaft Young's modulus", [("shaft.youngs_modulus", "scale")]),
    "shaft diameter": ("shaft diameter", [("shaft.diameter", "scale")]),
    "shaft density": ("shaft density", [("shaft.density", "scale")]),
    "stern k_lat": ("stern bearing lateral stiffness", [("bearing:stern_bearing.stiffness.y", "scale"),
                                                        ("bearing:stern_bearing.stiffness.z", "scale")]),
    "intermediate k_lat": ("intermediate bearing lateral stiffness",
                           [("bearing:intermediate_bearing.stiffness.y", "scale"),
                            ("bearing:intermediate_bearing.stiffness.z", "scale")]),
    "thrust k_lat": ("thrust bearing lateral stiffness", [("bearing:thrust_bearing.stiffness.y", "scale"),
                                                          ("bearing:thrust_bearing.stiffness.z", "scale")]),
    "all bearings k_lat": ("all three bearings' lateral stiffness",
                           [(f"bearing:{b}.stiffness.{d}", "scale") for b in
                            ("stern_bearing", "intermediate_bearing", "thrust_bearing") for d in "yz"]),
    "thrust k_ax": ("thrust bearing axial stiffness", [("bearing:thrust_bearing.stiffness.x", "scale")]),
    "propeller mass": ("propeller mass and inertia", [("propeller.mass", "scale"), ("propeller.inertia", "scale")]),
    "blade thickness": ("blade thickness scale", [("propeller.thickness_scale", "scale")]),
}


def _scaled(cfg: dict, changes, s: float) -> dict:
    new = copy.deepcopy({k: v for k, v in cfg.items() if k != "_dir"})
    for path, _ in changes:
        head, _, rest = path.partition(".")
        if head.startswith("bearing:"):
            name = head.split(":", 1)[1]
            tab = next(b for b in new["bearing"] if b["name"] == name)
        else:
            tab = new[head]
        keys = rest.split(".")
        for k in keys[:-1]:
            tab = tab[k]
        v = tab[keys[-1]]
        tab[keys[-1]] = [x * s for x in v] if isinstance(v, list) else v * s
    return new


def _targets(rows, refs):
    out = {}
    for ref in refs:
        hits = [r["frequency_hz"] for r in rows if _match(ref, r)]
        out[ref["mode"]] = min(hits) if hits else np.nan
    return out


def gap_analysis(config, parameters: Iterable[str] | None = None, factors=None, fmax: float = 1700.0,
                 quiet: bool = True) -> dict:
    """Which single parameter, scaled by how much, reaches each Table 4 value.

    For every parameter of :data:`GAP_PARAMETERS` the model is rebuilt with
    the parameter scaled by each of ``factors`` (default 41 values from 0.1
    to 10, i.e. one decade either way), the Table 4 counterparts are tracked
    by label and order (as in :func:`modes_rows`), and the factor that
    reaches the Table 4 (harmonic-model) value is found by bisection in
    log(factor) in the bracket nearest to factor 1.

    Returns
    -------
    dict
        ``{"_baseline": {mode: f_hz}, mode: {parameter: {"factor": float or
        None, "range_hz": (f_min, f_max) over the scan}}}``.
    """
    cfg = _as_config(config)
    refs = [r for r in _table4(cfg) if r["harmonic_hz"]]
    params = list(GAP_PARAMETERS) if parameters is None else list(parameters)
    if cfg.get("propeller", {}).get("model") != "harmonic":
        params = [p for p in params if p != "blade thickness"]
    factors = np.geomspace(0.1, 10.0, 41) if factors is None else np.asarray(factors, float)

    def freqs(pname, s):
        new = _scaled(cfg, GAP_PARAMETERS[pname][1], s)
        try:
            model = build(new, "grounded")
        except ConfigError:
            return {r["mode"]: np.nan for r in refs}
        return _targets(mode_table(model, fmax=fmax), refs)

    result = {"_baseline": freqs(params[0], 1.0)}
    for ref in refs:
        result[ref["mode"]] = {}
    lf = np.log(factors)
    nearest = np.argsort(np.abs(0.5 * (lf[:-1] + lf[1:])))
    for pname in params:
        curve = [freqs(pname, s) for s in factors]
        for ref in refs:
            target = ref["harmonic_hz"]
            f = np.array([cv[ref["mode"]] for cv in curve])
            g = f - target
            found = None
            for k in nearest:
                if np.isfinite(g[k]) and np.isfinite(g[k + 1]) and g[k] * g[k + 1] <= 0:
                    lo, hi, glo = lf[k], lf[k + 1], g[k]
                    while hi - lo > 2e-4:
                        mid = 0.5 * (lo + hi)
                        gm = freqs(pname, float(np.exp(mid)))[ref["mode"]] - target
                        if not np.isfinite(gm):
                            break
                        if glo * gm <= 0:
                            hi = mid
                        else:
                            lo, glo = mid, gm
                    found = float(np.exp(0.5 * (lo + hi)))
                    break
            fin = f[np.isfinite(f)]
            rng = (float(fin.min()), float(fin.max())) if len(fin) else None
            result[ref["mode"]][pname] = {"factor": found, "range_hz": rng}
            if not quiet:
                got = f"x{found:.4g}" if found else "not reached"
                span = f"{rng[0]:.1f}-{rng[1]:.1f} Hz" if rng else "-"
                print(f"{ref['mode']:>17s}  {pname:>20s}: {got:>12s}   (scan {factors[0]:g}-{factors[-1]:g}x: {span})",
                      flush=True)
    return result


def main(argv=None) -> int:
    """``python -m hybridfbsm.shaftline CONFIG [--gap]``: modes vs Table 4, and the gap analysis."""
    import argparse

    ap = argparse.ArgumentParser(prog="python -m hybridfbsm.shaftline")
    ap.add_argument("config")
    ap.add_argument("--fmax", type=float, default=None)
    ap.add_argument("--gap", action="store_true", help="run the single-parameter Table 4 gap analysis")
    a = ap.parse_args(argv)
    for r in modes_rows(a.config, a.fmax):
        t4 = f"  table4 {r['table4_hz']:7.1f}  diff {r['diff_percent']:+6.1f} %  ({r['table4_mode']})" \
            if "table4_hz" in r else ""
        extra = r.get("plane", "") or (f"k{r['harmonic_order']}" if "harmonic_order" in r else "")
        print(f"{r['index']:4d} {r['frequency_hz']:9.2f} Hz  {r['label']:12s} {extra:4s} {r['body']:6s}{t4}")
    if a.gap:
        gap_analysis(a.config, quiet=False)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
