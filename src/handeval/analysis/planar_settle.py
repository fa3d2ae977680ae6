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

The loop steps ``mujoco.batch`` itself, because the field engine holds the
tensions constant within a level. (A fixed-point iteration on T through
:func:`~handeval.field.engine.settle_levels` with ``initial_qpos`` does not
work for points in contact: its start-overlap test flags a settled pose in
soft contact as an infeasible start.) From the field engine it takes only its
documented public API: the status codes (docs/field-format.md). Its settle
criteria, penetration checks and engine options are tuned for method 3 (a
constant tension, larger steps, reruns) and may change with it; the coupled
hand's criteria are its own, here, each with its reason:

- settled: every joint speed below :attr:`CoupledSettings.velocity_tolerance`
  for :attr:`CoupledSettings.window` consecutive steps, no contact deeper than
  the penetration limit (the control is exact at every step, so no force
  window is needed);
- penetrated: the deepest contact of the object or the palm with a finger
  (the model's own ``planar_object_depth`` / ``planar_palm_depth`` sensors)
  deeper than :func:`penetration_limit` at ANY step (a transient impact
  included: it is also what catches most tunnelling), or a link whose axis
  swept across the object's centre, or reached the palm plate's mid-plane,
  within one step (:class:`PlanarChains`: a pass-through that leaves no deep
  contact). The
  two fingers touching, pressing on or sliding over each other is NOT checked:
  at the midline they meet in one plane, and that contact is the mechanism's
  (docs/planar.md, "Known behaviour"), not a penetration of the object or palm;
- infeasible start: the object overlaps a finger or the palm at rest
  (:func:`rest_overlaps`);
- joint damping: the design's (the engine's settle replaces it).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from handeval.analysis.planar_model import PlanarModel
from handeval.design.errors import DesignError
from handeval.design.layout import finger_transforms
from handeval.design.types import HandDesign
from handeval.field.engine import CONVERGED, INFEASIBLE_START, NO_CONTACT, PENETRATED, STEP_CAPPED

# Settled: joint speeds below this, rad/s. A tenth of the field engine's 1e-3, so
# that the settled poses are close enough to the statics for the exact statics
# comparison (tests/planar/test_coupled.py: 4e-5 rad measured).
COUPLED_VELOCITY_TOLERANCE = 1e-4
# ... for this many consecutive steps.
COUPLED_WINDOW = 5
# Step cap per level: covers the slow, spring-damper closing of a free finger
# (time constant damping / stiffness = 0.2 s for the Table III joint, 100 steps
# of 2 ms; a free closing to the travel limit measured ~2000 steps).
COUPLED_MAX_STEPS = 6000
# The penetration limit is this fraction of the thinnest phalanx half-thickness:
# a contact that deep has gone half-way into the finger. (The field engine's
# default happens to be the same; Analysis I does not follow it if it changes.)
PENETRATION_FRACTION = 0.5
# Depth of the object's contacts with the hand at rest above which a point is an
# infeasible start, m (round-off of touching geometry is not an overlap).
REST_OVERLAP_DEPTH = 1e-6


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
    velocity_tolerance : float, rad/s
        A level is settled when every joint speed stays below this ...
    window : int
        ... for this many consecutive steps.
    max_steps : int
        Step cap per level; a level that has not settled by then is step-capped.
    penetration_limit : float or None, m
        Deepest allowed contact of the object or the palm with a finger; None:
        :func:`penetration_limit` of the design.
    batch_size : int
        Simulations per ``mujoco.batch.Batch`` (bounds the memory).
    nthread : int
        Threads of the batch; 0 uses every CPU. Results do not depend on it.
    """

    levels: int = 4
    max_tension_factor: float = 20.0
    velocity_tolerance: float = COUPLED_VELOCITY_TOLERANCE
    window: int = COUPLED_WINDOW
    max_steps: int = COUPLED_MAX_STEPS
    penetration_limit: float | None = None
    batch_size: int = 512
    nthread: int = 1

    def __post_init__(self) -> None:
        if self.levels < 1:
            raise DesignError("planar.levels", self.levels, "at least one actuator-force level")
        if not self.max_tension_factor > 1:
            raise DesignError("planar.max_tension_factor", self.max_tension_factor, "a factor above 1")
        if not self.velocity_tolerance > 0:
            raise DesignError("planar.velocity_tolerance", self.velocity_tolerance, "a positive speed in rad/s")
        if self.window < 1:
            raise DesignError("planar.window", self.window, "at least one step")
        if self.max_steps < self.window:
            raise DesignError("planar.max_steps", self.max_steps, f"at least the window ({self.window})")
        if self.penetration_limit is not None and not self.penetration_limit > 0:
            raise DesignError("planar.penetration_limit", self.penetration_limit, "a positive depth in m, or None")
        if self.batch_size < 1:
            raise DesignError("planar.batch_size", self.batch_size, "a positive number of simulations")
        if self.nthread < 0:
            raise DesignError("planar.nthread", self.nthread, "0 (every CPU) or a positive thread count")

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
    """sensordata columns of the planar model's own sensors."""

    def __init__(self, pm: PlanarModel):
        obj, palm = (int(a) for a in pm.depth_adr)
        self.obj_found, self.obj_dist = obj, obj + 1
        self.palm_found, self.palm_dist = palm, palm + 1
        adr = [int(a) for a in pm.sensor_adr]
        self.finger_count = [a for a in adr]
        self.finger_force = [slice(a + 1, a + 4) for a in adr]
        self.finger_torque = [slice(a + 4, a + 7) for a in adr]
        self.finger_pos = [slice(a + 7, a + 10) for a in adr]
        self.limit = pm.limit_adr


def _thinnest_half_thickness(design: HandDesign) -> float:
    return min(min(p.half_depth, p.half_width) for p in design.finger.phalanges)


def penetration_limit(design: HandDesign) -> float:
    """Deepest allowed contact of the object or palm with a finger, m.

    :data:`PENETRATION_FRACTION` of the thinnest phalanx half-thickness (a
    capsule's or cylinder's radius, a box's smaller half-size).
    """
    return PENETRATION_FRACTION * _thinnest_half_thickness(design)


class PlanarChains:
    """The two fingers as planar link chains, for the coupled settle's pass-through checks.

    The object's centre and both fingers lie in the plane y = 0. Link j of a
    finger is the segment of its phalanx's axis, from joint j to joint j + 1
    (or the tip), in the finger frame ``(x, z)`` (direction
    ``(sin theta_j, cos theta_j)``, ``theta_j`` the sum of the joint angles up
    to j, as :meth:`handeval.design.types.FingerDesign.lowest_z`). These checks
    need no contact, so they catch what a depth sensor cannot: a link that
    jumped through the object (its axis swept across the centre, where the
    contact normal flips) or into the palm plate past its mid-plane, within
    one step, and came to rest with no deep contact.

    Parameters
    ----------
    design : HandDesign
        The planar hand (two fingers).
    centres : (m, 3) float, m
        Object centres in the hand frame.
    """

    def __init__(self, design: HandDesign, centres: np.ndarray):
        frames = finger_transforms(design)
        self.lengths = np.array([p.length for p in design.finger.phalanges])
        # object centres in each finger's frame, (x, z): (m, 2, 2)
        self.centres = np.stack([f.inverse().apply(centres)[:, [0, 2]] for f in frames], axis=1)
        # finger (x, z) -> hand (x, z); the fingers' planes are the hand's y = 0
        self._rotation = np.stack([f.rotation[np.ix_([0, 2], [0, 2])] for f in frames])
        self._origin = np.stack([f.translation[[0, 2]] for f in frames])
        # the plate's mid-plane in a finger frame (its top is z = -base_height)
        self._palm_mid = -design.palm.base_height - 0.5 * design.palm.thickness
        self._palm_radius = design.palm.radius
        self._base_tilt = design.palm.base_tilt  # rad: the phalanx angles start at -base_tilt

    def links(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Link directions and starts, (k, 2, nj, 2) finger (x, z), and angles (k, 2, nj) rad, at poses q (k, 2, nj)."""
        theta = np.cumsum(q, axis=2) - self._base_tilt
        direction = np.stack([np.sin(theta), np.cos(theta)], axis=-1)
        steps = direction * self.lengths[:, None]
        return direction, np.cumsum(steps, axis=2) - steps, theta

    def _side(self, q: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance of the object centre from each link's line, and whether it projects onto the link."""
        direction, start, _ = self.links(q)
        rel = self.centres[rows][:, :, None, :] - start
        side = direction[..., 0] * rel[..., 1] - direction[..., 1] * rel[..., 0]
        along = (direction * rel).sum(axis=-1) / self.lengths
        return side, (along >= 0.0) & (along <= 1.0)

    def crossed(self, before: np.ndarray, after: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """(k,) bool: some link swept across the object's centre between poses ``before`` and ``after`` (k, 2, nj).

        ``rows`` (k,) selects the simulations' centres.
        """
        s0, in0 = self._side(before, rows)
        s1, in1 = self._side(after, rows)
        return ((np.sign(s0) * np.sign(s1) < 0) & in0 & in1).any(axis=(1, 2))

    def through_palm(self, q: np.ndarray) -> np.ndarray:
        """(k,) bool: some phalanx's axis reaches below the palm plate's mid-plane, over the plate.

        ``q`` (k, 2, nj). Past the mid-plane the plate's contact pushes the
        phalanx out through its underside: the finger has tunnelled into the
        palm, whether or not a contact is still deep.
        """
        direction, start, _ = self.links(q)
        end = start + direction * self.lengths[:, None]
        low_end = np.where((start[..., 1] <= end[..., 1])[..., None], start, end)
        hand_x = np.einsum("fab,kfjb->kfja", self._rotation, low_end)[..., 0] + self._origin[:, 0][None, :, None]
        over_plate = np.abs(hand_x) <= self._palm_radius
        return ((low_end[..., 1] < self._palm_mid) & over_plate).any(axis=(1, 2))


def rest_overlaps(pm: PlanarModel, positions: np.ndarray) -> np.ndarray:
    """(n,) bool: the object at ``positions`` (n, 3) m overlaps a finger or the palm at rest.

    Deeper than :data:`REST_OVERLAP_DEPTH` (``mj_geomDistance``, every geom
    not of the object's body). Such a point is an infeasible start.
    """
    model = pm.model
    data = mujoco.MjData(model)
    data.qpos[:] = model.key("rest").qpos
    obj = model.geom("object_geom").id
    others = [g for g in range(model.ngeom) if model.geom_bodyid[g] != model.geom_bodyid[obj]]
    mocap = int(model.body_mocapid[model.body("object").id])
    out = np.zeros(len(positions), dtype=bool)
    for i, position in enumerate(positions):
        data.mocap_pos[mocap] = position
        mujoco.mj_kinematics(model, data)
        out[i] = any(mujoco.mj_geomDistance(model, data, g, obj, 0.0, None) < -REST_OVERLAP_DEPTH for g in others)
    return out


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
    model, tendon, cfg = pm.model, pm.tendon, settings
    cols = _Columns(pm)
    qcols = pm.joint_qpos.ravel()
    dofs = pm.joint_dof.ravel()
    chains = PlanarChains(pm.design, positions[rows])
    nj = pm.design.finger.n_joints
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
            before = qpos[ids][:, qcols]
            batch.step(ids)
            steps[ids] += 1
            deepest = _depth(sens[ids], cols)
            depth[ids] = np.maximum(depth[ids], deepest)
            speed = np.abs(qvel[ids][:, dofs]).max(axis=1)
            quiet[ids] = np.where(speed < cfg.velocity_tolerance, quiet[ids] + 1, 0)
            after = qpos[ids][:, qcols].reshape(-1, 2, nj)
            through = chains.crossed(before.reshape(-1, 2, nj), after, ids) | chains.through_palm(after)
            penetrated = (deepest > limit) | through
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
    infeasible = rest_overlaps(pm, positions)
    out.status[infeasible] = INFEASIBLE_START
    out.qpos[infeasible] = rest[infeasible][:, None, :]
    limit = settings.penetration_limit or penetration_limit(pm.design)
    todo = np.flatnonzero(~infeasible)
    size = settings.batch_size
    for start in range(0, len(todo), size):
        _settle_chunk(pm, positions, forces, settings, limit, out, todo[start : start + size])
    return out
