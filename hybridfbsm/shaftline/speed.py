"""The shaft line at speed: modes with whirl, the Campbell diagram and its critical speeds.

:func:`speed_modes` lists the complex modes of the grounded shaft line at one
speed (forward / backward whirl, :mod:`hybridfbsm.fe.rotor`);
:func:`campbell` sweeps a speed range, and :func:`order_crossings` finds
where a whirl branch meets an engine-order line ``f = order * rpm / 60``
(a critical speed). Docs: docs/shaft_model.md, "The shaft line at speed".
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..fe.model import dof_blocks
from .build import _assemble, build, connectors, shaft_speed
from .config import _as_config

#: speed (rpm) at which a Campbell diagram evaluates "0 rpm" (standstill has no whirl sense)
STANDSTILL_RPM = 1e-3


def speed_modes(config, speed_rpm: float | None = None, fmax: float | None = None) -> tuple[list[dict], list[str]]:
    """Modes of the grounded shaft line at ``speed_rpm`` with their whirl, and notes.

    At standstill a symmetric model has real modes (no whirl: each lateral
    pair is a standing orbit, ``whirl`` None); a spinning or non-symmetric
    model has complex modes. ``frequency_hz`` is the undamped one (M,
    ``Omega G`` and K; a circulatory K stays), ``damping_ratio`` and
    ``stable`` are those of the model with its damping.

    Returns
    -------
    rows : list of dict
        ``index``, ``frequency_hz``, ``whirl``, ``orbit``, ``damping_ratio``,
        ``stable``, ``speed_rpm``.
    notes : list of str
        Why the modes are complex and which are unstable.
    """
    cfg = _as_config(config)
    if fmax is None:
        fmax = cfg.get("modes", {}).get("fmax")
    model = build(cfg, "grounded", speed_rpm=speed_rpm)
    speed = model.speed_rpm
    if model.symmetric:
        e = model.eigen()
        f = e.freq_hz if fmax is None else e.freq_hz[e.freq_hz <= fmax]
        return [{"index": i + 1, "frequency_hz": float(x), "whirl": None, "orbit": 0.0,
                 "damping_ratio": None, "stable": True, "speed_rpm": speed} for i, x in enumerate(f)], []
    undamped = model.complex_modes(fmax=None if fmax is None else 1.05 * fmax + 1.0, damped=False)
    damped = model.complex_modes(fmax=None if fmax is None else 1.05 * fmax + 1.0, damped=True)
    zeta = _match(undamped.eigenvalues, damped.eigenvalues, damped.damping_ratio)
    rows = []
    for i in range(len(undamped)):
        f = float(undamped.freq_hz[i])
        if fmax is not None and f > fmax:
            break
        rows.append({"index": i + 1, "frequency_hz": f, "whirl": undamped.whirl[i],
                     "orbit": None if undamped.whirl[i] is None else float(undamped.orbit[i]),
                     "damping_ratio": float(zeta[i]),
                     "stable": bool(zeta[i] >= -1e-9), "speed_rpm": speed})
    return rows, _notes(model, undamped, rows, cfg["_source"])


def _match(lam_a, lam_b, values):
    """``values`` of the eigenvalues ``lam_b`` nearest to each of ``lam_a`` (one damped mode per undamped one)."""
    idx = np.argmin(np.abs(lam_a[:, None] - lam_b[None, :]), axis=1) if len(lam_b) else np.zeros(0, int)
    return np.asarray(values)[idx] if len(lam_b) else np.full(len(lam_a), np.nan)


def _notes(model, undamped, rows, source) -> list[str]:
    skew = {k: v for k, v in model.asymmetry().items() if v > 1e-12}
    why = []
    if model.gyroscopic:
        why.append(f"the shaft spins at {model.speed_rpm:g} rpm (gyroscopic coupling: forward and backward whirl)")
    if skew:
        why.append("the " + " and ".join({"K": "stiffness", "C": "damping", "H": "loss"}[k] for k in skew)
                   + " matrix is not symmetric (cross-coupled bearing terms such as k_yz != k_zy: circulatory forces)")
    notes = [f"{source}: complex modes because " + "; ".join(why)]
    grow = int(np.sum(~undamped.stable[: len(rows)]))
    bad = [r for r in rows if not r["stable"]]
    if grow or bad:
        listed = ", ".join(f"{r['frequency_hz']:.3f} Hz" for r in bad) or "none"
        notes.append(f"{source}: without damping {grow} listed mode(s) grow (negative damping from the "
                     f"circulatory forces); with the model's damping {len(bad)} unstable: {listed}")
    return notes


# ---------------------------------------------------------------------------- Campbell diagram
@dataclass
class Campbell:
    """Natural frequencies against speed with whirl labels, and the engine-order lines.

    Attributes
    ----------
    speeds_rpm : (n_s,) array
    freq_hz : (n_s, n_b) array
        Branch k = the k-th lowest mode at each speed (NaN where fewer modes
        lie below ``fmax``); the union of these curves is the set of mode
        curves, so their order-line crossings are the critical speeds.
    whirl : (n_s, n_b) object array
        ``"forward"``, ``"backward"`` or None at each point.
    orders : tuple of float
        Engine orders (1 = once per revolution).
    fmax : float
    crossings : list of dict
        From :func:`order_crossings`.
    """

    speeds_rpm: np.ndarray
    freq_hz: np.ndarray
    whirl: np.ndarray
    orders: tuple
    fmax: float
    source: str = ""
    crossings: list = field(default_factory=list)

    def rows(self) -> list[dict]:
        """One row per speed and branch: ``speed_rpm``, ``branch``, ``frequency_hz``, ``whirl``."""
        out = []
        for j, s in enumerate(self.speeds_rpm):
            for k in range(self.freq_hz.shape[1]):
                if np.isfinite(self.freq_hz[j, k]):
                    out.append({"speed_rpm": float(s), "branch": k + 1, "frequency_hz": float(self.freq_hz[j, k]),
                                "whirl": self.whirl[j, k]})
        return out

    def plot(self, ax=None):
        """The Campbell diagram: branches, forward (^) / backward (v) / no whirl, order lines, crossings."""
        from ..plots import _axes

        fig, ax = _axes(ax, figsize=(8.0, 5.0))
        s = self.speeds_rpm
        for k in range(self.freq_hz.shape[1]):
            ax.plot(s, self.freq_hz[:, k], color="0.6", lw=0.8)
        marks = {"forward": ("C0", "^", "forward whirl"), "backward": ("C3", "v", "backward whirl"),
                 None: ("0.4", ".", "no whirl (axial / torsional)")}
        for w, (c, m, lab) in marks.items():
            sel = np.array([[x == w for x in row] for row in self.whirl], bool) & np.isfinite(self.freq_hz)
            if sel.any():
                jj, kk = np.nonzero(sel)
                ax.plot(s[jj], self.freq_hz[jj, kk], m, color=c, ms=4, ls="none", label=lab)
        ends = np.array([s[0], s[-1]])
        for o in self.orders:
            ax.plot(ends, o * ends / 60.0, color="k", lw=0.9, alpha=0.8)
            top = min(0.97 * self.fmax, o * ends[1] / 60.0)
            ax.annotate(f"{o:g}x", (top * 60.0 / o, top), fontsize=8, ha="right", va="bottom")
        if self.crossings:
            ax.plot([c["speed_rpm"] for c in self.crossings], [c["frequency_hz"] for c in self.crossings], "o",
                    mfc="none", mec="k", ms=8, label="critical speeds")
        finish_speed_axes(fig, ax, ends, self.fmax, "natural frequency (Hz)",
                          f"Campbell diagram{': ' + self.source if self.source else ''}")
        return fig


def finish_speed_axes(fig, ax, ends, fmax: float, ylabel: str, title: str) -> None:
    """Limits, labels, legend (right of the axes) and grid of a frequency-against-speed diagram."""
    ax.set_xlim(ends[0], ends[1])
    ax.set_ylim(0, fmax)
    ax.set_xlabel("shaft speed (rpm)")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    fig.subplots_adjust(left=0.08, right=0.74)
    ax.grid(alpha=0.3)


#: spin at which ShaftAtSpeed takes the speed-squared stiffness (rpm)
REFERENCE_RPM = 1000.0


class ShaftAtSpeed:
    """The shaft model at any speed from two builds (K is affine in speed^2, G fixed per rad/s).

    ``K(Omega) = K(0) + Omega^2 K2`` holds exactly for the blades' spin
    stiffening (the only speed dependence of the matrices when no bearing is
    tabulated against speed); with ``bearings="free"`` tabulated bearings are
    connectors, taken at each speed by :func:`hybridfbsm.shaftline.connectors`.

    Parameters
    ----------
    cfg : dict
        Shaft configuration (:func:`~hybridfbsm.shaftline.load_config`).
    bearings : {"free", "grounded"}
        As :func:`~hybridfbsm.shaftline.build`.
    """

    def __init__(self, cfg: dict, bearings: str = "free"):
        self.m0 = build(cfg, bearings=bearings, speed_rpm=0.0)
        # K2 from a fast reference spin: at 1 rad/s the difference K(1) - K(0) would keep only
        # ~1e-7 of its digits (spin stiffening is tiny against K); at 1000 rpm it keeps ~1e-11
        ref = 2 * np.pi * REFERENCE_RPM / 60.0
        m1 = _assemble(_as_config(cfg), bearings, REFERENCE_RPM, ref)   # (build() would add its damping twin)
        self.K2 = ((m1.K - self.m0.K) / ref**2).tocsr()
        self.G = m1.G
        # the standstill model's modal damping matrix, which every speed keeps (as build(speed_rpm=) gives it)
        try:
            self.C = self.m0.modal_damping_matrix()
        except ConfigError:
            self.C = None    # massless DOFs: no modal damping matrix; a direct solve at speed says so
        # DOF blocks that no matrix couples at any speed (solved apart by a direct solve)
        self.blocks = dof_blocks(self.m0.M, self.m0.K, self.m0.C, self.m0.H, self.K2, self.G, self.C)

    def at(self, speed_rpm: float):
        """An :class:`~hybridfbsm.fe.FEModel` at ``speed_rpm`` (a copy; the standstill model is kept).

        Its modal damping matrix is the standstill model's (``modal_C``), as
        :func:`~hybridfbsm.shaftline.build` gives a model at speed.
        """
        spin = 2 * np.pi * float(speed_rpm) / 60.0
        m = copy.copy(self.m0)
        m.K = (self.m0.K + spin**2 * self.K2).tocsr() if spin else self.m0.K
        m.G, m.spin, m._eig = self.G, spin, None
        m.modal_C, m._dof_blocks = self.C, self.blocks
        return m


def check_speeds(lo: float, hi: float, n: int, where: str = "--speeds") -> np.ndarray:
    """``n`` speeds from ``lo`` to ``hi`` rpm; ConfigError for negative, reversed or non-finite values."""
    if not (np.isfinite(lo) and np.isfinite(hi)):
        raise ConfigError(f"{where}: speeds must be finite numbers, got {lo:g} {hi:g}")
    if lo < 0:
        raise ConfigError(f"{where}: speed {lo:g} rpm is negative; give speeds >= 0 rpm")
    if hi <= lo:
        raise ConfigError(f"{where}: the range must increase (LO < HI), got {lo:g} {hi:g} rpm")
    if n < 2:
        raise ConfigError(f"--n: need at least 2 speeds, got {n}")
    return np.linspace(lo, hi, n)


def check_orders(orders, where: str = "--orders") -> tuple:
    """Engine orders, each a finite number > 0."""
    out = []
    for o in orders:
        if isinstance(o, bool) or not isinstance(o, (int, float)) or not np.isfinite(o) or o <= 0:
            raise ConfigError(f"{where}: an engine order must be a number > 0 (1 = once per revolution), got {o!r}")
        out.append(float(o))
    return tuple(out)


def default_orders(cfg: dict) -> tuple:
    """Engine orders 1, Z and 2Z (Z = ``[propeller] n_blades``), or only 1 without a blade count."""
    z = cfg.get("propeller", {}).get("n_blades")
    z = int(z) if isinstance(z, int) and not isinstance(z, bool) and z > 0 else None
    return (1.0, float(z), 2.0 * z) if z else (1.0,)


def campbell(config, speeds_rpm, orders=None, fmax: float | None = None, progress=None) -> Campbell:
    """Campbell diagram of the grounded shaft line over ``speeds_rpm``.

    Branch k is the k-th lowest complex mode (undamped) at each speed, with
    its whirl. A speed of 0 rpm is solved at :data:`STANDSTILL_RPM` (its
    frequencies differ from standstill by far less than 1e-6 relative) so
    that each degenerate lateral pair is split into its forward and backward
    member. ``orders`` default to :func:`default_orders`; ``fmax`` (Hz) to
    1.25 times the highest order line at the top speed, but at least 1.1
    times the third natural frequency. ``progress``, when given, has its
    ``advance()`` called once per speed (a :class:`hybridfbsm.progress.Progress`).
    """
    cfg = _as_config(config)
    speeds = np.asarray(speeds_rpm, float)
    for s in speeds:
        shaft_speed(cfg, float(s))
    for s in (speeds[0], speeds[-1]):          # a speed outside a journal table: refused before computing
        connectors(cfg, speed_rpm=float(s))
    orders = default_orders(cfg) if orders is None else tuple(orders)
    tabled = any("table" in b for b in cfg.get("bearing", []))
    family = None if tabled else ShaftAtSpeed(cfg, "grounded")  # two builds serve every speed
    base = family.m0 if family is not None else build(cfg, "grounded", speed_rpm=float(speeds[0]))
    if fmax is None:
        third = base.eigen().freq_hz[2] if base.n_dof > 2 else 0.0
        fmax = float(max(1.25 * max(orders) * speeds[-1] / 60.0, 1.1 * third))
    per_speed = []
    for s in speeds:
        # standstill has no whirl sense (degenerate pairs): 0 rpm is solved at STANDSTILL_RPM to label the branches
        rpm = max(float(s), STANDSTILL_RPM)
        model = family.at(rpm) if family is not None else build(cfg, "grounded", speed_rpm=rpm)
        cm = model.complex_modes(fmax=fmax, damped=False)
        per_speed.append([(f, w or "none") for f, w in zip(cm.freq_hz, cm.whirl, strict=True)])
        if progress is not None:
            progress.advance()
    n_b = max((len(r) for r in per_speed), default=0)
    freq = np.full((len(speeds), n_b), np.nan)
    whirl = np.full((len(speeds), n_b), None, dtype=object)
    for j, rows in enumerate(per_speed):
        for k, (f, w) in enumerate(rows):
            freq[j, k], whirl[j, k] = f, (None if w == "none" else w)
    out = Campbell(speeds, freq, whirl, orders, fmax, source=Path(cfg["_source"]).name)
    out.crossings = order_crossings(out)
    return out


def order_crossings(c: Campbell) -> list[dict]:
    """Where a branch meets an engine-order line (linear between speeds).

    Returns ``order``, ``speed_rpm``, ``frequency_hz``, ``branch`` and the
    ``whirl`` of the branch at the nearer computed speed.
    """
    out = []
    s = c.speeds_rpm
    for o in c.orders:
        line = o * s / 60.0
        for k in range(c.freq_hz.shape[1]):
            d = c.freq_hz[:, k] - line
            for j in range(len(s) - 1):
                a, b = d[j], d[j + 1]
                if not (np.isfinite(a) and np.isfinite(b)) or a * b > 0 or a == b or (b == 0 and j + 2 < len(s)):
                    continue
                t = a / (a - b)
                sp = s[j] + t * (s[j + 1] - s[j])
                out.append({"order": o, "speed_rpm": float(sp), "frequency_hz": float(o * sp / 60.0),
                            "branch": k + 1, "whirl": c.whirl[j + (t > 0.5), k]})
    return sorted(out, key=lambda r: (r["speed_rpm"], r["order"]))
