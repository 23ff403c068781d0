"""Regenerate every sample data file, deterministically, from a richer truth than the prediction uses.

    python sample_data/make_sample_data.py            # writes into sample_data/

What it writes (channel tables, units, frames and every error source with its
size: docs/sample_data.md):

- ``hull_measured.uff`` / ``hull_measured.h5``: "measured" FRFs of the hull
  stand-in with flexible bearing seats, lab-style: accelerance in g/N,
  0-250 Hz in 0.25 Hz lines, sensors and impacts around the three seats (a
  virtual point is needed) and on the hull, H1 estimate and coherence.
- ``hull_channels.csv``: every channel and impact with its *nominal*
  position and direction (what the lab believes; a virtual-point job needs it).
- ``assembly_test.uff`` / ``assembly_test.csv``: a "test" of the assembled
  hull + propeller shaft, measured the same way.
- ``assembly_modal.uff`` / ``assembly_modal.csv``: the experimental modal
  fit of ``assembly_test.uff`` in 2-250 Hz, made by
  ``hybridfbsm.modal_id.identify_modes`` (no truth goes into it).
- ``assembly_truth.json``: the hidden truth (seeds, bearing factors and loss
  factors, seat structure, sensor masses, position, orientation and
  calibration errors, hammer tilts, H1 and window settings, true modes).

The truth (``samplegen.truth``) has flexible seat frames, accelerometer
masses, structural and joint damping and bearings off nominal; its FRFs are a
direct sparse solve of the full model (all modes, in band and above). The
test (``samplegen.lab``) adds sensor position, orientation and calibration
errors, hammer tilt, an exponential window and an H1 estimate from simulated
hits with input and output noise. Fixed seeds: the same command gives
byte-identical files. ``setup()`` returns the models and layouts for tests
that want the noise-free truth; ``monolithic()`` is the plain nominal
hull + shaft model (rigid seats, modal damping) that tests of the coupling use.
"""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
for _p in (ROOT, HERE):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

from samplegen import lab  # noqa: E402
from samplegen import truth as tr  # noqa: E402
from samplegen.labuff import write_lab_uff  # noqa: E402

from hybridfbsm import hull, shaftline  # noqa: E402
from hybridfbsm.dofs import Dof, DofTable  # noqa: E402
from hybridfbsm.fe.lumped import offset_transform  # noqa: E402
from hybridfbsm.fe.model import Damping, FEModel  # noqa: E402
from hybridfbsm.frf import FRF, G0  # noqa: E402

HULL_TOML = HERE / "hull_standin.toml"
SHAFT_TOML = HERE / "propeller_shaft.toml"
SEED = 2018_1153                      # the study's doi suffix; any fixed number would do
FREQ = np.arange(1001) * 0.25         # 0 ... 250 Hz, 0.25 Hz lines (the lab grid)
# independent random streams (SeedSequence(SEED).spawn), so that one part can change without moving the others
STREAMS = ("hull_test_instruments", "assembly_test_instruments", "hull_test_h1", "assembly_test_h1")

# the nominal-bearing helper monolithic() (used by tests of the coupling formula, not by the data any more)
BEARING_FACTORS = {"stern_bearing": 1.08, "intermediate_bearing": 0.94, "thrust_bearing": 1.05}
SEAT_OF_BEARING = tr.SEAT_OF_BEARING
#: the modal fit of the assembly test: identify_modes on the written test file, in the job's band, with
#: per-output rms weighting (see docs/sample_data.md); ``visible_share`` only sorts the truth's modes
#: into those the test excites and sees (test_visible_modes_hz in the truth), for checking a fit
MODAL_FIT = {"band_hz": (2.0, 250.0), "estimator": "hybridfbsm.modal_id.identify_modes", "weighting": "rms",
             "scaling": "mass (driving points 1:+X, 1:+Y)", "visible_share": 0.05}

# seat instrumentation, offsets from the seat centre in the hull frame (m)
SEAT_SENSORS = [(0.10, 0.06, 0.00), (-0.09, 0.07, 0.04), (0.02, 0.11, -0.08)]      # triaxial, +X +Y +Z
SEAT_IMPACTS = [((0.11, 0.04, 0.00), (-1, 0, 0)), ((0.00, 0.12, 0.05), (0, -1, 0)),
                ((0.06, 0.05, 0.10), (0, 0, -1)), ((-0.11, 0.09, 0.02), (1, 0, 0)),
                ((0.09, 0.10, -0.05), (0, -1, 0)), ((-0.07, 0.05, -0.10), (0, 0, 1))]
# hull points: stations along z (nearest beam node is used); top points 1001..1010
# read +Y (and +Z where listed), side points 1011..1020 read +X (-X on the port side)
HULL_STATIONS = [0.0, 2.0, 4.2, 6.0, 8.2, 10.0, 12.3, 14.1, 16.3, 18.58]
TOP_WITH_Z = {1001, 1010}
PORT_SIDE = {1013, 1017}
# shaft channels of the assembly test (shaft model labels and frame)
SHAFT_OUTPUTS = ["1:+X", "1:+Y", "1:+Z", "2:+X", "2:+Y", "11:+X", "11:+Y", "15:+X", "15:+Y",
                 "6:+Y", "13:+Y", "18:+X", "18:+Y", "100:+X", "100:+Y"]
SHAFT_INPUTS = ["1:+X", "1:+Y"]

_AX = {(1, 0, 0): "+X", (-1, 0, 0): "-X", (0, 1, 0): "+Y", (0, -1, 0): "-Y", (0, 0, 1): "+Z", (0, 0, -1): "-Z"}


# ----------------------------------------------------------------------------- channels
def hull_channels(model: FEModel) -> dict:
    """The hull test layout: seat sensors, seat impacts and hull points.

    Returns ``{"outputs": [...], "inputs": [...], "nodes": {id: xyz}}``;
    each channel is a dict with ``label`` ("101:+X"), ``node``, ``position``
    (hull frame, m), ``direction`` (unit vector), ``attach`` (the model node
    it is rigidly tied to), ``role`` and ``seat``.
    """
    outs, ins, nodes = [], [], {}
    for k, (seat, nid) in enumerate((("stern", 91), ("intermediate", 92), ("thrust", 93)), start=1):
        c = np.asarray(model.nodes[nid])
        nodes[nid] = c
        for j, r in enumerate(SEAT_SENSORS, start=1):
            n = 100 * k + j
            p = c + np.asarray(r)
            nodes[n] = p
            for d in ((1, 0, 0), (0, 1, 0), (0, 0, 1)):
                outs.append(dict(label=f"{n}:{_AX[d]}", node=n, position=p, direction=np.asarray(d, float),
                                 attach=nid, role="seat sensor", seat=seat))
        for j, (r, d) in enumerate(SEAT_IMPACTS, start=11):
            n = 100 * k + j
            p = c + np.asarray(r)
            nodes[n] = p
            ins.append(dict(label=f"{n}:{_AX[d]}", node=n, position=p, direction=np.asarray(d, float),
                            attach=nid, role="seat impact", seat=seat))
    zs = hull.node_positions(model.config)
    for i, zt in enumerate(HULL_STATIONS):
        bn = int(np.argmin(np.abs(zs - zt))) + 1
        z = zs[bn - 1]
        R = 0.5 * hull.diameter_at(model.config, z)
        top, side = 1001 + i, 1011 + i
        nodes[top] = np.array([0.0, R, z])
        sx = -R if side in PORT_SIDE else R
        nodes[side] = np.array([sx, 0.0, z])
        dirs = [(0, 1, 0)] + ([(0, 0, 1)] if top in TOP_WITH_Z else [])
        for d in dirs:
            outs.append(dict(label=f"{top}:{_AX[d]}", node=top, position=nodes[top], direction=np.asarray(d, float),
                             attach=bn, role="hull point", seat=""))
        d = (-1, 0, 0) if side in PORT_SIDE else (1, 0, 0)
        outs.append(dict(label=f"{side}:{_AX[d]}", node=side, position=nodes[side], direction=np.asarray(d, float),
                         attach=bn, role="hull point", seat=""))
    return {"outputs": outs, "inputs": ins, "nodes": nodes}


def channel_matrix(dofs: DofTable, node_xyz, channels: list[dict], group: str = "") -> np.ndarray:
    """Rows mapping model DOFs to channel readings (rigid offset from ``attach``).

    ``reading = e . (u_N + theta_N x (p - x_N))`` for a channel at ``p`` with
    unit direction ``e`` tied to node N.
    """
    S = np.zeros((len(channels), len(dofs)))
    for i, ch in enumerate(channels):
        n = ch["attach"]
        T = offset_transform(np.asarray(ch["position"]) - np.asarray(node_xyz[n]))
        row = np.asarray(ch["direction"]) @ T[:3]
        idx, _ = dofs.locate([Dof(n, a, 1, group) for a in range(6)])
        S[i, idx] = row
    return S


def dof_table(channels: list[dict], group: str = "") -> DofTable:
    """DOF table of channels (labels as written, with their positions)."""
    out = []
    for ch in channels:
        d = Dof.parse(ch["label"])
        out.append(Dof(d.node, d.axis, d.sign, group, tuple(float(v) for v in ch["position"])))
    return DofTable(out)


# ----------------------------------------------------------------------------- models
def modal_C(model: FEModel) -> np.ndarray:
    """Dense viscous matrix equivalent to the model's modal damping (all modes)."""
    e = model.eigen()
    if not e.complete:
        raise RuntimeError(f"{model.name}: modal damping needs every mode")
    z = model.damping.ratios(2 * np.pi * e.freq_hz)
    MP = model.M @ e.shapes
    return (MP * (2 * z * 2 * np.pi * e.freq_hz)) @ MP.T


def monolithic(hull_model: FEModel, shaft_model: FEModel, factors: dict = BEARING_FACTORS):
    """Hull + free shaft joined by the bearing connectors, as one FE model.

    Shaft DOFs keep the shaft frame and the group ``shaft``; hull DOFs the
    hull frame and the group ``hull``. A bearing acting along shaft axis a
    joins shaft DOF a to the seat's motion along ``R[:, a]`` (hull = R @
    shaft), at the bearing point (which coincides with the seat centre).
    Damping: each substructure's own modal damping as a viscous matrix
    (block-diagonal C), so FBS of the two substructures' FRFs gives the same
    answer.

    Returns ``(model, info)``: an :class:`FEModel` with dense-derived sparse
    M, K, C and ``info`` with the connector stiffnesses used.
    """
    Rm = hull.R_SHAFT_TO_HULL
    R6 = sla.block_diag(Rm, Rm)
    nh, ns = hull_model.n_dof, shaft_model.n_dof
    n = nh + ns
    M = sla.block_diag(hull_model.M.toarray(), shaft_model.M.toarray())
    K = sla.block_diag(hull_model.K.toarray(), shaft_model.K.toarray())
    C = sla.block_diag(modal_C(hull_model), modal_C(shaft_model))
    dofs = DofTable(list(hull_model.dofs) + list(shaft_model.dofs))
    info = []
    for con in shaftline.connectors(shaft_model.config):
        seat = SEAT_OF_BEARING[con.name]
        f = factors[con.name]
        p_hull = hull.shaft_to_hull(con.position.tolist(), hull_model.config)
        if not np.allclose(p_hull, hull_model.nodes[seat], atol=1e-9):
            raise RuntimeError(f"{con.name} at {p_hull} is not at seat {seat} {hull_model.nodes[seat]}")
        Ts = offset_transform(con.offset)
        i_s, _ = dofs.locate([Dof(con.node_id, a, 1, shaft_model.group) for a in range(6)])
        i_h, _ = dofs.locate([Dof(seat, a, 1, hull_model.group) for a in range(6)])
        used = []
        for dname, a in zip(con.directions, con.axes, strict=True):
            k = float(con.stiffness[a, a].real)
            b = np.zeros(n)
            b[i_s] += Ts[a]                     # shaft point motion along shaft axis a
            b[i_h] -= R6[:, a]                  # seat motion along the same physical direction
            K += (f * k) * np.outer(b, b)
            used.append({"direction_shaft": dname, "direction_hull": _AX[tuple(int(v) for v in R6[:3, a % 3])]
                         if a < 3 else "R" + _AX[tuple(int(v) for v in R6[3:, a])][1:],
                         "nominal": k, "factor": f, "used": f * k})
        info.append({"bearing": con.name, "shaft_node": con.node_id, "hull_seat_node": seat,
                     "position_shaft": con.position.tolist(), "position_hull": p_hull.tolist(), "stiffness": used})
    nodes = {}
    model = FEModel(M=sp.csr_matrix(M), K=sp.csr_matrix(K), C=sp.csr_matrix(C), H=None, dofs=dofs, nodes=nodes,
                    elements=[], T=sp.identity(n, format="csr"), full_keys=[d.key for d in dofs],
                    damping=Damping(), name="hull + shaft (monolithic test)")
    return model, info


# ----------------------------------------------------------------------------- the truth and the two tests
def seat_points(lay: dict) -> dict:
    """``{seat centre: {point node: nominal xyz}}``: the seat sensors and impact points of each seat."""
    out = {}
    for ch in lay["outputs"] + lay["inputs"]:
        if ch["seat"]:
            out.setdefault(ch["attach"], {})[ch["node"]] = np.asarray(lay["nodes"][ch["node"]], float)
    return out


def _truth_attach(ch: dict) -> int:
    """The truth node a channel sits on: its own seat-frame node, or the hull beam node under a hull point."""
    return ch["node"] if ch["role"] in ("seat sensor", "seat impact") else ch["attach"]


def shaft_channels(S: FEModel, labels: list[str]) -> list[dict]:
    """Shaft channels (shaft frame) in the same form as :func:`hull_channels`."""
    out = []
    for text in labels:
        d = Dof.parse(text)
        out.append(dict(label=text, node=d.node, position=np.asarray(S.nodes[d.node], float),
                        direction=d.sign * np.eye(3)[d.axis], attach=d.node, role="shaft", seat="", group=S.group))
    return out


def instrument(rng: np.random.Generator, outputs: list[dict], inputs: list[dict], errors: dict) -> dict:
    """Mount the sensors and hit the impacts of one test: masses, true positions and directions, calibration."""
    sensors, chans = {}, []
    for ch in outputs:
        key = (ch.get("group", "hull"), ch["node"])
        if key not in sensors:
            sensors[key] = lab.draw_sensor(rng, ch["node"], key[0], _truth_attach(ch), ch["position"], errors)
        s = sensors[key]
        chans.append(dict(ch, group=key[0], true_position=s["position"], true_direction=s["Q"] @ ch["direction"]))
    cal = lab.draw_calibration(rng, len(outputs), errors["calibration"])
    hits = []
    for ch in inputs:
        imp = lab.draw_impact(rng, ch["label"], ch["position"], ch["direction"], errors)
        hits.append(dict(ch, group=ch.get("group", "hull"), true_position=imp["position"],
                         true_direction=imp["direction"], record=imp["record"]))
    hammer = float(lab.draw_calibration(rng, 1, errors["hammer_calibration"])[0])
    return {"sensors": list(sensors.values()), "outputs": chans, "inputs": hits, "cal_out": cal, "cal_in": hammer}


def rows(model: tr.TruthModel, chans: list[dict]) -> np.ndarray:
    """Truth rows of channels (true position and direction, on the truth node)."""
    return np.array([model.point_row(c["group"], _truth_attach(c), c["true_position"], c["true_direction"])
                     for c in chans])


def setup(seed: int = SEED, errors: dict = lab.ERRORS, seat: dict = tr.SEAT) -> dict:
    """Models, layouts, drawn errors and truth models of both tests (no FRFs yet).

    Returns a dict with ``hull_model``, ``shaft_model``, ``layout`` (nominal
    hull test), ``rngs`` and per test (``"hull"``, ``"assembly"``):
    ``model`` (:class:`samplegen.truth.TruthModel`), ``So``/``Si`` (truth
    rows), ``outputs``/``inputs`` (channel dicts), ``sensors``, ``cal_out``,
    ``cal_in``.
    """
    H = hull.build(HULL_TOML)
    S = shaftline.build(SHAFT_TOML, bearings="free")
    lay = hull_channels(H)
    seqs = np.random.SeedSequence(seed).spawn(len(STREAMS))
    rngs = {name: np.random.default_rng(s) for name, s in zip(STREAMS, seqs, strict=True)}
    seats = seat_points(lay)
    ctx = {"hull_model": H, "shaft_model": S, "layout": lay, "rngs": rngs, "seat_points": seats}
    hull_pts = [c for c in lay["outputs"] if c["role"] == "hull point"]
    plans = {"hull": (lay["outputs"], lay["inputs"], None),
             "assembly": (shaft_channels(S, SHAFT_OUTPUTS) + hull_pts, shaft_channels(S, SHAFT_INPUTS), S)}
    for name, (outs, ins, shaft) in plans.items():
        t = instrument(rngs[f"{name}_test_instruments"], outs, ins, errors)
        t["model"] = tr.build_truth(H, seats, t["sensors"], shaft_model=shaft, seat=seat)
        t["So"], t["Si"] = rows(t["model"], t["outputs"]), rows(t["model"], t["inputs"])
        ctx[name] = t
    return ctx


ZERO_ERRORS = {"sensor_mass_g": (0.0, 0.0), "sensor_position_mm": 0.0, "sensor_orientation_deg": (0.0, 0.0),
               "calibration": 0.0, "hammer_calibration": 0.0, "impact_position_mm": 0.0, "hammer_tilt_deg": (0.0, 0.0)}


def clean_frf(ctx: dict, test: str, freq, sigma: float = 0.0) -> FRF:
    """Noise-free truth FRF (accelerance, SI) of one test with the nominal labels and coordinates.

    ``sigma`` is the window decay (``lab.window_sigma()`` for the windowed
    truth the files are estimated from; 0 for the plain FRF).
    """
    t = ctx[test]
    A = tr.accelerance(t["model"], t["So"], t["Si"], freq, sigma)
    return FRF(np.asarray(freq, float), A, _dofs(t["outputs"]), _dofs(t["inputs"]), "accelerance",
               source=f"{test} test truth (clean)")


# ----------------------------------------------------------------------------- main
def _file_size(p: Path) -> str:
    return f"{p.stat().st_size / 1e6:.2f} MB"


def _channel_table(lay: dict, H: FEModel):
    import pandas as pd

    out = []
    for role, chans in (("output", lay["outputs"]), ("input", lay["inputs"])):
        for ch in chans:
            out.append(dict(role=role, label=ch["label"], node=ch["node"], kind=ch["role"], seat=ch["seat"],
                            x=ch["position"][0], y=ch["position"][1], z=ch["position"][2],
                            dx=ch["direction"][0], dy=ch["direction"][1], dz=ch["direction"][2],
                            attached_to=ch["attach"]))
    for nid, nm in ((91, "stern seat centre"), (92, "intermediate seat centre"), (93, "thrust seat centre")):
        p = H.nodes[nid]
        out.append(dict(role="reference", label=f"{nid}", node=nid, kind=nm, seat=nm.split()[0], x=p[0], y=p[1],
                        z=p[2], dx=0.0, dy=0.0, dz=0.0, attached_to=nid))
    return pd.DataFrame(out)


def _dofs(chans: list[dict]) -> DofTable:
    out = []
    for ch in chans:
        d = Dof.parse(ch["label"])
        out.append(Dof(d.node, d.axis, d.sign, ch.get("group", "hull"), tuple(float(v) for v in ch["position"])))
    return DofTable(out)


def true_modes(t: dict, A: np.ndarray) -> dict:
    """The assembly truth's modes, and those of them the test excites and sees (for checking a fit).

    A mode is "visible" when its resonant accelerance sum_o |phi_o| sum_i |phi_i| / (2 zeta) is more
    than ``visible_share`` of the measured sum over all channels at its frequency.
    """
    lam, phi, zeta_all = tr.undamped_modes(t["model"])
    f_all = np.sqrt(lam) / (2 * np.pi)
    lo, hi = MODAL_FIT["band_hz"]
    sel = np.flatnonzero((f_all >= lo) & (f_all <= hi))
    So, Si = t["So"], t["Si"]
    lines = np.abs(FREQ[:, None] - f_all[sel][None, :]).argmin(axis=0)
    resonant = np.abs(So @ phi[:, sel]).sum(axis=0) * np.abs(Si @ phi[:, sel]).sum(axis=0) / (2 * zeta_all[sel])
    sel = sel[resonant > MODAL_FIT["visible_share"] * np.abs(A[lines]).sum(axis=(1, 2))]
    return {"assembly_modes_hz": [round(float(v), 4) for v in f_all[(f_all > 0) & (f_all <= 260)]],
            "assembly_modes_above_band": {"count_250_to_1000_hz": int(((f_all > 250) & (f_all <= 1000)).sum()),
                                          "highest_hz": round(float(f_all.max()), 1)},
            "assembly_rigid_body_modes": int((lam == 0).sum()),
            "test_visible_modes_hz": [round(float(v), 4) for v in f_all[sel]],
            "test_visible_modes_damping": [round(float(v), 6) for v in zeta_all[sel]]}


def write_modal_fit(out_dir: Path) -> object:
    """Fit modes to ``assembly_test.uff`` in ``out_dir`` and write ``assembly_modal.uff`` / ``.csv`` there.

    The fit is :func:`hybridfbsm.modal_id.identify_modes` on the file as written (what a lab's
    modal analysis would see), band and weighting from :data:`MODAL_FIT`, with the damping of the
    test's exponential window taken out (``lab.window_sigma()``, as a lab corrects for its own
    window); the shapes are mass-normalised through the driving points. Returns the ModalEstimate.
    """
    from dataclasses import replace

    from hybridfbsm import importers
    from hybridfbsm.modal_id import identify_modes, write_shapes

    os.environ.setdefault("SOURCE_DATE_EPOCH", "1544140800")  # fixed UFF time stamps, as in main()
    test = importers.read(Path(out_dir) / "assembly_test.uff")
    est = identify_modes(test, band=MODAL_FIT["band_hz"], weighting=MODAL_FIT["weighting"],
                         window_decay=lab.window_sigma())
    est = replace(est, source="assembly_test.uff, hybridfbsm.modal_id.identify_modes 2-250 Hz")  # no local path
    for name in ("assembly_modal.uff", "assembly_modal.csv"):
        write_shapes(est, Path(out_dir) / name, scaling="mass")
    return est


def _test_record(t: dict) -> dict:
    return {"sensors": [s["record"] for s in t["sensors"]],
            "calibration": {c["label"] if c.get("group", "hull") == "hull" else f"{c['group']}/{c['label']}":
                            round(float(k), 6) for c, k in zip(t["outputs"], t["cal_out"], strict=True)},
            "impacts": [c["record"] for c in t["inputs"]], "hammer_calibration": round(t["cal_in"], 6),
            "n_sensors": len(t["sensors"]), "sensor_mass_total_kg": round(sum(s["mass_kg"] for s in t["sensors"]), 4)}


def write_operational(out_dir: Path = HERE, ctx: dict | None = None) -> dict:
    """Write ``operational.uff`` (the lab's order spectra, g) and ``operational_truth.json`` (true forces).

    The run, its excitation and noise are stated in :mod:`samplegen.operation`; its random numbers come
    from their own seeds, so the other sample files do not move.
    """
    from samplegen import operation

    from hybridfbsm.importers import operational as opio

    ctx = ctx or setup()
    r = operation.run(ctx)
    data = opio.OperationalData(operation.SPEEDS_RPM, "order", operation.ORDERS, r["channels"], r["measured"],
                                spectrum="order", unit="g", variance=r["variance"],
                                source="operational run of the sample (simulated)")
    opio.write(data, Path(out_dir) / "operational.uff", unit="g")
    rows = [{k: v for k, v in x.items() if k in ("bearing", "direction_shaft", "seat", "row")} for x in r["rows"]]
    truth = {"generator": "sample_data/make_sample_data.py write_operational (samplegen/operation.py)",
             "excitation": {"hub_node": operation.HUB_NODE, "directions": ["+X axial", "+Y lateral"],
                            "at_rpm": operation.EXCITATION_RPM, "scaling": "(rpm / at_rpm)^2",
                            "amplitudes_N": {str(k): list(v) for k, v in operation.EXCITATION_N.items()}},
             "noise": operation.NOISE, "speeds_rpm": operation.SPEEDS_RPM.tolist(), "orders": operation.ORDERS.tolist(),
             "rows": rows, "sensors": "the hull test's (hull_measured.uff): same masses, positions, calibration",
             "forces_on_hull_N": {"re": np.round(r["forces"].real, 6).tolist(),
                                  "im": np.round(r["forces"].imag, 6).tolist(),
                                  "shape": "speeds x orders x rows, hull frame, force of the bearing on the seat"},
             "hub_forces_N": {"re": np.round(r["hub"].real, 6).tolist(), "im": np.round(r["hub"].imag, 6).tolist(),
                              "shape": "speeds x orders x (+X, +Y) shaft frame"}}
    with open(Path(out_dir) / "operational_truth.json", "w") as fh:
        json.dump(truth, fh, indent=1)
        fh.write("\n")
    return truth


def main(out_dir: Path = HERE) -> dict:
    """Write every sample file into ``out_dir``; returns the truth dict (also written as JSON)."""
    from hybridfbsm import importers

    t0 = time.time()
    os.environ.setdefault("SOURCE_DATE_EPOCH", "1544140800")  # fixed UFF time stamps: identical files every run
    out_dir = Path(out_dir)
    ctx = setup()
    H, lay, rngs = ctx["hull_model"], ctx["layout"], ctx["rngs"]
    sigma = lab.window_sigma()

    # ---------------------------------------------------------------- 1-2: hull measured
    th = ctx["hull"]
    A = tr.accelerance(th["model"], th["So"], th["Si"], FREQ, sigma)            # (m/s^2)/N, windowed truth
    A_meas, coh = lab.h1_estimate(A, FREQ, rngs["hull_test_h1"], th["cal_out"], th["cal_in"])
    coh = np.round(coh, 4)                                                       # a lab prints 4 decimals
    outs, ins = _dofs(lay["outputs"]), _dofs(lay["inputs"])
    write_lab_uff(out_dir / "hull_measured.uff", "hull stand-in, hammer test (simulated)",
                  "hybridfbsm sample data: hull_standin.toml, seats 91-93, accelerance g/N", lay["nodes"], outs, ins,
                  A_meas / G0, FREQ)
    # the HDF5 copy: the same (single-precision g/N) values in SI, the lab's labels, plus the coherence
    data_g = (A_meas / G0).astype(np.complex64).astype(np.complex128)
    frf = FRF(FREQ, data_g * G0, outs, ins, "accelerance", coherence=coh,
              source="hull_measured (simulated hammer test)")
    importers.write(frf, out_dir / "hull_measured.h5", dtype="complex64", compression="gzip")
    _channel_table(lay, H).to_csv(out_dir / "hull_channels.csv", index=False, float_format="%.6g")

    # ---------------------------------------------------------------- 3: assembly test
    ta = ctx["assembly"]
    A_a = tr.accelerance(ta["model"], ta["So"], ta["Si"], FREQ, sigma)
    A_a_meas, coh_a = lab.h1_estimate(A_a, FREQ, rngs["assembly_test_h1"], ta["cal_out"], ta["cal_in"])
    coh_a = np.round(coh_a, 4)
    outs_a, ins_a = _dofs(ta["outputs"]), _dofs(ta["inputs"])
    nodes_a = {c["node"]: tuple(c["position"]) for c in ta["outputs"] + ta["inputs"]}
    write_lab_uff(out_dir / "assembly_test.uff", "hull + propeller shaft, assembly test (simulated)",
                  "shaft nodes 1-100: shaft frame; hull nodes 1001-1020: hull frame; accelerance g/N",
                  nodes_a, outs_a, ins_a, A_a_meas / G0, FREQ, entities=lambda d: d.group.upper(), coherence=coh_a)
    frf_a = FRF(FREQ, A_a_meas, outs_a, ins_a, "accelerance", coherence=coh_a, source="assembly_test (simulated)")
    importers.write(frf_a, out_dir / "assembly_test.csv", layout="wide", digits=6)

    # ---------------------------------------------------------------- 4: modal fit
    write_modal_fit(out_dir)
    modes_truth = true_modes(ta, A_a)

    # ---------------------------------------------------------------- truth sidecar
    bearing_factors = {b: {d: v["factor"] for d, v in dirs.items()} for b, dirs in tr.BEARINGS.items()}
    truth = {
        "generator": "sample_data/make_sample_data.py (+ sample_data/samplegen/)", "seed": SEED,
        "random_streams": list(STREAMS),
        "frequency_grid_hz": {"start": float(FREQ[0]), "step": 0.25, "lines": len(FREQ)},
        "hull_config": "sample_data/hull_standin.toml", "shaft_config": "sample_data/propeller_shaft.toml",
        "bearing_factors": bearing_factors,
        "bearing_loss_factors": {b: {d: v["loss"] for d, v in dirs.items()} for b, dirs in tr.BEARINGS.items()},
        "connectors": ta["model"].info["connectors"],
        "motor_mount": "k2 grounded (as in propeller_shaft.toml)",
        "frame": {"R_shaft_to_hull": hull.R_SHAFT_TO_HULL.tolist(), "shaft_origin_in_hull": [0.0, -0.25, 0.5]},
        "seat_structure": {**tr.SEAT, "bars": {str(k): v for k, v in th["model"].info["seat_bars"].items()},
                           "note": "solid steel bars: seat centre to every seat point, and each point to its "
                                   "nearest neighbours; a point mass on every point node"},
        "damping": {"loss_factors": tr.LOSS, "bearings": "see bearing_loss_factors",
                    "note": "structural (hysteretic) damping K (1 + i eta); the prediction's shaft model has "
                            "1 % modal viscous damping, its bearings none"},
        "errors": lab.ERRORS, "h1": lab.H1, "window_sigma_per_s": round(sigma, 6),
        "truth_frf": "direct sparse solve of the full truth model at s = i w + sigma (every mode)",
        "hull_test": _test_record(th), "assembly_test": _test_record(ta),
        "modal_fit": {k: list(v) if isinstance(v, tuple) else v for k, v in MODAL_FIT.items()},
        **modes_truth,
        "hull_modes_hz": [round(float(v), 4) for v in H.eigen().freq_hz if 0 < v <= 260],
        "hull_mass_kg": hull.mass_budget(HULL_TOML),
    }
    with open(out_dir / "assembly_truth.json", "w") as fh:
        json.dump(truth, fh, indent=1)
        fh.write("\n")
    write_operational(out_dir, ctx)
    files = ["hull_measured.uff", "hull_measured.h5", "hull_channels.csv", "assembly_test.uff", "assembly_test.csv",
             "assembly_modal_shapes.csv", "assembly_modal.uff", "assembly_modal.csv", "assembly_truth.json",
             "operational.uff", "operational_truth.json"]
    for name in files:
        print(f"{name:26s} {_file_size(out_dir / name)}")
    print(f"done in {time.time() - t0:.1f} s")
    return truth


if __name__ == "__main__":
    if "--operational-only" in sys.argv:  # only operational.uff and operational_truth.json
        args = [a for a in sys.argv[1:] if a != "--operational-only"]
        write_operational(Path(args[0]) if args else HERE)
    elif "--modal-only" in sys.argv:  # refit assembly_modal.* from the stored assembly_test.uff
        args = [a for a in sys.argv[1:] if a != "--modal-only"]
        print(write_modal_fit(Path(args[0]) if args else HERE))
    else:
        main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
