"""Executors: where trials run. Each maps a worker function over payloads and yields the
results as they complete (any order; the store and the DataFrame sort them).

- ``inline`` (``workers=0``): in the calling process, one after the other (debugging, tests).
- ``local``: a process pool of K workers (``spawn`` start method: no state inherited from the
  parent, so a trial's result cannot depend on what ran before it in the parent; each worker
  pins torch and the BLAS libraries to one thread, which keeps results independent of the
  machine's core count and gives K-fold throughput). A worker is replaced by a fresh one after
  ``max_trials_per_worker`` trials (:data:`DEFAULT_MAX_TRIALS_PER_WORKER`; 0 = never): a long
  run's workers otherwise only grow (rerun 0.41 keeps ~2 MB per written recording, 3x the
  file, and the per-scale caches fill), and a fresh worker costs ~50 s of warm-up. Used as a
  context manager it stops its workers when the block is left by an exception, SIGTERM
  included (``kill``, a scheduler's stop; turned into ``SystemExit`` while the pool runs): the
  default SIGTERM ended the parent alone and left the spawned workers behind, idle, ~0.8 GB each.
  Stored trials stay stored; ``run --resume`` runs the rest.
- ``ray``: every trial a Ray task on an existing cluster (``address``, e.g. ``10.0.0.5:6379`` or
  ``ray://head:10001``) or on a local one started on the fly (``address=None``); Ray is imported
  only here, and a missing Ray raises an error naming the ``ray`` extra.

This module imports nothing heavy at import time (spawned workers import it first).
"""

from __future__ import annotations

import abc
import logging
import os
import signal
import threading
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from photohoi_bench.core.errors import OptionalDependencyError, SchemaError

logger = logging.getLogger(__name__)

__all__ = ["DEFAULT_MAX_TRIALS_PER_WORKER", "EXECUTORS", "Executor", "InlineExecutor", "LocalExecutor", "RayExecutor", "make_executor"]

EXECUTORS = ("local", "ray")
#: environment of every worker: one thread per library, so K workers use K cores
WORKER_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
#: Ray: tasks kept in flight per CPU of the cluster (bounded, so that a 2,000-trial run does not
#: hand the scheduler 2,000 tasks at once and a Ctrl-C loses little work)
RAY_IN_FLIGHT_PER_CPU = 2
#: trials after which a local worker is replaced (measured: a worker then peaks at ~5.5 GB running
#: PhotoHOI variants with failures recorded, against 8 GB and growing after 70 min without it)
DEFAULT_MAX_TRIALS_PER_WORKER = 500
RAY_CPUS_PER_TRIAL = 1
#: seconds to wait for a terminated local worker to exit
WORKER_JOIN_TIMEOUT_S = 10.0


def init_worker() -> None:
    """Worker initialiser: one thread for torch and BLAS (see the module docstring)."""
    for k, v in WORKER_THREAD_ENV.items():
        os.environ.setdefault(k, v)
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover - torch is a core dependency
        pass


class Executor(abc.ABC):
    """Runs ``fn(payload)`` for every payload; yields the return values as they complete."""

    name: str = ""

    @abc.abstractmethod
    def imap_unordered(self, fn: Callable[[Any], Any], payloads: Iterable[Any]) -> Iterator[Any]:
        ...

    def close(self) -> None:
        """Release workers (idempotent)."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class InlineExecutor(Executor):
    """In the calling process, in order."""

    name = "inline"

    def imap_unordered(self, fn, payloads):
        for p in payloads:
            yield fn(p)


class LocalExecutor(Executor):
    """A pool of ``workers`` spawned processes, each replaced after ``max_trials_per_worker``
    trials (0: never)."""

    name = "local"

    def __init__(self, workers: int, max_trials_per_worker: int = DEFAULT_MAX_TRIALS_PER_WORKER) -> None:
        if workers < 1:
            raise SchemaError(f"workers: expected >= 1 for the local process pool, got {workers}")
        if max_trials_per_worker < 0:
            raise SchemaError(f"max_trials_per_worker: expected >= 0, got {max_trials_per_worker}")
        self.workers = int(workers)
        self.max_trials_per_worker = int(max_trials_per_worker)
        self._pool = None
        self._children_before: set[int] = set()
        self._sigterm = None

    def __enter__(self) -> LocalExecutor:
        if threading.current_thread() is threading.main_thread():  # signal handlers live in the main thread
            self._sigterm = signal.signal(signal.SIGTERM, _raise_system_exit)
        return self

    def __exit__(self, exc_type, *exc) -> None:
        try:
            if exc_type is not None:
                self.terminate()
            self.close()
        finally:
            if self._sigterm is not None:
                signal.signal(signal.SIGTERM, self._sigterm)
                self._sigterm = None

    def imap_unordered(self, fn, payloads):
        import concurrent.futures as cf
        import multiprocessing as mp

        self._children_before = {p.pid for p in mp.active_children()}
        self._pool = cf.ProcessPoolExecutor(max_workers=self.workers, mp_context=mp.get_context("spawn"),
                                            initializer=init_worker, max_tasks_per_child=self.max_trials_per_worker or None)
        pending: set = set()
        it = iter(payloads)
        limit = 2 * self.workers  # a bounded queue: little is lost or duplicated on an interrupt

        def submit_more() -> None:
            while len(pending) < limit:
                try:
                    p = next(it)
                except StopIteration:
                    return
                pending.add(self._pool.submit(fn, p))

        submit_more()
        while pending:
            done, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
            for fut in done:
                pending.discard(fut)
                yield fut.result()
            submit_more()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def terminate(self) -> None:
        """Stop the pool's workers now (their running trials are lost) and drop the pool."""
        import multiprocessing as mp

        if self._pool is None:
            return
        workers = [p for p in mp.active_children() if p.pid not in self._children_before]
        for p in workers:
            p.terminate()
        for p in workers:
            p.join(timeout=WORKER_JOIN_TIMEOUT_S)
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = None
        logger.warning("local executor: %d worker(s) stopped before their trials ended", len(workers))


def _raise_system_exit(signum, frame) -> None:
    """SIGTERM -> ``SystemExit`` (exit status 128 + signal), so that ``with`` blocks unwind."""
    raise SystemExit(128 + signum)


def _import_ray():
    try:
        import ray
    except ImportError as exc:
        raise OptionalDependencyError(
            "the ray executor needs Ray: pip install 'photohoi-bench[ray]' (the 'ray' extra, ray==2.60.0)") from exc
    return ray


class RayExecutor(Executor):
    """Trials as Ray tasks (``num_cpus=1`` each) on the cluster at ``address`` (None: a local one)."""

    name = "ray"

    def __init__(self, address: str | None = None) -> None:
        self.address = address
        self._ray = _import_ray()
        self._owns = False

    def _connect(self):
        ray = self._ray
        if not ray.is_initialized():
            env = {"env_vars": dict(WORKER_THREAD_ENV)}
            kwargs = {"runtime_env": env, "log_to_driver": False}
            if self.address:
                ray.init(address=self.address, **kwargs)
            else:
                ray.init(include_dashboard=False, **kwargs)
            self._owns = True
        return ray

    def imap_unordered(self, fn, payloads):
        ray = self._connect()
        remote = ray.remote(num_cpus=RAY_CPUS_PER_TRIAL, max_retries=0)(_ray_task).options(name="photohoi-trial")
        cpus = max(int(ray.cluster_resources().get("CPU", 1)), 1)
        limit = RAY_IN_FLIGHT_PER_CPU * cpus
        it = iter(payloads)
        pending: list = []

        def submit_more() -> None:
            while len(pending) < limit:
                try:
                    p = next(it)
                except StopIteration:
                    return
                pending.append(remote.remote(fn, p))

        submit_more()
        while pending:
            done, rest = ray.wait(pending, num_returns=1)
            pending[:] = rest
            for ref in done:
                yield ray.get(ref)
            submit_more()

    def close(self) -> None:
        if self._owns and self._ray.is_initialized():
            self._ray.shutdown()
        self._owns = False


def _ray_task(fn, payload):
    init_worker()
    return fn(payload)


def make_executor(executor: str, workers: int, address: str | None = None,
                  max_trials_per_worker: int = DEFAULT_MAX_TRIALS_PER_WORKER) -> Executor:
    """``local`` with ``workers`` >= 1 (0: inline), or ``ray`` (``address``: an existing cluster)."""
    if executor == "local":
        return InlineExecutor() if workers == 0 else LocalExecutor(workers, max_trials_per_worker)
    if executor == "ray":
        return RayExecutor(address)
    raise SchemaError(f"executor: {executor!r} is not one of {EXECUTORS}")
