"""Modes of the shaft model with labels, and the reference (Table 4) frequencies they match."""
from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from ..fe.config import ConfigReader
from ..fe.model import FEModel
from .build import build
from .config import LABELS, _as_config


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
    from ..fe.blade import classify_blade_mode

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
    solve_to = None
    if model.n_dof > model.dense_limit and fmax is None:
        raise ConfigError(f"{cfg['_source']}: the model has {model.n_dof} DOFs (more than {model.dense_limit}, "
                          "solved sparse): give the highest frequency, --fmax of `modes` or [modes] fmax")
    if model.n_dof > model.dense_limit:
        # the sparse solver finds modes up to a limit: fmax, raised to 1.5 x the Table 4 values shown beyond it
        refs = [r.get("harmonic_hz") or 0.0 for r in cfg.get("reference", {}).get("table4", [])]
        solve_to = max([float(fmax)] + [1.5 * float(f) for f in refs])
    rows = attach_table4(mode_table(model, fmax=solve_to), cfg)
    if fmax is None:
        return rows
    out = [r for r in rows if r["frequency_hz"] <= fmax]
    for r in rows:
        if r["frequency_hz"] > fmax and "table4_hz" in r:
            r["beyond_fmax"] = True
            out.append(r)
    return out
