"""The library leaves the calling process's SIGINT as it found it (a Python or Jupyter session keeps
its Ctrl-C): the program's entry called in-process, pools started, failing or started from a thread.

The truth is ``signal.getsignal(signal.SIGINT)`` (and the thread's signal mask) before and after.
The entry's tests start from Python's own handler (``sigint_default``, tests/conftest.py): from an
ignored SIGINT, which the suite may inherit, they could not see it changed.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import pytest

from hybridfbsm import cli
from hybridfbsm.pools import close_pool, new_pool, sigint_blocked

ROOT = Path(__file__).resolve().parents[1]


def _mask() -> set:
    return set(signal.pthread_sigmask(signal.SIG_BLOCK, []))


def test_the_entry_called_in_process_leaves_sigint_as_it_was(tmp_path, monkeypatch, sigint_default):
    """``%run -m hybridfbsm ...`` in Jupyter, or a caller catching SystemExit: Ctrl-C still works after."""
    before = signal.getsignal(signal.SIGINT)
    monkeypatch.setattr(sys, "argv", ["hybridfbsm", "inspect", str(tmp_path / "missing.csv")])
    with pytest.raises(SystemExit) as exc:
        cli.entry()
    assert exc.value.code == 2  # the command ran (and failed on the missing file)
    assert signal.getsignal(signal.SIGINT) is before


def test_the_program_ignores_sigint_during_the_interpreters_exit(tmp_path, sigint_default):
    """The program's exit (pools joined) ignores Ctrl-C: an atexit probe, which runs after the pools are
    joined, sees SIG_IGN; before the exit the handler was Python's."""
    code = ("import atexit, signal, sys; from hybridfbsm import cli; "
            "atexit.register(lambda: print('at exit', signal.getsignal(signal.SIGINT), flush=True)); "
            f"sys.argv = ['hybridfbsm', 'inspect', {str(tmp_path / 'missing.csv')!r}]; "
            "print('before', signal.getsignal(signal.SIGINT), flush=True); cli.entry()")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout.splitlines() == [f"before {signal.default_int_handler}", f"at exit {signal.SIG_IGN}"]


def test_a_pool_leaves_sigint_and_the_mask_as_they_were():
    before, mask = signal.getsignal(signal.SIGINT), _mask()
    pool = new_pool(2)
    try:
        assert pool.submit(int, "7").result() == 7
    finally:
        close_pool(pool)
    assert signal.getsignal(signal.SIGINT) is before and _mask() == mask


def _fail():
    raise RuntimeError("initializer failed")


def test_a_pool_whose_workers_fail_to_start_leaves_sigint_and_the_mask_as_they_were():
    before, mask = signal.getsignal(signal.SIGINT), _mask()
    with pytest.raises(BrokenProcessPool):
        pool = new_pool(2, initializer=_fail)
        try:
            pool.submit(int, "7").result()
        finally:
            close_pool(pool, abort=True)
    assert signal.getsignal(signal.SIGINT) is before and _mask() == mask


def test_an_interrupt_inside_sigint_blocked_leaves_the_mask_as_it_was():
    mask = _mask()
    with pytest.raises(KeyboardInterrupt), sigint_blocked():
        assert signal.SIGINT in _mask()
        raise KeyboardInterrupt
    assert _mask() == mask


def test_a_pool_started_from_a_thread_leaves_the_main_threads_sigint_as_it_was():
    before, mask = signal.getsignal(signal.SIGINT), _mask()
    got = []

    def run():
        pool = new_pool(1)
        try:
            got.append(pool.submit(int, "3").result())
        finally:
            close_pool(pool, abort=True)

    t = threading.Thread(target=run)
    t.start()
    t.join(60)
    assert got == [3]
    assert signal.getsignal(signal.SIGINT) is before and _mask() == mask
