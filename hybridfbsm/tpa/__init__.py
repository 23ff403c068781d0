"""Transfer path analysis by matrix inversion: operational forces at the bearing seats, path contributions.

* :mod:`.inversion`: ``F = H^+ a`` per line in one batched SVD, truncated SVD or Tikhonov with GCV,
  L-curve or a fixed parameter, condition number and over-determination ratio, first-order variance;
* :mod:`.paths`: contributions ``H_target,row F_row``, synthesis against the measured targets,
  indicator prediction, band-RMS force errors, the least-squares source fit of the forward cross-check.

Pure numerics on arrays (lines first): no job, file or plotting code. See ``docs/tpa.md``.
"""
from .inversion import MAX_CONDITION, METHODS, MIN_RATIO, RULES, Inversion, invert, invert_loop
from .paths import Contributions, band_rms, contributions, fit_sources, force_error

__all__ = ["Inversion", "invert", "invert_loop", "METHODS", "RULES", "MIN_RATIO", "MAX_CONDITION",
           "Contributions", "contributions", "band_rms", "force_error", "fit_sources"]
