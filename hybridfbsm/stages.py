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
from .errors import ConfigError, DofMismatchError, GridError, HybridFBSMError, IllConditionedWarning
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
class _Key:
    """Context naming the job file and key in any error of reading or parsing one job value.

    A HybridFBSMError keeps its type; a builtin ValueError, TypeError or
    KeyError (a value numpy or a parser could not take) becomes a ConfigError.
    """

    def __init__(self, job, where: str):
        self.job, self.where = job, where

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        if exc is None or not isinstance(exc, (HybridFBSMError, ValueError, TypeError, KeyError)):
            return False
        text = str(exc)
        if isinstance(exc, HybridFBSMError) and str(self.job.path) in text:
            return False
        cls = type(exc) if isinstance(exc, HybridFBSMError) else ConfigError
        raise cls(f"{self.job.path}: {self.where}: {text}") from None


def read_inputs(job) -> Inputs:
    """Read the hull FRFs, the shaft model and the test data (when the job has a [test]); check band and DOFs."""
    from hybridfbsm import importers

    from . import shaftline

    files = {}
    hull_t = job.table("hull")
    with _Key(job, "[hull] file"):
        hull_path = job.file("hull", "file")
        files["hull"] = hull_path
        hull = importers.read(hull_path)
    units = hull_t.get("units")
    if hull.units == "unknown":
        if units is None:
            raise ConfigError(f"{job.path}: [hull] file {hull_path}: the file gives no units; declare them in "
                              "[hull] units = 'g/N' ...")
        with _Key(job, f"[hull] units = {units!r}"):
            hull = hull.scaled(unit_factor(units, hull.kind))
    elif units is not None:
        raise ConfigError(f"{job.path}: [hull] units = {units!r}, but {hull_path.name} gives its own units "
                          "(converted on import); remove the key")
    band = job.table("band")
    f_min, f_max = float(band.get("f_min", 0.0)), float(band.get("f_max", np.inf))
    if f_min <= 0:
        raise ConfigError(f"{job.path}: [band] f_min must be > 0 Hz (the coupling works in receptance)")
    with _Key(job, "[hull] file"):
        hull = _in_band(hull, hull_path, f_min, f_max)
    with _Key(job, "[hull] frame"):
        frame = Frame.from_dict(hull_t.get("frame", {"x": "+X", "y": "+Y"}))
    points = []
    for k, vp in enumerate(hull_t.get("virtual_points", [])):  # keys and values checked by check_job
        with _Key(job, f"[[hull.virtual_points]] #{k + 1} ({vp['name']!r})"):
            points.append(VirtualPoint.from_nodes(vp["name"], int(vp["node"]), vp["centre"], hull, vp["sensors"],
                                                  vp["impacts"], n_dof=int(vp.get("n_dof", 6))))
    with _Key(job, "[shaft] config"):
        shaft_path = job.file("shaft", "config")
        files["shaft"] = shaft_path
        cfg = shaftline.load_config(shaft_path)
        model = shaftline.build(cfg, bearings="free")
        bearings = {b.name: b for b in shaftline.connectors(cfg, speed_rpm=job.table("shaft").get("speed_rpm"))}
    _check_connections(job, bearings, shaft_path)
    test_frf = test_modal = None
    if job.spec.get("test") is not None:
        test_frf, test_modal = _read_test(job, files, f_min, f_max, model)
    return Inputs(job, hull.freq, hull, frame, points, cfg, model, bearings, test_frf, test_modal, files,
                  {k: sha256(p) for k, p in files.items()})


def _check_connections(job, bearings: dict, shaft_path: Path):
    """Every [[connection]] names a bearing of the shaft, once."""
    seen = set()
    for k, con in enumerate(job.table("connection", [])):
        name = con.get("bearing")
        if name not in bearings:
            raise ConfigError(f"{job.path}: [[connection]] #{k + 1}: bearing {name!r} is not in "
                              f"{shaft_path.name}; it has {sorted(bearings)}")
        if name in seen:
            raise ConfigError(f"{job.path}: [[connection]] #{k + 1}: bearing {name!r} is connected twice")
        seen.add(name)


def unconnected_bearings(job, bearings) -> list[str]:
    """Bearings of the shaft configuration that no [[connection]] joins to the hull (left free)."""
    joined = {c.get("bearing") for c in job.table("connection", [])}
    return [b for b in bearings if b not in joined]


def _read_test(job, files: dict, f_min: float, f_max: float, model):
    """The test FRFs (in the job's kind) and the modal fit, their shaft channels checked against the model."""
    from hybridfbsm import importers

    with _Key(job, "[test] frf"):
        files["test"] = job.file("test", "frf")
        test_frf = _in_band(importers.read(files["test"]), files["test"], f_min, f_max)
        if test_frf.units == "unknown":
            raise ConfigError(f"{files['test']}: the file gives no units: the test FRFs must carry them "
                              "(unit fields of the UFF, CSV or HDF5 file)")
        test_frf = test_frf.to_kind(job.table("output").get("kind", "accelerance"))
    with _Key(job, "[test] frf"):
        check_shaft_positions(job, test_frf, model, files["test"])
    test_modal = None
    with _Key(job, "[test] modal"):
        mp = job.file("test", "modal", required=False)
        if mp is not None:
            files["test_modal"] = mp
            test_modal = importers.read_modal(mp)
    return test_frf, test_modal


def check_shaft_positions(job, frf: FRF, model, path: Path, tol: float | None = None):
    """Shaft channels of a test file whose coordinates (when the file has them) are not at their model node.

    A layout change renumbers the shaft nodes; a test file that still carries
    the old numbers would address the wrong DOFs. When the file gives node
    coordinates (global frame, m), every shaft channel must lie within
    ``tol`` (``[test] position_tolerance``, default 0.01 m) of the model
    node of its number.

    Raises
    ------
    DofMismatchError
        Names the channel, both positions and the model node at the file's position.
    """
    tol = float(job.table("test").get("position_tolerance", 0.01)) if tol is None else tol
    for dofs in (frf.outputs, frf.inputs):
        xyz = np.asarray(dofs.coords, float)
        if xyz.size == 0 or not np.isfinite(xyz).any() or not np.any(xyz):
            continue  # the file carries no coordinates
        for d, p in zip(dofs, xyz):
            if _group_of(job, d) != "shaft" or not np.all(np.isfinite(p)):
                continue
            at = model.nodes.get(d.node)
            if at is None:
                raise DofMismatchError(f"{path}: channel {d.label}: the shaft model has no node {d.node}")
            if np.linalg.norm(np.asarray(at) - p) > tol:
                near = min(model.nodes, key=lambda n: np.linalg.norm(np.asarray(model.nodes[n]) - p))
                raise DofMismatchError(
                    f"{path}: channel {d.label} lies at {np.round(p, 4).tolist()} m but model node {d.node} is at "
                    f"{np.round(np.asarray(at), 4).tolist()} m (node {near} is there): a stale node number? "
                    "Renumber the channel or name the point by its layout name")


def _in_band(frf: FRF, path: Path, f_min: float, f_max: float) -> FRF:
    """The lines of ``frf`` in the band; a GridError when the file does not cover it."""
    if frf.freq[0] > f_min + 1e-9 or frf.freq[-1] < f_max - 1e-9:
        raise GridError(f"{path}: its lines {frf.freq[0]:g}-{frf.freq[-1]:g} Hz do not cover the job's band "
                        f"{f_min:g}-{f_max:g} Hz")
    return frf.band(f_min, f_max)


# ----------------------------------------------------------------------------- stage 2: setup
def _bearing_connector(bearing, hull_node: int, freq: np.ndarray, translations_only: bool = False,
                       vp_dofs: int | None = None) -> tuple[Connector, list[str], list[Dof]]:
    """The coupling connector of one shaft bearing (:class:`~hybridfbsm.coupling.BearingSpec`) joined to a hull node.

    Offset spring points and full 6x6 matrices are kept
    (:meth:`~hybridfbsm.coupling.Connector.from_bearing`); the hull side
    joins at ``hull_node`` (the virtual point at the spring point).
    ``translations_only`` drops the bearing's rotational rows and columns
    (:func:`neglected_by_translations_only` says what that neglects).
    ``vp_dofs`` is the number of DOFs of the virtual point at ``hull_node``
    (None: a measured node); rotational rows meeting a 3-DOF point are refused.

    Returns
    -------
    (Connector, directions, shaft DOFs)
    """
    if translations_only:
        bearing = _translations_of(bearing)
    rot = [d for d in bearing.directions if d.startswith("R")]
    if rot and vp_dofs == 3:
        raise ConfigError(f"connection {bearing.name!r}: the bearing acts in {rot} (rotational rows of its 6x6) "
                          f"but the virtual point at hull node {hull_node} has 3 DOFs (no {', '.join(rot)}); set "
                          "n_dof = 6 on the point or translations_only = true on the connection")
    con = Connector.from_bearing(bearing, bearing.dofs_at(hull_node, "hull"), freq=freq)
    return con, list(bearing.directions), list(con.dofs_b)


def _translations_of(bearing):
    """The bearing restricted to its translational directions (a new BearingSpec)."""
    keep = [d for d in bearing.directions if not d.startswith("R")]
    if not keep:
        raise ConfigError(f"connection {bearing.name!r}: translations_only leaves no direction (it acts in "
                          f"{list(bearing.directions)})")
    return replace(bearing, directions=tuple(keep))


def neglected_by_translations_only(bearing, freq: np.ndarray) -> str:
    """What joining ``bearing`` by translations only neglects, in words (with the largest terms dropped)."""
    axes = bearing.axes
    rot = [a for a in axes if a >= 3]
    if not rot:
        return f"{bearing.name}: translations only changes nothing (it acts in {list(bearing.directions)})."
    K, _ = bearing.matrices(bearing.grid(freq))
    K = np.abs(K if K.ndim == 2 else K[0])
    from .dofs import AXES

    terms = sorted(((K[i, j], f"K[{AXES[i]},{AXES[j]}]") for i in axes for j in axes if (i >= 3 or j >= 3)
                    and K[i, j] > 0), reverse=True)[:4]
    listed = ", ".join(f"{n} = {v:.3g}" for v, n in terms)
    return (f"{bearing.name}: translations only: joins {[d for d in bearing.directions if not d.startswith('R')]} "
            f"and neglects the rotational rows {[AXES[a] for a in rot]}: the tilt/torsion stiffness and its cross "
            f"terms ({listed}; N m/rad, N/rad) and the hull seat's rotations at the spring point. The shaft "
            "node's rotation still moves the spring point through the rigid offset.")


def _points(inp: Inputs) -> list:
    """The job's virtual points, with noise weights where ``weights = "noise"``."""
    from .reliability import noise_weights

    how = {vp["name"]: vp.get("weights", "none") for vp in inp.job.table("hull").get("virtual_points", [])}
    out = []
    for vp in inp.points:
        w = how.get(vp.name, "none")
        if w not in ("none", "noise"):
            raise ConfigError(f"{inp.job.path}: virtual point {vp.name!r}: weights = {w!r}; expected 'none' or "
                              "'noise'")
        out.append(noise_weights(inp.hull_frf, vp) if w == "noise" else vp)
    return out


def setup(inp: Inputs) -> Setup:
    """Virtual points on the hull, shaft FRFs at the DOFs needed, connectors, assembly.

    The outputs and inputs of the prediction are the test's (hull channels
    mapped to the global frame), or, in a prediction-only job (no
    ``[test]``), those of ``[prediction]``.
    """
    job = inp.job
    with _Key(job, "[[hull.virtual_points]]"):
        points = _points(inp)
        vp = apply_virtual_points(inp.hull_frf, points, keep_others=True)
    n_dof = {p.node: p.n_dof for p in points}
    cons, iface_shaft, rows = [], [], {}
    for k, spec in enumerate(job.table("connection")):
        b = inp.bearings[spec["bearing"]]
        hull_node = int(spec["hull_node"])
        if not any(d.node == hull_node for d in vp.frf.outputs):
            raise DofMismatchError(f"{job.path}: [[connection]] #{k + 1} ({spec['bearing']!r}): hull_node = "
                                   f"{hull_node} is neither a virtual point nor a measured node of the hull")
        with _Key(job, f"[[connection]] #{k + 1} ({spec['bearing']!r})"):
            con, dirs, shaft_dofs = _bearing_connector(b, hull_node, inp.freq, bool(spec.get("translations_only")),
                                                       n_dof.get(hull_node))
        cons.append(con)
        rows[con.name] = dirs
        iface_shaft += shaft_dofs
    t_out, t_in = _test_dofs(inp) if inp.test_frf is not None else _prediction_dofs(inp, iface_shaft)
    model = inp.shaft_model
    wanted = [Dof.parse(x) if isinstance(x, str) else x for x in iface_shaft] + t_out + t_in
    wanted += [_shaft_dof(job, model, x, "[shaft] extra_dofs") for x in job.table("shaft").get("extra_dofs", [])]
    wanted += [_shaft_dof(job, model, x, "[output] export", "shaft") for x in job.table("output").get("export", [])]
    sweep_outputs = {k: [_shaft_dof(job, model, x, f"[[sweep]] #{k + 1} outputs") for x in sw.get("outputs", [])]
                     for k, sw in enumerate(job.table("sweep", []))}
    wanted += [d for dofs in sweep_outputs.values() for d in dofs]
    shaft_dofs = DofTable(list(dict.fromkeys(d for d in wanted if d.group == "shaft")))
    labels = [d.label for d in shaft_dofs]
    with _Key(job, "[shaft] config"):
        shaft_frf = inp.shaft_model.frf(inp.freq, labels, labels, kind="receptance")
    subs = [Substructure("hull", vp.frf, frame=inp.hull_frame), Substructure("shaft", shaft_frf)]
    notes = []
    free = unconnected_bearings(job, inp.bearings)
    if free:
        notes.append(f"{job.path}: bearing(s) {', '.join(free)} of {inp.files['shaft'].name} have no "
                     "[[connection]]: left free (not joined to the hull)")
        warnings.warn(notes[-1], UserWarning, stacklevel=2)
    return Setup(Assembly(subs, cons), cons, vp, t_out, t_in, rows, notes=notes,
                 input_names=_input_names(job, model, t_in), sweep_outputs=sweep_outputs)


def _input_names(job, model, t_in: list) -> dict:
    """Input label -> name, from ``[test] input_names`` (or ``[prediction]``; keys may be layout names)."""
    table = "test" if job.spec.get("test") is not None else "prediction"
    given = {_shaft_dof(job, model, k, f"[{table}] input_names", "shaft").label: v
             for k, v in job.table(table).get("input_names", {}).items()}
    return {d.label: given.get(d.label, d.label) for d in t_in}


def _group_of(job, dof: Dof) -> str:
    lo, hi = job.table("test").get("hull_nodes", [1000, 10**9])
    return "hull" if lo <= dof.node <= hi else "shaft"


def _shaft_dof(job, model, label, where: str, group: str = "") -> Dof:
    """A global DOF from a job label; a shaft node may be named by its layout name ("shaft/stern_bearing:+Y")."""
    with _Key(job, f"{where}: {label!r}"):
        text = str(label)
        grp, _, rest = text.rpartition("/")
        if (grp or group) == "shaft" or (not grp and rest.rpartition(":")[0].strip() in model.named_nodes):
            return model.dof(rest).with_group("shaft")
        return Dof.parse(text, group or None) if group else Dof.parse(text)


def _test_dofs(inp: Inputs) -> tuple[list[Dof], list[Dof]]:
    """Global outputs and inputs of the test FRF; ``[test] input_names`` must name test inputs."""
    job = inp.job
    t_out = [to_global(inp.hull_frame, d, "hull") if _group_of(job, d) == "hull" else d.with_group("shaft")
             for d in inp.test_frf.outputs]
    t_in = [d.with_group(_group_of(job, d)) for d in inp.test_frf.inputs]
    if any(d.group != "shaft" for d in t_in):
        raise ConfigError(f"{inp.files['test']}: test inputs must be on the shaft (got {[str(d) for d in t_in]})")
    labels = [d.label for d in t_in]
    for key in job.table("test").get("input_names", {}):
        label = _shaft_dof(job, inp.shaft_model, key, "[test] input_names", "shaft").label
        if label not in labels:
            raise ConfigError(f"{job.path}: [test] input_names: {key!r} is not an input of the test file "
                              f"{inp.files['test'].name}; its inputs are {labels}")
    return t_out, t_in


def _prediction_dofs(inp: Inputs, iface_shaft: list) -> tuple[list[Dof], list[Dof]]:
    """Outputs and inputs of a prediction-only job: ``[prediction] inputs`` (shaft) and ``outputs``.

    Outputs default to the inputs and the shaft side of every bearing.
    """
    job, model = inp.job, inp.shaft_model
    pt = job.table("prediction")
    t_in = [_shaft_dof(job, model, x, "[prediction] inputs", "shaft") for x in pt.get("inputs", [])]
    if not t_in:
        raise ConfigError(f"{job.path}: a job without [test] needs [prediction] inputs = [shaft DOF labels]")
    given = pt.get("outputs")
    if given:
        t_out = [_shaft_dof(job, model, x, "[prediction] outputs") for x in given]
    else:
        t_out = list(dict.fromkeys(t_in + [Dof.parse(x) if isinstance(x, str) else x for x in iface_shaft]))
    return t_out, t_in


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
    from .peaks import PeakTable

    settings = res.job.table("peaks")
    test = res.inputs.test_frf
    return PeakResult(_cmif_peaks(res.prediction.frf, settings),
                      _cmif_peaks(test, settings) if test is not None else PeakTable.empty())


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

    The force of a connector row is ``Z (T_a u_a - T_b u_b)``: the relative
    motion of its two sides at the spring point (through the rigid offset
    when the spring point is off the shaft node), cross terms of a full
    impedance matrix included. Rigid rows (no impedance) give no force here.

    Returns
    -------
    dict
        'bearing:dir' -> (n_f, n_in) complex array, N/N (N m/N for a rotational row).
    """
    outs = list(dict.fromkeys(d for c in st.connectors for side in "ab" for row in c.terms(side) for d, _ in row))
    res = st.assembly.couple(outs, inputs, kind="receptance", diagnostics=False)
    pos = {d: i for i, d in enumerate(outs)}
    forces = {}
    for c in st.connectors:
        rel = np.zeros((len(res.freq), c.size, len(inputs)), complex)
        for r, (ta, tb) in enumerate(zip(c.terms("a"), c.terms("b"))):
            for terms, sign in ((ta, 1.0), (tb, -1.0)):
                for d, w in terms:
                    rel[:, r] += sign * w * res.data[:, pos[d]]
        z = c.impedance(res.freq)
        z = z if z.ndim == 3 else z[:, :, None] * np.eye(c.size)  # per-direction values -> diagonal matrix
        force = z @ rel
        for j, direction in enumerate(st.interface_rows[c.name]):
            forces[f"{c.name}:{direction}"] = force[:, j, :]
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
    outputs = getattr(st, "sweep_outputs", {}).get(k) or [Dof.parse(x) for x in sw.get("outputs", [])] or [inp]
    # a swept stiffness replaces the row's complex stiffness: keep each row's loss factor
    base = _row_stiffness(con)[rows]
    eta = base.imag / np.where(base.real != 0, base.real, 1.0)
    swept = [v * (1 + 1j * eta) if np.any(eta) else v for v in values]
    res = st.assembly.sweep(con.name, "stiffness", swept, outputs, [inp], kind="receptance", directions=rows)
    prominence = float(job.table("peaks").get("prominence", 6.0))
    peaks = [pick_peaks(f, method="sum", refine="halfpower", prominence=prominence).frequency_hz for f in res.frfs]
    cond = {float(values[j]): _condition_at(st, con, rows, swept[j], outputs, inp) for j in (0, len(values) - 1)}
    return SweepStudy(sw.get("name", con.name), con.name, dirs, inp_name, values, peaks,
                      [SweepTrack(t) for t in track_peaks(peaks, values=values)], res, cond)


def _condition_at(st: Setup, con: Connector, rows: list, value, outputs, inp: Dof) -> tuple[float, list]:
    """Largest interface condition number, and its warnings, with ``con``'s rows set to ``value`` (N/m).

    The sweep itself updates the interface solve without forming each matrix,
    so the extreme values are coupled once more with diagnostics.
    """
    cons = [_with_row_stiffness(c, rows, value) if c.name == con.name else c for c in st.connectors]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IllConditionedWarning)
        res = Assembly(list(st.assembly.subs.values()), cons).couple(outputs, [inp], kind="receptance")
    return float(np.nanmax(res.cond)), [str(w.message) for w in caught if issubclass(w.category, IllConditionedWarning)]


def _row_stiffness(con: Connector) -> np.ndarray:
    """Direct (diagonal) complex stiffness of each row (N/m), at the first line when frequency-dependent."""
    k = np.asarray(con.stiffness, complex)
    if con.freq is not None and k.ndim >= 1:
        k = k[0]
    if k.ndim == 2:  # a full matrix: its diagonal
        k = np.diagonal(k)
    return np.array(np.broadcast_to(k, (con.size,)))


def _with_row_stiffness(con: Connector, rows: list, value) -> Connector:
    """``con`` with the direct stiffness of ``rows`` set to ``value`` (N/m); cross terms and the rest kept."""
    k = np.array(np.asarray(con.stiffness, complex))
    full = k.ndim == (3 if con.freq is not None else 2)
    if not full:
        k = np.array(np.broadcast_to(k, ((len(con.freq),) if con.freq is not None and k.ndim else ()) + (con.size,)))
        k[..., rows] = value
        return replace(con, stiffness=k)
    idx = np.asarray(rows)
    k[..., idx, idx] = value
    return replace(con, stiffness=k)


def sweeps(res: JobResult) -> list[SweepStudy]:
    """Every [[sweep]] of the job."""
    by_name = {res.input_names[d.label]: d for d in res.setup.test_inputs}
    return [sweep_study(res.setup, res.job, k, by_name) for k in range(len(res.job.table("sweep", [])))]


# ----------------------------------------------------------------------------- stage 8: VP reliability
def reliability(res: JobResult):
    """Per-seat reliability of the virtual-point DOFs; warns on connector rows that use noisy DOFs.

    Returns
    -------
    hybridfbsm.reliability.ReliabilityResult
    """
    from .errors import UnreliableDofWarning
    from .interface import frame_map
    from .reliability import NSR_MAX, ReliabilityResult, seat_reliability

    inp, st = res.inputs, res.setup
    threshold = float(res.job.table("reliability").get("nsr_max", NSR_MAX))
    points = _points(inp)
    seats = {vp.name: seat_reliability(inp.hull_frf, vp, st.vp_result.frf) for vp in points}
    by_node = {vp.node: vp.name for vp in points}
    out = ReliabilityResult(seats, threshold)
    band = f"{inp.freq[0]:g}-{inp.freq[-1]:g} Hz"
    for c in st.connectors:
        for r, terms in enumerate(c.terms("a")):
            hull = [d for d, w in terms if d.group == "hull" and w != 0]
            local, _ = frame_map(inp.hull_frame, hull)
            for d in local:
                seat = by_node.get(d.node)
                if seat is None:
                    continue
                s = seats[seat]
                v = float(s.nsr_median[s.dofs.index(d.label)])
                if v <= threshold:
                    continue
                out.flagged.append({"connector": c.name, "row": st.interface_rows[c.name][r], "seat": seat,
                                    "dof": d.label, "nsr": v})
                warnings.warn(f"connector {c.name!r} row {st.interface_rows[c.name][r]} uses DOF {d.label} of seat "
                              f"{seat!r}: noise-to-signal {v:.3g} (median over {band}) > {threshold:g}; weight the "
                              "virtual point (weights = 'noise'), add sensors, or couple translations only",
                              UnreliableDofWarning, stacklevel=2)
    for spec in res.job.table("connection"):
        if spec.get("translations_only"):
            out.notes.append(neglected_by_translations_only(inp.bearings[spec["bearing"]], inp.freq))
    return out


# ----------------------------------------------------------------------------- stage 9: export
def export(res: JobResult):
    """The coupled prediction at the test DOFs (and ``[output] export`` extra outputs), and the bearing forces.

    Returns
    -------
    hybridfbsm.export.Export
    """
    from .export import prediction_export

    return prediction_export(res)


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
    Stage("modes", lambda r: identify_modes_stage(r) if r.inputs.test_frf is not None else None,
          "modal identification of the test and the prediction (none in a prediction-only job)"),
    Stage("correlation", lambda r: correlate(r) if r.inputs.test_frf is not None else None,
          "pairing with the test (none in a prediction-only job)"),
    Stage("load_paths", load_paths, "bearing load paths"),
    Stage("sweeps", sweeps, "stiffness sweeps"),
    Stage("reliability", reliability, "reliability of the virtual-point DOFs"),
    Stage("export", export, "predictions for export"),
    Stage("uncertainty", lambda r: _uncertainty(r), "measurement uncertainty through the coupling"),
    Stage("identify", lambda r: _identify(r), "bearing identification ([[identify]])"),
]


def _uncertainty(res: JobResult):
    from .stage_uncertainty import uncertainty

    return uncertainty(res)


def _identify(res: JobResult):
    from .bearing_id import identify

    return identify(res)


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
           "modal_settings", "reference_dofs", "correlate", "load_paths", "sweeps", "sweep_study", "bearing_forces",
           "reliability", "export", "neglected_by_translations_only", "svd_shapes", "to_global", "sha256"]
