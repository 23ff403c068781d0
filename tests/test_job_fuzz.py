"""Fuzz the job schema: random deletions, type swaps and out-of-range values of every key.

Each case is run up to read_inputs and setup (not the whole job). Every
outcome is either success or a HybridFBSMError (a builtin subclass) whose
message names the job file: never another exception, never a traceback.
"""
import copy
import random
import tomllib
import warnings
from pathlib import Path

import pytest

from hybridfbsm import jobs, stages
from hybridfbsm.errors import HybridFBSMError

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data"
N_CASES = 200
_ODD = [None, True, -1, 0, 0.0, -1e300, 1e300, float("nan"), float("inf"), "", "x", "101.5", 101.5, [], [1],
        ["a", "b"], [0.0, -0.25], [1e9, 1e7], {}, {"a": 1}, [[1, 2]], 2**63 - 1]


def _spec():
    spec = tomllib.loads((SAMPLE / "shaft_hull_job.toml").read_text())
    spec["hull"]["file"] = str(SAMPLE / spec["hull"]["file"])
    spec["shaft"]["config"] = str(SAMPLE / spec["shaft"]["config"])
    for k in ("frf", "modal"):
        spec["test"][k] = str(SAMPLE / spec["test"][k])
    return spec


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


def _write(path: Path, spec: dict):
    """A TOML writer for the few types a job holds (tomllib reads only)."""
    import json
    import math

    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, float):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        if isinstance(v, int):
            return str(v)
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{" + ", ".join(f"{json.dumps(str(k))} = {val(x)}" for k, x in v.items()) + "}"
        raise TypeError(type(v))

    path.write_text("\n".join(f"{json.dumps(str(k))} = {val(v)}" for k, v in spec.items()) + "\n")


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
        _write(path, spec)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # e.g. a bearing left without [[connection]]: stated, legitimate
                job = jobs.load_job(path)
                stages.setup(stages.read_inputs(job))
            outcomes["ok"] += 1
        except HybridFBSMError as exc:
            msg = str(exc)
            assert str(path) in msg, f"case {case}: the message does not name the job file: {msg}"
            assert "\n" not in msg.strip(), f"case {case}: not one line: {msg}"
            outcomes["error"] += 1
        except Exception as exc:  # noqa: BLE001 - the point of the test
            pytest.fail(f"case {case}: {type(exc).__name__}: {exc}\n{path.read_text()}")
    assert outcomes["error"] > N_CASES // 2 and outcomes["ok"] > 0, outcomes
