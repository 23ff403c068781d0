"""Results of a coupling and of a connector sweep."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..frf import FRF


@dataclass(frozen=True, eq=False)
class CoupledResult:
    """Result of :meth:`Assembly.couple`.

    Parameters
    ----------
    frf : FRF
        Coupled FRFs in the kind asked for.
    cond : (n_f,) array or None
        Condition number of the (row-equilibrated) interface matrix per line.
    warnings : list of str
        Messages also issued as IllConditionedWarning.
    connectors : list of str
        Connector names in row order of the interface.
    """

    frf: FRF
    cond: np.ndarray | None
    warnings: list
    connectors: list

    @property
    def freq(self) -> np.ndarray:
        """Frequency lines (Hz)."""
        return self.frf.freq

    @property
    def data(self) -> np.ndarray:
        """Coupled FRF values (n_f, n_out, n_in), SI units of the kind asked for."""
        return self.frf.data


@dataclass(frozen=True, eq=False)
class SweepResult:
    """Result of :meth:`Assembly.sweep`.

    Peaks are not picked here: :func:`hybridfbsm.peaks.pick_peaks` on each
    FRF and the job's tracker follow them through the values.

    Parameters
    ----------
    values : list
        The swept values, in order (N/m, N s/m, or a factor for "scale").
    frfs : list of FRF
        Coupled FRFs per value (kind as asked).
    connector : list of str
        Names of the connectors swept.
    parameter : str
        "stiffness", "damping" or "scale".
    """

    values: list
    frfs: list
    connector: list
    parameter: str

    @property
    def freq(self) -> np.ndarray:
        """Frequency lines (Hz)."""
        return self.frfs[0].freq
