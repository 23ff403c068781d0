"""The ``hybridfbsm`` command line.

Subcommands: ``run`` (a job file end to end), ``inspect`` and ``convert``
(FRF files), ``modes`` and ``frf`` (the propeller-shaft model). A failing
command prints one line on stderr naming the file and the fault, and exits 2.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from .errors import ConfigError, HybridFBSMError


def _cmd_inspect(args) -> int:
    from hybridfbsm import importers

    info = importers.summary(args.file)
    if args.json:
        print(json.dumps(info, default=_json_default))
        return 0
    print(f"{args.file}: {info.get('format', '?')}, {info.get('kind') or 'no FRF'} ({info.get('units') or '-'})")
    if info.get("n_freq"):
        print(f"  {info['n_freq']} lines, {info['f_min_hz']:g} - {info['f_max_hz']:g} Hz")
    print(f"  {len(info.get('outputs') or [])} outputs: {_short(info.get('outputs') or [])}")
    print(f"  {len(info.get('inputs') or [])} inputs: {_short(info.get('inputs') or [])}")
    for key, value in info.items():
        if key not in ("format", "kind", "units", "n_freq", "f_min_hz", "f_max_hz", "outputs", "inputs"):
            print(f"  {key}: {value}")
    return 0


def _cmd_convert(args) -> int:
    from hybridfbsm import importers

    from pathlib import Path

    if Path(args.output).resolve() == Path(args.input).resolve():
        raise ConfigError(f"{args.output}: the output would overwrite the input; choose another file name")
    frf = importers.read(args.input)
    if Path(args.output).suffix.lower() == ".csv" and not np.isnan(frf.outputs.coords).all():
        print(f"note: {args.output}: CSV carries no node coordinates; write .uff or .h5 to keep them",
              file=sys.stderr)
    if args.kind:
        frf = frf.to_kind(args.kind, at_zero="drop")
    importers.write(frf, args.output)
    print(f"wrote {args.output}: {frf!r}")
    return 0


def _cmd_modes(args) -> int:
    from . import shaftline

    rows = shaftline.modes_rows(args.config, fmax=args.fmax)
    if args.json:
        print(json.dumps(rows, default=_json_default))
        return 0
    print(_table(rows, ["index", "frequency_hz", "label", "harmonic_order", "blade_kind", "table4_hz",
                        "diff_percent", "abaqus_hz"]))
    return 0


def _cmd_frf(args) -> int:
    from hybridfbsm import importers
    from . import shaftline

    freq = None  # the configuration's [frf] grid unless all three are given
    if None not in (args.fmin, args.fmax, args.df):
        freq = np.arange(args.fmin, args.fmax + 0.5 * args.df, args.df)
    elif (args.fmin, args.fmax, args.df) != (None, None, None):
        raise ConfigError("give all of --fmin, --fmax and --df, or none (then [frf] of the configuration applies)")
    outputs = args.outputs.split(",") if args.outputs else None
    inputs = args.inputs.split(",") if args.inputs else None
    frf = shaftline.model_frf(args.config, outputs, inputs, freq, kind=args.kind)
    importers.write(frf, args.out)
    print(f"wrote {args.out}: {frf!r}")
    return 0


def _cmd_run(args) -> int:
    from .jobs import run_job

    out = run_job(args.job, out_dir=args.out, progress=not args.quiet)
    print(f"report: {out}")
    return 0


def _short(labels, n=8):
    labels = list(labels)
    return ", ".join(labels[:n]) + (f", ... ({len(labels)})" if len(labels) > n else "")


def _table(rows, preferred):
    cols = [c for c in preferred if any(c in r for r in rows)]
    fmt = lambda v: f"{v:.2f}" if isinstance(v, float) else ("" if v is None else str(v))  # noqa: E731
    cells = [[fmt(r.get(c)) for c in cols] for r in rows]
    widths = [max([len(c)] + [len(row[k]) for row in cells]) for k, c in enumerate(cols)]
    lines = ["  ".join(c.rjust(w) for c, w in zip(cols, widths))]
    lines += ["  ".join(v.rjust(w) for v, w in zip(row, widths)) for row in cells]
    return "\n".join(lines)


def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"cannot write {type(obj).__name__} as JSON")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    p = argparse.ArgumentParser(prog="hybridfbsm", description="Hybrid FRF-based substructuring")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run a job file end to end and write the report")
    r.add_argument("job", help="job file (TOML)")
    r.add_argument("--out", default=None, help="output folder (default: from the job, else ./report)")
    r.add_argument("--quiet", action="store_true", help="no progress lines")
    r.set_defaults(func=_cmd_run)

    i = sub.add_parser("inspect", help="summarise an FRF file (headers only where possible)")
    i.add_argument("file")
    i.add_argument("--json", action="store_true", help="print one JSON object")
    i.set_defaults(func=_cmd_inspect)

    c = sub.add_parser("convert", help="convert an FRF file to another format (by suffix)")
    c.add_argument("input")
    c.add_argument("output")
    c.add_argument("--kind", choices=["receptance", "mobility", "accelerance"], default=None)
    c.set_defaults(func=_cmd_convert)

    m = sub.add_parser("modes", help="natural frequencies of a propeller-shaft configuration")
    m.add_argument("config")
    m.add_argument("--fmax", type=float, default=None, help="highest frequency listed (Hz)")
    m.add_argument("--json", action="store_true", help="print a JSON list")
    m.set_defaults(func=_cmd_modes)

    f = sub.add_parser("frf", help="write the shaft model's FRFs at chosen DOFs")
    f.add_argument("config")
    f.add_argument("--out", required=True, help="output file (.uff, .csv, .h5)")
    f.add_argument("--outputs", default=None, help="comma-separated DOF labels, e.g. 1:+X,20:+Y")
    f.add_argument("--inputs", default=None, help="comma-separated DOF labels")
    f.add_argument("--fmin", type=float, default=None, help="Hz (default: [frf] of the configuration)")
    f.add_argument("--fmax", type=float, default=None, help="Hz")
    f.add_argument("--df", type=float, default=None, help="Hz")
    f.add_argument("--kind", choices=["receptance", "mobility", "accelerance"], default=None)
    f.set_defaults(func=_cmd_frf)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except BrokenPipeError:  # output piped into e.g. head, which closed early (before OSError: a subclass)
        sys.stdout = open(os.devnull, "w")
        return 0
    except (HybridFBSMError, OSError) as exc:
        where = getattr(exc, "filename", None)
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if where and str(where) not in msg:
            msg = f"{where}: {msg}"
        print(f"hybridfbsm {args.command}: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hybridfbsm: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
