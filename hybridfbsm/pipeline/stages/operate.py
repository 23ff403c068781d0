"""Stage ``operate``: the operating response of the coupled system across the ``[operation]`` speeds.

At each speed: the shaft at that speed (:func:`shaft_at_speed`), its
bearings from their tables at that speed, and the lines the excitation
needs (order ``n`` at ``n rpm / 60`` Hz; a broadband spectrum's own lines).
Only those lines are coupled (the hull's measured FRFs, interpolated once
onto every line of every speed, and the shaft's FRFs at exactly those
lines), never the whole grid. Per speed and order: the responses at the
test's outputs and the ``[operation] outputs``, the force and power into the
hull through each bearing row, the injected power; the paths ranked by
power. docs/operating.md.
"""
from __future__ import annotations

import sys
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from ...coupling import Assembly, Substructure
from ...coupling.forces import connector_forces
from ...dofs import AXES, Dof
from ...errors import ConfigError, HybridFBSMWarning
from ...excitation import Excitation, parse_excitations
from ...operation import OperationSettings, parse_operation
from ...passivity import RTOL, hull_passivity, negative_power, span

#: level references (ISO 1683): acceleration 1e-6 m/s^2, velocity 1e-9 m/s
LEVEL_REFERENCE = {"acceleration": 1e-6, "velocity": 1e-9}


# ----------------------------------------------------------------------------- settings
@dataclass(frozen=True)
class ResponseSettings:
    """The operating response's own keys of ``[operation]`` (:data:`hybridfbsm.operation.RESPONSE_KEYS`).

    Parameters
    ----------
    outputs : tuple of str
        Extra response DOFs (global labels, e.g. ``"hull/1005:+Z"``) besides the test's outputs.
    level : {"acceleration", "velocity"}
        Level of the responses, dB re 1e-6 m/s^2 or re 1e-9 m/s (ISO 1683), of the RMS value.
    scheduler : str or None
        Dask scheduler address for long sweeps (the key the Monte Carlo uses); None: this process.
    chunk : int
        Speeds per task (and per progress line).
    """

    outputs: tuple = ()
    level: str = "acceleration"
    scheduler: str | None = None
    chunk: int = 25


def parse_response(table: dict, path) -> ResponseSettings:
    """The operating-response keys of ``[operation]``; one-line ConfigErrors naming the file and key."""
    where = f"{path}: [operation]"
    outputs = table.get("outputs", [])
    if not isinstance(outputs, list) or not all(isinstance(o, str) for o in outputs):
        raise ConfigError(f"{where}: outputs = {outputs!r}: expected an array of DOF labels (\"hull/1005:+Z\")")
    level = table.get("level", "acceleration")
    if level not in LEVEL_REFERENCE:
        raise ConfigError(f"{where}: level = {level!r}: expected \"acceleration\" (dB re 1e-6 m/s^2) or "
                          "\"velocity\" (dB re 1e-9 m/s)")
    scheduler = table.get("scheduler")
    if scheduler is not None and not isinstance(scheduler, str):
        raise ConfigError(f"{where}: scheduler = {scheduler!r}: expected a Dask scheduler address (a string)")
    chunk = table.get("chunk", 25)
    if not isinstance(chunk, int) or isinstance(chunk, bool) or chunk < 1:
        raise ConfigError(f"{where}: chunk = {chunk!r}: expected an integer >= 1 (speeds per task)")
    return ResponseSettings(tuple(outputs), level, scheduler, chunk)


@dataclass(frozen=True)
class OperatingSettings:
    """The job's ``[operation]`` and ``[[excitation]]`` tables, parsed when the job is read."""

    operation: OperationSettings | None
    excitations: tuple
    response: ResponseSettings = ResponseSettings()

    @property
    def active(self) -> bool:
        """True when the job has both (the stage runs)."""
        return self.operation is not None and bool(self.excitations)


def parse_settings(job) -> OperatingSettings:
    """Parse ``[operation]`` and ``[[excitation]]`` of a job spec (at job read); one-line ConfigErrors."""
    spec, path = job.spec, job.path
    op = parse_operation(spec.get("operation"), path)
    response = parse_response(spec["operation"], path) if op is not None else ResponseSettings()
    band = spec.get("band", {})
    lohi = (band.get("f_min"), band.get("f_max")) if "f_min" in band and "f_max" in band else None
    exc = tuple(parse_excitations(spec.get("excitation", []), path, lohi))
    if op is not None:
        for k, e in enumerate(exc):
            if e.law == "table":
                out = [s for s in op.speeds_rpm if not e.table_rpm[0] - 1e-9 <= s <= e.table_rpm[-1] + 1e-9]
                if out:
                    raise ConfigError(f"{path}: [[excitation]] #{k + 1} ({e.name!r}): table_rpm {e.table_rpm[0]:g}-"
                                      f"{e.table_rpm[-1]:g} rpm does not cover the [operation] speed {out[0]:g} rpm")
    return OperatingSettings(op, exc, response)


# ----------------------------------------------------------------------------- the shaft at speed
def speed_dependent(inputs) -> bool:
    """True when the free shaft's model changes with speed: a builder that takes the spin (issue 22's
    gyroscopic ``FEModel.spin``), or bearings given as tables (read at each speed)."""
    return hasattr(inputs.shaft_model, "spin") or any("table" in b for b in inputs.shaft_cfg.get("bearing", []))


def shaft_at_speed(inputs, speed_rpm: float, family=None):
    """The free shaft model and its bearings (name -> BearingSpec) at ``speed_rpm``.

    Bearings tabulated against speed take their coefficients at that speed.
    The shaft model is the spinning one (gyroscopic matrix, spin stiffening)
    at that speed, from ``family`` (a :class:`~hybridfbsm.shaftline.speed.ShaftAtSpeed`:
    two builds serve every speed) or built anew when none is given.
    """
    from ... import shaftline

    model = inputs.shaft_model
    if hasattr(model, "spin"):
        model = (family.at(speed_rpm) if family is not None
                 else shaftline.build(inputs.shaft_cfg, bearings="free", speed_rpm=speed_rpm))
    bearings = {b.name: b for b in shaftline.connectors(inputs.shaft_cfg, speed_rpm=speed_rpm)}
    return model, bearings


class JobShaft:
    """``rpm -> (shaft FE model, connectors)`` of a job's inputs and setup (picklable, for the workers)."""

    def __init__(self, inputs, setup):
        from .bearings import _bearing_connector

        self._connector = _bearing_connector
        self.inputs = inputs
        self.specs = list(inputs.job.settings.connection)
        self.n_dof = {p.node: p.n_dof for p in inputs.points}
        self.static = list(setup.connectors)
        self.dependent = speed_dependent(inputs)
        self.family = None  # the shaft at any speed from two builds, made on first use
        #: True when no bearing is tabulated (its connectors, built at the first speed, serve every speed)
        self.fixed_connectors = not any("table" in b for b in inputs.shaft_cfg.get("bearing", []))
        self._cons = None

    def key(self, rpm: float):
        """None when the shaft and its bearings are the same at every speed (one coupling serves all speeds)."""
        return rpm if self.dependent else None

    def __call__(self, rpm: float, freq: np.ndarray):
        if self.key(rpm) is None:
            return self.inputs.shaft_model, self.static
        if self.family is None and hasattr(self.inputs.shaft_model, "spin"):
            from ...shaftline.speed import ShaftAtSpeed

            self.family = ShaftAtSpeed(self.inputs.shaft_cfg)
        if self.fixed_connectors and self._cons is not None:
            return self.family.at(rpm) if self.family is not None else self.inputs.shaft_model, self._cons
        model, bearings = shaft_at_speed(self.inputs, rpm, self.family)
        cons = []
        for spec in self.specs:
            con, _, _ = self._connector(bearings[spec.bearing], spec.hull_node, freq, spec.translations_only,
                                        self.n_dof.get(spec.hull_node))
            cons.append(con)
        if self.fixed_connectors and all(c.freq is None for c in cons):
            self._cons = cons
        return model, cons


# ----------------------------------------------------------------------------- the engine
@dataclass
class OperatingModel:
    """Everything the per-speed evaluation needs (picklable).

    Parameters
    ----------
    hull : Substructure
        The hull; an FRF substructure must hold every line asked for (:func:`on_lines` interpolates it
        onto the lines of the speeds it is given; other speeds then raise a GridError).
    shaft : callable ``(rpm, freq) -> (FEModel, connectors)``
    shaft_labels : list of str
        Shaft DOFs whose FRFs the coupling needs (interface, excitation, outputs).
    inputs : list of Dof
        Excitation DOFs (shaft, global); ``components`` their (node label, component) keys.
    outputs : list of Dof
        Response DOFs (global).
    excitations : tuple of Excitation
    band : (lo, hi) Hz
        Lines outside are not evaluated (NaN).
    exc_index : dict, optional
        ``(excitation name, component)`` -> column of ``inputs`` it loads.
    """

    hull: Substructure
    shaft: object
    shaft_labels: list
    inputs: list
    outputs: list
    excitations: tuple
    band: tuple
    exc_index: dict = field(default_factory=dict)   # (excitation name, component) -> input column
    _shaft_dofs: object = field(default=None, repr=False)  # shaft_labels as the shaft model's DofTable

    @property
    def orders(self) -> np.ndarray:
        """Every harmonic order of the excitations, sorted."""
        return np.array(sorted({o for e in self.excitations for o in e.orders if e.kind != "broadband"}))

    @property
    def broadband(self) -> list:
        """The broadband excitations."""
        return [e for e in self.excitations if e.kind == "broadband"]

    def lines(self, rpm: float) -> np.ndarray:
        """Order frequencies (Hz) at ``rpm``, NaN outside the band, in :attr:`orders` order."""
        f = self.orders * rpm / 60.0
        return np.where((f >= self.band[0] - 1e-9) & (f <= self.band[1] + 1e-9), f, np.nan)

    def shaft_frf(self, rpm: float, freq: np.ndarray):
        """The shaft's FRFs at :attr:`shaft_labels` on ``freq`` at ``rpm``, and the connectors there."""
        model, cons = self.shaft(rpm, freq)
        # a spinning model's FRFs come from a state-space eigen solve by default: a direct solve is cheaper on few lines
        method = "direct" if getattr(model, "gyroscopic", False) and len(freq) <= 64 else "auto"
        if self._shaft_dofs is None:
            self._shaft_dofs = model.table(self.shaft_labels)
        return model.frf(freq, self._shaft_dofs, self._shaft_dofs, method=method), cons

    def couple(self, rpm: float, freq: np.ndarray):
        """Connector forces (and output responses) per unit force at each excitation DOF, on ``freq``."""
        return self._forces(*self.shaft_frf(rpm, freq))

    def _forces(self, frf, cons):
        asm = Assembly([self.hull, Substructure("shaft", frf)], cons)
        return connector_forces(asm, self.inputs, self.outputs, freq=frf.freq)

    def couple_stacked(self, rpms, grids) -> list:
        """:meth:`couple` at each ``(rpm, grid)``, the couplings of all speeds in one call when the connectors
        are the same at every speed (``shaft.fixed_connectors``): the shaft FRFs of every speed's lines are
        stacked, line by line, against the hull's on those lines."""
        if not getattr(self.shaft, "fixed_connectors", False) or len(grids) < 2:
            return [self.couple(r, g) for r, g in zip(rpms, grids, strict=True)]
        frfs = [self.shaft_frf(r, g) for r, g in zip(rpms, grids, strict=True)]
        cons = frfs[0][1]
        f = np.concatenate(grids)
        data = np.concatenate([x.data for x, _ in frfs])
        # a frequency may be a line of several speeds (with different shaft FRFs): couple in layers, each
        # holding every frequency once (a coupling's grid increases strictly)
        order = np.lexsort((np.arange(len(f)), f))
        layer = np.zeros(len(f), int)
        for a, b in zip(order[:-1], order[1:], strict=True):
            if f[b] == f[a]:
                layer[b] = layer[a] + 1
        parts, where = [], np.empty(len(f), int)
        for k in range(layer.max() + 1):
            sel = order[layer[order] == k]
            where[sel] = sum(len(p.freq) for p in parts) + np.arange(len(sel))
            parts.append(self._forces(frfs[0][0].replace(freq=f[sel], data=data[sel]), cons))
        cf = parts[0] if len(parts) == 1 else _concat(parts)
        ends = np.cumsum([0] + [len(g) for g in grids])
        return [cf.select(where[a:b]) for a, b in zip(ends[:-1], ends[1:], strict=True)]

    def loads(self, rpm: float) -> np.ndarray:
        """Complex load amplitudes per order (n_o, n_in) at ``rpm`` (N, N m); orders of several excitations add."""
        F = np.zeros((len(self.orders), len(self.inputs)), complex)
        pos = {o: k for k, o in enumerate(self.orders)}
        for e in self.excitations:
            for o, comps in e.harmonics(rpm).items():
                for c, a in comps.items():
                    F[pos[o], self.exc_index[(e.name, c)]] += a
        return F

    def evaluate(self, speeds) -> dict:
        """Per speed: harmonic responses, bearing forces and powers (and broadband, when given); arrays.

        Speeds at which the shaft and its bearings are the same (``shaft.key``
        None) share one coupling over all their lines; otherwise each speed is
        coupled on its own lines.
        """
        speeds = np.asarray(speeds, float)
        n_s, n_o, n_out = len(speeds), len(self.orders), len(self.outputs)
        lines = np.array([self.lines(s) for s in speeds]).reshape(n_s, n_o)
        out = {"freq": lines, "response": np.full((n_s, n_o, n_out), np.nan + 0j)}
        key = getattr(self.shaft, "key", lambda rpm: rpm)
        groups: dict = {}
        for k, s in enumerate(speeds):
            groups.setdefault(key(s), []).append(k)
        bb = self.broadband
        cons = self.shaft(speeds[0], np.array([self.band[0]]))[1]
        rows = [(c.name, AXES[d.axis] if c.transform_a is None else str(r)) for c in cons
                for r, d in enumerate(c.dofs_a if c.transform_a is None else range(c.size))]
        m = len(rows)
        out.update(rows=[f"{b}:{d}" for b, d in rows], bearing=[b for b, _ in rows], direction=[d for _, d in rows],
                   force=np.full((n_s, n_o, m), np.nan + 0j), power=np.full((n_s, n_o, m), np.nan),
                   injected=np.full((n_s, n_o), np.nan), apparent=np.full((n_s, n_o), np.nan))
        members_of = list(groups.values())
        grids = [np.unique(np.round(lines[m][np.isfinite(lines[m])], 12)) for m in members_of]
        have = [j for j, g in enumerate(grids) if len(g)]
        cfs = dict(zip(have, self.couple_stacked([speeds[members_of[j][0]] for j in have], [grids[j] for j in have]),
                       strict=True))
        for j, members in enumerate(members_of):
            grid = grids[j]
            if len(grid):
                cf = cfs[j]
                for k in members:
                    ok = np.flatnonzero(np.isfinite(lines[k]))
                    if not len(ok):
                        continue
                    at = np.searchsorted(grid, np.round(lines[k, ok], 12))
                    lc = cf.select(at).loaded(self.loads(speeds[k])[ok])
                    out["response"][k, ok] = lc.response[:, :, 0]
                    out["force"][k, ok] = -lc.force[:, :, 0]          # on the hull seat
                    out["power"][k, ok] = lc.power_into_a()[:, :, 0]
                    out["injected"][k, ok] = lc.power_injected()[:, 0]
                    out["apparent"][k, ok] = np.pi * lc.freq * np.abs(lc.at_inputs[:, 0, 0])  # |S| = w |F^H u| / 2
            if bb:
                cfb = self.couple(speeds[members[0]], bb[0].freq)
                S = out.setdefault("broadband", np.zeros((n_s, len(bb[0].freq), n_out)))
                for k in members:
                    for e in bb:
                        for c, v in e.spectrum_at(speeds[k]).items():
                            h = cfb.response[:, :, self.exc_index[(e.name, c)]]
                            S[k] += np.abs(h) ** 2 * (v[:, None] if e.psd else v[:, None] ** 2)
        return out


def _concat(parts: list):
    """ConnectorForces of several couplings, their lines one after the other."""
    from dataclasses import replace

    cat = {k: np.concatenate([getattr(p, k) for p in parts]) for k in
           ("freq", "force", "motion_a", "motion_b", "at_inputs", "response")}
    return replace(parts[0], **cat)


def _chunk(model: OperatingModel, speeds) -> dict:
    return model.evaluate(speeds)


def _merge(parts: list[dict]) -> dict:
    out = dict(parts[0])
    for key in ("freq", "response", "force", "power", "injected", "apparent", "broadband"):
        if key in out:
            out[key] = np.concatenate([p[key] for p in parts], axis=0)
    return out


def evaluate_speeds(model: OperatingModel, speeds, *, scheduler=None, chunk: int = 25, progress=None) -> dict:
    """:meth:`OperatingModel.evaluate` over ``speeds`` in chunks, here or on a Dask scheduler (same numbers).

    ``scheduler`` is a Dask address or client (the Monte Carlo's); ``progress``
    a callable ``(done, total, elapsed_s)`` or True for stderr lines.
    """
    speeds = np.asarray(speeds, float)
    chunks = [speeds[a:a + chunk] for a in range(0, len(speeds), chunk)]
    start, done = time.perf_counter(), [0]
    say = _stderr if progress is True else progress

    def report(n):
        done[0] += n
        if say:
            say(done[0], len(speeds), time.perf_counter() - start)

    if scheduler is None:
        parts = []
        for c in chunks:
            parts.append(_chunk(model, c))
            report(len(c))
        return _merge(parts)
    from ...uncertainty.montecarlo import _connect

    client, own = _connect(scheduler, 5.0)
    try:
        m = client.scatter(model, broadcast=True)
        futures = [client.submit(_chunk, m, c, pure=False) for c in chunks]
        parts = []
        for c, fut in zip(chunks, futures, strict=True):
            parts.append(fut.result())
            report(len(c))
    finally:
        if own:
            client.close()
    return _merge(parts)


def _stderr(done, total, elapsed):
    left = elapsed / done * (total - done) if done else float("nan")
    print(f"operating response: {done}/{total} speeds, {elapsed:.1f} s elapsed, ~{left:.1f} s left",
          file=sys.stderr, flush=True)


def excitation_dofs(model, excitations, path="") -> tuple[list, dict]:
    """The shaft DOFs the excitations load and ``(excitation name, component) -> column``."""
    dofs, index = [], {}
    for k, e in enumerate(excitations):
        for c in e.components:
            try:
                d = model.dof(f"{e.at}:+{c}").with_group("shaft")
            except Exception:  # noqa: BLE001  (re-raised in the job's words)
                raise ConfigError(f"{path}: [[excitation]] #{k + 1} ({e.name!r}): at = {e.at!r}: no shaft DOF "
                                  f"{e.at}:+{c} (a node name such as \"propeller\" or a node number)") from None
            if d not in dofs:
                dofs.append(d)
            index[(e.name, c)] = dofs.index(d)
    return dofs, index


def shaft_labels(connectors, exc_dofs, outputs) -> list[str]:
    """Shaft DOF labels the coupling needs: the bearings' shaft side, the excitation DOFs and shaft outputs."""
    side = [d for c in connectors for s in "ab" for row in c.terms(s) for d, _ in row]
    return list(dict.fromkeys(d.label for d in side + list(exc_dofs) + list(outputs) if d.group == "shaft"))


def build_model(inputs, setup, settings: OperatingSettings, extra_outputs=()) -> OperatingModel:
    """The operating model of a job: its hull (interpolated once onto every line of every speed), shaft, loads."""
    job = inputs.job
    model0 = inputs.shaft_model
    exc_dofs, exc_index = excitation_dofs(model0, settings.excitations, job.path)
    from .setup import _shaft_dof

    named = list(settings.response.outputs) + list(extra_outputs)
    outs = list(dict.fromkeys(list(setup.test_outputs) + [_shaft_dof(job, model0, x, "[operation] outputs")
                                                          for x in named]))
    check_hull_outputs(setup, named, job.path)
    band = (float(inputs.freq[0]), float(inputs.freq[-1]))
    shaft = JobShaft(inputs, setup)
    labels = shaft_labels(setup.assembly.connectors, exc_dofs, outs)
    om = OperatingModel(setup.assembly.subs["hull"], shaft, labels, exc_dofs, outs, settings.excitations, band,
                        exc_index)
    return on_lines(om, settings.operation.speeds_rpm, setup, inputs)


def check_hull_outputs(setup, labels, path):
    """A ConfigError naming ``[operation] outputs`` and the label as written when a hull output is not a DOF of
    the hull's FRFs (listing a few that are, in the global frame)."""
    from .setup import to_global

    hull = setup.assembly.subs["hull"]
    vp = getattr(setup, "vp_result", None)
    if hull.freq is None or vp is None:
        return
    have = vp.frf.outputs
    for label in labels:
        d = Dof.parse(label) if "/" in label else None
        if d is None or d.group != hull.name:
            continue
        loc = hull.local_dofs([d])[0]
        if not have.contains(Dof(loc.node, loc.axis, 1)):
            some = [to_global(hull.frame, x, hull.name).full_label for x in list(have)[:4]]
            raise ConfigError(f"{path}: [operation] outputs: {label!r} is not a DOF of the hull's FRFs (the "
                              f"virtual points and measured outputs); available: {', '.join(some)}, ... "
                              f"({len(have)} in all; `hybridfbsm dofs` lists them)")


def on_lines(om: OperatingModel, speeds, setup, inputs=None) -> OperatingModel:
    """``om`` with the hull's measured FRFs interpolated onto every line of every speed, once
    (:func:`hull_on_lines`); ``inputs`` is not used (kept for the call's symmetry with :func:`build_model`)."""
    if om.hull.freq is None:
        return om
    lines = [om.lines(s) for s in speeds] + [e.freq for e in om.broadband]
    hull = hull_on_lines(om.hull, setup, om.outputs, np.concatenate(lines))
    return OperatingModel(hull, om.shaft, om.shaft_labels, om.inputs, om.outputs, om.excitations, om.band,
                          om.exc_index)


def hull_on_lines(hull: Substructure, setup, outputs, lines) -> Substructure:
    """The hull's measured FRFs (the setup's virtual-point FRFs) linearly interpolated, real and imaginary
    parts, onto ``lines`` (Hz; NaN ignored), at the hull DOFs the bearings and ``outputs`` need only."""
    lines = np.asarray(lines, float)
    lines = np.unique(np.round(lines[np.isfinite(lines)], 12))
    cons = setup.assembly.connectors
    wanted = [d for c in cons for s in "ab" for row in c.terms(s) for d, _ in row if d.group == hull.name]
    wanted += [d for d in outputs if d.group == hull.name]
    local = list(dict.fromkeys(Dof(x.node, x.axis, 1) for x in hull.local_dofs(wanted)))
    vp = setup.vp_result.frf
    frf = vp.sel(outputs=local, inputs=[d for d in local if vp.inputs.contains(d)])
    return Substructure(hull.name, frf.resample(lines), frame=hull.frame)


def seat_passivity(setup, freq) -> np.ndarray | None:
    """:func:`hybridfbsm.passivity.hull_passivity` of the hull's measured driving-point mobility at the bearing
    seats (the setup's virtual-point FRFs, interpolated as the coupling does) on ``freq`` (any shape, Hz; NaN
    kept); None for a hull without measured FRFs."""
    hull = setup.assembly.subs["hull"]
    vp = getattr(setup, "vp_result", None)
    if hull.freq is None or vp is None:
        return None
    f = np.asarray(freq, float)
    out = np.full(f.shape, np.nan)
    ok = np.isfinite(f)
    if not ok.any():
        return out
    lines, at = np.unique(np.round(f[ok], 12), return_inverse=True)
    seats = [d for c in setup.assembly.connectors for s in "ab" for row in c.terms(s) for d, _ in row
             if d.group == hull.name]
    local = [d for d in dict.fromkeys(Dof(x.node, x.axis, 1) for x in hull.local_dofs(seats))
             if vp.frf.inputs.contains(d)]
    frf = vp.frf.sel(outputs=local, inputs=local).resample(lines)
    out[ok] = hull_passivity(frf.to_kind("mobility").data)[at]
    return out


def output_contributions(model: OperatingModel, op: OperatingResponse) -> np.ndarray:
    """Each bearing's part of the response at each hull output: ``y_o = sum_b H_hull(o, seat_b) f_b``.

    ``H_hull`` the hull's receptance (the measured FRFs the coupling used, global frame) from the bearing seats
    to the output, ``f_b`` the coupled forces on the hull seats of bearing ``b`` (:attr:`OperatingResponse.force`).
    Their sum is the coupled response at the output (the hull is loaded only through the bearings).

    Returns
    -------
    (n_s, n_o, n_out, n_b) complex
        Displacement (m, rad); NaN at shaft outputs and lines not evaluated.
    """
    bearings = list(dict.fromkeys(op.bearing))
    out = np.full(op.response.shape + (len(bearings),), np.nan + 0j)
    hull = model.hull
    hj = [j for j, d in enumerate(model.outputs) if d.group == hull.name]
    fin = np.isfinite(op.freq)
    if not hj or not fin.any():
        return out
    cons = model.shaft(op.speeds_rpm[0], np.array([model.band[0]]))[1]
    terms = [row for c in cons
             for row in c.terms("a" if any(d.group == hull.name for d in c.dofs_a) else "b")]
    seats = list(dict.fromkeys(d for row in terms for d, _ in row))
    T = np.zeros((len(terms), len(seats)))  # row force -> hull seat DOF forces (the rows' motion weights)
    for r, row in enumerate(terms):
        for d, w in row:
            T[r, seats.index(d)] += w
    lines, at = np.unique(np.round(op.freq[fin], 12), return_inverse=True)
    H = hull.receptance(lines, None, [model.outputs[j] for j in hj], seats)[at]  # (n_line, n_hj, n_seat)
    F = op.force[fin][:, :, None] * T[None]                                       # (n_line, m, n_seat)
    per_row = np.einsum("ljs,lrs->ljr", H, F)
    part = np.stack([per_row[:, :, [r for r, b in enumerate(op.bearing) if b == name]].sum(axis=2)
                     for name in bearings], axis=2)
    sub = out[fin]
    sub[:, hj] = part
    out[fin] = sub
    return out


def passivity_check(op: OperatingResponse, setup, stage: str = "operate") -> OperatingResponse:
    """``op`` with the hull's seat passivity on its lines; warns once (HybridFBSMWarning) and adds a note when
    lines are non-passive (:attr:`OperatingResponse.nonpassive`: left out of the path shares)."""
    op.hull_passivity = seat_passivity(setup, op.freq)
    msg = op.passivity_message(stage)
    if msg:
        op.notes.append(msg)
        warnings.warn(msg, HybridFBSMWarning, stacklevel=2)
    return op


# ----------------------------------------------------------------------------- the result
@dataclass
class OperatingResponse:
    """The operating response per speed and order.

    Parameters
    ----------
    speeds_rpm : (n_s,) float array
        Shaft speeds (rev/min).
    orders : (n_o,) float array
        Shaft orders evaluated.
    freq : (n_s, n_o) float array
        Frequency of each order at each speed (Hz; NaN: outside the band).
    outputs : list of str
        Response DOF labels (global).
    response : (n_s, n_o, n_out) complex
        Displacement amplitude (m, or rad).
    rows, bearing, direction : lists of str
        Bearing rows ``"bearing:direction"``.
    force : (n_s, n_o, m) complex
        Force amplitude on the hull seat per row (N, N m).
    power : (n_s, n_o, m) float
        Active power into the hull per row (W).
    injected : (n_s, n_o) float
        Power the excitation puts in (W).
    level : str
        "acceleration" (dB re 1e-6 m/s^2) or "velocity" (dB re 1e-9 m/s), of the RMS value.
    broadband : (n_s, n_fb, n_out) or None
        Response PSD (m²/Hz) or squared amplitude spectrum (m²) of the broadband excitation.
    broadband_freq : (n_fb,) array or None
        Lines of ``broadband`` (Hz).
    broadband_psd : bool
        True when ``broadband`` is a PSD (m²/Hz), False for squared amplitudes (m²).
    notes : list of str
        Remarks on the run (e.g. orders that some speeds put outside the band).
    apparent : (n_s, n_o) float or None
        Magnitude of the complex power at the excitation, ``w |F^H u| / 2`` (W): the scale of the passivity check.
    hull_passivity : (n_s, n_o) float or None
        Smallest over largest eigenvalue of the Hermitian part of the hull's seat mobility on each line
        (:func:`seat_passivity`; < 0: the measured hull is non-passive there).
    contribution : (n_s, n_o, n_out, n_b) complex or None
        Each bearing's part of the response at each hull output (m; NaN at shaft outputs), summing to
        :attr:`response` (:func:`output_contributions`).
    """

    speeds_rpm: np.ndarray
    orders: np.ndarray
    freq: np.ndarray
    outputs: list
    response: np.ndarray
    rows: list
    bearing: list
    direction: list
    force: np.ndarray
    power: np.ndarray
    injected: np.ndarray
    level: str = "acceleration"
    broadband: np.ndarray | None = None
    broadband_freq: np.ndarray | None = None
    broadband_psd: bool = False
    notes: list = field(default_factory=list)
    apparent: np.ndarray | None = None
    hull_passivity: np.ndarray | None = None
    contribution: np.ndarray | None = None

    @property
    def nonpassive(self) -> np.ndarray:
        """(n_s, n_o) bool: lines where the injected power or the power into the hull is negative beyond
        :data:`hybridfbsm.passivity.RTOL` of the complex power (impossible with a passive hull: their path
        shares are not meaningful and are left out)."""
        if self.apparent is None:
            return np.zeros(self.freq.shape, bool)
        return negative_power(self.injected, self.apparent) | negative_power(self.power.sum(axis=2), self.apparent)

    def passivity_summary(self) -> dict:
        """``passivity``: lines evaluated and left out of the path shares, per order (count, rpm and Hz ranges),
        and the lines where the hull's seat mobility is non-passive (None: not checked)."""
        bad, fin = self.nonpassive, np.isfinite(self.freq)
        by = {}
        for o, order in enumerate(self.orders):
            k = np.flatnonzero(bad[:, o])
            if len(k):
                by[f"{order:g}"] = {"excluded": int(len(k)), "of": int(fin[:, o].sum()),
                                    "rpm": span(self.speeds_rpm[k]), "hz": span(np.round(self.freq[k, o], 3))}
        hp = self.hull_passivity
        hull_bad = None if hp is None else (fin & (hp < -RTOL))
        return {"rtol": RTOL, "lines": int(fin.sum()), "excluded_lines": int(bad.sum()), "by_order": by,
                "hull_nonpassive_lines": None if hull_bad is None else int(hull_bad.sum()),
                "hull_nonpassive_at_excluded": None if hull_bad is None else int((hull_bad & bad).sum())}

    def passivity_message(self, stage: str = "operate") -> str | None:
        """The one-line warning (and report note) on non-passive lines; None when every line is passive."""
        p = self.passivity_summary()
        if not p["excluded_lines"]:
            return None
        where = "; ".join(f"order {o}: {d['excluded']} of {d['of']} speeds ({d['rpm']} rpm, {d['hz']} Hz)"
                          for o, d in p["by_order"].items())
        hull = ("" if p["hull_nonpassive_lines"] is None else
                f"; the hull's measured seat mobility (virtual points) is itself non-passive at "
                f"{p['hull_nonpassive_at_excluded']} of them (at {p['hull_nonpassive_lines']} of all {p['lines']} "
                "lines; the power signs decide which lines are left out)")
        return (f"non-passive power flow ({stage}): at {p['excluded_lines']} of {p['lines']} lines the injected "
                f"power or the power into the hull is negative ({where}); likely cause: the measured hull FRFs at "
                f"those lines{hull}; these lines are left out of the path shares (no dominant path named there)")

    @property
    def reference(self) -> float:
        """Level reference (m/s^2 or m/s)."""
        return LEVEL_REFERENCE[self.level]

    @property
    def unit(self) -> str:
        """Unit of the level's quantity."""
        return "m/s^2" if self.level == "acceleration" else "m/s"

    def rms(self) -> np.ndarray:
        """RMS acceleration (or velocity) per speed, order and output, (n_s, n_o, n_out)."""
        w = 2 * np.pi * self.freq[:, :, None]
        p = 2 if self.level == "acceleration" else 1
        return np.abs(self.response) * w ** p / np.sqrt(2)

    def levels(self) -> np.ndarray:
        """Level in dB re :attr:`reference`, (n_s, n_o, n_out); NaN where not evaluated."""
        with np.errstate(divide="ignore"):
            return 20 * np.log10(self.rms() / self.reference)

    @property
    def bearings(self) -> list:
        """Distinct bearings in row order."""
        return list(dict.fromkeys(self.bearing))

    def bearing_power(self) -> np.ndarray:
        """Power into the hull per bearing (rows summed), (n_s, n_o, n_b) W."""
        return np.stack([self.power[:, :, [k for k, b in enumerate(self.bearing) if b == n]].sum(axis=2)
                         for n in self.bearings], axis=2)

    def broadband_levels(self) -> np.ndarray | None:
        """Broadband level per line (dB re the reference, per Hz for a PSD), (n_s, n_fb, n_out)."""
        if self.broadband is None:
            return None
        w = 2 * np.pi * self.broadband_freq[None, :, None]
        p = 2 if self.level == "acceleration" else 1
        ms = self.broadband * w ** (2 * p) / (1.0 if self.broadband_psd else 2.0)  # mean square (per Hz)
        with np.errstate(divide="ignore"):
            return 10 * np.log10(ms / self.reference ** 2)

    def track_frame(self):
        """``tables/order_tracks.csv``: speed_rpm, order, frequency_hz, output, rms (unit in the name), level_dB."""
        import pandas as pd

        n_s, n_o, n_out = self.response.shape
        rms, lev = self.rms(), self.levels()
        u = self.unit.replace("/", "_per_").replace("^2", "2")
        return pd.DataFrame({
            "speed_rpm": np.repeat(self.speeds_rpm, n_o * n_out),
            "order": np.tile(np.repeat(self.orders, n_out), n_s),
            "frequency_hz": np.repeat(self.freq.ravel(), n_out),
            "output": np.tile(self.outputs, n_s * n_o),
            f"rms_{u}": rms.ravel(),
            f"level_dB_re_{self.reference:g}_{u}": lev.ravel()})

    def ranking_frame(self):
        """``tables/path_ranking.csv``: per speed and order, the bearings ranked by power into the hull."""
        import pandas as pd

        pb, bad = self.bearing_power(), self.nonpassive
        rows = []
        for k, s in enumerate(self.speeds_rpm):
            for o, order in enumerate(self.orders):
                if not np.isfinite(self.freq[k, o]):
                    continue
                tot = pb[k, o].sum()
                for rank, i in enumerate(np.argsort(-pb[k, o]), 1):
                    rows.append({"speed_rpm": s, "order": order, "frequency_hz": self.freq[k, o], "rank": rank,
                                 "bearing": self.bearings[i], "power_W": pb[k, o, i],
                                 "share": pb[k, o, i] / tot if tot and not bad[k, o] else np.nan,
                                 "passive": not bad[k, o]})
        return pd.DataFrame(rows)

    def path_summary_frame(self):
        """Per order and bearing: share of the power into the hull summed over the speeds, and the speeds
        (rpm range, count) at which the bearing carries the most power; non-passive lines
        (:attr:`nonpassive`) left out (``excluded_lines``; NaN shares when every line of the order is)."""
        import pandas as pd

        pb, bad = self.bearing_power(), self.nonpassive
        rows = []
        for o, order in enumerate(self.orders):
            fin = np.isfinite(self.freq[:, o])
            if not fin.any():
                continue
            ok = np.flatnonzero(fin & ~bad[:, o])
            tot = pb[ok, o].sum(axis=0)
            top = np.argmax(pb[ok, o], axis=1)
            for i, b in enumerate(self.bearings):
                s = self.speeds_rpm[ok][top == i]
                rows.append({"order": float(order), "bearing": b, "power_W_summed": tot[i] if len(ok) else np.nan,
                             "share_of_power": tot[i] / tot.sum() if len(ok) else np.nan,
                             "dominant_at_n_speeds": int(len(s)),
                             "dominant_rpm": span(s) if len(s) else "",
                             "excluded_lines": int(bad[:, o].sum())})
        return pd.DataFrame(rows)

    def peaks(self) -> list[dict]:
        """Per output and order: the peak level, the speed where it occurs and the bearing carrying the most power
        into the hull at that speed and order (``dominant_power_path``: the same for every output of the order,
        not a path to that output; None on a non-passive line, :attr:`nonpassive`), and at a hull output the
        bearing whose forces make the largest part of the response there (``dominant_path_to_output``, by
        magnitude of its term in :attr:`contribution`; None at a shaft output)."""
        lev, pb, bad = self.levels(), self.bearing_power(), self.nonpassive
        out = []
        for o, order in enumerate(self.orders):
            if not np.isfinite(self.freq[:, o]).any():
                continue
            for j, name in enumerate(self.outputs):
                col = np.where(np.isfinite(lev[:, o, j]), lev[:, o, j], -np.inf)
                k = int(np.argmax(col))
                out.append({"output": name, "order": float(order), "peak_level_dB": float(lev[k, o, j]),
                            "speed_rpm": float(self.speeds_rpm[k]), "frequency_hz": float(self.freq[k, o]),
                            "dominant_power_path": None if bad[k, o] else self.bearings[int(np.argmax(pb[k, o]))],
                            "dominant_path_to_output": self._to_output(k, o, j)})
        return out

    def _to_output(self, k, o, j):
        c = None if self.contribution is None else np.abs(self.contribution[k, o, j])
        return None if c is None or not np.isfinite(c).all() else self.bearings[int(np.argmax(c))]

    def summary(self) -> dict:
        """``operating``: speeds, orders, level reference, peaks per output and order, dominant path per order
        (by power, over the passive lines; None when no line of the order is), the passivity check."""
        pb, bad = self.bearing_power(), self.nonpassive
        dom = {}
        for o, order in enumerate(self.orders):
            ok = np.isfinite(self.freq[:, o])
            if ok.any():
                ok &= ~bad[:, o]
                tot = np.nansum(pb[ok, o], axis=0)
                dom[f"{order:g}"] = self.bearings[int(np.argmax(tot))] if ok.any() else None
        return {"operating": {"speeds_rpm": [float(self.speeds_rpm[0]), float(self.speeds_rpm[-1])],
                              "n_speeds": len(self.speeds_rpm), "orders": [float(o) for o in self.orders],
                              "level": f"{self.level} dB re {self.reference:g} {self.unit} (RMS)",
                              "peaks": self.peaks(), "dominant_path_by_order": dom, "notes": list(self.notes),
                              "passivity": self.passivity_summary()}}

    def write_h5(self, path):
        """``operating.h5``: responses and bearing forces and powers per speed x order (written then renamed)."""
        import os

        import h5py

        tmp = f"{path}.tmp"
        with h5py.File(tmp, "w") as h:
            h["speeds_rpm"], h["orders"], h["frequency_hz"] = self.speeds_rpm, self.orders, self.freq
            h["outputs"] = np.array(self.outputs, dtype="S")
            h["response_m"] = self.response
            h["rows"] = np.array(self.rows, dtype="S")
            h["bearing_force_N"], h["bearing_power_W"], h["injected_power_W"] = self.force, self.power, self.injected
            h["nonpassive_line"] = self.nonpassive  # left out of the path shares (docs/operating.md)
            if self.contribution is not None:
                h["output_contribution_m"] = self.contribution  # speed x order x output x bearing
                h["bearings"] = np.array(self.bearings, dtype="S")
            h.attrs["convention"] = "complex amplitudes of x(t) = Re(X exp(j w t)); force on the hull seat; " \
                                    "power positive into the hull"
            if self.broadband is not None:
                h["broadband_frequency_hz"] = self.broadband_freq
                h["broadband_response"] = self.broadband
                h["broadband_response"].attrs["unit"] = "m^2/Hz" if self.broadband_psd else "m^2 (amplitude squared)"
        os.replace(tmp, path)


def result_from(model: OperatingModel, speeds, arrays: dict, level: str, notes=()) -> OperatingResponse:
    """The :class:`OperatingResponse` of :func:`evaluate_speeds` arrays."""
    bb = model.broadband
    return OperatingResponse(np.asarray(speeds, float), model.orders, arrays["freq"], [d.full_label for d in
                             model.outputs], arrays["response"], arrays["rows"], arrays["bearing"],
                             arrays["direction"], arrays["force"], arrays["power"], arrays["injected"], level,
                             arrays.get("broadband"), bb[0].freq if bb else None, bool(bb and bb[0].psd), list(notes),
                             arrays.get("apparent"))


def run(res, progress=None) -> OperatingResponse | None:
    """The job's operating response (None without ``[operation]`` and ``[[excitation]]``)."""
    settings = getattr(res.job, "operating", None) or parse_settings(res.job)
    if not settings.active:
        return None
    op, rs = settings.operation, settings.response
    om = build_model(res.inputs, res.setup, settings)
    bb = om.broadband
    if len({tuple(e.freq) for e in bb}) > 1:
        raise ConfigError(f"{res.job.path}: the broadband [[excitation]] files must share one frequency grid")
    arrays = evaluate_speeds(om, op.speeds_rpm, scheduler=rs.scheduler, chunk=rs.chunk, progress=progress)
    if np.isnan(arrays["freq"]).all() and not bb:
        raise ConfigError(f"{res.job.path}: [operation]: no order line of any speed lies in the job's band "
                          f"{om.band[0]:g}-{om.band[1]:g} Hz ([band] f_min, f_max)")
    notes = []
    missing = [f"{o:g}" for k, o in enumerate(om.orders) if np.isnan(arrays["freq"][:, k]).any()]
    if missing:
        notes.append(f"orders {', '.join(missing)}: some speeds put them outside the band "
                     f"{om.band[0]:g}-{om.band[1]:g} Hz; not evaluated there")
    out = result_from(om, op.speeds_rpm, arrays, rs.level, notes)
    out.contribution = output_contributions(om, out)
    return passivity_check(out, res.setup)


# ----------------------------------------------------------------------------- figures and report
def plot_order_tracks(speeds, orders, levels, outputs, *, ylabel, title="", groups=None):
    """Level against speed, one panel per order, one curve per output; returns the figure.

    ``groups`` (list of (name, output indices)) draws one row of panels per group (e.g. hull and shaft outputs).
    """
    from ...plots import new_figure

    groups = groups or [("", list(range(len(outputs))))]
    n, g = len(orders), len(groups)
    fig, _ = new_figure((4.0 * n, 3.0 * g + 0.6))
    fig.clear()
    axes = fig.subplots(g, n, squeeze=False, sharex=True, sharey="row")
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.12 / g + 0.02, top=1 - 0.3 / (3.0 * g + 0.6),
                        wspace=0.12, hspace=0.25)
    for r, (name, idx) in enumerate(groups):
        for o in range(n):
            ax = axes[r, o]
            for j in idx:
                ax.plot(speeds, levels[:, o, j], lw=1.2, label=outputs[j], marker="o" if len(speeds) == 1 else None)
            ax.set_title(f"{name} outputs, order {orders[o]:g}" if name else f"order {orders[o]:g}", fontsize=9,
                         y=1.0)
            ax.grid(alpha=0.3)
            if r == g - 1:
                ax.set_xlabel("shaft speed (rpm)")
        axes[r, 0].set_ylabel(ylabel, fontsize=8)
        axes[r, -1].legend(fontsize=6.5, loc="lower right")
    if title:
        fig.suptitle(title, fontsize=11)
    return fig


def plot_path_power(speeds, orders, bearing_power, bearings, *, title=""):
    """Share of the power into the hull per bearing against speed (stacked), one panel per order."""
    from ...plots import new_figure

    n = len(orders)
    fig, axes = new_figure((4.0 * n, 3.4), ncols=n, sharey=True, margins=dict(left=0.07, right=0.98, bottom=0.16,
                                                                                top=0.86, wspace=0.08))
    for o, ax in enumerate(axes):
        p = np.clip(np.nan_to_num(bearing_power[:, o]), 0, None)
        tot = p.sum(axis=1)
        share = np.divide(p, tot[:, None], out=np.zeros_like(p), where=tot[:, None] > 0)
        if len(speeds) == 1:  # one speed: a stacked bar (a stack plot of one point has no area)
            bottom = 0.0
            for i, b in enumerate(bearings):
                ax.bar(speeds, share[:, i], bottom=bottom, width=1.0, label=b, alpha=0.85)
                bottom = bottom + share[:, i]
        else:
            ax.stackplot(speeds, share.T, labels=bearings, alpha=0.85)
        ax.set_title(f"order {orders[o]:g}", fontsize=10, y=1.0)
        ax.set_xlabel("shaft speed (rpm)")
        ax.set_ylim(0, 1)
    axes[0].set_ylabel("share of power into the hull")
    axes[0].legend(fontsize=7, loc="lower left")
    if title:
        fig.suptitle(title, fontsize=11)
    return fig


def plot_broadband_map(speeds, freq, levels, *, label, title=""):
    """Colour map of a broadband level against speed and frequency."""
    from ...plots import _axes

    fig, ax = _axes(None)
    mesh = ax.pcolormesh(speeds, freq, levels.T, shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label=label)
    ax.set_xlabel("shaft speed (rpm)")
    ax.set_ylabel("frequency (Hz)")
    ax.set_title(title, fontsize=10, y=1.0)
    return fig


def report_section(rep, res):
    """Order tracks, path shares and the path table; ``operating.h5``, ``order_tracks.csv``, ``path_ranking.csv``."""
    op = res.operate
    if op is None:
        return
    rep.heading("Operating response across the speed range")
    lev = op.levels()
    hull = [j for j, o in enumerate(op.outputs) if o.startswith("hull/")]
    shaft = [j for j, o in enumerate(op.outputs) if not o.startswith("hull/")]
    ylabel = f"{op.level} level (dB re {op.reference:g} {op.unit})"
    top = np.max(np.where(np.isfinite(lev), lev, -np.inf), axis=(0, 1))
    # the five loudest hull outputs (the shaft's and every other output are in order_tracks.csv)
    idx = sorted(hull or shaft, key=lambda j: -top[j])[:5]
    side = "hull" if hull else "shaft"
    rep.figure("order_tracks", plot_order_tracks,
               f"Order tracks at the five {side} outputs with the highest peak level: RMS {op.level} level of each "
               f"shaft order against speed (ISO 1683 reference {op.reference:g} {op.unit}; every output, hull and "
               "shaft, in tables/order_tracks.csv).", op.speeds_rpm, op.orders, lev, op.outputs, ylabel=ylabel,
               groups=[(side, idx)])
    n_bad = int(op.nonpassive.sum())
    left_out = (f"; {n_bad} non-passive line(s) (negative injected power or power into the hull: see the note "
                "below) are left out (excluded_lines), an order with every line left out has no shares"
                if n_bad else "")
    rep.table("operating_paths", op.path_summary_frame(), "Transfer paths per order: the power into the hull "
              "through each bearing summed over the speeds (W; negative: power flowing out of the hull into the "
              "shaft there), its share of the total, and the speeds at which the bearing carries the most power "
              f"(every speed and order ranked in tables/path_ranking.csv){left_out}", float_format="{:.3g}")
    bbl = op.broadband_levels()
    if bbl is not None:
        j = hull[0] if hull else 0
        rep.figure("broadband_map", plot_broadband_map, "Broadband response level against speed and frequency.",
                   op.speeds_rpm, op.broadband_freq, bbl[:, :, j],
                   label=f"{op.level} level (dB re {op.reference:g} {op.unit}{'/√Hz' if op.broadband_psd else ''})",
                   title=f"Broadband response at {op.outputs[j]}")
    peaks = op.peaks()
    import pandas as pd

    rep.table("operating_peaks", pd.DataFrame(peaks), f"Peak {op.level} level per output and order, the speed "
              "where it occurs and, for the order at that speed, the bearing carrying the most power into the hull "
              "(dominant_power_path: the same for every output of the order; empty on a non-passive line), and at a "
              "hull output the bearing whose seat forces make the largest part of its response (dominant_path_to_"
              "output: H_hull(output, seat) f_seat, the terms summing to the response; operating.h5 "
              "output_contribution_m)",
              float_format="{:.4g}")
    rep.attach("operating", lambda folder: (op.write_h5(folder / "operating.h5"),
                                            op.track_frame().to_csv(folder / "tables" / "order_tracks.csv",
                                                                    index=False),
                                            op.ranking_frame().to_csv(folder / "tables" / "path_ranking.csv",
                                                                      index=False)))
    for note in op.notes:
        rep.text(note, "note")


__all__ = ["OperatingSettings", "parse_settings", "shaft_at_speed", "OperatingModel", "evaluate_speeds",
           "build_model", "OperatingResponse", "run", "report_section", "Excitation", "AXES"]
