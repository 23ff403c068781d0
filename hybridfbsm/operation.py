"""The job's ``[operation]`` table: the speed range (shared by the interference diagram and the operating response).

``speed_rpm = [LO, HI]`` with ``n_speeds`` (evenly spaced, both ends in) or an
explicit ``speeds_rpm = [...]`` list. The operating response (docs/operating.md)
adds ``outputs``, ``level`` and ``scheduler``/``workers``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ConfigError

#: default number of speeds of ``speed_rpm = [LO, HI]``
N_SPEEDS = 50
#: default separation margin of a critical speed from the service range (fraction of the speed)
MARGIN = 0.15
#: level references (ISO 1683): acceleration 1e-6 m/s^2, velocity 1e-9 m/s
LEVEL_REFERENCE = {"acceleration": 1e-6, "velocity": 1e-9}


@dataclass(frozen=True)
class OperationSettings:
    """Speeds of the job (rpm) and the settings of the operating response.

    Parameters
    ----------
    speeds_rpm : tuple of float
        Increasing, >= 0.
    margin : float
        Separation margin of critical speeds, fraction of the speed (default 0.15).
    outputs : tuple of str
        Extra response DOFs (global labels, e.g. ``"hull/1005:+Z"``) besides the test's outputs.
    level : {"acceleration", "velocity"}
        Level of the responses, dB re 1e-6 m/s^2 or re 1e-9 m/s (ISO 1683), of the RMS value.
    scheduler : str or None
        Dask scheduler address for long sweeps (the key the Monte Carlo uses); None: this process.
    chunk : int
        Speeds per task on the Dask engine.
    """

    speeds_rpm: tuple
    margin: float = MARGIN
    outputs: tuple = ()
    level: str = "acceleration"
    scheduler: str | None = None
    chunk: int = 25

    @property
    def reference(self) -> float:
        """The level reference (m/s^2 or m/s)."""
        return LEVEL_REFERENCE[self.level]


_KEYS = {"speed_rpm", "n_speeds", "speeds_rpm", "margin", "outputs", "level", "scheduler", "chunk"}


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and bool(np.isfinite(x))


def parse_operation(table: dict, path) -> OperationSettings:
    """The ``[operation]`` table of job ``path``; a ConfigError names the file and key."""
    where = f"{path}: [operation]"
    unknown = set(table) - _KEYS
    if unknown:
        raise ConfigError(f"{where}: unknown keys {sorted(unknown)}; expected {sorted(_KEYS)} (see docs/operating.md)")
    if ("speed_rpm" in table) == ("speeds_rpm" in table):
        raise ConfigError(f"{where}: give speed_rpm = [LO, HI] (with n_speeds) or speeds_rpm = [...], "
                          + ("not both" if "speed_rpm" in table else "one of them"))
    if "speed_rpm" in table:
        rng = table["speed_rpm"]
        if not (isinstance(rng, list) and len(rng) == 2 and all(_number(v) for v in rng)):
            raise ConfigError(f"{where}: speed_rpm = {rng!r}: expected [LO, HI] in rpm")
        lo, hi = (float(v) for v in rng)
        if lo < 0 or hi <= lo:
            raise ConfigError(f"{where}: speed_rpm = {rng!r}: expected 0 <= LO < HI (rpm)")
        n = table.get("n_speeds", N_SPEEDS)
        if not isinstance(n, int) or isinstance(n, bool) or n < 2:
            raise ConfigError(f"{where}: n_speeds = {n!r}: expected an integer >= 2")
        speeds = tuple(float(v) for v in np.linspace(lo, hi, n))
    else:
        if "n_speeds" in table:
            raise ConfigError(f"{where}: n_speeds goes with speed_rpm = [LO, HI], not with speeds_rpm")
        vals = table["speeds_rpm"]
        if not (isinstance(vals, list) and vals and all(_number(v) for v in vals)):
            raise ConfigError(f"{where}: speeds_rpm = {vals!r}: expected a non-empty array of speeds (rpm)")
        speeds = tuple(float(v) for v in vals)
        if min(speeds) < 0 or np.any(np.diff(speeds) <= 0):
            raise ConfigError(f"{where}: speeds_rpm = {vals!r}: expected increasing speeds >= 0 (rpm)")
    margin = table.get("margin", MARGIN)
    if not _number(margin) or not 0 <= margin < 1:
        raise ConfigError(f"{where}: margin = {margin!r}: expected a fraction of the speed, 0 <= margin < 1")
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
        raise ConfigError(f"{where}: chunk = {chunk!r}: expected an integer >= 1 (speeds per Dask task)")
    return OperationSettings(speeds, float(margin), tuple(outputs), level, scheduler, chunk)
