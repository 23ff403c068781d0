"""Results of a coupling and of a connector sweep."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..frf import FRF


@dataclass(frozen=True, eq=False)
class CoupledResult:
    """Result of :meth:`Assembly.couple`.

    Attributes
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

    Attributes
    ----------
    values : list
        The swept values, in order.
    frfs : list of FRF
        Coupled FRFs per value (kind as asked).
    connector : list of str
    parameter : str
    condition : dict
        Index into ``values`` -> (n_f,) interface condition number per line,
        for the values asked for (``condition_at`` of the sweep).
    condition_warnings : dict
        Index into ``values`` -> list of the warning texts at that value.
    """

    values: list
    frfs: list
    connector: list
    parameter: str
    condition: dict = field(default_factory=dict)
    condition_warnings: dict = field(default_factory=dict)

    @property
    def freq(self) -> np.ndarray:
        """Frequency lines (Hz)."""
        return self.frfs[0].freq
