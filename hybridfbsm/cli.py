"""The ``hybridfbsm`` command line.

Subcommands: ``run`` (a job file end to end), ``identify`` (its bearing
estimates alone), ``inspect``, ``convert``, ``plot``, ``dofs`` and ``modal``
(FRF files), ``modes``, ``frf`` and ``dofs`` (the propeller-shaft model). A
failing command prints one line on stderr naming
the file and the fault, and exits 2. See ``docs/cli.md``.

Only the standard library is imported at start-up (``hybridfbsm --help``
stays fast); each command imports what it needs.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys

from .errors import ConfigError, DofMismatchError, HybridFBSMError

KINDS = ["receptance", "mobility", "accelerance"]


def _cmd_inspect(args) -> int:
    from hybridfbsm import importers

    from .cli_tools import file_unit_label

    info = importers.summary(args.file)
    problem = info.get("problem")
    label = file_unit_label(args.file, info) if info.get("kind") and not problem else None
    if args.json:
        print(json.dumps(dict(info, file_unit_label=label), default=_json_default))
        return 0
    units = info.get("units") or "-"
    if label and label != units:
        units = f"{units}; the file says {label}"
    if problem:  # the readers' own message: never a kind or unit they refuse shown as if fine
        print(f"{args.file}: {info.get('format', '?')}, not readable: {problem}")
    else:
        print(f"{args.file}: {info.get('format', '?')}, {info.get('kind') or 'no FRF'} ({units})")
    if info.get("n_freq"):
        print(f"  {info['n_freq']} lines, {info['f_min_hz']:g} - {info['f_max_hz']:g} Hz")
    print(f"  {len(info.get('outputs') or [])} outputs: {_short(info.get('outputs') or [])}")
    print(f"  {len(info.get('inputs') or [])} inputs: {_short(info.get('inputs') or [])}")
    for key, value in info.items():
        if key not in ("format", "kind", "units", "n_freq", "f_min_hz", "f_max_hz", "outputs", "inputs", "problem",
                       "uneven_lines"):
            print(f"  {key}: {value}")
    if info.get("uneven_lines"):
        print(f"  warning: {info['uneven_lines']}")
    return 0


def _stored_format(path, info: dict) -> dict:
    """UFF binary flag and precision of an input file (what ``convert`` keeps by default)."""
    fmt = info.get("format")
    if fmt == "uff":
        single = info.get("precision") == ["single"]
        return {"binary": bool(info.get("binary")), "precision": "single" if single else "double"}
    if fmt == "hdf5":
        return {"binary": False, "precision": "single" if info.get("dtype") == "complex64" else "double"}
    return {"binary": False, "precision": "double"}


def _write_options(output, stored: dict, args) -> dict:
    """Writer options for ``convert``: the input's storage unless --uff-format/--precision say otherwise."""
    from pathlib import Path

    from hybridfbsm.importers import SUFFIXES

    fmt = SUFFIXES.get(Path(output).suffix.lower())
    precision = args.precision or stored["precision"]
    if fmt == "uff":
        binary = stored["binary"] if args.uff_format is None else args.uff_format == "binary"
        return {"binary": binary, "precision": precision}
    if args.uff_format is not None:
        raise ConfigError(f"{output}: --uff-format applies to a .uff/.unv output only")
    if fmt == "hdf5":
        return {"dtype": "complex64" if precision == "single" else "complex128"}
    if fmt == "csv" and precision == "single":
        return {"digits": 9}  # 9 significant digits read back to the same float32
    return {}


def _cmd_convert(args) -> int:
    from pathlib import Path

    from hybridfbsm import importers

    src, dst = Path(args.input), Path(args.output)
    if dst.resolve() == src.resolve():
        raise ConfigError(f"{dst}: the output would overwrite the input; choose another file name")
    if dst.exists() and not args.force and not dst.is_dir():
        raise ConfigError(f"{dst}: the output file exists; pass --force to replace it")
    importers._io.check_writable(dst)  # folder missing or read-only, or the output a folder: before any work
    info = importers.summary(src)
    frf = importers.read(src)
    opts = _write_options(dst, _stored_format(src, info), args)
    if dst.suffix.lower() == ".csv" and frf.outputs.coords.size and not _all_nan(frf.outputs.coords):
        print(f"note: {dst}: CSV carries no node coordinates; write .uff or .h5 to keep them", file=sys.stderr)
    if args.kind:
        n = len(frf.freq)
        frf = frf.to_kind(args.kind, at_zero="drop")
        if len(frf.freq) < n:
            print(f"note: {dst}: the 0 Hz line is dropped: {args.kind} from {info.get('kind')} divides by the "
                  f"angular frequency ({len(frf.freq)} of {n} lines written)", file=sys.stderr)
    importers.write(frf, dst, **opts)
    print(f"wrote {dst}: {frf!r}" + (f" ({_describe(opts)})" if opts else ""))
    return 0


def _all_nan(a) -> bool:
    import numpy as np

    return bool(np.isnan(a).all())


def _describe(opts: dict) -> str:
    if "binary" in opts:
        return f"UFF {'58b binary' if opts['binary'] else '58 ASCII'}, {opts['precision']} precision"
    if "dtype" in opts:
        return opts["dtype"]
    return f"{opts['digits']} significant digits"


def _cmd_modes(args) -> int:
    from . import shaftline
    from .cli_tools import load_shaft_config

    cfg = load_shaft_config(args.config)
    if args.fmax is not None and not (math.isfinite(args.fmax) and args.fmax > 0):
        raise ConfigError(f"{args.config}: --fmax {args.fmax:g}: expected a frequency > 0 Hz")
    if args.speed_rpm is not None or not shaftline.build(cfg, "grounded").symmetric:
        return _speed_modes(args, cfg)
    rows = shaftline.modes_rows(cfg, fmax=args.fmax)
    if args.json:
        print(json.dumps(rows, default=_json_default))
        return 0
    print(_table(rows, ["index", "frequency_hz", "label", "harmonic_order", "blade_kind", "table4_hz",
                        "diff_percent", "abaqus_hz", "beyond_fmax"]))
    return 0


def _speed_modes(args, cfg) -> int:
    """``modes --speed-rpm`` (or a non-symmetric model): complex modes with whirl, notes on stderr."""
    from .shaftline.speed import speed_modes

    if args.speed_rpm is not None and not (math.isfinite(args.speed_rpm) and args.speed_rpm >= 0):
        raise ConfigError(f"{args.config}: --speed-rpm {args.speed_rpm:g}: the shaft speed must be >= 0 rpm")
    rows, notes = speed_modes(cfg, args.speed_rpm, fmax=args.fmax)
    for n in notes:
        print(f"note: {n}", file=sys.stderr)
    if args.json:
        print(json.dumps(rows, default=_json_default))
        return 0
    print(_table([dict(r, damping_percent=None if r["damping_ratio"] is None else 100 * r["damping_ratio"])
                  for r in rows], ["index", "frequency_hz", "whirl", "orbit", "damping_percent", "stable"]))
    return 0


#: campbell prints progress lines from this many speeds on
CAMPBELL_PROGRESS_MIN = 50


def _cmd_campbell(args) -> int:
    from pathlib import Path

    from .cli_tools import load_shaft_config
    from .shaftline.speed import campbell, check_orders, check_speeds

    speeds = check_speeds(args.speeds[0], args.speeds[1], args.n)
    orders = None if args.orders is None else check_orders(args.orders)
    if args.fmax is not None and not (math.isfinite(args.fmax) and args.fmax > 0):
        raise ConfigError(f"--fmax {args.fmax:g}: expected a frequency > 0 Hz")
    if args.plot is not None:
        out = Path(args.plot)
        if out.suffix.lower() not in (".png", ".pdf", ".svg"):
            raise ConfigError(f"{out}: --plot writes .png, .pdf or .svg")
        if out.exists() and not args.force:
            raise ConfigError(f"{out}: exists; --plot does not replace a file unless --force is given")
        if not (out.parent if str(out.parent) else Path(".")).is_dir():
            raise FileNotFoundError(f"cannot write {out}: folder {out.parent} does not exist")
    cfg = load_shaft_config(args.config)
    from .progress import Progress

    # a line every 5 s on stderr for long diagrams (about 0.2 s per speed); short ones stay quiet
    bar = Progress(len(speeds), "campbell", unit="speeds", enabled=len(speeds) >= CAMPBELL_PROGRESS_MIN,
                   interval=5.0)
    c = campbell(cfg, speeds, orders, fmax=args.fmax, progress=bar)
    if args.plot is not None:
        import os

        fig = c.plot()
        tmp = out.with_name(f".{out.name}.tmp{out.suffix}")
        try:
            fig.savefig(tmp, dpi=120, bbox_inches="tight")
            os.replace(tmp, out)
        finally:
            tmp.unlink(missing_ok=True)
    if args.json:
        print(json.dumps({"speeds_rpm": c.speeds_rpm, "orders": c.orders, "modes": c.rows(),
                          "critical_speeds": c.crossings}, default=_json_default))
        return 0
    print(f"{args.config}: {c.freq_hz.shape[1]} modes up to {c.fmax:g} Hz at {len(speeds)} speeds "
          f"{speeds[0]:g}-{speeds[-1]:g} rpm; critical speeds (engine orders {', '.join(f'{o:g}' for o in c.orders)}):")
    print(_table(c.crossings, ["order", "speed_rpm", "frequency_hz", "whirl", "branch"]) if c.crossings
          else "  none in the range")
    if args.plot is not None:
        print(f"wrote diagram: {args.plot}")
    return 0


def _cmd_frf(args) -> int:
    from .cli_tools import frequency_grid, load_shaft_config, model_frf_to_file

    freq = None  # the configuration's [frf] grid unless all three are given
    if None not in (args.fmin, args.fmax, args.df):
        freq = frequency_grid(args.fmin, args.fmax, args.df)
    elif (args.fmin, args.fmax, args.df) != (None, None, None):
        raise ConfigError("give all of --fmin, --fmax and --df, or none (then [frf] of the configuration applies)")
    cfg = load_shaft_config(args.config)
    if args.speed_rpm is not None:
        if not (math.isfinite(args.speed_rpm) and args.speed_rpm >= 0):
            raise ConfigError(f"{args.config}: --speed-rpm {args.speed_rpm:g}: the shaft speed must be >= 0 rpm")
        cfg = dict(cfg, shaft=dict(cfg["shaft"], speed_rpm=args.speed_rpm))  # build() reads [shaft] speed_rpm
    from .cli_tools import check_new_files, shaft_config_files

    check_new_files([("--out", args.out)], shaft_config_files(cfg), args.force)
    outputs = args.outputs.split(",") if args.outputs else None
    inputs = args.inputs.split(",") if args.inputs else None
    try:
        text = model_frf_to_file(cfg, args.out, outputs, inputs, freq, kind=args.kind, progress=not args.quiet)
    except DofMismatchError as exc:  # a label of --outputs/--inputs or [frf]: name the configuration
        raise DofMismatchError(f"{args.config}: {exc}") from None
    print(f"wrote {args.out}: {text}")
    return 0


def _cmd_dofs(args) -> int:
    from .cli_tools import config_dofs, file_dofs, is_config, load_shaft_config

    if is_config(args.file):
        info = config_dofs(load_shaft_config(args.file))
        if args.json:
            print(json.dumps(info, default=_json_default))
            return 0
        print(f"{args.file}: {info['model']}, {len(info['nodes'])} nodes (group {info['group'] or '-'})")
        rows = [dict(n, names=",".join(n["names"]), directions=" ".join(n["directions"]) or "(condensed)",
                     virtual="virtual" if n["virtual"] else "") for n in info["nodes"]]
        print(_table(rows, ["node", "names", "x", "y", "z", "directions", "virtual"], digits=4))
        return 0
    info = file_dofs(args.file)
    if args.json:
        print(json.dumps(info, default=_json_default))
        return 0
    for side in ("outputs", "inputs"):
        print(f"{args.file}: {len(info[side])} {side}")
        print(_table(info[side], ["label", "node", "direction", "group", "x", "y", "z"], digits=4))
    return 0


def _cmd_plot(args) -> int:
    from .quicklook import quicklook

    band = None
    if args.fmin is not None or args.fmax is not None:
        band = (args.fmin, args.fmax)
    from pathlib import Path

    from .cli_tools import check_new_files
    from .errors import DofMismatchError

    out = args.out if args.out is not None else Path(args.file).stem + ".png"  # quicklook's default
    check_new_files([("--out" if args.out is not None else "the image (default name)", out)], [args.file],
                    args.force)
    try:
        out = quicklook(args.file, args.outputs, args.inputs, out, band=band)
    except DofMismatchError as exc:  # a bad --outputs/--inputs label: name the file it was meant for
        if str(args.file) in str(exc):
            raise
        raise DofMismatchError(f"{args.file}: {exc}") from None
    print(f"wrote {out}")
    return 0


def _modal_band(args):
    """``--band LO HI`` checked: finite, 0 <= LO < HI (Hz); None when not given."""
    import math

    if args.band is None:
        return None
    lo, hi = args.band
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
        raise ConfigError(f"{args.file}: --band {lo:g} {hi:g}: expected 0 <= LO < HI in Hz")
    return lo, hi


def _cmd_modal(args) -> int:
    from pathlib import Path

    from hybridfbsm import importers
    from hybridfbsm.modal_id import identify_modes, write_shapes

    band = _modal_band(args)
    if args.max_order is not None and not 2 <= args.max_order <= 100:
        raise ConfigError(f"{args.file}: --max-order {args.max_order}: expected 2-100")
    if not (math.isfinite(args.window_decay) and args.window_decay >= 0):
        raise ConfigError(f"{args.file}: --window-decay {args.window_decay:g}: expected a rate >= 0 in 1/s")
    from .cli_tools import check_new_files

    outs = [(opt, out) for opt, out in (("--plot", args.plot), ("--shapes", args.shapes)) if out is not None]
    if args.shapes is not None and Path(args.shapes).suffix.lower() == ".csv":  # the shapes beside the table
        outs.append(("--shapes (its shapes CSV)", Path(args.shapes).with_name(Path(args.shapes).stem + "_shapes.csv")))
    check_new_files(outs, [args.file], args.force)
    if args.plot is not None:  # before identifying: a suffix matplotlib cannot write costs nothing
        from .plots import check_image_path

        check_image_path(args.plot, "--plot")
    if args.shapes is not None and Path(args.shapes).suffix.lower() not in (".uff", ".unv", ".csv"):
        raise ConfigError(f"{args.shapes}: --shapes writes .uff/.unv (dataset 55) or .csv (modal table + shapes)")
    frf = importers.read(args.file)
    if band is not None and (band[0] >= frf.freq[-1] or band[1] <= frf.freq[0]):
        raise ConfigError(f"{args.file}: --band {band[0]:g} {band[1]:g} Hz lies outside the file's lines "
                          f"{frf.freq[0]:g}-{frf.freq[-1]:g} Hz")
    est = identify_modes(frf, band=band, max_order=args.max_order, weighting=args.weighting,
                         window_decay=args.window_decay)
    if args.plot is not None:
        est.diagram.save(args.plot)
    if args.shapes is not None:
        write_shapes(est, args.shapes)
    rows = est.rows()
    weak = est.extra.get("weak_poles", [])
    if args.json:  # the modes ("weak": false), then the weak poles the selection set aside ("weak": true)
        print(json.dumps([dict(r, weak=False) for r in rows] + weak, default=_json_default))
        return 0
    span = f"{band[0]:g}-{band[1]:g} Hz" if band else f"{frf.freq[0]:g}-{frf.freq[-1]:g} Hz"
    for w in weak:
        print(f"weak pole, not a mode: {w['frequency_hz']:.5g} Hz ({w['reason']})")
    print(f"{args.file}: {est.n_modes} modes in {span} ({len(frf.outputs)} outputs x {len(frf.inputs)} references)")
    print(_table([dict(r, damping_percent=100 * r["damping"]) for r in rows],
                 ["mode", "frequency_hz", "damping_percent", "mpc", "mpd_deg", "cluster_size"], digits=5))
    for opt, out in (("diagram", args.plot), ("shapes", args.shapes)):
        if out is not None:
            print(f"wrote {opt}: {out}")
    return 0


def _cmd_run(args) -> int:
    from .pipeline.runner import run_job

    out = run_job(args.job, out_dir=args.out, progress=not args.quiet)
    print(f"report: {out}")
    return 0


def _cmd_operate(args) -> int:
    from .pipeline.job import load_job
    from .pipeline.result import JobResult
    from .pipeline.stages import operate
    from .pipeline.stages.inputs import read_inputs
    from .pipeline.stages.setup import setup

    job = load_job(args.job)
    if job.operating is None or not job.operating.active:
        from .errors import ConfigError

        raise ConfigError(f"{job.path}: the job needs [operation] (speeds) and [[excitation]] tables for the "
                          "operating response (docs/operating.md)")
    res = JobResult(job)
    res.inputs = read_inputs(job)
    res.setup = setup(res.inputs)
    op = operate.run(res, progress=None if args.quiet else True)
    rows = op.peaks()
    if args.json:
        print(json.dumps({"level": op.summary()["operating"]["level"], "peaks": rows}, default=_json_default))
        return 0
    print(f"operating response: {len(op.speeds_rpm)} speeds {op.speeds_rpm[0]:g}-{op.speeds_rpm[-1]:g} rpm, "
          f"orders {', '.join(f'{o:g}' for o in op.orders)}; {op.summary()['operating']['level']}")
    print(_table(rows, ["output", "order", "peak_level_dB", "speed_rpm", "frequency_hz", "dominant_power_path",
                        "dominant_path_to_output"], digits=4))
    for note in op.notes:
        if not note.startswith("non-passive power flow"):  # already printed as the stage's warning
            print(f"note: {note}")
    return 0


def _warned(command: str, fn, *args):
    """``fn(*args)`` with each warning it gives printed once as ``hybridfbsm COMMAND: warning: ...``."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = fn(*args)
    for w in caught:
        print(f"hybridfbsm {command}: warning: {w.message}", file=sys.stderr)
    return res


def _cmd_identify(args) -> int:
    from .pipeline.stages.identify import identify_job

    res = _warned("identify", identify_job, args.job)
    rows = [e.summary() for e in res.estimates]
    if args.json:
        print(json.dumps(rows, default=_json_default))
        return 0
    for r in rows:
        if not r["identifiable"]:
            r["value"] = "unidentifiable"
            continue
        r["factor_95"] = "{:.4g}-{:.4g}".format(*r["factor_ci95"])
        if "loss_factor_ci95" in r:
            r["loss_95"] = "{:.3g}-{:.3g}".format(*r["loss_factor_ci95"])
        r["sd_residual"], r["sd_instrument"] = r["sd_log"]["residual"], r["sd_log"]["instrument"]
        r["sd_model_form"] = r["sd_log"].get("model_form", 0.0)
    print(_table(rows, ["bearing", "direction", "nominal", "value", "factor", "factor_95", "loss_factor", "loss_95",
                        "sd_residual", "sd_instrument", "sd_model_form"], digits=4))
    for r in rows:
        if not r["identifiable"]:
            print(f"  {r['bearing']} {r['direction']}: {r['reason']}")
    for k, f in enumerate(res.fits):
        print(f"fit {k + 1} ({f.band_hz[0]:g}-{f.band_hz[1]:g} Hz): {'converged' if f.converged else 'NOT converged'} "
              f"after {len(f.history)} evaluations in {f.rounds} round(s); RMS weighted log misfit "
              f"{f.rms_nominal:.3g} -> {f.rms_final:.3g}; {len(res.pairs_used)} test pairs used, "
              f"{len(res.pairs_left_out)} left out")
    from .bearing_id.result import ci95_method

    method = ci95_method(res.settings, res.instrument, res.model_form)
    print(f"95 % intervals (factor on the nominal; sd_* of log k): {method}")
    return 0


def _cmd_tpa(args) -> int:
    from .pipeline.stages.tpa import tpa_job

    res = _warned("tpa", tpa_job, args.job)
    summary = res.summary()["tpa"]
    if args.json:
        print(json.dumps(summary, default=_json_default))
        return 0
    inv = res.inversion
    print(f"{res.file.name}: {summary['lines']} lines ({len(res.data.speeds_rpm)} speeds x {len(res.data.x)} "
          f"{res.data.axis}s), {len(res.channels)} channels for {len(res.rows)} force rows (ratio {inv.ratio:.3g}); "
          f"{inv.method} ({inv.rule}); condition number median {summary['condition_median']:.3g}, "
          f"max {summary['condition_max']:.3g}")
    rows = [{"row": r, "bearing": n, "rms_N": summary["force_rms_N"][r], "std_N": summary["force_rms_std_N"][r],
             "share": summary["force_share"][r], **({"forward_misfit": summary["forward_refit_error"][r]}
                                                    if "forward_refit_error" in summary else {})}
            for r, n in zip(res.rows, res.row_names, strict=True)]
    print(_table(rows, ["row", "bearing", "rms_N", "std_N", "share", "forward_misfit"], digits=4))
    for t in res.targets:
        print(f"target {t}: median synthesis error {summary['synthesis_error_median'][t]:.3g}, dominant path "
              f"{summary['dominant_path'][t]}")
    if res.indicators:
        errs = ", ".join(f"{k} {v:.3g}" for k, v in summary["indicator_error_median"].items())
        print(f"indicators (left out): median error {errs}; {summary['indicator_within_band']:.1%} of lines inside "
              f"prediction +- {res.settings['band_sigma']:g} sigma")
    return 0


def _short(labels, n=8):
    labels = list(labels)
    return ", ".join(labels[:n]) + (f", ... ({len(labels)})" if len(labels) > n else "")


def _table(rows, preferred, digits=None):
    cols = [c for c in preferred if any(c in r for r in rows)]

    def fmt(v):
        if isinstance(v, float):
            return f"{v:.2f}" if digits is None else f"{v:.{digits}g}"
        return "" if v is None else str(v)

    cells = [[fmt(r.get(c)) for c in cols] for r in rows]
    widths = [max([len(c)] + [len(row[k]) for row in cells]) for k, c in enumerate(cols)]
    lines = ["  ".join(c.rjust(w) for c, w in zip(cols, widths, strict=True))]
    lines += ["  ".join(v.rjust(w) for v, w in zip(row, widths, strict=True)) for row in cells]
    return "\n".join(lines)


def _json_default(obj):
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"cannot write {type(obj).__name__} as JSON")


def _version() -> str:
    """``hybridfbsm.__version__``, else the installed distribution's version."""
    try:
        from hybridfbsm import __version__
        return __version__
    except ImportError:
        from importlib.metadata import PackageNotFoundError, version
        try:
            return version("hybridfbsm")
        except PackageNotFoundError:
            return "unknown"


class _VersionAction(argparse.Action):
    """``--version``: print ``hybridfbsm <version>`` and exit (the version is looked up only then)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"hybridfbsm {_version()}")
        parser.exit()


_FMT = argparse.RawDescriptionHelpFormatter


def _check_numbers(args):
    """Every numeric option finite: ``nan`` or ``inf`` pass ``float`` but mean nothing (a ConfigError)."""
    for dest, value in vars(args).items():
        values = value if isinstance(value, list) else [value]
        for v in values:
            if isinstance(v, float) and not math.isfinite(v):
                shown = " ".join(f"{x:g}" for x in values)
                raise ConfigError(f"--{dest.replace('_', '-')} {shown}: expected a finite number")


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """A warning as one line on stderr (``hybridfbsm: warning: ...``; a dropped-data note as ``note: ...``),
    without Python's source location."""
    from .errors import DroppedDataNote

    text = " ".join(str(message).split())
    head = "note" if issubclass(category, DroppedDataNote) else "hybridfbsm: warning"
    if (head, text) in _SHOWN:  # e.g. a file read twice (its summary, then its data): said once
        return
    _SHOWN.add((head, text))
    print(f"{head}: {text}", file=sys.stderr if file is None else file, flush=True)


_SHOWN: set = set()


def _path_arg(text: str) -> str:
    """An output path given on the command line; an empty one is refused (it is not the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path; give a folder or file name ('.' for the current folder)")
    return text


def _sub(sub, name, help_, examples):
    return sub.add_parser(name, help=help_, description=help_[:1].upper() + help_[1:] + ".",
                          epilog="examples:\n" + "\n".join(f"  {e}" for e in examples), formatter_class=_FMT)


def _add_run(sub):
    r = _sub(sub, "run", "run a job file end to end and write the report",
             ["hybridfbsm run sample_data/shaft_hull_job.toml --out report"])
    r.add_argument("job", help="job file (TOML); its format is in docs/job.md")
    r.add_argument("--out", default=None, type=_path_arg,
                   help="report folder (default: the job's [output] folder, else 'report' beside the job file)")
    r.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    r.set_defaults(func=_cmd_run)

    o = _sub(sub, "operate", "operating response of a job across its [operation] speeds: peak level per output "
             "and order, the speed where it occurs, the dominant path",
             ["hybridfbsm operate sample_data/shaft_hull_job.toml",
              "hybridfbsm operate sample_data/shaft_hull_job.toml --json"])
    o.add_argument("job", help="job file (TOML) with [operation] and [[excitation]]; see docs/operating.md")
    o.add_argument("--json", action="store_true", help="print the peaks as JSON")
    o.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    o.set_defaults(func=_cmd_operate)

    i = _sub(sub, "identify", "estimate the job's [[identify]] bearing stiffnesses from the assembly test",
             ["hybridfbsm identify sample_data/shaft_hull_identify_job.toml",
              "hybridfbsm identify sample_data/shaft_hull_identify_job.toml --json"])
    i.add_argument("job", help="job file (TOML) with [[identify]] tables; see docs/bearing_id.md")
    i.add_argument("--json", action="store_true", help="print a JSON list of the estimates")
    i.set_defaults(func=_cmd_identify)

    t = _sub(sub, "tpa", "transfer path analysis: the job's [tpa] operational data inverted to bearing forces",
             ["hybridfbsm tpa sample_data/shaft_hull_tpa_job.toml",
              "hybridfbsm tpa sample_data/shaft_hull_tpa_job.toml --json"])
    t.add_argument("job", help="job file (TOML) with a [tpa] table; see docs/tpa.md")
    t.add_argument("--json", action="store_true", help="print the summary as JSON")
    t.set_defaults(func=_cmd_tpa)


def _add_files(sub):
    i = _sub(sub, "inspect", "summarise an FRF file (headers only where the format allows)",
             ["hybridfbsm inspect sample_data/hull_measured.uff", "hybridfbsm inspect big.h5 --json | jq .n_freq"])
    i.add_argument("file", help="FRF file: UFF (.uff/.unv), CSV (.csv) or HDF5 (.h5/.hdf5)")
    i.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    i.set_defaults(func=_cmd_inspect)

    c = _sub(sub, "convert", "convert an FRF file to another format (chosen by the output suffix)",
             ["hybridfbsm convert sample_data/hull_measured.uff hull.h5",
              "hybridfbsm convert hull.h5 hull.csv --kind receptance",
              "hybridfbsm convert in.uff out.uff --uff-format ascii --precision double --force"])
    c.add_argument("input", help="FRF file to read (UFF, CSV or HDF5; never modified)")
    c.add_argument("output", help="file to write: .uff/.unv, .csv or .h5/.hdf5 (refused if it exists)")
    c.add_argument("--kind", choices=KINDS, default=None,
                   help="convert the FRFs to this kind (a 0 Hz line is dropped when dividing by frequency)")
    c.add_argument("--force", action="store_true", help="replace an existing output file")
    c.add_argument("--uff-format", choices=["ascii", "binary"], default=None,
                   help="UFF output: 58 ASCII or 58b binary (default: as the input, ASCII for non-UFF inputs)")
    c.add_argument("--precision", choices=["single", "double"], default=None,
                   help="stored precision (default: as the input; UFF fields, HDF5 complex64/128, CSV digits)")
    c.set_defaults(func=_cmd_convert)

    pl = _sub(sub, "plot", "quick look at an FRF file: magnitude, phase and coherence where present",
              ["hybridfbsm plot sample_data/assembly_test.csv --outputs 1:+X,15:+X --inputs 1:+X --out fig.png",
               "hybridfbsm plot hull.h5 --outputs 101:+X --inputs 111:-X --fmin 10 --fmax 120"])
    pl.add_argument("file", help="FRF file (UFF, CSV or HDF5)")
    pl.add_argument("--outputs", default=None, help="comma-separated output DOF labels (default all)")
    pl.add_argument("--inputs", default=None, help="comma-separated input DOF labels (default all)")
    pl.add_argument("--out", default=None, type=_path_arg,
                    help="image file, .png/.pdf/.svg (default: <file stem>.png here; refused if it exists)")
    pl.add_argument("--fmin", type=float, default=None, help="lowest frequency drawn, Hz")
    pl.add_argument("--fmax", type=float, default=None, help="highest frequency drawn, Hz")
    pl.add_argument("--force", action="store_true", help="replace an existing image file (never the input)")
    pl.set_defaults(func=_cmd_plot)

    mo = _sub(sub, "modal", "identify the modes of an FRF file (pLSCF poles, automatic selection, LSFD shapes)",
              ["hybridfbsm modal sample_data/assembly_test.uff --band 2 250",
               "hybridfbsm modal sample_data/assembly_test.uff --band 20 130 --json | jq '.[].frequency_hz'",
               "hybridfbsm modal hammer.uff --plot diagram.png --shapes fit.uff"])
    mo.add_argument("file", help="FRF file: UFF (.uff/.unv), CSV (.csv) or HDF5 (.h5/.hdf5); never modified")
    mo.add_argument("--band", nargs=2, type=float, metavar=("LO", "HI"), default=None,
                    help="frequency band in Hz (default: every line above 0 Hz)")
    mo.add_argument("--json", action="store_true",
                    help="print a JSON list of modes: mode, frequency_hz, damping, mpc, mpd_deg, cluster_size, "
                         "participation")
    mo.add_argument("--plot", default=None, metavar="DIAGRAM.png",
                    help="write the stabilisation diagram to this image (.png/.pdf/.svg)")
    mo.add_argument("--shapes", default=None, metavar="OUT.uff|OUT.csv",
                    help="write the modes: UFF dataset 55, or a modal table CSV + <stem>_shapes.csv "
                         "(read back with importers.read_modal); mass-normalised when an input is also an output")
    mo.add_argument("--max-order", type=int, default=None,
                    help="highest model order of the diagram (default: about 320 poles at the top order, <= 60)")
    mo.add_argument("--weighting", choices=["rms", "coherence", "auto", "none"], default="rms",
                    help="pole-fit weighting: rms (default) = every output alike; coherence = by the FRF variance "
                         "(1 - g^2) / g^2 |H|^2 (docs/modal_id.md says when it helps); auto = coherence if present")
    mo.add_argument("--window-decay", type=float, default=0.0, metavar="SIGMA",
                    help="decay rate (1/s) of the exponential window the responses were measured with, "
                         "ln(1 / end value) / record length (e.g. 25 %% at the end of 4 s: 0.3466); the damping it "
                         "adds is taken out of the modes (default 0: no window)")
    mo.add_argument("--force", action="store_true", help="replace existing --plot / --shapes files (never the input)")
    mo.set_defaults(func=_cmd_modal)


def _add_model(sub):
    m = _sub(sub, "modes", "natural frequencies of a propeller-shaft configuration, beside Table 4",
             ["hybridfbsm modes sample_data/propeller_shaft.toml --fmax 200",
              "hybridfbsm modes sample_data/propeller_shaft.toml --json"])
    m.add_argument("config", help="shaft configuration (TOML), see docs/shaft_model.md")
    m.add_argument("--fmax", type=float, default=None, help="highest frequency listed, Hz (default: [modes] fmax)")
    m.add_argument("--json", action="store_true", help="print a JSON list of mode rows")
    m.add_argument("--speed-rpm", type=float, default=None, metavar="RPM",
                   help="shaft speed: list the complex modes at it with their whirl (forward, backward, none)")
    m.set_defaults(func=_cmd_modes)

    cb = _sub(sub, "campbell", "Campbell diagram of a propeller-shaft configuration: whirl frequencies against "
              "speed, engine-order lines and critical speeds",
              ["hybridfbsm campbell sample_data/propeller_shaft.toml --speeds 0 300 --plot campbell.png",
               "hybridfbsm campbell sample_data/propeller_shaft.toml --speeds 0 3000 --n 31 --orders 1 5 10 --json"])
    cb.add_argument("config", help="shaft configuration (TOML), see docs/shaft_model.md")
    cb.add_argument("--speeds", type=float, nargs=2, required=True, metavar=("LO", "HI"), help="speed range, rpm")
    cb.add_argument("--n", type=int, default=21, help="number of speeds (default 21)")
    cb.add_argument("--orders", type=float, nargs="+", default=None,
                    help="engine orders (default 1, Z and 2Z; Z = [propeller] n_blades)")
    cb.add_argument("--fmax", type=float, default=None,
                    help="highest frequency, Hz (default 1.25 x the highest order line at HI, at least 1.1 x the "
                         "3rd natural frequency)")
    cb.add_argument("--json", action="store_true", help="print one JSON object (modes and critical speeds)")
    cb.add_argument("--plot", default=None, metavar="FILE.png", help="write the diagram")
    cb.add_argument("--force", action="store_true", help="replace an existing --plot file")
    cb.set_defaults(func=_cmd_campbell)

    f = _sub(sub, "frf", "write the shaft model's FRFs at chosen DOFs",
             ["hybridfbsm frf sample_data/propeller_shaft.toml --out shaft.h5",
              "hybridfbsm frf sample_data/propeller_shaft.toml --out hub.uff --outputs propeller:+Y,"
              "stern_bearing:+Y --inputs propeller:+Y --fmin 1 --fmax 200 --df 0.25 --kind accelerance"])
    f.add_argument("config", help="shaft configuration (TOML)")
    f.add_argument("--out", required=True, type=_path_arg,
                   help="output file (.uff, .csv, .h5; refused if it exists); HDF5 is written chunk by chunk")
    f.add_argument("--outputs", default=None,
                   help="comma-separated DOF labels, node ids or layout names, e.g. 1:+X,stern_bearing:+Y "
                        "(default: [frf] outputs)")
    f.add_argument("--inputs", default=None, help="comma-separated DOF labels (default: [frf] inputs)")
    f.add_argument("--fmin", type=float, default=None, help="first line, Hz (with --fmax and --df; default [frf])")
    f.add_argument("--fmax", type=float, default=None, help="last line, Hz")
    f.add_argument("--df", type=float, default=None, help="line spacing, Hz (> 0)")
    f.add_argument("--kind", choices=KINDS, default=None, help="FRF kind (default: [frf] kind, else receptance)")
    f.add_argument("--speed-rpm", type=float, default=None, metavar="RPM",
                   help="shaft speed: the shaft spins (gyroscopic terms) and bearing tables are read at it "
                        "(default: [shaft] speed_rpm, else standstill)")
    f.add_argument("--force", action="store_true", help="replace an existing output file (never an input)")
    f.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    f.set_defaults(func=_cmd_frf)

    d = _sub(sub, "dofs", "list node numbers, names and coordinates of a shaft configuration or an FRF file",
             ["hybridfbsm dofs sample_data/propeller_shaft.toml",
              "hybridfbsm dofs sample_data/hull_measured.h5 --json"])
    d.add_argument("file", help="shaft configuration (.toml: nodes with layout names) or FRF file (its DOFs)")
    d.add_argument("--json", action="store_true", help="print one JSON object")
    d.set_defaults(func=_cmd_dofs)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    p = argparse.ArgumentParser(prog="hybridfbsm", description="Hybrid FRF-based substructuring of propeller "
                                "shaft lines: measured hull FRFs + a modelled shaft, coupled at the bearings.",
                                epilog="run 'hybridfbsm COMMAND --help' for a command's options and examples; "
                                "docs/cli.md has worked examples")
    p.add_argument("--version", action=_VersionAction, help="print the version and exit")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_run(sub)
    _add_files(sub)
    _add_model(sub)
    return p


#: BLAS thread pools the CLI sizes to one thread (unless the environment sets them)
BLAS_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS")


def single_thread_blas():
    """One BLAS thread per process, unless the environment says otherwise; before numpy loads.

    A job makes many small linear-algebra calls (per-line SVDs and solves
    of a few dozen rows) and draws its figures in worker processes: BLAS
    threads gain nothing there and, on a busy machine, spin against each
    other and the workers (the sample job took twice the CPU time with
    OpenBLAS's default threads on two cores). Without effect once numpy is
    loaded.
    """
    if "numpy" not in sys.modules:
        for var in BLAS_THREAD_VARS:
            os.environ.setdefault(var, "1")


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    import warnings

    single_thread_blas()
    args = build_parser().parse_args(argv)
    shown, warnings.showwarning = warnings.showwarning, _show_warning
    try:
        _check_numbers(args)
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
    finally:
        warnings.showwarning = shown


def _ignore_sigint_at_exit() -> None:
    """Ignore SIGINT from the start of the interpreter's exit on (registered once per process).

    threading's exit hooks run first in that exit, latest registered first: before the threads,
    then the worker pools (concurrent.futures registers its join there) are waited for, and before
    atexit's handlers. Only then: a Python session that catches the SystemExit of :func:`entry`
    (``%run -m hybridfbsm`` in Jupyter) keeps its Ctrl-C.
    """
    import signal
    import threading

    if _EXIT_HOOK:
        return

    def ignore():
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)

    register = getattr(threading, "_register_atexit", None)  # private, since Python 3.9; atexit runs too late
    try:
        register(ignore)
    except (TypeError, RuntimeError):  # gone in some future Python, or the exit has begun: atexit then
        import atexit

        atexit.register(ignore)
    _EXIT_HOOK.append(ignore)


_EXIT_HOOK: list = []


def entry() -> None:
    """The program (``hybridfbsm``, ``python -m hybridfbsm``): :func:`main`, then exit with its code.

    Once the command has finished, a Ctrl-C can only hit the interpreter's own exit (worker pools
    joined by atexit handlers), which would end the process by the signal with nothing said: from
    the start of that exit on it is ignored, so the exit code is the command's. The calling
    process's SIGINT handler is left as it was until then.
    """
    code = main()
    _ignore_sigint_at_exit()
    sys.exit(code)


if __name__ == "__main__":
    entry()
