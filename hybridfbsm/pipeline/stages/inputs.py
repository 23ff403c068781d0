"""Stage 1 of a job: read and check its inputs (:func:`read_inputs` -> :class:`~hybridfbsm.pipeline.result.Inputs`).

Every value read from the job is wrapped so that an error from deep inside
(a file, a frame, a DOF) names the job file and the key (:class:`_Key`).
"""
from __future__ import annotations

import hashlib
import os
import sys
import threading
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path

import numpy as np

from ...dofs import Dof
from ...errors import ConfigError, DofMismatchError, GridError, HybridFBSMError
from ...frf import FRF, grid_difference, unit_factor
from ...interface import Frame, VirtualPoint
from ..result import Inputs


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
    from ... import shaftline
    from ..job_hull import read_hull

    files = {}
    hull_t = job.settings.hull
    with _Key(job, "[hull] file"):
        hull_path = job.file("hull", "file")
        files["hull"] = hull_path
        hull = read_hull(job, hull_path)  # HDF5: only the band's lines and the channels the job uses
    units = hull_t.units
    if hull.units == "unknown":
        if units is None:
            raise ConfigError(f"{job.path}: [hull] file {hull_path}: the file gives no units; declare them in "
                              "[hull] units = 'g/N' ...")
        with _Key(job, f"[hull] units = {units!r}"):
            hull = hull.scaled(unit_factor(units, hull.kind))
    elif units is not None:
        raise ConfigError(f"{job.path}: [hull] units = {units!r}, but {hull_path.name} gives its own units "
                          "(converted on import); remove the key")
    f_min, f_max = job.settings.band.f_min, job.settings.band.f_max
    if f_min <= 0:
        raise ConfigError(f"{job.path}: [band] f_min must be > 0 Hz (the coupling works in receptance)")
    with _Key(job, "[hull] file"):
        hull = _in_band(hull, hull_path, f_min, f_max)
    with _Key(job, "[hull] frame"):
        frame = Frame.from_dict(hull_t.frame)
    points = []
    for k, vp in enumerate(hull_t.virtual_points):  # keys and values checked when the job was read
        with _Key(job, f"[[hull.virtual_points]] #{k + 1} ({vp.name!r})"):
            _check_centre(vp.centre, hull, [*vp.sensors, *vp.impacts])
            points.append(VirtualPoint.from_nodes(vp.name, vp.node, vp.centre, hull, vp.sensors, vp.impacts,
                                                  n_dof=vp.n_dof))
    with _Key(job, "[shaft] config"):
        shaft_path = job.file("shaft", "config")
        files["shaft"] = shaft_path
        cfg = shaftline.load_config(shaft_path)
        speed = job.settings.shaft.speed_rpm             # one speed: the spinning shaft and its journal tables
        model = shaftline.build(cfg, bearings="free", speed_rpm=speed)
        bearings = {b.name: b for b in shaftline.connectors(cfg, speed_rpm=speed)}
        files.update({f"bearing_table:{name}": p for name, p in shaftline.table_files(cfg).items()})
    if job.settings.operation is not None:  # the diagram's end speeds against any journal table, before computing
        with _Key(job, "[operation]"):
            ends = job.settings.operation.speeds_rpm
            for s in (ends[0], ends[-1]):
                shaftline.connectors(cfg, speed_rpm=s)
    _check_connections(job, bearings, shaft_path)
    test_frf = test_modal = None
    if job.settings.test is not None:
        test_frf, test_modal = _read_test(job, files, f_min, f_max, model)
        check_test_lines(job, test_frf, hull, files)
    check_hull_channels(job, hull, points, test_frf, files)
    unc = job.settings.uncertainty
    if unc is not None and unc.weighting and isinstance(unc.coherence_file, str):  # read and checked in its stage
        coherence = (job.base / unc.coherence_file).resolve()
        if coherence.is_file():
            files["coherence"] = coherence
    return Inputs(job, hull.freq, hull, frame, points, cfg, model, bearings, test_frf, test_modal, files,
                  Digests(files), job_sha256=sha256(job.path))


def _lower_priority():
    """Lower this thread's CPU priority (nice 19) on Linux, where it is a per-thread setting.

    The stages then keep the cores while the hash takes what they leave idle.
    Elsewhere (where the call would renice the whole process) nothing is done.
    """
    if sys.platform.startswith("linux"):
        try:
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 19)
        except OSError:  # not permitted: the hash runs at the process's priority
            pass


class Digests(Mapping):
    """SHA-256 (hex) of each input file by role, computed in a background thread.

    Hashing a 1.3 GB hull file takes about a second, twice as long as reading
    the part of it a job needs; the stages run meanwhile and a lookup waits for
    the hashes. Each distinct file is hashed once (the hull file is often the
    coherence file too). Pickles as a plain dict.

    Parameters
    ----------
    files : dict
        Role -> path.
    """

    def __init__(self, files: dict):
        self._files = dict(files)
        self._done: dict = {}
        self._error: OSError | None = None
        self._thread = threading.Thread(target=self._hash, name="hybridfbsm-sha256", daemon=True)
        self._thread.start()

    def _hash(self):
        _lower_priority()
        try:
            done = {p: sha256(p) for p in dict.fromkeys(self._files.values())}
            self._done = {k: done[p] for k, p in self._files.items()}
        except OSError as exc:        # raised where a hash is read
            self._error = exc

    def _wait(self) -> dict:
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._done

    def __getitem__(self, role):
        return self._wait()[role]

    def __iter__(self):
        return iter(self._files)

    def __len__(self):
        return len(self._files)

    def __reduce__(self):
        return (dict, (dict(self._wait()),))


def _check_centre(centre, hull: FRF, nodes: list):
    """A virtual point's centre near its channels: farther than twice their spread (+ 0.1 m) is a typo.

    The reduction is exact for any centre, so a centre on the wrong seat or
    a slipped decimal point (83.0 for 0.83) would only show as huge rotations.
    """
    xyz = [d.coord for d in (*hull.outputs, *hull.inputs) if d.node in set(nodes) and d.coord is not None]
    if not xyz:
        return  # no geometry: from_nodes names the node
    xyz = np.asarray(xyz, float)
    lo, hi = xyz.min(axis=0), xyz.max(axis=0)
    c = np.asarray(centre, float)
    dist = float(np.linalg.norm(c - np.clip(c, lo, hi)))
    limit = 2.0 * float(np.linalg.norm(hi - lo)) + 0.1
    if dist > limit:
        raise ConfigError(f"centre = {list(centre)} m is {dist:.3g} m from its channels, which lie within "
                          f"{np.round(lo, 3).tolist()}..{np.round(hi, 3).tolist()} m "
                          f"(hull frame, limit {limit:.2g} m): "
                          "a typo? The centre is the bearing seat's, among its sensors")


def _check_connections(job, bearings: dict, shaft_path: Path):
    """Every [[connection]] names a bearing of the shaft, once."""
    seen = set()
    for k, con in enumerate(job.settings.connection):
        name = con.bearing
        if name not in bearings:
            raise ConfigError(f"{job.path}: [[connection]] #{k + 1}: bearing {name!r} is not in "
                              f"{shaft_path.name}; it has {sorted(bearings)}")
        if name in seen:
            raise ConfigError(f"{job.path}: [[connection]] #{k + 1}: bearing {name!r} is connected twice")
        seen.add(name)


def unconnected_bearings(job, bearings) -> list[str]:
    """Bearings of the shaft configuration that no [[connection]] joins to the hull (left free)."""
    joined = {c.bearing for c in job.settings.connection}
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
        test_frf = test_frf.to_kind(job.settings.output.kind)
        test_frf = test_frf.replace(outputs=bare_groups(job, test_frf.outputs, files["test"]),
                                    inputs=bare_groups(job, test_frf.inputs, files["test"]))
    with _Key(job, "[test] frf"):
        check_shaft_positions(job, test_frf, model, files["test"])
    test_modal = None
    with _Key(job, "[test] modal"):
        mp = job.file("test", "modal", required=False)
        if mp is not None:
            files["test_modal"] = mp
            test_modal = importers.read_modal(mp)
            test_modal = replace(test_modal, dofs=bare_groups(job, test_modal.dofs, mp))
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
    tol = job.settings.position_tolerance if tol is None else tol
    for dofs in (frf.outputs, frf.inputs):
        xyz = np.asarray(dofs.coords, float)
        if xyz.size == 0 or not np.isfinite(xyz).any() or not np.any(xyz):
            continue  # the file carries no coordinates
        for d, p in zip(dofs, xyz, strict=True):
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


def check_test_lines(job, test: FRF, hull: FRF, files: dict) -> None:
    """Refuse a test file whose band lines are the hull's with some missing (or extra): name those lines.

    A test on another grid altogether (more than 5 % of the lines, or 10,
    differ) is left alone here; one that is the hull's grid with a few lines
    deleted (a cut row) would only fail much later.
    """
    lack, extra = grid_difference(test.freq, hull.freq)
    if not (lack.size or extra.size) or len(lack) + len(extra) > max(10, len(hull.freq) // 20):
        return
    if lack.size:
        raise GridError(f"{job.path}: [test] frf: {files['test']}: line(s) {_hz(lack)} of the band are missing from "
                        f"the file ({len(test.freq)} lines in {hull.freq[0]:g}-{hull.freq[-1]:g} Hz, the hull file "
                        f"{files['hull'].name} has {len(hull.freq)}); every line of the hull FRFs must be in it")
    raise GridError(f"{job.path}: [hull] file: {files['hull']}: line(s) {_hz(extra)} of the test file "
                    f"{files['test'].name} are missing from the hull file ({len(hull.freq)} lines in the band, the "
                    f"test has {len(test.freq)}); every line of the band must be in both")


def check_hull_channels(job, hull: FRF, points: list, test_frf: FRF | None, files: dict) -> None:
    """Every hull channel the job names is an output of the hull file (or a virtual point's DOF).

    The test's hull channels (``[test] hull_nodes``, hull frame) must be
    there in their direction; a ``hull/...`` label of ``[[sweep]] outputs``,
    ``[output] export`` or ``[prediction] outputs`` (global frame) at a node.
    Otherwise the coupling would fail later, naming neither file nor key.

    Raises
    ------
    DofMismatchError
        Naming the job key (or the test file and ``[test] hull_nodes``), the
        channel and the hull file.
    """
    have = {(d.node, d.axis) for d in hull.outputs}
    vp_nodes = {p.node for p in points}
    nodes = {n for n, _ in have} | vp_nodes
    hull_file = files["hull"]
    if test_frf is not None:
        lo, hi = job.settings.test.hull_nodes
        for d in test_frf.outputs:
            if _group_of(job, d) == "hull" and d.node not in vp_nodes and (d.node, d.axis) not in have:
                at = "no channel at that node" if d.node not in nodes else "other directions at that node only"
                raise DofMismatchError(
                    f"{job.path}: [test] frf: {files['test']}: hull channel {d.label} (node {d.node} is in [test] "
                    f"hull_nodes = [{lo}, {hi}]) is not an output of the [hull] file {hull_file} ({at}); add it to "
                    "the hull file, or correct the test file or hull_nodes")
    keys = [("[output] export", job.settings.output.export)]
    keys += [(f"[[sweep]] #{k + 1} outputs", sw.outputs) for k, sw in enumerate(job.settings.sweep)]
    if job.settings.prediction is not None:
        keys.append(("[prediction] outputs", job.settings.prediction.outputs))
    for key, labels in keys:
        for label in labels:
            grp, _, rest = str(label).rpartition("/")
            if grp != "hull":
                continue
            try:
                d = Dof.parse(rest)
            except DofMismatchError:
                continue  # named by the stage that reads it
            if d.node not in nodes:
                raise DofMismatchError(f"{job.path}: {key}: {label!r}: the [hull] file {hull_file} has no channel "
                                       f"at node {d.node} (nor is it a virtual point's node)")


def _hz(freq) -> str:
    shown = ", ".join(f"{f:g}" for f in freq[:6])
    return shown + (f" ... ({len(freq)} in all)" if len(freq) > 6 else "") + " Hz"


def bare_groups(job, dofs, path: Path):
    """The test file's DOFs without their groups ("shaft/1:+X" -> "1:+X"), as a UFF test file gives them.

    The job tells shaft from hull channels by ``[test] hull_nodes``; a group
    written in the file (a CSV label ``hull/1001:+Y``) must agree with it.

    Raises
    ------
    ConfigError
        Naming the file, the DOF and ``[test] hull_nodes`` when they disagree.
    """
    from ...dofs import DofTable

    for d in dofs:
        if d.group and d.group != _group_of(job, d):
            lo, hi = job.settings.test.hull_nodes
            raise ConfigError(f"{path}: channel {d.full_label}: the file puts it in group {d.group!r}, but "
                              f"[test] hull_nodes = [{lo}, {hi}] makes node {d.node} a {_group_of(job, d)} node; "
                              "correct the label or hull_nodes")
    return DofTable([d.with_group("") for d in dofs])


def _group_of(job, dof: Dof) -> str:
    """"hull" for a node in the job's ``[test] hull_nodes`` range, else "shaft"."""
    lo, hi = job.settings.hull_nodes
    return "hull" if lo <= dof.node <= hi else "shaft"


def _in_band(frf: FRF, path: Path, f_min: float, f_max: float) -> FRF:
    """The lines of ``frf`` in the band; a GridError when the file does not cover it."""
    if frf.freq[0] > f_min + 1e-9 or frf.freq[-1] < f_max - 1e-9:
        raise GridError(f"{path}: its lines {frf.freq[0]:g}-{frf.freq[-1]:g} Hz do not cover the job's band "
                        f"{f_min:g}-{f_max:g} Hz")
    return frf.band(f_min, f_max)




def run(res) -> Inputs:
    """The stage entry: :func:`read_inputs` of the job."""
    return read_inputs(res.job)
