"""``handeval.force_field``: method 3 of the paper (prescribed position, calculated force).

One simulation per object position: the sphere is fixed there (a mocap body),
the mechanism starts at rest, and the tendon tension is raised level by level
up to the actuator force; at each level the mechanism settles and the contact
force on the object, averaged over a window, is recorded; the next level
continues from the settled state. See :mod:`handeval.field.engine`.

Gravity follows ``design.gravity`` (off by default: the paper's hands work
underwater). Contacts are frictionless unless ``design.contact.friction > 0``.
With friction the settled force depends on the loading path (the ramp, the
time step, the settling): it is one of many equilibria, not *the* answer, and
the engine then needs a smaller time step (see docs/field-format.md).
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Sequence

import mujoco
import numpy as np
import xarray as xr

from handeval._version import __version__
from handeval.design.errors import DesignError
from handeval.design.types import HandDesign
from handeval.field.dataset import AXES, ForceField
from handeval.field.engine import SettleSettings, default_penetration_limit, settle_levels
from handeval.field.grid import grid_points
from handeval.field.model import build_field_model
from handeval.field.statics_engine import STATICS, resolve_field_engine
from handeval.model.settings import EngineSettings

DEFAULT_LEVELS = 8

# How a whole-hand field is computed (force_field's hand_engine): see handeval.field.hand.
HAND_ENGINES = ("decomposed", "coupled")

# The engine options force fields are computed with unless the caller passes others:
# the discrete-time integrator (implicit in position, stable with stiff contacts and
# limits at large steps) and refsafe off (docs/field-format.md, "Accuracy").
FIELD_ENGINE = EngineSettings(integrator="discrete", timestep=0.01)


def tension_levels(design: HandDesign, tendon_levels: "int | Sequence[float] | np.ndarray | None") -> np.ndarray:
    """The tendon tension of each level, N: ``n`` equal steps up to ``design.actuator.force``, or explicit values."""
    force = design.actuator.force
    if tendon_levels is None:
        tendon_levels = DEFAULT_LEVELS
    if isinstance(tendon_levels, (int, np.integer)):
        if tendon_levels < 1:
            raise DesignError("tendon_levels", tendon_levels, "at least one level")
        return force * np.arange(1, tendon_levels + 1) / tendon_levels
    levels = np.asarray(tendon_levels, dtype=float)
    if levels.ndim != 1 or len(levels) == 0 or not np.all(np.isfinite(levels)) or np.any(levels < 0):
        raise DesignError("tendon_levels", tendon_levels, "a level count or a list of non-negative tensions in N")
    return levels


def _points(points: "np.ndarray | str") -> np.ndarray:
    if isinstance(points, str):
        return grid_points(points)
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise DesignError("points", getattr(points, "shape", points), "an (n, 3) array of object centres in m")
    return points


def _attrs(
    design: HandDesign,
    object_radius: float,
    finger: int | None,
    engine: EngineSettings,
    settle: SettleSettings,
    penetration_limit: float,
) -> dict:
    attrs: dict = {
        "design_toml": design.to_toml(),
        "design_name": design.name,
        "object_radius": float(object_radius),
        "finger": -1 if finger is None else int(finger),
        "frame": "hand" if finger is None else "finger",
        "handeval_version": __version__,
        "mujoco_version": mujoco.__version__,
    }
    for field in dataclasses.fields(engine):
        value = getattr(engine, field.name)
        attrs[f"engine_{field.name}"] = int(value) if isinstance(value, bool) else value
    for field in dataclasses.fields(settle):
        value = getattr(settle, field.name)
        if field.name == "penetration_limit":
            value = float(penetration_limit)
        attrs[f"settle_{field.name}"] = "none" if value is None else int(value) if isinstance(value, bool) else value
    return attrs


def force_field(
    design: HandDesign,
    *,
    object_radius: float,
    points: "np.ndarray | str",
    tendon_levels: "int | Sequence[float] | np.ndarray | None" = None,
    finger: int | None = None,
    engine: EngineSettings | None = None,
    settle: SettleSettings | None = None,
    progress: Callable[[int], None] | None = None,
    hand_engine: str = "decomposed",
    field_engine: str = "auto",
) -> ForceField:
    """The resultant contact force on a fixed sphere at each point, for each tendon level.

    Parameters
    ----------
    design : HandDesign
    object_radius : float
        Sphere radius, m.
    points : (n, 3) float or str
        Object centres, m, in the simulated model's frame (the finger frame with
        ``finger``, the hand frame otherwise), or a grid spec for
        :func:`~handeval.field.grid_points`.
    tendon_levels : int, sequence of float or None
        Number of equal levels up to ``design.actuator.force`` (default 8), or
        the tensions themselves, N.
    finger : int or None
        Simulate finger ``finger`` alone in its own frame (the world frame of
        ``build_model(design, finger=finger)``); None simulates the whole hand.
    engine : EngineSettings or None
        Default :data:`FIELD_ENGINE`.
    settle : SettleSettings or None
        Default :class:`SettleSettings`.
    progress : callable or None
        Called with the number of points finished, as they finish.
    hand_engine : {"decomposed", "coupled"}
        For a whole-hand field: ``"decomposed"`` settles every finger alone on
        the single-finger model and simulates the hand whole only at points
        where fingers meet (:mod:`handeval.field.hand`; the field's ``coupled``
        variable says which); ``"coupled"`` simulates the hand whole at every
        point. Ignored with ``finger``.
    field_engine : {"auto", "statics", "mujoco"}
        What computes the field (docs/field-format.md, "Engines"):
        ``"statics"`` the exact quasi-static equilibrium, compiled
        (:mod:`handeval.field.statics_engine`: one finger, frictionless, gravity
        off); ``"mujoco"`` the settling engine (:func:`settle_levels`);
        ``"auto"`` (default) the exact statics where it applies, MuJoCo
        elsewhere. The field's ``field_engine`` attribute names the one used.
        ``engine`` and ``settle`` are the MuJoCo engine's (only
        ``settle.nthread`` matters to the statics engine). A decomposed
        whole-hand field applies it to the fingers settled alone (the points
        simulated whole are MuJoCo's, always); ``hand_engine="coupled"`` is MuJoCo's.

    Returns
    -------
    ForceField
        Schema in docs/interfaces.md and docs/field-format.md.
    """
    if not (isinstance(object_radius, (int, float)) and np.isfinite(object_radius) and object_radius > 0):
        raise DesignError("object_radius", object_radius, "a positive radius in m")
    if finger is None and design.actuator.transmission != "independent":
        raise DesignError(
            "actuator.transmission",
            design.actuator.transmission,
            "an independent transmission for a whole-hand field (a coupled tension depends on the pose: "
            "see handeval.field.engine.settle_levels)",
        )
    if hand_engine not in HAND_ENGINES:
        raise DesignError("hand_engine", hand_engine, f"one of {', '.join(HAND_ENGINES)}")
    # a decomposed whole hand settles each finger alone: the fingers' engine is resolved as a finger field's
    decomposed = finger is None and hand_engine == "decomposed"
    used = resolve_field_engine(field_engine, design, 0 if decomposed else finger)
    engine = engine or FIELD_ENGINE
    settle = settle or SettleSettings()
    positions = _points(points)
    tensions = tension_levels(design, tendon_levels)
    model = build_field_model(design, object_radius=object_radius, finger=finger, engine=engine)
    coupled = None
    if decomposed:
        from handeval.field.hand import settle_hand

        finger_model = build_field_model(design, object_radius=object_radius, finger=0, engine=engine)
        hand = settle_hand(
            design, model, finger_model, positions, tensions, settle, engine, progress=progress, finger_engine=used
        )
        result, coupled = hand.result, (hand.coupled, hand.coupled_level, hand.free_group)
    elif used == STATICS:
        from handeval.field.statics_engine import settle_statics

        result = settle_statics(design, object_radius, positions, tensions, nthread=settle.nthread, progress=progress)
    else:
        per_level = np.repeat(tensions[:, None], model.nu, axis=1)
        result = settle_levels(model, positions, per_level, settle, progress=progress)
    limit = settle.penetration_limit or default_penetration_limit(model)
    joints = [model.joint(j).name for j in range(model.njnt)]
    dataset = xr.Dataset(
        {
            "points": (("point", "axis"), positions.copy()),
            "force": (("point", "level", "axis"), result.force),
            "moment": (("point", "level", "axis"), result.moment),
            "tension": (("level",), tensions.copy()),
            "contact_count": (("point", "level"), result.contact_count.astype(np.int32)),
            "status": (("point", "level"), result.status.astype(np.int8)),
            "steps": (("point", "level"), result.steps.astype(np.int32)),
            "max_depth": (("point", "level"), result.max_depth),
            "timestep": (("point",), result.timestep),
            "qpos": (("point", "level", "joint"), result.qpos[:, :, : model.njnt]),
        },
        coords={"axis": list(AXES), "level": np.arange(len(tensions)), "joint": joints},
        attrs=_attrs(design, object_radius, finger, engine, settle, limit),
    )
    dataset.attrs["field_engine"] = used
    if finger is None:
        dataset.attrs["hand_engine"] = hand_engine
    if coupled is not None:
        dataset["coupled"] = (("point",), coupled[0].astype(np.int8))
        dataset["coupled"].attrs["flag_meanings"] = "0: fingers settled alone and added, 1: the hand simulated whole"
        dataset["coupled_level"] = (("point",), coupled[1].astype(np.int16))
        dataset["free_group"] = (("point",), coupled[2].astype(np.int8))
        dataset["free_group"].attrs["meaning"] = "bit i: finger i closes freely, jammed with the other fingers set (their own free closing)"
        dataset["coupled_level"].attrs["meaning"] = "first level at which fingers meet (the point is then simulated whole); -1: never"
    dataset["points"].attrs["units"] = "m"
    dataset["force"].attrs["units"] = "N"
    dataset["moment"].attrs["units"] = "N*m"
    dataset["tension"].attrs["units"] = "N"
    dataset["max_depth"].attrs["units"] = "m"
    dataset["timestep"].attrs["units"] = "s"
    dataset["qpos"].attrs["units"] = "rad"
    dataset["status"].attrs["flag_values"] = np.arange(5, dtype=np.int8)
    dataset["status"].attrs["flag_meanings"] = "converged step-capped no-contact infeasible-start penetrated"
    return ForceField(dataset)
