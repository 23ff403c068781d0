"""The shaft line at speed against ROSS (Rotordynamic Open Source Software, ross-rotordynamics 2.3.0).

The sample shaft line with a rigid propeller (Table 3's whole-propeller mass and inertia), no motor, on its
three bearings grounded (lateral stiffnesses of Table 1; the thrust bearing's axial one), undamped. Both
codes get the same nodes, Timoshenko elements (solid 70 mm steel), disc-like rigid bodies (propeller,
rigid coupling, thrust plate, driven coupling) and bearing springs. Runs when ROSS is installed (the
``test`` extra); hybridfbsm never imports it. Numbers in docs/shaft_model.md ("Against ROSS").
"""
from __future__ import annotations

import copy
import warnings
from pathlib import Path

import numpy as np
import pytest

from hybridfbsm import shaftline

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data" / "propeller_shaft.toml"
SPEEDS = (1000.0, 3000.0, 6000.0)


def rigid_config() -> dict:
    cfg = copy.deepcopy(shaftline.load_config(SAMPLE))
    p = cfg["propeller"]
    cfg["propeller"] = {"model": "rigid", "at": p["at"], "mass": p["mass"], "inertia": p["inertia"],
                        "diametral_inertia": "mean"}
    cfg.pop("motor")
    cfg["damping"] = {"kind": "none"}
    cfg["_source"] = "<rigid propeller, grounded bearings>"
    return cfg


def lateral_pairs(freq, whirl, n=3):
    """The first ``n`` (backward, forward) pairs from frequency-sorted modes with whirl labels."""
    b = [f for f, w in zip(freq, whirl, strict=True) if str(w).lower() == "backward"][:n]
    f = [f for f, w in zip(freq, whirl, strict=True) if str(w).lower() == "forward"][:n]
    return np.array(b), np.array(f)


def ross_rotor(cfg):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rs = pytest.importorskip("ross")
        model = shaftline.build(cfg, "grounded")
        xs = np.array([model.nodes[n][0] for n in model.shaft_nodes])
        node = {k: v - 1 for k, v in model.named_nodes.items() if v <= len(xs)}
        sh = cfg["shaft"]
        steel = rs.Material(name="hybridfbsm_steel", rho=sh["density"], E=sh["youngs_modulus"],
                            Poisson=sh["poisson_ratio"])
        shaft = [rs.ShaftElement(L=float(b - a), idl=0.0, odl=sh["diameter"], material=steel, shear_effects=True,
                                 rotary_inertia=True, gyroscopic=True) for a, b in zip(xs[:-1], xs[1:], strict=True)]
        p = cfg["propeller"]
        disks = [rs.DiskElement(n=0, m=p["mass"], Id=0.5 * (p["inertia"][1] + p["inertia"][2]), Ip=p["inertia"][0])]
        disks += [rs.DiskElement(n=node[it["at"]], m=it["mass"], Id=it["inertia"][1], Ip=it["inertia"][0])
                  for it in cfg["lumped"]]
        bearings = [rs.BearingElement(n=node[b["at"]], kxx=b["stiffness"]["y"], kyy=b["stiffness"]["z"],
                                      kzz=b["stiffness"].get("x", 0.0), cxx=0.0) for b in cfg["bearing"]]
        return rs.Rotor(shaft, disks, bearings)


def ross_pairs(rotor, rpm):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = rotor.run_modal(speed=rpm * 2 * np.pi / 60, num_modes=30)
        return lateral_pairs(m.wd / (2 * np.pi), m.whirl_direction())


def ross_standstill(rotor, n=3):
    """ROSS's first ``n`` lateral frequencies at standstill, one per degenerate pair.

    At 0 rpm the two members of a pair are degenerate, so their whirl labels are arbitrary (they
    changed with the BLAS thread count); each pair is one frequency here, found by its twin.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        f = np.sort(rotor.run_modal(speed=0.0, num_modes=30).wd / (2 * np.pi))
    twins = [a for a, b in zip(f[:-1], f[1:], strict=True) if a > 1e-3 and abs(b - a) <= 1e-6 * b]
    return np.array(twins[:n])


def test_whirl_frequencies_agree_with_ross():
    cfg = rigid_config()
    rotor = ross_rotor(cfg)
    # standstill: the difference of the two models (mesh, shear coefficient, element) bounds the rest
    r_b0 = ross_standstill(rotor)
    assert len(r_b0) == 3
    ours = shaftline.build(cfg, "grounded").eigen(fmax=120).freq_hz
    ours0 = np.array([ours[np.argmin(np.abs(ours - f))] for f in r_b0])
    standstill = np.max(np.abs(ours0 / r_b0 - 1))
    for rpm in SPEEDS:
        cm = shaftline.build(cfg, "grounded", speed_rpm=rpm).complex_modes(fmax=150, damped=False)
        o_b, o_f = lateral_pairs(cm.freq_hz, cm.whirl)
        r_b, r_f = ross_pairs(rotor, rpm)
        np.testing.assert_allclose(o_f - o_b, r_f - r_b, rtol=0.05)               # the gyroscopic split
        np.testing.assert_allclose(o_b, r_b, rtol=standstill + 0.005)
        np.testing.assert_allclose(o_f, r_f, rtol=standstill + 0.005)
        assert np.all(o_f - o_b > 0)                                                 # forward above backward
