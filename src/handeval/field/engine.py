"""The low-level settling engine of method 3: many fixed-object simulations, stepped in a batch.

Each simulation holds the object (a mocap sphere) at one position. The mechanism
starts at rest (or at a given pose); the tendon tensions are raised level by
level; at each level the simulation is stepped until every joint speed stays
below :attr:`SettleSettings.velocity_tolerance` for a whole averaging window of
:attr:`SettleSettings.window` steps, and the contact force on the object,
averaged over that window, is the level's static force. The next level starts
from the settled state (continuation). Only unsettled simulations are stepped:
the engine calls :meth:`mujoco.batch.Batch.rollout` on the active ids, in calls
of :attr:`SettleSettings.steps_per_call` steps, on a thread pool.

A model for this engine carries three sensors, added by
:func:`add_field_sensors` before it is compiled:

- ``field_net``: contact sensor on ``object_geom``, ``reduce="netforce"``, data
  ``found force torque pos`` (the net force on the object, world frame).
- ``field_object_depth``: contact sensor on ``object_geom``,
  ``reduce="mindist"``, data ``found dist`` (the deepest object contact).
- ``field_palm_depth``: the same on the ``palm`` geom (finger in the palm).

Statuses (:data:`STATUS_NAMES`): 0 converged, 1 step-capped, 2 no-contact,
3 infeasible-start, 4 penetrated. A simulation whose level hits the step cap
(:attr:`SettleSettings.max_steps`), penetrates, or lets go of the object as
the tension rises (:attr:`SettleSettings.rerun_released`) is rerun at a
smaller time step (:attr:`SettleSettings.retry_timestep_factor`, up to
:attr:`SettleSettings.retries` times) before its levels are flagged; the rerun
starts from the settled pose of the last level before the trouble (the
continuation state), so the levels before it are kept. A release is checked
first by rerunning its level alone (:attr:`SettleSettings.check_released`):
most releases are genuine (the fingertip slips off the frictionless sphere in
the exact statics too), and those keep the first run's answer. A penetrated simulation stops: that level and every later
one are flagged, with zero force. Forces are never NaN.

Penetration ("tunnelling") is detected in two ways. (1) Depth: the deepest
contact between the object (or the palm) and the finger is recorded at every
step; a level is not settled while its window holds a contact deeper than
:attr:`SettleSettings.penetration_limit`, and one still that deep at the step
cap is flagged: the stiff contact did not hold. (2) Pass-through: at every step,
each finger link (the segment between its joint and the next, in the finger's
plane) is checked for having swept across the object's centre, which a link
outside the sphere never does; that catches a finger that jumped through the
object between two steps and settled on its far side, where no contact is
deep. A deep contact during a transient (a snap-through impact) that recovers
is not flagged; ``max_depth`` reports it.

Determinism: every simulation's trajectory depends only on its own inputs
(``mujoco.batch`` is bit-identical at any thread count, and a simulation is
always advanced by whole calls of ``steps_per_call`` steps), so results do not
depend on the thread count, the chunk size or the other points of the batch.
"""

from __future__ import annotations

import copy
import dataclasses
import os
from dataclasses import dataclass
from typing import Callable

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from handeval.design.errors import DesignError
from handeval.field.free_closing import FAR_AWAY, REJOIN_TOLERANCE, TracedCall, divergent_calls

CONVERGED = 0
STEP_CAPPED = 1
NO_CONTACT = 2
INFEASIBLE_START = 3
PENETRATED = 4
STATUS_NAMES: dict[int, str] = {
    CONVERGED: "converged",
    STEP_CAPPED: "step-capped",
    NO_CONTACT: "no-contact",
    INFEASIBLE_START: "infeasible-start",
    PENETRATED: "penetrated",
}

NET_SENSOR = "field_net"
OBJECT_DEPTH_SENSOR = "field_object_depth"
PALM_DEPTH_SENSOR = "field_palm_depth"
OBJECT_GEOM = "object_geom"
PALM_GEOM = "palm"

# Overlap deeper than this at the start pose makes a point infeasible, m.
START_OVERLAP_DEPTH = 1e-6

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
    return spec


@dataclass(frozen=True)
class SettleSettings:
    """How the engine decides that a level has settled, and what it does when it does not.

    Attributes
    ----------
    velocity_tolerance : float
        A level is settled when every joint speed stays below this for a
        whole window, rad/s.
    force_tolerance : float
        ... and the net contact force changes by at most this fraction of itself
        across the window (a deep contact that creeps back out has slow joints
        but a changing force).
    window : int
        Steps over which the settled contact force is averaged (and the speeds checked).
    steps_per_call : int
        Steps per batch call; a level always takes a multiple of it. At least ``window``.
    max_steps : int
        Step cap per level, at the model's time step (scaled up for reruns at a smaller step).
    retry_timestep_factor : float
        Points that hit the cap or penetrate are rerun from the start with the time step times this.
    retries : int
        How many reruns, each at a further reduced step, before a level is flagged.
    rerun_released : bool
        Also rerun (at the smaller step) points that lose contact with the
        object as the tension rises: such a snap-through is where the
        dynamic settle's momentum can carry the finger past an equilibrium
        that the quasi-static path (and the exact statics) holds; the smaller
        step's answer is kept.
    check_released : bool
        Rerun a release first at that level alone (at the smaller step); if the
        finger lets go there again the release is genuine (measured: 406 of 443
        releases on the benchmark grid, where the exact statics lets go too) and
        the first run's levels are kept; only a release the smaller step does not
        reproduce reruns every later level. False reruns every release from its
        level on.
    release_check_calls : int or None
        A release check ends as soon as the object contact has been gone for
        this many whole calls (the finger let go; settling the free finger
        would not change the verdict). None settles the check's level fully.
        Measured on the benchmark grid: forces identical to None, 2 of 17,640
        point-levels no-contact instead of step-capped.
    release_check_timestep_factor : float or None
        The release check's time step, as a factor of the model's; None uses
        the rerun's (``retry_timestep_factor``). 0.5 gives the same verdicts as
        0.25 on the benchmark and accuracy grids, at half the steps; 1.0 (no
        smaller step) misjudged 9 of 1,271 point-levels of the accuracy grid.
    penetration_limit : float or None
        Deepest allowed contact between the finger and the object or palm, m;
        deeper is "penetrated". None: half the thinnest phalanx half-thickness
        found in the model (see :func:`default_penetration_limit`).
    joint_damping : float or None
        Viscous damping of every finger joint during settling, N*m*s/rad,
        replacing the design's; None keeps the design's. Damping does not
        change a frictionless equilibrium, only how fast (and how smoothly)
        the mechanism gets there. The default, 0.01, was tuned on the paper
        finger with the discrete integrator at 10 ms (docs/field-format.md).
    extrapolate : bool
        Accelerate the damped creep toward each level's equilibrium: a
        simulation whose pose increments decay geometrically jumps to the
        extrapolated rest pose (guarded, see :func:`_extrapolate`); the level
        still settles by the criterion above on the steps after the last jump.
        Cut the benchmark's steps by 38 % (855 -> 531 per feasible point) at unchanged
        accuracy (docs/field-format.md, Speed).
    share_free_closing : bool
        Simulate the finger's free closing once and start each point's
        simulation where the finger first comes near its object
        (:mod:`handeval.field.free_closing`); a finger that lets go of its
        object and settles where the free closing settled takes the free
        closing's later levels. Forces, moments, contacts and statuses are
        bit-identical to False, which simulates every point from rest; the
        poses of those free levels agree within ``REJOIN_TOLERANCE``.
    batch_size : int
        Slots of the ``mujoco.batch.Batch`` every simulation runs in (a slot
        whose simulation ends takes the next one); bounds the memory.
    nthread : int
        Threads of the batch; 0 uses every CPU.
    """

    velocity_tolerance: float = 3e-3
    force_tolerance: float = 1e-4
    window: int = 5
    steps_per_call: int = 10
    max_steps: int = 500
    retry_timestep_factor: float = 0.25
    retries: int = 1
    rerun_released: bool = True
    check_released: bool = True
    release_check_calls: int | None = 2
    release_check_timestep_factor: float | None = 0.5
    penetration_limit: float | None = None
    joint_damping: float | None = 0.01
    extrapolate: bool = True
    share_free_closing: bool = True
    batch_size: int = 512
    nthread: int = 0

    def __post_init__(self) -> None:
        if not self.velocity_tolerance > 0:
            raise DesignError("settle.velocity_tolerance", self.velocity_tolerance, "a positive speed in rad/s")
        if not self.force_tolerance > 0:
            raise DesignError("settle.force_tolerance", self.force_tolerance, "a positive relative change")
        if self.window < 1:
            raise DesignError("settle.window", self.window, "at least one step")
        if self.steps_per_call < self.window:
            raise DesignError("settle.steps_per_call", self.steps_per_call, f"at least the window ({self.window})")
        if self.max_steps < self.steps_per_call:
            raise DesignError("settle.max_steps", self.max_steps, f"at least steps_per_call ({self.steps_per_call})")
        if not 0 < self.retry_timestep_factor < 1:
            raise DesignError("settle.retry_timestep_factor", self.retry_timestep_factor, "a factor in (0, 1)")
        if self.release_check_calls is not None and self.release_check_calls < 1:
            raise DesignError("settle.release_check_calls", self.release_check_calls, "a positive number of calls, or None")
        if self.release_check_timestep_factor is not None and not 0 < self.release_check_timestep_factor <= 1:
            raise DesignError(
                "settle.release_check_timestep_factor", self.release_check_timestep_factor, "a factor in (0, 1], or None"
            )
        if self.retries < 0:
            raise DesignError("settle.retries", self.retries, "zero or more")
        if self.penetration_limit is not None and not self.penetration_limit > 0:
            raise DesignError("settle.penetration_limit", self.penetration_limit, "a positive depth in m, or None")
        if self.joint_damping is not None and not self.joint_damping >= 0:
            raise DesignError("settle.joint_damping", self.joint_damping, "a non-negative damping in N*m*s/rad, or None")
        if self.batch_size < 1:
            raise DesignError("settle.batch_size", self.batch_size, "a positive number of simulations")
        if self.nthread < 0:
            raise DesignError("settle.nthread", self.nthread, "0 (all CPUs) or a positive thread count")

    def replace(self, **changes: object) -> "SettleSettings":
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]


@dataclass
class SettleResult:
    """What :func:`settle_levels` returns, per point (simulation) and level.

    Attributes
    ----------
    force : (n, n_levels, 3) float64
        Net contact force on the object, N, world frame of the model.
    moment : (n, n_levels, 3) float64
        Net contact moment on the object about its centre, N*m.
    contact_count : (n, n_levels) int32
        Object contacts at the end of the level.
    status : (n, n_levels) int8
        See :data:`STATUS_NAMES`.
    qpos : (n, n_levels, nq) float64
        The settled joint angles, rad.
    steps : (n, n_levels) int32
        Steps taken for each level, summed over the runs (first run and reruns).
    max_depth : (n, n_levels) float64
        Deepest object or palm contact seen during the level (positive = penetration), m.
    timestep : (n,) float64
        The time step of the run that produced the point's values, s.
    simulated_steps : int
        Steps the engine actually simulated, all points, runs and reruns
        together. ``steps`` counts each point's whole trajectory, including the
        free closing it shares with other points (:mod:`handeval.field.free_closing`),
        which is simulated once.
    """

    force: np.ndarray
    moment: np.ndarray
    contact_count: np.ndarray
    status: np.ndarray
    qpos: np.ndarray
    steps: np.ndarray
    max_depth: np.ndarray
    timestep: np.ndarray
    simulated_steps: int = 0

    @classmethod
    def empty(cls, n: int, n_levels: int, nq: int) -> "SettleResult":
        return cls(
            force=np.zeros((n, n_levels, 3)),
            moment=np.zeros((n, n_levels, 3)),
            contact_count=np.zeros((n, n_levels), np.int32),
            status=np.zeros((n, n_levels), np.int8),
            qpos=np.zeros((n, n_levels, nq)),
            steps=np.zeros((n, n_levels), np.int32),
            max_depth=np.zeros((n, n_levels)),
            timestep=np.zeros(n),
        )

    def assign(self, rows: np.ndarray, other: "SettleResult", other_rows: np.ndarray | slice = slice(None)) -> None:
        """Copy ``other``'s rows into rows ``rows`` of this result (steps are added)."""
        for field in dataclasses.fields(self):
            if field.name in ("steps", "simulated_steps"):
                continue
            getattr(self, field.name)[rows] = getattr(other, field.name)[other_rows]
        self.steps[rows] += other.steps[other_rows]


def _sensor_slice(model: mujoco.MjModel, name: str) -> slice:
    sensor_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)
    if sensor_id < 0:
        raise DesignError(
            "model",
            f"a model without the '{name}' sensor",
            "a model built with handeval.field.build_field_model (or add_field_sensors on its spec)",
        )
    adr = int(model.sensor_adr[sensor_id])
    return slice(adr, adr + int(model.sensor_dim[sensor_id]))


def phalanx_geoms(model: mujoco.MjModel) -> np.ndarray:
    """Ids of the geoms that belong to a finger (names ``f{i}_g{j}``)."""
    ids = []
    for g in range(model.ngeom):
        name = model.geom(g).name
        if name.startswith("f") and "_g" in name:
            ids.append(g)
    return np.array(ids, dtype=int)


def default_penetration_limit(model: mujoco.MjModel) -> float:
    """Half of the smallest half-thickness of any finger geom, m.

    A capsule or cylinder's half-thickness is its radius; a box's is its
    smallest half-size. A contact this deep has gone half-way into the finger.
    """
    sizes = []
    for g in phalanx_geoms(model):
        kind = model.geom_type[g]
        size = model.geom_size[g]
        if kind == mujoco.mjtGeom.mjGEOM_BOX:
            sizes.append(float(np.min(size)))
        else:
            sizes.append(float(size[0]))
    if not sizes:
        raise DesignError("model", "a model with no finger geoms", "finger geoms named f{i}_g{j}")
    return 0.5 * min(sizes)


def start_overlaps(model: mujoco.MjModel, positions: np.ndarray, qpos0: np.ndarray) -> np.ndarray:
    """Which object positions overlap the hand (or palm) at the start pose.

    Parameters
    ----------
    model : MjModel
        A field model (mocap ``object`` body).
    positions : (n, 3) float
        Object centres, m.
    qpos0 : (n, nq) float
        Start poses, rad.

    Returns
    -------
    (n,) bool
        True where the sphere overlaps a finger geom or the palm deeper than
        :data:`START_OVERLAP_DEPTH`.
    """
    data = mujoco.MjData(model)
    obj = model.geom(OBJECT_GEOM).id
    others = [g for g in range(model.ngeom) if g != obj and model.geom_bodyid[g] != model.geom_bodyid[obj]]
    mocap = model.body_mocapid[model.body("object").id]
    out = np.zeros(len(positions), dtype=bool)
    for i, (position, qpos) in enumerate(zip(positions, qpos0)):
        data.qpos[:] = qpos
        data.mocap_pos[mocap] = position
        mujoco.mj_kinematics(model, data)
        for g in others:
            if mujoco.mj_geomDistance(model, data, g, obj, 0.0, None) < -START_OVERLAP_DEPTH:
                out[i] = True
                break
    return out


def _check_inputs(model: mujoco.MjModel, positions: np.ndarray, tensions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    positions = np.asarray(positions, dtype=float)
    if positions.ndim != 2 or positions.shape[1] != 3:
        raise DesignError("points", positions.shape, "an (n, 3) array of object centres in m")
    if not np.all(np.isfinite(positions)):
        raise DesignError("points", "non-finite values", "finite object centres in m")
    tensions = np.asarray(tensions, dtype=float)
    n = len(positions)
    if tensions.ndim == 2:
        tensions = np.broadcast_to(tensions, (n, *tensions.shape))
    if tensions.ndim != 3 or tensions.shape[0] != n or tensions.shape[2] != model.nu:
        raise DesignError(
            "tensions",
            tensions.shape,
            f"(n_levels, {model.nu}) or ({n}, n_levels, {model.nu}) tendon tensions in N",
        )
    if tensions.shape[1] < 1 or not np.all(np.isfinite(tensions)):
        raise DesignError("tensions", "empty or non-finite", "at least one level of finite tensions in N")
    return positions, tensions


class _Sensors:
    """Column slices of the engine's sensors in ``sensordata``."""

    def __init__(self, model: mujoco.MjModel):
        net = _sensor_slice(model, NET_SENSOR)
        self.count = net.start
        self.force = slice(net.start + 1, net.start + 4)
        self.torque = slice(net.start + 4, net.start + 7)
        self.pos = slice(net.start + 7, net.start + 10)
        obj = _sensor_slice(model, OBJECT_DEPTH_SENSOR)
        palm = _sensor_slice(model, PALM_DEPTH_SENSOR)
        self.obj_found, self.obj_dist = obj.start, obj.start + 1
        self.palm_found, self.palm_dist = palm.start, palm.start + 1


class _Chains:
    """The planar link chains of the fingers, for the pass-through check."""

    def __init__(self, model: mujoco.MjModel):
        self.fingers = []
        radius = float(model.geom_size[model.geom(OBJECT_GEOM).id][0])
        self.radius = radius
        i = 0
        while mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"f{i}_base") >= 0:
            base = model.body(f"f{i}_base")
            rotation = np.zeros(9)
            mujoco.mju_quat2Mat(rotation, base.quat)
            adr, lengths, reach = [], [], 0.0
            j = 0
            while mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"f{i}_j{j}") >= 0:
                adr.append(int(model.jnt_qposadr[model.joint(f"f{i}_j{j}").id]))
                nxt = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"f{i}_p{j + 1}")
                length = float(model.body_pos[nxt][2]) if nxt >= 0 else float(model.site(f"f{i}_tip").pos[2])
                lengths.append(length)
                geom = model.geom(f"f{i}_g{j}")
                reach = max(reach, float(geom.size[1] if geom.type[0] == mujoco.mjtGeom.mjGEOM_BOX else geom.size[0]))
                j += 1
            # the sphere meets the finger plane only within this distance of it
            self.fingers.append((rotation.reshape(3, 3), np.array(base.pos), np.array(adr), np.array(lengths), radius + reach))
            i += 1

    def may_cross(self, jumps: np.ndarray) -> np.ndarray:
        """(n,) bool: a jump of the joints by ``jumps`` (n, nq) rad could move a link point by the object's radius.

        No point of a finger moves farther than the sum over its joints of the
        joint's turn times the finger's length; a link outside the sphere whose
        points all move less than the radius cannot sweep across its centre.
        """
        out = np.zeros(len(jumps), dtype=bool)
        for _, _, adr, lengths, _ in self.fingers:
            out |= np.abs(jumps[:, adr]).sum(axis=1) * lengths.sum() >= self.radius
        return out

    def may_sweep(self, before: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """(n,) bool: the steps from ``before`` (n, nq) through ``poses`` (n, k, nq) could move a link point by half the radius.

        The path's total joint travel bounds how far any link point moved; a
        link that moved less than half the object's radius cannot have swept
        across the centre of an object it does not already half enclose.
        """
        travel = np.abs(np.diff(np.concatenate([before[:, None, :], poses], axis=1), axis=1)).sum(axis=1)  # (n, nq)
        out = np.zeros(len(before), dtype=bool)
        for _, _, adr, lengths, _ in self.fingers:
            out |= travel[:, adr].sum(axis=1) * lengths.sum() >= 0.5 * self.radius
        return out

    def crossed(self, centres: np.ndarray, before: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """(n,) bool: some link swept across the object's centre during these steps.

        ``centres`` (n, 3) m; ``before`` (n, nq) the poses before the steps;
        ``poses`` (n, k, nq) the poses after each step.
        """
        out = np.zeros(len(centres), dtype=bool)
        q_all = np.concatenate([before[:, None, :], poses], axis=1)
        for rotation, origin, adr, lengths, near in self.fingers:
            local = (centres - origin) @ rotation  # finger frame
            close = np.abs(local[:, 1]) < near
            if not close.any():
                continue
            q = q_all[close][:, :, adr]
            theta = np.cumsum(q, axis=2)
            direction = np.stack([np.sin(theta), np.cos(theta)], axis=-1)  # (m, k+1, nj, 2) in (x, z)
            steps = direction * lengths[None, None, :, None]
            joints = np.cumsum(steps, axis=2) - steps  # each link's start
            c = local[close][:, None, None, :][..., [0, 2]]
            rel = c - joints
            side = direction[..., 0] * rel[..., 1] - direction[..., 1] * rel[..., 0]
            along = (direction * rel).sum(axis=-1) / lengths[None, None, :]
            inside = (along >= 0.0) & (along <= 1.0)
            flip = (np.sign(side[:, 1:]) * np.sign(side[:, :-1]) < 0) & inside[:, 1:] & inside[:, :-1]
            out[np.flatnonzero(close)] |= flip.any(axis=(1, 2))
        return out


# Extrapolation (SettleSettings.extrapolate): measured on the benchmark and accuracy grids
# (docs/field-format.md, Speed). A jump is tried only when the last three increments of a
# simulation's pose decay geometrically with one consistent ratio along one direction.
_RHO_RANGE = (0.5, 0.995)  # accepted decay ratio per step (0.995 lets the reruns at 1/4 of the step jump too)
_RHO_SPREAD = 0.02  # largest difference between the two ratio estimates
_DIRECTION_COS = 0.999  # smallest cosine between the last two increments
_MAX_JUMP = 0.05  # largest jump of any joint, rad (0.3 let 1 % of the levels slide off the statics branch)
_DEPTH_RTOL, _DEPTH_ATOL = 0.2, 1e-7  # the deepest contact may change by this much at a jump (-, m)
_BACKTRACK = (1.0, 0.5, 0.25)  # fractions of the extrapolated jump tried in turn


def _extrapolate(
    batch: mjbatch.Batch,
    sensors: "_Sensors",
    chains: "_Chains",
    ids: np.ndarray,
    poses: np.ndarray,
    sens: np.ndarray,
    centres: np.ndarray,
    tried: list | None = None,
) -> None:
    """Jump geometric relaxations toward their extrapolated rest pose (Aitken's delta-squared).

    With the settle damping the mechanism creeps toward its equilibrium, the
    pose increments shrinking by a nearly constant ratio rho per step; the rest
    of the way is the last increment times rho / (1 - rho). Each simulation
    whose last three increments show one consistent ratio and direction has its
    pose moved by that amount (capped at :data:`_MAX_JUMP` per joint) and its
    speeds zeroed, provided the jump keeps the same object and palm contacts,
    changes the deepest contact by at most :data:`_DEPTH_RTOL` of itself (plus
    :data:`_DEPTH_ATOL`), and sweeps no link across the object's centre
    (checked where a jump could move a link point by the object's radius);
    otherwise half, then a quarter of the jump is tried, or none. The settle
    criterion is then checked on the steps that follow, so a settled level is
    still a MuJoCo equilibrium. Each simulation's jumps depend on its own
    trajectory only (determinism).

    ``ids`` (m,) the unsettled simulations; ``poses`` (m, k, nq) their poses
    after each step of the call; ``sens`` (m, k, nsensordata) their sensors;
    ``centres`` (m, 3) the object centres, m. ``tried``: if a list, each
    pose tried for the first simulation is appended to it (the free closing's trace).
    """
    if len(ids) == 0 or poses.shape[1] < 4:
        return
    d0, d1, d2 = np.moveaxis(np.diff(poses[:, -4:], axis=1), 1, 0)  # (m, nq) each
    low, high = _RHO_RANGE
    tiny = 1e-30
    n0, n1, n2 = (d0 * d0).sum(axis=1), (d1 * d1).sum(axis=1), (d2 * d2).sum(axis=1)
    rho1 = (d1 * d0).sum(axis=1) / np.maximum(n0, tiny)
    rho2 = (d2 * d1).sum(axis=1) / np.maximum(n1, tiny)
    cos = (d2 * d1).sum(axis=1) / np.sqrt(np.maximum(n1 * n2, tiny))
    ok = (
        (n1 > tiny) & (rho1 > low) & (rho1 < high) & (rho2 > low) & (rho2 < high)
        & (np.abs(rho1 - rho2) < _RHO_SPREAD) & (cos > _DIRECTION_COS)
    )
    if not ok.any():
        return
    rho = rho2[ok]
    jump = d2[ok] * (rho / (1.0 - rho))[:, None]
    final = sens[ok, -1]
    count = final[:, sensors.count]
    palm = final[:, sensors.palm_found] > 0
    jump *= np.minimum(1.0, _MAX_JUMP / np.maximum(np.abs(jump).max(axis=1), tiny))[:, None]
    rows, last, centres = ids[ok], poses[ok, -1], centres[ok]
    depth = _deepest(final, sensors)
    qpos, qvel = batch.bind("qpos"), batch.bind("qvel")
    for fraction in _BACKTRACK:
        target = last + fraction * jump
        if tried is not None and len(rows) and rows[0] == 0:
            tried.append(target[0].copy())
        crossed = np.zeros(len(rows), dtype=bool)
        check = chains.may_cross(target - last)
        if check.any():
            crossed[check] = chains.crossed(centres[check], last[check], target[check][:, None, :])
        qpos[rows] = target
        batch.forward(ids=rows)
        after = batch.bind("sensordata")[rows]
        good = (
            (after[:, sensors.count] == count)
            & ((after[:, sensors.palm_found] > 0) == palm)
            & (np.abs(_deepest(after, sensors) - depth) <= _DEPTH_RTOL * np.abs(depth) + _DEPTH_ATOL)
            & ~crossed
        )
        qvel[rows[good]] = 0.0
        bad = ~good
        qpos[rows[bad]] = last[bad]
        if not bad.any():
            return
        rows, last, jump, centres = rows[bad], last[bad], jump[bad], centres[bad]
        count, palm, depth = count[bad], palm[bad], depth[bad]


def _deepest(sens: np.ndarray, sensors: "_Sensors") -> np.ndarray:
    """(...,) deepest object or palm contact (positive = penetration), m, from sensor rows (..., nsensordata)."""
    obj = np.where(sens[..., sensors.obj_found] > 0, -sens[..., sensors.obj_dist], 0.0)
    palm = np.where(sens[..., sensors.palm_found] > 0, -sens[..., sensors.palm_dist], 0.0)
    return np.maximum(obj, palm)


@dataclass
class _Entry:
    """Where each simulation of a batch starts: at ``level`` after ``steps`` steps, from ``state``.

    ``level`` (m,) int (n_levels: never simulated); ``steps`` (m,) int32;
    ``depth`` (m,) float, m; ``state`` (m, nstate) mjSTATE_INTEGRATION rows,
    or None: a reset state at the point's start pose. With the free closing,
    ``near_level`` (m,) int is the last level in which it comes near the
    point (-1: never) and ``free`` its results (one row).
    """

    level: np.ndarray
    steps: np.ndarray
    depth: np.ndarray
    state: np.ndarray | None
    near_level: np.ndarray | None = None
    free: "SettleResult | None" = None


_MAIN, _CHECK, _RERUN = 0, 1, 2  # what a slot's simulation is for (its results go to a different place)


@dataclass
class _Task:
    """One simulation the scheduler runs: ``point`` from ``level`` up to (not including) ``stop``."""

    kind: int
    point: int
    level: int
    stop: int
    timestep: float
    max_steps: int
    iteration: int = 0  # the retry this simulation is part of (reruns and checks)
    qpos: np.ndarray | None = None  # start pose (a reset state), or the entry's state is used


class _Scheduler:
    """Runs every simulation of :func:`settle_levels` in one batch of slots.

    A point's first run (kind MAIN) settles every level; when it is finished,
    its troubles decide what follows (:meth:`_plan`): a release is checked by
    rerunning that level alone at a smaller step (CHECK), and a trouble the
    check does not explain reruns the point from that level at a smaller step
    (RERUN), up to :attr:`SettleSettings.retries` times. Every slot whose
    simulation is finished takes the next waiting one (follow-ups first), so
    each batch call steps every slot in use, whatever its kind and time step
    (the time step is a per-simulation model field). Each simulation goes
    through its levels at its own pace (the next level starts on the call
    after it settles). A simulation's trajectory depends on its own inputs
    only, so the results do not depend on the slot count, the order, or the
    thread count.
    """

    def __init__(self, model, positions, tensions, qpos0, settings, limit, result, progress, trace=None):
        self.model, self.positions, self.tensions, self.qpos0 = model, positions, tensions, qpos0
        self.settings, self.limit, self.result, self.progress, self.trace = settings, limit, result, progress, trace
        n, n_levels = tensions.shape[:2]
        self.n_levels = n_levels
        self.trial = SettleResult.empty(n, n_levels, model.nq)  # release checks
        self.redo = SettleResult.empty(n, n_levels, model.nq)  # reruns
        # releases a rerun of that level alone at the smaller step confirmed (the exact
        # statics lets go there too in ~95 % of the cases measured): kept, not rerun again
        self.confirmed = np.zeros((n, n_levels), dtype=bool)
        self.follow_ups: list[_Task] = []
        self.rejoined = 0  # first runs that rejoined the free closing

    # -- what follows a finished simulation -------------------------------------------------
    def _plan(self, p: int, iteration: int) -> None:
        settings, result = self.settings, self.result
        if self.trace is not None or iteration >= settings.retries:  # the free closing has no follow-ups
            return
        status = result.status[p]
        hard = (status == STEP_CAPPED) | (status == PENETRATED)
        bad = hard.copy()
        if settings.rerun_released:
            count = result.contact_count[p]
            released = np.zeros_like(bad)
            released[1:] = (count[:-1] > 0) & (count[1:] == 0)
            bad |= released & ~self.confirmed[p]
        if not bad.any():
            return
        level = int(np.argmax(bad))
        dt = self.model.opt.timestep
        if not hard[level] and settings.check_released:  # a release (level >= 1: it follows a contact)
            check_dt = dt * (settings.release_check_timestep_factor or settings.retry_timestep_factor ** (iteration + 1))
            steps = int(np.ceil(settings.max_steps * dt / check_dt))
            self.follow_ups.append(_Task(_CHECK, p, level, level + 1, check_dt, steps, iteration, result.qpos[p, level - 1]))
        else:
            self._rerun(p, level, iteration)

    def _rerun(self, p: int, level: int, iteration: int) -> None:
        factor = self.settings.retry_timestep_factor ** (iteration + 1)
        start = self.qpos0[p] if level == 0 else self.result.qpos[p, level - 1]
        dt = self.model.opt.timestep * factor
        steps = int(np.ceil(self.settings.max_steps / factor))
        self.follow_ups.append(_Task(_RERUN, p, level, self.n_levels, dt, steps, iteration, start))

    def _finished(self, task: _Task) -> None:
        p, result = task.point, self.result
        if task.kind == _MAIN:
            if self.progress is not None:
                self.progress(1)
            self._plan(p, 0)
        elif task.kind == _CHECK:
            lv = task.level
            result.steps[p, lv] += self.trial.steps[p, lv]
            if self.trial.status[p, lv] == NO_CONTACT:
                self.confirmed[p, lv] = True
                self._plan(p, task.iteration + 1)
            else:
                self._rerun(p, lv, task.iteration)
        else:
            lv, redo = task.level, self.redo
            for name in ("force", "moment", "contact_count", "status", "qpos", "max_depth"):
                getattr(result, name)[p, lv:] = getattr(redo, name)[p, lv:]
            result.steps[p, lv:] += redo.steps[p, lv:]
            result.timestep[p] = task.timestep
            self._plan(p, task.iteration + 1)

    def _rejoin(self, entry, slots, p, lv, qpos, level, stop) -> None:
        """First runs that settled level ``lv`` without contact where the free closing did take its later levels.

        The free finger's equilibrium at a tension is one pose; a simulation
        that let go of its object and settled within :data:`REJOIN_TOLERANCE`
        of the free closing's pose, at a level after the free closing last came
        near the object, follows the free closing from there on (no contact,
        zero force); its later levels are the free closing's.
        """
        if not len(slots):
            return
        free = entry.free
        close = np.abs(qpos[slots] - free.qpos[0, lv]).max(axis=1) <= REJOIN_TOLERANCE
        ok = close & (lv >= entry.near_level[p]) & (lv + 1 < self.n_levels)
        for s, row, at in zip(slots[ok], p[ok], lv[ok]):
            for name in ("force", "moment", "contact_count", "status", "qpos", "steps", "max_depth"):
                getattr(self.result, name)[row, at + 1 :] = getattr(free, name)[0, at + 1 :]
            level[s] = stop[s] - 1  # finished once the level counter moves on
            self.rejoined += 1

    # -- the batch loop ----------------------------------------------------------------------
    def run(self, main_points: np.ndarray, entry: "_Entry | None") -> int:
        """Run the first runs of ``main_points`` and everything that follows; return the steps simulated."""
        model, settings = self.model, self.settings
        sensors, chains = _Sensors(model), _Chains(model)
        mocap = int(model.body_mocapid[model.body("object").id])
        k, w = settings.steps_per_call, settings.window
        nslot = max(1, min(settings.batch_size, len(main_points) + len(self.follow_ups)))
        batch = mjbatch.Batch(model, nsim=nslot, nthread=settings.nthread)
        batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
        # bound before any call: a derived field bound later reads zero until the next call
        # (the extrapolation guard reads sensordata after a forward)
        batch.bind("sensordata")
        qpos, ctrl, mocap_pos = batch.bind("qpos"), batch.bind("ctrl"), batch.bind("mocap_pos")
        timestep = batch.expand("opt.timestep")
        fresh = batch.state[0].copy()  # a reset simulation's state row
        tasks: list[_Task | None] = [None] * nslot
        point = np.full(nslot, -1)
        kind = np.zeros(nslot, dtype=int)
        level = np.zeros(nslot, dtype=int)
        stop = np.zeros(nslot, dtype=int)
        cap = np.zeros(nslot, dtype=int)
        steps = np.zeros(nslot, dtype=np.int32)
        depth = np.zeros(nslot)
        free_calls = np.zeros(nslot, dtype=int)
        outputs = (self.result, self.trial, self.redo)
        pending = list(main_points[::-1])
        simulated = 0

        def next_task() -> _Task | None:
            if self.follow_ups:
                return self.follow_ups.pop(0)
            if pending:
                p = int(pending.pop())
                lv = 0 if entry is None else int(entry.level[p])
                return _Task(_MAIN, p, lv, self.n_levels, model.opt.timestep, settings.max_steps)
            return None

        def fill(slots) -> None:
            for s in slots:
                task = next_task()
                tasks[s] = task
                if task is None:
                    point[s] = -1
                    continue
                p = task.point
                point[s], kind[s], level[s], stop[s], cap[s] = p, task.kind, task.level, task.stop, task.max_steps
                if task.kind == _MAIN and entry is not None and entry.state is not None:
                    batch.state[s] = entry.state[p]
                    steps[s], depth[s] = entry.steps[p], entry.depth[p]
                else:
                    batch.state[s] = fresh
                    qpos[s] = self.qpos0[p] if task.qpos is None else task.qpos
                    steps[s], depth[s] = 0, 0.0
                mocap_pos[s, mocap] = self.positions[p]
                ctrl[s] = self.tensions[p, task.level]
                timestep[s] = task.timestep
                free_calls[s] = 0

        fill(range(nslot))
        trace = self.trace
        while (point >= 0).any():
            ids = np.flatnonzero(point >= 0).astype(np.int32)
            p = point[ids]
            before = qpos[ids].copy()
            if trace is not None:
                call = TracedCall(int(level[0]), int(steps[0]), float(depth[0]), batch.state[0].copy(), before[0], None)
                trace.append(call)
            out = batch.rollout(k, record=("sensordata", "qvel", "qpos"), ids=ids)
            simulated += k * len(ids)
            sens, poses = out["sensordata"], out["qpos"]
            if trace is not None:
                call.poses = poses[0].copy()
            steps[ids] += k
            obj_depth = np.where(sens[:, :, sensors.obj_found] > 0, -sens[:, :, sensors.obj_dist], 0.0)
            palm_depth = np.where(sens[:, :, sensors.palm_found] > 0, -sens[:, :, sensors.palm_dist], 0.0)
            depth[ids] = np.maximum(depth[ids], np.maximum(obj_depth.max(axis=1), palm_depth.max(axis=1)))
            speed = np.abs(out["qvel"][:, -w:]).max(axis=(1, 2))
            settled_depth = np.maximum(obj_depth[:, -w:].max(axis=1), palm_depth[:, -w:].max(axis=1))
            crossed = np.zeros(len(ids), dtype=bool)
            sweeping = chains.may_sweep(before, poses)
            if sweeping.any():
                crossed[sweeping] = chains.crossed(self.positions[p[sweeping]], before[sweeping], poses[sweeping])
            window_force = sens[:, -w:, sensors.force]
            drift = np.linalg.norm(window_force[:, -1] - window_force[:, 0], axis=1)
            steady = drift <= settings.force_tolerance * np.linalg.norm(window_force[:, -1], axis=1) + 1e-9
            settled = (speed < settings.velocity_tolerance) & steady & (settled_depth <= self.limit) & ~crossed
            at_cap = (steps[ids] >= cap[ids]) & ~settled
            penetrated = crossed | (at_cap & (settled_depth > self.limit))
            capped = at_cap & ~penetrated
            done = settled | capped | penetrated
            checking = kind[ids] == _CHECK
            if settings.release_check_calls is not None and checking.any():
                # a release check needs only to know that the finger lets go
                untouched = (sens[:, :, sensors.count] == 0).all(axis=1)
                free_calls[ids] = np.where(untouched & checking, free_calls[ids] + 1, 0)
                let_go = (free_calls[ids] >= settings.release_check_calls) & ~done
                settled |= let_go
                done |= let_go
            if done.any():
                slots, rows, lv = ids[done], p[done], level[ids[done]]
                win = sens[done, -w:]
                # The sensor's wrench acts on the finger (its normal points from the
                # object to the finger); the object gets the opposite.
                force = -win[:, :, sensors.force].mean(axis=1)
                arm = win[:, :, sensors.pos] - self.positions[rows][:, None, :]
                moment = -(win[:, :, sensors.torque] + np.cross(arm, win[:, :, sensors.force])).mean(axis=1)
                count = win[:, -1, sensors.count].astype(np.int32)
                status = np.where(capped[done], STEP_CAPPED, CONVERGED).astype(np.int8)
                empty = (count == 0) & settled[done]
                status[empty] = NO_CONTACT
                force[empty] = 0.0
                moment[empty] = 0.0
                pen = penetrated[done]
                status[pen] = PENETRATED
                force[pen] = 0.0
                moment[pen] = 0.0
                for code, target in enumerate(outputs):
                    mine = kind[slots] == code
                    if not mine.any():
                        continue
                    r, at, sl = rows[mine], lv[mine], slots[mine]
                    target.force[r, at] = force[mine]
                    target.moment[r, at] = moment[mine]
                    target.contact_count[r, at] = count[mine]
                    target.status[r, at] = status[mine]
                    target.qpos[r, at] = qpos[sl]
                    target.steps[r, at] = steps[sl]
                    target.max_depth[r, at] = depth[sl]
                    for row, a, s in zip(r[pen[mine]], at[pen[mine]], sl[pen[mine]]):
                        # a penetrated simulation stops: its later levels are flagged
                        target.status[row, a + 1 : stop[s]] = PENETRATED
                        target.qpos[row, a + 1 : stop[s]] = target.qpos[row, a]
                if entry is not None and entry.free is not None:
                    back = empty & (kind[slots] == _MAIN)
                    self._rejoin(entry, slots[back], rows[back], lv[back], qpos, level, stop)
                level[slots] += 1
                finished = pen | (level[slots] >= stop[slots])
                going = slots[~finished]
                ctrl[going] = self.tensions[point[going], level[going]]
                steps[going], depth[going], free_calls[going] = 0, 0.0, 0
                for s in slots[finished]:
                    self._finished(tasks[s])
                    tasks[s] = None
                point[slots[finished]] = -1
            if settings.extrapolate:
                rest = ~done
                tried = call.jumps if trace is not None else None
                _extrapolate(batch, sensors, chains, ids[rest], poses[rest], sens[rest], self.positions[p[rest]], tried)
            idle = np.flatnonzero(point < 0)
            if len(idle) and (self.follow_ups or pending):
                fill(idle)
        return simulated


def _shares_free_closing(tensions: np.ndarray, qpos0: np.ndarray) -> bool:
    """Whether every simulation has the same start pose and tension ramp (then they share one free closing)."""
    return len(tensions) > 1 and bool((tensions == tensions[:1]).all()) and bool((qpos0 == qpos0[:1]).all())


def _free_closing_entry(
    model: mujoco.MjModel,
    positions: np.ndarray,
    tensions: np.ndarray,
    qpos0: np.ndarray,
    settings: SettleSettings,
    limit: float,
    result: SettleResult,
    todo: np.ndarray,
) -> tuple[_Entry, int]:
    """Run the free closing once; give each point of ``todo`` its levels before its own simulation starts.

    Writes the free trajectory's results into the rows of ``result`` for every
    level before each point's entry level; returns the entries (indexed by
    point, over every row of ``positions``) and the steps simulated.
    """
    n, n_levels, _ = tensions.shape
    free = SettleResult.empty(1, n_levels, model.nq)
    trace: list[TracedCall] = []
    first = todo[:1]
    runner = _Scheduler(model, FAR_AWAY[None], tensions[first], qpos0[first], settings, limit, free, None, trace)
    simulated = runner.run(np.zeros(1, dtype=int), None)
    obj = model.geom(OBJECT_GEOM).id
    call, last = np.full(n, len(trace)), np.full(n, -1)
    call[todo], last[todo] = divergent_calls(
        model, positions[todo], float(model.geom_size[obj][0]), trace, _Chains(model), obj
    )
    calls = trace + [TracedCall(n_levels, 0, 0.0, trace[-1].state, qpos0[first[0]], qpos0[first])]
    level = np.array([c.level for c in calls])[call]
    entry = _Entry(
        level=level,
        steps=np.array([c.steps for c in calls], dtype=np.int32)[call],
        depth=np.array([c.depth for c in calls])[call],
        state=np.stack([c.state for c in calls])[call],
        near_level=np.where(last >= 0, np.array([c.level for c in trace])[np.maximum(last, 0)], -1),
        free=free,
    )
    for lv in range(n_levels):
        before = todo[level[todo] > lv]
        for name in ("force", "moment", "contact_count", "status", "qpos", "steps", "max_depth"):
            getattr(result, name)[before, lv] = getattr(free, name)[0, lv]
    return entry, simulated


def settle_levels(
    model: mujoco.MjModel,
    positions: np.ndarray,
    tensions: np.ndarray,
    settings: SettleSettings | None = None,
    *,
    initial_qpos: np.ndarray | None = None,
    progress: Callable[[int], None] | None = None,
) -> SettleResult:
    """Settle a fixed object at each position through a ramp of tendon tensions.

    Parameters
    ----------
    model : MjModel
        A field model: see :func:`handeval.field.build_field_model` (or
        :func:`add_field_sensors` for a spec of your own, with a mocap body
        ``object`` and a geom ``object_geom``).
    positions : (n, 3) float
        Object centres, m, in the model's world frame.
    tensions : (n_levels, n_actuators) or (n, n_levels, n_actuators) float
        Actuator controls (tendon tensions, N) of each level, shared by every
        point or one ramp per point (a coupled transmission's per-pose
        tension, iterated to a fixed point by the caller).
    settings : SettleSettings or None
    initial_qpos : (nq,) or (n, nq) float or None
        Start poses, rad; default the model's ``rest`` keyframe (or qpos0).
        A caller iterating on the tension can restart from its last poses.
    progress : callable or None
        Called with the number of points finished, as they finish.

    Returns
    -------
    SettleResult
    """
    settings = settings or SettleSettings()
    positions, tensions = _check_inputs(model, positions, tensions)
    n = len(positions)
    if initial_qpos is None:
        key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "rest")
        start_pose = model.key_qpos[key] if key >= 0 else model.qpos0
        qpos0 = np.broadcast_to(start_pose, (n, model.nq)).copy()
    else:
        qpos0 = np.broadcast_to(np.asarray(initial_qpos, dtype=float), (n, model.nq)).copy()
    limit = settings.penetration_limit or default_penetration_limit(model)
    if settings.joint_damping is not None:
        model = copy.copy(model)
        model.dof_damping[:] = settings.joint_damping
    n_levels = tensions.shape[1]
    result = SettleResult.empty(n, n_levels, model.nq)
    infeasible = start_overlaps(model, positions, qpos0)
    result.status[infeasible] = INFEASIBLE_START
    result.qpos[infeasible] = qpos0[infeasible][:, None, :]
    result.timestep[:] = model.opt.timestep
    todo = np.flatnonzero(~infeasible)
    if progress is not None and infeasible.any():
        progress(int(infeasible.sum()))
    if len(todo) == 0:
        return result
    runner = _Scheduler(model, positions, tensions, qpos0, settings, limit, result, progress)
    entry, simulated, main = None, 0, todo
    if settings.share_free_closing and _shares_free_closing(tensions[todo], qpos0[todo]):
        entry, simulated = _free_closing_entry(model, positions, tensions, qpos0, settings, limit, result, todo)
        never = todo[entry.level[todo] >= n_levels]
        main = todo[entry.level[todo] < n_levels]
        if progress is not None and len(never):
            progress(len(never))
        for p in never:
            runner._plan(int(p), 0)
    simulated += runner.run(main, entry)
    result.simulated_steps = simulated
    return result


def default_thread_count() -> int:
    """The number of CPUs this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1
