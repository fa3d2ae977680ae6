"""Run a study: one finger field per (finger design, radius), then superposition and region per layout.

Stages (each timed in :attr:`StudyResult.timings`, seconds):

``fields``
    For every distinct finger design (:func:`handeval.study.sweep.finger_key`)
    and object radius, the single-finger field on a grid over the finger's
    workspace (:func:`handeval.region.superpose.finger_workspace_bounds`), in
    chunks of points, through the executor. With ``grid.mirror`` only
    ``y >= 0`` is simulated and the rest is its mirror image (see
    :func:`mirror_field`), after a check on a few mirrored points that the
    engine is symmetric there (otherwise the whole grid is simulated).
``triangulation``
    The hand points, shared by every radius and layout, are triangulated once.
``layouts``
    Per case (design) and radius: superposition, the acquisition region on the
    shared triangulation, and a row of the results table. Tasks go through the
    executor with the fields and the triangulation as their shared input.

Tasks are module-level functions of picklable inputs and results come back in
task order, so a serial, local-process or Dask executor gives the same table.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import time
from typing import Any, Callable, Sequence

import numpy as np

from handeval.design.errors import DesignError
from handeval.design.toml_format import design_from_toml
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
from handeval.study.field_chunks import merged_study_errors, robust_field_dataset
from handeval.study.stage import ENGINE_ERROR
from handeval.study.sweep import Case, Study, finger_key, paper_layout_of

# Points per field task: about a second of simulation each (docs/interfaces.md: tasks last seconds).
# Each chunk pays the engine's fixed costs once (the shared free closing, the run's last reruns):
# the quick run's fields took 12.7 s with 512 points per chunk, 14.9 s with 256, 12.3 s with 1,024.
FIELD_CHUNK_POINTS = 512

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

# The variables of a field that the later stages use (a failed chunk is rebuilt with these only).
FIELD_VARIABLES = ("points", "force", "moment", "tension", "contact_count", "status")

# Status of the points of a chunk whose task failed (handeval.study.stage.ENGINE_ERROR).
TASK_FAILED_STATUS = ENGINE_ERROR


@dataclasses.dataclass(frozen=True)
class FieldSpec:
    """One single-finger field to compute.

    Attributes
    ----------
    key : str
        ``finger_key(design)`` and the radius: what the field depends on.
    design_toml : str
        The design (TOML text) the finger model is built from.
    radius : float
        Object radius, m.
    points : (n, 3) float
        Finger-frame object centres to simulate, m (``y >= 0`` when mirrored).
    mirrored : bool
        Whether ``points`` hold only ``y >= 0``.
    tendon_levels : int
    """

    key: str
    design_toml: str
    radius: float
    points: np.ndarray
    mirrored: bool
    tendon_levels: int


@dataclasses.dataclass(frozen=True)
class FieldChunk:
    """A field task: some points of one field."""

    design_toml: str
    radius: float
    points: np.ndarray
    tendon_levels: int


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
        With a store: the field stage's summaries (points computed and cached,
        flagged points by reason), :meth:`handeval.study.stage.StageSummary.to_dict`.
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

    def layout(self, case_index: int, radius: float) -> tuple[SuperposedField, Any]:
        """Superposed field and region of one (case, radius), recomputed from the stored field."""
        context = LayoutContext.build(
            self.hand_points, self.triangulation, self.fields, self.study.grid.level, self.study.grid.goal
        )
        job = LayoutJob(case_index, self.cases[case_index].design, self.field_keys[(case_index, radius)], radius)
        return superpose_and_region(context, job)


# -- grids ---------------------------------------------------------------------


def quantized(values: np.ndarray) -> np.ndarray:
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
    axes = (grid_axis(-half, half, grid.hand_spacing, 0.0), grid_axis(-half, half, grid.hand_spacing, 0.0),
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


def compute_field_chunk(chunk: FieldChunk) -> Any:
    """The single-finger field at one chunk of points: the :data:`FIELD_VARIABLES` of its Dataset.

    A pure function of ``chunk``. Only what the later stages read is kept (and
    stored): that also keeps the chunk within what netCDF files can hold. A
    point whose simulation raises or gives a non-finite force is flagged
    (status :data:`TASK_FAILED_STATUS`, zero force, listed in the
    ``study_errors`` attribute) and the chunk's other points are kept
    (:func:`handeval.study.field_chunks.robust_field_dataset`).
    """
    from handeval.field import SettleSettings, force_field
    from handeval.study.worker import task_threads

    design = design_from_toml(chunk.design_toml)
    # The executor decides how many threads MuJoCo's batch may use in this process (never changes a result).
    settle = SettleSettings(nthread=task_threads())

    def compute(points: np.ndarray) -> Any:
        field = force_field(
            design, object_radius=chunk.radius, points=points, finger=0, tendon_levels=chunk.tendon_levels, settle=settle
        )
        return field_dataset(field)[list(FIELD_VARIABLES)]

    dataset, errors = robust_field_dataset(chunk.points, compute)
    # netCDF holds no booleans: store flags as 0/1 (as the field layer does for its engine settings)
    dataset.attrs = {k: int(v) if isinstance(v, (bool, np.bool_)) else v for k, v in dataset.attrs.items()}
    if errors:
        dataset.attrs["study_errors"] = json.dumps(errors)
    return dataset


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


def mirror_check_chunk(spec: FieldSpec) -> FieldChunk | None:
    """The chunk that checks a half field's symmetry: a sample of its y > 0 points, mirrored to -y."""
    sample = _mirror_check_points(spec.points, MIRROR_CHECK_POINTS)
    if len(sample) == 0:
        return None
    return FieldChunk(spec.design_toml, spec.radius, sample * [1.0, -1.0, 1.0], spec.tendon_levels)


def mirror_symmetric(half: Any, mirrored: Any) -> bool:
    """Whether the simulated mirrored sample matches the half field: same statuses, forces within :data:`MIRROR_CHECK_ATOL_N`."""
    if mirrored is None:
        return True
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
    """The distinct fields a study needs, and which one each (case, radius) uses."""
    cases = study.cases()
    radius_of_series = {s.name: s.object_radii for s in study.series}
    z0 = min(study.radii)
    specs: dict[str, FieldSpec] = {}
    keys: dict[tuple[int, float], str] = {}
    for i, case in enumerate(cases):
        base = finger_key(case.design)
        for radius in radius_of_series[case.series]:
            key = f"{base}\n# object_radius = {radius!r} m\n"
            keys[(i, radius)] = key
            if key not in specs:
                axes = finger_grid_axes(
                    case.design, radius, study.grid.finger_spacing, z_anchor=z0, mirror=study.grid.mirror
                )
                specs[key] = FieldSpec(key, base, radius, grid_points_from_axes(axes), study.grid.mirror, tendon_levels)
    return list(specs.values()), keys, cases


def run_fields(
    specs: Sequence[FieldSpec],
    executor: Any,
    *,
    chunk_points: int = FIELD_CHUNK_POINTS,
    store: Any = None,
    progress: Any = None,
    summaries: list[dict[str, Any]] | None = None,
) -> tuple[dict[str, Any], dict[str, bool]]:
    """Compute every field (chunked, through ``executor``); mirror the half fields back.

    With a ``store``, each stage's summary (a dict) is appended to ``summaries``.

    Returns
    -------
    fields : dict of key to Dataset (full fields)
    mirror_checked : dict of key to bool
    """

    chunks: list[FieldChunk] = []
    owner: list[int] = []
    check_index: dict[int, int] = {}
    for k, spec in enumerate(specs):
        for start in range(0, len(spec.points), chunk_points):
            chunks.append(FieldChunk(spec.design_toml, spec.radius, spec.points[start : start + chunk_points], spec.tendon_levels))
            owner.append(k)
        check = mirror_check_chunk(spec) if spec.mirrored else None
        if check is not None:  # computed (and stored) with the rest, so a rerun simulates nothing
            check_index[k] = len(chunks)
            chunks.append(check)
            owner.append(-1)
    summaries = [] if summaries is None else summaries
    results = _map_with_store(executor, chunks, store, progress, summaries)
    parts: dict[int, list[Any]] = {}
    for k, result in zip(owner, results):
        if k >= 0:
            parts.setdefault(k, []).append(result)
    fields: dict[str, Any] = {}
    checked: dict[str, bool] = {}
    for k, spec in enumerate(specs):
        half = _concat_chunks(parts[k])
        if not spec.mirrored:
            fields[spec.key] = half
            continue
        symmetric = mirror_symmetric(half, results[check_index[k]] if k in check_index else None)
        checked[spec.key] = symmetric
        if symmetric:
            fields[spec.key] = mirror_field(half)
        else:
            lower = spec.points[spec.points[:, 1] > COORDINATE_QUANTUM_M] * [1.0, -1.0, 1.0]
            extra = [FieldChunk(spec.design_toml, spec.radius, lower[s : s + chunk_points], spec.tendon_levels)
                     for s in range(0, len(lower), chunk_points)]
            rest = list(_map_with_store(executor, extra, store, progress, summaries))
            fields[spec.key] = _concat_chunks([half, *rest])
    return fields, checked


def _concat_chunks(parts: Sequence[Any]) -> Any:
    """Consecutive field Datasets as one, along ``point``; their ``study_errors`` merged (indices over all)."""
    import xarray as xr

    whole = xr.concat(parts, dim="point", data_vars="minimal", coords="minimal", compat="override",
                      combine_attrs="override") if len(parts) > 1 else parts[0].copy()
    errors = merged_study_errors(parts)
    whole.attrs.pop("study_errors", None)
    if errors:  # the points that were flagged because their simulation failed, and why
        whole.attrs["study_errors"] = json.dumps(errors)
    return whole


def failed_chunk(chunk: FieldChunk, template: Any) -> Any:
    """A stand-in for a chunk whose task failed: zero forces, status :data:`TASK_FAILED_STATUS` (not usable)."""
    import xarray as xr

    n, levels = len(chunk.points), template.sizes["level"]
    return xr.Dataset(
        {
            "points": (("point", "axis"), np.asarray(chunk.points, dtype=float)),
            "force": (("point", "level", "axis"), np.zeros((n, levels, 3))),
            "moment": (("point", "level", "axis"), np.zeros((n, levels, 3))),
            "tension": template["tension"],
            "contact_count": (("point", "level"), np.zeros((n, levels), dtype=np.int32)),
            "status": (("point", "level"), np.full((n, levels), TASK_FAILED_STATUS, dtype=np.int8)),
        },
        coords={"axis": template["axis"].values},
        attrs=dict(template.attrs),
    )


def _map_with_store(executor: Any, chunks: list[FieldChunk], store: Any, progress: Any, summaries: list[Any]) -> list[Any]:
    """Field chunks in order: through :func:`handeval.study.stage.run_stage` with a store, else the executor.

    With a store, stored chunks are taken from it, the others computed and
    committed as they complete (so a killed study resumes), and the stage's
    summary (computed, cached, flagged points) is appended to ``summaries``. A chunk whose task failed becomes a
    :func:`failed_chunk`.
    """
    if store is not None:
        from handeval.study.stage import Task, run_stage

        tasks = [Task(chunk_key(c), compute_field_chunk, c, points=len(c.points), label=f"r={c.radius * 1e3:g} mm")
                 for c in chunks]
        # Record the keys before computing them, so `handeval store gc` keeps what this study uses.
        keys = sorted(task.key for task in tasks)
        record = hashlib.sha256("\n".join(keys).encode()).hexdigest()[:16]
        store.set_study_keys(f"finger-fields-{record}", keys)
        results, summary = run_stage("finger fields", tasks, store=store, executor=executor, progress=progress)
        summaries.append(summary.to_dict())
    else:
        results = []
        with progress.stage("finger fields", sum(len(c.points) for c in chunks)) if progress is not None \
                else contextlib.nullcontext() as bar:
            for chunk, result in zip(chunks, executor.map(compute_field_chunk, chunks)):
                results.append(result)
                if bar is not None:
                    bar.advance(len(chunk.points))
    template = next((r for r in results if r is not None), None)
    if template is None:
        raise DesignError("finger fields", f"{len(chunks)} failed tasks", "at least one field chunk that computes")
    return [r[list(FIELD_VARIABLES)] if r is not None else failed_chunk(c, template) for c, r in zip(chunks, results)]


def chunk_key(chunk: FieldChunk) -> str:
    """Content key of a field chunk: the design, radius, points, levels and the engine defaults."""
    from handeval.field import FIELD_ENGINE, SettleSettings
    from handeval.study.hashing import cache_key

    return cache_key(
        "finger-field-chunk",
        design=chunk.design_toml,
        radius=chunk.radius,
        points=np.ascontiguousarray(chunk.points),
        tendon_levels=chunk.tendon_levels,
        engine=FIELD_ENGINE,
        settle=SettleSettings(),
    )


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
        None, sup.force, goal_for(goal, job.radius), valid=sup.valid, triangulation=context.triangulation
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
        Finger-field chunks are looked up and committed there.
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
    field_summaries: list[dict[str, Any]] = []
    fields, checked = run_fields(specs, executor, store=store, progress=progress, summaries=field_summaries)
    timings["fields"] = time.perf_counter() - start

    start = time.perf_counter()
    hand_points = hand_point_set(study)
    triangulation = Triangulation(hand_points)
    timings["triangulation"] = time.perf_counter() - start

    start = time.perf_counter()
    context = LayoutContext.build(hand_points, triangulation, fields, study.grid.level, study.grid.goal)
    radius_of_series = {s.name: s.object_radii for s in study.series}
    jobs = [
        LayoutJob(i, case.design, keys[(i, r)], r) for i, case in enumerate(cases) for r in radius_of_series[case.series]
    ]
    summaries = _run_layouts(executor, context, jobs, progress)
    touching = {i: fingers_touch(case.design) for i, case in enumerate(cases)}
    rows = [layout_row(study, cases[j.case_index], j.radius, s, touching[j.case_index]) for j, s in zip(jobs, summaries)]
    timings["layouts"] = time.perf_counter() - start
    return StudyResult(study, rows, fields, keys, cases, hand_points, triangulation, timings, checked, field_summaries)


def _run_layouts(executor: Any, context: LayoutContext, jobs: list[LayoutJob], progress: Any) -> list[dict[str, Any]]:
    if progress is None:
        return list(executor.map(evaluate_layout, jobs, shared=context))
    out = []
    with progress.stage("superposition + regions", len(jobs), unit="layouts") as bar:
        for summary in executor.map(evaluate_layout, jobs, shared=context):
            out.append(summary)
            bar.advance(1)
    return out


__all__ = [
    "FieldSpec",
    "FieldChunk",
    "StudyResult",
    "LayoutJob",
    "LayoutContext",
    "run_study",
    "run_fields",
    "field_specs",
    "hand_point_set",
    "finger_grid_axes",
    "mirror_field",
    "mirror_check_chunk",
    "compute_field_chunk",
    "evaluate_layout",
    "superpose_and_region",
    "layout_row",
]
