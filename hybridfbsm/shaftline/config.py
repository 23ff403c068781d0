"""Shaft configuration: the TOML schema, reading, validation and the layout of key points."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..fe import lumped as _lumped
from ..fe.config import ConfigReader, damping_from, read_toml

GROUP = "shaft"
LABELS = ("bending", "longitudinal", "torsion", "blade")

# ---------------------------------------------------------------------------- configuration schema
# allowed keys per table (a "note" key is allowed everywhere for the reason of a choice)
_SCHEMA = {
    "": {"title", "model", "shaft", "layout", "propeller", "lumped", "motor", "bearing", "damping", "frf",
         "modes", "reference", "note"},
    "model": {"name", "group", "note"},
    "shaft": {"length", "diameter", "inner_diameter", "density", "youngs_modulus", "poisson_ratio",
              "shear_coefficient", "n_elements", "max_element_length", "segment", "speed_rpm", "note"},
    "shaft.segment": {"from", "to", "diameter", "inner_diameter", "note"},
    "layout": {"propeller", "propeller_to_stern", "stern_to_intermediate", "intermediate_to_thrust",
               "rigid_coupling", "driven_coupling", "points", "note"},
    "propeller": {"model", "at", "offset", "n_blades", "hub_radius", "tip_radius", "density", "youngs_modulus",
                  "poisson_ratio", "expanded_area_ratio", "pre_twist_deg", "pitch", "mass", "inertia",
                  "diametral_inertia", "thickness_scale", "n_elements", "orders", "torsion", "added_mass", "note"},
    "lumped": {"name", "at", "mass", "inertia", "offset", "note"},
    "motor": {"name", "mass", "inertia", "position", "coupled_to", "coupling_stiffness", "coupling_damping",
              "mount_stiffness", "mount_damping", "mount", "note"},
    "bearing": {"name", "at", "position", "allow_axial_offset", "stiffness", "damping", "matrix", "damping_matrix",
                "table", "note"},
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

    Parameters
    ----------
    path : str or Path
        The configuration file.

    Returns
    -------
    dict
        The parsed file with ``"_source"`` (the file path) and ``"_dir"`` added.

    Raises
    ------
    ConfigError
        Naming the file and the key that is missing, unknown or wrong.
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
    fmax = cfg.get("modes", {}).get("fmax")
    if fmax is not None and (isinstance(fmax, bool) or not isinstance(fmax, (int, float)) or not np.isfinite(fmax)
                             or fmax <= 0):
        raise c.err("modes.fmax", f"must be a frequency > 0 Hz (the highest mode listed), got {fmax!r}")
    _check_segments(c, sh, float(cfg.get("layout", {}).get("propeller", 0.0)))
    names = set()
    for b in cfg.get("bearing", []):
        if "name" not in b:
            raise c.err("bearing", "every [[bearing]] needs a name")
        if not isinstance(b["name"], str) or not b["name"].strip():
            raise c.err("bearing.name", f"must be a non-empty text, got {b['name']!r}")
        if b["name"] in names:
            raise c.err(f"bearing.{b['name']}", "two [[bearing]] tables have this name; each needs its own")
        names.add(b["name"])
        if "stiffness" not in b and "matrix" not in b and "table" not in b:
            raise c.err(f"bearing.{b['name']}", "needs 'stiffness' (per direction), 'matrix' (6x6) or 'table' "
                        "(a coefficient file)")
    _layout(cfg)


def _check_segments(c: ConfigReader, sh: dict, x0: float):
    """``[[shaft.segment]]``: from < to, inside the shaft (x0 .. x0 + length, x0 the propeller's), no overlap."""
    L = x0 + c.positive("length", sh, "shaft.")
    spans = []
    for i, seg in enumerate(sh.get("segment", [])):
        where = f"shaft.segment[{i}]"
        a, b = (c.get(k, ..., float, seg, f"{where}.") for k in ("from", "to"))
        if not (x0 - 1e-12 <= a < b <= L + 1e-12):
            raise c.err(where, f"from = {a:g} m, to = {b:g} m: expected {x0:g} <= from < to <= {L:g} m (the shaft)")
        spans.append((a, b, i))
    spans.sort()
    for (_, b0, i0), (a1, _, i1) in zip(spans[:-1], spans[1:], strict=True):
        if a1 < b0 - 1e-12:
            raise c.err(f"shaft.segment[{i1}]", f"overlaps shaft.segment[{i0}] ({a1:g} m < {b0:g} m)")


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
        if k in pts:
            raise c.err(f"layout.points.{k}", f"names a point the layout already places at x = {pts[k]:g} m "
                        "(from its distances); give this point another name")
        pts[k] = float(v)
    pts["shaft_end"] = x0 + L
    for k, v in pts.items():
        if not (x0 - 1e-12 <= v <= x0 + L + 1e-12):
            raise c.err(f"layout.{k}", f"x = {v:g} m lies outside the shaft ({x0:g} .. {x0 + L:g} m)")
    return pts


#: largest difference (m) between a bearing's ``position`` x and its node's x without ``allow_axial_offset = true``
AXIAL_OFFSET_TOL = 1e-3
#: largest stiffness (N/m, N m/rad) a bearing or motor spring may have: a stiffer one swamps the shaft's own
#: stiffness (1e8 N/m) beyond double precision (at 1e18 every mode came out 0 Hz); rigid directions are not supported
MAX_STIFFNESS = 1e16
#: relative round-off allowed in the eigenvalues of a symmetric bearing matrix (times its largest |entry|)
_PSD_RTOL = 1e-9


def _dir6(c: ConfigReader, value, key: str) -> dict:
    if not isinstance(value, dict):
        raise c.err(key, f"must be a table of directions such as {{ y = 1.1e7, z = 1.1e7 }}, got {value!r}")
    out = {}
    for k, v in value.items():
        if k.lower() not in _lumped.AXES:
            raise c.err(f"{key}.{k}", f"unknown direction; expected one of {', '.join(_lumped.AXES)}")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or v < 0 or np.isnan(v):
            raise c.err(f"{key}.{k}", f"must be a number >= 0, got {v!r}")
        if np.isinf(v):
            raise c.err(f"{key}.{k}", "is inf: rigid directions are not supported; give a large finite value "
                        "(e.g. 1e3 times the stiffest bearing; docs/shaft_model.md, bearings)")
        if v > MAX_STIFFNESS and "stiffness" in key:
            raise c.err(f"{key}.{k}", f"{v:g} is above {MAX_STIFFNESS:g} (N/m or N m/rad): larger values lose the "
                        "model's precision and rigid directions are not supported; give at most 1e16")
        out[k.lower()] = float(v)
    return out


def _rows6(c: ConfigReader, value, key: str) -> np.ndarray:
    """A 6x6 list of lists of finite numbers as a float array; anything else is refused naming ``key``."""
    if isinstance(value, np.ndarray):  # through the API
        value = value.tolist()
    rows = value if isinstance(value, list) else None
    if rows is None or len(rows) != 6 or not all(isinstance(r, list) and len(r) == 6 for r in rows):
        got = f"row lengths {[len(r) if isinstance(r, list) else r for r in rows]}" if rows is not None \
            else f"{value!r}"
        raise c.err(key, f"must be 6 rows of 6 numbers (rows and columns x, y, z, rx, ry, rz), got {got}")
    for i, r in enumerate(rows):
        for j, x in enumerate(r):
            if isinstance(x, bool) or not isinstance(x, (int, float)):
                raise c.err(key, f"entry [{_lumped.AXES[i]}, {_lumped.AXES[j]}] (row {i + 1}, column {j + 1}) "
                            f"must be a number, got {x!r}")
    a = np.array(value, float)
    bad = np.argwhere(~np.isfinite(a))
    if len(bad):
        i, j = bad[0]
        raise c.err(key, f"entry [{_lumped.AXES[i]}, {_lumped.AXES[j]}] (row {i + 1}, column {j + 1}) is "
                    f"{float(a[i, j])}; every entry must be a finite number (rigid directions are not supported)")
    big = np.argwhere(np.abs(a) > MAX_STIFFNESS)
    if len(big) and "damping" not in key:
        i, j = big[0]
        raise c.err(key, f"entry [{_lumped.AXES[i]}, {_lumped.AXES[j]}] (row {i + 1}, column {j + 1}) = "
                    f"{float(a[i, j]):g} is above {MAX_STIFFNESS:g} in size (N/m or N m/rad): larger values lose "
                    "the model's precision and rigid directions are not supported")
    return a


def _passive(c: ConfigReader, a: np.ndarray, key: str, what: str):
    """Refuse a negative diagonal entry, and a symmetric matrix that is not positive semi-definite.

    A passive support stores (stiffness) or dissipates (damping, loss) energy
    ``x^T A x / 2 >= 0`` for every motion x, which needs the symmetric part of
    A positive semi-definite; every diagonal entry >= 0 is the part of that
    checked on any matrix. A non-symmetric matrix (an oil film's circulatory
    cross terms, which draw energy from the rotation) is checked on its
    diagonal only.
    """
    d = np.diagonal(a)
    if np.any(d < 0):
        i = int(np.argmax(d < 0))
        raise c.err(key, f"diagonal entry [{_lumped.AXES[i]}, {_lumped.AXES[i]}] = {d[i]:g} is negative; {what} "
                    "of a passive bearing needs every diagonal entry >= 0")
    scale = float(np.abs(a).max())
    if scale > 0 and np.array_equal(a, a.T):
        lam = np.linalg.eigvalsh(a)
        if lam[0] < -_PSD_RTOL * scale:
            raise c.err(key, f"is symmetric but not positive semi-definite (least eigenvalue {lam[0]:.4g}); {what} "
                        "of a passive bearing needs x^T A x >= 0 for every motion x")


def _matrix6(c: ConfigReader, value, key: str, complex_ok: bool = True) -> np.ndarray:
    """A 6x6 matrix from a TOML table {re = [[..]], im = [[..]]} or a nested list, checked.

    Every entry finite; the real part (and the imaginary part, a hysteretic
    loss) passive in the sense of :func:`_passive`. ``complex_ok=False``
    (a viscous damping matrix) refuses ``im``.
    """
    what = "the stiffness" if complex_ok else "the damping"
    if isinstance(value, dict):
        allowed = ("re", "im") if complex_ok else ("re",)
        for k in value:
            if k not in allowed:
                hint = "" if complex_ok or k != "im" else " (a viscous damping matrix is real; give a loss " \
                    "factor as the imaginary part of matrix)"
                raise c.err(f"{key}.{k}", f"unknown key; allowed: {', '.join(allowed)}{hint}")
        if not value:
            raise c.err(key, f"is empty; give {' and/or '.join(allowed)} (6 rows of 6 numbers each)")
        re = _rows6(c, value["re"], f"{key}.re") if "re" in value else np.zeros((6, 6))
        im = _rows6(c, value["im"], f"{key}.im") if "im" in value else np.zeros((6, 6))
        _passive(c, re, f"{key}.re", what)
        _passive(c, im, f"{key}.im", "the loss (imaginary) part")
        return re + 1j * im
    a = _rows6(c, value, key)
    _passive(c, a, key, what)
    return a.astype(complex)


def bearing_position(c: ConfigReader, b: dict, key: str, x_node: float) -> np.ndarray:
    """The spring point of a ``[[bearing]]`` (m), default the node; an axial offset needs an opt-in.

    ``position`` is absolute (shaft coordinates, x along the axis). Its x may
    differ from the node's by at most :data:`AXIAL_OFFSET_TOL` unless the
    bearing says ``allow_axial_offset = true``: a position such as
    ``[0, 0, -0.05]`` written relative to the node, or ``[1.33, 0, 0]`` for a
    node at 0.33 m, would otherwise become a long rigid arm.
    """
    node = np.array([x_node, 0.0, 0.0])
    pos = c.get("position", node, "vec3", b, f"{key}.")
    if not np.all(np.isfinite(pos)):
        raise c.err(f"{key}.position", f"must be 3 finite numbers (m), got {pos.tolist()}")
    allow = b.get("allow_axial_offset", False)
    if not isinstance(allow, bool):
        raise c.err(f"{key}.allow_axial_offset", f"must be true or false, got {allow!r}")
    dx = float(pos[0] - x_node)
    if abs(dx) > AXIAL_OFFSET_TOL and not allow:
        raise c.err(f"{key}.position", f"x = {pos[0]:g} m is {dx:+g} m from its node at x = {x_node:g} m "
                    f"(more than {AXIAL_OFFSET_TOL * 1e3:g} mm): position is absolute, e.g. "
                    f"[{x_node:g}, {pos[1]:g}, {pos[2]:g}]; set allow_axial_offset = true for a rigid arm along "
                    "the axis, or put a layout point at the bearing")
    return pos
