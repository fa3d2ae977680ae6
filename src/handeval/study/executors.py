"""Executors: one interface that runs every task of a study, serially, on local processes or on Dask.

An executor runs a module-level function ``fn`` over a list of items and
reports each outcome as it completes (:meth:`Executor.run`) or all of them in
item order (:meth:`Executor.map`). A task that raises does not stop the others:
its outcome is a :class:`Failure`. A task whose worker process dies is retried
(local processes: in a fresh pool, alone if it is a suspect; Dask: by the
scheduler, up to ``distributed.scheduler.allowed-failures`` times) and becomes a
transient :class:`Failure` only if it keeps killing workers.

``shared`` is an input common to every task of a call, sent to each worker
once (not once per task): ``fn(shared, item)`` is called instead of ``fn(item)``.

Executors never change results: a task is a pure function of its inputs, and
:func:`handeval.study.worker.task_threads` (the only thing an executor varies)
does not change MuJoCo's batch results.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import pickle
import shutil
import tempfile
import traceback
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

from handeval.design.errors import DesignError
from handeval.study import worker


@dataclass(frozen=True)
class Failure:
    """The outcome of a task that did not return.

    Attributes
    ----------
    error : str
        ``"ExceptionType: message"``, one line.
    traceback : str
        Where it was raised (empty for a dead worker).
    transient : bool
        True when the task did not fail by itself (its worker died or was
        lost): such a failure is not stored, the next run tries again.
    """

    error: str
    traceback: str = ""
    transient: bool = False


class TaskError(RuntimeError):
    """Raised by :meth:`Executor.map` for the first task that failed."""

    def __init__(self, index: int, failure: Failure):
        super().__init__(f"task {index} failed: {failure.error}")
        self.index = index
        self.failure = failure


_NO_SHARED = object()


def invoke(fn: Callable[..., Any], shared: Any, item: Any, has_shared: bool) -> tuple[str, Any]:
    """Run one task in a worker; exceptions become a :class:`Failure` (never raised)."""
    try:
        if has_shared:
            return "ok", fn(worker.resolve_shared(shared), item)
        return "ok", fn(item)
    except Exception as error:  # a task's error is data: the study goes on
        text = f"{type(error).__name__}: {error}".splitlines()[0]
        return "error", Failure(error=text, traceback=traceback.format_exc())


class Executor:
    """Base class: subclasses implement :meth:`run`.

    Attributes
    ----------
    name : str
        ``"serial"``, ``"processes"`` or ``"dask"``.
    n_workers : int
        Tasks that can run at once (for Dask: the cores known now).
    """

    name = "executor"

    @property
    def n_workers(self) -> int:
        return 1

    def run(
        self, fn: Callable[..., Any], items: Sequence[Any], *, shared: Any = _NO_SHARED
    ) -> Iterator[tuple[int, Any]]:
        """Yield ``(index, outcome)`` as tasks complete; an outcome is a result or a :class:`Failure`."""
        raise NotImplementedError

    def map(self, fn: Callable[..., Any], items: Sequence[Any], *, shared: Any = _NO_SHARED) -> Iterator[Any]:
        """Yield results in item order; raise :class:`TaskError` at the first failed task."""
        waiting: dict[int, Any] = {}
        next_index = 0
        for index, outcome in self.run(fn, items, shared=shared):
            waiting[index] = outcome
            while next_index in waiting:
                value = waiting.pop(next_index)
                if isinstance(value, Failure):
                    raise TaskError(next_index, value)
                yield value
                next_index += 1

    def describe(self) -> str:
        return f"{self.name} ({self.n_workers} worker{'s' if self.n_workers != 1 else ''})"

    def close(self) -> None:
        """Release workers (idempotent)."""

    def __enter__(self) -> "Executor":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class SerialExecutor(Executor):
    """Runs every task in this process, one after another; MuJoCo may use ``threads`` threads."""

    name = "serial"

    def __init__(self, *, threads: int = 0):
        self.threads = threads

    def run(
        self, fn: Callable[..., Any], items: Sequence[Any], *, shared: Any = _NO_SHARED
    ) -> Iterator[tuple[int, Any]]:
        worker.set_task_threads(self.threads)
        has_shared = shared is not _NO_SHARED
        for index, item in enumerate(items):
            tag, value = invoke(fn, shared if has_shared else None, item, has_shared)
            yield index, value


class ProcessExecutor(Executor):
    """Runs tasks on ``n_workers`` local processes (spawned), ``threads_per_worker`` MuJoCo threads each.

    The pool lives until :meth:`close`, so each worker's caches (models,
    shared inputs) last across calls. A worker that dies (a crash, the OOM
    killer) breaks the pool: it is restarted, the tasks that were in flight
    are rerun one at a time to find the one that kills its worker, and that
    one alone becomes a transient :class:`Failure` after ``solo_attempts``.
    """

    name = "processes"

    def __init__(
        self,
        n_workers: int | None = None,
        *,
        threads_per_worker: int = 1,
        solo_attempts: int = 2,
        environment: dict[str, str] | None = None,
    ):
        n = (os.cpu_count() or 1) if n_workers is None else n_workers
        if n < 1:
            raise DesignError("workers", n_workers, "at least one worker process")
        if threads_per_worker < 0:
            raise DesignError("threads_per_worker", threads_per_worker, "0 (all CPUs) or more")
        self._n = n
        self.threads_per_worker = threads_per_worker
        self.solo_attempts = solo_attempts
        self.environment = dict(environment or {})
        self._pool: cf.ProcessPoolExecutor | None = None
        self._solo_pool: cf.ProcessPoolExecutor | None = None
        self._tmpdir: str | None = None

    @property
    def n_workers(self) -> int:
        return self._n

    def _new_pool(self, n: int) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(
            max_workers=n,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=worker.init_process,
            initargs=(self.threads_per_worker, self.environment),
        )

    def _shared_file(self, shared: Any) -> worker.SharedFile:
        if self._tmpdir is None:
            self._tmpdir = tempfile.mkdtemp(prefix="handeval-shared-")
        token = uuid.uuid4().hex
        path = Path(self._tmpdir) / f"{token}.pickle"
        with open(path, "wb") as handle:
            pickle.dump(shared, handle, protocol=pickle.HIGHEST_PROTOCOL)
        return worker.SharedFile(token=token, path=str(path))

    def run(
        self, fn: Callable[..., Any], items: Sequence[Any], *, shared: Any = _NO_SHARED
    ) -> Iterator[tuple[int, Any]]:
        has_shared = shared is not _NO_SHARED
        shared_arg = self._shared_file(shared) if has_shared else None
        pending = list(range(len(items)))
        while pending:
            if self._pool is None:
                self._pool = self._new_pool(self._n)
            futures = {self._pool.submit(invoke, fn, shared_arg, items[i], has_shared): i for i in pending}
            done: set[int] = set()
            broken = False
            for future in cf.as_completed(futures):
                index = futures[future]
                try:
                    tag, value = future.result()
                except cf.process.BrokenProcessPool:
                    broken = True
                    continue
                done.add(index)
                yield index, value
            pending = [i for i in pending if i not in done]
            if not broken:
                break
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
            # The queue is FIFO: the tasks in flight were the first n + 1 not done.
            suspects, pending = pending[: self._n + 1], pending[self._n + 1 :]
            for index in suspects:
                yield index, self._run_alone(fn, shared_arg, items[index], has_shared)

    def _run_alone(self, fn: Callable[..., Any], shared_arg: Any, item: Any, has_shared: bool) -> Any:
        for _ in range(self.solo_attempts):
            pool = self._new_pool(1)
            try:
                tag, value = pool.submit(invoke, fn, shared_arg, item, has_shared).result()
                return value
            except cf.process.BrokenProcessPool:
                continue
            finally:
                pool.shutdown(wait=True, cancel_futures=True)
        return Failure(error="worker process died (killed or crashed) running this task", transient=True)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self._tmpdir is not None:
            shutil.rmtree(self._tmpdir, ignore_errors=True)
            self._tmpdir = None


def _task_threads_plugin(threads: int) -> Any:
    """A Dask worker plugin that sets :func:`handeval.study.worker.task_threads` on every worker."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class TaskThreads(WorkerPlugin):
        name = "handeval-task-threads"

        def __init__(self, n: int):
            self.n = n

        def setup(self, worker: Any) -> None:
            from handeval.study.worker import set_task_threads

            set_task_threads(self.n)

    return TaskThreads(threads)


class DaskExecutor(Executor):
    """Runs tasks on a Dask distributed cluster.

    Parameters
    ----------
    address : str or None
        A running scheduler, ``"tcp://HOST:8786"``.
    cluster : path, Dask cluster object or None
        A cluster to start: a TOML file for dask-jobqueue (see
        :func:`handeval.study.cluster.load_cluster`), or a cluster object.
    n_workers, threads_per_worker, processes
        For a ``distributed.LocalCluster`` when neither ``address`` nor
        ``cluster`` is given.
    task_threads : int
        MuJoCo threads per task on the workers (1: Dask's own threads and
        processes give the parallelism).

    A worker that dies is replaced by the scheduler and its tasks rerun elsewhere
    (Dask's ``allowed-failures``); a task that still fails becomes a transient
    :class:`Failure`.
    """

    name = "dask"
    _client: Any  # a distributed.Client; None once closed

    def __init__(
        self,
        address: str | None = None,
        *,
        cluster: Any = None,
        n_workers: int | None = None,
        threads_per_worker: int = 1,
        processes: bool = True,
        task_threads: int = 1,
    ):
        from distributed import Client, LocalCluster

        if address is not None and cluster is not None:
            raise DesignError("scheduler", address, "either a scheduler address or a cluster file, not both")
        self._cluster = None
        if address is not None:
            if not isinstance(address, str) or "://" not in address and ":" not in address:
                raise DesignError("scheduler", address, "a scheduler address such as tcp://HOST:8786")
            self._client = Client(address, timeout="30s", set_as_default=False)
        else:
            if cluster is None:
                cluster = LocalCluster(
                    n_workers=n_workers or (os.cpu_count() or 1),
                    threads_per_worker=threads_per_worker,
                    processes=processes,
                    dashboard_address=None,
                    silence_logs=40,
                )
            elif isinstance(cluster, (str, os.PathLike)):
                from handeval.study.cluster import load_cluster

                cluster = load_cluster(cluster)
            self._cluster = cluster
            self._client = Client(cluster, set_as_default=False)
        self._client.register_plugin(_task_threads_plugin(task_threads), name="handeval-task-threads")

    @property
    def client(self) -> Any:
        return self._client

    @property
    def n_workers(self) -> int:
        info = self._client.scheduler_info(n_workers=-1)
        return max(1, sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()))

    def run(
        self, fn: Callable[..., Any], items: Sequence[Any], *, shared: Any = _NO_SHARED
    ) -> Iterator[tuple[int, Any]]:
        from distributed import as_completed

        if not items:
            return
        has_shared = shared is not _NO_SHARED
        shared_arg = self._client.scatter(shared, broadcast=True, hash=False) if has_shared else None
        batch = uuid.uuid4().hex[:12]
        n = len(items)
        futures = self._client.map(
            invoke,
            [fn] * n,
            [shared_arg] * n,
            list(items),
            [has_shared] * n,
            key=[f"handeval-{batch}-{i}" for i in range(n)],
            pure=False,
        )
        index_of = {future.key: i for i, future in enumerate(futures)}
        try:
            for future in as_completed(futures, loop=self._client.loop):
                index = index_of[future.key]
                try:
                    tag, value = future.result()
                except Exception as error:  # KilledWorker, lost data: Dask gave up on this task
                    value = Failure(error=f"{type(error).__name__}: {error}".splitlines()[0], transient=True)
                future.release()
                yield index, value
        finally:
            for future in futures:
                future.cancel()
            if shared_arg is not None:
                shared_arg.release()

    def close(self) -> None:
        client, self._client = getattr(self, "_client", None), None
        if client is not None:
            client.close()
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None


def check_executor_options(
    *, workers: int | None = None, scheduler: str | None = None, cluster: str | os.PathLike[str] | None = None
) -> None:
    """Reject bad ``--workers``, ``--scheduler``, ``--cluster`` values (:class:`DesignError`) before anything starts.

    A cluster file is read and checked here too (see
    :func:`handeval.study.cluster.read_cluster_config`); a cluster object is taken as it is.
    """
    if scheduler is not None and cluster is not None:
        raise DesignError("--scheduler", scheduler, "either --scheduler or --cluster, not both")
    if workers is not None and workers < 1:
        raise DesignError("--workers", workers, "at least 1")
    if isinstance(cluster, (str, os.PathLike)):
        from handeval.study.cluster import read_cluster_config

        read_cluster_config(cluster)


def make_executor(
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    cluster: str | os.PathLike[str] | None = None,
    threads_per_worker: int = 1,
) -> Executor:
    """The executor for the CLI options ``--workers N``, ``--scheduler ADDR``, ``--cluster FILE``.

    ``--scheduler`` and ``--cluster`` choose Dask; otherwise ``workers=1`` runs
    serially (MuJoCo using every CPU) and anything else runs local processes
    (default: one per CPU).
    """
    check_executor_options(workers=workers, scheduler=scheduler, cluster=cluster)
    if scheduler is not None:
        return DaskExecutor(scheduler)
    if cluster is not None:
        return DaskExecutor(cluster=cluster)
    n = workers if workers is not None else (os.cpu_count() or 1)
    if n == 1:
        return SerialExecutor()
    return ProcessExecutor(n, threads_per_worker=threads_per_worker)
