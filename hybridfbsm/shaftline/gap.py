"""Table 4 gap analysis: which single parameter, scaled by how much, reaches each reference value."""
from __future__ import annotations

import copy
from collections.abc import Iterable

import numpy as np

from ..errors import ConfigError
from .build import build
from .config import _as_config
from .tables import _match, _table4, mode_table, modes_rows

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
