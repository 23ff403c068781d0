"""Operating excitation of the shaft: shaft-order harmonics, unbalance and broadband spectra.

Three kinds, each at one shaft node (default the propeller hub), components
in the shaft frame (forces X, Y, Z in N; moments RX, RY, RZ in N m):

* ``orders``: harmonics at shaft orders (1 = once per revolution, Z = blade
  rate, ...), an amplitude and a phase per component and order, scaled with
  speed by a law: ``constant``, ``speed2`` (amplitude ∝ speed², stated at
  ``reference_rpm``) or ``table`` (a factor against rpm, linear between points);
* ``unbalance``: a mass ``m`` at eccentricity ``e``: a force ``m e Ω²``
  rotating with the shaft at order 1 (``Y = m e Ω²``, ``Z = -j m e Ω²`` for
  rotation in the +X sense);
* ``broadband``: a spectrum from a CSV file, ``frequency_hz`` then one column
  per component named with its unit: ``Y_N`` (amplitude spectrum, N) or
  ``Y_N2/Hz`` (PSD, N²/Hz); moments ``RX_Nm`` or ``RX_Nm2/Hz``.

Amplitudes are complex amplitudes of ``x(t) = Re(X exp(j w t))``. Units are
named in the key (``amplitude_N``, ``amplitude_Nm``, ``phase_deg``) or the
column header. The format is in docs/operating.md.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import ConfigError

FORCES, MOMENTS = ("X", "Y", "Z"), ("RX", "RY", "RZ")
COMPONENTS = FORCES + MOMENTS
LAWS = ("constant", "speed2", "table")


def _omega(rpm: float) -> float:
    return 2 * np.pi * float(rpm) / 60.0


@dataclass(frozen=True)
class Excitation:
    """One ``[[excitation]]``.

    Parameters
    ----------
    name, kind, at : str
        Its name, ``"orders"``, ``"unbalance"`` or ``"broadband"``, and the shaft node (name or id).
    orders : tuple of float
        Shaft orders (harmonic kinds).
    amplitude : dict
        Component -> complex amplitude per order (N or N m) at ``reference_rpm`` (``orders``).
    law : str
        Speed law of the amplitudes (``orders``, ``broadband``).
    reference_rpm : float or None
        Shaft speed (rpm) at which ``amplitude`` (or ``spectrum``) holds.
    table_rpm, table_factor : tuples
        The ``table`` law.
    unbalance_kg_m : float
        ``m e`` of an unbalance (kg m).
    freq : (n,) array or None
        Lines of a broadband spectrum (Hz).
    spectrum : dict
        Component -> (n,) broadband values on ``freq`` (N or N m, or their PSD).
    psd : bool
        True when ``spectrum`` is a power spectral density (N²/Hz), False for amplitudes.
    """

    name: str
    kind: str
    at: str
    orders: tuple = ()
    amplitude: dict = field(default_factory=dict)
    law: str = "constant"
    reference_rpm: float | None = None
    table_rpm: tuple = ()
    table_factor: tuple = ()
    unbalance_kg_m: float = 0.0
    freq: np.ndarray | None = None
    spectrum: dict = field(default_factory=dict)
    psd: bool = False

    @property
    def components(self) -> tuple:
        """The loaded components."""
        if self.kind == "unbalance":
            return ("Y", "Z")
        return tuple(c for c in COMPONENTS if c in (self.spectrum if self.kind == "broadband" else self.amplitude))

    def factor(self, rpm: float) -> float:
        """The speed law's amplitude factor at ``rpm``."""
        if self.law == "constant":
            return 1.0
        if self.law == "speed2":
            return (float(rpm) / self.reference_rpm) ** 2
        lo, hi = self.table_rpm[0], self.table_rpm[-1]
        if not lo - 1e-9 <= rpm <= hi + 1e-9:
            raise ConfigError(f"[[excitation]] {self.name!r}: speed {rpm:g} rpm is outside its table_rpm "
                              f"{lo:g}-{hi:g} rpm")
        return float(np.interp(rpm, self.table_rpm, self.table_factor))

    def harmonics(self, rpm: float) -> dict:
        """Order -> {component: complex amplitude (N, N m)} at ``rpm`` (harmonic kinds)."""
        if self.kind == "unbalance":
            f = self.unbalance_kg_m * _omega(rpm) ** 2
            return {1.0: {"Y": complex(f), "Z": -1j * f}}
        if self.kind != "orders":
            return {}
        g = self.factor(rpm)
        return {o: {c: g * a[k] for c, a in self.amplitude.items()} for k, o in enumerate(self.orders)}

    def spectrum_at(self, rpm: float) -> dict:
        """Component -> spectrum on :attr:`freq` at ``rpm`` (amplitude N, or PSD N²/Hz scaled by the factor squared)."""
        g = self.factor(rpm)
        return {c: v * (g * g if self.psd else g) for c, v in self.spectrum.items()}


def _fail(where: str, text: str):
    raise ConfigError(f"{where}: {text} (see docs/operating.md)")


def _num(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and bool(np.isfinite(x))


_KEYS = {"name", "kind", "at", "orders", "amplitude_N", "amplitude_Nm", "phase_deg", "law", "reference_rpm",
         "table_rpm", "table_factor", "mass_kg", "eccentricity_m", "file"}


def parse_excitations(tables: list, path, band: tuple | None = None) -> list[Excitation]:
    """Every ``[[excitation]]`` of job ``path`` (files relative to it); one-line ConfigErrors naming table and key.

    ``band`` (Hz) is the job's band: a broadband spectrum must lie inside it.
    """
    path = Path(path)
    out = []
    for k, t in enumerate(tables):
        name = t.get("name", f"excitation {k + 1}")
        where = f"{path}: [[excitation]] #{k + 1} ({name!r})"
        unknown = set(t) - _KEYS
        if unknown:
            _fail(where, f"unknown keys {sorted(unknown)}; expected {sorted(_KEYS)}")
        kind = t.get("kind", "orders")
        if kind not in ("orders", "unbalance", "broadband"):
            _fail(where, f"kind = {kind!r}: expected \"orders\", \"unbalance\" or \"broadband\"")
        at = t.get("at", "propeller")
        if not isinstance(at, (str, int)) or isinstance(at, bool):
            _fail(where, f"at = {at!r}: expected a shaft node name or number")
        if kind == "orders":
            out.append(_orders(t, where, name, str(at)))
        elif kind == "unbalance":
            out.append(_unbalance(t, where, name, str(at)))
        else:
            out.append(_broadband(t, where, name, str(at), path, band))
        names = [e.name for e in out]
        if names.count(name) > 1:
            _fail(where, f"name {name!r} is used by another [[excitation]]")
    return out


def _law(t: dict, where: str) -> dict:
    law = t.get("law", "constant")
    if law not in LAWS:
        _fail(where, f"law = {law!r}: expected one of {', '.join(LAWS)}")
    kw = {"law": law}
    if law == "speed2":
        ref = t.get("reference_rpm")
        if not _num(ref) or ref <= 0:
            _fail(where, f"reference_rpm = {ref!r}: law = \"speed2\" needs the speed (rpm > 0) of the stated "
                  "amplitudes")
        kw["reference_rpm"] = float(ref)
    if law == "table":
        rpm, fac = t.get("table_rpm"), t.get("table_factor")
        if not (isinstance(rpm, list) and isinstance(fac, list) and len(rpm) == len(fac) >= 2
                and all(_num(v) for v in rpm + fac)):
            _fail(where, "law = \"table\" needs table_rpm and table_factor, arrays of equal length >= 2 of numbers")
        if np.any(np.diff(rpm) <= 0) or min(rpm) < 0:
            _fail(where, f"table_rpm = {rpm!r}: expected increasing speeds >= 0 (rpm)")
        kw.update(table_rpm=tuple(float(v) for v in rpm), table_factor=tuple(float(v) for v in fac))
    return kw


def _orders(t: dict, where: str, name: str, at: str) -> Excitation:
    orders = t.get("orders")
    if not (isinstance(orders, list) and orders and all(_num(o) for o in orders)):
        _fail(where, f"orders = {orders!r}: expected a non-empty array of shaft orders")
    bad = [o for o in orders if o <= 0]
    if bad:
        _fail(where, f"orders = {orders!r}: every order must be > 0 (got {bad[0]!r})")
    if len(set(orders)) < len(orders):
        _fail(where, f"orders = {orders!r}: an order is repeated")
    amp = {}
    for key, allowed, unit in (("amplitude_N", FORCES, "N"), ("amplitude_Nm", MOMENTS, "N m")):
        table = t.get(key, {})
        if not isinstance(table, dict):
            _fail(where, f"{key} must be a table of component = [one amplitude ({unit}) per order]")
        for comp, vals in table.items():
            if comp not in allowed:
                other = "amplitude_Nm" if comp in MOMENTS else "amplitude_N" if comp in FORCES else None
                hint = f"; {comp} goes in {other}" if other else f"; expected one of {', '.join(allowed)}"
                _fail(where, f"{key}: unknown component {comp!r}{hint}")
            if not (isinstance(vals, list) and len(vals) == len(orders) and all(_num(v) and v >= 0 for v in vals)):
                _fail(where, f"{key}.{comp} = {vals!r}: expected {len(orders)} amplitudes >= 0 ({unit}), one per order")
            amp[comp] = np.asarray(vals, float)
    if not amp:
        _fail(where, "no amplitude: give amplitude_N = { X = [...], ... } and/or amplitude_Nm = { RX = [...] }")
    phase = t.get("phase_deg", {})
    if not isinstance(phase, dict):
        _fail(where, "phase_deg must be a table of component = [one phase (deg) per order]")
    for comp, vals in phase.items():
        if comp not in amp:
            _fail(where, f"phase_deg: component {comp!r} has no amplitude (loaded: {', '.join(amp)})")
        if not (isinstance(vals, list) and len(vals) == len(orders) and all(_num(v) for v in vals)):
            _fail(where, f"phase_deg.{comp} = {vals!r}: expected {len(orders)} phases (deg), one per order")
    cplx = {c: tuple(a * np.exp(1j * np.deg2rad(np.asarray(phase.get(c, [0.0] * len(orders)), float))))
            for c, a in amp.items()}
    return Excitation(name, "orders", at, tuple(float(o) for o in orders), cplx, **_law(t, where))


def _unbalance(t: dict, where: str, name: str, at: str) -> Excitation:
    for key in ("mass_kg", "eccentricity_m"):
        if not _num(t.get(key)) or t[key] <= 0:
            _fail(where, f"{key} = {t.get(key)!r}: an unbalance needs mass_kg and eccentricity_m, numbers > 0")
    extra = {"orders", "amplitude_N", "amplitude_Nm", "law", "file"} & set(t)
    if extra:
        _fail(where, f"{sorted(extra)} do not apply to an unbalance (its force is m e Ω² at order 1)")
    return Excitation(name, "unbalance", at, (1.0,), unbalance_kg_m=float(t["mass_kg"]) * float(t["eccentricity_m"]))


_UNITS = {"N": (FORCES, False), "Nm": (MOMENTS, False), "N2/Hz": (FORCES, True), "Nm2/Hz": (MOMENTS, True)}


def _broadband(t: dict, where: str, name: str, at: str, path: Path, band) -> Excitation:
    if not isinstance(t.get("file"), str):
        _fail(where, "a broadband excitation needs file = \"spectrum.csv\" (frequency_hz, then one column per "
              "component)")
    f = (path.parent / t["file"]).resolve()
    if not f.is_file():
        _fail(where, f"file = {t['file']!r}: no such file ({f})")
    head = f.read_text(encoding="utf-8").splitlines()[0].split(",")
    head = [h.strip() for h in head]
    if head[0] != "frequency_hz" or len(head) < 2:
        raise ConfigError(f"{f}: header {','.join(head)!r}: expected frequency_hz, then columns such as Y_N or "
                          "Y_N2/Hz (component_unit)")
    comps, kinds = [], set()
    for h in head[1:]:
        comp, _, unit = h.partition("_")
        if unit not in _UNITS:
            raise ConfigError(f"{f}: column {h!r}: unit {unit!r} is not one of {', '.join(_UNITS)} "
                              "(amplitude N or N m, PSD N2/Hz or Nm2/Hz)")
        allowed, psd = _UNITS[unit]
        if comp not in allowed:
            raise ConfigError(f"{f}: column {h!r}: unknown component {comp!r} for unit {unit} "
                              f"(expected {', '.join(allowed)})")
        comps.append(comp)
        kinds.add(psd)
    if len(kinds) > 1:
        raise ConfigError(f"{f}: mixes amplitude and PSD columns; give one kind")
    try:
        data = np.loadtxt(f, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as exc:
        raise ConfigError(f"{f}: not a table of numbers below the header ({exc})") from None
    if data.shape[1] != len(head) or len(data) < 1:
        raise ConfigError(f"{f}: {data.shape[1]} columns of numbers for {len(head)} header names")
    freq = data[:, 0]
    if np.any(np.diff(freq) <= 0) or freq[0] <= 0:
        raise ConfigError(f"{f}: frequency_hz must increase from above 0 Hz")
    if band is not None and (freq[0] < band[0] - 1e-9 or freq[-1] > band[1] + 1e-9):
        raise ConfigError(f"{f}: the spectrum {freq[0]:g}-{freq[-1]:g} Hz lies outside the job's band "
                          f"{band[0]:g}-{band[1]:g} Hz ([band] f_min, f_max)")
    if np.any(data[:, 1:] < 0):
        raise ConfigError(f"{f}: spectrum values must be >= 0")
    return Excitation(name, "broadband", at, freq=freq, spectrum=dict(zip(comps, data[:, 1:].T, strict=True)),
                      psd=kinds.pop(), **_law(t, where))
