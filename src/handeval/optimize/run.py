"""An optimisation end to end: the search, the random baseline beside it, the confirmation, the figure's regions."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any, Callable

from handeval.optimize.confirm import Confirmation, confirm, figure_regions
from handeval.optimize.problem import OptimizationProblem
from handeval.optimize.search import SearchResult, run_search


@dataclasses.dataclass
class OptimizationRun:
    """What :func:`optimize` produced.

    Attributes
    ----------
    problem : OptimizationProblem
    results : list of SearchResult
        The search, then (if run) the random search at the same budget.
    confirmation : Confirmation or None
        None with ``confirm_top = 0``.
    region_panels : list of (title, Region, HandDesign)
        Winner and baseline at the figure's radius (empty without a confirmation).
    timings : dict of str to float
        Wall time per part, s.
    """

    problem: OptimizationProblem
    results: list[SearchResult]
    confirmation: Confirmation | None
    region_panels: list[tuple[str, Any, Any]]
    timings: dict[str, float]


def optimize(problem: OptimizationProblem, out_dir: str | Path, session: Any, *,
             log: Callable[[str], None] | None = None) -> OptimizationRun:
    """Search, random baseline, confirmation (see :mod:`handeval.optimize.search` and :mod:`.confirm`).

    Resumable: the journal in ``out_dir`` holds every finished trial, the
    store every field and layout.
    """
    out = Path(out_dir)
    timings: dict[str, float] = {}
    start = time.perf_counter()
    results = [run_search(problem, out, session, log=log)]
    timings["search"] = time.perf_counter() - start
    if problem.search.random_baseline and problem.search.sampler != "random":
        start = time.perf_counter()
        results.append(run_search(problem, out, session, sampler="random", log=log))
        timings["random search"] = time.perf_counter() - start
    confirmation = None
    panels: list[Any] = []
    if problem.search.confirm_top > 0 and results[0].best is not None:
        start = time.perf_counter()
        confirmation = confirm(problem, results[0], session, log=log)
        _, panels = figure_regions(problem, confirmation, session)
        timings["confirmation"] = time.perf_counter() - start
    return OptimizationRun(problem, results, confirmation, panels, timings)
