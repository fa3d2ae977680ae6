"""Region volumes of many designs at one resolution, through the study's executor and result store.

A batch of designs costs, per distinct finger design and object radius, one
single-finger field (the study runner's field stage: chunks keyed by content,
so a finger seen before, in this run or any other study on the same store, is
not simulated again), and per design and radius one *layout task* (:func:`objective_layout_task`,
stored under ``handeval.study.layout_results.layout_key``): superposition of
that field at the design's fingers (``handeval.study.runner.superpose_and_region``,
the study runner's own) and the acquisition region under the objective's goal
only, on hand points shared by every design (triangulated once). So a resumed
or repeated search costs nothing. The study's layout task finds the region
under both goals and tests finger contact at rest; the search needs neither
(constraints are checked before), and finding one region instead of two
halves a layout's cost (``bench/optimize.py --part c`` measures both).

The hand points are fixed for a problem and resolution: within the largest
palm radius and up to the longest finger the parameter bounds allow, so that
every design is measured on the same points whatever the batch holds.
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np

from handeval.design.types import HandDesign
from handeval.optimize.problem import OptimizationProblem, Resolution, SearchParameter
from handeval.study.sweep import GridSpec, Series, Study

def objective_layout_task(context: Any, job: Any) -> Any:
    """A task: superposition and region of one (design, radius) under the context's goal, as a stored Dataset.

    Parameters
    ----------
    context : handeval.study.runner.LayoutContext
    job : handeval.study.runner.LayoutJob

    Returns
    -------
    xarray.Dataset
        :func:`handeval.study.layout_results.summary_dataset` of ``count`` (elements), ``volume_m3`` (the
        region's volume, m^3) and ``volume_<goal>_m3`` (the same), the layout task's names for them.
    """
    from handeval.study.layout_results import summary_dataset
    from handeval.study.runner import superpose_and_region

    _, region = superpose_and_region(context, job)
    return summary_dataset({"count": int(region.count), "volume_m3": float(region.volume),
                            f"volume_{context.goal}_m3": float(region.volume)})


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


def grid_spec(problem: OptimizationProblem, res: Resolution, field_engine: str | None = None) -> GridSpec:
    """The study grid of ``res`` with hand points fixed for every design of ``problem`` (fields by ``field_engine``,
    default the search's)."""
    radius = _upper(problem.parameters, "palm.radius", problem.design.palm.radius)
    top = largest_finger(problem) + max(problem.objective.radii)
    return GridSpec(finger_spacing=res.finger_spacing, hand_spacing=res.hand_spacing, hand_radius=radius,
                    hand_top=top, mirror=True, goal=problem.objective.goal,
                    field_engine=field_engine or problem.search.field_engine)


class Evaluator:
    """Volumes of designs at one resolution (see the module docstring).

    Parameters
    ----------
    problem : OptimizationProblem
    res : Resolution
    session : handeval.study.StudySession
        Its executor, store and progress run every stage.
    field_engine : str or None
        The finger fields' engine (default ``problem.search.field_engine``).
    """

    def __init__(self, problem: OptimizationProblem, res: Resolution, session: Any, field_engine: str | None = None):
        self.problem = problem
        self.res = res
        self.session = session
        self.grid = grid_spec(problem, res, field_engine)
        self.field_summaries: list[dict[str, Any]] = []
        self.layouts_evaluated = 0
        self._hand_points: np.ndarray | None = None
        self._triangulation: Any = None
        self._fields: dict[str, Any] = {}
        self._identities: dict[str, dict[str, list[str]]] = {}
        self._hand_identity: Any = None
        # the layout task (a module-level function of (context, job) returning a summary Dataset with volume_m3)
        self.task: Callable[[Any, Any], Any] = objective_layout_task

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
        identities: dict[str, dict[str, list[str]]] = {}
        fields, _ = run_fields(specs, self.session.executor, store=self.session.store, progress=self.session.progress,
                               summaries=self.field_summaries, identities=identities)
        self._fields, self._identities = fields, identities
        return [{r: keys[(i, r)] for r in self.problem.objective.radii} for i in range(len(designs))]

    def field(self, key: str) -> Any:
        """A field of the last :meth:`load_fields` by its key (an xarray Dataset, finger frame)."""
        return self._fields[key]

    def volumes(self, designs: Sequence[HandDesign], field_keys: Sequence[dict[float, str]], stage: str = "layouts") -> list[dict[float, float] | None]:
        """Region volume (m^3) per radius of each design, on the fields of the last :meth:`load_fields`.

        ``field_keys[i]`` are the field keys of ``designs[i]``'s finger. A design
        whose layout task failed gets None.
        """
        return [None if s is None else {r: float(x["volume_m3"]) for r, x in s.items()}
                for s in self.summaries(designs, field_keys, stage)]

    def summaries(self, designs: Sequence[HandDesign], field_keys: Sequence[dict[float, str]], stage: str = "layouts") -> list[dict[float, dict[str, Any]] | None]:
        """The layout task's summary per radius of each design (:func:`objective_layout_task`: ``count``,
        ``volume_m3`` under the goal), as :meth:`volumes`."""
        from handeval.study.layout_results import layout_key, points_identity, summary_from_dataset
        from handeval.study.runner import LayoutContext, LayoutJob, region_settings
        from handeval.study.stage import Task

        if not designs:
            return []
        if self._hand_identity is None:
            self._hand_identity = points_identity(self.hand_points)
        # the goal is in the settings; the task's name keeps its results apart from another task's
        settings = {**region_settings(self.study([self.problem.design])), "task": self.task.__name__}
        # one name for every design, so that equal layouts share their stored result (the name is in the key)
        named = [d.replace(name=self.problem.design.name) for d in designs]
        jobs = [LayoutJob(i, d, keys[r], r) for i, (d, keys) in enumerate(zip(named, field_keys))
                for r in self.problem.objective.radii]
        tasks = [Task(layout_key(field=self._identities[j.field_key], design=j.design, radius=j.radius,
                                 hand_points=self._hand_identity, region=settings),
                      self.task, j, label=f"layout {designs[j.case_index].name}, r={j.radius * 1e3:g} mm") for j in jobs]
        used = {j.field_key for j in jobs}
        context = LayoutContext.build(self.hand_points, self.triangulation, {k: self._fields[k] for k in used},
                                      self.grid.level, self.grid.goal)
        results = self.session.run(stage, tasks, shared=context)
        self.layouts_evaluated += len(jobs)
        out: list[dict[float, dict[str, Any]] | None] = []
        n = len(self.problem.objective.radii)
        for i in range(len(designs)):
            chunk = results[i * n : (i + 1) * n]
            out.append(None if any(r is None for r in chunk)
                       else {j.radius: summary_from_dataset(r) for j, r in zip(jobs[i * n : (i + 1) * n], chunk)})
        return out

    def evaluate(self, designs: Sequence[HandDesign], stage: str = "layouts") -> list[dict[float, float] | None]:
        """Fields and volumes of ``designs`` in two stages."""
        keys = self.load_fields(designs)
        return self.volumes(designs, keys, stage)



def rotated(design: HandDesign, angle: float) -> HandDesign:
    """``design`` with every finger turned by ``angle`` rad about the palm axis: the same hand (the palm is a disc)."""
    import dataclasses

    return design.replace(fingers=tuple(dataclasses.replace(f, angle=f.angle + angle) for f in design.fingers))


def rotation_angles(count: int) -> list[float]:
    """``count`` rotations about the palm axis, rad: 45 deg x j / count, j = 0 .. count - 1.

    The hand points are a square grid in x and y, so a rotation by 90 deg or a
    mirror image lines the hand up with them as before; a layout symmetric
    about the x axis (the paper's) makes rotations by ``a`` and ``-a`` the same.
    So 0 to 45 deg covers every distinct alignment.
    """
    import math

    return [math.pi / 4 * j / count for j in range(count)]


def rotation_volumes(evaluator: "Evaluator", designs: Sequence[HandDesign], count: int,
                     stage: str = "rotated layouts") -> list[list[dict[float, float] | None]]:
    """Volumes (m^3 per radius) of each design at :func:`rotation_angles` (``count``), one list per design.

    The same hand at ``count`` alignments with the hand points: how far its
    value moves between them is the discretisation's share of the objective
    (nothing physical changes). The fields are loaded once for all.
    """
    if not designs:
        return []
    turned = [rotated(d, a) for d in designs for a in rotation_angles(count)]
    flat = evaluator.evaluate(turned, stage=stage)
    return [flat[i * count:(i + 1) * count] for i in range(len(designs))]
