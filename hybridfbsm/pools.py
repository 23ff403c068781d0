"""Worker process pools that stop cleanly on Ctrl-C.

A terminal sends Ctrl-C (SIGINT) to every process of a command. Pool
workers that died of it printed their tracebacks, and could die holding a
lock of the pool's queues, so that shutting the pool down hung (a figure
worker defunct, the other blocked on a pipe). The workers of
:func:`new_pool` ignore SIGINT: the parent gets the KeyboardInterrupt and
stops them with :func:`close_pool`. Only the standard library is imported.
"""
from __future__ import annotations

import contextlib


def _start_worker(parent: int, initializer, initargs):
    """Worker start: ignore SIGINT (the parent stops the workers), then the caller's initializer.

    On Linux the worker is also told to end when its parent does (a parent
    killed outright cannot stop it, and a worker ignoring Ctrl-C would stay).
    """
    import os
    import signal
    import sys

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
        if os.getppid() != parent:  # the parent ended before that
            os._exit(1)
    if initializer is not None:
        initializer(*initargs)


@contextlib.contextmanager
def sigint_blocked():
    """SIGINT held back in this thread, and in the processes it forks and the threads it starts meanwhile.

    A Ctrl-C that comes meanwhile is raised (KeyboardInterrupt) on leaving.
    """
    import signal

    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def new_pool(workers: int, context=None, initializer=None, initargs=()):
    """A ``ProcessPoolExecutor`` of ``workers`` processes that ignore SIGINT, all started now.

    SIGINT is blocked while the workers are started (and the pool's threads,
    which keep it blocked), so no worker sees one before it ignores it.

    Parameters
    ----------
    workers : int
    context : multiprocessing context, optional
        Start method (default: multiprocessing's).
    initializer, initargs
        Run in each worker after it ignores SIGINT.
    """
    import os
    from concurrent.futures import ProcessPoolExecutor

    with sigint_blocked():
        pool = ProcessPoolExecutor(workers, mp_context=context, initializer=_start_worker,
                                   initargs=(os.getpid(), initializer, tuple(initargs)))
        for _ in range(workers):
            pool.submit(int)  # start every worker (and the pool's manager thread) now
    return pool


def close_pool(pool, abort: bool = False, timeout: float = 2.0):
    """Shut a pool of :func:`new_pool` down; with ``abort`` (an error, Ctrl-C) stop its workers at once.

    Aborting terminates the workers (one may still be computing for
    seconds), waits up to ``timeout`` seconds for them, kills any left, and
    keeps the pool's queue thread from being waited for: it may be blocked
    writing to a pipe that no worker reads any more. The futures left fail
    with BrokenProcessPool. Do not cancel them first (``Executor.map``'s
    iterator does when interrupted): Python 3.11's pool then fails with
    InvalidStateError in its own thread.
    """
    if not abort:
        pool.shutdown(wait=True, cancel_futures=True)
        return
    import time

    # ProcessPoolExecutor has no terminate() before Python 3.14 (terminate_workers): its processes are private
    procs = list((getattr(pool, "_processes", None) or {}).values())
    queue = getattr(pool, "_call_queue", None)
    if queue is not None:
        queue.cancel_join_thread()
    for p in procs:
        with contextlib.suppress(OSError, ValueError, AttributeError):
            p.terminate()
    deadline = time.monotonic() + timeout
    for p in procs:
        with contextlib.suppress(OSError, ValueError, AttributeError):
            p.join(max(0.0, deadline - time.monotonic()))
            if p.is_alive():
                p.kill()
                p.join(1.0)
    thread = getattr(pool, "_executor_manager_thread", None)
    pool.shutdown(wait=False)
    if thread is not None:
        thread.join(max(0.1, deadline - time.monotonic()))


__all__ = ["new_pool", "close_pool", "sigint_blocked"]
