"""Bearing identification: bearing stiffnesses (and loss factors) estimated from the assembly test.

A job's ``[[identify]]`` tables (:mod:`.spec`) name the bearing directions.
The coupled FRFs for any stiffness come from a low-rank update of the
nominal coupling (:mod:`.update`), with analytic derivatives; the
coherence-weighted log-FRF misfit (:mod:`.fit`) is minimised by
Gauss-Newton / trust region, and each direction gets a 95 % interval or a
verdict that the test cannot see it (:mod:`.estimate`,
:mod:`.result`). See ``docs/bearing_id.md``.
"""
from __future__ import annotations

from .estimate import ConvergenceWarning, identify_bearings
from .fit import Misfit, sandwich_covariance, weights
from .instrument import InstrumentBootstrap, Tolerances
from .result import BandFit, Estimate, IdentifyResult
from .spec import IdentifySpec, Parameter, parse_identify
from .update import ReducedModel, reduced_model

__all__ = ["identify_bearings", "parse_identify", "IdentifySpec", "Parameter",
           "IdentifyResult", "BandFit", "Estimate", "ReducedModel", "reduced_model", "Misfit", "weights",
           "sandwich_covariance", "ConvergenceWarning", "InstrumentBootstrap", "Tolerances"]

#: names that moved to the job's stage adapter (this package imports no job code)
_MOVED = {"identify": "hybridfbsm.pipeline.stages.identify", "identify_job": "hybridfbsm.pipeline.stages.identify",
          "_instrument": "hybridfbsm.pipeline.stages.identify", "_shaft_scaled": "hybridfbsm.pipeline.stages.identify"}


def __getattr__(name):
    if name in _MOVED:
        raise AttributeError(f"hybridfbsm.bearing_id.{name} moved to {_MOVED[name]}.{name} (the job stage adapter; "
                             "see CHANGELOG.md)")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
