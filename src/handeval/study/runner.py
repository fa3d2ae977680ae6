"""Run a study: one finger field per (finger design, radius), then superposition and region per layout.

Stages (each timed in :attr:`StudyResult.timings`, seconds):

``fields``
    For every distinct finger design (:func:`handeval.study.field_chunks.finger_design`)
    and object radius, the single-finger field on a grid over the finger's
    workspace (:func:`handeval.region.superpose.finger_workspace_bounds`), in
    chunks of points (:mod:`handeval.study.field_chunks`), through the executor. With ``grid.mirror`` only
    ``y >= 0`` is simulated and the rest is its mirror image (see
    :func:`mirror_field`), after a check on a few mirrored points that the
    engine is symmetric there (otherwise the whole grid is simulated).
``triangulation``
    The hand points, shared by every radius and layout, are triangulated once.
``layouts``
    Per case (design) and radius: superposition, the acquisition region on the
    shared triangulation, and a row of the results table. Tasks go through the
    executor with the fields and the triangulation as their shared input, and
    through the store like the field chunks (:mod:`handeval.study.layout_results`):
    a finished study run again computes nothing (:attr:`StudyResult.counters`).

Tasks are module-level functions of picklable inputs and results come back in
task order, so a serial, local-process or Dask executor gives the same table.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import math
import time
from typing import Any, Callable, Sequence

import numpy as np

from handeval.design.errors import DesignError
from handeval.design.types import HandDesign
from handeval.region.superpose import (
    FingerFieldInterpolator,
    SuperposedField,
    field_arrays,
    field_dataset,
    finger_workspace_bounds,
    grid_axis,
    grid_points_from_axes,
    superpose,
)
from handeval.study.field_chunks import CHUNK_POINTS, assemble_field, compute_field_chunk, field_chunk_tasks, finger_design
from handeval.study.layout_results import layout_key, points_identity
from handeval.study.stage import ENGINE_ERROR, Task, prepare_tasks, run_stage
from handeval.study.sweep import Case, Study, paper_layout_of

# Points mirrored and simulated as a check that the field is symmetric under y -> -y.
MIRROR_CHECK_POINTS = 24
# Mirrored forces must agree to this, N: the field layer's own mirror test bound
# (tests/field/test_physics.py, FIELD_MIRROR_ATOL_N: MuJoCo's collision of mirrored
# geometry is not bit-symmetric; the settling tolerance bounds the difference).
MIRROR_CHECK_ATOL_N = 1e-3

# Coordinates are compared after rounding to this, m (grids built from the same anchors agree to round-off).
COORDINATE_QUANTUM_M = 1e-9

# Tendon levels of the ramp up to the actuator force (the field layer's default is 8).
DEFAULT_TENDON_LEVELS = 8

# The variables of a field that the later stages use (kept of each assembled field).
FIELD_VARIABLES = ("points", "force", "moment", "tension", "contact_count", "status")

# Status of the points of a chunk whose task failed (handeval.study.stage.ENGINE_ERROR).
TASK_FAILED_STATUS = ENGINE_ERROR


@dataclasses.dataclass(frozen=True)
class FieldSpec:
    """One single-finger field to compute.

    Attributes
    ----------
    key : str
        What the field depends on besides its points: the
        :func:`~handeval.study.field_chunks.finger_design` as TOML and the radius (:func:`field_key`).
    design : HandDesign
        The design the field is computed for (only its finger part matters).
    radius : float
        Object radius, m.
    points : (n, 3) float
        Finger-frame object centres to simulate, m (``y >= 0`` when mirrored).
    mirrored : bool
        Whether ``points`` hold only ``y >= 0``.
    tendon_levels : int
    field_engine : {"auto", "statics", "mujoco"}
        The study's ``[grid] field_engine``.
    """

    key: str
    design: HandDesign
    radius: float
    points: np.ndarray
    mirrored: bool
    tendon_levels: int
    field_engine: str = "auto"

    def tasks(self, points: np.ndarray | None = None, chunk_points: int = CHUNK_POINTS) -> list[Any]:
        """The field chunk tasks of ``points`` (default: the spec's own) for this finger and radius."""
        return field_chunk_tasks(
            self.design, object_radius=self.radius, points=self.points if points is None else points,
            tendon_levels=self.tendon_levels, chunk_points=chunk_points, field_engine=self.field_engine,
        )


def field_key(design: HandDesign, radius: float) -> str:
    """The identity of a design's single-finger field at ``radius`` (m), as TOML text with the radius."""
    return f"{finger_design(design).to_toml()}\n# object_radius = {radius!r} m\n"


@dataclasses.dataclass
class StudyResult:
    """Everything a study produced.

    Attributes
    ----------
    study : Study
    rows : list of dict
        The results table, one row per (case, radius); see :func:`layout_row`.
    fields : dict of str to xarray.Dataset
        The full (mirrored back) single-finger fields by field key.
    field_keys : dict of (int, float) to str
        The field key of (case index, radius).
    cases : list of Case
    hand_points : (n, 3) float
        m, hand frame.
    triangulation : handeval.region.Triangulation
    timings : dict of str to float
        Wall time per stage, s.
    mirror_checked : dict of str to bool
        Per field key: True when the field was mirrored after a symmetry check
        that passed, False when the check failed and the full grid was simulated.
    stage_summaries : list of dict
        With a store: the field stages' summaries (points simulated and taken
        from the store, flagged points by reason) and the layout stage's
        (``unit`` "layouts": its points are layouts),
        :meth:`handeval.study.stage.StageSummary.to_dict`.
    counters : dict of str to int
        What this run computed: ``points_computed`` (simulations),
        ``points_cached``, ``layouts_computed`` (superposition plus region),
        ``layouts_cached``. A finished study run again computes 0 points and
        0 layouts. Without a store everything is computed.
    """

    study: Study
    rows: list[dict[str, Any]]
    fields: dict[str, Any]
    field_keys: dict[tuple[int, float], str]
    cases: list[Case]
    hand_points: np.ndarray
    triangulation: Any
    timings: dict[str, float]
    mirror_checked: dict[str, bool]
    stage_summaries: list[dict[str, Any]] = dataclasses.field(default_factory=list)
    counters: dict[str, int] = dataclasses.field(default_factory=dict)
    whole_hand: list[dict[str, Any]] = dataclasses.field(default_factory=list)  # handeval.study.whole_hand checks

    def layout(self, case_index: int, radius: float) -> tuple[SuperposedField, Any]:
        """Superposed field and region of one (case, radius), recomputed from the stored field."""
        context = LayoutContext.build(
            self.hand_points, self.triangulation, self.fields, self.study.grid.level, self.study.grid.goal
        )
        job = LayoutJob(case_index, self.cases[case_index].design, self.field_keys[(case_index, radius)], radius)
        return superpose_and_region(context, job)


# -- grids ---------------------------------------------------------------------


def quantized(values: np.ndarray | float) -> np.ndarray:
    """Coordinates rounded to :data:`COORDINATE_QUANTUM_M` (for matching points of grids)."""
    return np.round(np.asarray(values) / COORDINATE_QUANTUM_M) * COORDINATE_QUANTUM_M


def finger_grid_axes(design: HandDesign, radius: float, spacing: float, *, z_anchor: float, mirror: bool) -> tuple[np.ndarray, ...]:
    """Axes of the finger-frame field grid over the finger's workspace, m.

    x and y nodes are multiples of ``spacing`` (y from 0 when ``mirror``); z
    nodes are ``z_anchor - base_height + k * spacing``, so that they meet the
    hand points' layers, plus one node exactly at ``radius - base_height``
    (the object resting on the palm), so that no hand point above the palm
    interpolates from a node inside it.
    """
    lo, hi = finger_workspace_bounds(design, radius)
    h = design.palm.base_height
    x = grid_axis(lo[0], hi[0], spacing, 0.0)
    y = grid_axis(0.0 if mirror else lo[1], hi[1], spacing, 0.0)
    z = grid_axis(lo[2], hi[2], spacing, z_anchor - h)
    floor = radius - h
    z = np.concatenate([[floor], z[z > floor + COORDINATE_QUANTUM_M]])
    return tuple(quantized(a) for a in (x, y, z))


def hand_point_set(study: Study) -> np.ndarray:
    """The hand points shared by every radius and layout of ``study``, m, hand frame.

    A grid: x and y multiples of ``hand_spacing`` within ``hand_radius``; z
    from the smallest radius (the smallest object resting on the palm) up to
    ``hand_top`` in steps of ``hand_spacing``. Scattered: as many points,
    seeded, in the same box (with its corners), of which one layer per object
    radius lies on the plane ``z = radius`` (the object resting on the palm,
    as many points as a grid layer, 2-D Sobol): the grid has these planes
    among its layers, and without them the lowest feasible elements of a
    radius stop short of the palm at a random height (a thin, uneven goal and
    palm layer; see :func:`handeval.region.acquisition_region` on walls).
    """
    grid = study.grid
    designs = [s.design for s in study.series]
    half = grid.hand_radius if grid.hand_radius is not None else max(d.palm.radius for d in designs)
    z0 = min(study.radii)
    top = grid.hand_top if grid.hand_top is not None else max(
        d.finger.length + d.palm.base_height for d in designs
    ) + max(study.radii)
    axes: tuple[np.ndarray, ...] = (grid_axis(-half, half, grid.hand_spacing, 0.0), grid_axis(-half, half, grid.hand_spacing, 0.0),
            grid_axis(z0, top, grid.hand_spacing, z0))
    axes = tuple(quantized(a) for a in axes)
    if grid.hand_points == "grid":
        return grid_points_from_axes(axes)
    from handeval.region.points import scattered_points

    n = int(np.prod([len(a) for a in axes]))
    bounds = np.array([[a[0], a[-1]] for a in axes])
    palms = sorted({float(quantized(r)) for r in study.radii if bounds[2, 0] < r < bounds[2, 1]})
    per_layer = len(axes[0]) * len(axes[1])
    layers = [
        np.column_stack([scattered_points(bounds[:2], per_layer, seed=grid.seed + 1 + k), np.full(per_layer, z)])
        for k, z in enumerate(palms)
    ]
    bulk = scattered_points(bounds, n - 8 - per_layer * len(palms), seed=grid.seed, corners=True)
    return np.concatenate([bulk, *layers]) if layers else bulk


# -- the field stage -------------------------------------------------------------


def mirror_field(dataset: Any) -> Any:
    """A field over ``y >= 0`` completed by its mirror image in the finger's x-z plane.

    Points with ``y > 0`` are reflected to ``-y``; force ``(Fx, -Fy, Fz)``;
    the moment, a pseudo-vector, ``(-Mx, My, -Mz)``; everything else (status,
    contact counts, joint angles) is copied. Exact when the finger is symmetric
    in y (joint axes +y, shapes symmetric about the x-z plane).
    """
    import xarray as xr

    y = dataset["points"].sel(axis="y").values
    if np.any(y < -COORDINATE_QUANTUM_M):
        raise DesignError("field", "points with y < 0", "a half field (y >= 0) to mirror")
    upper = dataset.isel(point=np.flatnonzero(y > COORDINATE_QUANTUM_M))
    flip = xr.DataArray([1.0, -1.0, 1.0], dims="axis", coords={"axis": dataset["axis"].values})
    mirrored = upper.copy()
    mirrored["points"] = upper["points"] * flip
    mirrored["force"] = upper["force"] * flip
    mirrored["moment"] = upper["moment"] * -flip
    return xr.concat([dataset, mirrored], dim="point", data_vars="minimal", coords="minimal", compat="override",
                     combine_attrs="override")


def _mirror_check_points(points: np.ndarray, count: int) -> np.ndarray:
    """Deterministic sample of points with y > 0, spread over the grid (every k-th)."""
    upper = points[points[:, 1] > COORDINATE_QUANTUM_M]
    if len(upper) == 0:
        return upper
    step = max(1, len(upper) // count)
    return upper[::step][:count]


def mirror_check_points(spec: FieldSpec) -> np.ndarray:
    """The points that check a half field's symmetry: a sample of its y > 0 points, mirrored to -y, m."""
    return _mirror_check_points(spec.points, MIRROR_CHECK_POINTS) * [1.0, -1.0, 1.0]


def mirror_symmetric(half: Any, mirrored: Any) -> bool:
    """Whether the simulated mirrored sample matches the half field: same statuses, forces within :data:`MIRROR_CHECK_ATOL_N`.

    ``mirrored`` is the sample's field (a Dataset); None (its task failed) is not a match.
    """
    if mirrored is None:
        return False
    sample = mirrored["points"].values * [1.0, -1.0, 1.0]
    base = field_dataset(half).isel(point=_point_index(field_dataset(half)["points"].values, sample))
    if np.any(mirrored["status"].values >= TASK_FAILED_STATUS):
        return False
    same_status = np.array_equal(base["status"].values, mirrored["status"].values)
    same_force = np.abs(base["force"].values * [1.0, -1.0, 1.0] - mirrored["force"].values).max() <= MIRROR_CHECK_ATOL_N
    return bool(same_status and same_force)


def _point_index(points: np.ndarray, query: np.ndarray) -> np.ndarray:
    """Index of each query point in ``points`` (matching after :func:`quantized`)."""
    lookup = {tuple(p): i for i, p in enumerate(quantized(points))}
    try:
        return np.array([lookup[tuple(q)] for q in quantized(query)], dtype=np.int64)
    except KeyError as missing:
        raise DesignError("points", str(missing), "points of the field") from None


def field_specs(study: Study, tendon_levels: int = DEFAULT_TENDON_LEVELS) -> tuple[list[FieldSpec], dict[tuple[int, float], str], list[Case]]:
    """The distinct fields a study needs, and which one (:func:`field_key`) each (case, radius) uses."""
    cases = study.cases()
    radius_of_series = {s.name: s.object_radii for s in study.series}
    z0 = min(study.radii)
    specs: dict[str, FieldSpec] = {}
    keys: dict[tuple[int, float], str] = {}
    for i, case in enumerate(cases):
        for radius in radius_of_series[case.series]:
            key = field_key(case.design, radius)
            keys[(i, radius)] = key
            if key not in specs:
                axes = finger_grid_axes(
                    case.design, radius, study.grid.finger_spacing, z_anchor=z0, mirror=study.grid.mirror
                )
                specs[key] = FieldSpec(key, case.design, radius, grid_points_from_axes(axes), study.grid.mirror, tendon_levels,
                                     study.grid.field_engine)
    return list(specs.values()), keys, cases


def run_fields(
    specs: Sequence[FieldSpec],
    executor: Any,
    *,
    chunk_points: int = CHUNK_POINTS,
    store: Any = None,
    progress: Any = None,
    summaries: list[dict[str, Any]] | None = None,
    identities: dict[str, dict[str, list[str]]] | None = None,
) -> tuple[dict[str, Any], dict[str, bool]]:
    """Compute every field (chunked, through ``executor``); mirror the half fields back.

    The chunks are :mod:`handeval.study.field_chunks` tasks, the same as
    ``open_study(...).finger_field`` asks for with the same points. With a
    ``store``, each stage's summary (a dict) is appended to ``summaries``.
    ``identities``, if given, receives per field key ``{"chunks": [...],
    "failed": [...]}``: the keys of the chunks the field was made of (its
    mirror check included) and of those that failed, what the field's layouts
    are keyed on (:func:`handeval.study.layout_results.layout_key`).

    Returns
    -------
    fields : dict of key to Dataset (full fields, the :data:`FIELD_VARIABLES`)
    mirror_checked : dict of key to bool
    """
    tasks: list[Any] = []
    spans: list[tuple[int, int]] = []
    check_index: dict[int, int] = {}
    for k, spec in enumerate(specs):
        own = spec.tasks(chunk_points=chunk_points)
        spans.append((len(tasks), len(tasks) + len(own)))
        tasks += own
        check = mirror_check_points(spec) if spec.mirrored else np.empty((0, 3))
        if len(check):  # computed (and stored) with the rest, so a rerun simulates nothing
            check_index[k] = len(tasks)
            tasks += spec.tasks(check, chunk_points=len(check))
    summaries = [] if summaries is None else summaries
    results = _map_with_store(executor, tasks, store, progress, summaries)
    fields: dict[str, Any] = {}
    checked: dict[str, bool] = {}
    for k, spec in enumerate(specs):
        start, stop = spans[k]
        parts, part_tasks = results[start:stop], tasks[start:stop]
        used = [(t, r) for t, r in zip(part_tasks, parts)]
        if k in check_index:
            used.append((tasks[check_index[k]], results[check_index[k]]))
        if spec.mirrored:
            half = assemble_field(parts, part_tasks).dataset
            symmetric = k not in check_index or mirror_symmetric(half, results[check_index[k]])
            checked[spec.key] = symmetric
            if symmetric:
                fields[spec.key] = mirror_field(half[list(FIELD_VARIABLES)])
            else:
                lower = spec.points[spec.points[:, 1] > COORDINATE_QUANTUM_M] * [1.0, -1.0, 1.0]
                extra = spec.tasks(lower, chunk_points=chunk_points)
                rest = _map_with_store(executor, extra, store, progress, summaries)
                used += list(zip(extra, rest))
                parts, part_tasks = [*parts, *rest], [*part_tasks, *extra]
        if spec.key not in fields:
            fields[spec.key] = assemble_field(parts, part_tasks).dataset[list(FIELD_VARIABLES)]
        if identities is not None:
            identities[spec.key] = {"chunks": [t.key for t, _ in used], "failed": [t.key for t, r in used if r is None]}
    return fields, checked


def _map_with_store(executor: Any, tasks: list[Any], store: Any, progress: Any, summaries: list[Any]) -> list[Any]:
    """Field chunk results in task order: through :func:`handeval.study.stage.run_stage` with a store, else the executor.

    With a store, stored chunks are taken from it, the others computed and
    committed as they complete (so a killed study resumes), and the stage's
    summary (computed, cached, flagged points) is appended to ``summaries``;
    a chunk whose task failed is None (:func:`~handeval.study.field_chunks.assemble_field` flags its points).
    """
    if store is not None:
        # Record the keys before computing them, so `handeval store gc` keeps what this study uses.
        keys = sorted(task.key for task in tasks)
        record = hashlib.sha256("\n".join(keys).encode()).hexdigest()[:16]
        store.set_study_keys(f"finger-fields-{record}", keys)
        results, summary = run_stage("finger fields", tasks, store=store, executor=executor, progress=progress)
        summaries.append(summary.to_dict())
        return results
    results = []
    prepare_tasks(tasks)
    with progress.stage("finger fields", sum(t.points for t in tasks)) if progress is not None \
            else contextlib.nullcontext() as bar:
        for task, result in zip(tasks, executor.map(compute_field_chunk, [t.arg for t in tasks])):
            results.append(result)
            if bar is not None:
                bar.advance(task.points)
    return results


# -- the layout stage ------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class LayoutJob:
    """One (case, radius) to evaluate."""

    case_index: int
    design: HandDesign
    field_key: str
    radius: float


@dataclasses.dataclass
class LayoutContext:
    """What every layout task shares: hand points, their triangulation, and the field interpolators."""

    hand_points: np.ndarray
    triangulation: Any
    interpolators: dict[str, FingerFieldInterpolator]
    fields: dict[str, Any]
    level: int
    goal: str = "stable"

    @classmethod
    def build(
        cls, hand_points: np.ndarray, triangulation: Any, fields: dict[str, Any], level: int, goal: str = "stable"
    ) -> "LayoutContext":
        interps = {}
        for key, field in fields.items():
            arrays = field_arrays(field, level)
            interps[key] = FingerFieldInterpolator(arrays["points"], arrays["force"], arrays["infeasible"], arrays["failed"])
        return cls(hand_points, triangulation, interps, fields, level, goal)


def superpose_and_region(context: LayoutContext, job: LayoutJob, goal: str | None = None) -> tuple[SuperposedField, Any]:
    """The superposed field and the acquisition region of one layout, under ``goal`` (default the context's)."""
    sup = superpose(
        context.fields[job.field_key], job.design, context.hand_points, level=context.level,
        interpolator=context.interpolators[job.field_key],
    )
    return sup, layout_region(context, job, sup, goal or context.goal)


def layout_region(context: LayoutContext, job: LayoutJob, sup: SuperposedField, goal: str) -> Any:
    """The acquisition region of a superposed layout under the goal named ``goal`` (:func:`handeval.region.goal_for`)."""
    from handeval.region import acquisition_region, goal_for

    return acquisition_region(
        None, sup.force, goal_for(goal, job.radius, job.design.contact.friction), valid=sup.valid,
        triangulation=context.triangulation
    )


def evaluate_layout(context: LayoutContext, job: LayoutJob) -> dict[str, Any]:
    """A task: superpose, find the region under both goals, and summarise it (see :func:`layout_row`)."""
    from handeval.region import GOAL_NAMES

    sup = superpose(
        context.fields[job.field_key], job.design, context.hand_points, level=context.level,
        interpolator=context.interpolators[job.field_key],
    )
    regions = {name: layout_region(context, job, sup, name) for name in GOAL_NAMES}
    return layout_summary(job, sup, regions, context.goal, context.hand_points)


def layout_summary(
    job: LayoutJob, sup: SuperposedField, regions: dict[str, Any], goal: str, hand_points: np.ndarray
) -> dict[str, Any]:
    """Counts of one layout: region size under the chosen goal and volume under each, seat, feasibility.

    ``positions`` counts the hand points where this object can be at all (its
    centre at least one radius above the palm); ``infeasible`` those among
    them where it overlaps a finger or the palm at rest. ``seat`` says where
    the paths from the paper's goal disc end under the stable goal
    (:func:`handeval.region.seat_summary`).
    """
    from handeval.region import seat_summary

    region = regions[goal]
    above = hand_points[:, 2] >= job.radius - 1e-9
    seat = seat_summary(regions["stable"], regions["paper"].goal)
    return {
        "count": region.count,
        "volume_m3": region.volume,
        **{f"volume_{name}_m3": r.volume for name, r in regions.items()},
        "goal_count": region.goal_count,
        "stable_seats": seat["stable_seats"],
        "seat": seat["text"],
        "excluded_elements": region.n_excluded,
        "positions": int(above.sum()),
        "infeasible": int((sup.infeasible & above).sum()),
        "failed": int(sup.failed.sum()),
        "patched": int(sup.patched.sum()),
        "outside": int(sup.outside.any(axis=1).sum()),
    }


def fingers_touch(design: HandDesign) -> bool:
    """Whether the design's fingers touch each other at rest (:func:`handeval.model.fingers_touch_at_rest`)."""
    from handeval.model import build_model, fingers_touch_at_rest

    model = build_model(design, allow_finger_contact=True)
    return bool(fingers_touch_at_rest(model, design))


# The entry of a stored layout result that says whether the fingers touch at rest.
FINGERS_TOUCH = "fingers_touch"

# Flag of a row whose layout task failed (its counts are -1, its volumes NaN).
LAYOUT_FAILED_FLAG = "layout-failed"


def layout_task(context: LayoutContext, job: LayoutJob) -> Any:
    """A task of the layout stage: :func:`evaluate_layout` and :func:`fingers_touch`, as a Dataset (stored).

    See :func:`handeval.study.layout_results.summary_dataset`; the touch test is
    built once per design in each worker.
    """
    from handeval.study.layout_results import summary_dataset
    from handeval.study.worker import cached

    summary = evaluate_layout(context, job)
    digest = hashlib.sha256(job.design.to_toml().encode()).hexdigest()
    touching = cached(f"fingers-touch:{digest}", lambda: fingers_touch(job.design))
    return summary_dataset({**summary, FINGERS_TOUCH: touching})


def region_settings(study: Study) -> dict[str, Any]:
    """Every setting a layout's region depends on besides its field, design, radius and hand points.

    The tendon level, the goal (``[grid] goal``), and the sink, slide and
    lookahead settings :func:`superpose_and_region` passes to
    :func:`handeval.region.acquisition_region`. A layout's cache key holds
    this dict (:func:`handeval.study.layout_results.layout_key`): a new
    setting is one entry here.
    """
    from handeval.region.acquisition import SINK_RTOL
    from handeval.region.successor import LOOKAHEAD

    return {
        "level": study.grid.level,
        "goal": study.grid.goal,
        "sink_rtol": SINK_RTOL,
        "sink_atol": None,
        "slide": True,
        "lookahead": LOOKAHEAD,
    }


def layout_row(study: Study, case: Case, radius: float, summary: dict[str, Any], touching: bool) -> dict[str, Any]:
    """One row of the results table (units in the column names)."""
    layout = paper_layout_of(case.design)
    shapes = sorted({p.shape for p in case.design.finger.phalanges})
    row: dict[str, Any] = {
        "series": case.series,
        "shape": "+".join(shapes),
        "theta_deg": math.degrees(layout[0]) if layout else math.nan,
        "s_mm": layout[1] * 1e3 if layout else math.nan,
        "radius_mm": radius * 1e3,
    }
    values = dict(case.values)
    for parameter in study.parameters:
        if parameter.path in ("layout.theta", "layout.spacing"):
            continue
        row[parameter.column] = parameter.display(values[parameter.path]) if parameter.path in values else math.nan
    row.update(
        count=summary["count"],
        volume_cm3=summary["volume_m3"] * 1e6,
        goal=study.grid.goal,
        volume_stable_cm3=summary["volume_stable_m3"] * 1e6,
        volume_paper_cm3=summary["volume_paper_m3"] * 1e6,
        stable_seats=summary["stable_seats"],
        seat=summary["seat"],
        goal_count=summary["goal_count"],
        positions=summary["positions"],
        infeasible=summary["infeasible"],
        failed=summary["failed"],
        patched=summary["patched"],
        outside=summary["outside"],
        excluded_elements=summary["excluded_elements"],
        flags=";".join(f for f, on in (("finger-contact", touching), ("failed-points", summary["failed"] > 0),
                                       ("outside-points", summary["outside"] > 0)) if on),
    )
    return row


def run_study(
    study: Study,
    *,
    executor: Any = None,
    store: Any = None,
    progress: Any = None,
    tendon_levels: int = DEFAULT_TENDON_LEVELS,
) -> StudyResult:
    """Run every stage of ``study`` and return the results (nothing is written).

    Parameters
    ----------
    study : Study
    executor : handeval.study executor or None
        Default :class:`handeval.study.executors.SerialExecutor`.
    store : ResultStore or None
        Finger-field chunks and layout results are looked up and committed there.
    progress : handeval.study.progress.Progress or None
    tendon_levels : int
        Levels of the tendon ramp of each field.
    """
    from handeval.region import Triangulation
    from handeval.study.executors import SerialExecutor

    executor = executor or SerialExecutor()
    timings: dict[str, float] = {}

    start = time.perf_counter()
    specs, keys, cases = field_specs(study, tendon_levels)
    stage_summaries: list[dict[str, Any]] = []
    identities: dict[str, dict[str, list[str]]] = {}
    fields, checked = run_fields(
        specs, executor, store=store, progress=progress, summaries=stage_summaries, identities=identities
    )
    timings["fields"] = time.perf_counter() - start

    start = time.perf_counter()
    hand_points = hand_point_set(study)
    triangulation = Triangulation(hand_points)
    timings["triangulation"] = time.perf_counter() - start

    start = time.perf_counter()
    radius_of_series = {s.name: s.object_radii for s in study.series}
    jobs = [
        LayoutJob(i, case.design, keys[(i, r)], r) for i, case in enumerate(cases) for r in radius_of_series[case.series]
    ]
    hand_id = points_identity(hand_points)
    settings = region_settings(study)
    tasks = [
        Task(layout_key(field=identities[j.field_key], design=j.design, radius=j.radius, hand_points=hand_id, region=settings),
             layout_task, j, points=1, label=_layout_label(cases[j.case_index], j.radius))
        for j in jobs
    ]

    def context() -> LayoutContext:
        return LayoutContext.build(hand_points, triangulation, fields, study.grid.level, study.grid.goal)

    outcomes = _run_layouts(executor, tasks, context, progress, store, stage_summaries)
    rows = _layout_rows(study, cases, jobs, outcomes)
    timings["layouts"] = time.perf_counter() - start
    counters = _counters(stage_summaries, store, sum(len(s.points) for s in specs), len(tasks))
    result = StudyResult(study, rows, fields, keys, cases, hand_points, triangulation, timings, checked, stage_summaries,
                         counters)
    start = time.perf_counter()
    from handeval.study.whole_hand import apply_whole_hand

    result.whole_hand = apply_whole_hand(result)
    timings["whole hand"] = time.perf_counter() - start
    return result


def _layout_label(case: Case, radius: float) -> str:
    layout = paper_layout_of(case.design)
    where = f"theta {math.degrees(layout[0]):g} deg, s {layout[1] * 1e3:g} mm" if layout else str(dict(case.values))
    return f"layout {case.series}, {where}, r={radius * 1e3:g} mm"


def _run_layouts(executor: Any, tasks: list[Any], context: Callable[[], LayoutContext], progress: Any, store: Any,
                 summaries: list[dict[str, Any]]) -> list[Any]:
    """The layout stage's results (Datasets, None for a failed task), through the store when there is one."""
    from handeval.study.executors import Failure

    name = "superposition + regions"
    if store is not None:
        keys = sorted(task.key for task in tasks)
        record = hashlib.sha256("\n".join(keys).encode()).hexdigest()[:16]
        store.set_study_keys(f"layouts-{record}", keys)  # the gc roots, before computing
        results, summary = run_stage(name, tasks, store=store, executor=executor, progress=progress,
                                     shared_factory=context, unit="layouts")
        summaries.append(summary.to_dict())
        return results
    out: list[Any] = [None] * len(tasks)
    with progress.stage(name, len(tasks), unit="layouts") if progress is not None else contextlib.nullcontext() as bar:
        for index, outcome in executor.run(layout_task, [t.arg for t in tasks], shared=context()):
            out[index] = None if isinstance(outcome, Failure) else outcome
            if bar is not None:
                bar.advance(1)
    return out


def _layout_rows(study: Study, cases: list[Case], jobs: list[LayoutJob], outcomes: list[Any]) -> list[dict[str, Any]]:
    """The results table from the layout results; a failed layout gets a flagged row (counts -1, volumes NaN)."""
    from handeval.study.layout_results import summary_from_dataset

    summaries = [summary_from_dataset(o) if o is not None else None for o in outcomes]
    template = next((s for s in summaries if s is not None), None)
    if template is None:
        raise DesignError("layouts", f"{len(jobs)} failed tasks", "at least one layout that computes")
    rows = []
    missing = {k: math.nan if isinstance(v, float) else "" if isinstance(v, str) else False if isinstance(v, bool) else -1
               for k, v in template.items()}
    for job, stored in zip(jobs, summaries):
        failed = stored is None
        summary = dict(missing if stored is None else stored)
        touching = bool(summary.pop(FINGERS_TOUCH))
        row = layout_row(study, cases[job.case_index], job.radius, summary, touching)
        if failed:
            row["flags"] = ";".join(filter(None, [row["flags"], LAYOUT_FAILED_FLAG]))
        rows.append(row)
    return rows


def _counters(summaries: list[dict[str, Any]], store: Any, points: int, layouts: int) -> dict[str, int]:
    """Points simulated and layouts computed by this run, and those taken from the store."""
    if store is None:
        return {"points_computed": points, "points_cached": 0, "layouts_computed": layouts, "layouts_cached": 0}
    fields = [s for s in summaries if s["unit"] == "points"]
    layout = [s for s in summaries if s["unit"] == "layouts"]
    return {
        "points_computed": sum(s["points_computed"] for s in fields),
        "points_cached": sum(s["points_cached"] for s in fields),
        "layouts_computed": sum(s["points_computed"] for s in layout),
        "layouts_cached": sum(s["points_cached"] for s in layout),
    }


__all__ = [
    "FieldSpec",
    "StudyResult",
    "LayoutJob",
    "LayoutContext",
    "run_study",
    "run_fields",
    "field_specs",
    "hand_point_set",
    "finger_grid_axes",
    "mirror_field",
    "mirror_check_points",
    "field_key",
    "evaluate_layout",
    "layout_task",
    "region_settings",
    "superpose_and_region",
    "layout_row",
]
