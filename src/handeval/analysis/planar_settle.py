"""Settling the coupled hand with a tension controller that follows the tendon.

The coupled hand's tension is not an input: it is
``T = F_act / (2 cos(theta(L_gap(q))))`` (eqs. 2-4), a function of the pose.
Each simulation therefore runs a controller: before every step the motor's
control is set to eq. (3) at the current pose, ``T(L_gap(q))``. The generalised
force ``r_j T(L_gap)`` is the gradient of ``F_act * y(L_gap)`` (see
:mod:`handeval.model.transmission`), so the controlled hand is a conservative
system with joint damping and settles into a minimum of spring energy plus
``F_act * y``; at the settled state the applied tension *is* eq. (3) at the
settled pose (to round-off: the control is recomputed at the final pose before
the forces are read).

The actuator force is ramped in ``levels`` steps up to the design's
``actuator.force`` (continuation, each level starting from the previous
settled state, as the paper's method 3 does). Near the travel limit the tension
is clipped at ``max_tension_factor * F_act`` and the model's tendon length
limit holds the fingers; the reported tension is then the tendon's actual
tension (clipped control minus the limit's constraint force, read by a
``tendonlimitfrc`` sensor) and the point is flagged ``travel_limit``.

This loop uses the field engine's pieces (its sensors, statuses, start-overlap
test, penetration limit and :class:`~handeval.field.engine.SettleSettings`) but
steps the batch itself, because the engine holds the tensions constant within
a level. (A fixed-point iteration on T through
:func:`~handeval.field.engine.settle_levels` with ``initial_qpos`` does not
work for points in contact: its start-overlap test flags a settled pose in
soft contact as an infeasible start.)
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from handeval.analysis.planar_model import PlanarModel
from handeval.design.errors import DesignError
from handeval.field.engine import (
    CONVERGED,
    INFEASIBLE_START,
    NO_CONTACT,
    OBJECT_DEPTH_SENSOR,
    PALM_DEPTH_SENSOR,
    PENETRATED,
    STEP_CAPPED,
    SettleSettings,
    default_penetration_limit,
    start_overlaps,
)

# Engine settings for the coupled hand: speeds a tenth of the engine's default,
# so that the settled poses are close enough to the statics for the exact
# statics comparison; the step cap covers the slow, spring-damper closing of a
# free finger (time constant damping / stiffness = 0.2 s for the Table III joint).
COUPLED_SETTLE = SettleSettings(velocity_tolerance=1e-4, window=5, steps_per_call=10, max_steps=6000, nthread=1)


@dataclass(frozen=True)
class CoupledSettings:
    """How the coupled hand is settled.

    Attributes
    ----------
    levels : int
        Actuator-force levels ``F_act * k / levels``, k = 1..levels.
    max_tension_factor : float
        The motor's tension is clipped at this times the level's actuator force
        (so ``cos(theta) >= 1 / (2 factor)``), near and at the travel limit.
    settle : SettleSettings
        Speed tolerance, window (consecutive quiet steps), step cap per level,
        penetration limit, batch size and threads. ``steps_per_call`` and the
        retry fields are not used: the controller acts at every step.
    """

    levels: int = 4
    max_tension_factor: float = 20.0
    settle: SettleSettings = field(default_factory=lambda: COUPLED_SETTLE)

    def __post_init__(self) -> None:
        if self.levels < 1:
            raise DesignError("planar.levels", self.levels, "at least one actuator-force level")
        if not self.max_tension_factor > 1:
            raise DesignError("planar.max_tension_factor", self.max_tension_factor, "a factor above 1")

    def replace(self, **changes: object) -> "CoupledSettings":
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]


@dataclass
class CoupledResult:
    """The settled coupled hand, per point and level.

    Attributes
    ----------
    actuator_force : (n_levels,) float, N
        ``F_act`` of each level.
    tension : (n, n_levels) float, N
        The tendon's tension at the settled state, the same in every joint of
        both fingers: eq. (3) at the settled pose, or at the travel limit the
        locked tendon's tension.
    applied_tension : (n, n_levels) float, N
        The motor's control at the settled pose (eq. (3), clipped).
    gap_length : (n, n_levels) float, m
        ``L_gap`` at the settled pose, eq. (2).
    travel_limit : (n, n_levels) bool
        The actuator ran out of travel (tension clipped, tendon locked).
    force, moment : (n, n_levels, 3) float
        Net contact force on the object (N) and moment about its centre (N*m),
        world frame: the sum over the fingers (only fingers touch the object).
    finger_force : (n, n_levels, 2, 3) float, N
        Each finger's contact force on the object.
    contact_count : (n, n_levels) int32
    status : (n, n_levels) int8
        :data:`handeval.field.engine.STATUS_NAMES`.
    qpos : (n, n_levels, nq) float, rad
    steps : (n, n_levels) int32
    max_depth : (n, n_levels) float, m
        Deepest object or palm contact during the level.
    """

    actuator_force: np.ndarray
    tension: np.ndarray
    applied_tension: np.ndarray
    gap_length: np.ndarray
    travel_limit: np.ndarray
    force: np.ndarray
    moment: np.ndarray
    finger_force: np.ndarray
    contact_count: np.ndarray
    status: np.ndarray
    qpos: np.ndarray
    steps: np.ndarray
    max_depth: np.ndarray

    @classmethod
    def empty(cls, forces: np.ndarray, n: int, nq: int) -> "CoupledResult":
        shape = (n, len(forces))
        return cls(
            actuator_force=forces,
            tension=np.zeros(shape),
            applied_tension=np.zeros(shape),
            gap_length=np.zeros(shape),
            travel_limit=np.zeros(shape, bool),
            force=np.zeros((*shape, 3)),
            moment=np.zeros((*shape, 3)),
            finger_force=np.zeros((*shape, 2, 3)),
            contact_count=np.zeros(shape, np.int32),
            status=np.zeros(shape, np.int8),
            qpos=np.zeros((*shape, nq)),
            steps=np.zeros(shape, np.int32),
            max_depth=np.zeros(shape),
        )


class _Columns:
    """sensordata columns of the planar model's sensors."""

    def __init__(self, pm: PlanarModel):
        model = pm.model

        def start(name: str) -> int:
            return int(model.sensor_adr[model.sensor(name).id])

        obj, palm = start(OBJECT_DEPTH_SENSOR), start(PALM_DEPTH_SENSOR)
        self.obj_found, self.obj_dist = obj, obj + 1
        self.palm_found, self.palm_dist = palm, palm + 1
        adr = [int(a) for a in pm.sensor_adr]
        self.finger_count = [a for a in adr]
        self.finger_force = [slice(a + 1, a + 4) for a in adr]
        self.finger_torque = [slice(a + 4, a + 7) for a in adr]
        self.finger_pos = [slice(a + 7, a + 10) for a in adr]
        self.limit = pm.limit_adr


def object_wrench(sens: np.ndarray, centers: np.ndarray, cols: "_Columns") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each finger's force on the object and the net moment about its centre.

    The sensors ``f{i}_object_contact`` (object first, finger second) report
    the net contact wrench *on the finger* at a synthetic contact point; the
    object feels its opposite.

    Parameters
    ----------
    sens : (n, nsensordata) float
    centers : (n, 3) float, m

    Returns
    -------
    finger_force : (n, 2, 3) float, N
    moment : (n, 3) float, N*m, about the object centre
    count : (n,) int32, contacts between the object and the fingers
    """
    n = len(sens)
    finger_force = np.zeros((n, 2, 3))
    moment = np.zeros((n, 3))
    count = np.zeros(n, np.int32)
    for i in range(2):
        found = sens[:, cols.finger_count[i]] > 0
        force = -sens[:, cols.finger_force[i]]
        arm = sens[:, cols.finger_pos[i]] - centers
        torque = -sens[:, cols.finger_torque[i]]
        finger_force[:, i] = np.where(found[:, None], force, 0.0)
        moment += np.where(found[:, None], torque + np.cross(arm, force), 0.0)
        count += sens[:, cols.finger_count[i]].astype(np.int32)
    return finger_force, moment, count


def _depth(sens: np.ndarray, cols: _Columns) -> np.ndarray:
    obj = np.where(sens[:, cols.obj_found] > 0, -sens[:, cols.obj_dist], 0.0)
    palm = np.where(sens[:, cols.palm_found] > 0, -sens[:, cols.palm_dist], 0.0)
    return np.maximum(obj, palm)


def _settle_chunk(
    pm: PlanarModel,
    positions: np.ndarray,
    forces: np.ndarray,
    settings: CoupledSettings,
    limit: float,
    out: CoupledResult,
    rows: np.ndarray,
) -> None:
    """Run the controlled simulations of ``rows`` (indices into ``out``) through every level."""
    model, tendon, cfg = pm.model, pm.tendon, settings.settle
    cols = _Columns(pm)
    qcols = pm.joint_qpos.ravel()
    dofs = pm.joint_dof.ravel()
    mocap = int(model.body_mocapid[model.body("object").id])
    m = len(rows)
    batch = mjbatch.Batch(model, nsim=m, nthread=cfg.nthread)
    batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
    qpos, qvel, ctrl = batch.bind("qpos"), batch.bind("qvel"), batch.bind("ctrl")
    qpos[:] = model.key("rest").qpos
    batch.bind("mocap_pos")[:, mocap] = positions[rows]
    batch.forward()
    sens = batch.bind("sensordata")
    alive = np.ones(m, bool)
    for level, force in enumerate(forces):
        cap = settings.max_tension_factor * force

        def control(ids: np.ndarray) -> np.ndarray:
            tension = tendon.clipped_tension(tendon.take_up(qpos[ids][:, qcols]), force, cap)
            ctrl[ids, pm.motor] = tension
            return tension

        active = alive.copy()
        quiet = np.zeros(m, np.int32)
        steps = np.zeros(m, np.int32)
        depth = np.zeros(m)
        status = np.full(m, CONVERGED, np.int8)
        while active.any():
            ids = np.flatnonzero(active).astype(np.int32)
            control(ids)
            batch.step(ids)
            steps[ids] += 1
            deepest = _depth(sens[ids], cols)
            depth[ids] = np.maximum(depth[ids], deepest)
            speed = np.abs(qvel[ids][:, dofs]).max(axis=1)
            quiet[ids] = np.where(speed < cfg.velocity_tolerance, quiet[ids] + 1, 0)
            penetrated = deepest > limit
            settled = (quiet[ids] >= cfg.window) & ~penetrated
            capped = (steps[ids] >= cfg.max_steps) & ~settled & ~penetrated
            status[ids[capped]] = STEP_CAPPED
            status[ids[penetrated]] = PENETRATED
            active[ids[settled | capped | penetrated]] = False
        # Read the settled state with the control recomputed at the final pose.
        ids = np.flatnonzero(alive).astype(np.int32)
        applied = np.zeros(m)
        if len(ids):
            applied[ids] = control(ids)
            batch.forward(ids)
        s = sens.copy()
        finger_force, moment, count = object_wrench(s, positions[rows], cols)
        status[(status == CONVERGED) & (count == 0)] = NO_CONTACT
        dead = status == PENETRATED
        status[~alive] = PENETRATED
        live = alive & ~dead
        out_rows = rows[live]
        out.finger_force[out_rows, level] = finger_force[live]
        out.force[out_rows, level] = finger_force[live].sum(axis=1)
        out.moment[out_rows, level] = moment[live]
        out.contact_count[rows, level] = count
        out.status[rows, level] = status
        out.steps[rows, level] = steps
        out.max_depth[rows, level] = depth
        out.qpos[rows, level] = qpos
        gap = tendon.gap_length(qpos[:, qcols])
        out.gap_length[rows, level] = gap
        limit_force = s[:, cols.limit]
        locked = (limit_force > 0) | (applied >= cap) | (gap <= tendon.x_gap)
        out.travel_limit[rows, level] = locked & live
        out.applied_tension[rows, level] = np.where(live, applied, 0.0)
        out.tension[rows, level] = np.where(live, applied - limit_force, 0.0)
        alive &= ~dead


def settle_coupled(
    pm: PlanarModel,
    positions: np.ndarray,
    settings: CoupledSettings | None = None,
    *,
    actuator_force: float | None = None,
) -> CoupledResult:
    """Settle the coupled hand with a fixed object at each position, level by level.

    Parameters
    ----------
    pm : PlanarModel
        From :func:`handeval.analysis.planar_model.build_planar_model`.
    positions : (n, 3) float, m
        Object centres in the hand frame (y = 0 for the planar field).
    settings : CoupledSettings or None
    actuator_force : float or None, N
        The last level's ``F_act``; default the design's ``actuator.force``.

    Returns
    -------
    CoupledResult
        Points whose object overlaps the hand at rest are ``infeasible-start``
        with zero force; a penetrated point keeps that status (and zero force)
        for every later level.
    """
    settings = settings or CoupledSettings()
    positions = np.asarray(positions, dtype=float)
    if positions.ndim != 2 or positions.shape[1] != 3 or not np.all(np.isfinite(positions)):
        raise DesignError("points", positions.shape, "an (n, 3) array of finite object centres in m")
    f_max = pm.design.actuator.force if actuator_force is None else float(actuator_force)
    if not f_max > 0:
        raise DesignError("actuator.force", f_max, "a positive force in N")
    model = pm.model
    n = len(positions)
    forces = f_max * np.arange(1, settings.levels + 1) / settings.levels
    out = CoupledResult.empty(forces, n, model.nq)
    rest = np.broadcast_to(model.key("rest").qpos, (n, model.nq))
    infeasible = start_overlaps(model, positions, rest) if n else np.zeros(0, bool)
    out.status[infeasible] = INFEASIBLE_START
    out.qpos[infeasible] = rest[infeasible][:, None, :]
    limit = settings.settle.penetration_limit or default_penetration_limit(model)
    todo = np.flatnonzero(~infeasible)
    size = settings.settle.batch_size
    for start in range(0, len(todo), size):
        _settle_chunk(pm, positions, forces, settings, limit, out, todo[start : start + size])
    return out
