"""A study session: one store, one executor, one progress display, and the summaries of its stages.

This is what ``handeval study`` and ``handeval paper`` run through::

    with open_study(out / "store", name="paper-quick", workers=None, quiet=False) as study:
        field = study.finger_field(design, object_radius=0.04, points=points, tendon_levels=8)
        results = study.run("regions r=40 mm", tasks, shared=field.dataset)
        rows = [s.to_dict() for s in study.summaries]

The session holds the store's shared lock for its whole life (concurrent
studies may write, ``handeval store gc`` waits), and records the keys it uses
as the study's gc roots before each stage runs, so a killed study's chunks
are kept for its resume.
"""

from __future__ import annotations

import json
import os
from contextlib import ExitStack
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from handeval.design.types import HandDesign
from handeval.model.settings import EngineSettings
from handeval.study.executors import _NO_SHARED, Executor, make_executor
from handeval.study.field_chunks import CHUNK_POINTS, assemble_field, field_chunk_tasks
from handeval.study.progress import Progress
from handeval.study.stage import StageSummary, Task, run_stage
from handeval.study.store import ResultStore


class StudySession:
    """See the module docstring; build one with :func:`open_study`."""

    def __init__(self, store: ResultStore, executor: Executor, progress: Progress, name: str):
        self.store = store
        self.executor = executor
        self.progress = progress
        self.name = name
        self.summaries: list[StageSummary] = []
        self._keys: list[str] = []

    def run(self, stage: str, tasks: Sequence[Task], *, shared: Any = _NO_SHARED) -> list[Any]:
        """Run one stage (see :func:`handeval.study.run_stage`); results in task order, None if failed."""
        self._keys.extend(t.key for t in tasks)
        self.store.set_study_keys(self.name, self._keys)
        results, summary = run_stage(
            stage, tasks, store=self.store, executor=self.executor, progress=self.progress, shared=shared
        )
        self.summaries.append(summary)
        if summary.failures:
            self.progress.log(f"handeval: {stage}: {summary.chunks_failed} chunk(s) failed; first: {summary.failures[0]}")
        return results

    def finger_field(
        self,
        design: HandDesign,
        *,
        object_radius: float,
        points: np.ndarray,
        tendon_levels: "int | Sequence[float] | np.ndarray | None" = None,
        engine: EngineSettings | None = None,
        settle: Any = None,
        chunk_points: int = CHUNK_POINTS,
        stage: str | None = None,
        field_engine: str = "auto",
    ) -> Any:
        """A single-finger :class:`~handeval.field.ForceField` over ``points`` (n, 3) m in the finger frame.

        Computed in chunks through the executor and the store (see
        :mod:`handeval.study.field_chunks`); bit-identical to
        ``handeval.force_field(design, finger=0, ...)``. A point whose
        simulation failed, or whose whole chunk failed, has status
        :data:`~handeval.study.stage.ENGINE_ERROR` and zero force (counted in
        the stage summary); :class:`RuntimeError` only if every chunk failed.
        """
        tasks = field_chunk_tasks(
            design,
            object_radius=object_radius,
            points=points,
            tendon_levels=tendon_levels,
            engine=engine,
            settle=settle,
            chunk_points=chunk_points,
            field_engine=field_engine,
        )
        name = stage or f"finger field r={object_radius * 1e3:g} mm"
        return assemble_field(self.run(name, tasks), tasks)

    def summary_rows(self) -> list[dict[str, Any]]:
        """One dict per stage run so far (:meth:`StageSummary.to_dict`), for reports."""
        return [s.to_dict() for s in self.summaries]

    def write_summary(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`summary_rows` as JSON to ``path``."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"study": self.name, "stages": self.summary_rows()}, indent=1))
        return path


class open_study:  # noqa: N801 - used as a function: `with open_study(...) as study`
    """Open a :class:`StudySession` on the store at ``store_dir``.

    Parameters
    ----------
    store_dir : path
        The store (created if needed); see :mod:`handeval.study.store`.
    name : str
        The study's name: its record of keys (the gc roots) is replaced by each run.
    executor : Executor or None
        Default: :func:`make_executor` with ``workers``, ``scheduler``, ``cluster``
        (closed when the session ends; a given executor is left open).
    progress : Progress or None
        Default: :meth:`Progress.from_env` with ``quiet``.
    """

    def __init__(
        self,
        store_dir: str | os.PathLike[str],
        *,
        name: str,
        executor: Executor | None = None,
        progress: Progress | None = None,
        workers: int | None = None,
        scheduler: str | None = None,
        cluster: str | os.PathLike[str] | None = None,
        quiet: bool = False,
    ):
        self._args = (store_dir, name, executor, progress, workers, scheduler, cluster, quiet)
        self._stack = ExitStack()

    def __enter__(self) -> StudySession:
        store_dir, name, executor, progress, workers, scheduler, cluster, quiet = self._args
        try:
            store = ResultStore.open(store_dir)
            self._stack.enter_context(store.session())
            if executor is None:
                executor = self._stack.enter_context(
                    make_executor(workers=workers, scheduler=scheduler, cluster=cluster)
                )
            progress = progress or Progress.from_env(quiet=quiet)
        except BaseException:
            self._stack.close()
            raise
        return StudySession(store, executor, progress, name)

    def __exit__(self, *exc: object) -> None:
        self._stack.close()
