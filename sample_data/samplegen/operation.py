"""An operational run of the sample: the truth driven by stated propeller forces at a few shaft speeds.

The lab keeps the hull test's accelerometers in place (same sensors, masses,
positions, orientations and calibration as ``hull_measured.uff``), joins the
shaft and runs the propeller. The truth is the assembly truth of
:mod:`samplegen.truth` (flexible seats, structural damping, bearings off
nominal) with those sensors; its responses are a direct sparse solve at every
line, so the hull side is exactly the structure the hull FRFs were measured on.

The excitation (stated, per order, at ``EXCITATION_RPM``; a propeller's
forces grow as the square of the speed):

- order 1 (1x shaft rate, mass and pitch unbalance of the hub): lateral
  hub force +Y 300 N, no axial part;
- order 5 (blade rate, 5 blades): axial thrust fluctuation +X 2000 N,
  lateral side force +Y 700 N;
- order 10 (2x blade rate): axial 600 N, lateral 250 N;
- order 15 (3x blade rate): axial 200 N, lateral 90 N;

at the propeller hub, shaft node 1, along the shaft frame's +X (axial) and
+Y (lateral) only (the two inputs of the assembly test, so the forward
cross-check can fit them); phases fixed per order and direction (seeded).
Speeds 240 ... 660 rpm in 60 rpm steps: every line (order x rpm / 60) falls
on the 0.25 Hz grid of the hull FRFs.

The export: complex order spectra (dataset 58, function type 27, speed as
the Z-axis value in rpm), in g as the lab's system writes them, each channel
with its own noise: complex Gaussian, standard deviation ``NOISE["relative"]``
of the channel's value plus ``NOISE["floor_g"]``, and its variance as a
second record (what the averages of the run give). The true bearing forces
(forces the bearings exert on the hull seat centres, hull frame, N) go to
``operational_truth.json``.
"""
from __future__ import annotations

import numpy as np

from hybridfbsm import hull, shaftline
from hybridfbsm.fe.lumped import offset_transform

from . import truth as tr

SPEEDS_RPM = np.arange(240.0, 661.0, 60.0)
ORDERS = np.array([1.0, 5.0, 10.0, 15.0])
EXCITATION_RPM = 600.0
#: order -> (axial +X, lateral +Y) hub force amplitudes at EXCITATION_RPM, N
EXCITATION_N = {1.0: (0.0, 300.0), 5.0: (2000.0, 700.0), 10.0: (600.0, 250.0), 15.0: (200.0, 90.0)}
HUB_NODE = 1
NOISE = {"relative": 0.003, "floor_g": 2e-6, "seed": 24}   # order tracking over many revolutions
_AXES = ("X", "Y", "Z", "RX", "RY", "RZ")


def hub_forces(seed: int = NOISE["seed"]) -> np.ndarray:
    """Hub forces (n_speeds, n_orders, 2): axial +X and lateral +Y, N, complex with the fixed phases."""
    rng = np.random.default_rng([seed, 1])
    phase = np.exp(2j * np.pi * rng.uniform(size=(len(ORDERS), 2)))
    amp = np.array([EXCITATION_N[o] for o in ORDERS])
    scale = (SPEEDS_RPM / EXCITATION_RPM) ** 2
    return scale[:, None, None] * (amp * phase)[None]


def bearing_rows(shaft_model, bearings=tr.BEARINGS) -> list[dict]:
    """The bearing force rows: seat node, hull axis, and the truth's spring vector and complex stiffness."""
    R6 = np.kron(np.eye(2), hull.R_SHAFT_TO_HULL)
    out = []
    for con in shaftline.connectors(shaft_model.config):
        seat = tr.SEAT_OF_BEARING[con.name]
        Ts = offset_transform(np.asarray(con.offset, float))
        K = np.asarray(con.stiffness)
        for dname in con.directions:
            a = _AXES.index(dname)
            spec = bearings[con.name][dname]
            k = spec["factor"] * float(K[a, a].real) * (1 + 1j * spec["loss"])
            h_axis = int(np.argmax(np.abs(R6[:3, a])))
            out.append({"bearing": con.name, "direction_shaft": dname, "seat": seat, "shaft_node": con.node[0].node,
                        "row": f"{seat}:+{_AXES[h_axis]}", "Ts": Ts[a], "R": R6[:, a], "k": k})
    return out


def model(ctx: dict) -> tr.TruthModel:
    """The assembly truth with the hull test's sensors (what is measured in operation)."""
    return tr.build_truth(ctx["hull_model"], ctx["seat_points"], ctx["hull"]["sensors"],
                          shaft_model=ctx["shaft_model"])


def respond(m: tr.TruthModel, So: np.ndarray, rows: list[dict], hub: np.ndarray, freq: np.ndarray):
    """Responses at the channel rows and the bearing forces on the hull, per line.

    Parameters
    ----------
    hub : (n_l, 2) complex
        Hub forces +X, +Y (shaft frame) per line, N.
    freq : (n_l,) Hz

    Returns
    -------
    (n_l, n_ch) complex accelerations (m/s^2), (n_l, n_rows) complex forces on the hull (N)
    """
    import scipy.sparse.linalg as spla

    n = m.n_dof
    B = np.zeros((n, 2))
    B[m.index("shaft", HUB_NODE, range(2)), [0, 1]] = 1.0
    V = np.zeros((len(rows), n))                   # v . u = shaft point motion - seat motion, along the bearing
    for j, r in enumerate(rows):
        V[j, m.index("shaft", r["shaft_node"])] += r["Ts"]
        V[j, m.index("hull", r["seat"])] -= r["R"]
    k = np.array([r["k"] for r in rows])
    acc = np.empty((len(freq), So.shape[0]), complex)
    force = np.empty((len(freq), len(rows)), complex)
    for i, f in enumerate(freq):
        w2 = (2 * np.pi * f) ** 2
        u = spla.splu((m.K - w2 * m.M).tocsc()).solve((B @ hub[i]).astype(complex))
        acc[i] = -w2 * (So @ u)
        force[i] = k * (V @ u)                       # the spring pulls the seat towards the shaft point
    return acc, force


def seat_frf(ctx: dict, rows: list[dict], freq: np.ndarray) -> np.ndarray:
    """Exact hull accelerance (n_f, n_ch, n_rows) from a force at each seat centre along its row's hull axis."""
    th = ctx["hull"]
    m = th["model"]
    Si = np.zeros((len(rows), m.n_dof))
    for j, r in enumerate(rows):
        Si[j, m.index("hull", r["seat"])] = r["R"]
    return tr.accelerance(m, th["So"], Si, freq)


def run(ctx: dict, noise: dict = NOISE, rng=None):
    """The operational run: clean and noisy accelerations (n_s, n_o, n_ch), forces (n_s, n_o, n_rows), rows.

    Returns a dict with ``freq`` (n_s, n_o), ``clean``, ``measured`` (with calibration and noise), ``variance``
    (of ``measured``), ``forces``, ``hub``, ``rows``, ``channels`` (labels).
    """
    rows = bearing_rows(ctx["shaft_model"])
    m = model(ctx)
    th = ctx["hull"]
    So = np.array([m.point_row(c["group"], c["node"] if c["role"] == "seat sensor" else c["attach"],
                               c["true_position"], c["true_direction"]) for c in th["outputs"]])
    hub = hub_forces()
    freq = SPEEDS_RPM[:, None] / 60.0 * ORDERS[None, :]
    ns, no = freq.shape
    acc, force = respond(m, So, rows, hub.reshape(ns * no, 2), freq.ravel())
    clean = acc.reshape(ns, no, -1)
    cal = np.asarray(th["cal_out"], float)
    rng = rng or np.random.default_rng([noise["seed"], 2])
    std = noise["relative"] * np.abs(clean) + noise["floor_g"] * 9.80665
    cn = (rng.standard_normal(clean.shape) + 1j * rng.standard_normal(clean.shape)) / np.sqrt(2)
    measured = cal * (clean + std * cn)
    return {"freq": freq, "clean": clean, "measured": measured, "variance": (cal * std) ** 2,
            "forces": force.reshape(ns, no, -1), "hub": hub, "rows": rows, "So": So,
            "channels": [c["label"] for c in th["outputs"]]}
