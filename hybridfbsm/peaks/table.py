"""The peak table and the numerical constants shared by the peak modules."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..errors import PeakError

if TYPE_CHECKING:
    import pandas as pd

_TINY = 1e-300
_DB = 20.0 / np.log(10.0)  # dB per neper
#: median |second difference| / std for real and complex Gaussian noise
_MED_REAL = 0.6744897501960817 * np.sqrt(6.0)
_MED_COMPLEX = np.sqrt(6.0 * np.log(2.0))


# ---------------------------------------------------------------------------
# result table
# ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class PeakTable:
    """Peaks found in one signal, sorted by frequency.

    Parameters
    ----------
    frequency_hz : (n,) float array
        Peak (or, after a fit, undamped natural) frequency in Hz.
    damping : (n,) float array
        Viscous damping ratio (fraction of critical, not percent); NaN when
        no estimate was possible.
    amplitude : (n,) float array
        Interpolated value of ``|h|`` at the peak, in the units of the signal.
    line : (n,) int array
        Index of the frequency line nearest the peak (into the ``freq``
        passed to :func:`find_peaks`).
    snr : (n,) float array
        Significance: the smaller of the linear and the dB prominence, each
        in noise standard deviations (peaks need ``snr >= prominence``).
    method : (n,) str array
        ``"fit"`` or ``"halfpower"``: how frequency and damping were found.
    """

    frequency_hz: np.ndarray
    damping: np.ndarray
    amplitude: np.ndarray
    line: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    snr: np.ndarray = field(default_factory=lambda: np.zeros(0))
    method: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype="<U9"))

    def __post_init__(self):
        n = len(np.atleast_1d(self.frequency_hz))
        defaults = {"line": np.full(n, -1), "snr": np.full(n, np.nan), "method": np.full(n, "", dtype="<U9")}
        for name, kind in (("frequency_hz", float), ("damping", float), ("amplitude", float),
                           ("line", int), ("snr", float), ("method", str)):
            val = np.atleast_1d(np.asarray(getattr(self, name)))
            if len(val) == 0 and n > 0 and name in defaults:
                val = defaults[name]
            val = val.astype(kind if kind is not str else "<U9")
            if val.shape != (n,):
                raise PeakError(f"PeakTable field {name} has shape {val.shape}, expected ({n},)")
            object.__setattr__(self, name, val)

    def __len__(self) -> int:
        return len(self.frequency_hz)

    def __repr__(self):
        shown = ", ".join(f"{f:.4g} Hz" for f in self.frequency_hz[:6])
        more = ", ..." if len(self) > 6 else ""
        return f"PeakTable({len(self)} peaks: {shown}{more})"

    def to_frame(self) -> pd.DataFrame:
        """The table as a DataFrame with one row per peak."""
        import pandas as pd

        return pd.DataFrame({"frequency_hz": self.frequency_hz, "damping": self.damping,
                             "amplitude": self.amplitude, "line": self.line, "snr": self.snr,
                             "method": self.method})

    def take(self, index) -> PeakTable:
        """Sub-table of the rows ``index`` (int array or boolean mask).

        Parameters
        ----------
        index : int array or boolean mask
            Rows to keep.
        """
        return PeakTable(*(getattr(self, n)[index] for n in _FIELDS))

    @staticmethod
    def empty() -> PeakTable:
        """A table of no peaks."""
        return PeakTable(np.zeros(0), np.zeros(0), np.zeros(0))


_FIELDS = ("frequency_hz", "damping", "amplitude", "line", "snr", "method")


def _concat(tables: list[PeakTable]) -> PeakTable:
    if not tables:
        return PeakTable.empty()
    return PeakTable(*(np.concatenate([getattr(t, n) for t in tables]) for n in _FIELDS))

