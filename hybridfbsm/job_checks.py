"""Checks of a job's stage settings that need no input file (called when the job is read).

:mod:`hybridfbsm.jobs` checks keys and types; this module checks the values
each stage will use ([modal], [uncertainty], [reliability], [[sweep]],
[[identify]], the [hull] frame, virtual points, input names), so that a bad
value is a one-line ConfigError naming the job file, table and key before
any input is read or anything is computed.
"""
from __future__ import annotations

import math
import re

from .errors import ConfigError


def check_stage_settings(job):
    """Every stage setting of ``job`` that can be judged without its input files."""
    from .stage_uncertainty import settings as uncertainty_settings
    from .stages import modal_settings

    path = job.path
    _check_frame(job)
    _check_virtual_points(job)
    _check_input_names(job)
    _check_sweeps(job)
    _check_labels(job)
    if "modal" in job.spec or "window_decay" in job.table("test"):
        modal_settings(job)
    if job.spec.get("uncertainty"):
        cfg = uncertainty_settings(job)
        if cfg is not None and cfg["weighting"] and cfg["coherence_file"] is not None:
            job.file("uncertainty", "coherence_file")  # exists (it is read by the stage)
    rel = job.table("reliability")
    if "nsr_max" in rel and not (_finite(rel["nsr_max"]) and rel["nsr_max"] > 0):
        raise ConfigError(f"{path}: [reliability] nsr_max = {rel['nsr_max']!r}: expected a noise-to-signal "
                          "ratio > 0 (default 0.3)")
    if job.spec.get("identify"):
        _check_identify(job)


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _check_frame(job):
    """``[hull] frame``: a valid, right-handed frame (a mirrored hull is a sign error of one axis)."""
    from .interface import Frame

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


def _check_identify(job):
    """[[identify]] settings (bearing_id.spec) and its bands against the job's [band]."""
    from .bearing_id.spec import check_settings

    s = check_settings(job)
    dirs = {"X", "Y", "Z", "RX", "RY", "RZ"}
    for k, t in enumerate(job.table("identify", [])):
        where = f"{job.path}: [[identify]] #{k + 1}"
        names = [str(d).upper().lstrip("+") for d in t["directions"]]
        if not names or not all(isinstance(d, str) for d in t["directions"]) or not set(names) <= dirs \
                or len(set(names)) < len(names):
            raise ConfigError(f"{where}: directions = {t['directions']!r}: expected a list of different directions "
                              f"among {sorted(dirs)}")
        if not t["bearing"]:
            raise ConfigError(f"{where}: bearing = '': expected the name of a connected bearing")
        r = t.get("range")
        if r is not None and not (len(r) == 2 and all(_finite(v) for v in r) and 0 < r[0] < r[1]):
            raise ConfigError(f"{where}: range = {r!r}: expected [low, high] stiffnesses in N/m, 0 < low < high")
        loss = t.get("loss_factor")
        if loss is not None and not isinstance(loss, bool) and not (_finite(loss) and 0 <= loss < 1):
            raise ConfigError(f"{where}: loss_factor = {loss!r}: expected true, false or a number in [0, 1)")
    band = job.table("band")
    lo, hi = band.get("f_min"), band.get("f_max")
    for b in s["bands"] or []:
        if b[0] < lo - 1e-9 or b[1] > hi + 1e-9:
            raise ConfigError(f"{job.path}: [[identify]] bands: [{b[0]:g}, {b[1]:g}] Hz lies beyond the job's data, "
                              f"[band] {lo:g}-{hi:g} Hz; give bands inside it")
