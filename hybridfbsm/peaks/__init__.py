"""Peak picking on FRFs and mode indicator functions.

Two layers. The ndarray functions do the maths:

* :func:`find_peaks` finds resonance peaks of one FRF (complex 1-D) or of a
  real, non-negative indicator, with sub-line frequency, a damping ratio and
  a significance measured against a robust noise estimate;
* :func:`sum_indicator` and :func:`cmif` turn an FRF matrix into indicators;
* :func:`operating_shapes` picks quadrature deflection shapes at peaks;
* :func:`noise_level` is the robust noise estimate used by the peak test.

:func:`pick_peaks` and :func:`pick_shapes` are thin wrappers that take an
:class:`~hybridfbsm.frf.FRF`.

How a peak is accepted
----------------------
The magnitude is smoothed over ``smooth`` lines (a moving average, to damp
one-line noise spikes) and every local maximum is a candidate. A candidate is
kept when its topographic prominence is at least ``prominence`` times the
local noise, measured twice: in linear units against the noise standard
deviation of ``|h|`` (this rejects ripples of additive noise in valleys) and
in dB against the noise of ``20 log10 |h|`` (this rejects ripples of
multiplicative noise on high peaks). Both noise levels are rolling medians of
second differences over ``noise_window`` lines, so peaks and their
curvature do not bias them. With pure white noise on a flat baseline of a
few thousand lines, the largest ripple reaches about 4.5 noise deviations
after the default 3-line smoothing, so the default threshold of 6 invents no
peak from noise while a resonance that stands 6 deviations clear is kept.

How a peak is refined
---------------------
``refine="halfpower"``: the frequency and amplitude of the maximum come from
a parabola through the log magnitude of the three lines around it; the
damping ratio from the half-power (-3 dB) points, linearly interpolated in
dB, ``zeta = (f2 - f1) / (f2 + f1)``; when one side of the peak never falls
to -3 dB (a close neighbour), the other side alone gives
``zeta = |f_side - f_peak| / f_peak``.

``refine="fit"`` (the default for complex FRFs): a rational fraction
polynomial is fitted by least squares (Sanathanan-Koerner iterations) to the
lines within 3 half-power bandwidths of the peak, with one pole pair for the
peak and for each detected neighbour within 4 bandwidths, so close modes do
not bias each other, plus one spare pair when that lowers the BIC and the
spare pole stands apart from every peak (a mode too weak to show its own
peak). With several channels (:func:`pick_peaks`) the poles are common to
all of them. Poles are shared out among the peaks one-to-one; a pole is
plausible for a peak within 1.5 half-bandwidths of it and with a bandwidth
within a factor 3 of the measured one. The undamped natural frequency
``|lambda| / 2 pi`` and ``zeta = -Re(lambda) / |lambda|`` are reported. A
peak that gets no plausible pole is no resonance (or lies too deep in the
noise) and is dropped, unless ``confirm=False`` keeps it with its
half-power values (column ``method``).

The package is split by task: :mod:`.table` (:class:`PeakTable`),
:mod:`.indicators` (indicators and noise), :mod:`.picking` (search, wrappers,
shapes), :mod:`.refine` (half-power and local fit), :mod:`.tracking`
(:func:`track_peaks` over a sweep). Import from ``hybridfbsm.peaks``.
"""
from .indicators import cmif, noise_level, sum_indicator
from .picking import find_peaks, operating_shapes, pick_peaks, pick_shapes
from .table import PeakError, PeakTable
from .tracking import track_peaks

__all__ = ["PeakError", "PeakTable", "cmif", "find_peaks", "noise_level", "operating_shapes", "pick_peaks",
           "pick_shapes", "sum_indicator", "track_peaks"]
