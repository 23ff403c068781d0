"""A job file (TOML) run end to end: measured hull + modelled shaft -> report.

Steps: read the hull's measured FRFs, reduce the seat channels to virtual
points, build the propeller-shaft model, couple through the bearings,
pick peaks, pair them with the test of the assembly, sweep bearing
stiffnesses, and write the validation report. Every input is read and
checked before any output is written; the report folder appears whole or
not at all. The job format is documented in ``docs/job.md``.
"""
from __future__ import annotations

import hashlib
import sys
import time
import tomllib
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from . import __version__
from .coupling import Assembly, Connector, Substructure
from .dofs import Dof, DofTable
from .errors import ConfigError, DofMismatchError, GridError, HybridFBSMError, IllConditionedWarning
from .frf import FRF, KINDS, unit_factor
from .interface import Frame, VirtualPoint, apply_virtual_points
from .report import check_target

#: every table of a job: key -> (type, required); arrays of tables are lists of such tables
_NUM, _STR, _LIST, _TABLE, _INT = (int, float), str, list, dict, int
_SCHEMA = {
    "title": _STR,
    "output": {"folder": (_STR, False), "kind": (_STR, False)},
    "band": {"f_min": (_NUM, True), "f_max": (_NUM, True)},
    "hull": {"file": (_STR, True), "units": (_STR, False), "frame": (_TABLE, False),
             "virtual_points": (_LIST, False)},
    "hull.virtual_points": {"name": (_STR, True), "node": (_INT, True), "centre": (_LIST, True),
                            "sensors": (_LIST, True), "impacts": (_LIST, True), "n_dof": (_INT, False)},
    "shaft": {"config": (_STR, True), "extra_dofs": (_LIST, False)},
    "connection": {"bearing": (_STR, True), "hull_node": (_INT, True)},
    "test": {"frf": (_STR, True), "modal": (_STR, False), "hull_nodes": (_LIST, False),
             "input_names": (_TABLE, False)},
    "peaks": {"prominence": (_NUM, False), "freq_window": (_NUM, False), "mac_min": (_NUM, False)},
    "sweep": {"name": (_STR, False), "bearing": (_STR, True), "directions": (_LIST, True), "range": (_LIST, True),
              "n": (_INT, False), "also": (_LIST, False), "input": (_STR, False), "outputs": (_LIST, False)},
}
_ARRAYS = {"connection", "sweep", "hull.virtual_points"}
_REQUIRED = ("band", "hull", "shaft", "connection", "test")


def _check_table(path: Path, name: str, table, where: str):
    """Keys and value types of one job table against :data:`_SCHEMA`."""
    schema = _SCHEMA[name]
    if not isinstance(table, dict):
        raise ConfigError(f"{path}: {where} must be a table")
    unknown = set(table) - set(schema)
    if unknown:
        raise ConfigError(f"{path}: {where}: unknown keys {sorted(unknown)}; expected {sorted(schema)} "
                          "(see docs/job.md)")
    for key, (kind, required) in schema.items():
        if key not in table:
            if required:
                raise ConfigError(f"{path}: {where}: '{key}' is required (see docs/job.md)")
            continue
        value = table[key]
        if isinstance(value, bool) or not isinstance(value, kind):
            raise ConfigError(f"{path}: {where}: '{key}' = {value!r} has the wrong type (see docs/job.md)")


def check_job(path: Path, spec: dict):
    """Every table, key and value type of a job file; a ConfigError names the table and key."""
    unknown = set(spec) - set(_SCHEMA)
    if unknown:
        raise ConfigError(f"{path}: unknown top-level keys {sorted(unknown)}; expected {sorted(_SCHEMA)}")
    for key in _REQUIRED:
        if key not in spec:
            raise ConfigError(f"{path}: the job has no [{key}] table (see docs/job.md)")
    for name, value in spec.items():
        if name == "title":
            continue
        items = value if name in _ARRAYS else [value]
        if name in _ARRAYS and not isinstance(value, list):
            raise ConfigError(f"{path}: {name} must be an array of tables, written [[{name}]]")
        for k, table in enumerate(items):
            where = f"[[{name}]] #{k + 1}" if name in _ARRAYS else f"[{name}]"
            _check_table(path, name, table, where)
            for j, sub in enumerate(table.get("virtual_points", []) if name == "hull" else []):
                _check_table(path, "hull.virtual_points", sub, f"[[hull.virtual_points]] #{j + 1}")
        if name == "output" and value.get("kind", "accelerance") not in KINDS:
            raise ConfigError(f"{path}: [output] kind = {value['kind']!r}: expected one of {', '.join(KINDS)}")
        if name == "sweep":
            for k, sw in enumerate(value):
                _check_sweep_values(path, k, sw)
        if name == "test" and len(value.get("hull_nodes", [0, 0])) != 2:
            raise ConfigError(f"{path}: [test] hull_nodes = {value['hull_nodes']!r}: expected [lo, hi]")


def _check_sweep_values(path: Path, k: int, sw: dict):
    """Range, count and extra values of one [[sweep]]: stiffnesses (N/m) must be numbers > 0."""
    values = [*sw["range"], *sw.get("also", [])]
    numbers = all(isinstance(v, _NUM) and not isinstance(v, bool) for v in values)
    if len(sw["range"]) != 2 or sw.get("n", 13) < 1 or not numbers or min(values) <= 0:
        raise ConfigError(f"{path}: [[sweep]] #{k + 1}: range = [low, high] and also = [...] must be "
                          "stiffnesses > 0 (N/m), and n >= 1")


# ----------------------------------------------------------------------------- job file
@dataclass
class Job:
    """A parsed, path-resolved job file (see ``docs/job.md``)."""

    path: Path
    spec: dict
    base: Path = field(init=False)

    def __post_init__(self):
        self.base = self.path.parent
        check_job(self.path, self.spec)

    def table(self, key: str, default=None) -> dict:
        """A table of the job (``{}`` or ``default`` when absent)."""
        return self.spec.get(key, {} if default is None else default)

    def file(self, table: str, key: str, required: bool = True) -> Path | None:
        """Path of a file named in the job, relative to the job file; checked to exist."""
        name = self.table(table).get(key)
        if name is None:
            if required:
                raise ConfigError(f"{self.path}: [{table}] needs '{key}' (a file name)")
            return None
        p = (self.base / name).resolve()
        if not p.is_file():
            raise ConfigError(f"{self.path}: [{table}] {key} = {name!r}: no such file ({p})")
        return p


def load_job(path: str | Path) -> Job:
    """Read a job file; a ConfigError names the file and the fault."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: job file not found")
    path = path.resolve()
    try:
        spec = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    return Job(path, spec)


# ----------------------------------------------------------------------------- progress
class _Progress:
    def __init__(self, enabled: bool, n_steps: int):
        self.enabled, self.n, self.k, self.t0 = enabled, n_steps, 0, time.perf_counter()

    def step(self, text: str):
        self.k += 1
        if self.enabled:
            print(f"[{self.k}/{self.n}] {time.perf_counter() - self.t0:6.1f} s  {text}", file=sys.stderr, flush=True)


# ----------------------------------------------------------------------------- frames and labels
def to_global(frame: Frame, dof: Dof, group: str) -> Dof:
    """Global DOF of a local DOF whose axis maps onto one global axis."""
    rot = dof.axis >= 3
    v = frame.rotation[:, dof.axis % 3] * dof.sign * (frame.handedness if rot else 1.0)
    k = int(np.argmax(np.abs(v)))
    if not np.isclose(abs(v[k]), 1.0, atol=1e-9):
        raise ConfigError(f"DOF {dof.label} of {group!r} is not along a global axis in the declared frame")
    return Dof(dof.node, k + 3 * rot, int(np.sign(v[k])), group)


# ----------------------------------------------------------------------------- inputs
@dataclass
class Inputs:
    """Everything read and checked before any computation that writes."""

    job: Job
    freq: np.ndarray
    hull_frf: FRF
    hull_frame: Frame
    points: list
    shaft_cfg: dict
    shaft_model: object
    bearings: dict
    test_frf: FRF
    test_modal: object | None
    files: dict


def read_inputs(job: Job) -> Inputs:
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
    points = []
    for vp in hull_t.get("virtual_points", []):  # keys checked by check_job
        points.append(VirtualPoint.from_nodes(vp["name"], int(vp["node"]), vp["centre"], hull, vp["sensors"],
                                              vp["impacts"], n_dof=int(vp.get("n_dof", 6))))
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
    return Inputs(job, hull.freq, hull, frame, points, cfg, model, bearings, test_frf, test_modal, files)


def _in_band(frf: FRF, path: Path, f_min: float, f_max: float) -> FRF:
    """The lines of ``frf`` in the band; a GridError when the file does not cover it."""
    if frf.freq[0] > f_min + 1e-9 or frf.freq[-1] < f_max - 1e-9:
        raise GridError(f"{path}: its lines {frf.freq[0]:g}-{frf.freq[-1]:g} Hz do not cover the job's band "
                        f"{f_min:g}-{f_max:g} Hz")
    return frf.band(f_min, f_max)


# ----------------------------------------------------------------------------- coupling set-up
@dataclass
class Setup:
    """The assembly and the DOF lists the job uses (global labels)."""

    assembly: Assembly
    connectors: list
    vp_result: object
    test_outputs: list
    test_inputs: list
    interface_rows: dict


def _group_of(job: Job, dof: Dof) -> str:
    lo, hi = job.table("test").get("hull_nodes", [1000, 10**9])
    return "hull" if lo <= dof.node <= hi else "shaft"


def setup(inp: Inputs) -> Setup:
    """Virtual points on the hull, shaft FRFs at the DOFs needed, connectors, assembly."""
    job = inp.job
    vp = apply_virtual_points(inp.hull_frf, inp.points, keep_others=True)
    cons, iface_shaft, rows = [], [], {}
    for spec in job.table("connection"):
        b = inp.bearings[spec["bearing"]]
        hull_node = int(spec["hull_node"])
        if not any(d.node == hull_node for d in vp.frf.outputs):
            raise DofMismatchError(f"{job.path}: connection {b.name!r}: hull node {hull_node} is neither a "
                                   "virtual point nor a measured node")
        con = Connector.from_bearing(b, b.dofs_at(hull_node, "hull"), freq=inp.freq)
        cons.append(con)
        rows[b.name] = list(b.directions)
        iface_shaft += list(con.dofs_b)
    t_out = [to_global(inp.hull_frame, d, "hull") if _group_of(job, d) == "hull" else d.with_group("shaft")
             for d in inp.test_frf.outputs]
    t_in = [d.with_group(_group_of(job, d)) for d in inp.test_frf.inputs]
    if any(d.group != "shaft" for d in t_in):
        raise ConfigError(f"{inp.files['test']}: test inputs must be on the shaft (got {[str(d) for d in t_in]})")
    wanted = iface_shaft + t_out + t_in
    wanted += [Dof.parse(x, "shaft") for x in job.table("shaft").get("extra_dofs", [])]
    wanted += [Dof.parse(x) for sw in job.table("sweep", []) for x in sw.get("outputs", [])]
    shaft_dofs = DofTable(list(dict.fromkeys(d for d in wanted if d.group == "shaft")))
    shaft_frf = inp.shaft_model.frf(inp.freq, [d.label for d in shaft_dofs], [d.label for d in shaft_dofs],
                                    kind="receptance")
    subs = [Substructure("hull", vp.frf, frame=inp.hull_frame), Substructure("shaft", shaft_frf)]
    return Setup(Assembly(subs, cons), cons, vp, t_out, t_in, rows)


# ----------------------------------------------------------------------------- analysis
def _peaks(frf: FRF, settings: dict):
    from .peaks import pick_peaks

    return pick_peaks(frf, method="cmif", n_curves=min(2, len(frf.inputs)),
                      prominence=float(settings.get("prominence", 6.0)))


def _shapes(frf: FRF, peak_freqs) -> np.ndarray:
    """First left singular vector of the FRF matrix at each peak line (n_out, n_peaks)."""
    out = []
    for f in peak_freqs:
        k = int(np.argmin(np.abs(frf.freq - f)))
        u, _, _ = np.linalg.svd(frf.data[k], full_matrices=False)
        out.append(u[:, 0])
    return np.array(out).T if out else np.zeros((len(frf.outputs), 0))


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


def sweep_runs(st: Setup, job: Job, inputs_by_name: dict) -> list[dict]:
    """Each [[sweep]] of the job: coupled FRFs per value and peak tracks."""
    from .peaks import pick_peaks

    prominence = float(job.table("peaks").get("prominence", 6.0))
    out = []
    for k, sw in enumerate(job.table("sweep", [])):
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
        outputs = [Dof.parse(x) for x in sw.get("outputs", [])] or [inputs_by_name[inp_name]]
        # a swept stiffness replaces the row's complex stiffness: keep each row's loss factor
        base = np.broadcast_to(np.asarray(con.stiffness, complex), (len(st.interface_rows[con.name]),))[rows]
        eta = base.imag / np.where(base.real != 0, base.real, 1.0)
        swept = [v * (1 + 1j * eta) if np.any(eta) else v for v in values]
        res = st.assembly.sweep(con.name, "stiffness", swept, outputs, [inputs_by_name[inp_name]],
                                kind="receptance", directions=rows)
        peaks = [pick_peaks(f, method="sum", refine="halfpower", prominence=prominence).frequency_hz
                 for f in res.frfs]
        cond = {float(values[j]): _condition_at(st, con, rows, swept[j], outputs, inputs_by_name[inp_name])
                for j in (0, len(values) - 1)}
        out.append({"name": sw.get("name", con.name), "bearing": con.name, "directions": dirs, "values": values,
                    "peaks": peaks, "tracks": track_peaks(peaks), "input": inp_name, "result": res,
                    "condition": cond})
    return out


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


def track_peaks(peaks: list, max_jump: float = 0.2) -> list[np.ndarray]:
    """Follow peaks from one swept value to the next by nearest frequency.

    At each value the tracks that had a peak at the value before are paired
    one-to-one with the new peaks, the closest pair (relative difference)
    first; then the tracks that lost their peak earlier take the peaks left
    over, from their last peak, so a peak missed at one value does not split
    its track. A peak more than ``max_jump`` from every free track starts a
    new track.

    Parameters
    ----------
    peaks : list of (n_p,) arrays
        Peak frequencies (Hz, > 0) at each swept value.
    max_jump : float
        Largest relative change of a track between two of its peaks.

    Returns
    -------
    list of (n_values,) arrays
        One per track, Hz, NaN where the track has no peak.
    """
    from .correlate import pair_frequencies

    tracks: list[np.ndarray] = []
    last: list[float] = []  # last peak of each track, Hz
    for v, p in enumerate(peaks):
        p = np.atleast_1d(np.asarray(p, float))
        free = list(range(len(p)))
        live = [t for t in range(len(tracks)) if v and np.isfinite(tracks[t][v - 1])]
        lost = [t for t in range(len(tracks)) if t not in live]
        for group in (live, lost):
            if not group or not free:
                continue
            pairs = pair_frequencies([last[t] for t in group], p[free], freq_window=max_jump)
            for i, j in pairs:
                tracks[group[i]][v] = last[group[i]] = p[free[j]]
            taken = set(pairs[:, 1].tolist())
            free = [k for n, k in enumerate(free) if n not in taken]
        for j in free:
            tracks.append(np.full(len(peaks), np.nan))
            tracks[-1][v] = p[j]
            last.append(p[j])
    return tracks


# ----------------------------------------------------------------------------- main entry
def run_job(path: str | Path, out_dir: str | Path | None = None, progress: bool = True) -> Path:
    """Run a job file end to end and write its report.

    Parameters
    ----------
    path : str or Path
        Job file (TOML), see ``docs/job.md``.
    out_dir : str or Path, optional
        Report folder (default: ``[output] folder`` of the job, else ``report``),
        relative to the current directory.
    progress : bool
        Print progress lines on stderr.

    Returns
    -------
    Path of ``report.html``.
    """
    from .validation import build_report

    prog = _Progress(progress, 7)
    job = load_job(path)
    out = Path(out_dir or job.table("output").get("folder", "report"))
    prog.step("reading the hull FRFs, the shaft model and the test data")
    try:
        inp = read_inputs(job)
        check_target(out, protect=[job.path, *inp.files.values()])
        prog.step(f"virtual points and substructures ({len(inp.freq)} lines {inp.freq[0]:g}-{inp.freq[-1]:g} Hz)")
        st = setup(inp)
    except HybridFBSMError as exc:
        if str(job.path) in str(exc):
            raise
        raise type(exc)(f"{job.path}: {exc}") from None
    kind = job.table("output").get("kind", "accelerance")
    prog.step("coupling the hull and the shaft through the bearings")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IllConditionedWarning)
        pred = st.assembly.couple(st.test_outputs, st.test_inputs, kind=kind)
    cond_msgs = [str(w.message) for w in caught if issubclass(w.category, IllConditionedWarning)]
    for w in caught:  # record=True captures every warning: pass the others on
        if not issubclass(w.category, IllConditionedWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    prog.step("peaks, pairing with the test and bearing load paths")
    names = job.table("test").get("input_names", {})
    inputs_by_name = {names.get(d.label, d.label): d for d in st.test_inputs}
    forces = bearing_forces(st, st.test_inputs)
    prog.step("stiffness sweeps")
    sweeps = sweep_runs(st, job, inputs_by_name)
    prog.step("figures and tables")
    ctx = {"job": job, "inputs": inp, "setup": st, "pred": pred, "cond_messages": cond_msgs,
           "forces": forces, "sweeps": sweeps, "input_names": {v.label: k for k, v in inputs_by_name.items()},
           "version": __version__, "hashes": {k: sha256(p) for k, p in inp.files.items()}}
    report = build_report(ctx, _peaks, _shapes)
    prog.step(f"writing the report to {out}")
    return report.write(out)


def sha256(path: Path) -> str:
    """SHA-256 of a file, hex."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


__all__ = ["load_job", "run_job", "read_inputs", "setup", "to_global", "track_peaks"]
