"""Stage ``power``: active power flow through each bearing row into the hull, per unit input force.

For a unit force amplitude at each test input, the active (time-averaged)
power into the hull through bearing row ``r`` is ``P_r = 1/2 Re(F_r conj(v_r))``:
``F_r`` the force on the hull seat along the row, ``v_r`` the seat velocity
along it (shaft frame, W per N^2 of input force amplitude, positive into the
hull). The power injected at the input is ``1/2 Re(conj(j w Y_in,in))``; what
does not reach the hull is dissipated in the shaft and in the bearings'
own damping (their difference). The forces come from
:func:`hybridfbsm.coupling.forces.connector_forces`, the load paths' one
computation; docs/operating.md.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ...coupling.forces import ConnectorForces, connector_forces
from ...errors import HybridFBSMWarning
from ...passivity import RTOL, negative_power, span


@dataclass
class PowerFlow:
    """Power per bearing row per unit input force.

    Parameters
    ----------
    freq : (n_f,) Hz
    inputs : list of str
        Input labels as the job gives them (``"1:+X"``).
    names : list of str
        Input names (``[test] input_names``, else the label).
    rows, bearing, direction : lists of str
        ``"bearing:direction"``, the bearing and the direction of each row.
    into_hull : (n_f, m, n_in) float
        W per N^2 of input force amplitude, positive into the hull.
    injected : (n_f, n_in) float
        Power put in by the unit force at each input, W/N^2.
    apparent : (n_f, n_in) float or None
        Magnitude of the complex power at each input, ``w |Y_ii| / 2`` (W/N^2): the passivity check's scale.
    hull_passivity : (n_f,) float or None
        :func:`hybridfbsm.pipeline.stages.operate.seat_passivity` on :attr:`freq` (< 0: the measured hull's
        seat mobility is non-passive there); None: not checked.
    """

    freq: np.ndarray
    inputs: list
    names: list
    rows: list
    bearing: list
    direction: list
    into_hull: np.ndarray
    injected: np.ndarray
    apparent: np.ndarray | None = None
    hull_passivity: np.ndarray | None = None

    @classmethod
    def from_forces(cls, cf: ConnectorForces, names: list | None = None) -> PowerFlow:
        """From the connector forces of the inputs (rigid rows carry no known force: left out)."""
        keep = np.flatnonzero(~cf.rigid)
        labels = [d.label for d in cf.inputs]
        return cls(cf.freq, labels, list(names or labels), [cf.rows[k] for k in keep],
                   [cf.bearing[k] for k in keep], [cf.direction[k] for k in keep],
                   cf.power_into_a()[:, keep, :], cf.power_injected(),
                   np.pi * cf.freq[:, None] * np.abs(np.diagonal(cf.at_inputs, axis1=1, axis2=2)))

    @property
    def nonpassive(self) -> np.ndarray:
        """(n_f, n_in) bool: lines where an input's injected power or its power into the hull is negative beyond
        :data:`hybridfbsm.passivity.RTOL` of the complex power; left out of the band-integrated shares."""
        if self.apparent is None:
            return np.zeros(self.injected.shape, bool)
        return (negative_power(self.injected, self.apparent)
                | negative_power(self.into_hull.sum(axis=1), self.apparent))

    def passivity_summary(self) -> dict:
        """``power_passivity``: per input name, the lines left out (count, Hz range); the hull check's count."""
        bad = self.nonpassive
        hp = self.hull_passivity
        return {"rtol": RTOL, "lines": len(self.freq),
                "excluded": {n: {"lines": int(bad[:, j].sum()), "hz": span(self.freq[bad[:, j]])}
                             for j, n in enumerate(self.names)},
                "hull_nonpassive_lines": None if hp is None else int((hp < -RTOL).sum())}

    def passivity_message(self) -> str | None:
        """The one-line warning (and report note) on non-passive lines; None when every line is passive."""
        p = self.passivity_summary()
        ex = {n: d for n, d in p["excluded"].items() if d["lines"]}
        if not ex:
            return None
        where = "; ".join(f"{n} excitation: {d['lines']} of {p['lines']} lines ({d['hz']} Hz)" for n, d in ex.items())
        hull = ("" if p["hull_nonpassive_lines"] is None else
                f"; the hull's measured seat mobility (virtual points) is non-passive at {p['hull_nonpassive_lines']}"
                f" of all {p['lines']} lines")
        return (f"non-passive power flow (power): the injected power or the power into the hull is negative "
                f"({where}); likely cause: the measured hull FRFs at those lines{hull}; these lines are left out of "
                "the band-integrated shares (no dominant path named from them)")

    @property
    def dissipated(self) -> np.ndarray:
        """Injected minus into the hull: dissipated in the shaft and the bearings, (n_f, n_in) W/N^2."""
        return self.injected - self.into_hull.sum(axis=1)

    @property
    def bearings(self) -> list[str]:
        """Distinct bearings in row order."""
        return list(dict.fromkeys(self.bearing))

    def per_bearing(self) -> np.ndarray:
        """Power into the hull per bearing (rows summed), (n_f, n_b, n_in)."""
        return np.stack([self.into_hull[:, [k for k, b in enumerate(self.bearing) if b == name], :].sum(axis=1)
                         for name in self.bearings], axis=1)

    def _integral(self, x: np.ndarray, passive: bool = False) -> np.ndarray:
        """Trapezoid over the band; ``passive``: the non-passive lines of each input count as 0 (``x`` has the
        inputs last)."""
        if passive:
            keep = ~self.nonpassive
            x = x * keep.reshape(keep.shape[:1] + (1,) * (x.ndim - 2) + keep.shape[1:])
        return np.trapezoid(x, self.freq, axis=0) if len(self.freq) > 1 else x[0]

    def shares(self) -> dict:
        """Band-integrated share of the power into the hull per bearing: {input name: {bearing: share}}, over the
        passive lines (:attr:`nonpassive` left out); NaN for an input whose every line is non-passive."""
        pb = self._integral(self.per_bearing(), passive=True)  # (n_b, n_in)
        tot = pb.sum(axis=0)
        some = (~self.nonpassive).any(axis=0)
        return {n: {b: float(pb[i, j] / tot[j]) if some[j] else float("nan") for i, b in enumerate(self.bearings)}
                for j, n in enumerate(self.names)}

    def dominant(self) -> dict:
        """Bearing with the largest band-integrated power into the hull (passive lines), per input name; None
        when no line of the input is passive."""
        return {n: (max(s, key=s.get) if np.isfinite(list(s.values())).all() else None)
                for n, s in self.shares().items()}

    def to_frame(self):
        """``frequency_hz, input, bearing, direction, power_W`` (W per N^2, positive into the hull)."""
        import pandas as pd

        n_f, m, n_in = self.into_hull.shape
        return pd.DataFrame({
            "frequency_hz": np.repeat(np.tile(self.freq, n_in), m),
            "input": np.repeat(self.inputs, n_f * m),
            "bearing": np.tile(self.bearing, n_f * n_in),
            "direction": np.tile(self.direction, n_f * n_in),
            "power_W": np.transpose(self.into_hull, (2, 0, 1)).ravel()})

    def share_frame(self):
        """Band-integrated power per input and bearing (W Hz per N^2) and its share of the power into the hull."""
        import pandas as pd

        pb = self._integral(self.per_bearing(), passive=True)
        inj, diss = self._integral(self.injected), self._integral(self.dissipated)
        rows = []
        for j, n in enumerate(self.names):
            tot = pb[:, j].sum()
            rows += [{"input": n, "label": self.inputs[j], "bearing": b, "power_W_Hz": pb[i, j],
                      "share_of_hull_power": pb[i, j] / tot if (~self.nonpassive[:, j]).any() else np.nan,
                      "excluded_lines": int(self.nonpassive[:, j].sum())} for i, b in enumerate(self.bearings)]
            rows.append({"input": n, "label": self.inputs[j], "bearing": "(injected)", "power_W_Hz": inj[j],
                         "share_of_hull_power": np.nan})
            rows.append({"input": n, "label": self.inputs[j], "bearing": "(dissipated in shaft and bearings)",
                         "power_W_Hz": diss[j], "share_of_hull_power": np.nan})
        return pd.DataFrame(rows)

    def summary(self) -> dict:
        """``power_shares``: per input name, its label, the band-integrated injected, into-hull and
        dissipated power (W Hz per N^2) and each bearing's share of the power into the hull."""
        pb = self._integral(self.per_bearing())
        inj, diss = self._integral(self.injected), self._integral(self.dissipated)
        shares, dom = self.shares(), self.dominant()
        return {"power_shares": {n: {"input": self.inputs[j], "injected_W_Hz": float(inj[j]),
                                     "into_hull_W_Hz": float(pb[:, j].sum()), "dissipated_W_Hz": float(diss[j]),
                                     "bearings": shares[n], "dominant": dom[n]}
                                 for j, n in enumerate(self.names)},
                "power_passivity": self.passivity_summary()}

    def plot(self, input: int | str = 0, ax=None):
        """Power into the hull per bearing against frequency for one input (index or name); returns the figure."""
        j = self.names.index(input) if isinstance(input, str) else int(input)
        return plot_power_curves(self.freq, self.bearings, self.per_bearing()[:, :, j], self.injected[:, j],
                                 title=f"Power into the hull per unit {self.names[j]} force ({self.inputs[j]})",
                                 ax=ax)


def _symlog(y, lin):
    """``sign(y) log10(1 + |y| / lin)``: a symmetric log drawn on a linear axis (cheaper than matplotlib's symlog)."""
    return np.sign(y) * np.log10(1.0 + np.abs(y) / lin)


def plot_power_curves(freq, bearings, per_bearing, injected, *, title="", ax=None):
    """Power per bearing (n_f, n_b) and the injected power against frequency, symmetric log y; returns the figure."""
    from ...plots import _axes, _title

    fig, ax = _axes(ax)
    top = float(np.nanmax(np.abs(injected))) if len(injected) else 1.0
    lin = max(top, 1e-30) * 1e-4
    ax.plot(freq, _symlog(injected, lin), color="k", lw=1.4, label="injected at the input")
    for i, b in enumerate(bearings):
        ax.plot(freq, _symlog(per_bearing[:, i], lin), lw=1.1, label=f"into the hull via {b}")
    k0, k1 = int(np.ceil(np.log10(lin))), int(np.floor(np.log10(max(top, lin))))
    decades = [10.0 ** k for k in range(k0, k1 + 1)]
    ticks = [-v for v in decades[::-1]] + [0.0] + decades
    ax.set_yticks(_symlog(np.array(ticks), lin),
                  [f"{'-' if v < 0 else ''}1e{int(round(np.log10(abs(v))))}" if v else "0" for v in ticks])
    ax.tick_params(axis="y", labelsize=7)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("active power (W per N² of force amplitude)", fontsize=8)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    _title(ax, title)
    return fig


def plot_power_panels(freq, bearings, per_bearing, injected, names, labels):
    """:func:`plot_power_curves` for every input, one panel each (one figure); ``per_bearing`` (n_f, n_b, n_in)."""
    from ...plots import new_figure

    n = len(names)
    fig, axes = new_figure((8.0, 3.2 * n), margins=dict(left=0.1, right=0.97, bottom=0.08, top=0.95, hspace=0.35))
    fig.clear()
    axes = fig.subplots(n, 1, squeeze=False, sharex=True)[:, 0]
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.07 if n > 1 else 0.13, top=0.95, hspace=0.3)
    for j, ax in enumerate(axes):
        plot_power_curves(freq, bearings, per_bearing[:, :, j], injected[:, j], ax=ax,
                          title=f"Power into the hull per unit {names[j]} force ({labels[j]})")
        if j < n - 1:
            ax.set_xlabel("")
    return fig


def plot_power_shares(names, bearings, shares, *, title="Band-integrated share of the power into the hull"):
    """Grouped bars: per input, each bearing's share of the band-integrated power into the hull."""
    from ...plots import new_figure

    fig, axes = new_figure((7.0, 3.6))
    ax = axes[0]
    width = 0.8 / max(len(bearings), 1)
    x = np.arange(len(names))
    for i, b in enumerate(bearings):
        vals = [shares[n][b] for n in names]
        bars = ax.bar(x + (i - (len(bearings) - 1) / 2) * width, vals, width, label=b)
        for rect, v in zip(bars, vals, strict=True):
            ax.text(rect.get_x() + rect.get_width() / 2, max(v, 0) + 0.01, f"{v:.2f}", ha="center", fontsize=7)
    ax.set_xticks(x, names)
    ax.set_ylabel("share of power into the hull")
    vals = [v for s in shares.values() for v in s.values()]
    ax.set_ylim(min(0.0, min(vals) - 0.05), max(1.0, max(vals)) + 0.1)
    ax.axhline(0, color="k", lw=0.6)
    ax.legend(fontsize=7)
    ax.set_title(title, fontsize=10, y=1.0)
    return fig


def power_flow(assembly, inputs, names=None, freq=None) -> PowerFlow:
    """Power per bearing row per unit force at each of ``inputs`` (global DOFs) of an assembly."""
    return PowerFlow.from_forces(connector_forces(assembly, inputs, freq=freq), names)


def run(res) -> PowerFlow:
    """The job's power flow: each test input, standstill, on the job's band (the load paths' coupling reused)."""
    st = res.setup
    names = [res.input_names[d.label] for d in st.test_inputs]
    lp = res.load_paths
    cf = lp.connector_forces if lp is not None and lp.connector_forces is not None else None
    if cf is None or cf.inputs != list(st.test_inputs):
        cf = connector_forces(st.assembly, st.test_inputs)  # the load paths' coupling, when they did not keep it
    from .operate import seat_passivity

    pf = PowerFlow.from_forces(cf, names)
    pf.hull_passivity = seat_passivity(st, pf.freq)
    msg = pf.passivity_message()
    if msg:
        warnings.warn(msg, HybridFBSMWarning, stacklevel=2)
    return pf


def report_section(rep, res):
    """Figures and tables of the power flow (``tables/bearing_power.csv``, ``tables/power_shares.csv``)."""
    pf = res.power
    if pf is None:
        return
    rep.heading("Power flow into the hull")
    rep.figure("bearing_power", plot_power_panels,
               "Active power 1/2 Re(F conj(v)) into the hull through each bearing (rows summed) per unit input "
               "force, and the power the input injects; symmetric log scale (negative: flowing back out of the "
               "hull).", pf.freq, pf.bearings, pf.per_bearing(), pf.injected, pf.names, pf.inputs)
    rep.figure("power_shares", plot_power_shares, "Share of the band-integrated power into the hull, per bearing.",
               pf.names, pf.bearings, pf.shares())
    n_bad = int(pf.nonpassive.sum())
    rep.table("power_shares", pf.share_frame(), "Band-integrated power per bearing (W Hz per N² of force "
              "amplitude), the injected and the dissipated power" + (
                  f"; the shares leave out {n_bad} non-passive line(s) (excluded_lines; see the note below)"
                  if n_bad else ""))
    rep.attach("bearing_power", lambda folder: pf.to_frame().to_csv(folder / "tables" / "bearing_power.csv",
                                                                    index=False))
    rep.text("Dominant path by power: " + "; ".join(f"{k} excitation -> {v or 'not meaningful (no passive line)'}"
                                                    for k, v in pf.dominant().items()) + ".")
    msg = pf.passivity_message()
    if msg:
        rep.text(msg, "note")
