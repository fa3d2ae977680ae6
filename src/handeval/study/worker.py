"""Per-process state of a worker: cached models and shared inputs, and its thread budget.

Every worker process (a local process, a Dask worker, or the main process for
the serial executor) keeps what is expensive to rebuild and identical for many
tasks: a compiled MuJoCo model keyed by the hash of what determines it, and
the shared input of a stage (for example the finger field that every layout's
superposition reads), sent to each worker once. The caches only ever hold
values that are pure functions of their keys, so they cannot change a result.
"""

from __future__ import annotations

import os
import pickle
import threading
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Callable, TypeVar

T = TypeVar("T")

# Most entries one worker keeps (models of a few designs and radii, one or two shared inputs).
CACHE_ENTRIES = 16

_lock = threading.Lock()
_cache: "OrderedDict[str, Any]" = OrderedDict()
_counters = {"built": 0, "hits": 0}
_threads = {"per_task": 0}


def cached(key: str, factory: Callable[[], T]) -> T:
    """The value cached under ``key`` in this process, made by ``factory()`` on first use.

    ``key`` must determine the value completely (use
    :func:`handeval.study.cache_key`). Thread-safe; least recently used
    entries are dropped beyond :data:`CACHE_ENTRIES`.
    """
    with _lock:
        if key in _cache:
            _cache.move_to_end(key)
            _counters["hits"] += 1
            return _cache[key]
    value = factory()
    with _lock:
        _counters["built"] += 1
        _cache[key] = value
        _cache.move_to_end(key)
        while len(_cache) > CACHE_ENTRIES:
            _cache.popitem(last=False)
    return value


def cache_counters() -> dict[str, int]:
    """``{"built": ..., "hits": ...}`` of :func:`cached` in this process."""
    with _lock:
        return dict(_counters)


def set_task_threads(n: int) -> None:
    """Set how many threads one task may use in this process (0: every CPU)."""
    _threads["per_task"] = int(n)


def task_threads() -> int:
    """How many threads a task should give MuJoCo's batch in this process (0: every CPU).

    The executor sets it: 0 in the serial executor, ``threads_per_worker``
    in local processes and in Dask workers it starts. It never changes a
    result (the batch is bit-identical at any thread count).
    """
    return _threads["per_task"]


@dataclass(frozen=True)
class SharedFile:
    """A stage's shared input, pickled once to a file that local worker processes read once."""

    token: str
    path: str


def resolve_shared(shared: Any) -> Any:
    """The shared input itself, from what a task received (a value, or a :class:`SharedFile`)."""
    if isinstance(shared, SharedFile):
        return cached(f"shared:{shared.token}", lambda: _load_pickle(shared.path))
    return shared


def _load_pickle(path: str) -> Any:
    with open(path, "rb") as handle:
        return pickle.load(handle)


def init_process(threads: int, environment: dict[str, str]) -> None:
    """Initializer of a local worker process: its thread budget and environment."""
    os.environ.update(environment)
    set_task_threads(threads)
