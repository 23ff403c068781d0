"""Model-form term of the identification intervals: a stated tolerance of the shaft model.

The residuals show the scatter of the test about the fitted model, and the
instrument term (:mod:`.instrument`) the stated errors of the sensors and
hits. Neither shows that the shaft model itself is off: a shaft whose
frequencies are 1 % high biases every bearing estimate the same way at every
line (the bearings absorb it), and the fit is just as good. The term here
propagates a stated tolerance of the shaft model like the instrument term:

- the shaft's frequencies are scaled by ``c = 1 +- sigma`` (``sigma``: the
  shaft model's relative frequency standard deviation, ``[[identify]]
  shaft_tolerance``). For a model whose stiffness is scaled by ``c^2`` the
  receptance is ``Y(f / c) / c^2`` (mass and modal damping unchanged);
- the low-rank model is formed again for each, and the Gauss-Newton step
  ``a_+- = -(J^T J)^-1 J^T r_+-`` of its residuals at the estimate is the
  error the scaled shaft would cause;
- the term is ``a a^T`` with ``a = (a_+ - a_-) / 2`` (first order, central).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .fit import weighted_log_ratio
from .update import reduced_model

__all__ = ["ShaftTolerance", "scaled_shaft_assembly"]


@dataclass
class ShaftTolerance:
    """A stated relative frequency tolerance of the shaft model, with the assembly for a scaled shaft.

    Parameters
    ----------
    sigma : float
        Standard deviation of the shaft model's frequencies, relative (0.01 = 1 %).
    scaled : callable
        ``scaled(c)`` -> the Assembly with the shaft's frequencies scaled by ``c``
        (e.g. :func:`scaled_shaft_assembly`).
    rows, outputs, inputs
        As given to :func:`.update.reduced_model` for the fit.
    """

    sigma: float
    scaled: Callable
    rows: dict
    outputs: list
    inputs: list

    def covariance(self, misfit, p: np.ndarray, active: list) -> np.ndarray:
        """The term (n_active, n_active) at the estimate ``p`` (zeros when ``sigma`` is 0)."""
        if not active or self.sigma <= 0:
            return np.zeros((len(active), len(active)))
        _, J = misfit.evaluate(p)
        Ja = J[:, active]
        step = np.linalg.pinv(Ja.T @ Ja) @ Ja.T
        d, _ = misfit.impedance(p)
        moves = []
        for c in (1.0 + self.sigma, 1.0 - self.sigma):
            model, _ = reduced_model(self.scaled(c), self.rows, self.outputs, self.inputs, freq=misfit.model.freq)
            with np.errstate(divide="ignore", invalid="ignore"):
                r = weighted_log_ratio(model.points(*misfit.points)(d) / misfit.test_kept, misfit.w)
            moves.append(-step @ np.where(np.isfinite(r), r, 0.0))
        a = 0.5 * (moves[0] - moves[1])
        return np.outer(a, a)


def scaled_shaft_assembly(assembly, shaft_frf_at: Callable, name: str = "shaft") -> Callable:
    """``scaled(c)`` for :class:`ShaftTolerance`: ``assembly`` with substructure ``name`` as ``Y(f / c) / c^2``.

    Parameters
    ----------
    assembly : hybridfbsm.coupling.Assembly
    shaft_frf_at : callable
        ``shaft_frf_at(freq)`` -> the shaft's receptance FRF (same DOFs as the
        assembly's shaft substructure) at the frequencies ``freq`` (Hz).
    name : str
        The shaft substructure's name.
    """
    from ..coupling import Assembly, Substructure
    from ..frf import FRF

    base = assembly.subs[name]

    def scaled(c: float):
        freq = base.freq
        y = shaft_frf_at(freq / c)
        frf = FRF(freq, y.data / c ** 2, y.outputs, y.inputs, "receptance")
        subs = [Substructure(name, frf, frame=base.frame) if s.name == name else s for s in assembly.subs.values()]
        return Assembly(subs, list(assembly.connectors))

    return scaled
