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

The parts, one module each: :mod:`~handeval.field.scheduler` (one batch of
slots runs every first run, release check and rerun; a slot whose simulation
ends takes the next), :mod:`~handeval.field.free_closing` (the finger's free
closing, simulated once and shared until the finger nears each object),
:mod:`~handeval.field.extrapolation` (Aitken jumps of the damped creep),
:mod:`~handeval.field.link_chains` (the pass-through check),
:mod:`~handeval.field.sensors`, :mod:`~handeval.field.settle_settings` and
:mod:`~handeval.field.settle_result`.

A model for this engine carries four sensors, added by
:func:`add_field_sensors` before it is compiled:

- ``field_net``: contact sensor on ``object_geom``, ``reduce="netforce"``, data
  ``found force torque pos`` (the net force on the object, world frame).
- ``field_object_depth``: contact sensor on ``object_geom``,
  ``reduce="mindist"``, data ``found dist`` (the deepest object contact).
- ``field_palm_depth``: the same on the ``palm`` geom (finger in the palm).
- ``field_contact_depth``: the same on every contact (no geom named: finger-finger
  contacts too, which the two above do not see).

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
step (``max_depth``); a level is not settled while its window holds an object or
palm contact deeper than :attr:`SettleSettings.penetration_limit`, a
finger-finger contact deeper than
:data:`~handeval.field.scheduler.INTERLOCK_LIMITS` times it at the window's
last step, or a joint beyond its range by more
than :data:`~handeval.field.scheduler.LIMIT_EXCESS_TOLERANCE`, and one still
like that at the step cap is flagged: the stiff contact (or limit) did not
hold. Two fingers locked inside each other press the object with kilonewtons
through a shallow object contact, and so does the object pressing a finger
that an impact threw through it into its joint limits (docs/field-format.md). (2) Pass-through: at every step,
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
import os
from typing import Callable

import mujoco
import numpy as np

from handeval.design.errors import DesignError
from handeval.field.scheduler import Scheduler, free_closing_entry, shares_free_closing
from handeval.field.sensors import NET_SENSOR as NET_SENSOR
from handeval.field.sensors import OBJECT_DEPTH_SENSOR as OBJECT_DEPTH_SENSOR
from handeval.field.sensors import OBJECT_GEOM as OBJECT_GEOM
from handeval.field.sensors import PALM_DEPTH_SENSOR as PALM_DEPTH_SENSOR
from handeval.field.sensors import PALM_GEOM as PALM_GEOM
from handeval.field.sensors import add_field_sensors as add_field_sensors
from handeval.field.settle_result import CONVERGED as CONVERGED
from handeval.field.settle_result import INFEASIBLE_START as INFEASIBLE_START
from handeval.field.settle_result import NO_CONTACT as NO_CONTACT
from handeval.field.settle_result import PENETRATED as PENETRATED
from handeval.field.settle_result import STATUS_NAMES as STATUS_NAMES
from handeval.field.settle_result import STEP_CAPPED as STEP_CAPPED
from handeval.field.settle_result import SettleResult as SettleResult
from handeval.field.settle_settings import SettleSettings as SettleSettings

# Overlap deeper than this at the start pose makes a point infeasible, m.
START_OVERLAP_DEPTH = 1e-6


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


def start_overlaps(
    model: mujoco.MjModel, positions: np.ndarray, qpos0: np.ndarray, depth: "float | np.ndarray" = START_OVERLAP_DEPTH
) -> np.ndarray:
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
        ``depth`` (m, one for all or (n,) one per point; default :data:`START_OVERLAP_DEPTH`).
    """
    data = mujoco.MjData(model)
    obj = model.geom(OBJECT_GEOM).id
    others = [g for g in range(model.ngeom) if g != obj and model.geom_bodyid[g] != model.geom_bodyid[obj]]
    mocap = model.body_mocapid[model.body("object").id]
    out = np.zeros(len(positions), dtype=bool)
    limits = np.broadcast_to(np.asarray(depth, dtype=float), (len(positions),))
    for i, (position, qpos) in enumerate(zip(positions, qpos0)):
        data.qpos[:] = qpos
        data.mocap_pos[mocap] = position
        mujoco.mj_kinematics(model, data)
        for g in others:
            if mujoco.mj_geomDistance(model, data, g, obj, 0.0, None) < -limits[i]:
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


def settle_levels(
    model: mujoco.MjModel,
    positions: np.ndarray,
    tensions: np.ndarray,
    settings: SettleSettings | None = None,
    *,
    initial_qpos: np.ndarray | None = None,
    progress: Callable[[int], None] | None = None,
    start_overlap_depth: "float | np.ndarray" = START_OVERLAP_DEPTH,
    start_level: np.ndarray | None = None,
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
    start_overlap_depth : float or (n,) float
        A start pose whose object overlap is deeper than this is infeasible, m
        (a caller continuing from settled poses in contact passes the penetration limit).
    start_level : (n,) int or None
        The first level simulated at each point (default 0): a point with
        ``start_level`` L > 0 starts at level L from its ``initial_qpos`` (the
        settled pose of level L - 1, found by the caller), exactly as
        ``settle_levels`` of that point alone with the levels ``tensions[L:]``
        would run it; its levels before L are left empty (zeros) for the
        caller (an infeasible start flags every level). Only the points that
        start at level 0 share a free closing.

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
    infeasible = start_overlaps(model, positions, qpos0, start_overlap_depth)
    result.status[infeasible] = INFEASIBLE_START
    result.qpos[infeasible] = qpos0[infeasible][:, None, :]
    result.timestep[:] = model.opt.timestep
    first = np.zeros(n, dtype=int) if start_level is None else np.asarray(start_level, dtype=int).reshape(n)
    if ((first < 0) | (first >= n_levels)).any():
        raise DesignError("start_level", "out of range", f"levels 0 to {n_levels - 1}")
    todo = np.flatnonzero(~infeasible)
    if progress is not None and infeasible.any():
        progress(int(infeasible.sum()))
    if len(todo) == 0:
        return result
    runner = Scheduler(model, positions, tensions, qpos0, settings, limit, result, progress, start_level=first)
    entry, simulated, main = None, 0, todo
    sharing, later = todo[first[todo] == 0], todo[first[todo] > 0]
    if settings.share_free_closing and shares_free_closing(tensions[sharing], qpos0[sharing]):
        entry, simulated = free_closing_entry(model, positions, tensions, qpos0, settings, limit, result, sharing)
        never = sharing[entry.level[sharing] >= n_levels]
        main = np.concatenate([sharing[entry.level[sharing] < n_levels], later])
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
