"""Single-finger force fields as study tasks: chunks of points, keyed by what determines them.

A finger field depends on the finger, the palm's base height and thickness
(the plane under the base), the contact model, gravity and density, the object
radius, the points, the tendon levels, the field engine (exact statics or MuJoCo),
the engine and settle settings and the code: *not* on the layout (theta, s), the palm radius, the design's name or
the other fingers. :func:`finger_design` reduces a design to exactly that
part, so every layout of a sweep maps to the same keys and the same stored
chunks, and the chunks' ``design_toml`` attribute describes that finger alone.

The points are split into chunks of :data:`CHUNK_POINTS` (a fixed size, never
derived from the number of workers: the chunking is part of the keys). Each
chunk is a pure function of its inputs, so the assembled field is
bit-identical to one :func:`handeval.force_field` call on all points, whatever
executes it.

These are the only finger-field chunks: ``open_study(...).finger_field`` and
the field stage of ``handeval paper`` and ``handeval study``
(:func:`handeval.study.runner.run_fields`) build the same :class:`FieldChunk`
with the same :func:`chunk_key`, so a finger asked for by both is simulated
once.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
from typing import Any, Callable, Sequence

import numpy as np

from handeval.design.types import Actuator, FingerPlacement, HandDesign, Palm
from handeval.model.settings import EngineSettings
from handeval.study.hashing import cache_key
from handeval.study.stage import ENGINE_ERROR, Task

# Points per chunk: seconds of work for a default field, small enough to lose little on a kill.
# Each chunk pays the engine's fixed costs once (the shared free closing, the run's last reruns):
# the quick paper run's fields took 12.7 s with 512 points per chunk, 14.9 s with 256, 12.3 s with 1,024.
CHUNK_POINTS = 512

# Settle settings that change how a field is computed but never its values (not keyed, not stored).
RUN_ONLY_SETTLE_FIELDS = ("nthread", "batch_size")

KIND = "finger-field-chunk"


def finger_design(design: HandDesign) -> HandDesign:
    """The part of ``design`` a single-finger field depends on, as a one-finger design at the palm centre.

    Layout, palm radius, name, object radii and the transmission (a coupled
    one becomes independent, as in :meth:`HandDesign.single_finger`) are
    replaced by fixed values.
    """
    return dataclasses.replace(
        design,
        name="finger",
        fingers=(FingerPlacement(angle=0.0, spacing=0.0),),
        palm=dataclasses.replace(design.palm, radius=Palm().radius),
        actuator=Actuator(force=design.actuator.force),
        object_radii=(),
    )


@dataclasses.dataclass(frozen=True)
class FieldChunk:
    """The input of one finger-field chunk (picklable).

    Attributes
    ----------
    design_toml : str
        The :func:`finger_design` as TOML.
    object_radius : float
        m.
    points : (n, 3) float64
        Object centres in the finger frame, m.
    levels : (n_levels,) float64
        Tendon tensions, N.
    engine : EngineSettings
    settle : SettleSettings
        With the run-only fields at their defaults (the worker sets its threads).
    field_engine : {"statics", "mujoco"}
        The engine that computes it (``force_field``'s ``field_engine``, resolved:
        ``"auto"`` and the engine it picks give the same chunks).
    """

    design_toml: str
    object_radius: float
    points: np.ndarray
    levels: np.ndarray
    engine: EngineSettings
    settle: Any
    field_engine: str = "mujoco"


def _keyed_settle(settle: Any) -> dict[str, Any]:
    return {f.name: getattr(settle, f.name) for f in dataclasses.fields(settle) if f.name not in RUN_ONLY_SETTLE_FIELDS}


def field_chunk_tasks(
    design: HandDesign,
    *,
    object_radius: float,
    points: np.ndarray,
    tendon_levels: "int | Sequence[float] | np.ndarray | None" = None,
    engine: EngineSettings | None = None,
    settle: Any = None,
    chunk_points: int = CHUNK_POINTS,
    field_engine: str = "auto",
) -> list[Task]:
    """The tasks of a single-finger field over ``points`` (n, 3) m, :data:`CHUNK_POINTS` points each.

    The other arguments are those of :func:`handeval.force_field`.
    """
    from handeval.design.errors import DesignError
    from handeval.field import FIELD_ENGINE, SettleSettings, tension_levels
    from handeval.field.api import _points
    from handeval.field.kernels import prepare_engine_kernels
    from handeval.field.statics_engine import STATICS, prepare_statics_kernel, resolve_field_engine

    if not (isinstance(chunk_points, int) and chunk_points >= 1):
        raise DesignError("chunk_points", chunk_points, "a positive number of points per chunk")
    part = finger_design(design)
    used = resolve_field_engine(field_engine, part, 0)
    part_toml = part.to_toml()
    positions = _points(points)
    levels = np.asarray(tension_levels(design, tendon_levels), dtype=float)
    engine = engine or FIELD_ENGINE
    settle = dataclasses.replace(settle or SettleSettings(), nthread=0, batch_size=SettleSettings().batch_size)
    # the engine's numba kernels compile (or load) once in the caller, not in each worker that starts before its cache exists
    prepare = functools.partial(prepare_statics_kernel, part) if used == STATICS else prepare_engine_kernels
    tasks = []
    for start in range(0, len(positions), chunk_points):
        chunk = FieldChunk(
            part_toml, float(object_radius), np.ascontiguousarray(positions[start : start + chunk_points]), levels,
            engine, settle, used,
        )
        tasks.append(
            Task(
                key=chunk_key(chunk),
                fn=compute_field_chunk,
                arg=chunk,
                points=len(chunk.points),
                label=f"finger field r={object_radius * 1e3:g} mm, points {start}..{start + len(chunk.points) - 1}",
                prepare=prepare,
            )
        )
    return tasks


def chunk_key(chunk: FieldChunk) -> str:
    """The cache key of a field chunk: everything in it but the settle settings that never change a value.

    The engine that computes it is part of the key: a field of the other engine is another result.

    The one key of a finger-field chunk, whichever path asks for it (``open_study(...).finger_field``,
    ``handeval paper``, ``handeval study``).
    """
    return cache_key(
        KIND,
        finger=chunk.design_toml,
        object_radius=chunk.object_radius,
        points=np.ascontiguousarray(chunk.points),
        levels=np.asarray(chunk.levels, dtype=float),
        engine=chunk.engine,
        settle=_keyed_settle(chunk.settle),
        field_engine=chunk.field_engine,
    )


def compute_field_chunk(chunk: FieldChunk) -> Any:
    """One chunk's force field as an :class:`xarray.Dataset` (runs in a worker).

    If the batch raises, the points are computed one by one and a point that
    still raises (or gives a non-finite force) gets status
    :data:`~handeval.study.stage.ENGINE_ERROR` with zero force; the errors are
    listed in the ``study_errors`` attribute (JSON).
    """
    from handeval.design.toml_format import design_from_toml
    from handeval.study.worker import cached, task_threads

    digest = hashlib.sha256(chunk.design_toml.encode()).hexdigest()
    design = cached(f"design:{digest}", lambda: design_from_toml(chunk.design_toml))
    settle = dataclasses.replace(chunk.settle, nthread=task_threads())
    dataset, errors = robust_field_dataset(chunk.points, lambda points: _field(design, chunk, points, settle))
    for name in RUN_ONLY_SETTLE_FIELDS:
        dataset.attrs.pop(f"settle_{name}", None)
    if errors:
        dataset.attrs["study_errors"] = json.dumps(errors)
    return dataset


def _field(design: HandDesign, chunk: FieldChunk, points: np.ndarray, settle: Any) -> Any:
    from handeval.field import force_field

    return force_field(
        design,
        object_radius=chunk.object_radius,
        points=points,
        tendon_levels=chunk.levels,
        finger=0,
        engine=chunk.engine,
        settle=settle,
        field_engine=chunk.field_engine,
    ).dataset


def robust_field_dataset(points: np.ndarray, compute: Callable[[np.ndarray], Any]) -> tuple[Any, list[dict[str, Any]]]:
    """``compute(points)``, a field Dataset over ``points`` (n, 3) m, that one failing point cannot lose.

    If ``compute`` raises, the points are computed one by one and a point that
    still raises gets status :data:`~handeval.study.stage.ENGINE_ERROR` with
    zero force; so does a point with a non-finite force or moment. Returns the
    Dataset and the errors (a list of ``{"point": index, "error": text}``);
    :class:`RuntimeError` if every point raises.
    """
    errors: list[dict[str, Any]]
    try:
        dataset, errors = compute(points), []
    except Exception:
        dataset, errors = _point_by_point(points, compute)
    dataset, nan_errors = _zero_non_finite(dataset)
    return dataset, errors + nan_errors


def _point_by_point(points: np.ndarray, compute: Callable[[np.ndarray], Any]) -> tuple[Any, list[dict[str, Any]]]:
    import xarray as xr

    results: list[Any] = []
    errors: list[dict[str, Any]] = []
    for index, point in enumerate(points):
        try:
            results.append(compute(point[None, :]))
        except Exception as error:
            results.append(None)
            errors.append({"point": index, "error": f"{type(error).__name__}: {error}".splitlines()[0]})
    template = next((r for r in results if r is not None), None)
    if template is None:
        raise RuntimeError(f"every point of the chunk failed; first: {errors[0]['error']}")
    filled = [r if r is not None else _error_point(template, p) for r, p in zip(results, points)]
    return xr.concat(filled, dim="point", data_vars="minimal", coords="minimal", compat="override",
                     combine_attrs="override"), errors


def _error_point(template: Any, point: np.ndarray) -> Any:
    """A one-point dataset shaped like ``template``: zero force, status ENGINE_ERROR."""
    one = template.copy(deep=True)
    for name, variable in one.data_vars.items():
        if "point" in variable.dims:
            one[name].values[...] = 0
    one["points"].values[0] = point
    one["status"].values[...] = ENGINE_ERROR
    return one


def _zero_non_finite(dataset: Any) -> tuple[Any, list[dict[str, Any]]]:
    """Points with a non-finite force or moment become ENGINE_ERROR with zero force (never NaN)."""
    bad = np.zeros(dataset.sizes["point"], dtype=bool)
    for name in ("force", "moment"):
        bad |= ~np.isfinite(dataset[name].values).reshape(len(bad), -1).all(axis=1)
    if not bad.any():
        return dataset, []
    for name in ("force", "moment"):
        values = dataset[name].values
        values[bad] = 0.0
    dataset["status"].values[bad] = ENGINE_ERROR
    return dataset, [{"point": int(i), "error": "non-finite force"} for i in np.flatnonzero(bad)]


def merged_study_errors(chunks: Sequence[Any]) -> list[dict[str, Any]]:
    """The ``study_errors`` of consecutive chunk Datasets, their point indices counted over all of them."""
    errors = []
    offset = 0
    for chunk in chunks:
        for entry in json.loads(chunk.attrs.get("study_errors", "[]")):
            errors.append({**entry, "point": entry["point"] + offset})
        offset += int(chunk.sizes["point"])
    return errors


def assemble_field(chunks: Sequence[Any], tasks: Sequence[Task] | None = None) -> Any:
    """The :class:`~handeval.field.ForceField` of a field's chunks (datasets in point order).

    A failed chunk (None) becomes its points with status
    :data:`~handeval.study.stage.ENGINE_ERROR` and zero force (its ``tasks``
    entry gives the points), so one failed chunk never ends a study; if every
    chunk failed, :class:`RuntimeError`.
    """
    import xarray as xr

    from handeval.field import ForceField

    template = next((c for c in chunks if c is not None), None)
    if template is None:
        raise RuntimeError("every chunk of the field failed; see the stage summary")
    filled = []
    for index, chunk in enumerate(chunks):
        if chunk is None:
            if tasks is None:
                raise ValueError("a chunk of the field failed and its task (its points) was not given")
            points = tasks[index].arg.points
            one = template.isel(point=[0])
            parts = [_error_point(one, p) for p in points]
            chunk = xr.concat(parts, dim="point", data_vars="minimal", coords="minimal", compat="override",
                              combine_attrs="override")
            chunk.attrs["study_errors"] = json.dumps(
                [{"point": i, "error": "the chunk failed"} for i in range(len(points))]
            )
        filled.append(chunk)
    errors = merged_study_errors(filled)
    if len(filled) == 1:
        dataset = filled[0].copy()
    else:
        dataset = xr.concat(filled, dim="point", data_vars="minimal", coords="minimal", compat="override",
                            combine_attrs="override")
    dataset.attrs = dict(template.attrs)
    dataset.attrs.pop("study_errors", None)
    if errors:
        dataset.attrs["study_errors"] = json.dumps(errors)
    return ForceField(dataset)
