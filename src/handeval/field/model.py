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


def _colliding_geom_pairs(model: mujoco.MjModel) -> list[tuple[int, int]]:
    """The geom pairs MuJoCo's dynamic collision can test (contype/conaffinity, weld and parent filters)."""
    filter_parent = not model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_FILTERPARENT
    pairs = []
    for g1 in range(model.ngeom):
        for g2 in range(g1 + 1, model.ngeom):
            if not (
                model.geom_contype[g1] & model.geom_conaffinity[g2] or model.geom_contype[g2] & model.geom_conaffinity[g1]
            ):
                continue
            w1, w2 = model.body_weldid[model.geom_bodyid[g1]], model.body_weldid[model.geom_bodyid[g2]]
            if w1 == w2:
                continue
            p1, p2 = model.body_weldid[model.body_parentid[w1]], model.body_weldid[model.body_parentid[w2]]
            if filter_parent and ((w1 == p2 and p2 != 0) or (w2 == p1 and p1 != 0)):
                continue
            pairs.append((g1, g2))
    return pairs


_PAIR_PARAMETERS = ("condim", "friction", "solref", "solimp", "margin", "gap")


def _explicit_contact_pairs(spec: mujoco.MjSpec) -> None:
    """Replace the dynamic collision filter by explicit ``<pair>`` elements, when that changes no contact parameter.

    MuJoCo then skips its broad phase (measured: +19 % steps/s on the paper
    finger). Every pair the filters let through becomes a pair with the geoms'
    own parameters, so this is done only when all those geoms share the same
    contact parameters and priority (then no mixing rule applies); otherwise
    the spec is left as it is.
    """
    model = spec.compile()
    pairs = _colliding_geom_pairs(model)
    used = sorted({g for pair in pairs for g in pair})
    if not used:
        return
    first = used[0]
    for g in used[1:]:
        if model.geom_priority[g] != model.geom_priority[first] or model.geom_solmix[g] != model.geom_solmix[first]:
            return
        for name in _PAIR_PARAMETERS:
            if not (getattr(model, f"geom_{name}")[g] == getattr(model, f"geom_{name}")[first]).all():
                return
    names = [model.geom(g).name for g in range(model.ngeom)]
    slide, spin, roll = (float(x) for x in model.geom_friction[first])  # a contact's 5 = (slide, slide, spin, roll, roll)
    if any(not names[g] for g in used):
        return
    for g1, g2 in pairs:
        spec.add_pair(
            geomname1=names[g1],
            geomname2=names[g2],
            condim=int(model.geom_condim[first]),
            friction=[slide, slide, spin, roll, roll],
            solref=list(model.geom_solref[first]),
            solimp=list(model.geom_solimp[first]),
            margin=float(model.geom_margin[first]),
            gap=float(model.geom_gap[first]),
        )
    for geom in spec.geoms:
        geom.contype = 0
        geom.conaffinity = 0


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
    _explicit_contact_pairs(spec)
    model = spec.compile()
    check_rest_pose(model, design, allow_finger_contact=True)
    return model
