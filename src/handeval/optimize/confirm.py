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
   every finger simulated together, so fingers that meet count), at one
   alignment, for the top candidate (after the ranking) and the baseline.
   ``whole_hand_scope = "region"`` (the default): on the points that decide
   the region, the vertices of each design's superposed region at the
   confirmation resolution and every point within ``whole_hand_margin``
   (default two hand spacings) of one, the superposition elsewhere; it tells
   how much of the superposed region the whole hand keeps (and what it adds
   within the margin), at a small share of the whole grid's cost.
   ``"all"``: at every hand point; where the confirmation grid has at most
   ``whole_hand_max_points`` of them, every candidate and the baseline get
   it and it is their confirmed value. Either scope falls back to the search
   resolution where the confirmation's would simulate more than
   ``whole_hand_max_points`` points per design (fine, every point: 88,837
   for the shipped example, about 30 min per design on two cores).
3. with the direct test (method 1, ``handeval.direct_test``) on the top
   candidate and the baseline at one radius: starts on a hand grid of
   ``direct_spacing`` (``direct_starts = "grid"``; starts that no finger can
   reach, farther than the finger's length plus its half-width and the
   radius from every base joint and off the palm, are not simulated: a
   neutrally buoyant sphere that nothing touches stays, ``missed``), or
   ``direct_samples`` starts drawn from method 3's region (``"region"``: the
   share acquired times the region's volume, with its binomial standard
   error).

The fields are computed with ``confirm_field_engine`` (default the search's
``field_engine``).

The *baseline* is the base design at its best layout on a grid
(``baseline_thetas`` x ``baseline_spacings``, the paper's 4 x 8 by default),
picked at the confirmation resolution (``baseline_pick = "confirm"``) or at the
search resolution (``"search"``: as the search picks its trials, so both are
selected on the same grid), then measured as the candidates. The candidates are
ranked by their confirmed value (superposition, or the whole hand where it
confirms); a candidate the search ranked higher that falls behind is *demoted*.
The top candidate is then judged against the baseline by the three checks
(:mod:`handeval.optimize.verdict`): a confirmed gain where every check that
decides says it is better, no confirmed gain where every one says it is not,
*inconclusive* where they disagree. Only a confirmed gain makes it the winner.
Every step's numbers are kept for the report.

Every simulation here is a study task (whole-hand field chunks, direct-test
chunks) through the executor and the store, so a rerun costs nothing.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable, Sequence

import numpy as np

from handeval.design.errors import DesignError
from handeval.design.layout import paper_layout
from handeval.design.types import HandDesign
from handeval.optimize.constraints import design_violations, layout_violations
from handeval.optimize.evaluate import Evaluator, rotation_volumes
from handeval.optimize.problem import OptimizationProblem
from handeval.optimize.search import SearchResult, objective_value, reference_volumes
from handeval.optimize.tasks import DIRECT_CHUNK, SOURCE, WHOLE_HAND_CHUNK, direct_chunk, whole_hand_chunk
from handeval.optimize.verdict import CONFIRMED, Check, Verdict, direct_check, value_check
from handeval.study.sweep import paper_layout_of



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
    whole_hand_resolution : str or None
        The resolution of ``whole_hand``: the confirmation's (then it is the confirmed value) or the search's.
    whole_hand_superposed : dict of radius to volume (m^3), or None
        The superposition at ``whole_hand_resolution`` and the whole-hand field's alignment (0 deg), beside it.
    whole_hand_superposed_value : float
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
    whole_hand_resolution: str | None = None
    whole_hand_superposed: dict[float, float] | None = None
    whole_hand_superposed_value: float = math.nan
    confirm_resolution: str | None = None
    whole_hand_scope: str | None = None
    whole_hand_points: int = 0
    whole_hand_converged: bool = True

    @property
    def whole_hand_confirms(self) -> bool:
        """Whether the whole-hand field was computed at every hand point of the confirmation resolution (it is then
        the confirmed value)."""
        return (self.whole_hand is not None and self.whole_hand_resolution == self.confirm_resolution
                and self.whole_hand_scope == "all")

    @property
    def rotation_spread(self) -> float:
        """Standard deviation of :attr:`rotation_values` over their mean (NaN with one rotation or a zero mean)."""
        values = self.rotation_values
        mean = float(np.mean(values)) if values else math.nan
        return float(np.std(values, ddof=1)) / mean if len(values) > 1 and mean > 0 else math.nan

    @property
    def confirmed_value(self) -> float:
        """The whole-hand value where computed at the confirmation resolution, else the superposed one."""
        return self.whole_hand_value if self.whole_hand_confirms else self.superposed_value

    @property
    def confirmed_volumes(self) -> dict[float, float]:
        """Region volume per radius (m^3) of the confirmed method."""
        return self.whole_hand if self.whole_hand_confirms and self.whole_hand is not None else self.superposed

    @property
    def method(self) -> str:
        return "whole-hand field" if self.whole_hand_confirms else "superposition"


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
    whole_hand_resolution: str | None = None
    whole_hand_points: int = 0
    timings: dict[str, tuple[float, float]] = dataclasses.field(default_factory=dict)
    verdict: Verdict | None = None
    top: Candidate | None = None

    @property
    def gain_survived(self) -> bool:
        """Whether the verdict is a confirmed gain (the top candidate is then the winner)."""
        return self.winner is not self.baseline


# -- whole-hand field and direct test as study tasks -----------------------------


Selection = tuple[np.ndarray, np.ndarray, np.ndarray, float]

# Rounds in which the region scope's whole-hand set grows to keep the seam a margin away from the region found.
GROW_ROUNDS = 6


def whole_hand_selections(evaluator: Evaluator, design: HandDesign, radii: Sequence[float], scope: str,
                          margin: float) -> dict[float, Selection]:
    """Where the whole-hand field of ``design`` is simulated, per radius of ``radii`` (m), and the field elsewhere.

    Each value is ``(indices, force, valid, superposed_volume)``: the hand points (indices into
    ``evaluator.hand_points``) to simulate whole; the force (n, 3) N and validity (n,) bool the other points
    keep; the superposed region's volume (m^3, at 0 deg; NaN with ``scope = "all"``). ``scope = "all"``: every
    point the sphere fits above the palm (the others invalid). ``"region"``: the vertices of the superposed
    region's elements and every point within ``margin`` m of one, the superposition (this evaluator, 0 deg)
    everywhere else; nothing where the superposed region is empty.
    """
    points = evaluator.hand_points
    if scope == "all":
        return {r: (np.flatnonzero(points[:, 2] >= r - 1e-9), np.zeros((len(points), 3)),
                    np.zeros(len(points), dtype=bool), math.nan) for r in radii}
    from scipy.spatial import cKDTree

    from handeval.study.runner import LayoutContext, LayoutJob, superpose_and_region

    keys = evaluator.load_fields([design])[0]
    context = LayoutContext.build(points, evaluator.triangulation, {keys[r]: evaluator.field(keys[r]) for r in radii},
                                  evaluator.grid.level, evaluator.grid.goal)
    tree = cKDTree(points)
    out = {}
    for radius in radii:
        sup, region = superpose_and_region(context, LayoutJob(0, design, keys[radius], radius))
        near = _near_region(tree, region, margin) & (points[:, 2] >= radius - 1e-9)
        out[radius] = (np.flatnonzero(near), np.array(sup.force, dtype=float), np.array(sup.valid, dtype=bool),
                       float(region.volume))
    return out


def _near_region(tree: Any, region: Any, margin: float) -> np.ndarray:
    """(n,) bool: the hand points (``tree``'s) within ``margin`` m of a vertex of one of ``region``'s elements."""
    vertices = np.unique(region.triangulation.simplices[region.reaches_goal])
    near = np.zeros(tree.n, dtype=bool)
    if len(vertices):
        for hits in tree.query_ball_point(tree.data[vertices], margin + 1e-9):
            near[hits] = True
    return near


def whole_hand_volumes(problem: OptimizationProblem, evaluator: Evaluator, design: HandDesign,
                       selections: dict[float, Selection], margin: float | None = None,
                       rounds: int = GROW_ROUNDS) -> tuple[dict[float, float] | None, int, bool]:
    """Region volume (m^3) per radius of ``selections`` (:func:`whole_hand_selections`) from the whole-hand field at
    its points, the rest of the field as the selection says.

    With ``margin`` (the region scope) the simulated set grows: while the region found has a point within
    ``margin`` of one of its vertices that is not simulated whole, those points are simulated too and the region
    found again (at most ``rounds`` times). So no part of the final region lies within ``margin`` of the seam between
    the whole-hand field and the superposition, where opposite forces could make a rest that neither field has.

    Returns ``(volumes or None if a task failed, points simulated, converged)``.
    """
    from scipy.spatial import cKDTree

    from handeval.region import acquisition_region, goal_for

    points = evaluator.hand_points
    tree = cKDTree(points) if margin is not None else None
    out, simulated, converged = {}, 0, True
    for radius, (chosen, force, valid, _) in selections.items():
        force, valid = force.copy(), valid.copy()
        done = np.zeros(len(points), dtype=bool)
        todo = chosen
        goal = goal_for(problem.objective.goal, radius, design.contact.friction)
        for step in range(rounds + 1):
            if len(todo):
                got = _whole_hand_at(evaluator, design, radius, todo)
                if got is None:
                    return None, simulated, converged
                force[todo], valid[todo] = got
                done[todo] = True
                simulated += len(todo)
            field = np.where(valid[:, None], force, 0.0)
            region = acquisition_region(None, field, goal, valid=valid, triangulation=evaluator.triangulation)
            if tree is None or margin is None:
                break
            todo = np.flatnonzero(_near_region(tree, region, margin) & ~done & (points[:, 2] >= radius - 1e-9))
            if not len(todo):
                break
            if step == rounds:
                converged = False
        out[radius] = float(region.volume)
    return out, simulated, converged


def _whole_hand_at(evaluator: Evaluator, design: HandDesign, radius: float,
                   indices: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The whole-hand field at ``evaluator.hand_points[indices]``: force (k, 3) N and validity (k,); None if a task
    failed. Chunks of :data:`WHOLE_HAND_CHUNK` points, study tasks keyed by their content."""
    from handeval.field.kernels import prepare_engine_kernels
    from handeval.study.hashing import cache_key
    from handeval.study.stage import Task

    points = evaluator.hand_points
    levels = evaluator.res.tendon_levels
    toml = dataclasses.replace(design, name="hand").to_toml()
    tasks = []
    for start in range(0, len(indices), WHOLE_HAND_CHUNK):
        chunk = np.ascontiguousarray(points[indices[start : start + WHOLE_HAND_CHUNK]])
        key = cache_key("optimize-whole-hand", code=SOURCE, design=toml, radius=radius, points=chunk, levels=levels)
        tasks.append(Task(key, whole_hand_chunk, (toml, radius, chunk, levels), points=len(chunk),
                          label=f"whole hand r={radius * 1e3:g} mm", prepare=prepare_engine_kernels))
    results = evaluator.session.run(f"whole-hand field r={radius * 1e3:g} mm", tasks)
    if any(r is None for r in results):
        return None
    return (np.concatenate([r["force"].values for r in results]),
            np.concatenate([r["status"].values[:, -1] <= 2 for r in results]))


def out_of_reach(design: HandDesign, radius: float, starts: np.ndarray) -> np.ndarray:
    """(n,) bool: the sphere at ``starts`` (n, 3) m, hand frame, is off the palm and beyond every finger's reach.

    A finger's geoms stay within its length plus its largest half-width of its base joint, whatever its pose,
    so a sphere farther than that plus its radius (and a millimetre) from every base joint is never touched.
    """
    from handeval.design.layout import finger_transforms
    from handeval.methods.direct import PALM_CONTACT_GAP

    finger = design.finger
    half = max(max(p.half_depth, p.half_width) for p in finger.phalanges)
    reach = finger.length + half + radius + 1e-3
    bases = np.array([t.apply(np.zeros((1, 3)))[0] for t in finger_transforms(design)])
    far = (np.linalg.norm(starts[:, None, :] - bases[None], axis=2) > reach).all(axis=1)
    return far & (starts[:, 2] > radius + PALM_CONTACT_GAP + 1e-3)


def direct_outcomes(evaluator: Evaluator, design: HandDesign, radius: float, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Method 1 at each of ``starts`` (n, 3) m, hand frame, through the executor and the store: its outcome
    (:data:`handeval.methods.direct.OUTCOME_NAMES`; a failed task's starts: failed) and whether it counts as
    acquired under the evaluator's goal (``"stable"``: at rest anywhere on the palm, held there; ``"paper"``:
    ``acquired``, the paper's disc), both (n,)."""
    from handeval.methods.direct import ACQUIRED, FAILED
    from handeval.study.hashing import cache_key, package_fingerprint
    from handeval.study.stage import Task

    toml = dataclasses.replace(design, name="hand").to_toml()
    tasks = []
    for start in range(0, len(starts), DIRECT_CHUNK):
        chunk = np.ascontiguousarray(starts[start : start + DIRECT_CHUNK])
        # method 1's code (handeval.methods) is not in the keys' code fingerprint: it is named here
        key = cache_key("optimize-direct", code=SOURCE, methods=package_fingerprint(("methods",)), design=toml,
                        radius=radius, starts=chunk)
        tasks.append(Task(key, direct_chunk, (toml, radius, chunk), points=len(chunk), label=f"direct r={radius * 1e3:g} mm"))
    if not tasks:
        return np.zeros(0, dtype=np.int8), np.zeros(0, dtype=bool)
    results = evaluator.session.run(f"direct test {design.name}", tasks)
    outcome = np.concatenate([r["outcome"].values if r is not None else np.full(len(t.arg[2]), FAILED, dtype=np.int8)
                              for r, t in zip(results, tasks)])
    if evaluator.grid.goal == "stable":
        on_palm = np.concatenate([r["held_on_palm"].values.astype(bool) if r is not None else np.zeros(len(t.arg[2]), bool)
                                  for r, t in zip(results, tasks)])
        return outcome, on_palm & (outcome != FAILED)
    return outcome, outcome == ACQUIRED


def direct_volume(evaluator: Evaluator, design: HandDesign, radius: float, spacing: float) -> dict[str, Any]:
    """Method 1's acquisition volume (elements whose vertices all end acquired) on a hand grid of ``spacing``.

    Returns ``volume_m3``, ``starts``, ``simulated`` (the others are out of every finger's reach:
    :func:`out_of_reach`, ``missed``), ``acquired``, ``failed``.
    """
    from handeval.methods.direct import FAILED, MISSED
    from handeval.region import Triangulation
    from handeval.study.runner import hand_point_set
    from handeval.study.sweep import Series, Study

    grid = evaluator.grid.replace(hand_spacing=spacing)
    points = hand_point_set(Study("direct", (Series("d", design, (radius,)),), grid))
    points = points[points[:, 2] >= radius - 1e-9]
    outcome = np.full(len(points), MISSED, dtype=np.int8)
    taken = np.zeros(len(points), dtype=bool)
    run = np.flatnonzero(~out_of_reach(design, radius, points))
    outcome[run], taken[run] = direct_outcomes(evaluator, design, radius, np.ascontiguousarray(points[run]))
    tri = Triangulation(points)
    simplices = tri.simplices
    acquired = taken[simplices].all(axis=1) & ~(outcome == FAILED)[simplices].any(axis=1)
    return {"volume_m3": float(tri.volumes[acquired].sum()), "starts": int(len(points)), "simulated": int(len(run)),
            "acquired": int(taken.sum()), "failed": int((outcome == FAILED).sum())}


def direct_on_region(evaluator: Evaluator, design: HandDesign, radius: float, samples: int, seed: int) -> dict[str, Any]:
    """Method 1 at ``samples`` starts drawn from method 3's region (superposition, at the evaluator's resolution,
    0 deg): element centroids, drawn without replacement with probability in proportion to element volume (seeded).

    "Acquired" is :func:`direct_outcomes`'s, under the evaluator's goal. The acquired fraction estimates the share
    of the region's volume that method 1 acquires; ``volume_m3`` is that
    fraction times the region's volume (``method3_volume_m3``), with ``stderr_m3`` its binomial standard error.
    """
    from handeval.methods.direct import FAILED, OUTCOME_NAMES
    from handeval.study.runner import LayoutContext, LayoutJob, superpose_and_region

    key = evaluator.load_fields([design])[0][radius]
    context = LayoutContext.build(evaluator.hand_points, evaluator.triangulation, {key: evaluator.field(key)},
                                  evaluator.grid.level, evaluator.grid.goal)
    _, region = superpose_and_region(context, LayoutJob(0, design, key, radius))
    tri = region.triangulation
    inside = np.flatnonzero(region.reaches_goal)
    region_volume = float(region.volume)
    out: dict[str, Any] = {"method3_volume_m3": region_volume, "starts": 0, "simulated": 0, "acquired": 0, "failed": 0,
                           "volume_m3": 0.0, "stderr_m3": 0.0, "fraction": math.nan}
    if not len(inside):
        return out
    weights = tri.volumes[inside]
    count = min(samples, len(inside))
    pick = np.random.default_rng(seed).choice(inside, size=count, replace=False, p=weights / weights.sum())
    starts = np.ascontiguousarray(tri.points[tri.simplices[pick]].mean(axis=1))
    outcome, taken = direct_outcomes(evaluator, design, radius, starts)
    acquired, failed = int(taken.sum()), int((outcome == FAILED).sum())
    fraction = acquired / count
    out["outcomes"] = {name: int((outcome == code).sum()) for code, name in OUTCOME_NAMES.items()}
    out.update(starts=count, simulated=count, acquired=acquired, failed=failed, fraction=fraction,
               volume_m3=fraction * region_volume,
               stderr_m3=math.sqrt(fraction * (1 - fraction) / count) * region_volume)
    return out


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


class _Clock:
    """Wall and CPU seconds (this process) of each part of the confirmation, in order."""

    def __init__(self) -> None:
        import time

        self._time = time
        self.parts: dict[str, tuple[float, float]] = {}
        self._start = (time.perf_counter(), time.process_time())

    def lap(self, name: str) -> None:
        wall, cpu = self._time.perf_counter(), self._time.process_time()
        self.parts[name] = (wall - self._start[0], cpu - self._start[1])
        self._start = (wall, cpu)


def pick_baseline(problem: OptimizationProblem, evaluator: Evaluator, search_evaluator: Evaluator) -> tuple[HandDesign, float, str]:
    """The base design at its best baseline layout: (design, its value where picked, the resolution it was picked at)."""
    settings = problem.search
    picker = search_evaluator if settings.baseline_pick == "search" else evaluator
    reference = reference_volumes(problem, picker)
    layouts = baseline_layouts(problem)
    volumes = picker.evaluate(layouts, stage="baseline layouts")
    scored = [(objective_value(problem, v, reference), i) for i, v in enumerate(volumes) if v is not None]
    if not scored:
        raise DesignError("design", problem.design.name, "a base design whose baseline layouts can be evaluated")
    value, index = max(scored, key=lambda s: (s[0], -s[1]))
    return layouts[index], value, picker.res.name


def confirm(problem: OptimizationProblem, result: SearchResult, session: Any, *,
            log: Callable[[str], None] | None = None) -> Confirmation:
    """Confirm the search's best designs (see the module docstring)."""
    from handeval.optimize.problem import design_with

    log = log or (lambda line: None)
    clock = _Clock()
    settings = problem.search
    evaluator = Evaluator(problem, settings.confirm_resolution, session, settings.confirm_field_engine)
    search_evaluator = Evaluator(problem, settings.resolution, session)
    reference = reference_volumes(problem, evaluator)
    rotations = settings.confirm_rotations

    # the baseline's layout is picked at one alignment with the hand points, as the search picks its trials; then
    # both are measured at every rotation, so neither keeps the luck of its alignment
    best_base, picked_value, picked_at = pick_baseline(problem, evaluator, search_evaluator)
    best_layout = paper_layout_of(best_base)
    label = "base design" if best_layout is None else (
        f"base design at its best grid layout (theta {math.degrees(best_layout[0]):.4g} deg, s {best_layout[1] * 1e3:.4g} mm)")
    clock.lap("baseline layouts")
    trials = top_trials(problem, result)
    designs = [design_with(problem.design, dict(t.params), name=f"{problem.name}_trial{t.number}") for t in trials]
    base_design = best_base.replace(name=f"{problem.design.name}_baseline")
    measured = rotation_volumes(evaluator, [base_design, *designs], rotations, stage="candidate layouts")
    base_volumes, base_values = mean_over_rotations(problem, measured[0], reference)
    if base_volumes is None:
        raise DesignError("design", problem.design.name, "a base design whose best baseline layout can be evaluated "
                          "at every rotation")
    confirm_name = settings.confirm_resolution.name
    baseline = Candidate(label, base_design, None, picked_value if picked_at == settings.resolution.name else math.nan,
                         base_volumes, superposed_value=objective_value(problem, base_volumes, reference),
                         rotation_values=base_values, confirm_resolution=confirm_name)
    candidates = []
    for t, design, turned in zip(trials, designs, measured[1:]):
        vol, values = mean_over_rotations(problem, turned, reference)
        if vol is None:
            continue
        candidates.append(Candidate(f"trial {t.number}", design, t.number, t.value, vol,
                                    superposed_value=objective_value(problem, vol, reference), rotation_values=values,
                                    confirm_resolution=confirm_name))
    log(f"handeval: confirmation: {len(candidates)} candidates and the baseline at {confirm_name} "
        f"resolution ({len(evaluator.hand_points)} hand points)")
    clock.lap("superposition at the confirmation resolution")

    # the whole-hand field for every design where it is the confirmed value (every hand point at the confirmation
    # resolution, within whole_hand_max_points); else, after the ranking, for the top candidate and the baseline
    whole_at: Evaluator | None = None
    if settings.whole_hand and settings.whole_hand_scope == "all" and \
            len(evaluator.hand_points) <= settings.whole_hand_max_points:
        whole_at = evaluator
        for candidate in [baseline, *candidates]:
            _whole_hand(problem, evaluator, candidate, reference,
                        whole_hand_selections(evaluator, candidate.design, problem.objective.radii, "all", 0.0))
        clock.lap("whole-hand field")

    demotions = []
    ranked = sorted(candidates, key=lambda c: (-c.confirmed_value, c.trial))
    for position, candidate in enumerate(candidates):
        if ranked.index(candidate) > position:
            demotions.append(f"{candidate.label} (search value {candidate.search_value:.4g}) is demoted: its confirmed "
                             f"value {candidate.confirmed_value:.4g} ({candidate.method}) ranks {ranked.index(candidate) + 1} "
                             f"of {len(ranked)}")
    top = ranked[0] if ranked else None
    pair = [baseline] if top is None else [top, baseline]

    if settings.whole_hand and whole_at is None:
        whole_at = _whole_hand_pair(problem, evaluator, search_evaluator, pair)
        clock.lap("whole-hand field")

    direct: dict[str, Any] | None = None
    if settings.direct_test:
        # on the top candidate and the baseline, like for like, whatever the other checks say
        radius = settings.direct_radius
        if radius is None:
            weights = problem.objective.weights
            radius = problem.objective.radii[int(np.argmax(weights))]
        direct = {"radius_m": radius, "spacing_m": settings.direct_spacing, "starts": settings.direct_starts,
                  "samples": settings.direct_samples}
        for who, tested in zip(("candidate", "baseline") if top is not None else ("baseline",), pair):
            direct[who] = _direct(evaluator, tested, radius, settings)
            direct[who]["design"] = tested.label
        clock.lap("direct test")

    verdict = Verdict.of(None if top is None else top.label, "the baseline",
                         [] if top is None else _checks(problem, evaluator, top, baseline, direct))
    winner = top if top is not None and verdict.status == CONFIRMED else baseline
    if top is not None and winner is baseline:
        demotions.append(f"{top.label} is not the result: {verdict.text()}")
    return Confirmation(confirm_name, ranked, baseline, winner, demotions, reference, direct,
                        len(evaluator.hand_points), whole_at.res.name if whole_at is not None else None,
                        len(whole_at.hand_points) if whole_at is not None else 0, clock.parts, verdict, top)


def _direct(evaluator: Evaluator, candidate: Candidate, radius: float, settings: Any) -> dict[str, Any]:
    """The direct test of one design (see :func:`direct_on_region`, :func:`direct_volume`)."""
    if settings.direct_starts == "region":
        return direct_on_region(evaluator, candidate.design, radius, settings.direct_samples, settings.seed)
    out = direct_volume(evaluator, candidate.design, radius, settings.direct_spacing)
    out["method3_volume_m3"] = candidate.confirmed_volumes[radius]  # the region at the confirmation
    out["stderr_m3"] = math.nan  # a grid's count, no sampling error
    return out


def _checks(problem: OptimizationProblem, evaluator: Evaluator, top: Candidate, baseline: Candidate,
            direct: dict[str, Any] | None) -> list[Check]:
    """The verdict's checks of ``top`` against ``baseline`` (:mod:`handeval.optimize.verdict`)."""
    settings = problem.search
    checks = [value_check("superposition", f"at {evaluator.res.name}, mean of {settings.confirm_rotations} rotations",
                          top.superposed_value, baseline.superposed_value)]
    if settings.whole_hand:
        where = {"region": "near the superposed regions", "all": "at every hand point"}[top.whole_hand_scope or
                                                                                          settings.whole_hand_scope]
        checks.append(value_check("whole-hand field", f"at {top.whole_hand_resolution or 'n/a'}, {where}, 0 deg",
                                  top.whole_hand_value, baseline.whole_hand_value))
    if direct is not None:
        radius = direct["radius_m"]
        c, b = direct.get("candidate", {}), direct.get("baseline", {})
        how = (f"method 1, r = {radius * 1e3:g} mm, " + (f"{settings.direct_samples} starts drawn from each region"
               if settings.direct_starts == "region" else f"starts every {settings.direct_spacing * 1e3:g} mm"))
        checks.append(direct_check(how, c.get("volume_m3", math.nan), b.get("volume_m3", math.nan),
                                   c.get("stderr_m3", math.nan), b.get("stderr_m3", math.nan)))
    return checks


def _whole_hand_pair(problem: OptimizationProblem, evaluator: Evaluator, search_evaluator: Evaluator,
                     pair: list[Candidate]) -> Evaluator:
    """The whole-hand field of the top candidate and the baseline (in place), at the confirmation resolution where
    neither simulates more than ``whole_hand_max_points`` points, else at the search's; the evaluator used."""
    settings = problem.search
    chosen = search_evaluator
    for at in (evaluator, search_evaluator):
        margin = settings.whole_hand_margin if settings.whole_hand_margin is not None else 2 * at.res.hand_spacing
        selections = [whole_hand_selections(at, c.design, problem.objective.radii, settings.whole_hand_scope, margin)
                      for c in pair]
        if at is search_evaluator or max(sum(len(s[0]) for s in sel.values()) for sel in selections) \
                <= settings.whole_hand_max_points:
            chosen = at
            break
    reference = reference_volumes(problem, chosen)
    for candidate, selection in zip(pair, selections):
        candidate.whole_hand_scope = settings.whole_hand_scope
        _whole_hand(problem, chosen, candidate, reference, selection,
                    margin if settings.whole_hand_scope == "region" else None)
        if settings.whole_hand_scope == "region":
            candidate.whole_hand_superposed = {r: sel[3] for r, sel in selection.items()}
        else:
            candidate.whole_hand_superposed = chosen.evaluate([candidate.design], stage="superposition beside the whole hand")[0]
        if candidate.whole_hand_superposed is not None:
            candidate.whole_hand_superposed_value = objective_value(problem, candidate.whole_hand_superposed, reference)
    return chosen


def _whole_hand(problem: OptimizationProblem, evaluator: Evaluator, candidate: Candidate, reference: dict[float, float],
                selections: dict[float, Selection], margin: float | None = None) -> None:
    """``candidate``'s whole-hand volumes at ``evaluator``'s resolution on ``selections`` (in place; ``margin``: the
    region scope's, see :func:`whole_hand_volumes`)."""
    candidate.whole_hand, candidate.whole_hand_points, candidate.whole_hand_converged = whole_hand_volumes(
        problem, evaluator, candidate.design, selections, margin)
    candidate.whole_hand_resolution = evaluator.res.name
    if candidate.whole_hand_scope is None:
        candidate.whole_hand_scope = "all"
    if candidate.whole_hand is not None:
        candidate.whole_hand_value = objective_value(problem, candidate.whole_hand, reference)


def figure_regions(problem: OptimizationProblem, confirmation: Confirmation, session: Any,
                   radius: float | None = None) -> tuple[float, list[tuple[str, Any, HandDesign]]]:
    """The superposed regions of the winner and the baseline at the confirmation resolution, for one radius.

    Returns ``(radius, [(title, Region, design), ...])``; the radius defaults to the one with the largest weight.
    From the store's fields: no new simulation.
    """
    if radius is None:
        radius = problem.objective.radii[int(np.argmax(problem.objective.weights))]
    evaluator = Evaluator(problem, problem.search.confirm_resolution, session, problem.search.confirm_field_engine)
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
