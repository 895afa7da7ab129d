"""Where the runs of a campaign execute: a local pool, or a Ray cluster.

An executor has one method, ``map_unordered(fn, tasks)``, yielding ``fn(task)`` for each
task as the results arrive; the distribution is the engine's (``concurrent.futures``,
Ray), never ours. ``fn`` is :func:`~foliation.campaign.engine.run_isolated`: each run is a
child process of its own either way, so a crash or a hang stays in its run.

On an interrupt (Ctrl-C, SIGTERM) the executor kills the runs in progress and returns;
nothing unfinished is recorded, and ``--resume`` runs those again.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
from collections.abc import Callable, Iterable, Iterator
from typing import Any, Protocol

from foliation.errors import MissingExtraError

__all__ = ["Executor", "LocalExecutor", "RayExecutor", "make_executor"]


class Executor(Protocol):
    """Runs tasks and yields their results as they finish."""

    def map_unordered(self, fn: Callable[[Any], dict], tasks: Iterable[Any]) -> Iterator[dict]: ...


class LocalExecutor:
    """A pool of ``jobs`` threads on this machine, each supervising one run's process at
    a time (the runs are processes; the threads only wait for them).

    Args:
        jobs: runs at once (default: the CPUs this process may use).
    """

    def __init__(self, jobs: int | None = None):
        if jobs is not None and jobs < 1:
            raise ValueError(f"jobs: expected an integer >= 1, got {jobs}")
        self.jobs = jobs or len(os.sched_getaffinity(0))

    def map_unordered(self, fn: Callable[[Any], dict], tasks: Iterable[Any]) -> Iterator[dict]:
        from foliation.campaign.engine import allow_runs, stop_all

        allow_runs()
        pool = cf.ThreadPoolExecutor(max_workers=self.jobs, thread_name_prefix="foliation-run")
        tasks_ = list(tasks)
        futures = [pool.submit(fn, t) for t in tasks_]
        try:
            of = dict(zip(futures, tasks_, strict=True))
            for f in cf.as_completed(futures):
                exc = f.exception()
                yield _lost(of[f], exc) if exc is not None else f.result()
        except BaseException:  # interrupted, or the consumer stopped: kill the runs in progress
            stop_all()
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


class RayExecutor:
    """Ray tasks (one CPU each), on a cluster at ``address`` or a local Ray instance.

    Args:
        address: a running cluster (``ray://host:10001``, ``host:6379``, ``auto``);
            ``None``: Ray's default (a running local instance, or a new one).
        num_cpus: CPUs of a new local instance (``None``: Ray's default).
        init: whether to connect (``False``: Ray is already initialized by the caller).

    The workers import :mod:`foliation` as the driver does: installed on every node, or
    through ``PYTHONPATH``, passed on to local workers.
    """

    def __init__(self, address: str | None = None, num_cpus: int | None = None, init: bool = True):
        try:
            import ray
        except ImportError:
            raise MissingExtraError("ray", "ray") from None
        self._ray = ray
        self._owns = False
        if init and not ray.is_initialized():
            env = {k: os.environ[k] for k in ("PYTHONPATH",) if k in os.environ}
            ray.init(address=address, num_cpus=num_cpus, include_dashboard=False, log_to_driver=False,
                     runtime_env={"env_vars": env} if env else None)
            self._owns = True

    def map_unordered(self, fn: Callable[[Any], dict], tasks: Iterable[Any]) -> Iterator[dict]:
        ray = self._ray
        remote = ray.remote(num_cpus=1, max_retries=3)(fn)  # retried when a worker or node is lost
        of = {}
        for t in tasks:
            of[remote.remote(t)] = t
        pending = list(of)
        try:
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                try:
                    yield ray.get(ready[0])
                except ray.exceptions.RayError as exc:
                    yield _lost(of[ready[0]], exc)
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)

    def close(self) -> None:
        """Disconnect from Ray if this executor connected."""
        if self._owns:
            self._ray.shutdown()
            self._owns = False


def _lost(task, exc: BaseException) -> dict:
    """The result of a run whose supervisor failed (a lost Ray worker or node)."""
    first = (str(exc).splitlines() or [""])[0]
    return {"key": task.key, "seed": task.seed, "solved": False, "status": "crash",
            "failure_reason": f"the run was lost: {type(exc).__name__}: {first[:200]}"}


def make_executor(kind: str = "local", jobs: int | None = None, address: str | None = None):
    """The executor named ``kind`` (``local`` or ``ray``)."""
    if kind == "local":
        return LocalExecutor(jobs)
    if kind == "ray":
        return RayExecutor(address, num_cpus=jobs if address is None else None)
    raise ValueError(f"executor: expected local or ray, got {kind!r}")
