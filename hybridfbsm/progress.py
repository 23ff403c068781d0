"""Progress lines for long steps: done/total, elapsed and remaining time.

>>> import sys
>>> now = [0.0]                                    # a clock the example sets by hand (s)
>>> bar = Progress(4, "frf", unit="chunks", stream=sys.stdout, interval=0.0, clock=lambda: now[0])
>>> now[0] = 3.0; bar.advance()
frf: 1/4 chunks (25%), elapsed 3.0 s, remaining 9.0 s
>>> now[0] = 6.0; bar.advance()
frf: 2/4 chunks (50%), elapsed 6.0 s, remaining 6.0 s

On stderr (the default stream), at most one line per ``interval`` seconds.

The remaining time is the elapsed time scaled by the work left (a plain
linear estimate). A disabled progress (``enabled=False``) prints nothing, so
callers need no ``if`` around it.
"""
from __future__ import annotations

import sys
import time


def format_seconds(seconds: float) -> str:
    """``"4.3 s"``, ``"2 min 05 s"`` or ``"1 h 02 min"`` for a duration in seconds."""
    if seconds != seconds or seconds < 0:  # NaN or negative: unknown
        return "?"
    if seconds < 60:
        return f"{seconds:.1f} s"
    minutes, sec = divmod(int(round(seconds)), 60)
    if minutes < 60:
        return f"{minutes} min {sec:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"


class Progress:
    """Report progress of a step with a known total on a text stream.

    Parameters
    ----------
    total : int
        Units of work in the step (> 0).
    label : str
        What is being done, printed first (e.g. ``"frf"``).
    unit : str
        Name of a unit of work (e.g. ``"chunks"``, ``"lines"``).
    stream : file-like, optional
        Where lines go (default: ``sys.stderr`` at the time of printing).
    enabled : bool
        Print nothing when False.
    interval : float
        Least time between two lines, s (the last line is always printed).
    clock : callable
        Time source in seconds (``time.monotonic``; tests pass their own).
    """

    def __init__(self, total: int, label: str, *, unit: str = "steps", stream=None, enabled: bool = True,
                 interval: float = 1.0, clock=time.monotonic):
        if total <= 0:
            raise ValueError(f"progress total must be > 0, got {total}")
        self.total, self.label, self.unit = int(total), label, unit
        self.stream, self.enabled, self.interval, self.clock = stream, enabled, interval, clock
        self.done = 0
        self.start = clock()
        self._last = None

    def line(self) -> str:
        """The current progress line (without a line end)."""
        elapsed = self.clock() - self.start
        frac = self.done / self.total
        remaining = elapsed * (1 - frac) / frac if frac > 0 else float("nan")
        return (f"{self.label}: {self.done}/{self.total} {self.unit} ({100 * frac:.0f}%), "
                f"elapsed {format_seconds(elapsed)}, remaining {format_seconds(remaining)}")

    def advance(self, n: int = 1) -> None:
        """Count ``n`` more units done; print a line if ``interval`` has passed (or the step is complete)."""
        self.done = min(self.total, self.done + n)
        now = self.clock()
        if self.done >= self.total or self._last is None or now - self._last >= self.interval:
            self._emit(now)

    def finish(self) -> None:
        """Mark the step complete (prints the final line once)."""
        if self.done < self.total:
            self.done = self.total
            self._emit(self.clock())

    def _emit(self, now: float) -> None:
        self._last = now
        if self.enabled:
            print(self.line(), file=self.stream or sys.stderr, flush=True)
