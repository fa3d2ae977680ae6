"""The MuJoCo model a force field is computed on: the design's model plus a fixed sphere and the engine's sensors."""

from __future__ import annotations

import mujoco

from handeval.design.types import HandDesign
from handeval.field.engine import add_field_sensors
from handeval.model.build import SINGLE_FINGER_PALM_HALF_SIZE, ObjectSpec, build_spec, check_rest_pose
from handeval.model.settings import EngineSettings


def _palm_as_plane(spec: mujoco.MjSpec, design: HandDesign, *, single_finger: bool) -> None:
    """Make the palm plate the plane of its top surface.

    The fingers close towards the palm centre, so they only ever touch the
    plate's top face: the plane z = -palm.base_height in a finger frame, z = 0
    in the hand frame (the statics reference uses the same plane). MuJoCo's
    dedicated plane colliders give steady contacts there, where the general
    convex colliders (box or disc against a cylinder phalanx) let a
    cylinder's rim creep into the plate under a large tendon force. As a
    consequence an object centre less than its radius above that plane is
    infeasible even beyond the disc's rim.
    """
    palm = spec.geom("palm")
    palm.type = mujoco.mjtGeom.mjGEOM_PLANE
    palm.pos = [0.0, 0.0, -design.palm.base_height if single_finger else 0.0]
    palm.size = [SINGLE_FINGER_PALM_HALF_SIZE, SINGLE_FINGER_PALM_HALF_SIZE, 0.01]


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
    _palm_as_plane(spec, design, single_finger=finger is not None)
    add_field_sensors(spec)
    model = spec.compile()
    check_rest_pose(model, design, allow_finger_contact=True)
    return model
