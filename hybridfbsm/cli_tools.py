"""Work behind the ``hybridfbsm`` commands that is more than a call: checks, chunked FRFs, DOF listings.

Kept apart from :mod:`hybridfbsm.cli` so that the parser (and ``--help``)
imports nothing heavy; everything here imports numpy and the models lazily
as well.
"""
from __future__ import annotations

import math
from pathlib import Path

from .errors import ConfigError, FormatError

#: most frequency lines ``hybridfbsm frf`` computes (10^7 lines of 1x1 complex are 160 MB)
MAX_LINES = 10_000_000
#: target size of one chunk's working arrays in the FRF computation, bytes
CHUNK_BYTES = 32 * 2**20
_HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"


# ------------------------------------------------------------------ shaft configurations
def _not_a_config(path: Path) -> str | None:
    """Why ``path`` is not a TOML text file (an FRF file, binary bytes), or None."""
    with open(path, "rb") as fh:
        head = fh.read(65536)
    if head.startswith(_HDF5_MAGIC):
        return "is an HDF5 file, not a shaft configuration (TOML text)"
    first = next((ln.strip() for ln in head.splitlines() if ln.strip()), b"")
    if first == b"-1":
        return "is a UFF file, not a shaft configuration (TOML text)"
    if b"\x00" in head:
        return "is a binary file, not a shaft configuration (TOML text)"
    return None


def load_shaft_config(path) -> dict:
    """A shaft configuration read by :func:`hybridfbsm.shaftline.load_config`, with a clear error for non-TOML files.

    Raises
    ------
    ConfigError
        The file is an FRF file, binary, not UTF-8 text, or invalid TOML
        (one line naming the file).
    FileNotFoundError
        The file does not exist.
    """
    from . import shaftline

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such configuration file")
    why = _not_a_config(path)
    if why:
        raise ConfigError(f"{path}: {why}; give a .toml configuration such as sample_data/propeller_shaft.toml")
    try:
        return shaftline.load_config(path)
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: is not UTF-8 text (byte {exc.start}): not a shaft configuration "
                          "(TOML)") from None
    except ConfigError:
        why = _other_toml(path)
        if why:
            raise ConfigError(f"{path}: {why}; give a shaft configuration such as "
                              "sample_data/propeller_shaft.toml") from None
        raise


def _other_toml(path: Path) -> str | None:
    """Why a TOML file the shaft reader refused is not a shaft configuration at all (a job file, a hull
    stand-in, no [shaft] table), or None when it is one with a fault of its own."""
    import tomllib

    try:
        spec = tomllib.loads(path.read_text("utf-8-sig"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError):
        return None
    if "hull" in spec or "test" in spec or "prediction" in spec:
        return "is a job file (hybridfbsm run), not a shaft configuration"
    if "shaft" in spec:
        return None
    if "segment" in spec or "material" in spec:
        return "is a hull stand-in FE model (hybridfbsm.hull.build), not a shaft configuration (no [shaft] table)"
    return "is not a shaft configuration: it has no [shaft] table"


# ------------------------------------------------------------------ frequency grids
def frequency_grid(fmin, fmax, df, max_lines: int = MAX_LINES):
    """Lines ``fmin, fmin + df, ..., <= fmax`` (Hz), checked before anything is allocated.

    Raises
    ------
    ConfigError
        A value that is not finite, ``fmin < 0``, ``df <= 0``,
        ``fmin >= fmax`` or more than ``max_lines`` lines; the message names
        the option.
    """
    import numpy as np

    for name, v in (("--fmin", fmin), ("--fmax", fmax), ("--df", df)):
        if not math.isfinite(v):
            raise ConfigError(f"{name} {v}: must be a finite number of Hz")
    if fmin < 0:
        raise ConfigError(f"--fmin {fmin:g}: must be >= 0 Hz")
    if df <= 0:
        raise ConfigError(f"--df {df:g}: must be > 0 Hz")
    if fmin >= fmax:
        raise ConfigError(f"--fmin {fmin:g} must be below --fmax {fmax:g} Hz")
    n = int(math.floor((fmax - fmin) / df + 0.5)) + 1
    if n > max_lines:
        raise ConfigError(f"--fmin {fmin:g} --fmax {fmax:g} --df {df:g} give {n} lines, more than the limit "
                          f"{max_lines}; use a larger --df or a narrower band")
    return fmin + df * np.arange(n)


def chunk_lines(n_dof: int, n_out: int, n_in: int, budget: int | None = None) -> int:
    """Lines per chunk so that one chunk's (lines x model size) complex arrays stay near ``budget`` bytes.

    ``budget`` defaults to :data:`CHUNK_BYTES`.
    """
    budget = CHUNK_BYTES if budget is None else budget
    per_line = 16 * max(n_dof, n_out * n_in, 1) * 2
    return max(1, budget // per_line)


# ------------------------------------------------------------------ chunked model FRFs
def model_frf_to_file(config, out, outputs=None, inputs=None, freq=None, kind=None, progress=True):
    """Compute the shaft model's FRFs chunk by chunk over frequency and write them to ``out``.

    Memory follows the output: HDF5 files are written block by block (peak
    about one chunk); UFF and CSV need the whole matrix (the output size) in
    memory, but no (lines x modes) work array.

    Parameters
    ----------
    config : dict
        From :func:`load_shaft_config`.
    out : path-like
        ``.h5``/``.hdf5``, ``.uff`` or ``.csv`` (by suffix, as
        :func:`hybridfbsm.importers.write`).
    outputs, inputs : list of labels, optional
        Default ``[frf] outputs`` / ``inputs`` of the configuration.
    freq : (n_f,) array, optional
        Hz; default the configuration's ``[frf]`` grid.
    kind : str, optional
        Default ``[frf] kind``.
    progress : bool
        Print progress lines (total, elapsed, remaining) on stderr.

    Returns
    -------
    str
        ``repr`` of the written FRF (without holding it for HDF5).
    """
    from . import shaftline
    from .importers import SUFFIXES

    check_output(out)
    req = shaftline.frf_request(config)
    freq = req["freq"] if freq is None else freq
    model = shaftline.build(config, "grounded")
    outs = model.table(req["outputs"] if outputs is None else outputs)
    ins = model.table(req["inputs"] if inputs is None else inputs)
    kind = kind or req["kind"]
    step = chunk_lines(model.n_dof, len(outs), len(ins))
    starts = list(range(0, len(freq), step))
    from .progress import Progress

    bar = Progress(len(starts), f"frf {Path(out).name}", unit="chunks", enabled=progress and len(starts) > 1)
    blocks = (_chunk(model, freq[s:s + step], outs, ins, kind, req["method"], bar) for s in starts)
    if SUFFIXES.get(Path(out).suffix.lower()) == "hdf5":
        return _write_hdf5_blocks(out, freq, outs, ins, kind, config["_source"], starts, blocks)
    return _write_whole(out, freq, outs, ins, kind, config["_source"], blocks)


def check_output(out) -> None:
    """Refuse, before any computation, an output whose suffix names no format or whose folder is not writable."""
    from .importers import SUFFIXES, _io

    out = Path(out)
    if SUFFIXES.get(out.suffix.lower()) is None:
        raise ConfigError(f"{out}: cannot tell which format to write from the suffix {out.suffix!r}; use .uff, "
                          ".unv, .csv, .h5 or .hdf5")
    _io.check_writable(out)


def check_new_files(outputs, inputs=(), force: bool = False) -> None:
    """Refuse, before any work, output files that would replace a file unasked or an input at all.

    Parameters
    ----------
    outputs : list of (str, path-like)
        Each output file with the option that names it (for the message),
        derived names included (e.g. ``--shapes`` CSV's ``<stem>_shapes.csv``).
    inputs : list of path-like
        Files the command reads: an output that is one of them (same resolved
        path or the same file through a link) is refused even with ``force``.
    force : bool
        Allow replacing existing files that are not inputs.

    Raises
    ------
    ConfigError
        Names the output file and why.
    """
    import os

    seen = {}
    for opt, out in outputs:
        out = Path(out)
        real = out.resolve()
        for src in inputs:
            src = Path(src)
            if real == src.resolve() or (out.exists() and src.exists() and os.path.samefile(out, src)):
                raise ConfigError(f"{out}: {opt} names the input file {src}; choose another file name")
        if real in seen:
            raise ConfigError(f"{out}: {opt} and {seen[real]} name the same file; choose different names")
        seen[real] = opt
        if out.is_dir():
            raise ConfigError(f"{out}: {opt} names a folder; give the output a file name")
        if (out.exists() or out.is_symlink()) and not force:
            raise ConfigError(f"{out}: the file exists; {opt} does not replace a file unless --force is given")
    from .importers import _io

    _io.NEW_ONLY.clear()  # this command's outputs only: without --force, one appearing meanwhile is kept too
    if not force:
        _io.NEW_ONLY.update(seen)


def shaft_config_files(config) -> list[Path]:
    """The files a shaft configuration reads: itself and its bearing coefficient tables."""
    from .shaftline import table_files

    return [Path(config["_source"])] + list(table_files(config).values())


def _chunk(model, freq, outs, ins, kind, method, bar):
    frf = model.frf(freq, outs, ins, kind=kind, method=method)
    bar.advance()
    return frf


def _write_hdf5_blocks(out, freq, outs, ins, kind, source, starts, blocks) -> str:
    from .frf import SI_UNITS
    from .importers import hdf5

    with hdf5.Writer(out, freq, outs, ins, kind, "SI", source=source) as w:
        for s, frf in zip(starts, blocks, strict=True):
            w.write(s, frf.data)
    return (f"FRF({kind}, {len(freq)} lines {freq[0]:g}-{freq[-1]:g} Hz, {len(outs)} outputs x {len(ins)} "
            f"inputs, units {SI_UNITS[kind]})")


def _write_whole(out, freq, outs, ins, kind, source, blocks) -> str:
    import numpy as np

    from . import importers
    from .frf import FRF

    data = np.empty((len(freq), len(outs), len(ins)), np.complex128)
    s = 0
    for frf in blocks:
        data[s:s + len(frf.freq)] = frf.data
        s += len(frf.freq)
    frf = FRF(freq, data, outs, ins, kind, "SI", source=source)
    importers.write(frf, out)
    return repr(frf)


# ------------------------------------------------------------------ DOF listings
def is_config(path) -> bool:
    """Whether ``path`` names a shaft configuration (suffix ``.toml``) rather than an FRF file."""
    return Path(path).suffix.lower() == ".toml"


def config_dofs(config) -> dict:
    """Nodes of a shaft configuration's model: number, layout names, coordinates (m), free directions.

    Returns
    -------
    dict
        ``{"source", "model", "nodes": [{"node", "names", "x", "y", "z",
        "directions", "virtual"}], "named": {name: node}}``; ``virtual``
        marks condensed points (blade nodes) that carry no measurable DOF.
    """
    from . import shaftline

    model = shaftline.build(config, "grounded")
    names: dict[int, list[str]] = {}
    for name, node in model.named_nodes.items():
        names.setdefault(int(node), []).append(name)
    dirs: dict[int, list[str]] = {}
    for d in model.dofs:
        dirs.setdefault(d.node, []).append(d.direction)
    nodes = []
    for node, xyz in sorted(model.nodes.items()):
        nodes.append({"node": int(node), "names": names.get(int(node), []),
                      "x": float(xyz[0]), "y": float(xyz[1]), "z": float(xyz[2]),
                      "directions": dirs.get(int(node), []), "virtual": int(node) in model.virtual_nodes})
    return {"source": config["_source"], "model": model.name, "group": model.group,
            "named": {k: int(v) for k, v in model.named_nodes.items()}, "nodes": nodes}


def file_dofs(path) -> dict:
    """Output and input DOFs of an FRF file with node coordinates (m, None when the file has none).

    Only the first frequency line is read (HDF5 and UFF 58b read only its
    bytes).
    """
    from . import importers

    info = importers.summary(path)
    if info.get("problem") and not info.get("outputs"):
        raise FormatError(f"{path}: {info['problem']}")
    frf = importers.read(path, band=(info["f_min_hz"], info["f_min_hz"]), allow_missing=True)

    def rows(table):
        out = []
        for d in table:
            xyz = [None] * 3 if d.coord is None else [float(c) for c in d.coord]
            out.append({"label": d.full_label, "node": d.node, "direction": d.direction, "group": d.group,
                        "x": xyz[0], "y": xyz[1], "z": xyz[2]})
        return out

    return {"source": str(path), "format": info["format"], "outputs": rows(frf.outputs), "inputs": rows(frf.inputs)}


# ------------------------------------------------------------------ units
def file_unit_label(path, info: dict) -> str | None:
    """The unit the file itself states (e.g. ``"g/N"``), or None when it states none.

    CSV and HDF5 give it in their summary; for UFF it is the first FRF's
    ordinate over denominator unit labels, else its dataset 164.
    """
    if info.get("format") != "uff":
        label = info.get("unit_label")
        return None if label in (None, "", "unknown") else label
    from .importers import uff

    none = ("", "none", "unknown")
    heads = [h for h in uff.read_headers(path) if h.type_name == "FRF"]
    if heads:
        num, den = heads[0].ordinate.unit.strip(), heads[0].denominator.unit.strip()
        if num.lower() not in none:
            return num if den.lower() in none else f"{num}/{den}"
    units = uff.read_units(path)
    if units is not None:
        return f"dataset 164: {units.description or units.code}"
    return None
