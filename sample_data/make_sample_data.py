"""Regenerate every sample data file from the models, deterministically.

    python sample_data/make_sample_data.py            # writes into sample_data/

What it writes (see docs/sample_data.md for the channel tables, units,
frames and noise model):

- ``hull_measured.uff`` / ``hull_measured.h5``: "measured" FRFs of the hull
  stand-in (hybridfbsm.hull, ``hull_standin.toml``), lab-style: accelerance
  in g/N, 0-250 Hz in 0.25 Hz lines, sensors and impacts around the three
  bearing seats (a virtual point is needed) and on the hull, output noise
  and a coherence.
- ``hull_channels.csv``: every channel and impact with its position and
  direction (what a virtual-point job needs).
- ``assembly_test.uff`` / ``assembly_test.csv``: a "test" of the assembled
  hull + propeller-shaft system (the monolithic model, bearings a little off
  their nominal values), measured the same way.
- ``assembly_modal.uff`` / ``assembly_modal.csv``: an "experimental modal
  fit" of the assembly (its modes in 2-250 Hz, slightly perturbed).
- ``assembly_truth.json``: the bearing stiffnesses and everything else used.

Nothing here is random without a fixed seed; the same command gives the same
files. The functions are importable (``monolithic``, ``hull_channels``,
``channel_matrix``) for tests that want the noise-free truth.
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
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from hybridfbsm import hull, shaftline  # noqa: E402
from hybridfbsm.dofs import Dof, DofTable  # noqa: E402
from hybridfbsm.fe.model import Damping, FEModel  # noqa: E402
from hybridfbsm.fe.lumped import offset_transform  # noqa: E402
from hybridfbsm.frf import FRF, G0  # noqa: E402
from hybridfbsm.modal import ModalModel  # noqa: E402

HULL_TOML = HERE / "hull_standin.toml"
SHAFT_TOML = HERE / "propeller_shaft.toml"
SEED = 2018_1153                      # the study's doi suffix; any fixed number would do
FREQ = np.arange(1001) * 0.25         # 0 ... 250 Hz, 0.25 Hz lines (the lab grid)

# "test" bearing stiffnesses: nominal (propeller_shaft.toml) times these factors
BEARING_FACTORS = {"stern_bearing": 1.08, "intermediate_bearing": 0.94, "thrust_bearing": 1.05}
SEAT_OF_BEARING = {"stern_bearing": 91, "intermediate_bearing": 92, "thrust_bearing": 93}

# noise model of the "measurement" (docs/sample_data.md, "Noise model")
NOISE = {"relative": 0.015,           # std of the output noise / |H| (complex Gaussian)
         "floor": 1e-4,               # noise floor / (the channel's largest |H| over all lines and inputs)
         "low_f_hz": 2.0,             # below this the floor rises ((f_lo / (f + 0.5))^2 extra)
         "n_averages": 5}             # averages behind the coherence estimate
MODAL_FIT = {"band_hz": (2.0, 250.0), "freq_scatter": 0.005, "damping_scatter": 0.005, "shape_noise": 0.02,
             "visible_share": 0.05}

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
        for dname, a in zip(con.directions, con.axes):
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


# ----------------------------------------------------------------------------- FRF synthesis
def hull_accelerance(model: FEModel, S_out: np.ndarray, S_in: np.ndarray, freq: np.ndarray) -> np.ndarray:
    """Accelerance (SI) between channel combinations, by superposition of all modes.

    Exact for the model's modal damping; valid at 0 Hz (the rigid-body
    modes give the mass line there).
    """
    e = model.eigen()
    wn = 2 * np.pi * e.freq_hz
    z = model.damping.ratios(wn)
    po, pi = S_out @ e.shapes, S_in @ e.shapes
    w = 2 * np.pi * freq
    out = np.empty((len(freq), len(po), len(pi)), complex)
    for k, wk in enumerate(w):
        d = wn ** 2 - wk ** 2 + 2j * z * wn * wk
        rigid = wn == 0
        g = np.empty(len(wn), complex)
        g[~rigid] = -wk ** 2 / d[~rigid]
        g[rigid] = 1.0                                # -w^2 / (-w^2): the mass line, also at w = 0
        out[k] = (po * g) @ pi.T
    return out


def assembly_accelerance(model: FEModel, S_out: np.ndarray, S_in: np.ndarray, freq: np.ndarray,
                         f_split: float = 2000.0):
    """Accelerance (SI) of the monolithic model with its non-proportional C.

    Undamped modes first; those below ``f_split`` keep their full damping
    coupling (solved once as a state-space eigenproblem in modal
    coordinates, then summed pole by pole), the rest their diagonal damping
    (they respond quasi-statically below 250 Hz). Exact rigid-body modes
    (the shaft's free spin) give the accelerance mass line, also at 0 Hz.
    """
    M, K = model.M.toarray(), model.K.toarray()
    lam, phi = sla.eigh(K, M)
    rigid = lam < (2 * np.pi * 0.05) ** 2            # mechanisms: numerically 0-0.005 Hz
    lam = np.where(rigid, 0.0, lam)
    wn = np.sqrt(lam)
    Cm = phi.T @ (model.C.toarray() @ phi)
    po, pi = S_out @ phi, S_in @ phi
    lo = ~rigid & (wn < 2 * np.pi * f_split)
    hi = ~rigid & ~lo
    n = int(lo.sum())
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.diag(lam[lo]), -Cm[np.ix_(lo, lo)]]])
    mu, V = np.linalg.eig(A)
    Q = np.linalg.inv(V)[:, n:]                          # (2n, n): input side
    left = po[:, lo] @ V[:n]                             # (n_o, 2n)
    right = Q @ pi[:, lo].T                              # (2n, n_i)
    zh = np.diag(Cm)[hi] / (2 * wn[hi])
    w = 2 * np.pi * np.asarray(freq, float)
    out = np.empty((len(w), len(po), len(pi)), complex)
    for k, wk in enumerate(w):
        y = (left / (1j * wk - mu)[None, :]) @ right
        dh = lam[hi] - wk ** 2 + 2j * zh * wn[hi] * wk
        y = y + (po[:, hi] / dh) @ pi[:, hi].T
        out[k] = -wk ** 2 * y + po[:, rigid] @ pi[:, rigid].T
    return out, (lam, phi, Cm)


def measure(H: np.ndarray, freq: np.ndarray, rng: np.random.Generator, noise: dict = NOISE):
    """Add output noise to clean FRFs and give the matching coherence.

    Noise (complex Gaussian) of std ``s = sqrt((rel |H|)^2 + floor_o(f)^2)``,
    ``floor_o = floor * max |H_o.|`` rising below ``low_f_hz``; coherence
    ``1 / (1 + 2 n_avg s^2 / |H|^2)`` (the random error of an H1 estimate
    with n_avg averages, Bendat & Piersol), so it dips at anti-resonances.
    """
    a = np.abs(H)
    floor = noise["floor"] * a.max(axis=(0, 2))                  # per output channel
    lowf = 1.0 + (noise["low_f_hz"] / (freq + 0.5)) ** 2
    s2 = (noise["relative"] * a) ** 2 + (floor[None, :, None] * lowf[:, None, None]) ** 2
    n = (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)) * np.sqrt(s2 / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        coh = 1.0 / (1.0 + 2 * noise["n_averages"] * s2 / np.where(a > 0, a ** 2, np.nan))
    coh = np.nan_to_num(coh, nan=0.0)
    return H + n, np.clip(coh, 0.0, 1.0)


# ----------------------------------------------------------------------------- lab-style UFF
TEST_DATE = ("12-Dec-18", "10:00:00")   # fixed, so that the files are reproducible byte for byte


def _line80(text: str) -> str:
    return f"{text[:80]:<80}\n"


def _record_58b(ids, ftype, rsp, ref, ent, values: np.ndarray, freq: np.ndarray, coherence: bool) -> bytes:
    """One dataset 58b record, single precision, even abscissa (what a lab system exports)."""
    x0, dx = float(freq[0]), float(freq[1] - freq[0])
    if coherence:
        ord_type, arr = 2, np.asarray(values, "<f4")
        axes = ["%10d%5d%5d%5d %-20s %-20s\n" % (18, 0, 0, 0, "Frequency", "Hz"),
                "%10d%5d%5d%5d %-20s %-20s\n" % (0, 0, 0, 0, "Coherence", "NONE"),
                "%10d%5d%5d%5d %-20s %-20s\n" % (0, 0, 0, 0, "NONE", "NONE"),
                "%10d%5d%5d%5d %-20s %-20s\n" % (0, 0, 0, 0, "NONE", "NONE")]
    else:
        ord_type = 5
        arr = np.empty(2 * len(values), "<f4")
        arr[0::2], arr[1::2] = values.real, values.imag
        axes = ["%10d%5d%5d%5d %-20s %-20s\n" % (18, 0, 0, 0, "Frequency", "Hz"),
                "%10d%5d%5d%5d %-20s %-20s\n" % (12, 1, 0, 0, "Acceleration", "g"),
                "%10d%5d%5d%5d %-20s %-20s\n" % (13, 0, 1, 0, "Force", "N"),
                "%10d%5d%5d%5d %-20s %-20s\n" % (0, 0, 0, 0, "NONE", "NONE")]
    data = arr.tobytes()
    head = ("    -1\n" + f"{58:6d}b{1:6d}{2:6d}{11:12d}{len(data):12d}{0:6d}{0:6d}{0:12d}{0:12d}\n"
            + "".join(_line80(s) for s in ids)
            + "%5d%10d%5d%10d %-10s%10d%4d %-10s%10d%4d\n" % (ftype, 1, 0, 0, ent[0][:10], rsp.node, rsp.uff_code,
                                                          ent[1][:10], ref.node, ref.uff_code)
            + "%10d%10d%10d%13.5e%13.5e%13.5e\n" % (ord_type, len(freq), 1, x0, dx, 0.0) + "".join(axes))
    return head.encode("ascii") + data + b"\n    -1\n"


def write_lab_uff(path: Path, title: str, description: str, nodes: dict, outputs: DofTable, inputs: DofTable,
                  data_g: np.ndarray, freq: np.ndarray, entities=None, coherence: np.ndarray | None = None) -> None:
    """A lab-style UFF: 151 header, 164 units, 15 node coordinates, one 58b per FRF (g/N).

    pyuff writes 151, 164 and 15; the 58b records are written here because
    pyuff writes binary data in double precision only.
    """
    import pyuff

    tmp = path.with_suffix(".tmp.uff")
    if tmp.exists():
        tmp.unlink()
    u = pyuff.UFF(str(tmp))
    ids = sorted(nodes)
    xyz = np.array([nodes[n] for n in ids], float)
    d, t = TEST_DATE
    h151 = pyuff.prepare_151(model_name=title, description=description, db_app="hybridfbsm sample data",
                             date_db_created=d, time_db_created=t, date_db_saved=d, time_db_saved=t,
                             program="make_sample_data.py")
    h151.update(date_file_written=d, time_file_written=t)   # the keys pyuff's writer reads
    u.write_sets([h151,
                  pyuff.prepare_164(units_code=1, units_description="SI - mks (Newton)", temp_mode=2,
                                    length=1.0, force=1.0, temp=1.0, temp_offset=273.15),
                  pyuff.prepare_15(node_nums=ids, def_cs=[0] * len(ids), disp_cs=[0] * len(ids),
                                   color=[1] * len(ids), x=xyz[:, 0], y=xyz[:, 1], z=xyz[:, 2])],
                 mode="overwrite")
    entities = entities or (lambda dof: "NONE")
    n_rec = len(outputs) * len(inputs)
    with open(tmp, "ab") as fh:
        k = 0
        for i, o in enumerate(outputs):
            for j, r in enumerate(inputs):
                k += 1
                ids5 = [f"FRF {o.label} / {r.label}", title, f"{d} {t}", f"record {k} of {n_rec}", "NONE"]
                fh.write(_record_58b(ids5, 4, o, r, (entities(o), entities(r)), data_g[:, i, j], freq, False))
                if coherence is not None:
                    ids5[0] = f"Coherence {o.label} / {r.label}"
                    fh.write(_record_58b(ids5, 6, o, r, (entities(o), entities(r)), coherence[:, i, j], freq, True))
    tmp.replace(path)


# ----------------------------------------------------------------------------- main
def _file_size(p: Path) -> str:
    return f"{p.stat().st_size / 1e6:.2f} MB"


def main(out_dir: Path = HERE) -> dict:
    from hybridfbsm import importers
    import pandas as pd

    t0 = time.time()
    os.environ.setdefault("SOURCE_DATE_EPOCH", "1544140800")  # fixed UFF time stamps: identical files every run
    rng = np.random.default_rng(SEED)
    out_dir = Path(out_dir)
    H = hull.build(HULL_TOML)
    S = shaftline.build(SHAFT_TOML, bearings="free")

    # ---------------------------------------------------------------- 1-2: hull measured
    lay = hull_channels(H)
    So = channel_matrix(H.dofs, H.nodes, lay["outputs"], H.group)
    Si = channel_matrix(H.dofs, H.nodes, lay["inputs"], H.group)
    A = hull_accelerance(H, So, Si, FREQ)                          # (m/s^2)/N
    A_noisy, coh = measure(A, FREQ, rng)
    coh = np.round(coh, 4)                                           # a lab prints 4 decimals
    outs, ins = dof_table(lay["outputs"]), dof_table(lay["inputs"])
    uff_hull = out_dir / "hull_measured.uff"
    write_lab_uff(uff_hull, "hull stand-in, hammer test (simulated)",
                  "hybridfbsm sample data: hull_standin.toml, seats 91-93, accelerance g/N", lay["nodes"], outs, ins,
                  A_noisy / G0, FREQ)
    # the HDF5 copy: the same (single-precision g/N) values in SI, the lab's labels, plus the coherence
    data_g = (A_noisy / G0).astype(np.complex64).astype(np.complex128)
    frf = FRF(FREQ, data_g * G0, outs, ins, "accelerance", coherence=coh,
              source="hull_measured (simulated hammer test)")
    importers.write(frf, out_dir / "hull_measured.h5", dtype="complex64", compression="gzip")
    rows = []
    for role, chans in (("output", lay["outputs"]), ("input", lay["inputs"])):
        for ch in chans:
            rows.append(dict(role=role, label=ch["label"], node=ch["node"], kind=ch["role"], seat=ch["seat"],
                             x=ch["position"][0], y=ch["position"][1], z=ch["position"][2],
                             dx=ch["direction"][0], dy=ch["direction"][1], dz=ch["direction"][2],
                             attached_to=ch["attach"]))
    for nid, nm in ((91, "stern seat centre"), (92, "intermediate seat centre"), (93, "thrust seat centre")):
        p = H.nodes[nid]
        rows.append(dict(role="reference", label=f"{nid}", node=nid, kind=nm, seat=nm.split()[0], x=p[0], y=p[1],
                         z=p[2], dx=0.0, dy=0.0, dz=0.0, attached_to=nid))
    pd.DataFrame(rows).to_csv(out_dir / "hull_channels.csv", index=False, float_format="%.6g")

    # ---------------------------------------------------------------- 3: assembly test
    mono, con_info = monolithic(H, S)
    hull_pts = [c for c in lay["outputs"] if c["role"] == "hull point"]
    sh_out = [Dof.parse(x) for x in SHAFT_OUTPUTS]
    sh_in = [Dof.parse(x) for x in SHAFT_INPUTS]

    def shaft_rows(dl):
        M_ = np.zeros((len(dl), mono.n_dof))
        for i, d in enumerate(dl):
            idx, _ = mono.dofs.locate([Dof(d.node, d.axis, 1, S.group)])
            M_[i, idx[0]] = d.sign
        return M_

    So_a = np.vstack([shaft_rows(sh_out), channel_matrix(mono.dofs, H.nodes, hull_pts, H.group)])
    Si_a = shaft_rows(sh_in)
    A_a, (lam, phi, Cm) = assembly_accelerance(mono, So_a, Si_a, FREQ)
    A_a_noisy, coh_a = measure(A_a, FREQ, rng)
    coh_a = np.round(coh_a, 4)
    shaft_pos = {d.node: tuple(S.nodes[d.node]) for d in sh_out + sh_in}
    outs_a = DofTable([Dof(d.node, d.axis, d.sign, S.group, shaft_pos[d.node]) for d in sh_out]
                      + list(dof_table(hull_pts, H.group)))
    ins_a = DofTable([Dof(d.node, d.axis, d.sign, S.group, shaft_pos[d.node]) for d in sh_in])
    nodes_a = dict(shaft_pos)
    nodes_a.update({c["node"]: tuple(c["position"]) for c in hull_pts})
    uff_asm = out_dir / "assembly_test.uff"
    write_lab_uff(uff_asm, "hull + propeller shaft, assembly test (simulated)",
                  "shaft nodes 1-100: shaft frame; hull nodes 1001-1020: hull frame; accelerance g/N",
                  nodes_a, outs_a, ins_a, A_a_noisy / G0, FREQ, entities=lambda d: d.group.upper(), coherence=coh_a)
    frf_a = FRF(FREQ, A_a_noisy, outs_a, ins_a, "accelerance", coherence=coh_a,
                source="assembly_test (simulated)")
    importers.write(frf_a, out_dir / "assembly_test.csv", layout="wide", digits=6)

    # ---------------------------------------------------------------- 4: modal fit
    f_all = np.sqrt(lam) / (2 * np.pi)
    lo, hi = MODAL_FIT["band_hz"]
    sel = np.flatnonzero((f_all >= lo) & (f_all <= hi))
    zeta = np.diag(Cm)[sel] / (2 * 2 * np.pi * f_all[sel])
    # a test identifies only the modes its excitation drives and its sensors see: keep a mode when its
    # resonant accelerance sum_o |phi_o| sum_i |phi_i| / (2 zeta) is a visible share of the measured one
    lines = np.abs(FREQ[:, None] - f_all[sel][None, :]).argmin(axis=0)
    resonant = (np.abs(So_a @ phi[:, sel]).sum(axis=0) * np.abs(Si_a @ phi[:, sel]).sum(axis=0) / (2 * zeta))
    seen = resonant > MODAL_FIT["visible_share"] * np.abs(A_a[lines]).sum(axis=(1, 2))
    sel, zeta = sel[seen], zeta[seen]
    shapes = So_a @ phi[:, sel]                                     # mass-normalised, at the test DOFs
    scale = np.abs(shapes).max(axis=0)
    unit = shapes / scale                                           # unit-max shapes ...
    mmass = 1.0 / scale ** 2                                        # ... with their modal masses (kg)
    noise = MODAL_FIT["shape_noise"] * rng.standard_normal(unit.shape)
    unit_n = unit + noise * np.abs(unit).max(axis=0)                # 2 % of the largest component
    f_fit = f_all[sel] * (1 + MODAL_FIT["freq_scatter"] * rng.uniform(-1, 1, len(sel)))
    z_fit = zeta * (1 + MODAL_FIT["damping_scatter"] * rng.uniform(-1, 1, len(sel)))
    order = np.argsort(f_fit, kind="stable")                        # a fit lists its modes by frequency
    fit = ModalModel(f_fit[order], z_fit[order], unit_n[:, order], outs_a, modal_mass=mmass[order],
                     source="assembly_modal (simulated fit)")
    importers.write_modal(fit, out_dir / "assembly_modal.uff")
    importers.write_modal(fit, out_dir / "assembly_modal.csv")

    # ---------------------------------------------------------------- truth sidecar
    truth = {
        "generator": "sample_data/make_sample_data.py", "seed": SEED,
        "frequency_grid_hz": {"start": float(FREQ[0]), "step": 0.25, "lines": len(FREQ)},
        "hull_config": "sample_data/hull_standin.toml", "shaft_config": "sample_data/propeller_shaft.toml",
        "bearing_factors": BEARING_FACTORS, "connectors": con_info,
        "motor_mount": "k2 grounded (as in propeller_shaft.toml)",
        "frame": {"R_shaft_to_hull": hull.R_SHAFT_TO_HULL.tolist(), "shaft_origin_in_hull": [0.0, -0.25, 0.5]},
        "damping": {"hull": "modal 1.5 % (hull_standin.toml)", "shaft": "modal 1 % (propeller_shaft.toml)",
                    "assembly": "block-diagonal viscous C of the two modal dampings (non-proportional)"},
        "noise": NOISE, "modal_fit": {k: list(v) if isinstance(v, tuple) else v for k, v in MODAL_FIT.items()},
        "assembly_modes_hz": [round(float(v), 4) for v in f_all[(f_all > 0) & (f_all <= 260)]],
        "assembly_rigid_body_modes": int((lam == 0).sum()),
        "modal_fit_true_hz": [round(float(v), 4) for v in f_all[sel][order]],
        "modal_fit_true_damping": [round(float(v), 6) for v in zeta[order]],
        "hull_modes_hz": [round(float(v), 4) for v in H.eigen().freq_hz if 0 < v <= 260],
        "hull_mass_kg": hull.mass_budget(HULL_TOML),
    }
    with open(out_dir / "assembly_truth.json", "w") as fh:
        json.dump(truth, fh, indent=2)
        fh.write("\n")
    files = ["hull_measured.uff", "hull_measured.h5", "hull_channels.csv", "assembly_test.uff", "assembly_test.csv",
             "assembly_modal_shapes.csv",
             "assembly_modal.uff", "assembly_modal.csv", "assembly_truth.json"]
    for name in files:
        print(f"{name:24s} {_file_size(out_dir / name)}")
    print(f"done in {time.time() - t0:.1f} s")
    return truth


if __name__ == "__main__":
    main()
