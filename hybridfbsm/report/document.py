"""The :class:`Report` document: sections of text, tables and figures, written in one go.

Figures are kept as drawing functions with their data and drawn when the
report is written (in a process pool when there are several); the folder is
written under a temporary name and renamed into place (:mod:`.files`).
"""
from __future__ import annotations

import base64
import html
import io
import json
import os
import shutil
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from ..pools import close_pool, new_pool
from .files import MANIFEST, _sha256, _swap, check_target

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1100px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.6em;border-bottom:2px solid #2a6;padding-bottom:.2em}h2{font-size:1.25em;margin-top:1.8em;
color:#264}table{border-collapse:collapse;font-size:.85em;margin:.6em 0}td,th{border:1px solid #ccc;
padding:.25em .6em;text-align:right}th{background:#eef5ee}td:first-child,th:first-child{text-align:left}
img{max-width:100%;border:1px solid #ddd;margin:.4em 0}.note{color:#555;font-size:.9em}
.warn{background:#fff4e0;border-left:4px solid #e90;padding:.4em .8em}nav a{margin-right:1em}
"""


@dataclass
class Report:
    """Collects sections, then writes them.

    Parameters
    ----------
    title : str
        Title of the page.
    summary : dict, optional
        The numbers of the report (written as ``summary.json``); sections add to it.
    """

    title: str
    _blocks: list = field(default_factory=list)
    _figures: dict = field(default_factory=dict)
    _tables: dict = field(default_factory=dict)
    summary: dict = field(default_factory=dict)
    _files: dict = field(default_factory=dict)

    def attach(self, name: str, write):
        """Add data files to the folder: ``write(folder)`` writes them (e.g. the exported prediction)."""
        self._files[name] = write

    def heading(self, text: str):
        """Start a section (listed in the page's navigation bar)."""
        self._blocks.append(("h2", text))

    def text(self, text: str, css: str = ""):
        """A paragraph; ``css`` "note" or "warn" styles it."""
        self._blocks.append(("p", (text, css)))

    def figure(self, name: str, draw, caption: str = "", *args, **kwargs):
        """Add a figure (saved as ``name``.png and embedded).

        ``draw`` is a matplotlib figure, or a function (module level, so that
        a worker process can run it) that makes one from ``args`` and
        ``kwargs``; a function is called when the report is written.
        """
        self._figures[name] = draw if not callable(draw) else (draw, args, kwargs)
        self._blocks.append(("img", (name, caption)))

    def render_figures(self, workers=None) -> dict:
        """PNG bytes of every figure; drawn in ``workers`` processes (default: up to 2).

        ``workers`` may also be a running pool (:func:`figure_pool`), which is used and left open.
        """
        todo = {k: v for k, v in self._figures.items() if not isinstance(v, bytes)}
        if hasattr(workers, "submit"):
            self._figures.update(_draw_in(workers, todo))
            return dict(self._figures)
        workers = min(2, os.cpu_count() or 1, len(todo)) if workers is None else workers
        if workers > 1 and len(todo) > 2:
            pool = new_pool(workers, _context())
            try:
                pngs = _draw_in(pool, todo)
            finally:
                close_pool(pool, abort=sys.exc_info()[0] is not None)
        else:
            pngs = {k: _png(v) for k, v in todo.items()}
        self._figures.update(pngs)
        return dict(self._figures)

    #: tables with more rows than this are linked, not shown inline (the report reads at a glance)
    MAX_INLINE_ROWS = 40

    def table(self, name: str, frame, caption: str = "", float_format="{:.4g}", inline: bool | None = None):
        """Add a table: saved as ``tables/name.csv``, shown inline when short.

        ``inline=None`` shows it when it has at most :attr:`MAX_INLINE_ROWS`
        rows; ``inline=False`` always links it (per-value tables such as a
        sweep's every peak at every value).
        """
        self._tables[name] = frame
        show = len(frame) <= self.MAX_INLINE_ROWS if inline is None else bool(inline)
        self._blocks.append(("table", (name, caption, float_format, show)))

    def _html(self) -> str:
        parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(self.title)}</title>"
                 f"<style>{_CSS}</style></head><body><h1>{html.escape(self.title)}</h1>"]
        heads = [b[1] for b in self._blocks if b[0] == "h2"]
        if heads:
            parts.append("<nav>" + "".join(f"<a href='#s{i}'>{html.escape(h)}</a>" for i, h in enumerate(heads))
                         + "</nav>")
        n_head = 0
        for kind, payload in self._blocks:
            if kind == "h2":
                parts.append(f"<h2 id='s{n_head}'>{html.escape(payload)}</h2>")
                n_head += 1
            elif kind == "p":
                text, css = payload
                parts.append(f"<p class='{css}'>{html.escape(text)}</p>")
            elif kind == "img":
                name, caption = payload
                b64 = base64.b64encode(self._figures[name]).decode()
                parts.append(f"<figure><img alt='{html.escape(name)}' src='data:image/png;base64,{b64}'>"
                             f"<figcaption class='note'>{html.escape(caption)}</figcaption></figure>")
            elif kind == "table":
                name, caption, ffmt, show = payload
                link = f"<a href='tables/{html.escape(name)}.csv'>tables/{html.escape(name)}.csv</a>"
                if show:
                    table = self._tables[name].to_html(index=False, float_format=ffmt.format, na_rep="",
                                                       border=0)
                    parts.append(f"{table}<p class='note'>{html.escape(caption)} ({link})</p>")
                else:
                    n = len(self._tables[name])
                    parts.append(f"<p class='note'>{html.escape(caption)}: {n} rows in {link} (not shown "
                                 "here).</p>")
        parts.append("</body></html>")
        return "\n".join(parts)

    def write(self, out_dir: str | os.PathLike, workers: int | None = None) -> Path:
        """Write report.html, figures/*.png, tables/*.csv and summary.json.

        The folder is built under a temporary name and renamed at the end;
        an existing folder of the same name is replaced only then. ``workers``
        as in :meth:`render_figures`.
        """
        out = check_target(out_dir, keep_extra=True)  # what appeared since the first check is kept by the swap
        self.render_figures(workers)
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
        tmp.chmod(0o755)
        try:
            (tmp / "figures").mkdir()
            (tmp / "tables").mkdir()
            for name, png in self._figures.items():
                (tmp / "figures" / f"{name}.png").write_bytes(png)
            for name, frame in self._tables.items():
                frame.to_csv(tmp / "tables" / f"{name}.csv", index=False)
            for write in self._files.values():
                write(tmp)
            (tmp / "summary.json").write_text(json.dumps(_strict(self.summary), indent=2, default=_plain,
                                                         allow_nan=False))
            (tmp / "report.html").write_text(self._html(), encoding="utf-8")
            files = {p.relative_to(tmp).as_posix(): _sha256(p) for p in sorted(tmp.rglob("*")) if p.is_file()}
            (tmp / MANIFEST).write_text(json.dumps({"written_by": "hybridfbsm", "files": files}, indent=1))
            if out.exists():
                _swap(tmp, out)
            else:
                tmp.rename(out)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return out / "report.html"



def _draw_in(pool, todo: dict) -> dict:
    """Name -> PNG bytes of each figure spec of ``todo``, drawn in ``pool``.

    Not ``pool.map``: on an interrupt its iterator cancels the futures left,
    while the pool's own thread, finding its workers stopped, sets their
    exceptions; Python 3.11's pool then fails with InvalidStateError.
    """
    futures = [pool.submit(_png, spec) for spec in todo.values()]
    return dict(zip(todo, (f.result() for f in futures), strict=True))


def _warm():
    """Worker start: import the drawing stack once, while the job still computes."""
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401


def figure_pool(workers: int | None = None):
    """A started pool of figure workers (None on one core), for :func:`render` after a computation.

    Started before the job computes, the workers import matplotlib in
    parallel with it; the caller closes it with :func:`close_pool`.
    """
    workers = min(2, os.cpu_count() or 1) if workers is None else workers
    if workers < 2:
        return None
    return new_pool(workers, _context(), initializer=_warm)


def _context():
    """Start method of the figure workers: fork where available (cheap, inherits the imports)."""
    import multiprocessing

    return multiprocessing.get_context("fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn")


#: resolution of the PNG figures (dots per inch)
DPI = 110


#: zlib level of the PNG figures: 6 (the default) costs a third of the drawing time for 5 % smaller files
PNG_COMPRESSION = 3


def _png(spec) -> bytes:
    """PNG bytes of a figure, or of ``(draw, args, kwargs)`` drawn first."""
    fig = spec[0](*spec[1], **spec[2]) if isinstance(spec, tuple) else spec
    _plain_powers(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, pil_kwargs={"compress_level": PNG_COMPRESSION})
    return buf.getvalue()


_SUPERSCRIPT = str.maketrans("-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079")


def _power_label(value: float, pos=None) -> str:
    """A log-axis tick label as plain text: ``10\u207b\u2076``, ``2\u00d710\u00b3``."""
    import math

    if not value > 0:
        return ""
    exp = math.floor(math.log10(value) + 1e-9)
    mantissa = value / 10.0 ** exp
    power = "10" + str(exp).translate(_SUPERSCRIPT)
    return power if abs(mantissa - 1) < 1e-6 else f"{mantissa:.3g}\u00d7{power}"


def _plain_powers(fig):
    """Label the decades of log axes as plain text instead of matplotlib's mathtext.

    Each distinct mathtext label is parsed (pyparsing) once per process:
    about a seventh of the report's drawing time, for the same look.
    """
    from matplotlib.ticker import FuncFormatter, LogFormatterSciNotation

    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() == "log" and type(axis.get_major_formatter()) is LogFormatterSciNotation:
                axis.set_major_formatter(FuncFormatter(_power_label))



def _plain(obj):
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"cannot write {type(obj).__name__} to JSON")


def _strict(obj):
    """NaN and infinities as null, so that summary.json is strict JSON."""
    import math

    import numpy as np

    if isinstance(obj, dict):
        return {k: _strict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_strict(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _strict(obj.tolist())
    if isinstance(obj, (float, np.floating)) and not math.isfinite(obj):
        return None
    return obj
