"""The MuJoCo model a force field is computed on: the design's model plus a fixed sphere and the engine's sensors."""

from __future__ import annotations

import mujoco

from handeval.design.types import HandDesign
from handeval.field.engine import add_field_sensors
from handeval.model.build import ObjectSpec, build_spec, check_rest_pose
from handeval.model.settings import EngineSettings


def build_field_model(
    design: HandDesign,
    *,
    object_radius: float,
    finger: int | None = None,
    engine: EngineSettings | None = None,
) -> mujoco.MjModel:
    """Compile ``design`` with a fixed (mocap) sphere of ``object_radius`` (m) and the field sensors.

    ``finger=N`` builds finger N alone in its own frame (the world frame of
    ``build_model(design, finger=N)``); ``None`` builds the whole hand, whose
    fingers may touch each other at rest (the paper's s = 0 layouts).
    """
    spec = build_spec(design, finger=finger, obj=ObjectSpec(radius=object_radius), engine=engine)
    add_field_sensors(spec)
    model = spec.compile()
    check_rest_pose(model, design, allow_finger_contact=True)
    return model
