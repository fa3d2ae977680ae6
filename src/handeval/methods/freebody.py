"""A full hand with a free spherical object, instrumented for methods 1 and 2.

The model comes from :func:`handeval.model.build_spec` with ``ObjectSpec(free=True)``;
this module only adds what the free-object tests need on top of it: the medium
(fluid drag, gravity, buoyancy), the Coulomb coefficient, and contact sensors
(found count and minimum distance) between the object and each finger, the
object and the palm, and over all contacts (for tunnelling checks).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np

from handeval.design.types import HandDesign
from handeval.methods.medium import Medium
from handeval.model.build import STANDARD_GRAVITY, ObjectSpec, build_spec, check_rest_pose
from handeval.model.settings import EngineSettings

# Contact-sensor intprm: (data bits, reduce, num). found = 1, dist = 8; reduce mindist = 1.
_FOUND_DIST = 1 | 8
_REDUCE_MINDIST = 1


def with_friction(design: HandDesign, friction: float | None) -> HandDesign:
    """``design`` with its Coulomb coefficient replaced (``None`` keeps the design's)."""
    if friction is None or friction == design.contact.friction:
        return design
    return design.replace(contact=dataclasses.replace(design.contact, friction=float(friction)))


@dataclass
class FreeObjectModel:
    """A compiled free-object model and the indices the tests read.

    Attributes
    ----------
    model : mujoco.MjModel
    design : HandDesign
        The design as simulated (friction applied).
    medium : Medium
    object_radius : float
        m.
    object_qpos : slice
        The object's 7 free-joint coordinates in ``qpos`` (position, quaternion).
    object_qvel : slice
        The object's 6 velocity coordinates in ``qvel`` (linear world, angular local).
    finger_qpos, finger_qvel : (n_fingers * n_joints,) int
        Joint coordinates of the fingers.
    object_body : int
        Body id of the object (for ``xfrc_applied``).
    finger_sensor : (n_fingers,) int
        ``sensordata`` address of each object-finger sensor (found, dist).
    palm_sensor, all_sensor : int
        Addresses of the object-palm sensor (found, dist) and the all-contact
        minimum-distance sensor (dist).
    """

    model: mujoco.MjModel
    design: HandDesign
    medium: Medium
    object_radius: float
    object_qpos: slice
    object_qvel: slice
    finger_qpos: np.ndarray
    finger_qvel: np.ndarray
    object_body: int
    finger_sensor: np.ndarray
    palm_sensor: int
    all_sensor: int

    @property
    def n_fingers(self) -> int:
        return self.design.n_fingers

    @property
    def object_mass(self) -> float:
        return float(self.model.body_mass[self.object_body])

    def finger_contact(self, sensordata: np.ndarray) -> np.ndarray:
        """(..., n_fingers) bool: the object touches each finger."""
        return sensordata[..., self.finger_sensor] > 0

    def object_min_dist(self, sensordata: np.ndarray) -> np.ndarray:
        """(...,) m: the smallest signed distance of the object to any finger or the palm (0 if none)."""
        dists = [sensordata[..., self.finger_sensor + 1], sensordata[..., [self.palm_sensor + 1]]]
        return np.min(np.concatenate(dists, axis=-1), axis=-1)

    def palm_contact(self, sensordata: np.ndarray) -> np.ndarray:
        return sensordata[..., self.palm_sensor] > 0

    def all_min_dist(self, sensordata: np.ndarray) -> np.ndarray:
        return sensordata[..., self.all_sensor]

    def tensions(self, fraction: float | np.ndarray) -> np.ndarray:
        """Tendon tensions (..., n_fingers) N at ``fraction`` of the actuator force (independent transmission)."""
        fraction = np.asarray(fraction, dtype=float)
        return np.multiply.outer(fraction, np.full(self.n_fingers, self.design.actuator.force))


def _contact_sensor(spec: mujoco.MjSpec, name: str, objtype, objname: str, reftype, refname: str, bits: int) -> None:
    sensor = spec.add_sensor(
        name=name,
        type=mujoco.mjtSensor.mjSENS_CONTACT,
        objtype=objtype,
        objname=objname,
        reftype=reftype,
        refname=refname,
    )
    sensor.intprm = [bits, _REDUCE_MINDIST, 1]


def build_free_object_model(
    design: HandDesign,
    *,
    object_radius: float,
    medium: Medium,
    friction: float | None = None,
    engine: EngineSettings | None = None,
) -> FreeObjectModel:
    """Compile the full hand with a free sphere in ``medium``.

    Parameters
    ----------
    design : HandDesign
    object_radius : float
        m.
    medium : Medium
    friction : float or None
        Coulomb coefficient for every contact (None: the design's own).
    engine : EngineSettings or None

    Raises
    ------
    DesignError
        If the fingers intersect the palm or each other at rest (see
        :func:`handeval.model.check_rest_pose`).
    """
    design = with_friction(design, friction)
    engine = engine or EngineSettings()
    obj = ObjectSpec(radius=object_radius, position=(0.0, 0.0, 1.0), free=True, density=medium.object_density)
    spec = build_spec(design, obj=obj, engine=engine)
    spec.option.density = medium.fluid_density
    spec.option.viscosity = medium.fluid_viscosity
    spec.option.gravity = [0.0, 0.0, -STANDARD_GRAVITY] if medium.gravity else [0.0, 0.0, 0.0]
    for body in spec.bodies:
        if body.name == "object":
            body.gravcomp = medium.gravcomp(medium.object_density)
        elif body.name.startswith("f") and "_p" in body.name:
            body.gravcomp = medium.gravcomp(design.density)
    BODY, XBODY, GEOM, UNKNOWN = (
        mujoco.mjtObj.mjOBJ_BODY,
        mujoco.mjtObj.mjOBJ_XBODY,
        mujoco.mjtObj.mjOBJ_GEOM,
        mujoco.mjtObj.mjOBJ_UNKNOWN,
    )
    for i in range(design.n_fingers):
        _contact_sensor(spec, f"object_f{i}", BODY, "object", XBODY, f"f{i}_base", _FOUND_DIST)
    _contact_sensor(spec, "object_palm", BODY, "object", GEOM, "palm", _FOUND_DIST)
    _contact_sensor(spec, "all_contacts", UNKNOWN, "", UNKNOWN, "", 8)
    model = spec.compile()
    check_rest_pose(model, design, allow_finger_contact=True)
    joint = model.joint("object_free")
    qadr, vadr = int(joint.qposadr[0]), int(joint.dofadr[0])
    finger_q = np.array(
        [model.joint(f"f{i}_j{j}").qposadr[0] for i in range(design.n_fingers) for j in range(design.finger.n_joints)]
    )
    finger_v = np.array(
        [model.joint(f"f{i}_j{j}").dofadr[0] for i in range(design.n_fingers) for j in range(design.finger.n_joints)]
    )
    return FreeObjectModel(
        model=model,
        design=design,
        medium=medium,
        object_radius=object_radius,
        object_qpos=slice(qadr, qadr + 7),
        object_qvel=slice(vadr, vadr + 6),
        finger_qpos=finger_q,
        finger_qvel=finger_v,
        object_body=model.body("object").id,
        finger_sensor=np.array([model.sensor(f"object_f{i}").adr[0] for i in range(design.n_fingers)]),
        palm_sensor=int(model.sensor("object_palm").adr[0]),
        all_sensor=int(model.sensor("all_contacts").adr[0]),
    )
