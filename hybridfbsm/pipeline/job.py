"""A job file (TOML): its schema, :class:`Job`, :func:`load_job`, and the checks of its settings.

This module owns the job file: the keys and types of every table
(:func:`check_job`) and the values each stage will use
(:func:`check_stage_settings`, called when the job is read), so that a bad
value is a one-line ConfigError naming the job file, table and key before
any input is read or anything is computed. Running a job is
:mod:`hybridfbsm.pipeline.runner`. The job format is documented in
``docs/job.md``; the stages in ``docs/architecture.md``.
"""
from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ConfigError
from ..frf import KINDS
from .settings import Settings, parse_settings

#: every table of a job: key -> (type, required); arrays of tables are lists of such tables
_NUM, _STR, _LIST, _TABLE, _INT = (int, float), str, list, dict, int
_SCHEMA = {
    "title": _STR,
    "output": {"folder": (_STR, False), "kind": (_STR, False), "export": (_LIST, False)},
    "band": {"f_min": (_NUM, True), "f_max": (_NUM, True)},
    "hull": {"file": (_STR, True), "units": (_STR, False), "frame": (_TABLE, False),
             "virtual_points": (_LIST, False)},
    "hull.virtual_points": {"name": (_STR, True), "node": (_INT, True), "centre": (_LIST, True),
                            "sensors": (_LIST, True), "impacts": (_LIST, True), "n_dof": (_INT, False),
                            "weights": (_STR, False)},
    "shaft": {"config": (_STR, True), "extra_dofs": (_LIST, False), "speed_rpm": (_NUM, False)},
    "connection": {"bearing": (_STR, True), "hull_node": (_INT, True), "translations_only": (bool, False)},
    "reliability": {"nsr_max": (_NUM, False)},
    "test": {"frf": (_STR, True), "modal": (_STR, False), "hull_nodes": (_LIST, False),
             "input_names": (_TABLE, False), "position_tolerance": (_NUM, False), "window_decay": (_NUM, False)},
    "prediction": {"inputs": (_LIST, True), "outputs": (_LIST, False), "input_names": (_TABLE, False)},
    "peaks": {"prominence": (_NUM, False), "freq_window": (_NUM, False), "mac_min": (_NUM, False)},
    "modal": {"max_order": (_INT, False), "weighting": (_STR, False), "close": (_NUM, False)},
    "sweep": {"name": (_STR, False), "bearing": (_STR, True), "directions": (_LIST, True), "range": (_LIST, True),
              "n": (_INT, False), "also": (_LIST, False), "input": (_STR, False), "outputs": (_LIST, False)},
    "uncertainty": {"enabled": (bool, False), "method": (_STR, False), "coherence_weighting": (bool, False),
                    "n_averages": (_INT, False), "coherence_file": (_STR, False), "noise": (_TABLE, False),
                    "n_samples": (_INT, False), "seed": (_INT, False), "workers": (_INT, False),
                    "scheduler": (_STR, False)},
    "operation": {"speed_rpm": (_LIST, False), "n_speeds": (_INT, False), "speeds_rpm": (_LIST, False),
                  "margin": (_NUM, False), "service_rpm": (_LIST, False), "orders": (_LIST, False),
                  "note": (_STR, False), "outputs": (_LIST, False), "level": (_STR, False),
                  "scheduler": (_STR, False), "chunk": (_INT, False), "diagram": (bool, False)},
    "excitation": {"name": (_STR, False), "kind": (_STR, False), "at": ((str, int), False), "orders": (_LIST, False),
                   "amplitude_N": (_TABLE, False), "amplitude_Nm": (_TABLE, False),
                   "phase_deg": ((dict, int, float), False),
                   "law": (_STR, False), "reference_rpm": (_NUM, False), "table_rpm": (_LIST, False),
                   "table_factor": (_LIST, False), "mass_kg": (_NUM, False), "eccentricity_m": (_NUM, False),
                   "file": (_STR, False)},
    "identify": {"bearing": (_STR, True), "directions": (_LIST, True), "range": (_LIST, False),
                 "allow_outside_nominal": (bool, False), "loss_factor": ((bool, int, float), False),
                 "misfit": (_STR, False), "bands": (_LIST, False), "min_coherence": (_NUM, False),
                 "max_pair_misfit": (_NUM, False), "n_averages": (_INT, False), "floor": (_NUM, False),
                 "block_hz": (_NUM, False), "max_iterations": (_INT, False), "max_ci_ratio": (_NUM, False),
                 "orientation_deg": (_NUM, False), "position_mm": (_NUM, False), "tilt_deg": (_NUM, False),
                 "impact_position_mm": (_NUM, False), "instrument_draws": (_INT, False),
                 "instrument_seed": (_INT, False)},
    "tpa": {"operational": (_STR, True), "targets": (_LIST, True), "indicators": (_LIST, False),
            "channels": (_LIST, False), "regularisation": (_STR, False), "parameter": ((str, int, float), False),
            "max_condition": (_NUM, False), "min_ratio": (_NUM, False), "coherence_file": (_STR, False),
            "n_averages": (_INT, False), "band_sigma": (_NUM, False), "cross_check": (bool, False)},
}
_ARRAYS = {"connection", "sweep", "hull.virtual_points", "identify", "excitation"}
_REQUIRED = ("band", "hull", "shaft", "connection")  # no [test]: a prediction-only job


def _check_table(path: Path, name: str, table, where: str):
    """Keys and value types of one job table against :data:`_SCHEMA`."""
    schema = _SCHEMA[name]
    if not isinstance(table, dict):
        raise ConfigError(f"{path}: {where} must be a table")
    unknown = set(table) - set(schema)
    if unknown:
        raise ConfigError(f"{path}: {where}: unknown keys {sorted(unknown)}; expected {sorted(schema)} "
                          "(see docs/job.md)")
    for key, (kind, required) in schema.items():
        if key not in table:
            if required:
                raise ConfigError(f"{path}: {where}: '{key}' is required (see docs/job.md)")
            continue
        value = table[key]
        takes_bool = kind is bool or isinstance(kind, tuple) and bool in kind
        if isinstance(value, bool) and not takes_bool or not isinstance(value, kind):
            doc = "docs/bearing_id.md" if name == "identify" else "docs/job.md"
            raise ConfigError(f"{path}: {where}: '{key}' = {_toml(value)} has the wrong type: expected "
                              f"{_expected(kind)} (see {doc})")


def _expected(kind) -> str:
    """A schema type in the words of TOML."""
    kinds = set(kind) if isinstance(kind, tuple) else {kind}
    words = {bool: "true or false", int: "an integer", float: "a number", str: "a string", list: "an array",
             dict: "a table"}
    if {int, float} <= kinds:
        kinds -= {int}
    names = [words[k] for k in (bool, int, float, str, list, dict) if k in kinds]
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]


def _toml(value) -> str:
    """A value as it is written in a TOML file (true/false, quoted strings)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if not isinstance(value, str) else '"' + value.replace('"', '\\"') + '"'


def _other_toml(spec: dict) -> str | None:
    """What the package's other TOML files are, told by their tables (a shaft configuration, a hull stand-in)."""
    if "segment" in spec and "material" in spec:
        return "is a hull stand-in FE model (hybridfbsm.hull.build)"
    if "layout" in spec or "bearing" in spec:
        return "is a shaft configuration (for hybridfbsm modes, frf; a job names it in [shaft] config)"
    return None


def check_job(path: Path, spec: dict):
    """Every table, key and value type of a job file; a ConfigError names the table and key."""
    unknown = set(spec) - set(_SCHEMA)
    other = _other_toml(spec) if unknown else None
    if other:
        raise ConfigError(f"{path}: {other}, not a job file; give a job file such as sample_data/shaft_hull_job.toml")
    if unknown:
        raise ConfigError(f"{path}: unknown top-level keys {sorted(unknown)}; expected {sorted(_SCHEMA)}")
    for key in _REQUIRED:
        if key not in spec:
            raise ConfigError(f"{path}: the job has no [{key}] table (see docs/job.md)")
    if ("test" in spec) == ("prediction" in spec):
        raise ConfigError(f"{path}: give either [test] (compare with a test) or [prediction] (a prediction-only "
                          "job: inputs = [...]), not " + ("both" if "test" in spec else "neither"))
    if not isinstance(spec.get("title", ""), str):
        raise ConfigError(f"{path}: title = {spec['title']!r} has the wrong type: expected a string")
    for name, value in spec.items():
        if name == "title":
            continue
        items = value if name in _ARRAYS else [value]
        if name in _ARRAYS and not isinstance(value, list):
            raise ConfigError(f"{path}: {name} must be an array of tables, written [[{name}]]")
        for k, table in enumerate(items):
            where = f"[[{name}]] #{k + 1}" if name in _ARRAYS else f"[{name}]"
            if name in _ARRAYS and isinstance(table, dict) and isinstance(table.get("name"), str):
                where += f" ({table['name']!r})"  # one form for every [[...]] message: #k (name)
            _check_table(path, name, table, where)
            for j, sub in enumerate(table.get("virtual_points", []) if name == "hull" else []):
                _check_table(path, "hull.virtual_points", sub, f"[[hull.virtual_points]] #{j + 1}")
        if name == "output" and value.get("kind", "accelerance") not in KINDS:
            raise ConfigError(f"{path}: [output] kind = {value['kind']!r}: expected one of {', '.join(KINDS)}")
        if name == "sweep":
            for k, sw in enumerate(value):
                _check_sweep_values(path, k, sw)
    check_values(path, spec)
    if "operation" in spec:
        from ..operation import parse_operation

        parse_operation(spec["operation"], path)


def _check_sweep_values(path: Path, k: int, sw: dict):
    """Range, count and extra values of one [[sweep]]: stiffnesses (N/m) must be numbers > 0."""
    values = [*sw["range"], *sw.get("also", [])]
    numbers = all(isinstance(v, _NUM) and not isinstance(v, bool) for v in values)
    if len(sw["range"]) != 2 or sw.get("n", 13) < 1 or not numbers or min(values) <= 0:
        raise ConfigError(f"{path}: [[sweep]] #{k + 1}: range = [low, high] and also = [...] must be "
                          "stiffnesses > 0 (N/m), and n >= 1")


# ----------------------------------------------------------------------------- values
def _is_num(v) -> bool:
    return isinstance(v, _NUM) and not isinstance(v, bool) and math.isfinite(v)


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _numbers(n=None, lo=None):
    """A list of finite numbers (``n`` of them when given; each > ``lo`` when given)."""
    def ok(v):
        return (isinstance(v, list) and (n is None or len(v) == n)
                and all(_is_num(x) and (lo is None or x > lo) for x in v))
    return ok


def _ints(n=None, lo=0):
    """A list of integers > ``lo`` (``n`` of them when given)."""
    return lambda v: isinstance(v, list) and (n is None or len(v) == n) and all(_is_int(x) and x > lo for x in v)


def _strings(allowed=None, nonempty=False):
    """A list of strings (each in ``allowed`` when given)."""
    return lambda v: (isinstance(v, list) and (len(v) > 0 or not nonempty)
                      and all(isinstance(x, str) and (allowed is None or x.upper() in allowed) for x in v))


def _between(lo, hi, lo_open=True):
    return lambda v: _is_num(v) and (v > lo if lo_open else v >= lo) and v <= hi


_DIRECTIONS = {"X", "Y", "Z", "RX", "RY", "RZ"}
#: value checks of single keys: (table, key) -> (test, what is expected); types are checked first (_SCHEMA)
_VALUE_CHECKS = {
    ("band", "f_min"): (_between(0, math.inf), "a frequency > 0 Hz"),
    ("band", "f_max"): (_between(0, math.inf), "a finite frequency > 0 Hz"),
    ("hull.virtual_points", "node"): (lambda v: v > 0, "a node number > 0"),
    ("hull.virtual_points", "centre"): (_numbers(3), "[x, y, z], three numbers (m, hull frame)"),
    ("hull.virtual_points", "sensors"): (_ints(), "a list of node numbers (integers > 0)"),
    ("hull.virtual_points", "impacts"): (_ints(), "a list of node numbers (integers > 0)"),
    ("hull.virtual_points", "n_dof"): (lambda v: v in (3, 6), "3 or 6"),
    ("shaft", "extra_dofs"): (_strings(), "a list of DOF labels such as \"15:+X\" or \"stern_bearing:+Y\""),
    ("connection", "hull_node"): (lambda v: v > 0, "a node number > 0"),
    ("test", "hull_nodes"): (lambda v: _ints(2, -1)(v) and v[0] <= v[1], "[lo, hi], node numbers with lo <= hi"),
    ("test", "input_names"): (lambda v: all(isinstance(x, str) and x for x in v.values()),
                              "a table of DOF label = name (strings)"),
    ("test", "position_tolerance"): (_between(0, math.inf), "a distance > 0 (m)"),
    ("prediction", "inputs"): (_strings(nonempty=True), "a list of shaft DOF labels such as \"propeller:+X\""),
    ("prediction", "outputs"): (_strings(), "a list of DOF labels such as \"shaft/1:+X\" or \"hull/1005:+Z\""),
    ("prediction", "input_names"): (lambda v: all(isinstance(x, str) and x for x in v.values()),
                                    "a table of DOF label = name (strings)"),
    ("peaks", "prominence"): (_between(0, math.inf), "a number > 0 (noise standard deviations)"),
    ("peaks", "freq_window"): (_between(0, 1), "a fraction in (0, 1]"),
    ("peaks", "mac_min"): (_between(0, 1, lo_open=False), "a MAC value in [0, 1]"),
    ("sweep", "directions"): (_strings(_DIRECTIONS, nonempty=True),
                              f"a list of directions among {sorted(_DIRECTIONS)}"),
    ("sweep", "range"): (lambda v: _numbers(2, 0)(v) and v[0] <= v[1],
                         "[low, high], stiffnesses 0 < low <= high (N/m)"),
    ("sweep", "n"): (lambda v: 1 <= v <= 1000, "a count from 1 to 1000"),
    ("sweep", "also"): (_numbers(None, 0), "a list of stiffnesses > 0 (N/m)"),
    ("sweep", "outputs"): (_strings(), "a list of DOF labels such as \"shaft/1:+X\""),
}


def check_values(path: Path, spec: dict):
    """The values of every key of :data:`_VALUE_CHECKS`; a ConfigError names the file, table and key."""
    for (name, key), (test, expected) in _VALUE_CHECKS.items():
        for where, table in _tables_named(spec, name):
            if key in table and not test(table[key]):
                raise ConfigError(f"{path}: {where} {key} = {table[key]!r}: expected {expected}")
    band = spec.get("band", {})
    if _is_num(band.get("f_min")) and _is_num(band.get("f_max")) and band["f_max"] <= band["f_min"]:
        raise ConfigError(f"{path}: [band] f_max = {band['f_max']!r} must be above f_min = {band['f_min']!r}")


def _tables_named(spec: dict, name: str):
    """(where, table) of every table called ``name`` ("hull.virtual_points" for a sub-array)."""
    if name == "hull.virtual_points":
        vps = spec.get("hull", {}).get("virtual_points", [])
        return [(f"[[hull.virtual_points]] #{j + 1}", t) for j, t in enumerate(vps)]
    if name in _ARRAYS:
        return [(f"[[{name}]] #{k + 1}", t) for k, t in enumerate(spec.get(name, []))]
    return [(f"[{name}]", spec[name])] if name in spec else []


# ----------------------------------------------------------------------------- job file
@dataclass
class Job:
    """A parsed, path-resolved job file (see ``docs/job.md``)."""

    path: Path
    spec: dict
    base: Path = field(init=False)
    settings: Settings = field(init=False, repr=False)  # every table, typed (pipeline/settings.py)
    operating: object = field(init=False, default=None)  # [operation] and [[excitation]], parsed here

    def __post_init__(self):
        self.base = self.path.parent
        check_job(self.path, self.spec)
        self.settings = parse_settings(self.path, self.spec)  # every table's values, before any input is read
        if self.spec.get("operation") is not None or self.spec.get("excitation"):
            self.operating = self.settings.operating
        check_stage_settings(self)  # the checks across tables, also before any input is read

    def table(self, key: str, default=None) -> dict:
        """A table of the job (``{}`` or ``default`` when absent)."""
        return self.spec.get(key, {} if default is None else default)

    def file(self, table: str, key: str, required: bool = True) -> Path | None:
        """Path of a file named in the job, relative to the job file; checked to exist."""
        name = self.table(table).get(key)
        if name is None:
            if required:
                raise ConfigError(f"{self.path}: [{table}] needs '{key}' (a file name)")
            return None
        p = (self.base / name).resolve()
        if not p.is_file():
            raise ConfigError(f"{self.path}: [{table}] {key} = {name!r}: no such file ({p})")
        return p

    @property
    def has_test(self) -> bool:
        """True when the job compares with a test (it has a ``[test]`` table)."""
        return "test" in self.spec

    def report_folder(self, out_dir=None) -> Path:
        """The report folder: ``out_dir`` (relative to the current folder) or ``[output] folder``
        (relative to the job file, like every path of the job; default ``report``)."""
        if out_dir is not None:
            return Path(out_dir).resolve()
        return (self.base / self.settings.output.folder).resolve()

    def input_paths(self) -> list[Path]:
        """The job file and every input file it names (checked to exist; none is read)."""
        named = [("hull", "file"), ("shaft", "config")]
        named += [("test", "frf"), ("test", "modal")] if self.has_test else []
        return [self.path] + [p for t, k in named if (p := self.file(t, k, required=False)) is not None]


#: a line opening a table that only a job file has
_JOB_TABLE = re.compile(r"^\[(hull|test|prediction)\]", re.MULTILINE)


def _data_file_kind(path: Path, raw: bytes) -> str | None:
    """"a UFF", "an HDF5" or "a CSV" when the bytes (or, for invalid TOML, the suffix) say a data file; else None."""
    if raw.startswith(b"\x89HDF\r\n\x1a\n"):
        return "an HDF5"
    first = next((ln.strip() for ln in raw[:4096].splitlines() if ln.strip()), b"")
    if first == b"-1":  # every UFF record starts so; no TOML line can be a bare -1
        return "a UFF"
    if first.startswith(b"# hybridfbsm-csv"):
        return "a CSV"
    suffix = {".uff": "a UFF", ".unv": "a UFF", ".h5": "an HDF5", ".hdf5": "an HDF5",
              ".csv": "a CSV"}.get(path.suffix.lower())
    if suffix:
        try:
            tomllib.loads(raw.decode("utf-8-sig"))
        except (UnicodeDecodeError, tomllib.TOMLDecodeError):
            return suffix
    return None


def load_job(path: str | Path) -> Job:
    """Read a job file; a ConfigError names the file and the fault."""
    path = Path(path)
    if path.is_dir():
        jobs = sorted(p.name for p in path.glob("*.toml") if _JOB_TABLE.search(p.read_text("utf-8", "replace")))
        raise ConfigError(f"{path}: is a folder; give a job file (.toml)"
                          + (f" such as {path / jobs[0]}" if jobs else ""))
    if not path.is_file():
        raise ConfigError(f"{path}: job file not found")
    path = path.resolve()
    raw = path.read_bytes()
    data = _data_file_kind(path, raw)
    if data:
        raise ConfigError(f"{path}: not a job file (TOML): it looks like {data} data file; give the job file "
                          "(.toml, docs/job.md) that names it")
    try:
        text = raw.decode("utf-8-sig")  # a byte-order mark (some Windows editors write one) is not content
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        at = f"byte {exc.start}: {raw[exc.start:exc.start + 1]!r}"
        if b"\0" in raw[:4096]:
            raise ConfigError(f"{path}: a binary file, not a TOML job file ({at})") from None
        raise ConfigError(f"{path}: line {line} is not UTF-8 ({at}): save the job file as UTF-8 text, as TOML "
                          "requires") from None
    try:
        spec = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    return Job(path, spec)




# ----------------------------------------------------------------------------- stage settings
def check_stage_settings(job):
    """The settings of ``job`` that span tables or name files, judged without reading any input.

    The values of each table are parsed (and checked) into ``job.settings`` by
    :func:`hybridfbsm.pipeline.settings.parse_settings` first.
    """
    _check_frame(job)
    _check_virtual_points(job)
    _check_input_names(job)
    _check_sweeps(job)
    _check_labels(job)
    cfg = job.settings.uncertainty
    if cfg is not None and cfg.weighting and cfg.coherence_file is not None:
        job.file("uncertainty", "coherence_file")  # exists (it is read by the stage)


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _check_frame(job):
    """``[hull] frame``: a valid, right-handed frame (a mirrored hull is a sign error of one axis)."""
    from ..interface import Frame

    spec = job.table("hull").get("frame")
    if spec is None:
        return
    try:
        frame = Frame.from_dict(spec)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{job.path}: [hull] frame = {spec!r}: {str(exc).splitlines()[0]}") from None
    if frame.handedness < 0:
        raise ConfigError(f"{job.path}: [hull] frame = {spec!r} is left-handed (det = -1, a mirror): the hull axes "
                          "must form a right-handed set; check the sign of one axis, or give two axes only")


def _check_virtual_points(job):
    seen = {}
    for j, vp in enumerate(job.table("hull").get("virtual_points", [])):
        for key in ("name", "node"):
            if (key, vp.get(key)) in seen:
                raise ConfigError(f"{job.path}: [[hull.virtual_points]] #{j + 1}: {key} = {vp.get(key)!r} is also "
                                  f"the {key} of #{seen[key, vp.get(key)]}: each virtual point needs its own")
            seen[key, vp.get(key)] = j + 1
        for key in ("sensors", "impacts"):
            if vp.get(key) == []:
                raise ConfigError(f"{job.path}: [[hull.virtual_points]] #{j + 1} ({vp.get('name')!r}): {key} = []: "
                                  f"the {key} list is empty; name the hull nodes of its "
                                  f"{'accelerometers' if key == 'sensors' else 'impact points'}")


def _check_input_names(job):
    """``input_names`` of [test] / [prediction]: one name per input (a repeated name would hide an input)."""
    for table in ("test", "prediction"):
        names = job.table(table).get("input_names") or {}
        seen = {}
        for label, name in names.items():
            if name in seen:
                raise ConfigError(f"{job.path}: [{table}] input_names: {label!r} and {seen[name]!r} are both "
                                  f"named {name!r}; every input needs its own name")
            seen[name] = label


#: a DOF label of a job: "[group/]node:dir", the node a number or a layout name of the shaft
_LABEL = re.compile(r"^\s*(?:[^/:\s]+/)?[^/:\s]+\s*:\s*[+-]?R?[XYZ]\s*$", re.IGNORECASE)
#: (table, key) of DOF label lists (and of tables keyed by labels)
_LABEL_KEYS = (("shaft", "extra_dofs"), ("output", "export"), ("prediction", "inputs"), ("prediction", "outputs"),
               ("sweep", "outputs"), ("test", "input_names"), ("prediction", "input_names"))


def _check_labels(job):
    """DOF labels written as labels (whether the DOF exists is known once the files are read)."""
    for table, key in _LABEL_KEYS:
        tables = job.table(table, []) if table == "sweep" else [job.table(table)]
        for k, t in enumerate(tables):
            where = f"[[{table}]] #{k + 1}" if table == "sweep" else f"[{table}]"
            for label in t.get(key) or []:  # a list, or the keys of a table
                if not isinstance(label, str) or not _LABEL.match(label):
                    raise ConfigError(f"{job.path}: {where} {key}: {label!r} is not a DOF label: expected 'node:dir' "
                                      "such as \"shaft/15:+X\", \"hull/1005:-Z\" or \"stern_bearing:+Y\"")


def _check_sweeps(job):
    for k, sw in enumerate(job.table("sweep", [])):
        for key in ("bearing", "input", "name"):
            if sw.get(key) == "":
                raise ConfigError(f"{job.path}: [[sweep]] #{k + 1} {key} = '': expected a name")
        dirs = [d.upper() for d in sw.get("directions", [])]
        twice = sorted({d for d in dirs if dirs.count(d) > 1})
        if twice:
            raise ConfigError(f"{job.path}: [[sweep]] #{k + 1} directions = {sw['directions']!r}: "
                              f"{', '.join(twice)} given twice; name each direction once")


__all__ = ["Job", "load_job", "check_job", "check_values", "check_stage_settings"]
