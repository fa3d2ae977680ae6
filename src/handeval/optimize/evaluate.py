"""Region volumes of many designs at one resolution, through the study's executor and result store.

A batch of designs costs, per distinct finger design (``handeval.study.sweep.finger_key``)
and object radius, one single-finger field (the study runner's field stage:
chunks keyed by content, so a finger seen before, in this run or any other run
on the same store, is not simulated again), and per design and radius one
*layout task*: superposition of that field at the design's fingers and the
acquisition region on hand points shared by every design (triangulated once).
Layout tasks are stored too (keyed by the field, the layout, the hand points,
the goal and this module's source), so a resumed search recomputes nothing.

The hand points are fixed for a problem and resolution: within the largest
palm radius and up to the longest finger the parameter bounds allow, so that
every design is measured on the same points whatever the batch holds.
"""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from handeval.design.types import HandDesign
from handeval.optimize.goals import goal_object
from handeval.optimize.problem import OptimizationProblem, Resolution, SearchParameter
from handeval.study.sweep import GridSpec, Series, Study

_SOURCE = hashlib.sha256(Path(__file__).read_bytes()).hexdigest()


@dataclasses.dataclass(frozen=True)
class LayoutInput:
    """One layout task: a design's fingers on the palm, one object."""

    design: HandDesign
    field_key: str
    radius: float
    goal: str


def layout_volume(context: Any, job: LayoutInput) -> Any:
    """A task: superpose the field at ``job.design``'s fingers and measure the region (attrs of a Dataset).

    Attributes of the result: ``volume_m3``, ``count`` (elements), ``failed``
    (hand points on failed field points), ``outside`` (hand points outside a
    finger's field).
    """
    import xarray as xr

    from handeval.region import acquisition_region
    from handeval.region.superpose import superpose

    sup = superpose(context.fields[job.field_key], job.design, context.hand_points, level=context.level,
                    interpolator=context.interpolators[job.field_key])
    region = acquisition_region(None, sup.force, goal_object(job.goal, job.radius), valid=sup.valid,
                                triangulation=context.triangulation)
    return xr.Dataset(attrs={
        "volume_m3": float(region.volume),
        "count": int(region.count),
        "failed": int(sup.failed.sum()),
        "outside": int(sup.outside.any(axis=1).sum()),
    })


def _upper(parameters: Sequence[SearchParameter], path_start: str, default: float) -> float:
    """The largest value the parameters whose path starts with ``path_start`` allow (``default`` if none)."""
    values = [max(p.choices) if p.choices is not None else p.high
              for p in parameters if p.path.startswith(path_start) and p.dimension]
    return max([default, *values])


def largest_finger(problem: OptimizationProblem) -> float:
    """The longest finger plus base height the bounds allow, m (capped by ``total_length_max``)."""
    design = problem.design
    total = 0.0
    for i, phalanx in enumerate(design.finger.phalanges):
        total += max(_upper(problem.parameters, f"finger.phalanges[{i}].length", phalanx.length),
                     _upper(problem.parameters, "finger.phalanges[*].length", phalanx.length))
    if problem.constraints.total_length_max is not None:
        total = min(total, problem.constraints.total_length_max)
    return total + _upper(problem.parameters, "palm.base_height", design.palm.base_height)


def grid_spec(problem: OptimizationProblem, res: Resolution) -> GridSpec:
    """The study grid of ``res`` with hand points fixed for every design of ``problem``."""
    radius = _upper(problem.parameters, "palm.radius", problem.design.palm.radius)
    top = largest_finger(problem) + max(problem.objective.radii)
    return GridSpec(finger_spacing=res.finger_spacing, hand_spacing=res.hand_spacing, hand_radius=radius,
                    hand_top=top, mirror=True)


class Evaluator:
    """Volumes of designs at one resolution (see the module docstring).

    Parameters
    ----------
    problem : OptimizationProblem
    res : Resolution
    session : handeval.study.StudySession
        Its executor, store and progress run every stage.
    """

    def __init__(self, problem: OptimizationProblem, res: Resolution, session: Any):
        self.problem = problem
        self.res = res
        self.session = session
        self.grid = grid_spec(problem, res)
        self.field_summaries: list[dict[str, Any]] = []
        self.layouts_evaluated = 0
        self._hand_points: np.ndarray | None = None
        self._triangulation: Any = None
        self._fields: dict[str, Any] = {}

    def study(self, designs: Sequence[HandDesign]) -> Study:
        """A study of one series per design (its radii the objective's)."""
        series = tuple(Series(f"d{i}", d, self.problem.objective.radii) for i, d in enumerate(designs))
        return Study(f"{self.problem.name}-{self.res.name}", series, self.grid)

    @property
    def hand_points(self) -> np.ndarray:
        """(n, 3) m, hand frame: the points every design is measured on."""
        if self._hand_points is None:
            from handeval.study.runner import hand_point_set

            self._hand_points = hand_point_set(self.study([self.problem.design]))
        return self._hand_points

    @property
    def triangulation(self) -> Any:
        if self._triangulation is None:
            from handeval.region import Triangulation

            self._triangulation = Triangulation(self.hand_points)
        return self._triangulation

    def load_fields(self, designs: Sequence[HandDesign]) -> list[dict[float, str]]:
        """Compute (or take from the store) the finger fields of ``designs``; their keys per design and radius.

        Only the fields of the latest call are kept in memory.
        """
        from handeval.study.runner import field_specs, run_fields

        specs, keys, _ = field_specs(self.study(designs), self.res.tendon_levels)
        fields, _ = run_fields(specs, self.session.executor, store=self.session.store, progress=self.session.progress,
                               summaries=self.field_summaries)
        self._fields = fields
        return [{r: keys[(i, r)] for r in self.problem.objective.radii} for i in range(len(designs))]

    def field(self, key: str) -> Any:
        """A field of the last :meth:`load_fields` by its key (an xarray Dataset, finger frame)."""
        return self._fields[key]

    def layout_key(self, job: LayoutInput) -> str:
        from handeval.study.hashing import cache_key

        return cache_key(
            "optimize-layout", code=_SOURCE, design=dataclasses.replace(job.design, name="layout"), field=job.field_key,
            radius=job.radius, goal=job.goal, finger_spacing=self.res.finger_spacing, tendon_levels=self.res.tendon_levels,
            z_anchor=min(self.problem.objective.radii), mirror=self.grid.mirror, level=self.grid.level,
            hand_points=np.ascontiguousarray(self.hand_points),
        )

    def volumes(self, designs: Sequence[HandDesign], field_keys: Sequence[dict[float, str]], stage: str = "layouts") -> list[dict[float, float] | None]:
        """Region volume (m^3) per radius of each design, on the fields of the last :meth:`load_fields`.

        ``field_keys[i]`` are the field keys of ``designs[i]``'s finger. A design
        whose layout task failed gets None.
        """
        from handeval.study.runner import LayoutContext
        from handeval.study.stage import Task

        if not designs:
            return []
        goal = self.problem.objective.goal
        jobs = [LayoutInput(d, keys[r], r, goal) for d, keys in zip(designs, field_keys) for r in self.problem.objective.radii]
        tasks = [Task(self.layout_key(j), layout_volume, j, label=f"r={j.radius * 1e3:g} mm") for j in jobs]
        used = {j.field_key for j in jobs}
        context = LayoutContext.build(self.hand_points, self.triangulation, {k: self._fields[k] for k in used},
                                      self.grid.level)
        results = self.session.run(stage, tasks, shared=context)
        self.layouts_evaluated += len(jobs)
        out: list[dict[float, float] | None] = []
        n = len(self.problem.objective.radii)
        for i in range(len(designs)):
            chunk = results[i * n : (i + 1) * n]
            out.append(None if any(r is None for r in chunk)
                       else {j.radius: float(r.attrs["volume_m3"]) for j, r in zip(jobs[i * n : (i + 1) * n], chunk)})
        return out

    def evaluate(self, designs: Sequence[HandDesign], stage: str = "layouts") -> list[dict[float, float] | None]:
        """Fields and volumes of ``designs`` in two stages."""
        keys = self.load_fields(designs)
        return self.volumes(designs, keys, stage)

