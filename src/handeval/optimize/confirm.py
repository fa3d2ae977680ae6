"""Confirmation: the search's best designs measured again, finer and without superposition, against a baseline.

Quick-grid volumes move by 5-15 % with the resolution, and an optimiser finds
that noise. So the top ``confirm_top`` distinct feasible trials are evaluated
again at ``confirm_resolution``:

1. by superposition of their single-finger fields (as in the search), at
   ``confirm_rotations`` rotations of the whole hand about the palm axis
   (0 to 45 deg; the same hand on other alignments with the hand points),
   their mean being the superposed value: under the stable goal a rotation
   by a few degrees, which changes nothing physical, moves a layout's value
   by tens of per cent at quick resolution (``bench/optimize.py``), and a
   search (or a grid) picks the luckiest alignment;
2. with the whole-hand field (``handeval.force_field(design, finger=None)``,
   every finger simulated together, so finger-finger contact counts) on the
   same hand points, where there are at most ``whole_hand_max_points`` of
   them; this value (at one alignment), where computed, is the confirmed objective.

The fields are computed with ``confirm_field_engine`` (default the search's
``field_engine``).

The *baseline* is the base design at its best layout on a grid
(``baseline_thetas`` x ``baseline_spacings``, the paper's 4 x 8 by default),
measured the same way. The candidates are ranked by their confirmed value; a
candidate the search ranked higher that falls behind is *demoted*. If the
first is not better than the baseline, its gain did not survive: it is
demoted too and the baseline is the result. Finally the direct test (method 1,
``handeval.direct_test``: free spheres released on a coarse hand grid) is run
on the winner and on the baseline for one radius; a winner whose directly
tested acquisition volume is not larger than the baseline's is demoted as
well. Every step's numbers are kept for the report.

Every simulation here is a study task (whole-hand field chunks, direct-test
chunks) through the executor and the store, so a rerun costs nothing.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from pathlib import Path
from typing import Any, Callable

import numpy as np

from handeval.design.errors import DesignError
from handeval.design.layout import paper_layout
from handeval.design.types import HandDesign
from handeval.optimize.constraints import design_violations, layout_violations
from handeval.optimize.evaluate import Evaluator, rotation_volumes
from handeval.optimize.problem import OptimizationProblem
from handeval.optimize.search import SearchResult, objective_value, reference_volumes
from handeval.study.sweep import paper_layout_of

_SOURCE = hashlib.sha256(Path(__file__).read_bytes()).hexdigest()

# Points per whole-hand field task and per direct-test task.
WHOLE_HAND_CHUNK = 256
DIRECT_CHUNK = 32


@dataclasses.dataclass
class Candidate:
    """One design measured at the confirmation resolution.

    Attributes
    ----------
    label : str
    design : HandDesign
    trial : int or None
        Its search trial (None for the baseline).
    search_value : float
        Its objective in the search (NaN for the baseline).
    superposed : dict of radius to volume, m^3
    whole_hand : dict of radius to volume (m^3), or None where not computed
    superposed_value, whole_hand_value : float
    rotation_values : list of float
        The objective by superposition at each of the confirmation's rotations of the hand about the palm axis
        (:func:`handeval.optimize.evaluate.rotation_angles`); ``superposed`` and ``superposed_value`` are their mean.
    """

    label: str
    design: HandDesign
    trial: int | None
    search_value: float
    superposed: dict[float, float]
    whole_hand: dict[float, float] | None = None
    superposed_value: float = math.nan
    whole_hand_value: float = math.nan
    rotation_values: list[float] = dataclasses.field(default_factory=list)

    @property
    def rotation_spread(self) -> float:
        """Standard deviation of :attr:`rotation_values` over their mean (NaN with one rotation or a zero mean)."""
        values = self.rotation_values
        mean = float(np.mean(values)) if values else math.nan
        return float(np.std(values, ddof=1)) / mean if len(values) > 1 and mean > 0 else math.nan

    @property
    def confirmed_value(self) -> float:
        """The whole-hand value where computed, else the superposed one."""
        return self.whole_hand_value if self.whole_hand is not None else self.superposed_value

    @property
    def method(self) -> str:
        return "whole-hand field" if self.whole_hand is not None else "superposition"


@dataclasses.dataclass
class Confirmation:
    """What the confirmation found (see the module docstring)."""

    resolution: str
    candidates: list[Candidate]
    baseline: Candidate
    winner: Candidate
    demotions: list[str]
    reference: dict[float, float]
    direct: dict[str, Any] | None
    hand_points: int

    @property
    def gain_survived(self) -> bool:
        return self.winner is not self.baseline


# -- whole-hand field and direct test as study tasks -----------------------------


def whole_hand_chunk(arg: tuple[str, float, np.ndarray, int]) -> Any:
    """A task: the whole-hand field at some hand points, full actuation: ``force`` (point, axis), ``status`` (point, level)."""
    import xarray as xr

    from handeval.design.toml_format import design_from_toml
    from handeval.field import SettleSettings, force_field
    from handeval.region.superpose import field_dataset
    from handeval.study.worker import task_threads

    design_toml, radius, points, levels = arg
    field = force_field(design_from_toml(design_toml), object_radius=radius, points=points, finger=None,
                        tendon_levels=levels, settle=SettleSettings(nthread=task_threads()))
    ds = field_dataset(field)
    return xr.Dataset({"points": ds["points"], "force": ds["force"].isel(level=-1), "status": ds["status"]})


def direct_chunk(arg: tuple[str, float, np.ndarray]) -> Any:
    """A task: method 1 (the direct test, frictionless, in water) at some starts: ``outcome`` (start,)."""
    import xarray as xr

    from handeval.design.toml_format import design_from_toml
    from handeval.methods.direct import direct_test

    design_toml, radius, starts = arg
    result = direct_test(design_from_toml(design_toml), object_radius=radius, starts=starts)
    return xr.Dataset({"outcome": ("start", result.outcome.astype(np.int8))})


def whole_hand_volumes(problem: OptimizationProblem, evaluator: Evaluator, design: HandDesign) -> dict[float, float] | None:
    """Region volume per radius from the whole-hand field at the evaluator's hand points (None if a task failed)."""
    from handeval.region import acquisition_region, goal_for
    from handeval.study.hashing import cache_key
    from handeval.study.stage import Task

    points = evaluator.hand_points
    levels = evaluator.res.tendon_levels
    toml = dataclasses.replace(design, name="hand").to_toml()
    out = {}
    for radius in problem.objective.radii:
        above = np.flatnonzero(points[:, 2] >= radius - 1e-9)
        tasks = []
        for start in range(0, len(above), WHOLE_HAND_CHUNK):
            chunk = np.ascontiguousarray(points[above[start : start + WHOLE_HAND_CHUNK]])
            key = cache_key("optimize-whole-hand", code=_SOURCE, design=toml, radius=radius, points=chunk, levels=levels)
            tasks.append(Task(key, whole_hand_chunk, (toml, radius, chunk, levels), points=len(chunk),
                              label=f"whole hand r={radius * 1e3:g} mm"))
        results = evaluator.session.run(f"whole-hand field r={radius * 1e3:g} mm", tasks)
        if any(r is None for r in results):
            return None
        force = np.zeros((len(points), 3))
        valid = np.zeros(len(points), dtype=bool)
        force[above] = np.concatenate([r["force"].values for r in results])
        valid[above] = np.concatenate([r["status"].values[:, -1] <= 2 for r in results])
        force[~valid] = 0.0
        region = acquisition_region(None, force, goal_for(problem.objective.goal, radius), valid=valid,
                                    triangulation=evaluator.triangulation)
        out[radius] = float(region.volume)
    return out


def direct_volume(evaluator: Evaluator, design: HandDesign, radius: float, spacing: float) -> dict[str, Any]:
    """Method 1's acquisition volume (elements whose vertices all end acquired) on a hand grid of ``spacing``."""
    from handeval.methods.direct import ACQUIRED, FAILED
    from handeval.region import Triangulation
    from handeval.study.hashing import cache_key
    from handeval.study.runner import hand_point_set
    from handeval.study.stage import Task
    from handeval.study.sweep import Series, Study

    grid = evaluator.grid.replace(hand_spacing=spacing)
    points = hand_point_set(Study("direct", (Series("d", design, (radius,)),), grid))
    points = points[points[:, 2] >= radius - 1e-9]
    toml = dataclasses.replace(design, name="hand").to_toml()
    tasks = []
    for start in range(0, len(points), DIRECT_CHUNK):
        chunk = np.ascontiguousarray(points[start : start + DIRECT_CHUNK])
        key = cache_key("optimize-direct", code=_SOURCE, design=toml, radius=radius, starts=chunk)
        tasks.append(Task(key, direct_chunk, (toml, radius, chunk), points=len(chunk), label=f"direct r={radius * 1e3:g} mm"))
    results = evaluator.session.run(f"direct test {design.name}", tasks)
    outcome = np.concatenate([r["outcome"].values if r is not None else np.full(len(t.arg[2]), FAILED, dtype=np.int8)
                              for r, t in zip(results, tasks)])
    tri = Triangulation(points)
    simplices = tri.simplices
    acquired = (outcome == ACQUIRED)[simplices].all(axis=1) & ~(outcome == FAILED)[simplices].any(axis=1)
    return {"volume_m3": float(tri.volumes[acquired].sum()), "starts": int(len(points)),
            "acquired": int((outcome == ACQUIRED).sum()), "failed": int((outcome == FAILED).sum())}


# -- the confirmation -------------------------------------------------------------


def mean_over_rotations(problem: OptimizationProblem, volumes: list[dict[float, float] | None],
                        reference: dict[float, float]) -> tuple[dict[float, float] | None, list[float]]:
    """The mean volume per radius (m^3) over one design's rotations, and the objective at each; (None, []) if one
    rotation failed."""
    if not volumes or any(v is None for v in volumes):
        return None, []
    done = [v for v in volumes if v is not None]
    mean = {r: float(np.mean([v[r] for v in done])) for r in problem.objective.radii}
    return mean, [objective_value(problem, v, reference) for v in done]


def baseline_layouts(problem: OptimizationProblem) -> list[HandDesign]:
    """The base design at every feasible layout of the baseline grid (the base design alone without a paper layout)."""
    base = problem.design
    if paper_layout_of(base) is None:
        return [base]
    out = []
    for theta in problem.search.baseline_thetas:
        for spacing in problem.search.baseline_spacings:
            try:
                design = base.replace(fingers=paper_layout(theta, spacing))
                if not (design_violations(design, problem.constraints) or layout_violations(design, problem.constraints)):
                    out.append(design)
            except DesignError:
                continue
    if not out:
        raise DesignError("search.baseline_spacings", [s * 1e3 for s in problem.search.baseline_spacings],
                          "at least one baseline layout that meets the constraints")
    return out


def top_trials(problem: OptimizationProblem, result: SearchResult) -> list[Any]:
    """The best ``confirm_top`` feasible trials with distinct parameters, best first."""
    ranked = sorted((t for t in result.trials if t.feasible and math.isfinite(t.value)), key=lambda t: (-t.value, t.number))
    out, seen = [], set()
    for t in ranked:
        key = tuple(sorted((k, repr(v)) for k, v in t.params.items()))
        if key in seen:
            continue
        seen.add(key)
        out.append(t)
        if len(out) == problem.search.confirm_top:
            break
    return out


def confirm(problem: OptimizationProblem, result: SearchResult, session: Any, *,
            log: Callable[[str], None] | None = None) -> Confirmation:
    """Confirm the search's best designs (see the module docstring)."""
    from handeval.optimize.problem import design_with

    log = log or (lambda line: None)
    settings = problem.search
    evaluator = Evaluator(problem, settings.confirm_resolution, session, settings.confirm_field_engine)
    reference = reference_volumes(problem, evaluator)
    rotations = settings.confirm_rotations

    layouts = baseline_layouts(problem)
    volumes = evaluator.evaluate(layouts, stage="baseline layouts")
    scored = [(objective_value(problem, v, reference), i) for i, v in enumerate(volumes) if v is not None]
    if not scored:
        raise DesignError("design", problem.design.name, "a base design whose baseline layouts can be evaluated")
    value, index = max(scored, key=lambda s: (s[0], -s[1]))
    best_layout = paper_layout_of(layouts[index])
    label = "base design" if best_layout is None else (
        f"base design at its best grid layout (theta {math.degrees(best_layout[0]):.4g} deg, s {best_layout[1] * 1e3:.4g} mm)")
    # the baseline's layout is picked at one alignment with the hand points, as the search picks its trials; then
    # both are measured at every rotation, so neither keeps the luck of its alignment
    trials = top_trials(problem, result)
    designs = [design_with(problem.design, dict(t.params), name=f"{problem.name}_trial{t.number}") for t in trials]
    base_design = layouts[index].replace(name=f"{problem.design.name}_baseline")
    measured = rotation_volumes(evaluator, [base_design, *designs], rotations, stage="candidate layouts")
    base_volumes, base_values = mean_over_rotations(problem, measured[0], reference)
    if base_volumes is None:
        raise DesignError("design", problem.design.name, "a base design whose best baseline layout can be evaluated "
                          "at every rotation")
    baseline = Candidate(label, base_design, None, math.nan, base_volumes,
                         superposed_value=objective_value(problem, base_volumes, reference), rotation_values=base_values)
    candidates = []
    for t, design, turned in zip(trials, designs, measured[1:]):
        vol, values = mean_over_rotations(problem, turned, reference)
        if vol is None:
            continue
        candidates.append(Candidate(f"trial {t.number}", design, t.number, t.value, vol,
                                    superposed_value=objective_value(problem, vol, reference), rotation_values=values))
    log(f"handeval: confirmation: {len(candidates)} candidates and the baseline at {settings.confirm_resolution.name} "
        f"resolution ({len(evaluator.hand_points)} hand points)")

    if settings.whole_hand and len(evaluator.hand_points) <= settings.whole_hand_max_points:
        for candidate in [baseline, *candidates]:
            candidate.whole_hand = whole_hand_volumes(problem, evaluator, candidate.design)
            if candidate.whole_hand is not None:
                candidate.whole_hand_value = objective_value(problem, candidate.whole_hand, reference)

    demotions = []
    ranked = sorted(candidates, key=lambda c: (-c.confirmed_value, c.trial))
    for position, candidate in enumerate(candidates):
        if ranked.index(candidate) > position:
            demotions.append(f"{candidate.label} (search value {candidate.search_value:.4g}) is demoted: its confirmed "
                             f"value {candidate.confirmed_value:.4g} ({candidate.method}) ranks {ranked.index(candidate) + 1} "
                             f"of {len(ranked)}")
    winner = ranked[0] if ranked else baseline
    if winner is not baseline and not winner.confirmed_value > baseline.confirmed_value:
        demotions.append(f"{winner.label} is demoted: its confirmed value {winner.confirmed_value:.4g} is not above the "
                         f"baseline's {baseline.confirmed_value:.4g} ({winner.method}); the gain did not survive")
        winner = baseline

    direct: dict[str, Any] | None = None
    if settings.direct_test and winner is not baseline:
        radius = settings.direct_radius
        if radius is None:
            weights = problem.objective.weights
            radius = problem.objective.radii[int(np.argmax(weights))]
        direct = {"radius_m": radius, "spacing_m": settings.direct_spacing,
                  "winner": direct_volume(evaluator, winner.design, radius, settings.direct_spacing),
                  "baseline": direct_volume(evaluator, baseline.design, radius, settings.direct_spacing)}
        if direct["winner"]["volume_m3"] == direct["baseline"]["volume_m3"] == 0.0:
            direct["survived"] = None  # inconclusive: neither acquires on these starts
            demotions.append(f"the direct test (r = {radius * 1e3:g} mm) is inconclusive: neither {winner.label} nor "
                             "the baseline acquires a whole element of its starts (a finer direct_spacing would tell)")
        elif not direct["winner"]["volume_m3"] > direct["baseline"]["volume_m3"]:
            demotions.append(f"{winner.label} is demoted: in the direct test (r = {radius * 1e3:g} mm) it acquires "
                             f"{direct['winner']['volume_m3'] * 1e6:.4g} cm^3, the baseline "
                             f"{direct['baseline']['volume_m3'] * 1e6:.4g} cm^3; the gain did not survive")
            direct["survived"] = False
            winner = baseline
        else:
            direct["survived"] = True
    return Confirmation(settings.confirm_resolution.name, ranked, baseline, winner, demotions, reference, direct,
                        len(evaluator.hand_points))


def figure_regions(problem: OptimizationProblem, confirmation: Confirmation, session: Any,
                   radius: float | None = None) -> tuple[float, list[tuple[str, Any, HandDesign]]]:
    """The superposed regions of the winner and the baseline at the confirmation resolution, for one radius.

    Returns ``(radius, [(title, Region, design), ...])``; the radius defaults to the one with the largest weight.
    From the store's fields: no new simulation.
    """
    if radius is None:
        radius = problem.objective.radii[int(np.argmax(problem.objective.weights))]
    evaluator = Evaluator(problem, problem.search.confirm_resolution, session)
    shown = [confirmation.baseline] if confirmation.winner is confirmation.baseline else [confirmation.winner, confirmation.baseline]
    from handeval.study.runner import LayoutContext, LayoutJob, superpose_and_region

    keys = evaluator.load_fields([c.design for c in shown])
    panels = []
    for k, (candidate, key) in enumerate(zip(shown, keys)):
        context = LayoutContext.build(evaluator.hand_points, evaluator.triangulation, {key[radius]: evaluator.field(key[radius])},
                                      evaluator.grid.level, evaluator.grid.goal)
        _, region = superpose_and_region(context, LayoutJob(k, candidate.design, key[radius], radius))
        title = f"{candidate.label}: {region.volume * 1e6:.1f} cm^3 (r = {radius * 1e3:g} mm)"
        panels.append((title, region, candidate.design))
    return radius, panels
