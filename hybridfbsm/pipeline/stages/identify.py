"""The identification stage: the ``[[identify]]`` bearing directions estimated from the test.

The stage adapter between the job and :mod:`hybridfbsm.bearing_id` (which knows no job):
:func:`identify` (the stage) and :func:`identify_job` (``hybridfbsm identify``).
"""
from __future__ import annotations

import numpy as np

from ...bearing_id import IdentifyResult, InstrumentBootstrap, Tolerances, identify_bearings, parse_identify
from ...bearing_id.spec import TOLERANCES
from ...errors import ConfigError


def identify(res) -> IdentifyResult | None:
    """The job stage: estimate the ``[[identify]]`` directions from the test (None when the job has none)."""
    ident = res.job.settings.identify
    spec = parse_identify(res.job, res.setup, ident.fit, ident.tables)
    if spec is None:
        return None
    st = res.setup
    freq = res.inputs.test_frf.freq
    for lo, hi in spec.settings["bands"] or []:
        if not np.any((freq >= lo - 1e-9) & (freq <= hi + 1e-9)):
            raise ConfigError(f"{res.job.path}: [[identify]] bands: [{lo:g}, {hi:g}] Hz holds no line of the test "
                              f"data ({freq[0]:g}-{freq[-1]:g} Hz, lines {freq[1] - freq[0]:g} Hz apart); widen it")
    kind = res.job.settings.output.kind
    return identify_bearings(st.assembly, st.test_outputs, st.test_inputs, res.inputs.test_frf, spec, kind,
                             _instrument(res, spec), _shaft_scaled(res))


def _shaft_scaled(res):
    """``c`` -> the job's assembly with the shaft model's frequencies scaled by ``c`` (for the model-form term)."""
    from ...bearing_id.modelform import scaled_shaft_assembly

    st, model = res.setup, res.inputs.shaft_model
    shaft = st.assembly.subs["shaft"]
    outs, ins = [d.label for d in shaft.outputs], [d.label for d in shaft.inputs]
    return scaled_shaft_assembly(st.assembly, lambda f: model.frf(f, outs, ins, kind="receptance"))


def _instrument(res, spec) -> InstrumentBootstrap | None:
    """The instrument bootstrap of the job's tolerances (None when they are all 0 or there are no draws)."""
    from ...uncertainty import HybridModel

    s = spec.settings
    tol = Tolerances(*(float(s[k]) for k in TOLERANCES))
    if not tol.any or not s["instrument_draws"]:
        return None
    st = res.setup
    return InstrumentBootstrap(HybridModel.from_setup(res.inputs, st), res.inputs.shaft_model, res.inputs.freq,
                               st.test_outputs, st.test_inputs, tol, int(s["instrument_draws"]),
                               int(s["instrument_seed"]))


def identify_job(path) -> IdentifyResult:
    """Read a job file's inputs and run only the identification (what ``hybridfbsm identify`` prints).

    Raises
    ------
    ConfigError
        The job has no ``[[identify]]`` table, or one is wrong.
    """
    from ..job import load_job
    from ..result import JobResult
    from .inputs import read_inputs
    from .setup import setup

    job = load_job(path)
    if not job.settings.identify.tables:
        raise ConfigError(f"{job.path}: the job has no [[identify]] table (see docs/bearing_id.md)")
    res = JobResult(job)
    res.inputs = read_inputs(job)
    res.setup = setup(res.inputs)
    return identify(res)


run = identify
