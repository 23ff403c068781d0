"""The typed settings of a job (hybridfbsm/pipeline/settings.py): parsed once, at read, before any input.

For every table of the job format, a bad value is refused by ``load_job``
itself while every reader of an input file (hull and test FRFs, modal file,
shaft configuration, operational spectra) is replaced by one that fails the
test: the settings error must come first, naming the job file, the table
and the key. The defaults written in docs/job.md are compared with the
dataclasses' (the one place they are defined).

The stages read those dataclasses only: no stage module reads the raw
tables (``job.table``, ``job.spec``; an ``ast`` scan), and a job whose
``Job.settings`` is replaced after ``load_job`` (its TOML unchanged) runs
with the replaced values.
"""
from __future__ import annotations

import ast
import copy
import dataclasses
import re
import tomllib
from pathlib import Path

import pytest
from job_stub import write_job

from hybridfbsm.errors import ConfigError
from hybridfbsm.pipeline import settings as S
from hybridfbsm.pipeline.job import load_job

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "sample_data"


def _spec(name: str) -> dict:
    """A sample job's spec with its file names made absolute (the case is written elsewhere)."""
    spec = tomllib.loads((SAMPLE / name).read_text())

    def absolute(table, key):
        if key in table:
            table[key] = str(SAMPLE / table[key])

    absolute(spec["hull"], "file")
    absolute(spec["shaft"], "config")
    for key in ("frf", "modal"):
        absolute(spec.get("test", {}), key)
    absolute(spec.get("uncertainty", {}), "coherence_file")
    absolute(spec.get("tpa", {}), "operational")
    for exc in spec.get("excitation", []):
        absolute(exc, "file")
    return spec


def _prediction_only(spec: dict) -> dict:
    spec = copy.deepcopy(spec)
    del spec["test"]
    spec.pop("sweep", None)
    spec["prediction"] = {"inputs": ["propeller:+X"]}
    return spec


def _set(job: str, edit):
    """A case: the sample job ``job`` with ``edit(spec)`` applied."""
    def make():
        spec = _spec(job)
        edit(spec)
        return spec
    return make


def _put(table, key, value, k=None):
    def edit(spec):
        box = spec[table] if k is None else spec[table][k]
        box[key] = value
    return edit


BASE, IDENT, TPA, SPEED = ("shaft_hull_job.toml", "shaft_hull_identify_job.toml", "shaft_hull_tpa_job.toml",
                           "shaft_hull_speed_job.toml")
#: table -> (the case, words its message must hold); one per table of the job format (docs/job.md)
CASES = {
    "output": (_set(BASE, lambda s: s.setdefault("output", {}).update(kind="velocity")), "[output] kind"),
    "band": (_set(BASE, _put("band", "f_max", 1.0)), "[band] f_max"),
    "hull": (_set(BASE, lambda s: s["hull"]["virtual_points"][0].update(n_dof=4)),
             "[[hull.virtual_points]] #1 n_dof"),
    "shaft": (_set(BASE, _put("shaft", "extra_dofs", ["nonsense"])), "[shaft] extra_dofs"),
    "connection": (_set(BASE, _put("connection", "hull_node", 0, 0)), "[[connection]] #1 hull_node"),
    "test": (_set(BASE, _put("test", "window_decay", -1.0)), "[test] window_decay"),
    "prediction": (lambda: dict(_prediction_only(_spec(BASE)), prediction={"inputs": []}), "[prediction] inputs"),
    "peaks": (_set(BASE, lambda s: s.setdefault("peaks", {}).update(mac_min=2.0)), "[peaks] mac_min"),
    "modal": (_set(BASE, lambda s: s.setdefault("modal", {}).update(weighting="coherent")), "[modal] weighting"),
    "reliability": (_set(BASE, lambda s: s.setdefault("reliability", {}).update(nsr_max=0.0)),
                    "[reliability] nsr_max"),
    "sweep": (_set(BASE, _put("sweep", "n", 2000, 0)), "[[sweep]] #1 n"),
    "uncertainty": (_set(BASE, _put("uncertainty", "method", "bayes")), "[uncertainty] method"),
    "identify": (_set(IDENT, _put("identify", "min_coherence", 1.5, 0)), "min_coherence"),
    "tpa": (_set(TPA, _put("tpa", "regularisation", "ridge")), "[tpa]: regularisation"),
    "operation": (_set(SPEED, _put("operation", "margin", -0.1)), "[operation]"),
    "excitation": (_set(BASE, _put("excitation", "orders", [-1.0], 0)), "[[excitation]]"),
    "response": (_set(SPEED, _put("operation", "level", "loud")), "[operation]: level"),
    "campbell": (_set(SPEED, _put("operation", "diagram", "yes")), "[operation]: 'diagram'"),
    "title": (_set(BASE, lambda s: s.update(title=5)), "title = 5"),
}


@pytest.fixture
def no_input_read(monkeypatch):
    """Every reader of a job's input files fails the test."""
    from hybridfbsm import importers, shaftline
    from hybridfbsm.importers import operational

    def fail(*args, **kwargs):
        raise AssertionError(f"an input was read before the job's settings were checked: {args[:1]}")

    for mod, name in ((importers, "read"), (importers, "read_modal"), (shaftline, "load_config"),
                      (shaftline, "build"), (operational, "read")):
        monkeypatch.setattr(mod, name, fail)


def test_the_cases_cover_every_table_of_the_job_format():
    from hybridfbsm.pipeline.job import _SCHEMA

    tables = {t.split(".")[0] for t in _SCHEMA if t != "title"}
    assert tables <= set(CASES), sorted(tables - set(CASES))
    fields = {f.name for f in dataclasses.fields(S.Settings)}
    assert fields <= set(CASES), sorted(fields - set(CASES))  # every dataclass of Job.settings too


@pytest.mark.parametrize("table", sorted(CASES))
def test_a_bad_value_of_every_table_is_refused_at_load_job_before_any_input_is_read(table, tmp_path, no_input_read):
    make, words = CASES[table]
    path = tmp_path / f"bad_{table}.toml"
    write_job(path, make())
    with pytest.raises(ConfigError) as err:
        load_job(path)
    msg = str(err.value)
    assert str(path) in msg and words in msg and "\n" not in msg.strip(), msg


@pytest.mark.parametrize("job", [BASE, IDENT, TPA, SPEED, "shaft_hull_job_mc.toml", "shaft_hull_tilt_job.toml"])
def test_every_sample_job_reads_without_opening_an_input_and_its_settings_are_frozen(job, tmp_path, no_input_read):
    path = tmp_path / job
    write_job(path, _spec(job))
    s = load_job(path).settings
    assert isinstance(s, S.Settings)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.peaks = S.PeaksSettings()
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.modal.weighting = "none"
    with pytest.raises(TypeError):  # table-valued fields are read-only too
        (s.test or s.prediction).input_names["1:+X"] = "changed"


def test_parsed_values_are_what_the_job_gives_and_the_defaults_otherwise(tmp_path):
    spec = _spec(BASE)
    spec["peaks"] = {"prominence": 4.5}
    spec["modal"] = {"close": 0.02}
    spec["test"]["window_decay"] = 0.5
    path = tmp_path / "job.toml"
    write_job(path, spec)
    s = load_job(path).settings
    assert s.peaks == S.PeaksSettings(prominence=4.5, freq_window=0.1, mac_min=0.6)
    assert s.modal == S.ModalSettings(max_order=None, weighting="rms", close=0.02, window_decay=0.5)
    assert s.band == S.BandSettings(spec["band"]["f_min"], spec["band"]["f_max"])
    assert [c.bearing for c in s.connection] == [c["bearing"] for c in spec["connection"]]
    assert s.output.kind == "accelerance" and s.reliability.nsr_max == 0.3 and s.tpa is None
    u = spec["uncertainty"]
    assert s.uncertainty.n_averages == u["n_averages"] and s.uncertainty.method == u.get("method", "linear")
    assert s.uncertainty.n_samples == u.get("n_samples", S.N_FIRST_ORDER)


def test_the_stage_wrappers_return_the_parsed_settings(tmp_path):
    from hybridfbsm.pipeline.stages import tpa, uncertainty
    from hybridfbsm.pipeline.stages.modal import modal_settings

    job = load_job(SAMPLE / TPA)
    assert modal_settings(job) == dataclasses.asdict(job.settings.modal)
    assert uncertainty.settings(job) == (None if job.settings.uncertainty is None
                                         else job.settings.uncertainty.as_dict())
    assert tpa.settings(job)["regularisation"] == job.settings.tpa.regularisation == \
        job.spec["tpa"].get("regularisation", "tsvd")


# ----------------------------------------------------------------------------- docs/job.md's defaults
#: docs/job.md (table, key) -> the dataclass holding it (and the field's name where it differs)
_DOC_CLASSES = {"output": S.OutputSettings, "hull.virtual_points": S.VirtualPointSettings, "test": S.TestSettings,
                "peaks": S.PeaksSettings, "modal": S.ModalSettings, "sweep": S.SweepSettings,
                "uncertainty": S.UncertaintySettings, "reliability": S.ReliabilitySettings}
_RENAMED = {("uncertainty", "coherence_weighting"): "weighting"}
#: documented defaults that are no field's value
_NOT_CHECKED = {("uncertainty", "enabled"): "not a field: the table's presence runs the stage",
                ("modal", "max_order"): "prose (the identification's own default): the field is None"}
#: how a documented default is stored (``workers = 0`` means the CPU count: None)
_STORED = {("uncertainty", "workers"): lambda v: int(v) or None}


def _doc_defaults() -> dict:
    """(table, key) -> the default docs/job.md gives, from its field tables' "(default X" phrases."""
    out, table = {}, None
    for line in (ROOT / "docs" / "job.md").read_text().splitlines():
        if line.startswith("## "):
            table = "uncertainty" if "`[uncertainty]`" in line else None
        if not line.startswith("| "):
            continue
        name = line.split("|")[1]
        head = re.match(r"\s*`\[\[?([\w.]+)\]\]?[` ]", name)
        if head:
            table = head.group(1)
        keys = re.findall(r"`([^`]+)`", name)
        if not keys or table is None:
            continue
        key = keys[-1].split()[-1].strip("[]")
        text = line.split("|", 3)[3]
        m = (re.search(r"(?:\(|; )default:? `?(\[[^\]]*\]|[\w.]+)", text)
             or re.search(r"`(\w+)` \(default\)", text))
        if m:
            out[table, key] = m.group(1)
    return out


def _value(text: str):
    text = text.strip()
    if text in ("true", "false"):
        return text == "true"
    if text.startswith("["):
        return tuple(float(x) for x in text.strip("[]").split(","))
    try:
        return float(text)
    except ValueError:
        return text


def test_the_defaults_in_docs_job_md_are_the_dataclasses_defaults():
    docs = _doc_defaults()
    checked = []
    for (table, key), text in sorted(docs.items()):
        cls = _DOC_CLASSES.get(table)
        if cls is None or (table, key) in _NOT_CHECKED:
            continue
        field = {f.name: f for f in dataclasses.fields(cls)}[_RENAMED.get((table, key), key)]
        default = field.default if field.default is not dataclasses.MISSING else field.default_factory()
        want = _STORED.get((table, key), lambda v: v)(_value(text))
        got = tuple(map(float, default)) if isinstance(want, tuple) else default
        assert got == want, f"docs/job.md: [{table}] {key} default {text!r}; {cls.__name__}.{field.name} = {default!r}"
        checked.append((table, key))
    # the documented defaults of every such table were found (a changed layout of docs/job.md fails here)
    assert {("output", "folder"), ("output", "kind"), ("hull.virtual_points", "n_dof"), ("test", "hull_nodes"),
            ("test", "position_tolerance"), ("test", "window_decay"), ("peaks", "prominence"),
            ("peaks", "freq_window"), ("peaks", "mac_min"), ("modal", "weighting"), ("modal", "close"),
            ("sweep", "n"), ("sweep", "input"), ("hull.virtual_points", "weights"),
            ("uncertainty", "coherence_weighting"), ("uncertainty", "seed"), ("uncertainty", "workers"),
            ("uncertainty", "n_samples"), ("reliability", "nsr_max")} <= set(checked), \
        sorted(checked)


# ----------------------------------------------------------------------------- the stages read Job.settings
PKG = ROOT / "hybridfbsm"
#: modules that use a job's values: they read ``job.settings`` (the defaults of settings.py), not the raw TOML
READERS = [*sorted((PKG / "pipeline" / "stages").glob("*.py")), PKG / "pipeline" / "job_hull.py",
           PKG / "pipeline" / "result.py", *sorted((PKG / "report").rglob("*.py"))]
#: (module, function) that may read a job's raw tables (``job.spec``, ``job.table``), and why
RAW_ALLOWED = {
    ("pipeline/stages/operate.py", "parse_settings"):
        "the parser of [operation] and [[excitation]]: pipeline.settings.parse_settings calls it at read",
    ("pipeline/stages/modal.py", "modal_settings"):
        "documented to take an object with only table() and path (a job without settings): parses [modal] then",
}


def _raw_reads(path: Path) -> list:
    """(function, line, text) of every ``<...>job.spec`` / ``<...>job.table`` in a module (``ast``)."""
    out = []

    def visit(node, func):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Attribute) and child.attr in ("spec", "table") and \
                    ast.unparse(child.value).rpartition(".")[2] == "job":
                out.append((func, child.lineno, ast.unparse(child)))
            visit(child, child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else func)

    visit(ast.parse(path.read_text()), "<module>")
    return out


def test_no_stage_reads_the_raw_job_tables():
    """Every value a stage takes from the job comes from ``Job.settings`` (its default written once, in
    settings.py); a ``job.table(...)`` or ``job.spec`` read would use the TOML and its own default."""
    bad, allowed_seen = [], set()
    for path in READERS:
        rel = path.relative_to(PKG).as_posix()
        for func, line, text in _raw_reads(path):
            if (rel, func) in RAW_ALLOWED:
                allowed_seen.add((rel, func))
            else:
                bad.append(f"{rel}:{line} in {func}(): {text}")
    assert not bad, "read job.settings instead:\n" + "\n".join(bad)
    assert allowed_seen == set(RAW_ALLOWED), sorted(set(RAW_ALLOWED) - allowed_seen)  # no stale entry


def test_the_raw_read_finder_finds_the_forms_it_looks_for(tmp_path):
    """The finder above against a module holding each form (and forms it must leave alone)."""
    path = tmp_path / "m.py"
    path.write_text("def f(job, res, rep, model):\n"
                    "    a = job.table('band')\n    b = res.job.spec.get('x')\n    c = res.inputs.job.table\n"
                    "    rep.table('t', None)\n    model.table(['1:+X'])\n    job.settings.band\n")
    assert [(f, n) for f, n, _ in _raw_reads(path)] == [("f", 2), ("f", 3), ("f", 4)]


@pytest.fixture(scope="module")
def sample_inputs():
    """The sample job and its inputs (read once)."""
    from hybridfbsm.pipeline.stages.inputs import read_inputs

    job = load_job(SAMPLE / BASE)
    return job, read_inputs(job)


def _replaced(job, **tables):
    """``job`` with ``Job.settings`` replaced by one whose ``tables`` are changed (its TOML spec unchanged)."""
    new = copy.copy(job)
    new.settings = dataclasses.replace(job.settings, **tables)
    assert new.spec == job.spec
    return new


def _setup_of(inp, job):
    from hybridfbsm.pipeline.stages.setup import setup

    return setup(dataclasses.replace(inp, job=job))


def test_setup_takes_the_virtual_point_weights_from_job_settings(sample_inputs):
    from hybridfbsm.reliability import noise_weights

    job, inp = sample_inputs
    hull = job.settings.hull
    noisy = _replaced(job, hull=dataclasses.replace(hull, virtual_points=tuple(
        dataclasses.replace(vp, weights="noise") for vp in hull.virtual_points)))
    got = _setup_of(inp, noisy).points
    want = [noise_weights(inp.hull_frf, p) for p in inp.points]
    assert all(p.sensor_weights is None for p in _setup_of(inp, job).points)  # the sample's: weights = "none"
    assert any(w.sensor_weights is not None for w in want)
    for g, w in zip(got, want, strict=True):
        assert g.sensor_weights == w.sensor_weights and g.impact_weights == w.impact_weights


def test_setup_takes_connections_and_input_names_from_job_settings(sample_inputs):
    from hybridfbsm.errors import DofMismatchError

    job, inp = sample_inputs
    c0, *others = job.settings.connection
    names = S.FrozenTable({"1:+X": "axial", "1:+Y": "transverse"})
    renamed = _replaced(job, test=dataclasses.replace(job.settings.test, input_names=names))
    assert _setup_of(inp, job).input_names == {"1:+X": "longitudinal", "1:+Y": "lateral"}
    assert _setup_of(inp, renamed).input_names == dict(names)
    moved = _replaced(job, connection=(dataclasses.replace(c0, hull_node=92), *others))
    assert [d.node for d in _setup_of(inp, job).connectors[0].dofs_a] == [c0.hull_node] * 2
    assert [d.node for d in _setup_of(inp, moved).connectors[0].dofs_a] == [92, 92]
    with pytest.raises(DofMismatchError, match=r"\[\[connection\]\] #1 \('stern_bearing'\): hull_node = 4242 "):
        _setup_of(inp, _replaced(job, connection=(dataclasses.replace(c0, hull_node=4242), *others)))


def test_the_hull_read_and_the_test_channels_follow_job_settings(sample_inputs):
    from hybridfbsm.dofs import Dof
    from hybridfbsm.pipeline.job_hull import used_nodes
    from hybridfbsm.pipeline.stages.inputs import _group_of

    job, _ = sample_inputs
    c0 = job.settings.connection[0]
    moved = _replaced(job, connection=(dataclasses.replace(c0, hull_node=4242), *job.settings.connection[1:]),
                      test=dataclasses.replace(job.settings.test, hull_nodes=(5000, 6000)))
    assert 4242 not in used_nodes(job) and 4242 in used_nodes(moved)
    assert _group_of(job, Dof.parse("1005:+Z")) == "hull" and _group_of(moved, Dof.parse("1005:+Z")) == "shaft"
    other = _replaced(job, output=dataclasses.replace(job.settings.output, folder="elsewhere"))
    assert job.report_folder().name == "report" and other.report_folder() == job.base.resolve() / "elsewhere"
