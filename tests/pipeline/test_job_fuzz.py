"""Fuzz the job schema: random deletions, type swaps and out-of-range values of every key.

Each case is run up to read_inputs and setup (not the whole job). Every
outcome is either success or a HybridFBSMError (a builtin subclass) whose
message names the job file: never another exception, never a traceback.

Then every key of every table (the sample job's, the TPA job's [tpa], the
identification job's [[identify]], a prediction-only [prediction]) is set
to every odd value: a refusal happens in ``load_job``, before any input is
read, naming the table and key; an accepted value runs the stages that use it.
"""
import copy
import random
import tomllib
import warnings
from pathlib import Path

import pytest
from job_stub import write_job

from hybridfbsm.errors import ConfigError, HybridFBSMError
from hybridfbsm.pipeline.job import load_job
from hybridfbsm.pipeline.runner import STAGES
from hybridfbsm.pipeline.stages.correlate import correlate
from hybridfbsm.pipeline.stages.inputs import read_inputs
from hybridfbsm.pipeline.stages.modal import identify_modes_stage
from hybridfbsm.pipeline.stages.peaks import find_peaks
from hybridfbsm.pipeline.stages.reliability import reliability
from hybridfbsm.pipeline.stages.setup import setup
from hybridfbsm.pipeline.stages.sweeps import sweeps

SAMPLE = Path(__file__).resolve().parents[2] / "sample_data"
N_CASES = 200
_ODD = [None, True, -1, 0, 0.0, -1e300, 1e300, float("nan"), float("inf"), "", "x", "101.5", 101.5, [], [1],
        ["a", "b"], [0.0, -0.25], [1e9, 1e7], {}, {"a": 1}, [[1, 2]], 2**63 - 1]


def _spec():
    return _spec_of(SAMPLE / "shaft_hull_job.toml", ("frf", "modal"))


def _slots(spec, prefix=()):
    """Every (container, key) of the spec, nested tables and arrays of tables included."""
    items = spec.items() if isinstance(spec, dict) else enumerate(spec)
    for k, v in items:
        yield spec, k
        if isinstance(v, dict) or (isinstance(v, list) and v and isinstance(v[0], (dict, list))):
            yield from _slots(v, prefix + (k,))


def _mutate(spec, rng):
    slots = list(_slots(spec))
    for _ in range(rng.choice([1, 1, 1, 2, 3])):
        box, key = rng.choice(slots)
        if key not in (box if isinstance(box, dict) else range(len(box))):
            continue
        op = rng.random()
        if op < 0.25 and isinstance(box, dict):
            del box[key]
        elif op < 0.6:
            value = rng.choice(_ODD)
            if value is None:
                continue
            box[key] = copy.deepcopy(value)
        else:  # out of range: scale or negate a number, truncate or extend a list
            v = box[key]
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                box[key] = type(v)(rng.choice([-1, 0, 1000, 1e-9]) * v) if isinstance(v, float) else rng.choice(
                    [-v, 0, v * 1000, v + 1])
            elif isinstance(v, list):
                box[key] = v[:rng.randrange(len(v) + 1)] if v and rng.random() < 0.5 else v + v[:1]
            elif isinstance(v, str):
                box[key] = v + "_typo"
    return spec


@pytest.fixture(scope="module")
def cached_reads(tmp_path_factory):
    """Files are read once (the fuzz is about the job's values, not the importers' speed)."""
    from hybridfbsm import importers, shaftline

    cache = {}
    read, read_modal, load, build = importers.read, importers.read_modal, shaftline.load_config, shaftline.build

    def memo(fn):
        def inner(p, *a, **kw):
            key = (fn.__name__, str(p.get("_source")) if isinstance(p, dict) else str(p), a,
                   tuple(sorted(kw.items())))
            if key not in cache:
                cache[key] = fn(p, *a, **kw)
            return copy.deepcopy(cache[key])
        return inner

    mp = pytest.MonkeyPatch()
    mp.setattr(importers, "read", memo(read))
    mp.setattr(importers, "read_modal", memo(read_modal))
    mp.setattr(shaftline, "load_config", memo(load))
    mp.setattr(shaftline, "build", memo(build))
    from hybridfbsm.fe.model import FEModel

    frf = FEModel.frf

    def frf_memo(self, freq, outputs=None, inputs=None, **kw):  # the shaft model is the same in every case
        key = ("frf", self.name, float(freq[0]), float(freq[-1]), len(freq), tuple(map(str, outputs or ())),
               tuple(map(str, inputs or ())), tuple(sorted(kw.items())))
        if key not in cache:
            cache[key] = frf(self, freq, outputs, inputs, **kw)
        return cache[key]

    mp.setattr(FEModel, "frf", frf_memo)
    yield tmp_path_factory.mktemp("fuzz")
    mp.undo()


def test_fuzzed_jobs_give_success_or_a_one_line_error_naming_the_job(cached_reads):
    rng = random.Random(20240609)
    outcomes = {"ok": 0, "error": 0}
    for case in range(N_CASES):
        spec = _mutate(_spec(), rng)
        path = cached_reads / f"case_{case}.toml"
        write_job(path, spec)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # e.g. a bearing left without [[connection]]: stated, legitimate
                job = load_job(path)
                setup(read_inputs(job))
            outcomes["ok"] += 1
        except HybridFBSMError as exc:
            msg = str(exc)
            assert str(path) in msg, f"case {case}: the message does not name the job file: {msg}"
            assert "\n" not in msg.strip(), f"case {case}: not one line: {msg}"
            outcomes["error"] += 1
        except Exception as exc:  # noqa: BLE001 - the point of the test
            pytest.fail(f"case {case}: {type(exc).__name__}: {exc}\n{path.read_text()}")
    assert outcomes["error"] > N_CASES // 2 and outcomes["ok"] > 0, outcomes


# ----------------------------------------------------------------------------- every stage's settings
#: settings keys of the stages after setup, with a valid value for those the sample job leaves out
#: (table, key) -> value; a table name in [[...]] is an array of tables (its first table is fuzzed)
STAGE_KEYS = {
    ("peaks", "prominence"): 6.0, ("peaks", "freq_window"): 0.1, ("peaks", "mac_min"): 0.6,
    ("modal", "max_order"): 40, ("modal", "weighting"): "rms", ("modal", "close"): 0.01,
    ("test", "window_decay"): 0.3466,
    ("uncertainty", "enabled"): True, ("uncertainty", "method"): "linear", ("uncertainty", "n_samples"): 60,
    ("uncertainty", "seed"): 0, ("uncertainty", "workers"): 0, ("uncertainty", "n_averages"): 5,
    ("uncertainty", "coherence_weighting"): True, ("uncertainty", "noise"): {"relative": 0.02, "floor": 1e-4},
    ("uncertainty", "scheduler"): "tcp://127.0.0.1:8786", ("uncertainty", "coherence_file"): "hull_measured.h5",
    ("reliability", "nsr_max"): 0.3,
    ("output", "folder"): "report", ("output", "kind"): "accelerance", ("output", "export"): ["shaft/15:+X"],
    ("band", "f_min"): 2.0, ("band", "f_max"): 250.0,
    ("sweep", "name"): "s", ("sweep", "bearing"): "thrust_bearing", ("sweep", "directions"): ["X"],
    ("sweep", "range"): [1e7, 1e9], ("sweep", "n"): 13, ("sweep", "also"): [1e8], ("sweep", "input"): "longitudinal",
    ("sweep", "outputs"): ["shaft/1:+X"],
}
#: the input tables' keys, the operating response's and the interference diagram's (the sample job has
#: [operation] and [[excitation]]), with a valid value of each
STAGE_KEYS.update({
    ("shaft", "extra_dofs"): ["shaft/15:+X"], ("shaft", "speed_rpm"): 150.0,
    ("connection", "bearing"): "stern_bearing", ("connection", "hull_node"): 91,
    ("connection", "translations_only"): False,
    ("hull", "units"): "g/N", ("hull", "frame"): {"x": "+Y", "y": "+Z"},
    ("hull.virtual_points", "name"): "stern seat", ("hull.virtual_points", "node"): 91,
    ("hull.virtual_points", "centre"): [0.0, -0.25, 0.83], ("hull.virtual_points", "sensors"): [101, 102, 103],
    ("hull.virtual_points", "impacts"): [111, 112, 113], ("hull.virtual_points", "n_dof"): 6,
    ("hull.virtual_points", "weights"): "noise",
    ("test", "hull_nodes"): [1000, 1999], ("test", "position_tolerance"): 0.01,
    ("test", "input_names"): {"1:+X": "longitudinal", "1:+Y": "lateral"},
    ("operation", "speed_rpm"): [60.0, 200.0], ("operation", "n_speeds"): 15, ("operation", "margin"): 0.15,
    ("operation", "service_rpm"): [60.0, 200.0], ("operation", "orders"): [1.0, 5.0],
    ("operation", "level"): "acceleration", ("operation", "outputs"): ["hull/1005:+Z"],
    ("operation", "chunk"): 25, ("operation", "diagram"): False, ("operation", "note"): "n",
    ("excitation", "name"): "blade rate", ("excitation", "kind"): "orders", ("excitation", "at"): "propeller",
    ("excitation", "orders"): [5, 10], ("excitation", "amplitude_N"): {"X": [40.0, 8.0], "Y": [15.0, 3.0]},
    ("excitation", "phase_deg"): {"Y": [90.0, 0.0]}, ("excitation", "law"): "speed2",
    ("excitation", "reference_rpm"): 200.0,
})
#: [tpa] keys (the TPA job) and a valid value of each
TPA_KEYS = {"operational": "operational.uff", "targets": ["1015:+X", "1010:+Z"],
            "indicators": ["1012:+X", "1018:+X", "1001:+Z"], "channels": ["1012:+Y"], "regularisation": "tsvd",
            "parameter": "gcv", "max_condition": 1000.0, "min_ratio": 2.0, "coherence_file": "hull_measured.h5",
            "n_averages": 5, "band_sigma": 3.0, "cross_check": True}
#: [prediction] keys (the sample job made prediction-only) and a valid value of each
PREDICTION_KEYS = {"inputs": ["propeller:+X"], "outputs": ["shaft/1:+X", "hull/1005:+Z"],
                   "input_names": {"propeller:+X": "longitudinal"}}
#: tables of several tables: the first is fuzzed
_ARRAYS = ("sweep", "connection", "hull.virtual_points", "excitation", "identify")
#: [[identify]] keys (the identification job) and a valid value of each
IDENTIFY_KEYS = {"bearing": "stern_bearing", "directions": ["Y", "Z"], "range": [1e6, 1e8],
                 "allow_outside_nominal": False, "loss_factor": True, "misfit": "frf", "bands": [[10.0, 100.0]],
                 "min_coherence": 0.9, "max_pair_misfit": 0.5, "n_averages": 5, "floor": 0.02, "block_hz": 10.0,
                 "max_iterations": 100, "max_ci_ratio": 1.2, "orientation_deg": 2.5, "position_mm": 2.0,
                 "tilt_deg": 3.0, "impact_position_mm": 3.0, "instrument_draws": 100, "instrument_seed": 0}
#: which stages use a table's settings (run again, on the sample's earlier results, for accepted values)
USED_BY = {"peaks": ("peaks", "correlation"), "modal": ("modes",), "test": ("modes",), "uncertainty": ("uncertainty",),
           "reliability": ("reliability",), "sweep": ("sweeps",), "identify": ("identify",),
           **{t: ("inputs", "setup") for t in ("shaft", "connection", "hull", "hull.virtual_points", "prediction")}}


def _bad_values(value):
    """The odd values of every type, and out-of-range variants of ``value`` (negated, scaled, truncated)."""
    out = [copy.deepcopy(v) for v in _ODD if v is not None]
    if isinstance(value, bool):
        out.append(not value)
    elif isinstance(value, (int, float)):
        out += [-value, value * 1000, value + 1, type(value)(value * 1e-9) if isinstance(value, float) else 0]
    elif isinstance(value, str):
        out += [value + "_typo", value.upper()]
    elif isinstance(value, list):
        out += [value[:1], value + value[:1], list(reversed(value)), [[v] for v in value]]
    elif isinstance(value, dict):
        out += [{k: -1 for k in value}, {k: float("nan") for k in value}, {**value, "extra": 1}]
    return out


def _spec_of(job: Path, files: tuple) -> dict:
    spec = tomllib.loads(job.read_text())
    spec["hull"]["file"] = str(SAMPLE / spec["hull"]["file"])
    spec["shaft"]["config"] = str(SAMPLE / spec["shaft"]["config"])
    for k in files:
        spec["test"][k] = str(SAMPLE / spec["test"][k])
    if "uncertainty" in spec:
        spec["uncertainty"]["coherence_file"] = str(SAMPLE / spec["uncertainty"]["coherence_file"])
    for key in ("operational", "coherence_file"):
        if key in spec.get("tpa", {}):
            spec["tpa"][key] = str(SAMPLE / spec["tpa"][key])
    return spec


def _box(spec: dict, table: str) -> dict:
    """The table fuzzed: the first of an array of tables."""
    if table == "hull.virtual_points":
        return spec["hull"]["virtual_points"][0]
    return spec[table][0] if table in _ARRAYS else spec.setdefault(table, {})


def _cases():
    """(name, spec, table, key) of every stage key set to every bad value."""
    base = _spec_of(SAMPLE / "shaft_hull_job.toml", ("frf", "modal"))
    for (table, key), good in STAGE_KEYS.items():
        for k, value in enumerate(_bad_values(good)):
            spec = copy.deepcopy(base)
            _box(spec, table)[key] = value
            yield f"{table}.{key}.{k}", spec, table, key
    tpa = _spec_of(SAMPLE / "shaft_hull_tpa_job.toml", ())
    prediction = copy.deepcopy(base)
    del prediction["test"]
    prediction.pop("sweep")
    prediction["prediction"] = {"inputs": ["propeller:+X"]}
    for table, base_spec, keys in (("tpa", tpa, TPA_KEYS), ("prediction", prediction, PREDICTION_KEYS)):
        for key, good in keys.items():
            for k, value in enumerate(_bad_values(good)):
                spec = copy.deepcopy(base_spec)
                spec[table][key] = value
                yield f"{table}.{key}.{k}", spec, table, key
    base = _spec_of(SAMPLE / "shaft_hull_identify_job.toml", ("frf", "modal"))
    for key, good in IDENTIFY_KEYS.items():
        for k, value in enumerate(_bad_values(good)):
            spec = copy.deepcopy(base)
            spec["identify"][0][key] = value
            yield f"identify.{key}.{k}", spec, "identify", key


def _names_table_and_key(msg: str, table: str, key: str) -> bool:
    where = f"[[{table}]]" if table in _ARRAYS else f"[{table}]"
    return where in msg and key in msg


@pytest.fixture(scope="module")
def stage_cases(cached_reads):
    """Every case read as a job: refusals checked here; the accepted ones returned for the stages."""
    from hybridfbsm import importers

    def no_read(*a, **k):
        raise AssertionError("a job setting was checked after reading an input")

    accepted, refused = [], {}
    mp = pytest.MonkeyPatch()
    mp.setattr(importers, "read", no_read)
    try:
        for name, spec, table, key in _cases():
            path = cached_reads / f"stage_{name}.toml"
            write_job(path, spec)
            try:
                job = load_job(path)
            except ConfigError as exc:
                msg = str(exc)
                assert str(path) in msg and "\n" not in msg.strip(), f"{name}: {msg}"
                assert _names_table_and_key(msg, table, key), f"{name}: the table and key are not named: {msg}"
                refused[table] = refused.get(table, 0) + 1
                continue
            except Exception as exc:  # noqa: BLE001 - the point of the test
                pytest.fail(f"{name}: {type(exc).__name__} when the job is read: {exc}\n{path.read_text()}")
            accepted.append((name, job, table, key))
    finally:
        mp.undo()
    return accepted, refused


def test_every_bad_stage_setting_is_refused_at_read_naming_table_and_key(stage_cases):
    """Checked in the fixture, case by case: a refusal names the job, table and key, and reads no input."""
    accepted, refused = stage_cases
    tables = {t for t, _ in STAGE_KEYS} | {"identify", "tpa", "prediction"}
    assert set(refused) == tables, refused
    assert sum(refused.values()) > 4 * len(accepted), (refused, len(accepted))


def _base_result(cached_reads):
    """The sample job through the stages the fuzzed ones need (its inputs serve the identification job too:
    the same files, connections and test)."""
    from hybridfbsm.pipeline.result import JobResult

    path = cached_reads / "base.toml"
    write_job(path, _spec())
    res = JobResult(load_job(path), "fuzz")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for s in STAGES:  # the modes (seconds) only where fuzzed: the correlation then pairs peaks only
            setattr(res, s.field, None if s.field in ("modes", "load_paths", "sweeps") else s.run(res))
            if s.field == "reliability":
                break
    return res


#: accepted cases run through their stages, per table (default 2; a modal identification costs seconds).
#: [[identify]] cases run the stage's reading of the tables against the connected bearings
#: (parse_identify), not the fit (tens of seconds each with the instrument draws)
RUNS_PER_TABLE = {"modal": 1, "test": 0, "identify": 6}  # [test] window_decay: the same stage as [modal]


def test_accepted_stage_settings_run_their_stages_or_give_a_one_line_error(stage_cases, cached_reads):
    """An accepted value runs the stages that use it, or stops with a one-line error naming the job."""
    from dataclasses import replace

    from hybridfbsm.bearing_id import parse_identify
    from hybridfbsm.pipeline.stages.uncertainty import uncertainty

    accepted, _ = stage_cases
    base = _base_result(cached_reads)
    run = {"peaks": find_peaks, "correlation": correlate, "modes": identify_modes_stage,
           "uncertainty": uncertainty, "reliability": reliability, "sweeps": sweeps,
           "identify": lambda r: parse_identify(r.job, r.setup),
           "inputs": lambda r: read_inputs(r.job), "setup": lambda r: setup(r.inputs)}
    rng = random.Random(19)
    by_table = {}
    for case in accepted:
        if case[2] in USED_BY and RUNS_PER_TABLE.get(case[2], 2):
            by_table.setdefault(case[2], []).append(case)
    tried = 0
    for table, cases in sorted(by_table.items()):
        for name, job, _, _ in rng.sample(cases, min(RUNS_PER_TABLE.get(table, 2), len(cases))):
            res = copy.copy(base)
            res.job, res.inputs = job, replace(res.inputs, job=job)
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    if table == "sweep":  # the sweeps' output DOFs are resolved by the setup
                        res.setup = setup(res.inputs)
                    for field in USED_BY[table]:
                        setattr(res, field, run[field](res))
            except HybridFBSMError as exc:
                msg = str(exc)
                assert str(job.path) in msg and "\n" not in msg.strip(), f"{name}: {msg}"
            except Exception as exc:  # noqa: BLE001 - the point of the test
                pytest.fail(f"{name}: {type(exc).__name__} in the stages {USED_BY[table]}: {exc}\n"
                            f"{job.path.read_text()}")
            tried += 1
    assert tried >= len(by_table)
