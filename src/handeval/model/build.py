"""Compile a :class:`~handeval.design.HandDesign` into a MuJoCo model with ``mujoco.MjSpec``.

Naming (``i`` is the 0-based finger index, ``j`` the 0-based joint index):

- ``palm``: the palm plate geom (in the world body).
- ``f{i}_base``: the finger's base body, fixed to the world: the finger frame
  turned by ``-palm.base_tilt`` about its y axis (the finger frame itself at
  zero tilt).
- ``f{i}_p{j}`` body, ``f{i}_j{j}`` hinge joint, ``f{i}_g{j}`` geom.
- ``f{i}_tip``: a site at the fingertip.
- ``f{i}_tendon``: the fixed tendon, coefficients = pulley radii, so
  joint torque = r_j * T in every pose.
- ``f{i}_motor``: a motor on that tendon; its control is the tension T in N.
- ``object`` body with geom ``object_geom``: a sphere, mocap when fixed,
  with a free joint ``object_free`` otherwise.
- keyframes ``rest`` and ``closed`` (all joints at their upper limits).

A single-finger model (``finger=i``) has the finger's own frame as its world
frame, with the palm as the plane under the base (a large plate), so that one
field serves every layout.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from handeval.design.errors import DesignError
from handeval.design.layout import RigidTransform, base_tilt_rotation, finger_transforms
from handeval.design.types import HandDesign, Phalanx
from handeval.model.settings import EngineSettings

# Collision bits: a pair collides when (contype_a & conaffinity_b) | (contype_b & conaffinity_a).
FINGER_BIT = 1
PALM_BIT = 2
OBJECT_BIT = 4

# A single-finger model's palm plate extends this far from the base, m: beyond any finger's reach.
SINGLE_FINGER_PALM_HALF_SIZE = 1.0

# Gravity when a design (or a medium) turns it on, m/s^2, along -z of the hand frame.
STANDARD_GRAVITY = 9.81

# Contacts deeper than this at the rest pose count as an intersection, m.
REST_INTERSECTION_DEPTH = 1e-6


@dataclasses.dataclass(frozen=True)
class ObjectSpec:
    """The spherical object.

    Attributes
    ----------
    radius : float
        m.
    position : (3,) float
        Initial centre, m, in the model's world frame.
    free : bool
        A free body (for the direct and pull-out tests) instead of a fixed mocap body.
    density : float
        kg/m^3, for a free object's mass and inertia.
    """

    radius: float
    position: tuple[float, float, float] = (0.0, 0.0, 0.5)
    free: bool = False
    density: float = 1000.0

    def __post_init__(self) -> None:
        if not self.radius > 0:
            raise DesignError("object.radius", self.radius, "a positive radius in m")


def _quat_from_matrix(rotation: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rotation, dtype=float).ravel())
    return quat


def _add_phalanx_geom(
    body: mujoco.MjsBody, name: str, phalanx: Phalanx, design: HandDesign, default: mujoco.MjsDefault
) -> None:
    half = 0.5 * phalanx.length
    kwargs = dict(default=default, name=name, pos=[0.0, 0.0, half], density=design.density)
    if phalanx.shape == "cylinder":
        assert phalanx.diameter is not None  # Phalanx validates the sizes of its shape
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.5 * phalanx.diameter, half, 0], **kwargs)
    elif phalanx.shape == "capsule":
        assert phalanx.diameter is not None
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.5 * phalanx.diameter, half, 0], **kwargs)
    else:
        assert phalanx.depth is not None and phalanx.width is not None
        body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.5 * phalanx.depth, 0.5 * phalanx.width, half], **kwargs
        )


def _set_defaults(spec: mujoco.MjSpec, design: HandDesign) -> None:
    contact = design.contact
    main = spec.default
    main.geom.solref = list(contact.solref)
    main.geom.solimp = list(contact.solimp)
    main.geom.margin = contact.margin
    main.geom.condim = 1 if contact.friction == 0 else 3
    main.geom.friction = [contact.friction, 0.005, 0.0001]
    main.joint.solref_limit = list(contact.limit_solref)
    main.joint.solimp_limit = list(contact.limit_solimp)
    phalanx = spec.add_default("phalanx", main)
    phalanx.geom.contype = FINGER_BIT
    phalanx.geom.conaffinity = FINGER_BIT | PALM_BIT | OBJECT_BIT
    phalanx.geom.rgba = [0.75, 0.45, 0.2, 1.0]


def _set_options(spec: mujoco.MjSpec, design: HandDesign, engine: EngineSettings) -> None:
    option = spec.option
    option.timestep = engine.timestep
    option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{engine.integrator.upper()}")
    option.iterations = engine.iterations
    option.tolerance = engine.tolerance
    option.noslip_iterations = engine.noslip_iterations
    option.impratio = engine.impratio
    option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC if engine.cone == "elliptic" else mujoco.mjtCone.mjCONE_PYRAMIDAL
    option.gravity = [0.0, 0.0, -STANDARD_GRAVITY] if design.gravity else [0.0, 0.0, 0.0]
    if not engine.refsafe:
        option.disableflags |= mujoco.mjtDisableBit.mjDSBL_REFSAFE


def _add_palm(spec: mujoco.MjSpec, design: HandDesign, single_finger: bool, free_object: bool) -> None:
    palm = design.palm
    affinity = FINGER_BIT | (OBJECT_BIT if free_object else 0)
    common = dict(name="palm", contype=PALM_BIT, conaffinity=affinity, rgba=[0.5, 0.55, 0.6, 1.0])
    if single_finger:
        # The finger frame's origin is the base joint, palm_height above the plate.
        half = SINGLE_FINGER_PALM_HALF_SIZE
        spec.worldbody.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[half, half, 0.5 * palm.thickness],
            pos=[0.0, 0.0, -palm.base_height - 0.5 * palm.thickness],
            **common,
        )
    else:
        spec.worldbody.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[palm.radius, 0.5 * palm.thickness, 0],
            pos=[0.0, 0.0, -0.5 * palm.thickness],
            **common,
        )


def _add_finger(spec: mujoco.MjSpec, design: HandDesign, index: int, frame: RigidTransform) -> None:
    """Add finger ``index``: its base body ``f{i}_base`` is the finger frame turned by the base tilt."""
    finger = design.finger
    phalanx_class = spec.find_default("phalanx")
    rotation = frame.rotation
    if design.palm.base_tilt:  # (at zero tilt the rotation is left exactly as it was)
        rotation = rotation @ base_tilt_rotation(design.palm.base_tilt)
    parent = spec.worldbody.add_body(
        name=f"f{index}_base", pos=list(frame.translation), quat=list(_quat_from_matrix(rotation))
    )
    tendon = spec.add_tendon(name=f"f{index}_tendon")
    offset = 0.0
    for j, (phalanx, joint) in enumerate(zip(finger.phalanges, finger.joints)):
        body = parent.add_body(name=f"f{index}_p{j}", pos=[0.0, 0.0, offset])
        body.add_joint(
            name=f"f{index}_j{j}",
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0.0, 1.0, 0.0],
            range=[joint.lower, joint.upper],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            stiffness=[joint.stiffness, 0.0, 0.0],
            springref=joint.springref,
            damping=[joint.damping, 0.0, 0.0],
            armature=joint.armature,
        )
        _add_phalanx_geom(body, f"f{index}_g{j}", phalanx, design, phalanx_class)
        tendon.wrap_joint(f"f{index}_j{j}", joint.pulley_radius)
        parent, offset = body, phalanx.length
    parent.add_site(name=f"f{index}_tip", pos=[0.0, 0.0, offset], size=[0.002, 0, 0])
    spec.add_actuator(
        name=f"f{index}_motor",
        trntype=mujoco.mjtTrn.mjTRN_TENDON,
        target=f"f{index}_tendon",
        gear=[1.0, 0, 0, 0, 0, 0],
        ctrllimited=mujoco.mjtLimited.mjLIMITED_FALSE,
    )


def _add_object(spec: mujoco.MjSpec, obj: ObjectSpec) -> None:
    body = spec.worldbody.add_body(name="object", pos=list(obj.position), mocap=not obj.free)
    if obj.free:
        body.add_freejoint(name="object_free")
    body.add_geom(
        name="object_geom",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[obj.radius, 0, 0],
        density=obj.density,
        contype=OBJECT_BIT,
        conaffinity=FINGER_BIT | (PALM_BIT if obj.free else 0),
        rgba=[0.2, 0.5, 0.85, 0.6],
    )


def build_spec(
    design: HandDesign,
    *,
    finger: int | None = None,
    obj: ObjectSpec | None = None,
    engine: EngineSettings | None = None,
) -> mujoco.MjSpec:
    """Build the MjSpec of a design.

    Parameters
    ----------
    design : HandDesign
    finger : int or None
        Build only finger ``finger`` (0-based), in its own frame.
    obj : ObjectSpec or None
        Add a spherical object.
    engine : EngineSettings or None
        Solver options; defaults to :class:`EngineSettings`.
    """
    engine = engine or EngineSettings()
    spec = mujoco.MjSpec()
    spec.modelname = design.name if finger is None else f"{design.name}_finger{finger}"
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    _set_options(spec, design, engine)
    _set_defaults(spec, design)
    spec.worldbody.add_light(name="top", pos=[0.0, 0.0, 1.0], dir=[0.0, 0.0, -1.0], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    single = finger is not None
    _add_palm(spec, design, single, free_object=bool(obj and obj.free))
    if single:
        if not 0 <= finger < design.n_fingers:  # type: ignore[operator]
            raise DesignError("finger", finger, f"a finger index in 0..{design.n_fingers - 1}")
        identity = RigidTransform(np.eye(3), np.zeros(3))
        _add_finger(spec, design, 0, identity)
        n_fingers = 1
    else:
        for i, frame in enumerate(finger_transforms(design)):
            _add_finger(spec, design, i, frame)
        n_fingers = design.n_fingers
    if obj is not None:
        _add_object(spec, obj)
    rest = np.tile(design.finger.rest_pose, n_fingers)
    closed = np.tile(design.finger.upper_limits, n_fingers)
    free_qpos = [] if obj is None or not obj.free else [*obj.position, 1.0, 0.0, 0.0, 0.0]
    spec.add_key(name="rest", qpos=[*rest, *free_qpos])
    spec.add_key(name="closed", qpos=[*closed, *free_qpos])
    return spec


def _rest_intersections(model: mujoco.MjModel, design: HandDesign) -> list[tuple[str, str, float]]:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("rest").id)
    mujoco.mj_forward(model, data)
    out = []
    for contact in data.contact[: data.ncon]:
        if contact.dist < -REST_INTERSECTION_DEPTH:
            a = model.geom(contact.geom[0]).name
            b = model.geom(contact.geom[1]).name
            if "object_geom" not in (a, b):
                out.append((a, b, float(contact.dist)))
    return out


def check_rest_pose(model: mujoco.MjModel, design: HandDesign, *, allow_finger_contact: bool = False) -> None:
    """Raise :class:`DesignError` if the fingers intersect the palm or each other at rest.

    Parameters
    ----------
    allow_finger_contact : bool
        Accept finger-finger intersections (the paper's sweep includes s = 0,
        where all bases sit at the palm centre); palm intersections are always
        errors.
    """
    for a, b, dist in _rest_intersections(model, design):
        depth_mm = -dist * 1e3
        if "palm" in (a, b):
            other = b if a == "palm" else a
            raise DesignError(
                "palm.base_height",
                f"{design.palm.base_height * 1e3:g} mm",
                f"fingers clear of the palm at rest ({other} penetrates the palm by {depth_mm:.3g} mm)",
            )
        if a.split("_")[0] != b.split("_")[0] and not allow_finger_contact:
            raise DesignError(
                "fingers",
                [f"{p.angle * 180 / np.pi:g} deg, {p.spacing * 1e3:g} mm" for p in design.fingers],
                f"fingers that do not intersect at rest ({a} and {b} overlap by {depth_mm:.3g} mm)",
            )


def fingers_touch_at_rest(model: mujoco.MjModel, design: HandDesign) -> bool:
    """True if geoms of different fingers intersect at the rest pose."""
    return any(
        "palm" not in (a, b) and a.split("_")[0] != b.split("_")[0] for a, b, _ in _rest_intersections(model, design)
    )


def _compile_checked(
    design: HandDesign,
    finger: int | None,
    obj: ObjectSpec | None,
    engine: EngineSettings | None,
    allow_finger_contact: bool,
) -> tuple[mujoco.MjSpec, mujoco.MjModel]:
    spec = build_spec(design, finger=finger, obj=obj, engine=engine)
    model = spec.compile()
    check_rest_pose(model, design, allow_finger_contact=allow_finger_contact or finger is not None)
    return spec, model


def build_model(
    design: HandDesign,
    *,
    finger: int | None = None,
    obj: ObjectSpec | None = None,
    engine: EngineSettings | None = None,
    allow_finger_contact: bool = False,
) -> mujoco.MjModel:
    """Compile a design to an ``MjModel`` and check its rest pose.

    See :func:`build_spec` for the parameters. Raises :class:`DesignError`
    when fingers intersect the palm, or (for a full hand, unless
    ``allow_finger_contact``) each other, at rest. A single-finger model
    (``finger`` given) has no other finger to meet, so only the palm is checked.
    """
    return _compile_checked(design, finger, obj, engine, allow_finger_contact)[1]


def model_xml(
    design: HandDesign,
    *,
    finger: int | None = None,
    obj: ObjectSpec | None = None,
    engine: EngineSettings | None = None,
    allow_finger_contact: bool = False,
) -> str:
    """The MJCF text of a design, after the same checks as :func:`build_model`.

    MuJoCo writes numbers with 6 significant digits, so the file is a faithful
    picture of the design but not bit-exact: simulate from :func:`build_model`.
    """
    return _compile_checked(design, finger, obj, engine, allow_finger_contact)[0].to_xml()


def default_object_position(design: HandDesign, radius: float, *, finger: int | None = None) -> tuple[float, float, float]:
    """A place for an object of ``radius`` (m) when the user names none, m.

    Full hand: on the palm axis, at the height of the straight fingers' middle.
    Single finger (finger frame): in front of the straight finger (+x), clear of
    it by 1 mm, at the height of its middle.
    """
    height = 0.5 * design.finger.length
    if finger is None:
        return (0.0, 0.0, design.palm.base_height + height)
    clearance = radius + max(p.half_depth for p in design.finger.phalanges) + 1e-3
    return (clearance, 0.0, height)
