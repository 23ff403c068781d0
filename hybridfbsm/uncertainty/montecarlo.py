"""Seeded Monte Carlo over the measured FRFs, on local processes or a Dask cluster.

Sample ``k`` draws its noise from ``numpy.random.default_rng(children[k])``
with ``children = SeedSequence(seed).spawn(n_samples)``: each sample depends
only on the seed and its index, never on the chunking or the number of
workers, and the results are returned in sample order.
"""
from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, SchedulerError
from .model import HybridModel, connector_forces

__all__ = ["SchedulerError", "CoupledFRFs", "ConnectorForces", "perturbed", "monte_carlo", "stderr_progress"]


@dataclass(frozen=True)
class CoupledFRFs:
    """Statistic: the coupled FRF values (n_f, n_out, n_in) of one sample.

    Parameters
    ----------
    outputs, inputs : tuples of global DOF labels
    kind : str
        Kind of the result (SI).
    """

    outputs: tuple
    inputs: tuple
    kind: str = "receptance"

    def __call__(self, model: HybridModel, measured) -> np.ndarray:
        """Coupled values for the measured FRF ``measured``."""
        return model.couple(list(self.outputs), list(self.inputs), kind=self.kind, measured=measured).data


@dataclass(frozen=True)
class ConnectorForces:
    """Statistic: connector forces (n_f, m, n_in) of one sample, N/N.

    Parameters
    ----------
    inputs : tuple of global DOF labels
    """

    inputs: tuple

    def __call__(self, model: HybridModel, measured) -> np.ndarray:
        """Connector forces for the measured FRF ``measured``."""
        return connector_forces(model, list(self.inputs), measured)[1]


def perturbed(model: HybridModel, variance: np.ndarray, rng: np.random.Generator, *, sigma: np.ndarray | None = None):
    """The measured FRF plus complex-circular Gaussian noise of variance ``variance``.

    ``sigma = sqrt(variance / 2)`` may be given precomputed. The real and
    imaginary parts of each entry are consecutive standard normals of ``rng``.
    """
    sigma = np.sqrt(np.asarray(variance, float) / 2.0) if sigma is None else sigma
    z = rng.standard_normal(sigma.shape + (2,)).view(np.complex128)[..., 0]
    z *= sigma
    z += model.measured.data
    return model.with_data(z)


def _run_chunk(model, variance, statistic, seeds) -> list:
    sigma = np.sqrt(variance / 2.0)
    return [statistic(model, perturbed(model, variance, np.random.default_rng(s), sigma=sigma)) for s in seeds]


_WORKER = {}


def _init_worker(model, variance, statistic):
    _WORKER.update(model=model, variance=variance, statistic=statistic)


def _worker_chunk(seeds) -> list:
    return _run_chunk(_WORKER["model"], _WORKER["variance"], _WORKER["statistic"], seeds)


def stderr_progress(done: int, total: int, elapsed: float):
    """Default progress: one stderr line per chunk with count, elapsed and remaining seconds."""
    left = elapsed / done * (total - done) if done else float("nan")
    print(f"monte carlo: {done}/{total} samples, {elapsed:.1f} s elapsed, ~{left:.1f} s left",
          file=sys.stderr, flush=True)


def _connect(scheduler, timeout: float):
    try:
        from dask.distributed import Client
    except ImportError:
        raise ConfigError("a Dask scheduler was given but dask.distributed is not installed: "
                          "pip install 'hybridfbsm[dask]'") from None
    if not isinstance(scheduler, str):
        return scheduler, False  # a Client already
    try:
        return Client(scheduler, timeout=timeout, set_as_default=False), True
    except (OSError, TimeoutError) as exc:
        raise SchedulerError(f"Dask scheduler {scheduler!r} cannot be reached within {timeout:g} s "
                             f"({type(exc).__name__}: {exc})") from None


def _run_dask(client, model, variance, statistic, chunks, report):
    from dask.distributed import as_completed

    m, v, s = client.scatter([model, variance, statistic], broadcast=True)
    futures = [client.submit(_run_chunk, m, v, s, c, pure=False) for c in chunks]
    index = {f.key: k for k, f in enumerate(futures)}
    results = [None] * len(chunks)
    for fut in as_completed(futures, loop=client.loop):
        results[index[fut.key]] = fut.result()
        report(len(chunks[index[fut.key]]))
    return results


def _run_local(model, variance, statistic, chunks, workers, report):
    if workers <= 1 or len(chunks) == 1:
        results = []
        for c in chunks:
            results.append(_run_chunk(model, variance, statistic, c))
            report(len(c))
        return results
    from ..pools import close_pool, new_pool

    pool = new_pool(workers, initializer=_init_worker, initargs=(model, variance, statistic))  # Ctrl-C: one line
    try:
        futures = [pool.submit(_worker_chunk, c) for c in chunks]  # not map: see close_pool
        results = []
        for c, fut in zip(chunks, futures, strict=True):
            results.append(fut.result())
            report(len(c))
    finally:
        close_pool(pool, abort=sys.exc_info()[0] is not None)
    return results


def monte_carlo(model: HybridModel, variance: np.ndarray, statistic: Callable, n_samples: int, seed: int = 0, *,
                chunk_size: int = 10, workers: int | None = None, scheduler=None, connect_timeout: float = 5.0,
                progress: Callable | bool | None = None) -> list:
    """Evaluate ``statistic`` on ``n_samples`` perturbed copies of the measured FRF.

    Parameters
    ----------
    model : HybridModel
    variance : (n_f, n_out, n_in) float array
        ``E|dH|^2`` per measured entry (complex-circular Gaussian errors).
    statistic : callable ``(model, measured_frf) -> object``
        Picklable (a module-level function or e.g. :class:`CoupledFRFs`).
    n_samples : int
    seed : int
        Seed of the ``SeedSequence`` spawned per sample.
    chunk_size : int
        Samples per task.
    workers : int, optional
        Local worker processes (default: the CPU count; 1 runs in this process).
    scheduler : str or dask.distributed.Client, optional
        Dask scheduler address (``"tcp://host:8786"``) or client: run there.
    connect_timeout : float
        Seconds to wait for the scheduler before :class:`SchedulerError`.
    progress : callable ``(done, total, elapsed_s)``, True, or None
        Progress callback; True prints lines on stderr (:func:`stderr_progress`).

    Returns
    -------
    list
        ``statistic`` of each sample, in sample order.
    """
    if int(n_samples) != n_samples or n_samples < 1:
        raise ConfigError(f"monte carlo: n_samples must be an integer >= 1, got {n_samples!r}")
    variance = np.asarray(variance, float)
    if variance.shape != model.measured.shape:
        raise ConfigError(f"monte carlo: variance shape {variance.shape} differs from the measured FRF's "
                          f"{model.measured.shape}")
    client, own = (None, False) if scheduler is None else _connect(scheduler, connect_timeout)
    seeds = np.random.SeedSequence(seed).spawn(int(n_samples))
    chunks = [seeds[k:k + chunk_size] for k in range(0, len(seeds), chunk_size)]
    callback = stderr_progress if progress is True else progress
    start, done = time.perf_counter(), [0]

    def report(n):
        done[0] += n
        if callback:
            callback(done[0], int(n_samples), time.perf_counter() - start)

    try:
        if client is not None:
            results = _run_dask(client, model, variance, statistic, chunks, report)
        else:
            n_workers = (os.cpu_count() or 1) if workers is None else int(workers)
            results = _run_local(model, variance, statistic, chunks, min(n_workers, len(chunks)), report)
    finally:
        if own:
            client.close()
    return [r for chunk in results for r in chunk]
