"""Interference diagram of the coupled system: natural frequencies of hull + shaft against shaft speed.

For each speed of ``[operation]`` (:mod:`hybridfbsm.operation`) the shaft is
taken at that speed (gyroscopic matrix, spin stiffening, journal tables), its
FRFs are computed at the interface and hub DOFs only, and coupled to the hull
measured at standstill (the hull side of the job's setup is reused: virtual
points, inputs, connectors when no bearing is tabulated against speed). The
coupled natural frequencies come from the modal identification of the hub's
3x3 receptance (:func:`hybridfbsm.modal_id.identify_modes`); each mode is
told forward or backward by the directional FRFs of the hub (Lee 1991): with
``p = y + j z``,

    H_f = ((H_yy + H_zz) + j (H_zy - H_yz)) / 2     (forward whirl, w > 0)
    H_b = ((H_yy + H_zz) - j (H_zy - H_yz)) / 2     (backward whirl, seen at w > 0)

a mode is forward when ``|H_f| > |H_b|`` at its frequency, and has no whirl
(axial / torsional) when the hub's axial response dominates its shape.
Modes are followed over speed (:func:`hybridfbsm.peaks.track_peaks`) and
their crossings with the engine-order lines (1x, Z, 2Z by default) are the
critical speeds, each with its separation from the service range.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...operation import OperationSettings
from ...shaftline.speed import ShaftAtSpeed

#: a mode whose hub axial share |phi_x|^2 / |phi|^2 exceeds this has no whirl (axial / torsional)
AXIAL_SHARE = 0.5


@dataclass
class CampbellResult:
    """The interference diagram of the coupled system.

    Attributes
    ----------
    settings : OperationSettings
    orders : tuple of float
        Engine orders drawn (1x, Z, 2Z unless ``[operation] orders``).
    modes : list of dict
        Per speed and identified mode: ``speed_rpm``, ``frequency_hz``,
        ``damping``, ``whirl`` (forward / backward / None), ``directional_ratio``
        (``|H_f| / |H_b|`` at the mode), ``track``.
    tracks : list of dict
        ``whirl`` and ``frequency_hz`` (n_speeds array, NaN where not found).
    critical_speeds : list of dict
        ``order``, ``speed_rpm``, ``frequency_hz``, ``whirl``, ``separation``
        (fraction from the service range, negative inside), ``clear``.
    blades : int or None
        Z of the propeller.
    seconds_per_speed : float
    """

    settings: OperationSettings
    orders: tuple
    modes: list
    tracks: list
    critical_speeds: list
    blades: int | None = None
    hub: str = ""
    seconds_per_speed: float = 0.0
    notes: list = field(default_factory=list)

    @property
    def speeds_rpm(self) -> np.ndarray:
        """The speeds (rpm) of the diagram."""
        return np.asarray(self.settings.speeds_rpm)

    def summary(self) -> dict:
        """``critical_speeds`` (and the speeds, margin and service range they were judged with)."""
        s = self.settings
        return {"critical_speeds": [dict(c) for c in self.critical_speeds],
                "operation": {"speeds_rpm": [s.speeds_rpm[0], s.speeds_rpm[-1]], "n_speeds": len(s.speeds_rpm),
                              "service_rpm": list(s.service_rpm), "margin": s.margin,
                              "orders": list(self.orders)}}

    def to_frame(self):
        """``tables/campbell.csv``: one row per speed and identified mode."""
        import pandas as pd

        return pd.DataFrame(self.modes, columns=["speed_rpm", "track", "frequency_hz", "damping", "whirl",
                                                 "directional_ratio"])

    def critical_frame(self):
        """``tables/critical_speeds.csv``: one row per order-line crossing, with its separation margin."""
        import pandas as pd

        return pd.DataFrame(self.critical_speeds, columns=["order", "speed_rpm", "frequency_hz", "whirl",
                                                           "separation", "clear"])

    def plot(self, ax=None):
        """The diagram: forward (^) / backward (v) / no whirl (.) modes, order lines, critical speeds, service range."""
        from ...plots import _axes

        fig, ax = _axes(ax, figsize=(8.0, 5.0))
        s = self.speeds_rpm
        fmax = max([m["frequency_hz"] for m in self.modes] + [1.0]) * 1.05
        lo, hi = self.settings.service_rpm
        m = self.settings.margin
        if hi > 0:
            ax.axvspan(lo, hi, color="C2", alpha=0.12, lw=0, label="service range")
            ax.axvspan(lo * (1 - m), lo, color="C1", alpha=0.08, lw=0)
            ax.axvspan(hi, hi * (1 + m), color="C1", alpha=0.08, lw=0, label=f"margin {100 * m:g} %")
        for t in self.tracks:
            ax.plot(s, t["frequency_hz"], color="0.6", lw=0.8)
        marks = {"forward": ("C0", "^", "forward whirl"), "backward": ("C3", "v", "backward whirl"),
                 None: ("0.3", ".", "no whirl (axial / torsional)")}
        for w, (c, mk, lab) in marks.items():
            pts = [(r["speed_rpm"], r["frequency_hz"]) for r in self.modes if r["whirl"] == w]
            if pts:
                ax.plot(*zip(*pts, strict=True), mk, color=c, ms=4, ls="none", label=lab)
        ends = np.array([s[0], s[-1]])
        for o in self.orders:
            ax.plot(ends, o * ends / 60.0, color="k", lw=0.9)
            top = min(0.97 * fmax, o * ends[1] / 60.0)
            ax.annotate(f"{o:g}x", (top * 60.0 / o, top), fontsize=8, ha="right", va="bottom")
        if self.critical_speeds:
            ok = [c for c in self.critical_speeds if c["clear"]]
            bad = [c for c in self.critical_speeds if not c["clear"]]
            for group, col, lab in ((ok, "k", "critical speed (clear)"), (bad, "C3", "critical speed (in margin)")):
                if group:
                    ax.plot([c["speed_rpm"] for c in group], [c["frequency_hz"] for c in group], "o", mfc="none",
                            mec=col, ms=8, mew=1.4, label=lab)
        from ...shaftline.speed import finish_speed_axes

        finish_speed_axes(fig, ax, ends, fmax, "coupled natural frequency (Hz)",
                          f"Interference diagram of the coupled system (hub {self.hub})")
        return fig


def blade_count(cfg: dict) -> int | None:
    """Z of the propeller (``[propeller] n_blades``), None when not given."""
    n = cfg.get("propeller", {}).get("n_blades")
    return int(n) if isinstance(n, int) and not isinstance(n, bool) and n > 0 else None


def _tabled_against_speed(cfg: dict) -> bool:
    return any("table" in b for b in cfg.get("bearing", []))


def _hub(res) -> int:
    model = res.inputs.shaft_model
    return int(model.named_nodes.get("propeller", model.dofs[0].node))


def _connectors(res, speed_rpm: float):
    """The setup's connectors, or (bearings tabulated against speed) those at ``speed_rpm``."""
    from ... import shaftline
    from .bearings import _bearing_connector

    st, inp = res.setup, res.inputs
    if not _tabled_against_speed(inp.shaft_cfg):
        return st.connectors
    specs = {b.name: b for b in shaftline.connectors(inp.shaft_cfg, speed_rpm=speed_rpm)}
    n_dof = {p.node: p.n_dof for p in inp.points}
    return [_bearing_connector(specs[c.bearing], c.hull_node, inp.freq, c.translations_only, n_dof.get(c.hull_node))[0]
            for c in res.job.settings.connection]


def hub_receptance(res, family: ShaftAtSpeed, speed_rpm: float):
    """Coupled receptance at ``speed_rpm``: outputs the hub's X, Y, Z then Y, Z of each bearing's shaft node, inputs
    the hub's X, Y, Z; the hull side of the setup reused.

    The bearing nodes only add outputs (the shaft FRFs are computed there for
    the coupling anyway): modes the hub hardly feels are identified too.
    """
    from ...coupling import Assembly, Substructure
    from ...dofs import Dof

    st = res.setup
    cons = _connectors(res, speed_rpm)
    hub = _hub(res)
    hub_dofs = [Dof(hub, a, 1, "shaft") for a in range(3)]
    iface = [d for c in cons for d in c.dofs_b if d.group == "shaft"]
    extra = [Dof(n, a, 1, "shaft") for n in dict.fromkeys(d.node for d in iface) if n != hub for a in (1, 2)]
    labels = list(dict.fromkeys([d.label for d in iface + hub_dofs + extra]))
    shaft = family.at(speed_rpm).frf(res.inputs.freq, labels, labels, kind="receptance")
    asm = Assembly([st.assembly.subs["hull"], Substructure("shaft", shaft)], cons)
    return asm.couple([f"shaft/{d.label}" for d in hub_dofs + extra], [f"shaft/{d.label}" for d in hub_dofs],
                      kind="receptance", diagnostics=False).frf


def directional(frf):
    """Forward and backward directional FRFs, (n_f,) each, of a receptance whose first rows and columns are X, Y, Z."""
    H = frf.data
    s = 0.5 * (H[:, 1, 1] + H[:, 2, 2])
    d = 0.5j * (H[:, 2, 1] - H[:, 1, 2])
    return s + d, s - d


def identify_at_speed(frf, band, max_order: int | None = None) -> list[dict]:
    """Coupled modes of one hub receptance, with whirl from their share of the directional FRFs.

    A close forward/backward pair lies within a line or two (their split is
    ``~ Ip Omega / Id`` of the frequency), so each mode is judged by its own
    term of the directional FRFs: the directional residues
    ``R_f, R_b = ((R_yy + R_zz) +- j (R_zy - R_yz)) / 2`` of its identified
    residue matrix (:func:`directional` applied to the modal term).
    """
    from ...modal_id import SelectionRules, identify_modes

    est = identify_modes(frf, band=band, weighting="rms", rules=SelectionRules(contribution_per_reference=True),
                         max_order=max_order)
    out = []
    for k in range(est.n_modes):
        R = est.residues[k]
        rf = 0.5 * ((R[1, 1] + R[2, 2]) + 1j * (R[2, 1] - R[1, 2]))
        rb = 0.5 * ((R[1, 1] + R[2, 2]) - 1j * (R[2, 1] - R[1, 2]))
        ratio = float(np.abs(rf) / max(np.abs(rb), 1e-300))
        phi = np.abs(est.shapes[:3, k]) ** 2          # the hub's X, Y, Z
        whirl = None if phi[0] > AXIAL_SHARE * phi.sum() else ("forward" if ratio > 1 else "backward")
        out.append({"frequency_hz": float(est.frequency_hz[k]), "damping": float(est.damping[k]), "whirl": whirl,
                    "directional_ratio": ratio})
    return out


def crossings(speeds: np.ndarray, tracks: list, orders, settings: OperationSettings) -> list[dict]:
    """Where a track meets an engine-order line (linear between the speeds), with the separation margin."""
    out = []
    for o in orders:
        line = o * speeds / 60.0
        for t in tracks:
            f = t["frequency_hz"]
            ok = np.flatnonzero(np.isfinite(f))
            for a, b in zip(ok[:-1], ok[1:], strict=True):
                da, db = f[a] - line[a], f[b] - line[b]
                if da * db > 0 or da == db or (db == 0 and b != ok[-1]):
                    continue
                sp = float(speeds[a] + da / (da - db) * (speeds[b] - speeds[a]))
                if sp <= 0:
                    continue
                sep = settings.separation(sp)
                out.append({"order": float(o), "speed_rpm": sp, "frequency_hz": float(o * sp / 60.0),
                            "whirl": t["whirl"], "separation": float(sep), "clear": bool(sep >= settings.margin)})
    return sorted(out, key=lambda c: (c["speed_rpm"], c["order"]))


def run(res):
    """The interference diagram of the job's ``[operation]`` speeds (None without ``[operation]``)."""
    import time

    from ...peaks import track_peaks

    settings = res.job.settings.operation
    if settings is None or not res.job.settings.campbell.diagram:
        return None
    cfg = res.inputs.shaft_cfg
    z = blade_count(cfg)
    orders = settings.orders or tuple(float(o) for o in (1, z, 2 * z if z else None) if o)
    band = (float(res.inputs.freq[0]), float(res.inputs.freq[-1]))
    from ... import shaftline

    for s in (settings.speeds_rpm[0], settings.speeds_rpm[-1]):   # a speed outside a journal table: refused first
        shaftline.connectors(cfg, speed_rpm=s)
    t0 = time.perf_counter()
    family = ShaftAtSpeed(cfg)
    per_speed = []
    for s in settings.speeds_rpm:
        per_speed.append(identify_at_speed(hub_receptance(res, family, s), band,
                                           res.job.settings.campbell.max_order))
    elapsed = (time.perf_counter() - t0) / len(settings.speeds_rpm)
    speeds = np.asarray(settings.speeds_rpm)
    tracks, modes = [], []
    for whirl in ("forward", "backward", None):
        peaks = [np.array([m["frequency_hz"] for m in rows if m["whirl"] == whirl]) for rows in per_speed]
        if not any(len(p) for p in peaks):
            continue
        for t in track_peaks(peaks, max_jump=0.05):
            tracks.append({"whirl": whirl, "frequency_hz": np.asarray(t, float)})
    for j, rows in enumerate(per_speed):
        for m in rows:
            k = next((i for i, t in enumerate(tracks) if t["whirl"] == m["whirl"]
                      and t["frequency_hz"][j] == m["frequency_hz"]), None)
            modes.append({"speed_rpm": float(speeds[j]), "track": None if k is None else k + 1, **m})
    crit = crossings(speeds, tracks, orders, settings)
    return CampbellResult(settings, orders, modes, tracks, crit, z, f"node {_hub(res)}", elapsed)


def report_section(rep, res) -> None:
    """The report's interference-diagram section: the figure, the critical speeds and the table."""
    c = res.campbell
    if c is None:
        return
    s = c.settings
    rep.heading("Interference diagram (coupled system at speed)")
    rep.text(f"Hull measured at standstill, shaft at each of {len(s.speeds_rpm)} speeds "
             f"{s.speeds_rpm[0]:g}-{s.speeds_rpm[-1]:g} rpm (gyroscopic coupling, blade spin stiffening, "
             "journal tables at speed). Coupled natural frequencies identified from the hub's receptance at each "
             "speed; forward and backward whirl told by the hub's directional FRFs (Lee 1991). Engine orders "
             + ", ".join(f"{o:g}x" for o in c.orders) + (f" (Z = {c.blades} blades)" if c.blades else "")
             + f"; service range {s.service_rpm[0]:g}-{s.service_rpm[1]:g} rpm, separation margin "
             f"{100 * s.margin:g} % (docs/shaft_model.md).")
    rep.figure("campbell", c.plot(), "Coupled natural frequencies against shaft speed")
    bad = [x for x in c.critical_speeds if not x["clear"]]
    if bad:
        rep.text(f"{len(bad)} critical speed(s) within the {100 * s.margin:g} % margin of the service range: "
                 + "; ".join(f"{x['order']:g}x at {x['speed_rpm']:.1f} rpm ({x['frequency_hz']:.2f} Hz, "
                             f"{x['whirl'] or 'no whirl'})" for x in bad), "warn")
    rep.table("critical_speeds", c.critical_frame(), "Critical speeds: order-line crossings of the coupled modes")
    rep.table("campbell", c.to_frame(), "Coupled modes at each speed")
