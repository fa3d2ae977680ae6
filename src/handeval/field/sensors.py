"""The engine's contact sensors on the object and the palm, and where their values sit in ``sensordata``."""

from __future__ import annotations

import mujoco
import numpy as np

from handeval.design.errors import DesignError

NET_SENSOR = "field_net"
OBJECT_DEPTH_SENSOR = "field_object_depth"
PALM_DEPTH_SENSOR = "field_palm_depth"
CONTACT_DEPTH_SENSOR = "field_contact_depth"
OBJECT_GEOM = "object_geom"
PALM_GEOM = "palm"

_CD = mujoco.mjtConDataField
_REDUCE_MINDIST = 1
_REDUCE_NETFORCE = 3


def _data_bits(*fields: mujoco.mjtConDataField) -> int:
    return sum(1 << int(f) for f in fields)


def add_field_sensors(spec: mujoco.MjSpec) -> mujoco.MjSpec:
    """Add the engine's contact sensors to ``spec`` (which needs ``object_geom`` and ``palm``).

    Returns the same spec, for chaining.
    """
    contact = mujoco.mjtSensor.mjSENS_CONTACT
    geom = mujoco.mjtObj.mjOBJ_GEOM
    net = _data_bits(_CD.mjCONDATA_FOUND, _CD.mjCONDATA_FORCE, _CD.mjCONDATA_TORQUE, _CD.mjCONDATA_POS)
    depth = _data_bits(_CD.mjCONDATA_FOUND, _CD.mjCONDATA_DIST)
    spec.add_sensor(name=NET_SENSOR, type=contact, objtype=geom, objname=OBJECT_GEOM, intprm=[net, _REDUCE_NETFORCE, 1])
    spec.add_sensor(
        name=OBJECT_DEPTH_SENSOR, type=contact, objtype=geom, objname=OBJECT_GEOM, intprm=[depth, _REDUCE_MINDIST, 1]
    )
    spec.add_sensor(
        name=PALM_DEPTH_SENSOR, type=contact, objtype=geom, objname=PALM_GEOM, intprm=[depth, _REDUCE_MINDIST, 1]
    )
    # no geom named: every contact matches (finger-finger ones included, which the two above do not see)
    spec.add_sensor(name=CONTACT_DEPTH_SENSOR, type=contact, intprm=[depth, _REDUCE_MINDIST, 1])
    return spec


def sensor_slice(model: mujoco.MjModel, name: str) -> slice:
    sensor_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)
    if sensor_id < 0:
        raise DesignError(
            "model",
            f"a model without the '{name}' sensor",
            "a model built with handeval.field.build_field_model (or add_field_sensors on its spec)",
        )
    adr = int(model.sensor_adr[sensor_id])
    return slice(adr, adr + int(model.sensor_dim[sensor_id]))


class FieldSensors:
    """Column slices of the engine's sensors in ``sensordata``."""

    def __init__(self, model: mujoco.MjModel):
        net = sensor_slice(model, NET_SENSOR)
        self.count = net.start
        self.force = slice(net.start + 1, net.start + 4)
        self.torque = slice(net.start + 4, net.start + 7)
        self.pos = slice(net.start + 7, net.start + 10)
        obj = sensor_slice(model, OBJECT_DEPTH_SENSOR)
        palm = sensor_slice(model, PALM_DEPTH_SENSOR)
        self.obj_found, self.obj_dist = obj.start, obj.start + 1
        self.palm_found, self.palm_dist = palm.start, palm.start + 1
        every = sensor_slice(model, CONTACT_DEPTH_SENSOR)
        self.any_found, self.any_dist = every.start, every.start + 1


def deepest_contact(sens: np.ndarray, sensors: "FieldSensors") -> np.ndarray:
    """(...,) deepest object or palm contact (positive = penetration), m, from sensor rows (..., nsensordata)."""
    obj = np.where(sens[..., sensors.obj_found] > 0, -sens[..., sensors.obj_dist], 0.0)
    palm = np.where(sens[..., sensors.palm_found] > 0, -sens[..., sensors.palm_dist], 0.0)
    return np.maximum(obj, palm)
