"""The MuJoCo model of the planar, coupled two-finger hand (Analysis I).

The hand is built by :func:`handeval.model.build_spec` and then given one
transmission for both fingers, as the paper's Fig. 4 draws it:

- the per-finger tendons and motors are replaced by one fixed tendon
  ``coupled_tendon`` over all six joints (coefficients ``r_j``, so every joint of
  both fingers gets the torque ``r_j T``) and one motor ``coupled_motor`` on it,
  whose control is the tension ``T`` in N;
- the tendon's length is limited at the travel limit of
  :class:`~handeval.model.transmission.CoupledTendon` (``L_gap = x_gap``), with
  the design's stiff joint-limit ``solref``/``solimp``, so a hand that runs out of
  travel is held there by the constraint instead of by an infinite tension;
- a contact sensor per finger (``f{i}_object_contact``, the object first and
  the finger's subtree second: found, force, torque, position,
  ``reduce="netforce"``) gives the world-frame net contact wrench *on that
  finger* (MuJoCo reports the force on the second party; the object feels its
  opposite, see :func:`handeval.analysis.planar_settle.object_wrench`), a
  ``tendonlimitfrc`` sensor ``coupled_travel_limit`` the travel limit's force
  on the tendon;
- two depth sensors of its own, ``planar_object_depth`` and
  ``planar_palm_depth`` (``reduce="mindist"``, found and dist: the deepest
  contact of the object, and of the palm, with anything), for the coupled
  settle's penetration check. Analysis I owns them (and reads no sensor of the
  field engine), so a change to the engine's sensors cannot change what it
  measures;
- the field engine's sensors (:func:`handeval.field.engine.add_field_sensors`,
  its documented public API), so the model stays a valid model for
  :func:`handeval.field.engine.settle_levels` (docs/interfaces.md: a
  fixed-point iteration on T through it must remain possible). Analysis I does
  not read them.

The object is a sphere fixed (mocap) with its centre in the finger plane
``y = 0``, so the force field is 2-D in (x, z).
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from handeval.design.errors import DesignError
from handeval.design.types import HandDesign
from handeval.field.engine import add_field_sensors
from handeval.model.build import ObjectSpec, build_spec, check_rest_pose
from handeval.model.settings import EngineSettings
from handeval.model.transmission import CoupledTendon

COUPLED_TENDON = "coupled_tendon"
COUPLED_MOTOR = "coupled_motor"
LIMIT_SENSOR = "coupled_travel_limit"
OBJECT_DEPTH = "planar_object_depth"
PALM_DEPTH = "planar_palm_depth"
# Finger placements must be at 0 and 180 deg within this, rad (round-off of deg -> rad).
PLACEMENT_ANGLE_ATOL = 1e-9
# The two spacings must agree within this, m.
PLACEMENT_SPACING_ATOL = 1e-12
# Layout of the contact sensor's data: found (1), force (3), torque (3), pos (3).
SENSOR_DATA = "found force torque pos"
SENSOR_DIM = 10
# Layout of a depth sensor's data: found (1), dist (1, negative = penetration).
DEPTH_DIM = 2
# MuJoCo's contact-sensor reduce codes (intprm[1], as its XML parser writes them).
REDUCE_MINDIST = 1
REDUCE_NETFORCE = 3


# Analysis I's own engine options: the discrete integrator at 2 ms, refsafe off
# (EngineSettings' default), NOT the field layer's FIELD_ENGINE. The coupled
# settle is an explicit controller: the tension is recomputed from the pose once
# per step and held during the step, and T(L_gap) = F_act / (2 cos theta) grows
# without bound towards the travel limit (clipped at max_tension_factor F_act).
# When FIELD_ENGINE went from 2 ms to 10 ms, a free-closing hand (no object)
# whose fingertips slide over each other at the midline approached the limit
# within a few steps: the tension jumped from 17 N to 75 N to the 100 N clip in
# two 10 ms steps and a fingertip hit the palm 5 mm deep (2x the penetration
# limit), so every such point was "penetrated". At 2 ms (and 5 ms) the same
# run settles at the limit with no object or palm contact at all. The tolerances
# of tests/planar were measured at 2 ms. With implicitfast at 2 ms the stiff
# contacts and limits (timeconst 2 ms) chatter in a limit cycle (a finger at
# its lower stop pressed on the object); implicitfast needs 1 ms and twice the
# steps.
PLANAR_ENGINE = EngineSettings(integrator="discrete", timestep=0.002)


def check_planar_design(design: HandDesign) -> None:
    """Raise :class:`DesignError` unless ``design`` is the Analysis I hand.

    It needs a coupled transmission and exactly two fingers facing each other
    across the palm: placements at 0 and 180 deg with the same spacing.
    """
    if design.actuator.transmission != "coupled" or design.actuator.coupling is None:
        raise DesignError(
            "actuator.transmission", design.actuator.transmission, '"coupled" with an [actuator.coupling] table'
        )
    if design.n_fingers != 2:
        raise DesignError("fingers", design.n_fingers, "exactly two fingers for the planar coupled hand")
    for index, target in ((0, 0.0), (1, math.pi)):
        angle = design.fingers[index].angle
        off = abs(math.remainder(angle - target, 2.0 * math.pi))
        if off > PLACEMENT_ANGLE_ATOL:
            raise DesignError(
                f"fingers[{index}].angle",
                f"{math.degrees(angle):g} deg",
                f"{math.degrees(target):g} deg (the planar hand's fingers face each other)",
            )
    s0, s1 = design.fingers[0].spacing, design.fingers[1].spacing
    if abs(s0 - s1) > PLACEMENT_SPACING_ATOL:
        raise DesignError("fingers[1].spacing", f"{s1 * 1e3:g} mm", f"the spacing of finger 0 ({s0 * 1e3:g} mm)")


@dataclasses.dataclass(frozen=True)
class PlanarModel:
    """A compiled planar coupled hand with a fixed spherical object.

    Attributes
    ----------
    model : mujoco.MjModel
    design : HandDesign
    tendon : CoupledTendon
        Eqs. (2)-(4) for this hand.
    object_radius : float, m
    joint_qpos : (2, n_joints) int
        qpos address of joint j of finger i.
    joint_dof : (2, n_joints) int
        dof address of joint j of finger i.
    sensor_adr : (2,) int
        sensordata address of each finger's object-contact sensor.
    limit_adr : int
        sensordata address of the travel-limit force sensor.
    depth_adr : (2,) int
        sensordata addresses of ``planar_object_depth`` and ``planar_palm_depth``
        (found, dist).
    motor : int
        Actuator id of ``coupled_motor``.
    tendon_id : int
        Tendon id of ``coupled_tendon``.
    """

    model: mujoco.MjModel
    design: HandDesign
    tendon: CoupledTendon
    object_radius: float
    joint_qpos: np.ndarray
    joint_dof: np.ndarray
    sensor_adr: np.ndarray
    limit_adr: int
    depth_adr: np.ndarray
    motor: int
    tendon_id: int


def _add_contact_sensor(
    spec: mujoco.MjSpec, name: str, geom: str, fields: tuple, reduce: int, body: str | None = None
) -> None:
    """A contact sensor of ``geom`` (with ``body``'s subtree, or with anything), one slot."""
    sensor = spec.add_sensor(
        name=name, type=mujoco.mjtSensor.mjSENS_CONTACT, objtype=mujoco.mjtObj.mjOBJ_GEOM, objname=geom
    )
    if body is not None:
        sensor.reftype = mujoco.mjtObj.mjOBJ_XBODY
        sensor.refname = body
    # intprm = (data bit mask, reduce, num), as MuJoCo's XML parser writes them.
    sensor.intprm[0] = sum(1 << int(f) for f in fields)
    sensor.intprm[1] = reduce
    sensor.intprm[2] = 1


def build_planar_spec(
    design: HandDesign, *, object_radius: float, engine: EngineSettings | None = None
) -> mujoco.MjSpec:
    """The MjSpec of the planar coupled hand with a fixed sphere of ``object_radius`` (m).

    ``engine`` defaults to :data:`PLANAR_ENGINE`.
    """
    check_planar_design(design)
    tendon_model = CoupledTendon.from_design(design)
    spec = build_spec(
        design, obj=ObjectSpec(radius=object_radius, position=(0.0, 0.0, 0.5)), engine=engine or PLANAR_ENGINE
    )
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    for tendon in list(spec.tendons):
        spec.delete(tendon)
    tendon = spec.add_tendon(name=COUPLED_TENDON)
    for i in range(2):
        for j, radius in enumerate(design.finger.pulley_radii):
            tendon.wrap_joint(f"f{i}_j{j}", float(radius))
    # The fixed tendon's length is sum r_j q_ij = take_up + sum r_j ll_j.
    offset = float(np.dot(tendon_model.coefficients, np.tile(design.finger.lower_limits, 2)))
    tendon.limited = mujoco.mjtLimited.mjLIMITED_TRUE
    # Only the upper end (the travel limit) matters; the lower end is far below any pose.
    tendon.range = [offset - 1.0, tendon_model.max_take_up + offset]
    tendon.solref_limit = list(design.contact.limit_solref)
    tendon.solimp_limit = list(design.contact.limit_solimp)
    spec.add_actuator(
        name=COUPLED_MOTOR,
        trntype=mujoco.mjtTrn.mjTRN_TENDON,
        target=COUPLED_TENDON,
        gear=[1.0, 0, 0, 0, 0, 0],
        ctrllimited=mujoco.mjtLimited.mjLIMITED_FALSE,
    )
    data = mujoco.mjtConDataField
    wrench = (data.mjCONDATA_FOUND, data.mjCONDATA_FORCE, data.mjCONDATA_TORQUE, data.mjCONDATA_POS)
    for i in range(2):
        _add_contact_sensor(spec, f"f{i}_object_contact", "object_geom", wrench, REDUCE_NETFORCE, f"f{i}_base")
    depth = (data.mjCONDATA_FOUND, data.mjCONDATA_DIST)
    _add_contact_sensor(spec, OBJECT_DEPTH, "object_geom", depth, REDUCE_MINDIST)
    _add_contact_sensor(spec, PALM_DEPTH, "palm", depth, REDUCE_MINDIST)
    spec.add_sensor(
        name=LIMIT_SENSOR,
        type=mujoco.mjtSensor.mjSENS_TENDONLIMITFRC,
        objtype=mujoco.mjtObj.mjOBJ_TENDON,
        objname=COUPLED_TENDON,
    )
    add_field_sensors(spec)
    return spec


def build_planar_model(
    design: HandDesign, *, object_radius: float, engine: EngineSettings | None = None
) -> PlanarModel:
    """Compile the planar coupled hand; see :func:`build_planar_spec`."""
    spec = build_planar_spec(design, object_radius=object_radius, engine=engine)
    model = spec.compile()
    check_rest_pose(model, design)
    n = design.finger.n_joints
    joint_qpos = np.array([[model.jnt_qposadr[model.joint(f"f{i}_j{j}").id] for j in range(n)] for i in range(2)])
    joint_dof = np.array([[model.jnt_dofadr[model.joint(f"f{i}_j{j}").id] for j in range(n)] for i in range(2)])
    sensor_adr = np.array([model.sensor_adr[model.sensor(f"f{i}_object_contact").id] for i in range(2)])
    if not all(model.sensor_dim[model.sensor(f"f{i}_object_contact").id] == SENSOR_DIM for i in range(2)):
        raise RuntimeError(f"contact sensors do not report '{SENSOR_DATA}' ({SENSOR_DIM} numbers)")
    depth_ids = [model.sensor(name).id for name in (OBJECT_DEPTH, PALM_DEPTH)]
    if not all(model.sensor_dim[i] == DEPTH_DIM for i in depth_ids):
        raise RuntimeError(f"depth sensors do not report 'found dist' ({DEPTH_DIM} numbers)")
    return PlanarModel(
        model=model,
        design=design,
        tendon=CoupledTendon.from_design(design),
        object_radius=object_radius,
        joint_qpos=joint_qpos,
        joint_dof=joint_dof,
        sensor_adr=sensor_adr,
        limit_adr=int(model.sensor_adr[model.sensor(LIMIT_SENSOR).id]),
        depth_adr=np.array([model.sensor_adr[i] for i in depth_ids]),
        motor=model.actuator(COUPLED_MOTOR).id,
        tendon_id=model.tendon(COUPLED_TENDON).id,
    )


def planar_model_xml(design: HandDesign, *, object_radius: float, engine: EngineSettings | None = None) -> str:
    """The MJCF text of the planar coupled hand (for viewing it)."""
    spec = build_planar_spec(design, object_radius=object_radius, engine=engine)
    check_rest_pose(spec.compile(), design)
    return spec.to_xml()
