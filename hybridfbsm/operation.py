"""The job's ``[operation]`` table: the speeds the shaft line runs at, and the separation margin.

::

    [operation]
    speed_rpm = [0.0, 300.0]     # a range, with n_speeds (default 11) ...
    n_speeds = 16
    # speeds_rpm = [60, 90, 120] # ... or an explicit list (not both)
    service_rpm = [60.0, 200.0]  # the service range the critical speeds must keep clear of (default: the speeds)
    margin = 0.15                # separation margin, a fraction (default 0.15: +-15 %)
    orders = [1, 5, 10]          # engine orders (default 1, Z and 2Z, Z = propeller blades)
    level = "acceleration"       # operating response (docs/operating.md): level, outputs, scheduler, chunk
    diagram = true               # the interference diagram (default true; it identifies modes at every speed)

Read by :func:`parse_operation` into :class:`OperationSettings` (used by the
interference diagram, :mod:`hybridfbsm.pipeline.stages.campbell`, and by the
operating response, whose own keys are :data:`RESPONSE_KEYS`). Docs: docs/job.md,
docs/shaft_model.md, docs/operating.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import ConfigError

#: default separation margin between a critical speed and the service range (fraction; docs/shaft_model.md)
DEFAULT_MARGIN = 0.15
DEFAULT_N_SPEEDS = 11
KEYS = ("speed_rpm", "n_speeds", "speeds_rpm", "service_rpm", "margin", "orders", "note", "diagram")
#: keys of the operating response (read by :func:`hybridfbsm.pipeline.stages.operate.parse_settings`)
RESPONSE_KEYS = ("outputs", "level", "scheduler", "chunk")


@dataclass(frozen=True)
class OperationSettings:
    """Speeds and margins of ``[operation]``.

    Attributes
    ----------
    speeds_rpm : tuple of float
        Shaft speeds (rpm), increasing, each >= 0; one speed (a service speed) is allowed.
    margin : float
        Separation margin (fraction): a critical speed must lie at least
        ``margin`` below the service range's lower end or above its upper end.
    service_rpm : tuple of float
        ``(lo, hi)`` rpm of the service range.
    orders : tuple of float or None
        Engine orders of the interference diagram (None: 1, Z and 2Z).
    """

    speeds_rpm: tuple[float, ...]
    margin: float = DEFAULT_MARGIN
    service_rpm: tuple[float, float] = (0.0, 0.0)
    orders: tuple[float, ...] | None = None

    def separation(self, speed_rpm: float) -> float:
        """Relative distance of a speed from the service range: ``(lo - s) / lo`` below, ``(s - hi) / hi`` above.

        Negative inside the range (the larger distance to an end, negated).
        """
        lo, hi = self.service_rpm
        s = float(speed_rpm)
        if s < lo:
            return (lo - s) / lo
        if s > hi:
            return (s - hi) / hi if hi > 0 else math.inf
        return -min(s - lo, hi - s) / max(hi, 1e-300)

    def clear(self, speed_rpm: float) -> bool:
        """True when ``speed_rpm`` keeps the margin from the service range."""
        return self.separation(speed_rpm) >= self.margin


def _num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def parse_operation(table: dict | None, path) -> OperationSettings | None:
    """``[operation]`` of the job file ``path`` as :class:`OperationSettings` (None when the table is absent).

    Raises
    ------
    ConfigError
        One line naming the file and the key: unknown keys, a negative or
        reversed range, both ``speed_rpm`` and ``speeds_rpm``, a margin
        outside [0, 1), an order <= 0.
    """
    if table is None:
        return None
    where = f"{path}: [operation]"
    if not isinstance(table, dict):
        raise ConfigError(f"{where} must be a table")
    unknown = sorted(set(table) - set(KEYS) - set(RESPONSE_KEYS))
    if unknown:
        raise ConfigError(f"{where}: unknown keys {unknown}; expected {sorted(KEYS)} (see docs/job.md)")
    if ("speed_rpm" in table) == ("speeds_rpm" in table):
        raise ConfigError(f"{where}: give speed_rpm = [LO, HI] (with n_speeds) or speeds_rpm = [...], "
                          + ("not both" if "speed_rpm" in table else "one of them"))
    if "speed_rpm" in table:
        rng = table["speed_rpm"]
        if not (isinstance(rng, list) and len(rng) == 2 and all(_num(v) for v in rng)):
            raise ConfigError(f"{where}: speed_rpm = {rng!r}: expected [LO, HI], two numbers in rpm")
        lo, hi = float(rng[0]), float(rng[1])
        if lo < 0:
            raise ConfigError(f"{where}: speed_rpm = {rng!r}: speed {lo:g} rpm is negative; speeds are >= 0 rpm")
        if hi == lo:
            raise ConfigError(f"{where}: speed_rpm = {rng!r}: LO = HI; for one speed give speeds_rpm = [{lo:g}]")
        if hi < lo:
            raise ConfigError(f"{where}: speed_rpm = {rng!r}: the range must increase (LO < HI)")
        n = table.get("n_speeds", DEFAULT_N_SPEEDS)
        if n == 1 and not isinstance(n, bool):
            raise ConfigError(f"{where}: n_speeds = 1: a range [LO, HI] needs at least 2 speeds; for one speed give "
                              f"speeds_rpm = [{lo:g}]")
        if isinstance(n, bool) or not isinstance(n, int) or not 2 <= n <= 100_000:
            raise ConfigError(f"{where}: n_speeds = {n!r}: expected an integer from 2 to 100000")
        speeds = tuple(float(x) for x in np.linspace(lo, hi, n))
    else:
        if "n_speeds" in table:
            raise ConfigError(f"{where}: n_speeds goes with speed_rpm = [LO, HI], not with speeds_rpm")
        lst = table["speeds_rpm"]
        if not (isinstance(lst, list) and len(lst) >= 1 and all(_num(v) for v in lst)):
            raise ConfigError(f"{where}: speeds_rpm = {lst!r}: expected a list of one or more speeds in rpm")
        if min(lst) < 0:
            raise ConfigError(f"{where}: speeds_rpm: speed {min(lst):g} rpm is negative; speeds are >= 0 rpm")
        twice = sorted({v for a, v in zip(lst[:-1], lst[1:], strict=True) if v == a})
        if twice:
            raise ConfigError(f"{where}: speeds_rpm = {lst!r}: speed {twice[0]:g} rpm is given twice; each speed "
                              "once, increasing")
        if any(b <= a for a, b in zip(lst[:-1], lst[1:], strict=True)):
            raise ConfigError(f"{where}: speeds_rpm = {lst!r}: the speeds must increase")
        speeds = tuple(float(x) for x in lst)
    margin = table.get("margin", DEFAULT_MARGIN)
    if not (_num(margin) and 0 <= margin < 1):
        raise ConfigError(f"{where}: margin = {margin!r}: expected a fraction in [0, 1) (0.15 = +-15 %)")
    service = table.get("service_rpm", [speeds[0], speeds[-1]])
    if not (isinstance(service, list) and len(service) == 2 and all(_num(v) for v in service)
            and 0 <= service[0] <= service[1]):
        raise ConfigError(f"{where}: service_rpm = {service!r}: expected [LO, HI] rpm with 0 <= LO <= HI")
    orders = table.get("orders")
    if orders is not None:
        if not (isinstance(orders, list) and orders and all(_num(o) and o > 0 for o in orders)):
            raise ConfigError(f"{where}: orders = {orders!r}: expected a list of engine orders > 0 "
                              "(1 = once per revolution)")
        orders = tuple(float(o) for o in orders)
    return OperationSettings(speeds, float(margin), (float(service[0]), float(service[1])), orders)
