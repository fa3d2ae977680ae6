"""Studies that scale and survive: executors (serial, local processes, Dask), the result store, progress.

See docs/studies.md (users) and docs/interfaces.md, "Executors and store" (contributors).

Public names load their modules on first use (:mod:`handeval._lazy`).
"""

from typing import TYPE_CHECKING

from handeval._lazy import lazy_exports

if TYPE_CHECKING:
    from handeval.study.executors import DaskExecutor as DaskExecutor
    from handeval.study.executors import Executor as Executor
    from handeval.study.executors import Failure as Failure
    from handeval.study.executors import ProcessExecutor as ProcessExecutor
    from handeval.study.executors import SerialExecutor as SerialExecutor
    from handeval.study.executors import TaskError as TaskError
    from handeval.study.executors import make_executor as make_executor
    from handeval.study.field_chunks import CHUNK_POINTS as CHUNK_POINTS
    from handeval.study.field_chunks import assemble_field as assemble_field
    from handeval.study.field_chunks import field_chunk_tasks as field_chunk_tasks
    from handeval.study.field_chunks import finger_design as finger_design
    from handeval.study.hashing import cache_key as cache_key
    from handeval.study.progress import Progress as Progress
    from handeval.study.session import StudySession as StudySession
    from handeval.study.session import open_study as open_study
    from handeval.study.stage import ENGINE_ERROR as ENGINE_ERROR
    from handeval.study.stage import StageSummary as StageSummary
    from handeval.study.stage import Task as Task
    from handeval.study.stage import count_flags as count_flags
    from handeval.study.stage import run_stage as run_stage
    from handeval.study.store import ResultStore as ResultStore
    from handeval.study.store import StoreBusy as StoreBusy
    from handeval.study.worker import cached as cached

_EXPORTS = {
    "DaskExecutor": "handeval.study.executors",
    "Executor": "handeval.study.executors",
    "Failure": "handeval.study.executors",
    "ProcessExecutor": "handeval.study.executors",
    "SerialExecutor": "handeval.study.executors",
    "TaskError": "handeval.study.executors",
    "make_executor": "handeval.study.executors",
    "CHUNK_POINTS": "handeval.study.field_chunks",
    "assemble_field": "handeval.study.field_chunks",
    "field_chunk_tasks": "handeval.study.field_chunks",
    "finger_design": "handeval.study.field_chunks",
    "cache_key": "handeval.study.hashing",
    "Progress": "handeval.study.progress",
    "StudySession": "handeval.study.session",
    "open_study": "handeval.study.session",
    "ENGINE_ERROR": "handeval.study.stage",
    "StageSummary": "handeval.study.stage",
    "Task": "handeval.study.stage",
    "count_flags": "handeval.study.stage",
    "run_stage": "handeval.study.stage",
    "ResultStore": "handeval.study.store",
    "StoreBusy": "handeval.study.store",
    "cached": "handeval.study.worker",
}
__all__ = list(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
