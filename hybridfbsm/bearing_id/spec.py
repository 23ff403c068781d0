"""The ``[[identify]]`` tables of a job: which bearing directions to estimate, and how.

Each table names one connected bearing and its directions::

    [[identify]]
    bearing = "stern_bearing"
    directions = ["Y", "Z"]
    range = [1e6, 1e8]             # N/m, optional (default nominal / 10 .. nominal x 10)
    loss_factor = true             # estimate a loss factor per direction (or a number: fix it)

Fit settings (``misfit``, ``bands``, ``min_coherence``, ``max_pair_misfit``,
``n_averages``, ``floor``, ``block_hz``, ``max_iterations``, ``max_ci_ratio``, the
instrument tolerances ``orientation_deg``, ``position_mm``, ``tilt_deg``,
``impact_position_mm``, ``instrument_draws`` and ``instrument_seed``) may be given in
any of the tables; two tables that give different values are an error.
All the tables are estimated together, in one misfit.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError

__all__ = ["Parameter", "IdentifySpec", "SETTINGS", "TOLERANCES", "check_settings", "parse_identify"]

#: fit settings and their defaults (see docs/bearing_id.md)
SETTINGS = {"misfit": "frf", "bands": None, "min_coherence": 0.9, "max_pair_misfit": 0.5, "n_averages": 5,
            "floor": 0.02, "block_hz": 10.0, "max_iterations": 100, "max_ci_ratio": 1.2,
            "orientation_deg": 2.5, "position_mm": 2.0, "tilt_deg": 3.0, "impact_position_mm": 3.0,
            "instrument_draws": 100, "instrument_seed": 0, "shaft_tolerance": 0.01}
#: fewest instrument draws: the covariance's relative scatter is about sqrt(2 / n), 32 % at 20
MIN_DRAWS = 20
#: most instrument draws (each recouples the test's outputs; 10000 already pins the covariance to 1.4 %)
MAX_DRAWS = 10_000
#: the settings that are instrument tolerances (see :class:`.instrument.Tolerances`)
TOLERANCES = ("orientation_deg", "position_mm", "tilt_deg", "impact_position_mm")


@dataclass
class Parameter:
    """One bearing direction to estimate.

    ``nominal`` is the model's stiffness (N/m, real part on the job's
    grid's first line); ``row`` the row number inside the connector;
    ``range`` the allowed stiffness (N/m); ``loss`` True to estimate the
    loss factor, a number to fix it, None to keep the nominal one.
    """

    bearing: str
    direction: str
    row: int
    nominal: float
    range: tuple
    loss: object = None


@dataclass
class IdentifySpec:
    """Every parameter of the job's ``[[identify]]`` tables and the fit settings."""

    parameters: list
    settings: dict = field(default_factory=lambda: dict(SETTINGS))

    @property
    def rows(self) -> dict:
        """Connector name -> its row numbers to free, in parameter order."""
        out: dict = {}
        for p in self.parameters:
            out.setdefault(p.bearing, []).append(p.row)
        return out


def _where(job, k: int) -> str:
    return f"{job.path}: [[identify]] #{k + 1}"


def _settings(job, tables) -> dict:
    out, given = dict(SETTINGS), {}
    for k, t in enumerate(tables):
        for key in SETTINGS:
            if key in t:
                if key in given and given[key][1] != t[key]:
                    raise ConfigError(f"{_where(job, k)}: {key} = {t[key]!r} differs from {given[key][1]!r} in "
                                      f"[[identify]] #{given[key][0] + 1}; the tables are fitted together")
                given[key] = (k, t[key])
                out[key] = t[key]
    def at(key: str) -> str:  # where the value was given: "job.toml: [[identify]] #2: key = value"
        return f"{_where(job, given[key][0]) if key in given else f'{job.path}: [[identify]]'}: {key} = {out[key]!r}"

    if out["misfit"] != "frf":
        raise ConfigError(f"{at('misfit')}: only 'frf' (log-magnitude and phase, coherence-weighted) is available; "
                          "the modal misfit is not implemented")
    bands = out["bands"]

    def finite(v):
        return isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)

    if bands is not None and (not bands or not all(isinstance(b, list) and len(b) == 2 and all(map(finite, b))
                                                   and 0 < b[0] < b[1] for b in bands)):
        raise ConfigError(f"{at('bands')}: expected [[lo, hi], ...] in Hz, lo < hi")
    if not 0 <= out["min_coherence"] < 1:
        raise ConfigError(f"{at('min_coherence')}: expected 0 <= x < 1")
    for key in TOLERANCES:
        v = out[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v <= 30:
            unit = "deg" if key.endswith("deg") else "mm"
            raise ConfigError(f"{at(key)}: expected a tolerance from 0 to 30 ({unit})")
    for key, ok, expected in (("max_pair_misfit", lambda v: v > 0, "a log misfit > 0"),
                              ("n_averages", lambda v: v >= 1 and float(v).is_integer(), "an integer >= 1"),
                              ("floor", lambda v: v >= 0, "a model-form error >= 0 (log units)"),
                              ("block_hz", lambda v: v > 0, "a block width > 0 Hz"),
                              ("max_iterations", lambda v: v >= 1 and float(v).is_integer(), "an integer >= 1"),
                              ("max_ci_ratio", lambda v: v > 1, "an interval factor > 1")):
        if not (finite(out[key]) and ok(out[key])):
            raise ConfigError(f"{at(key)}: expected {expected} (see docs/bearing_id.md)")
    v = out["instrument_draws"]
    if isinstance(v, bool) or not isinstance(v, int) or not (v == 0 or MIN_DRAWS <= v <= MAX_DRAWS):
        raise ConfigError(f"{at('instrument_draws')}: expected 0 (no instrument term in the intervals) or an integer "
                          f">= {MIN_DRAWS} (fewer draws give an unstable covariance) and <= {MAX_DRAWS}")
    v = out["shaft_tolerance"]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v <= 0.1:
        raise ConfigError(f"{at('shaft_tolerance')}: expected the shaft model's relative frequency tolerance, "
                          "0 to 0.1 (0.01 = 1 %; 0 leaves the model-form term out)")
    v = out["instrument_seed"]
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise ConfigError(f"{at('instrument_seed')}: expected an integer >= 0")
    return out


def check_settings(job) -> dict:
    """The fit settings of the job's ``[[identify]]`` tables, checked (a ConfigError names the key)."""
    return _settings(job, job.table("identify", []))


def _range(job, k: int, t: dict, name: str, d: str, nominal: float) -> tuple:
    if "range" not in t:
        return nominal / 10.0, nominal * 10.0
    r = t["range"]
    if len(r) != 2 or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in r) or \
            not 0 < r[0] < r[1]:
        raise ConfigError(f"{_where(job, k)}: range = {r!r}: expected [low, high] stiffnesses in N/m, 0 < low < high")
    if not r[0] <= nominal <= r[1] and not t.get("allow_outside_nominal", False):
        raise ConfigError(f"{_where(job, k)}: range = {r!r} N/m excludes the nominal {nominal:.4g} N/m of {name} "
                          f"{d}; widen it or set allow_outside_nominal = true")
    return float(r[0]), float(r[1])


def parse_identify(job, setup, settings: dict | None = None, tables=None) -> IdentifySpec | None:
    """The job's ``[[identify]]`` tables checked against the connected bearings; None when there are none.

    ``settings``: the fit settings when already parsed (a job's ``settings.identify.fit``); else they
    are read from the tables here. ``tables``: the tables when already parsed (a job's
    ``settings.identify.tables``); else ``job.table("identify")``.

    Raises
    ------
    ConfigError
        An unknown bearing or direction, a direction named twice, a bad
        range, or a range that excludes the nominal stiffness without
        ``allow_outside_nominal = true``.
    """
    tables = job.table("identify", []) if tables is None else tables
    if not tables:
        return None
    settings = dict(settings) if settings is not None else _settings(job, tables)
    cons = {c.name: c for c in setup.connectors}
    params, seen = [], set()
    for k, t in enumerate(tables):
        name = t["bearing"]
        if name not in cons:
            raise ConfigError(f"{_where(job, k)}: bearing {name!r} is not connected; the job connects {sorted(cons)}")
        con, dirs = cons[name], setup.interface_rows[name]
        if not con.is_diagonal or con.rigid:
            raise ConfigError(f"{_where(job, k)}: bearing {name!r} is not a per-direction connector; "
                              "only per-direction stiffnesses can be identified")
        loss = t.get("loss_factor")
        if loss is not None and not isinstance(loss, bool) and not 0 <= loss < 1:
            raise ConfigError(f"{_where(job, k)}: loss_factor = {loss!r}: expected true, false or a number in [0, 1)")
        Kd, _ = con.per_direction(setup.assembly._grid(None, False)[0][:1])
        for d in t["directions"]:
            du = str(d).upper().lstrip("+")
            if du not in dirs:
                raise ConfigError(f"{_where(job, k)}: direction {d!r} is not one of {name!r}'s directions {dirs}")
            if (name, du) in seen:
                raise ConfigError(f"{_where(job, k)}: {name} {du} is named twice in [[identify]]")
            seen.add((name, du))
            row = dirs.index(du)
            nominal = float(Kd[0, row].real)
            if not np.isfinite(nominal) or nominal <= 0:
                raise ConfigError(f"{_where(job, k)}: {name} {du} has stiffness {nominal!r} N/m; a finite "
                                  "positive stiffness is needed to identify a factor on it")
            params.append(Parameter(name, du, row, nominal, _range(job, k, t, name, du, nominal),
                                    None if loss is False else loss))
    return IdentifySpec(params, settings)
