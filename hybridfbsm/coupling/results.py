"""Results of a coupling and of a connector sweep."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..dofs import Dof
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
    sets : tuple of FRF
        The FRFs of the further input sets of the call (``input_sets``).
    """

    frf: FRF
    cond: np.ndarray | None
    warnings: list
    connectors: list
    sets: tuple = ()

    def select(self, outputs, inputs) -> FRF | None:
        """The coupled FRF at ``outputs`` x ``inputs`` from this result (same kind), or None when it lacks them.

        Taken from the input set whose inputs are exactly ``inputs`` (any
        order or sign) when there is one, so it equals a coupling of
        those inputs alone to the last bit; else from the first set
        holding them.

        Parameters
        ----------
        outputs, inputs : iterable of Dof or str
            Response and excitation DOFs (global labels, e.g. ``"hull/1005:+Y"``).
        """
        return pick((self.frf, *self.sets), outputs, inputs)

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


def pick(frfs, outputs, inputs) -> FRF | None:
    """From ``frfs`` (FRFs of one system and grid), the values at ``outputs`` x ``inputs``; None when none holds them.

    An FRF whose inputs are exactly ``inputs`` (as coordinates) is taken
    first: its columns were solved together, as a coupling of them alone.
    """
    want = {Dof.parse(d).key for d in inputs}
    holding = [f for f in frfs if all(f.outputs.contains(d) for d in outputs)
               and all(f.inputs.contains(d) for d in inputs)]
    exact = [f for f in holding if {d.key for d in f.inputs} == want]
    best = (exact or holding or [None])[0]
    return None if best is None else best.sel(list(outputs), list(inputs))
