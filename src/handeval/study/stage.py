"""One stage of a study: tasks through an executor, results through the store, with a summary.

:func:`run_stage` looks every task up in the store by its key, sends only the
missing ones to the executor, commits each result as it completes, and returns
all results in task order with a :class:`StageSummary` (wall time, points
computed and taken from the cache, flagged points by reason, failures).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from handeval.design.errors import DesignError
from handeval.study.executors import _NO_SHARED, Executor, Failure
from handeval.study.progress import Progress
from handeval.study.store import ResultStore, dataset_bytes, dataset_from_bytes

# Study-level status of a point whose simulation raised or gave a non-finite value
# (the field's own codes are 0..4, handeval.field.STATUS_NAMES).
ENGINE_ERROR = 5

# Flag reasons, most severe first; a point is counted once, under its most severe reason.
FLAG_STATUSES: dict[int, str] = {ENGINE_ERROR: "engine-error", 4: "penetrated", 1: "step-capped"}

# How many failure messages a summary keeps.
MAX_FAILURE_MESSAGES = 20


@dataclass(frozen=True)
class Task:
    """One unit of study work.

    Attributes
    ----------
    key : str
        Its cache key (:func:`handeval.study.cache_key`): a hash of exactly what determines the result.
    fn : callable
        A module-level function (picklable by reference): ``fn(arg)``, or
        ``fn(shared, arg)`` when the stage has a shared input. It must return
        an :class:`xarray.Dataset` and be a pure function of its inputs.
    arg : object
        Its picklable input.
    points : int
        How many points (simulations) it covers, for progress and summaries.
    label : str
        Human-readable description (kept in the store's manifest).
    prepare : callable or None
        Called (no arguments) in the calling process before the tasks to
        compute are handed to the executor, e.g. to compile a kernel once that
        the workers then load from its cache; it must be cheap to call again.
    """

    key: str
    fn: Callable[..., Any]
    arg: Any
    points: int = 1
    label: str = ""
    prepare: Callable[[], None] | None = field(default=None, compare=False)


@dataclass
class StageSummary:
    """What one stage did.

    Attributes
    ----------
    name, executor : str
    unit : str
        What its tasks' ``points`` count: ``"points"`` (simulations) or, for
        the layout stage, ``"layouts"``.
    wall_s : float
        Wall time of the stage, s.
    chunks, chunks_computed, chunks_cached, chunks_failed, chunks_repaired : int
        Tasks in the stage; computed now; taken from the store; failed (no
        result); found half-written or corrupt in the store and redone.
    points, points_computed, points_cached : int
    flagged : dict of str to int
        Flagged points by reason (engine-error, penetrated, step-capped,
        task-error, worker-died), computed and cached alike.
    failures : list of str
        The first failure messages, ``"label: error"``.
    computed_keys : list of str
        The keys computed now (in completion order).
    """

    name: str
    executor: str = ""
    unit: str = "points"
    wall_s: float = 0.0
    chunks: int = 0
    chunks_computed: int = 0
    chunks_cached: int = 0
    chunks_failed: int = 0
    chunks_repaired: int = 0
    points: int = 0
    points_computed: int = 0
    points_cached: int = 0
    flagged: dict[str, int] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)
    computed_keys: list[str] = field(default_factory=list)

    @property
    def flagged_points(self) -> int:
        return int(sum(self.flagged.values()))

    def add_flags(self, flags: dict[str, int]) -> None:
        for reason, count in flags.items():
            if count:
                self.flagged[reason] = self.flagged.get(reason, 0) + int(count)

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data["flagged_points"] = self.flagged_points
        data.pop("computed_keys")
        return data

    def line(self) -> str:
        flags = ", ".join(f"{k} {v}" for k, v in sorted(self.flagged.items())) or "none"
        return (
            f"{self.name}: {self.wall_s:.1f} s, {self.points_computed} {self.unit} computed, "
            f"{self.points_cached} from cache, flagged: {flags}"
        )


def stage_sentence(stage: dict[str, Any]) -> str:
    """One sentence for a report about a stage summary (:meth:`StageSummary.to_dict`).

    ``"Stage `finger fields` (serial (1 worker)): 0 points simulated, 4096
    taken from the store, 0 failed chunks; flagged points: none."``; for the
    layout stage, "layouts computed" and "failed layouts".
    """
    flags = ", ".join(f"{k} {v}" for k, v in sorted(stage["flagged"].items())) or "none"
    if stage.get("unit", "points") == "layouts":
        return (f"Stage `{stage['name']}` ({stage['executor']}): {stage['points_computed']} layouts computed, "
                f"{stage['points_cached']} taken from the store, {stage['chunks_failed']} failed layouts.")
    return (f"Stage `{stage['name']}` ({stage['executor']}): {stage['points_computed']} points simulated, "
            f"{stage['points_cached']} taken from the store, {stage['chunks_failed']} failed chunks; flagged points: {flags}.")


def count_flags(dataset: Any) -> dict[str, int]:
    """Flagged points of a result, by reason (each point counted once, most severe reason first).

    A point is flagged when its ``status`` (any level) is engine-error,
    penetrated or step-capped, or else when a float variable along ``point``
    is not finite there ("nan"). A result without a ``point`` dimension counts as one
    point.
    """
    if "point" not in dataset.sizes:
        bad = any(
            np.issubdtype(v.dtype, np.floating) and not np.all(np.isfinite(v.values)) for v in dataset.data_vars.values()
        )
        return {"nan": 1} if bad else {}
    n = int(dataset.sizes["point"])
    reason = np.full(n, "", dtype=object)
    nonfinite = np.zeros(n, dtype=bool)
    for variable in dataset.data_vars.values():
        if "point" in variable.dims and np.issubdtype(variable.dtype, np.floating):
            values = variable.transpose("point", ...).values.reshape(n, -1)
            nonfinite |= ~np.isfinite(values).all(axis=1)
    reason[nonfinite] = "nan"
    if "status" in dataset:  # a status says more than a NaN: assigned after, most severe last
        status = dataset["status"].transpose("point", ...).values.reshape(n, -1)
        for code, name in reversed(list(FLAG_STATUSES.items())):
            reason[(status == code).any(axis=1)] = name
    names, counts = np.unique(reason[reason != ""].astype(str), return_counts=True)
    return {str(k): int(c) for k, c in zip(names, counts)}


def _call(item: tuple[Callable[..., Any], Any]) -> Any:
    fn, arg = item
    return _checked(fn(arg))


def _call_shared(shared: Any, item: tuple[Callable[..., Any], Any]) -> Any:
    fn, arg = item
    return _checked(fn(shared, arg))


def _checked(result: Any) -> Any:
    import xarray as xr

    if not isinstance(result, xr.Dataset):
        raise TypeError(f"a study task must return an xarray.Dataset, not {type(result).__name__}")
    return result


def run_stage(
    name: str,
    tasks: Sequence[Task],
    *,
    store: ResultStore,
    executor: Executor,
    progress: Progress | None = None,
    shared: Any = _NO_SHARED,
    shared_factory: Callable[[], Any] | None = None,
    unit: str = "points",
) -> tuple[list[Any], StageSummary]:
    """Run a stage's tasks, taking what the store has, and return ``(results, summary)``.

    Parameters
    ----------
    name : str
        Stage name, for progress, summaries and manifests.
    tasks : sequence of Task
        Tasks with equal keys are computed once.
    store, executor, progress
    shared : object, optional
        Input common to every task (sent once per worker): tasks get ``fn(shared, arg)``.
    shared_factory : callable, optional
        Instead of ``shared``: builds the shared input, called once and only
        when some task is not in the store (a rerun that finds every result
        builds nothing).
    unit : str
        What a task's ``points`` count (progress and summary), default ``"points"``.

    Returns
    -------
    results : list
        One :class:`xarray.Dataset` per task, in task order, exactly as the
        store holds it (a fresh result and a cached one are identical); None
        for a task that failed.
    summary : StageSummary
    """
    start = time.perf_counter()
    progress = progress or Progress("quiet")
    summary = StageSummary(name=name, executor=executor.describe(), unit=unit, chunks=len(tasks))
    summary.points = int(sum(t.points for t in tasks))
    repaired_before = store.stats.repaired
    first_of: dict[str, int] = {}
    for index, task in enumerate(tasks):
        if not isinstance(task, Task):
            raise DesignError("tasks", type(task).__name__, "handeval.study.Task objects")
        first_of.setdefault(task.key, index)
    by_key: dict[str, Any] = {}
    todo: list[int] = []
    for key, index in first_of.items():
        found = store.lookup(key)
        if found is None:
            todo.append(index)
            continue
        record, dataset = found
        by_key[key] = dataset
        if record.failure is not None:
            summary.chunks_failed += 1
            _note_failure(summary, tasks[index], record.failure)
        summary.add_flags(record.flags)
    cached_points = int(sum(tasks[first_of[k]].points for k in by_key))
    summary.chunks_cached = len(by_key)
    summary.points_cached = cached_points
    with progress.stage(name, sum(tasks[i].points for i in first_of.values()), unit=unit) as bar:
        if cached_points:
            bar.advance(cached_points, cached=True)
        items = [(tasks[i].fn, tasks[i].arg) for i in todo]
        prepare_tasks([tasks[i] for i in todo])
        if items and shared_factory is not None:
            shared = shared_factory()
        runner = _call if shared is _NO_SHARED and shared_factory is None else _call_shared
        run_kwargs = {} if runner is _call else {"shared": shared}
        outcomes = executor.run(runner, items, **run_kwargs) if items else iter(())
        for j, outcome in outcomes:
            task = tasks[todo[j]]
            if isinstance(outcome, Failure):
                _fail(summary, store, name, task, outcome)
                by_key[task.key] = None
            else:
                try:
                    data = dataset_bytes(outcome)
                except Exception as error:  # e.g. an attribute netCDF cannot hold: the task's fault
                    outcome = Failure(error=f"{type(error).__name__}: {error}".splitlines()[0])
                    _fail(summary, store, name, task, outcome)
                    by_key[task.key] = None
                    bar.advance(task.points)
                    continue
                dataset = dataset_from_bytes(data)  # exactly what a later run loads from the store
                flags = count_flags(dataset)
                store.commit(task.key, data, stage=name, label=task.label, points=task.points, flags=flags)
                summary.add_flags(flags)
                by_key[task.key] = dataset
                summary.chunks_computed += 1
                summary.points_computed += task.points
                summary.computed_keys.append(task.key)
            bar.advance(task.points)
    summary.chunks_repaired = store.stats.repaired - repaired_before
    summary.wall_s = time.perf_counter() - start
    return [by_key[t.key] for t in tasks], summary


def prepare_tasks(tasks: Sequence[Task]) -> None:
    """Call each task's :attr:`Task.prepare` here, before the tasks go to an executor (each distinct one once)."""
    done: set[int] = set()
    for task in tasks:
        if task.prepare is not None and id(task.prepare) not in done:
            done.add(id(task.prepare))
            task.prepare()


def _fail(summary: StageSummary, store: ResultStore, stage: str, task: Task, failure: Failure) -> None:
    summary.chunks_failed += 1
    reason = "worker-died" if failure.transient else "task-error"
    summary.add_flags({reason: task.points})
    _note_failure(summary, task, failure.error)
    if not failure.transient:  # deterministic: remember it rather than redo it every run
        store.commit(
            task.key, None, stage=stage, label=task.label, points=task.points,
            flags={reason: task.points}, failure=failure.error,
        )


def _note_failure(summary: StageSummary, task: Task, error: str) -> None:
    if len(summary.failures) < MAX_FAILURE_MESSAGES:
        summary.failures.append(f"{task.label or task.key[:12]}: {error}")
