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

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .coupling import Assembly, Connector, Substructure
from .dofs import Dof, DofTable
from .errors import ConfigError, DofMismatchError, IllConditionedWarning
from .frf import FRF
from .interface import Frame, apply_virtual_points
from .results import (
    CorrelationResult,
    Inputs,
    JobResult,
    LoadPaths,
    ModalResult,
    PeakResult,
    Prediction,
    Setup,
    SweepStudy,
    SweepTrack,
    nearest_tags,
)
from .stage_bearings import (  # noqa: F401
    _bearing_connector,
    _points,
    _row_stiffness,
    _with_row_stiffness,
    neglected_by_translations_only,
    reliability,
)
from .stage_inputs import (  # noqa: F401  (re-exported: stages is the public entry)
    _group_of,
    _in_band,
    _Key,
    check_shaft_positions,
    read_inputs,
    sha256,
    unconnected_bearings,
)


# ----------------------------------------------------------------------------- frames and labels
def to_global(frame: Frame, dof: Dof, group: str) -> Dof:
    """Global DOF of a local DOF whose axis maps onto one global axis."""
    rot = dof.axis >= 3
    v = frame.rotation[:, dof.axis % 3] * dof.sign * (frame.handedness if rot else 1.0)
    k = int(np.argmax(np.abs(v)))
    if not np.isclose(abs(v[k]), 1.0, atol=1e-9):
        raise ConfigError(f"DOF {dof.label} of {group!r} is not along a global axis in the declared frame")
    return Dof(dof.node, k + 3 * rot, int(np.sign(v[k])), group)


# ----------------------------------------------------------------------------- stage 2: setup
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
                 input_names=_input_names(job, model, t_in), sweep_outputs=sweep_outputs,
                 points=tuple(points))


def _input_names(job, model, t_in: list) -> dict:
    """Input label -> name, from ``[test] input_names`` (or ``[prediction]``; keys may be layout names)."""
    table = "test" if job.spec.get("test") is not None else "prediction"
    given = {_shaft_dof(job, model, k, f"[{table}] input_names", "shaft").label: v
             for k, v in job.table(table).get("input_names", {}).items()}
    return {d.label: given.get(d.label, d.label) for d in t_in}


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
    s["window_decay"] = job.table("test").get("window_decay", 0.0)
    if not (np.isfinite(s["window_decay"]) and s["window_decay"] >= 0):
        raise ConfigError(f"{job.path}: [test] window_decay = {s['window_decay']!r}: expected the exponential "
                          "window's decay rate >= 0 in 1/s (ln(1 / end value) / record length)")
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
    """Modes of the test FRFs and of the predicted FRFs in the job's band (:mod:`hybridfbsm.modal_id`).

    The test keeps the default selection (a mode must carry a quarter of the
    whole measured response at its frequency). The prediction is noise-free
    and its extra references exist to excite modes the others do not, so its
    weak-mode rule is judged per reference
    (``SelectionRules(contribution_per_reference=True)``): a mode one
    reference excites is not dropped beside a large mode of another, and a
    predicted close pair keeps both poles (docs/modal_id.md, "Test and
    prediction in a job").

    On both sides, an FRF peak of the peaks stage with no mode near it is
    refitted in its own band, or kept as a mode estimate
    (:func:`hybridfbsm.modal_id.revisit.revisit_peaks`).
    """
    from .modal_id import SelectionRules, identify_modes, merge_modes
    from .modal_id.revisit import revisit_peaks

    s = modal_settings(res.job)
    test = res.inputs.test_frf
    band = (float(res.inputs.freq[0]), float(res.inputs.freq[-1]))
    test_est = identify_modes(test, band=band, max_order=s["max_order"], weighting=s["weighting"],
                              window_decay=s["window_decay"])
    refs = reference_dofs(res.setup)
    kind = res.job.table("output").get("kind", "accelerance")
    pred = res.prediction.frf
    per_ref = SelectionRules(contribution_per_reference=True)
    pred_est = identify_modes(pred, band=band, max_order=s["max_order"], weighting="rms", rules=per_ref)
    if len(refs) > len(res.setup.test_inputs):  # more references; keep the modes only the test's own show
        wide = res.setup.assembly.couple(res.setup.test_outputs, refs, kind=kind, diagnostics=False).frf
        wide_est = identify_modes(wide, band=band, max_order=s["max_order"], weighting="rms", rules=per_ref)
        pred_est = merge_modes(wide, wide_est, pred_est, band, freq_tol=s["close"])
        pred = wide
    if res.peaks is not None:  # a clear peak without a mode is looked at again (docs/modal_id.md)
        pk = res.peaks
        test_est = revisit_peaks(test, test_est, pk.test.frequency_hz, pk.test.damping, band,
                                 window_decay=s["window_decay"])
        pred_est = revisit_peaks(pred, pred_est, pk.predicted.frequency_hz, pk.predicted.damping, band)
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

    Modes pair one-to-one over the band by frequency and MAC, close modes
    by their angle to the other side's close-mode span
    (:func:`hybridfbsm.correlate.pair_modes_global`); every mode left
    unpaired gets its reason (``CorrelationResult.unpaired``). The modal
    file of the job, when given, is paired with the identified test modes
    the same way.
    """
    from .correlate import automac, mac, pair_frequencies, pair_modes_global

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
    pairing = pair_modes_global(t.frequency_hz, t.shapes, p.frequency_hz, p.shapes, mac_min=mac_min,
                                freq_window=window, close=close, test_tags=modes.test_tags,
                                model_tags=modes.predicted_tags)
    out.mode_pairs, out.pair_score = pairing.pairs, pairing.score
    out.unpaired = _unpaired_rows(pairing, modes)
    _pair_file(out, res, window, mac_min, close)
    return out


def _unpaired_rows(pairing, modes) -> list[dict]:
    """One row per unpaired test or predicted mode: side, tag, frequency (Hz) and the reason."""
    rows = []
    for side, est, tags, reasons in (("test", modes.test, modes.test_tags, pairing.test_reason),
                                     ("prediction", modes.predicted, modes.predicted_tags, pairing.model_reason)):
        rows += [{"side": side, "tag": tags[k], "freq_hz": float(est.frequency_hz[k]), "reason": r}
                 for k, r in enumerate(reasons) if r]
    return rows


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
    from .coupling.forces import connector_forces

    return connector_forces(st.assembly, inputs).by_row()


def load_paths(res: JobResult) -> LoadPaths:
    """Bearing forces per unit force of each test input."""
    from .coupling.forces import connector_forces

    st = res.setup
    names = res.input_names
    cf = connector_forces(st.assembly, st.test_inputs)
    return LoadPaths(res.inputs.freq, cf.by_row(), [names[d.label] for d in st.test_inputs], cf)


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


def sweeps(res: JobResult) -> list[SweepStudy]:
    """Every [[sweep]] of the job."""
    by_name = {res.input_names[d.label]: d for d in res.setup.test_inputs}
    return [sweep_study(res.setup, res.job, k, by_name) for k in range(len(res.job.table("sweep", [])))]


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
    """One step of a job: ``run(result_so_far)`` returns the value stored in ``JobResult.<field>``.

    ``skipped(job)``, when given, returns why the stage has nothing to do for that job (for the
    progress line), or None.
    """

    field: str
    run: Callable[[JobResult], object]
    progress: str
    skipped: Callable[[object], str | None] | None = None

    def progress_line(self, job) -> str:
        """The progress text of this stage for ``job`` (says when the stage is skipped, and why)."""
        why = self.skipped(job) if self.skipped is not None else None
        return self.progress if why is None else f"{self.progress}: skipped, {why}"


def _without(key: str, label: str) -> Callable[[object], str | None]:
    return lambda job: None if job.spec.get(key) else f"the job has no {label}"


STAGES: list[Stage] = [
    Stage("inputs", lambda r: read_inputs(r.job), "reading the hull FRFs, the shaft model and the test data"),
    Stage("setup", lambda r: setup(r.inputs), "virtual points and substructures"),
    Stage("prediction", predict, "coupling the hull and the shaft through the bearings"),
    Stage("peaks", find_peaks, "peaks of the prediction and the test"),
    Stage("modes", lambda r: identify_modes_stage(r) if r.inputs.test_frf is not None else None,
          "modal identification of the test and the prediction", _without("test", "[test]")),
    Stage("correlation", lambda r: correlate(r) if r.inputs.test_frf is not None else None,
          "pairing with the test", _without("test", "[test]")),
    Stage("load_paths", load_paths, "bearing load paths"),
    Stage("power", lambda r: _power(r), "power flow through the bearings into the hull"),
    Stage("sweeps", sweeps, "stiffness sweeps", _without("sweep", "[[sweep]]")),
    Stage("reliability", reliability, "reliability of the virtual-point DOFs"),
    Stage("export", export, "predictions for export"),
    Stage("uncertainty", lambda r: _uncertainty(r), "measurement uncertainty through the coupling",
          _without("uncertainty", "[uncertainty]")),
    Stage("identify", lambda r: _identify(r), "bearing identification", _without("identify", "[[identify]]")),
    Stage("tpa", lambda r: _tpa(r), "transfer path analysis of the operational data", _without("tpa", "[tpa]")),
    Stage("campbell", lambda r: _campbell(r), "interference diagram of the coupled system at speed",
          lambda job: _without("operation", "[operation]")(job) or (
              "[operation] diagram = false" if job.table("operation").get("diagram", True) is False else None)),
    Stage("operate", lambda r: _operate(r), "operating response across the speed range",
          lambda job: None if job.spec.get("operation") is not None and job.spec.get("excitation")
          else "the job has no [operation] with [[excitation]]"),
]


def _tpa(res: JobResult):
    from .pipeline.stages.tpa import run

    return run(res) if res.job.spec.get("tpa") else None


def _campbell(res: JobResult):
    from .pipeline.stages import campbell

    return campbell.run(res)


def _power(res: JobResult):
    from .pipeline.stages import power

    return power.run(res)


def _operate(res: JobResult):
    from .pipeline.stages import operate

    return operate.run(res)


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
