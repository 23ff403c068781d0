"""Reading FE model configurations (TOML) with errors that name the file and key.

Shared by :mod:`hybridfbsm.shaftline` and :mod:`hybridfbsm.hull`:
:func:`read_toml` loads a file, :class:`ConfigReader` gives typed access to
its values and :func:`damping_from` turns a ``[damping]`` table into a
:class:`~hybridfbsm.fe.model.Damping`.
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from .model import Damping

DAMPING_KINDS = ("none", "modal", "rayleigh", "hysteretic")


def read_toml(path: str | Path) -> dict:
    """Parse a TOML file; a missing or malformed file is a :class:`ConfigError` naming it."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{path}: configuration file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None


class ConfigReader:
    """Typed access to a config dict with messages that name the file and key.

    Parameters
    ----------
    data : dict
        The parsed configuration.
    source : str
        The file it came from (or a placeholder such as ``"<config>"``).
    """

    def __init__(self, data: dict, source: str):
        self.data, self.source = data, source

    def err(self, key: str, msg: str) -> ConfigError:
        """A :class:`ConfigError` ``"<source>: key '<key>': <msg>"``."""
        return ConfigError(f"{self.source}: key '{key}': {msg}")

    def get(self, key: str, default: Any = ..., kind=float, table: dict | None = None, prefix: str = ""):
        """Value of ``key`` in ``table`` (default: the top level), checked against ``kind``.

        ``kind`` is ``float``, ``int``, ``str``, ``"vec3"`` (3 numbers, returned
        as an array) or anything else (returned unchecked). ``prefix`` is the
        dotted path of ``table`` used in messages; ``default=...`` makes the
        key required.
        """
        t = self.data if table is None else table
        full = f"{prefix}{key}"
        if key not in t:
            if default is ...:
                raise self.err(full, "is required but missing")
            return default
        v = t[key]
        if kind is float:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise self.err(full, f"must be a number, got {v!r}")
            return float(v)
        if kind is int:
            if isinstance(v, bool) or not isinstance(v, int):
                raise self.err(full, f"must be an integer, got {v!r}")
            return v
        if kind is str:
            if not isinstance(v, str):
                raise self.err(full, f"must be a string, got {v!r}")
            return v
        if kind == "vec3":
            if not (isinstance(v, list) and len(v) == 3 and all(isinstance(x, (int, float)) for x in v)):
                raise self.err(full, f"must be a list of 3 numbers, got {v!r}")
            return np.asarray(v, float)
        return v

    def positive(self, key, table=None, prefix="", default=..., allow_zero=False):
        """A number that must be > 0 (>= 0 with ``allow_zero``)."""
        v = self.get(key, default, float, table, prefix)
        if v is not None and (v < 0 or (v == 0 and not allow_zero)):
            raise self.err(f"{prefix}{key}", f"must be {'>= 0' if allow_zero else '> 0'}, got {v!r}")
        return v


def damping_from(c: ConfigReader, kind: str = "none", ratio: float = 0.0) -> Damping:
    """:class:`Damping` from the ``[damping]`` table; ``kind`` and ``ratio`` are its defaults.

    Keys: ``kind``, ``ratio`` (one value or a list, one per mode), ``alpha``
    (1/s), ``beta`` (s), ``eta``.
    """
    d = c.data.get("damping", {})
    kind = c.get("kind", kind, str, d, "damping.")
    if kind not in DAMPING_KINDS:
        raise c.err("damping.kind", f"must be {', '.join(DAMPING_KINDS[:-1])} or {DAMPING_KINDS[-1]}; "
                    f"got {kind!r}")
    r = d.get("ratio", ratio)
    if isinstance(r, list):
        if not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in r):
            raise c.err("damping.ratio", f"must be a number or a list of numbers, got {r!r}")
        r = tuple(float(x) for x in r)
    else:
        r = c.get("ratio", ratio, float, d, "damping.")
    try:
        return Damping(kind=kind, ratio=r, alpha=c.get("alpha", 0.0, float, d, "damping."),
                       beta=c.get("beta", 0.0, float, d, "damping."), eta=c.get("eta", 0.0, float, d, "damping."))
    except ConfigError as exc:
        raise ConfigError(f"{c.source}: [damping]: {exc}") from None
