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
              "shear_coefficient", "n_elements", "max_element_length", "segment", "note"},
    "shaft.segment": {"from", "to", "diameter", "inner_diameter", "note"},
    "layout": {"propeller", "propeller_to_stern", "stern_to_intermediate", "intermediate_to_thrust",
               "rigid_coupling", "driven_coupling", "points", "note"},
    "propeller": {"model", "at", "offset", "n_blades", "hub_radius", "tip_radius", "density", "youngs_modulus",
                  "poisson_ratio", "expanded_area_ratio", "pre_twist_deg", "pitch", "mass", "inertia",
                  "diametral_inertia", "thickness_scale", "n_elements", "orders", "torsion", "added_mass", "note"},
    "lumped": {"name", "at", "mass", "inertia", "offset", "note"},
    "motor": {"name", "mass", "inertia", "position", "coupled_to", "coupling_stiffness", "coupling_damping",
              "mount_stiffness", "mount_damping", "mount", "note"},
    "bearing": {"name", "at", "position", "stiffness", "damping", "matrix", "damping_matrix", "table", "note"},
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
        if "stiffness" not in b and "matrix" not in b and "table" not in b:
            raise c.err(f"bearing.{b['name']}", "needs 'stiffness' (per direction), 'matrix' (6x6) or 'table' "
                        "(a coefficient file)")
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
