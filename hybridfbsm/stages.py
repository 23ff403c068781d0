"""The stages of a job, each returning a typed result (:mod:`hybridfbsm.results`).

inputs -> setup -> prediction -> peaks -> modes -> correlation -> load paths -> sweeps.
Each stage is a function of the :class:`~hybridfbsm.results.JobResult`
built so far and returns its own result; :data:`STAGES` lists them in
order and :func:`run_stages` runs them. A notebook user may run them one
by one::

    job = load_job("job.toml")
    res = JobResult(job)
    res.inputs = read_inputs(job)
    res.setup = setup(res.inputs)
    res.prediction = predict(res)
    ...

To add a stage: write ``def my_stage(res: JobResult) -> MyResult``, add a
field ``my_stage`` to :class:`~hybridfbsm.results.JobResult` and an entry
to :data:`STAGES`.
"""
from __future__ import annotations

import hashlib
import time
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np

from .coupling import Assembly, Connector, Substructure
from .dofs import Dof, DofTable
from .errors import ConfigError, DofMismatchError, GridError, IllConditionedWarning
from .frf import FRF, unit_factor
from .interface import Frame, VirtualPoint, apply_virtual_points
from .results import (CorrelationResult, Inputs, JobResult, LoadPaths, ModalResult, PeakResult, Prediction, Setup,
                      SweepStudy, SweepTrack, nearest_tags)


# ----------------------------------------------------------------------------- frames and labels
def to_global(frame: Frame, dof: Dof, group: str) -> Dof:
    """Global DOF of a local DOF whose axis maps onto one global axis."""
    rot = dof.axis >= 3
    v = frame.rotation[:, dof.axis % 3] * dof.sign * (frame.handedness if rot else 1.0)
    k = int(np.argmax(np.abs(v)))
    if not np.isclose(abs(v[k]), 1.0, atol=1e-9):
        raise ConfigError(f"DOF {dof.label} of {group!r} is not along a global axis in the declared frame")
    return Dof(dof.node, k + 3 * rot, int(np.sign(v[k])), group)


def sha256(path: Path) -> str:
    """SHA-256 of a file, hex."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


# ----------------------------------------------------------------------------- stage 1: inputs
def read_inputs(job) -> Inputs:
    """Read the hull FRFs, the shaft model and the test data; check the band and DOFs."""
    from hybridfbsm import importers

    from . import shaftline

    files = {}
    hull_t = job.table("hull")
    hull_path = job.file("hull", "file")
    files["hull"] = hull_path
    hull = importers.read(hull_path)
    units = hull_t.get("units")
    if hull.units == "unknown":
        if units is None:
            raise ConfigError(f"{hull_path}: the file gives no units; declare them in [hull] units = 'g/N' ...")
        hull = hull.scaled(unit_factor(units, hull.kind))
    elif units is not None:
        raise ConfigError(f"{job.path}: [hull] units = {units!r}, but {hull_path.name} gives its own units "
                          "(converted on import); remove the key")
    band = job.table("band")
    f_min, f_max = float(band.get("f_min", 0.0)), float(band.get("f_max", np.inf))
    if f_min <= 0:
        raise ConfigError(f"{job.path}: [band] f_min must be > 0 Hz (the coupling works in receptance)")
    hull = _in_band(hull, hull_path, f_min, f_max)
    frame = Frame.from_dict(hull_t.get("frame", {"x": "+X", "y": "+Y"}))
    points = [VirtualPoint.from_nodes(vp["name"], int(vp["node"]), vp["centre"], hull, vp["sensors"],
                                      vp["impacts"], n_dof=int(vp.get("n_dof", 6)))
              for vp in hull_t.get("virtual_points", [])]  # keys checked by check_job
    shaft_path = job.file("shaft", "config")
    files["shaft"] = shaft_path
    cfg = shaftline.load_config(shaft_path)
    model = shaftline.build(cfg, bearings="free")
    bearings = {b.name: b for b in shaftline.connectors(cfg)}
    for k, con in enumerate(job.table("connection", [])):
        if con.get("bearing") not in bearings:
            raise ConfigError(f"{job.path}: [[connection]] #{k + 1}: bearing {con.get('bearing')!r} is not in "
                              f"{shaft_path.name}; it has {sorted(bearings)}")
    files["test"] = job.file("test", "frf")
    test_frf = _in_band(importers.read(files["test"]), files["test"], f_min, f_max)
    if test_frf.units == "unknown":
        raise ConfigError(f"{files['test']}: the file gives no units: the test FRFs must carry them "
                          "(unit fields of the UFF, CSV or HDF5 file)")
    test_frf = test_frf.to_kind(job.table("output").get("kind", "accelerance"))
    test_modal = None
    mp = job.file("test", "modal", required=False)
    if mp is not None:
        files["test_modal"] = mp
        test_modal = importers.read_modal(mp)
    return Inputs(job, hull.freq, hull, frame, points, cfg, model, bearings, test_frf, test_modal, files,
                  {k: sha256(p) for k, p in files.items()})


def _in_band(frf: FRF, path: Path, f_min: float, f_max: float) -> FRF:
    """The lines of ``frf`` in the band; a GridError when the file does not cover it."""
    if frf.freq[0] > f_min + 1e-9 or frf.freq[-1] < f_max - 1e-9:
        raise GridError(f"{path}: its lines {frf.freq[0]:g}-{frf.freq[-1]:g} Hz do not cover the job's band "
                        f"{f_min:g}-{f_max:g} Hz")
    return frf.band(f_min, f_max)


# ----------------------------------------------------------------------------- stage 2: setup
def _group_of(job, dof: Dof) -> str:
    lo, hi = job.table("test").get("hull_nodes", [1000, 10**9])
    return "hull" if lo <= dof.node <= hi else "shaft"


def _bearing_connector(bearing, hull_node: int, freq: np.ndarray) -> tuple[Connector, list[str], list[Dof]]:
    """The coupling connector of one shaft bearing (:class:`~hybridfbsm.coupling.BearingSpec`) joined to a hull node.

    Offset spring points and full 6x6 matrices are kept
    (:meth:`~hybridfbsm.coupling.Connector.from_bearing`).

    Returns
    -------
    (Connector, directions, shaft DOFs)
    """
    con = Connector.from_bearing(bearing, bearing.dofs_at(hull_node, "hull"), freq=freq)
    return con, list(bearing.directions), list(con.dofs_b)


def setup(inp: Inputs) -> Setup:
    """Virtual points on the hull, shaft FRFs at the DOFs needed, connectors, assembly."""
    job = inp.job
    vp = apply_virtual_points(inp.hull_frf, inp.points, keep_others=True)
    cons, iface_shaft, rows = [], [], {}
    for spec in job.table("connection"):
        b = inp.bearings[spec["bearing"]]
        hull_node = int(spec["hull_node"])
        if not any(d.node == hull_node for d in vp.frf.outputs):
            raise DofMismatchError(f"{job.path}: connection {spec['bearing']!r}: hull node {hull_node} is neither "
                                   "a virtual point nor a measured node")
        con, dirs, shaft_dofs = _bearing_connector(b, hull_node, inp.freq)
        cons.append(con)
        rows[con.name] = dirs
        iface_shaft += shaft_dofs
    t_out = [to_global(inp.hull_frame, d, "hull") if _group_of(job, d) == "hull" else d.with_group("shaft")
             for d in inp.test_frf.outputs]
    t_in = [d.with_group(_group_of(job, d)) for d in inp.test_frf.inputs]
    if any(d.group != "shaft" for d in t_in):
        raise ConfigError(f"{inp.files['test']}: test inputs must be on the shaft (got {[str(d) for d in t_in]})")
    wanted = [Dof.parse(x) if isinstance(x, str) else x for x in iface_shaft] + t_out + t_in
    wanted += [Dof.parse(x, "shaft") for x in job.table("shaft").get("extra_dofs", [])]
    wanted += [Dof.parse(x) for sw in job.table("sweep", []) for x in sw.get("outputs", [])]
    shaft_dofs = DofTable(list(dict.fromkeys(d for d in wanted if d.group == "shaft")))
    labels = [d.label for d in shaft_dofs]
    shaft_frf = inp.shaft_model.frf(inp.freq, labels, labels, kind="receptance")
    subs = [Substructure("hull", vp.frf, frame=inp.hull_frame), Substructure("shaft", shaft_frf)]
    return Setup(Assembly(subs, cons), cons, vp, t_out, t_in, rows)


# ----------------------------------------------------------------------------- stage 3: prediction
def predict(res: JobResult) -> Prediction:
    """Coupled FRFs at the test's outputs and inputs, in the job's kind; interface warnings kept."""
    st = res.setup
    kind = res.job.table("output").get("kind", "accelerance")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IllConditionedWarning)
        pred = st.assembly.couple(st.test_outputs, st.test_inputs, kind=kind)
    msgs = [str(w.message) for w in caught if issubclass(w.category, IllConditionedWarning)]
    for w in caught:  # record=True captures every warning: pass the others on
        if not issubclass(w.category, IllConditionedWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return Prediction(pred, msgs)


# ----------------------------------------------------------------------------- stage 4: peaks
def _cmif_peaks(frf: FRF, settings: dict):
    from .peaks import pick_peaks

    return pick_peaks(frf, method="cmif", n_curves=min(2, len(frf.inputs)),
                      prominence=float(settings.get("prominence", 6.0)))


def find_peaks(res: JobResult) -> PeakResult:
    """Peaks of the predicted and of the test FRFs (first two CMIF curves)."""
    settings = res.job.table("peaks")
    return PeakResult(_cmif_peaks(res.prediction.frf, settings), _cmif_peaks(res.inputs.test_frf, settings))


# ----------------------------------------------------------------------------- stage 5: modes
#: modal identification settings of a job ([modal] table, docs/job.md)
MODAL_DEFAULTS = {"max_order": None, "weighting": "rms", "close": 0.01}


def modal_settings(job) -> dict:
    """The job's ``[modal]`` settings with defaults; a ConfigError names the job file and key."""
    from .modal_id import default_max_order

    s = {**MODAL_DEFAULTS, **job.table("modal")}
    if s["weighting"] not in ("rms", "coherence", "auto", "none"):
        raise ConfigError(f"{job.path}: [modal] weighting = {s['weighting']!r}: expected rms, coherence, auto "
                          "or none")
    if s["max_order"] is not None and not 2 <= s["max_order"] <= 100:
        raise ConfigError(f"{job.path}: [modal] max_order = {s['max_order']!r}: expected an integer 2-100 "
                          f"(default {default_max_order(2)} for two references)")
    if not 0 <= s["close"] < 0.1:
        raise ConfigError(f"{job.path}: [modal] close = {s['close']!r}: expected a relative gap 0-0.1")
    return s


def reference_dofs(st: Setup) -> list[Dof]:
    """The test's inputs plus every other translation of their node(s) that the shaft model has.

    A prediction costs nothing more at another hub direction; an extra
    reference lets the estimator separate modes that the test's own inputs
    excite alike (the two bending planes).
    """
    shaft = st.assembly.subs["shaft"]
    have = {(d.node, d.axis) for d in shaft.inputs}
    refs = list(st.test_inputs)
    for node in dict.fromkeys(d.node for d in st.test_inputs):
        for axis in range(3):
            if (node, axis) in have and not any(d.node == node and d.axis == axis for d in refs):
                refs.append(Dof(node, axis, 1, "shaft"))
    return refs


def identify_modes_stage(res: JobResult) -> ModalResult:
    """Modes of the test FRFs and of the predicted FRFs in the job's band (:mod:`hybridfbsm.modal_id`)."""
    from .modal_id import identify_modes, merge_modes

    s = modal_settings(res.job)
    test = res.inputs.test_frf
    band = (float(res.inputs.freq[0]), float(res.inputs.freq[-1]))
    test_est = identify_modes(test, band=band, max_order=s["max_order"], weighting=s["weighting"])
    refs = reference_dofs(res.setup)
    kind = res.job.table("output").get("kind", "accelerance")
    pred = res.prediction.frf
    pred_est = identify_modes(pred, band=band, max_order=s["max_order"], weighting="rms")
    if len(refs) > len(res.setup.test_inputs):  # more references; keep the modes only the test's own show
        wide = res.setup.assembly.couple(res.setup.test_outputs, refs, kind=kind, diagnostics=False).frf
        wide_est = identify_modes(wide, band=band, max_order=s["max_order"], weighting="rms")
        pred_est = merge_modes(wide, wide_est, pred_est, band, freq_tol=s["close"])
    return ModalResult(test_est, pred_est, band, s["weighting"])


# ----------------------------------------------------------------------------- stage 6: correlation
def svd_shapes(frf: FRF, peak_freqs) -> np.ndarray:
    """First left singular vector of the FRF matrix at each peak line (n_out, n_peaks)."""
    out = []
    for f in peak_freqs:
        k = int(np.argmin(np.abs(frf.freq - f)))
        u, _, _ = np.linalg.svd(frf.data[k], full_matrices=False)
        out.append(u[:, 0])
    return np.array(out).T if out else np.zeros((len(frf.outputs), 0))


def _file_shapes(modal, inp: Inputs) -> np.ndarray:
    """Shapes of the job's modal file on the rows (and signs) of the test FRF outputs, (n_out, n_modes)."""
    try:
        idx, sign = modal.dofs.locate(inp.test_frf.outputs)
    except DofMismatchError as exc:
        raise DofMismatchError(f"{inp.files['test_modal']}: the modal fit lacks a DOF of the test FRFs "
                               f"{inp.files['test']}: {exc}") from None
    return modal.shapes[idx] * sign[:, None]


def correlate(res: JobResult) -> CorrelationResult:
    """Pair FRF peaks by frequency; pair identified test modes with identified predicted modes.

    Modes pair one-to-one by frequency and MAC, close modes as groups by
    subspace angles (:func:`hybridfbsm.correlate.pair_mode_groups`). The
    modal file of the job, when given, is paired with the identified test
    modes the same way.
    """
    from .correlate import automac, mac, pair_frequencies, pair_mode_groups

    settings = res.job.table("peaks")
    window, mac_min = float(settings.get("freq_window", 0.1)), float(settings.get("mac_min", 0.6))
    close = modal_settings(res.job)["close"]
    p_test, p_pred = res.peaks.test, res.peaks.predicted
    pf = pair_frequencies(p_test.frequency_hz, p_pred.frequency_hz, freq_window=window)
    out = CorrelationResult(p_test.frequency_hz, p_test.damping, p_pred.frequency_hz, pf)
    modes = res.modes
    if modes is None:
        return out
    out.modes = modes
    out.peak_tags = nearest_tags(p_test.frequency_hz, modes.test.frequency_hz, modes.test_tags)
    out.model_peak_tags = nearest_tags(p_pred.frequency_hz, modes.predicted.frequency_hz, modes.predicted_tags)
    t, p = modes.test, modes.predicted
    if t.n_modes == 0 or p.n_modes == 0:
        out.note = (f"No mode identified in the {'test' if t.n_modes == 0 else 'prediction'} in "
                    f"{modes.band[0]:g}-{modes.band[1]:g} Hz: no mode pairing.")
        return out
    out.mac, out.automac_test, out.automac_predicted = mac(t.shapes, p.shapes), automac(t.shapes), automac(p.shapes)
    out.mode_pairs, out.pair_score = pair_mode_groups(t.frequency_hz, t.shapes, p.frequency_hz, p.shapes,
                                                      mac_min=mac_min, freq_window=window, close=close)
    _pair_file(out, res, window, mac_min, close)
    return out


def _pair_file(out: CorrelationResult, res: JobResult, window: float, mac_min: float, close: float):
    """The job's modal file in the band, paired with the identified test modes."""
    from .correlate import mac, pair_mode_groups

    modal, (lo, hi) = res.inputs.test_modal, out.modes.band
    if modal is None:
        return
    keep = (modal.freq_hz >= lo) & (modal.freq_hz <= hi)
    if not keep.any():
        out.note = (f"No mode of the modal file {res.inputs.files['test_modal']} lies in the band "
                    f"{lo:g}-{hi:g} Hz: it is not compared.")
        return
    modal = modal.select(np.flatnonzero(keep))
    phi_f, t = _file_shapes(modal, res.inputs), out.modes.test
    out.file_modes, out.file_mac = modal, mac(phi_f, t.shapes)
    out.file_pairs, out.file_score = pair_mode_groups(modal.freq_hz, phi_f, t.frequency_hz, t.shapes,
                                                      mac_min=mac_min, freq_window=window, close=close)


# ----------------------------------------------------------------------------- stage 7: load paths
def bearing_forces(st: Setup, inputs: list) -> dict:
    """Force through each bearing direction per unit input force.

    The force of a connector is ``Z (u_hull - u_shaft)``, cross terms of a
    full impedance matrix included.

    Returns
    -------
    dict
        'bearing:dir' -> (n_f, n_in) complex array, N/N.
    """
    outs = [d for c in st.connectors for d in c.dofs_a + c.dofs_b]
    res = st.assembly.couple(outs, inputs, kind="receptance", diagnostics=False)
    forces, r = {}, 0
    for c in st.connectors:
        n = len(c.dofs_a)
        z = c.impedance(res.freq)
        z = z if z.ndim == 3 else z[:, :, None] * np.eye(n)  # per-direction values -> diagonal matrix
        rel = res.data[:, r:r + n, :] - res.data[:, r + n:r + 2 * n, :]
        force = z @ rel
        for j, direction in enumerate(st.interface_rows[c.name]):
            forces[f"{c.name}:{direction}"] = force[:, j, :]
        r += 2 * n
    return forces


def load_paths(res: JobResult) -> LoadPaths:
    """Bearing forces per unit force of each test input."""
    st = res.setup
    names = res.input_names
    return LoadPaths(res.inputs.freq, bearing_forces(st, st.test_inputs), [names[d.label] for d in st.test_inputs])


# ----------------------------------------------------------------------------- stage 8: sweeps
def sweep_study(st: Setup, job, k: int, inputs_by_name: dict) -> SweepStudy:
    """The ``k``-th [[sweep]] of the job: coupled FRFs per value, peaks and peak tracks."""
    from .peaks import pick_peaks, track_peaks

    sw = job.table("sweep", [])[k]
    where = f"{job.path}: [[sweep]] #{k + 1}"
    con = next((c for c in st.connectors if c.name == sw.get("bearing")), None)
    if con is None:
        raise ConfigError(f"{where}: bearing {sw.get('bearing')!r} is not connected")
    dirs = [d.upper() for d in sw.get("directions", [])]
    rows = [st.interface_rows[con.name].index(d) for d in dirs if d in st.interface_rows[con.name]]
    if len(rows) != len(dirs) or not rows:
        raise ConfigError(f"{where}: directions {dirs} not all among the bearing's {st.interface_rows[con.name]}")
    lo, hi = sw["range"]
    values = np.unique(np.concatenate([np.geomspace(lo, hi, int(sw.get("n", 13))), sw.get("also", [])]))
    inp_name = sw.get("input", "longitudinal")
    if inp_name not in inputs_by_name:
        raise ConfigError(f"{where}: input {inp_name!r} is not one of {sorted(inputs_by_name)}")
    inp = inputs_by_name[inp_name]
    outputs = [Dof.parse(x) for x in sw.get("outputs", [])] or [inp]
    # a swept stiffness replaces the row's complex stiffness: keep each row's loss factor
    base = np.broadcast_to(np.asarray(con.stiffness, complex), (len(st.interface_rows[con.name]),))[rows]
    eta = base.imag / np.where(base.real != 0, base.real, 1.0)
    swept = [v * (1 + 1j * eta) if np.any(eta) else v for v in values]
    res = st.assembly.sweep(con.name, "stiffness", swept, outputs, [inp], kind="receptance", directions=rows)
    prominence = float(job.table("peaks").get("prominence", 6.0))
    peaks = [pick_peaks(f, method="sum", refine="halfpower", prominence=prominence).frequency_hz for f in res.frfs]
    cond = {float(values[j]): _condition_at(st, con, rows, swept[j], outputs, inp) for j in (0, len(values) - 1)}
    return SweepStudy(sw.get("name", con.name), con.name, dirs, inp_name, values, peaks,
                      [SweepTrack(t) for t in track_peaks(peaks)], res, cond)


def _condition_at(st: Setup, con: Connector, rows: list, value, outputs, inp: Dof) -> tuple[float, list]:
    """Largest interface condition number, and its warnings, with ``con``'s rows set to ``value`` (N/m).

    The sweep itself updates the interface solve without forming each matrix,
    so the extreme values are coupled once more with diagnostics.
    """
    k = np.array(np.broadcast_to(np.asarray(con.stiffness, complex), (len(st.interface_rows[con.name]),)))
    k[rows] = value
    cons = [replace(c, stiffness=k) if c.name == con.name else c for c in st.connectors]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IllConditionedWarning)
        res = Assembly(list(st.assembly.subs.values()), cons).couple(outputs, [inp], kind="receptance")
    return float(np.nanmax(res.cond)), [str(w.message) for w in caught if issubclass(w.category, IllConditionedWarning)]


def sweeps(res: JobResult) -> list[SweepStudy]:
    """Every [[sweep]] of the job."""
    by_name = {res.input_names[d.label]: d for d in res.setup.test_inputs}
    return [sweep_study(res.setup, res.job, k, by_name) for k in range(len(res.job.table("sweep", [])))]


# ----------------------------------------------------------------------------- the sequence
@dataclass(frozen=True)
class Stage:
    """One step of a job: ``run(result_so_far)`` returns the value stored in ``JobResult.<field>``."""

    field: str
    run: Callable[[JobResult], object]
    progress: str


STAGES: list[Stage] = [
    Stage("inputs", lambda r: read_inputs(r.job), "reading the hull FRFs, the shaft model and the test data"),
    Stage("setup", lambda r: setup(r.inputs), "virtual points and substructures"),
    Stage("prediction", predict, "coupling the hull and the shaft through the bearings"),
    Stage("peaks", find_peaks, "peaks of the prediction and the test"),
    Stage("modes", identify_modes_stage, "modal identification of the test and the prediction"),
    Stage("correlation", correlate, "pairing with the test"),
    Stage("load_paths", load_paths, "bearing load paths"),
    Stage("sweeps", sweeps, "stiffness sweeps"),
]


def run_stages(job, stages: list[Stage] | None = None, result: JobResult | None = None,
               on_stage: Callable[[Stage], None] | None = None) -> JobResult:
    """Run ``stages`` (default :data:`STAGES`) in order on ``job``; returns the :class:`JobResult`.

    ``result`` continues an earlier partial run; ``on_stage`` is called before
    each stage (e.g. to print progress). Seconds per stage go to ``result.timings``.
    """
    from . import __version__

    res = result if result is not None else JobResult(job, __version__)
    for stage in STAGES if stages is None else stages:
        if on_stage is not None:
            on_stage(stage)
        t0 = time.perf_counter()
        setattr(res, stage.field, stage.run(res))
        res.timings[stage.field] = time.perf_counter() - t0
    return res


__all__ = ["STAGES", "Stage", "run_stages", "read_inputs", "setup", "predict", "find_peaks", "identify_modes_stage",
           "modal_settings", "reference_dofs", "correlate",
           "load_paths", "sweeps", "sweep_study", "bearing_forces", "svd_shapes", "to_global", "sha256"]
