"""Variance of measured FRFs: from the coherence and the number of averages, or a noise model.

All variances here are of the complex value, ``E|dH|^2`` (SI units of the
FRF's kind, squared), with the error taken complex circular: its real and
imaginary parts are independent with half the variance each, so the
magnitude and ``|H|`` times the phase each have variance ``E|dH|^2 / 2``.
"""
from __future__ import annotations

import numpy as np

from ..errors import FormatError
from ..frf import FRF

__all__ = ["check_coherence", "coherence_variance", "noise_model_variance", "frf_variance"]


def _where(frf: FRF, dataset: str | None) -> str:
    parts = [p for p in (frf.source, dataset) if p]
    return " / ".join(parts) if parts else "the FRF"


def check_coherence(frf: FRF, dataset: str | None = None) -> np.ndarray:
    """The coherence of ``frf``, checked to be present, finite and in [0, 1].

    Parameters
    ----------
    frf : FRF
        Measured FRF; its ``coherence`` (n_f, n_out, n_in) is checked.
    dataset : str, optional
        Dataset name added to messages (e.g. the job table).

    Returns
    -------
    (n_f, n_out, n_in) float array

    Raises
    ------
    FormatError
        No coherence, or a value outside [0, 1] (the message names the
        file, the channel pair and the frequency).
    """
    where = _where(frf, dataset)
    if frf.coherence is None:
        raise FormatError(f"{where}: no coherence is stored with the FRF, but the variance is asked from the "
                          "coherence; give a noise model (relative, floor) instead or a file with coherence")
    coh = frf.coherence
    bad = ~np.isfinite(coh) | (coh < 0.0) | (coh > 1.0)
    if bad.any():
        k, o, i = (int(x[0]) for x in np.nonzero(bad))
        raise FormatError(f"{where}: coherence {coh[k, o, i]:g} of output {frf.outputs[o].full_label} per input "
                          f"{frf.inputs[i].full_label} at {frf.freq[k]:g} Hz is outside [0, 1]")
    return coh


def coherence_variance(frf: FRF, n_averages: int, *, min_coherence: float = 1e-3,
                       dataset: str | None = None) -> np.ndarray:
    """Random-error variance of an H1 estimate from its coherence.

    ``E|dH|^2 = (1 - g^2) / (n_avg g^2) |H|^2``, i.e. the standard
    (Bendat and Piersol) normalised random error of the magnitude,
    ``sqrt((1 - g^2) / (2 n_avg g^2))``, on each of magnitude and phase.

    Parameters
    ----------
    frf : FRF
        Measured FRF with coherence ``g^2`` (ordinary coherence, in [0, 1]).
    n_averages : int
        Number of (independent) averages of the H1 estimate, >= 1.
    min_coherence : float
        Coherence values below it are raised to it (a coherence of 0 would
        give an unbounded variance).
    dataset : str, optional
        Name added to error messages.

    Returns
    -------
    (n_f, n_out, n_in) float array
        Variance of the complex value, (SI unit of the kind)^2.
    """
    if int(n_averages) != n_averages or n_averages < 1:
        raise FormatError(f"{_where(frf, dataset)}: the number of averages must be an integer >= 1, got {n_averages!r}")
    g2 = np.maximum(check_coherence(frf, dataset), min_coherence)
    return (1.0 - g2) / (n_averages * g2) * np.abs(frf.data) ** 2


def noise_model_variance(frf: FRF, relative: float = 0.0, floor: float = 0.0) -> np.ndarray:
    """Variance from a user noise model: ``E|dH|^2 = (relative |H|)^2 + floor^2``.

    Parameters
    ----------
    frf : FRF
        Measured FRF (SI).
    relative : float
        Standard deviation relative to ``|H|`` (0.02 = 2 %), >= 0.
    floor : float
        Absolute standard deviation in SI units of the FRF's kind, >= 0.

    Returns
    -------
    (n_f, n_out, n_in) float array
    """
    if not (np.isfinite(relative) and np.isfinite(floor)) or relative < 0 or floor < 0:
        raise FormatError(f"{_where(frf, None)}: noise model relative={relative!r}, floor={floor!r}: "
                          "expected finite values >= 0")
    return (relative * np.abs(frf.data)) ** 2 + floor ** 2


def frf_variance(frf: FRF, n_averages: int | None = None, *, relative: float | None = None,
                 floor: float | None = None, dataset: str | None = None) -> np.ndarray:
    """Variance of each measured FRF entry, from the coherence or a noise model.

    Give ``n_averages`` (coherence weighting: the FRF must carry its
    coherence), or ``relative`` and/or ``floor`` (noise model), not both.

    Parameters
    ----------
    frf : FRF
    n_averages : int, optional
        See :func:`coherence_variance`.
    relative, floor : float, optional
        See :func:`noise_model_variance`.
    dataset : str, optional
        Name added to error messages.

    Returns
    -------
    (n_f, n_out, n_in) float array
        ``E|dH|^2`` per entry.
    """
    model = relative is not None or floor is not None
    if (n_averages is None) == (not model):
        raise FormatError(f"{_where(frf, dataset)}: give either n_averages (variance from the coherence) or a "
                          "noise model (relative, floor), not both or neither")
    if n_averages is not None:
        return coherence_variance(frf, n_averages, dataset=dataset)
    return noise_model_variance(frf, relative or 0.0, floor or 0.0)
