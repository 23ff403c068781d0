"""Bearing coefficient tables: oil-film journal bearings against shaft speed, impedances against frequency.

A ``[[bearing]]`` of a shaft configuration may give ``table = "file.csv"``
(relative to the configuration file). The CSV file has a header row and
one row per tabulated point:

* first column ``speed_rpm`` (a journal bearing's coefficients at each
  shaft speed) or ``freq_hz`` (a frequency-dependent impedance);
* further columns ``k_ab`` (N/m) and ``c_ab`` (N s/m) with ``a``, ``b``
  among ``x``, ``y``, ``z``: the entry ``(a, b)`` of the bearing's stiffness
  and damping at its spring point. An oil-film journal bearing gives the
  eight ``k_yy k_yz k_zy k_zz c_yy c_yz c_zy c_zz``; they need not be
  symmetric (the cross-coupled oil-film stiffness ``k_yz != k_zy`` is the
  rule, not an error). Every value must be a finite number, and a direct
  damping (``c_yy``, ``c_zz``, ...) must be >= 0. A direct stiffness is not
  checked: a lightly loaded oil film can have a negative one.

Interpolation is linear, in speed (at the job's ``[shaft] speed_rpm``) or in
frequency (on the coupling grid), between the two bracketing rows; a speed
or band outside the table is refused, never extrapolated. Why not splines:
bearing codes tabulate a few speeds, and a cubic spline through sparse
points overshoots between them, which can turn a positive direct damping
negative or double a cross-coupled term; linear interpolation stays within
the two tabulated values, is exact at the tabulated points, and its error
is bounded by the spacing of the table, which the user controls.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError, FormatError, GridError
from .config import MAX_STIFFNESS

_COEF = re.compile(r"^([kc])_([xyz])([xyz])$")
_AX = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True, eq=False)
class BearingTable:
    """Coefficients of one bearing tabulated against speed or frequency.

    Attributes
    ----------
    path : Path
    bearing : str
    axis : {"speed_rpm", "freq_hz"}
    points : (n,) array
        Tabulated speeds (rpm) or frequencies (Hz), increasing.
    K, C : (n, 6, 6) arrays
        Stiffness (N/m) and damping (N s/m) entries given by the file (others 0).
    given : (2, 6, 6) bool array
        Entries of K (``given[0]``) and C (``given[1]``) the file gives; they
        replace the configuration's own values.
    """

    path: Path
    bearing: str
    axis: str
    points: np.ndarray
    K: np.ndarray
    C: np.ndarray
    given: np.ndarray

    def _where(self) -> str:
        return f"{self.path}: bearing {self.bearing!r}"

    def at_speed(self, speed_rpm) -> tuple[np.ndarray, np.ndarray]:
        """K and C (6, 6) at a shaft speed (rpm), linear between the bracketing rows."""
        if self.axis != "speed_rpm":
            raise ConfigError(f"{self._where()}: the table is against frequency (freq_hz), not speed")
        if speed_rpm is None:
            raise ConfigError(f"{self._where()}: the table is against shaft speed; give the speed "
                              "(--speed-rpm of `modes` and `frf`, [shaft] speed_rpm in the job, speed_rpm= in the API)")
        s = float(speed_rpm)
        lo, hi = self.points[0], self.points[-1]
        if not (lo - 1e-9 <= s <= hi + 1e-9):
            raise ConfigError(f"{self._where()}: speed {s:g} rpm lies outside the table's {lo:g}-{hi:g} rpm "
                              "(no extrapolation)")
        return self._interp(np.array([s]))

    def at_freq(self, freq) -> tuple[np.ndarray, np.ndarray]:
        """K and C (n_f, 6, 6) on a frequency grid (Hz), linear between rows; refuses lines outside the table."""
        f = np.atleast_1d(np.asarray(freq, float))
        lo, hi = self.points[0], self.points[-1]
        if f.min() < lo - 1e-9 or f.max() > hi + 1e-9:
            raise GridError(f"{self._where()}: the table's {lo:g}-{hi:g} Hz do not cover the band "
                            f"{f.min():g}-{f.max():g} Hz")
        K, C = self._interp(f)
        return K, C

    def _interp(self, x: np.ndarray):
        if len(self.points) == 1:
            K, C = np.repeat(self.K, len(x), 0), np.repeat(self.C, len(x), 0)
        else:
            flat = [np.stack([np.interp(x, self.points, a[:, i, j]) for i in range(6) for j in range(6)], -1)
                    for a in (self.K, self.C)]
            K, C = (v.reshape(len(x), 6, 6) for v in flat)
        return (K[0], C[0]) if self.axis == "speed_rpm" else (K, C)

    def merged(self, K0: np.ndarray, C0: np.ndarray, K: np.ndarray, C: np.ndarray):
        """``K0``, ``C0`` (6, 6) with the entries the table gives replaced by ``K``, ``C`` (..., 6, 6)."""
        K1 = np.where(self.given[0], K, K0).astype(complex)
        C1 = np.where(self.given[1], C, C0).real
        return K1, C1


def read_table(path, bearing: str) -> BearingTable:
    """Read a bearing coefficient table (CSV, see the module docstring).

    Raises
    ------
    FormatError
        Unknown columns, non-numbers, or a first column that is not increasing;
        the message names the file, bearing and column or row.
    """
    path = Path(path)
    where = f"{path}: bearing {bearing!r}"
    if not path.is_file():
        raise ConfigError(f"{where}: the table file " + ("is a folder" if path.is_dir() else "does not exist"))
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise FormatError(f"{where}: not UTF-8 text (byte {exc.start}: {exc.object[exc.start:exc.start + 1]!r}); "
                          "save the table as UTF-8") from None
    lines = [ln.split("#", 1)[0].strip() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln]
    if len(lines) < 2:
        raise FormatError(f"{where}: a header row and at least one data row are needed")
    head = [h.strip().lower() for h in lines[0].split(",")]
    if head[0] not in ("speed_rpm", "freq_hz"):
        raise FormatError(f"{where}: the first column must be 'speed_rpm' or 'freq_hz', got {head[0]!r}")
    cells = []
    for name in head[1:]:
        m = _COEF.match(name)
        if not m:
            raise FormatError(f"{where}: unknown column {name!r}; expected k_ab or c_ab with a, b in x, y, z "
                              "(e.g. k_yz)")
        cells.append((m[1], _AX[m[2]], _AX[m[3]]))
    if len(set(cells)) < len(cells):
        raise FormatError(f"{where}: a coefficient column appears twice")
    try:
        rows = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    except ValueError:
        raise FormatError(f"{where}: every value must be a number") from None
    if rows.ndim != 2 or rows.shape[1] != len(head):
        raise FormatError(f"{where}: every row must have {len(head)} values (the header's columns)")
    bad = np.argwhere(~np.isfinite(rows))
    if len(bad):
        r, col = bad[0]
        raise FormatError(f"{where}: data row {r + 1} column {head[col]!r} is {float(rows[r, col])}; every value must "
                          "be a finite number")
    for col, (what, i, j) in enumerate(cells, start=1):
        if what == "c" and i == j and np.any(rows[:, col] < 0):
            r = int(np.argmax(rows[:, col] < 0))
            raise FormatError(f"{where}: data row {r + 1} column {head[col]!r} is {rows[r, col]:g}; a direct damping "
                              "coefficient must be >= 0 (a passive film dissipates energy)")
    for col, (what, _, _) in enumerate(cells, start=1):
        if what == "k" and np.any(np.abs(rows[:, col]) > MAX_STIFFNESS):
            r = int(np.argmax(np.abs(rows[:, col]) > MAX_STIFFNESS))
            raise FormatError(f"{where}: data row {r + 1} column {head[col]!r} is {rows[r, col]:g}, above "
                              f"{MAX_STIFFNESS:g} N/m in size: larger values lose the model's precision and rigid "
                              "directions are not supported")
    x = rows[:, 0]
    if np.any(np.diff(x) <= 0) or np.any(x < 0):
        raise FormatError(f"{where}: the {head[0]} column must be >= 0 and strictly increasing")
    K, C = np.zeros((len(x), 6, 6)), np.zeros((len(x), 6, 6))
    given = np.zeros((2, 6, 6), bool)
    for col, (what, i, j) in enumerate(cells, start=1):
        (K if what == "k" else C)[:, i, j] = rows[:, col]
        given[int(what == "c"), i, j] = True
    return BearingTable(path, bearing, head[0], x, K, C, given)
