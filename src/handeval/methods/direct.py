"""Method 1, the direct test: a free object released at many start positions.

Each start is one simulation of a :class:`mujoco.batch.Batch`: the fingers at
their rest pose, the object at rest at its start, then the tendon tension
ramps linearly from 0 to the actuator force over ``ramp_time`` and holds, until
the object and the fingers are at rest (see :class:`SettleCriteria`), the
object has left the hand's reach, or ``max_time`` has passed.

Outcome of each start (:data:`OUTCOME_NAMES`):

- ``acquired``: at rest in the palm goal region (:class:`handeval.region.PalmGoal`,
  the same goal as method 3's region);
- ``held``: at rest in contact with a finger, away from the palm;
- ``ejected``: a finger touched it and it ended free of the fingers, away from
  the palm (or beyond the hand's reach);
- ``missed``: no finger ever touched it and it is not at the palm;
- ``failed``: infeasible start (the object overlaps a finger or the palm at
  rest), tunnelling, a MuJoCo warning, or no rest by ``max_time`` (creep or a
  limit cycle); ``reason`` says which and ``flags`` has the bits of
  :mod:`handeval.methods.motion`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from handeval.design.errors import DesignError
from handeval.design.types import HandDesign
from handeval.methods import motion
from handeval.methods.motion import SettleCriteria
from handeval.methods.freebody import FreeObjectModel, build_free_object_model
from handeval.region.goal import PalmGoal
from handeval.methods.medium import Medium, resolve_medium
from handeval.model.settings import EngineSettings

ACQUIRED, HELD, EJECTED, MISSED, FAILED = 0, 1, 2, 3, 4
OUTCOME_NAMES: dict[int, str] = {ACQUIRED: "acquired", HELD: "held", EJECTED: "ejected", MISSED: "missed", FAILED: "failed"}

#: An object at rest whose centre is at most this far above its seat (one radius above the palm)
#: touches the palm, m: contact penetrations and gaps at rest are well under a millimetre
#: (docs/methods.md), a grid spacing is 10 mm or more.
PALM_CONTACT_GAP = 2e-3

#: Default engine for the free-object methods: the design's stiff contacts at a 1 ms step.
DEFAULT_ENGINE = EngineSettings(timestep=0.001)
#: With friction, the notes' advice: a small step, elliptic cones and noslip iterations.
DEFAULT_FRICTION_ENGINE = EngineSettings(timestep=0.001, noslip_iterations=10, cone="elliptic")

#: The palm in the hand frame, for :class:`PalmGoal`.
PALM_CENTER = np.zeros(3)
PALM_NORMAL = np.array([0.0, 0.0, 1.0])

# A contact whose signed distance is below this at the start counts as overlapping, m.
START_OVERLAP = 1e-6


def default_engine(friction: float) -> EngineSettings:
    return DEFAULT_FRICTION_ENGINE if friction > 0 else DEFAULT_ENGINE


@dataclass(frozen=True)
class RunSettings:
    """Timing of a free-object run.

    Attributes
    ----------
    ramp_time : float
        Time for the tendon tension to rise from 0 to the actuator force, s.
    max_time : float
        Simulated time after which an unsettled start is given up, s.
    chunk_time : float
        Sampling interval of the monitor (positions, contacts, settling), s.
    criteria : SettleCriteria
    """

    ramp_time: float = 1.0
    max_time: float = 6.0
    chunk_time: float = 0.02
    criteria: motion.SettleCriteria = field(default_factory=motion.SettleCriteria)

    def __post_init__(self) -> None:
        for name in ("ramp_time", "max_time", "chunk_time"):
            if not getattr(self, name) > 0:
                raise DesignError(f"run.{name}", getattr(self, name), "a positive time in s")
        if self.max_time < self.ramp_time + self.criteria.window:
            raise DesignError("run.max_time", self.max_time, "at least ramp_time plus the settling window")


#: Method 1's quasi-static mode, with the ``"quasi-static"`` medium (strong viscous drag): the tension
#: ramps over 4 s instead of 1 s and a start is given 12 s to settle.
QUASI_STATIC_RUN = RunSettings(ramp_time=4.0, max_time=12.0)


@dataclass
class DirectTestResult:
    """What method 1 found, per start (hand frame, SI).

    Attributes
    ----------
    starts : (n, 3) float, m
    outcome : (n,) int8, codes of :data:`OUTCOME_NAMES`
    reason : (n,) str, why a start failed ("" otherwise)
    flags : (n,) int32, bits of :mod:`handeval.methods.motion`
    final_position : (n, 3) float, m
    final_time : (n,) float, s of simulated time when the start stopped
    finger_contact : (n, n_fingers) bool, at the end
    touched : (n,) bool, a finger touched the object at some time
    max_penetration : (n,) float, m, deepest object penetration seen (>= 0)
    object_radius : float, m
    friction : float
    medium : Medium
    design : HandDesign
    goal : PalmGoal
    """

    starts: np.ndarray
    outcome: np.ndarray
    reason: np.ndarray
    flags: np.ndarray
    final_position: np.ndarray
    final_time: np.ndarray
    finger_contact: np.ndarray
    touched: np.ndarray
    max_penetration: np.ndarray
    object_radius: float
    friction: float
    medium: Medium
    design: HandDesign
    goal: PalmGoal
    engine: EngineSettings
    run: RunSettings

    @property
    def acquired(self) -> np.ndarray:
        """(n,) bool."""
        return self.outcome == ACQUIRED

    @property
    def held_on_palm(self) -> np.ndarray:
        """(n,) bool: at rest on the palm, anywhere on it, with a finger pressing it there.

        The direct test's counterpart of the stable goal, which counts a rest
        wherever on the palm the hand holds the object, not only in the paper's
        disc around the palm centre: acquired or held, the object's centre at
        most :data:`PALM_CONTACT_GAP` above its seat (it touches the palm) and
        within the palm's radius of the palm axis, and a finger in contact at
        the end.
        """
        return held_on_palm(self.outcome, self.final_position, self.finger_contact, self.object_radius,
                            self.design.palm.radius)

    @property
    def valid(self) -> np.ndarray:
        """(n,) bool: starts that did not fail."""
        return self.outcome != FAILED

    def counts(self) -> dict[str, int]:
        return {name: int(np.sum(self.outcome == code)) for code, name in OUTCOME_NAMES.items()}

    def flag_counts(self) -> dict[str, int]:
        return {name: int(np.sum(self.flags & bit > 0)) for bit, name in motion.FLAG_NAMES.items()}

    def to_dataset(self):
        """This result as an ``xarray.Dataset`` (dims ``start``, ``axis``, ``finger``)."""
        import xarray as xr

        return xr.Dataset(
            {
                "starts": (("start", "axis"), self.starts),
                "outcome": ("start", self.outcome),
                "reason": ("start", self.reason.astype(str)),
                "flags": ("start", self.flags),
                "final_position": (("start", "axis"), self.final_position),
                "final_time": ("start", self.final_time),
                "finger_contact": (("start", "finger"), self.finger_contact),
                "touched": ("start", self.touched),
                "max_penetration": ("start", self.max_penetration),
            },
            coords={"axis": ["x", "y", "z"]},
            attrs={
                "object_radius": self.object_radius,
                "friction": self.friction,
                "medium": self.medium.name,
                "design_toml": self.design.to_toml(),
                "outcome_names": ",".join(OUTCOME_NAMES[k] for k in sorted(OUTCOME_NAMES)),
                "mujoco_version": mujoco.__version__,
            },
        )


def check_friction(friction: float) -> None:
    """Raise DesignError unless ``friction`` is a finite, non-negative Coulomb coefficient."""
    if not (math.isfinite(friction) and friction >= 0):
        raise DesignError("friction", friction, "a non-negative Coulomb coefficient")


def _check_starts(starts: np.ndarray) -> np.ndarray:
    starts = np.asarray(starts, dtype=float)
    if starts.ndim != 2 or starts.shape[1] != 3 or len(starts) == 0:
        raise DesignError("starts", getattr(starts, "shape", starts), "an (n, 3) array of start positions in m")
    if not np.all(np.isfinite(starts)):
        raise DesignError("starts", "non-finite values", "finite start positions in m")
    return starts


def held_on_palm(outcome: np.ndarray, final_position: np.ndarray, finger_contact: np.ndarray, object_radius: float,
                 palm_radius: float) -> np.ndarray:
    """(n,) bool: at rest on the palm, anywhere on it, with a finger in contact (:attr:`DirectTestResult.held_on_palm`).

    ``outcome`` (n,) codes, ``final_position`` (n, 3) m (hand frame), ``finger_contact`` (n, n_fingers) bool,
    ``object_radius`` and ``palm_radius`` m: the arrays of a result or of its saved dataset.
    """
    at_rest = (outcome == ACQUIRED) | (outcome == HELD)
    height = final_position[:, 2] - object_radius
    rho = np.hypot(final_position[:, 0], final_position[:, 1])
    return at_rest & (height <= PALM_CONTACT_GAP) & (rho <= palm_radius) & np.asarray(finger_contact).any(axis=1)


def release_offsets(n: int, distance: float, seed: int = 0) -> np.ndarray:
    """(n, 3) offsets, m: ``distance`` in the palm plane, in a direction per start drawn from ``default_rng(seed)``."""
    if distance == 0.0:
        return np.zeros((n, 3))
    angle = np.random.default_rng(seed).uniform(0.0, 2.0 * math.pi, n)
    return distance * np.column_stack([np.cos(angle), np.sin(angle), np.zeros(n)])


def start_overlaps(fm: FreeObjectModel, starts: np.ndarray) -> np.ndarray:
    """(n,) bool: the object at each start overlaps a finger or the palm at the rest pose."""
    model = fm.model
    data = mujoco.MjData(model)
    out = np.zeros(len(starts), dtype=bool)
    key = model.key("rest").id
    for i, start in enumerate(starts):
        mujoco.mj_resetDataKeyframe(model, data, key)
        data.qpos[fm.object_qpos] = [*start, 1.0, 0.0, 0.0, 0.0]
        mujoco.mj_forward(model, data)
        out[i] = fm.object_min_dist(data.sensordata) < -START_OVERLAP
    return out


def hand_reach(design: HandDesign, object_radius: float) -> float:
    """Distance from the palm centre beyond which no finger can touch the object, m."""
    spacing = max(p.spacing for p in design.fingers)
    return spacing + design.palm.base_height + design.finger.length + 2 * design.finger.phalanges[0].half_depth + object_radius


class Monitor:
    """Per-simulation bookkeeping over the chunks of a run."""

    def __init__(self, fm: FreeObjectModel, n: int, window_chunks: int):
        self.fm = fm
        self.window = window_chunks
        self.object_hist = np.zeros((n, window_chunks + 1, 3))
        self.joint_hist = np.zeros((n, window_chunks + 1, len(fm.finger_qpos)))
        self.samples = np.zeros(n, dtype=int)
        self.touched = np.zeros(n, dtype=bool)
        self.max_penetration = np.zeros(n)
        self.last_sensors = np.zeros((n, fm.model.nsensordata))

    def record(self, ids: np.ndarray, qpos: np.ndarray, sensordata: np.ndarray) -> None:
        """qpos (k, nq) at chunk end; sensordata (k, nstep, nsensor) over the chunk."""
        fm = self.fm
        self.object_hist[ids] = np.roll(self.object_hist[ids], -1, axis=1)
        self.joint_hist[ids] = np.roll(self.joint_hist[ids], -1, axis=1)
        self.object_hist[ids, -1] = qpos[:, fm.object_qpos][:, :3]
        self.joint_hist[ids, -1] = qpos[:, fm.finger_qpos]
        self.samples[ids] += 1
        self.touched[ids] |= fm.finger_contact(sensordata).any(axis=(1, 2))
        depth = -np.minimum(fm.object_min_dist(sensordata).min(axis=1), 0.0)
        self.max_penetration[ids] = np.maximum(self.max_penetration[ids], depth)
        self.last_sensors[ids] = sensordata[:, -1]

    def motion(self, ids: np.ndarray, duration: float, criteria: motion.SettleCriteria) -> motion.WindowMotion:
        return motion.window_motion(self.object_hist[ids], self.joint_hist[ids], duration, criteria)

    def unsettled_flags(self, ids: np.ndarray, duration: float, criteria: SettleCriteria) -> np.ndarray:
        """(len(ids),) int32 flags of simulations that stopped unsettled: step-capped, and creep or limit cycle."""
        moving = self.motion(ids, duration, criteria)
        out = np.full(len(ids), motion.FLAG_STEP_CAPPED, dtype=np.int32)
        out[moving.creep] |= motion.FLAG_CREEP
        out[moving.limit_cycle] |= motion.FLAG_LIMIT_CYCLE
        return out


def direct_test(
    design: HandDesign,
    *,
    object_radius: float,
    starts: np.ndarray,
    friction: float = 0.0,
    medium: "str | Medium" = "water",
    goal: PalmGoal | None = None,
    run: RunSettings | None = None,
    engine: EngineSettings | None = None,
    nthread: int = 1,
    quasi_static: bool = False,
    symmetry_break: float = 0.0,
    seed: int = 0,
) -> DirectTestResult:
    """Method 1: release a free sphere at each start and classify where it ends.

    Parameters
    ----------
    design : HandDesign
        The whole hand (independent transmission: every tendon ramps to the
        actuator force).
    object_radius : float
        m.
    starts : (n, 3) float
        Object centres at the start, hand frame, m.
    friction : float
        Coulomb coefficient of every contact (0: frictionless).
    medium : str or Medium
        A preset of :data:`handeval.methods.medium.MEDIA` ("water" default:
        neutrally buoyant with water's drag) or a :class:`Medium`.
    goal : PalmGoal or None
        Default ``PalmGoal(object_radius)``, the goal of method 3's acquisition
        region (:class:`handeval.region.PalmGoal`).
    run : RunSettings or None
    engine : EngineSettings or None
        Defaults to :data:`DEFAULT_ENGINE` (frictionless) or
        :data:`DEFAULT_FRICTION_ENGINE`.
    nthread : int
        Threads of the batch (results are bit-identical at any count).
    quasi_static : bool
        The quasi-static mode: the ``"quasi-static"`` medium (strong viscous
        drag) and :data:`QUASI_STATIC_RUN` (a slow ramp) unless ``medium`` or
        ``run`` are given otherwise. The object then moves along the force,
        as method 3's region assumes.
    symmetry_break : float
        m. Each start is released this far from where ``starts`` puts it, in the
        palm plane, in a direction drawn per start from ``numpy.random.default_rng(seed)``
        (deterministic). A real object is never exactly on a symmetry plane of
        the hand: without it, a frictionless sphere released on the palm axis of
        a symmetric hand can stay at an unstable seat because nothing breaks the
        symmetry. 0 (default): released exactly at ``starts``. The result's
        ``starts`` are the nominal ones.
    seed : int
        Seed of the directions of ``symmetry_break``.

    Returns
    -------
    DirectTestResult
    """
    from mujoco.batch import Batch

    starts = _check_starts(starts)
    check_friction(friction)
    if not object_radius > 0:
        raise DesignError("object_radius", object_radius, "a positive radius in m")
    if not (np.isfinite(symmetry_break) and 0.0 <= symmetry_break < object_radius):
        raise DesignError("symmetry_break", symmetry_break, "a distance in m, >= 0 and below the object radius")
    nominal = starts
    starts = starts + release_offsets(len(starts), symmetry_break, seed)
    if quasi_static:
        medium = "quasi-static" if medium == "water" else medium
        run = run or QUASI_STATIC_RUN
    medium = resolve_medium(medium)
    goal = goal or PalmGoal(object_radius)
    run = run or RunSettings()
    engine = engine or default_engine(friction)
    fm = build_free_object_model(design, object_radius=object_radius, medium=medium, friction=friction, engine=engine)
    model = fm.model
    n = len(starts)
    dt = model.opt.timestep
    chunk = max(1, round(run.chunk_time / dt))
    chunk_time = chunk * dt
    window_chunks = max(2, round(run.criteria.window / chunk_time))
    n_chunks = math.ceil(run.max_time / chunk_time)
    reach = hand_reach(fm.design, object_radius)
    tunnel = motion.tunnel_depth(object_radius, min(p.half_depth for p in fm.design.finger.phalanges), run.criteria)

    flags = np.zeros(n, dtype=np.int32)
    infeasible = start_overlaps(fm, starts) | (starts[:, 2] < object_radius)
    flags[infeasible] |= motion.FLAG_INFEASIBLE

    batch = Batch(model, n, nthread=nthread)
    batch.reset(keyframe=model.key("rest").id)
    qpos, ctrl = batch.bind("qpos"), batch.bind("ctrl")
    qpos[:, fm.object_qpos] = np.column_stack([starts, np.ones(n), np.zeros((n, 3))])
    monitor = Monitor(fm, n, window_chunks)
    done = infeasible.copy()
    final_time = np.zeros(n)
    settled = np.zeros(n, dtype=bool)
    beyond = np.zeros(n, dtype=bool)
    warned = np.zeros(n, dtype=bool)
    for k in range(n_chunks):
        ids = np.flatnonzero(~done)
        if len(ids) == 0:
            break
        t_end = (k + 1) * chunk_time
        ctrl[ids] = fm.tensions(min(1.0, (k * chunk_time) / run.ramp_time))
        try:
            out = batch.rollout(chunk, record=("sensordata",), ids=ids)
        except mujoco.batch.SimulationError as error:
            bad = np.asarray(error.ids)
            warned[bad] = True
            done[bad] = True
            final_time[bad] = t_end
            ids = np.setdiff1d(ids, bad)
            if len(ids) == 0:
                continue
            out = {"sensordata": np.zeros((len(ids), chunk, model.nsensordata))}
        sensors = out["sensordata"]
        warn_now = batch.warning[ids, :, 0].sum(axis=1) > 0
        q = qpos[ids]
        monitor.record(ids, q, sensors)
        final_time[ids] = t_end
        centre = q[:, fm.object_qpos][:, :3]
        nonfinite = ~np.all(np.isfinite(q), axis=1)
        warned[ids] |= warn_now | nonfinite
        far = (np.linalg.norm(centre, axis=1) > reach) | (centre[:, 2] < -object_radius - fm.design.palm.thickness)
        beyond[ids] |= far
        stop = warn_now | nonfinite | far
        if t_end >= run.ramp_time + run.criteria.window and monitor.samples[ids].min() > window_chunks:
            moving = monitor.motion(ids, window_chunks * chunk_time, run.criteria)
            settled[ids] = moving.settled
            stop |= moving.settled
        done[ids[stop]] = True

    # What was still running at max_time: creep or limit cycle.
    still = np.flatnonzero(~done)
    if len(still):
        flags[still] |= monitor.unsettled_flags(still, window_chunks * chunk_time, run.criteria)
    flags[warned] |= motion.FLAG_WARNING

    final = qpos[:, fm.object_qpos][:, :3].copy()
    final[infeasible] = nominal[infeasible]
    contact = fm.finger_contact(monitor.last_sensors)
    in_goal = goal.contains(final, PALM_CENTER, PALM_NORMAL) & ~beyond
    through_palm = (final[:, 2] < object_radius - tunnel) & (np.hypot(final[:, 0], final[:, 1]) < fm.design.palm.radius)
    tunnelled = (monitor.max_penetration > tunnel) | through_palm
    flags[tunnelled & ~infeasible] |= motion.FLAG_TUNNELLED
    flags[in_goal & ~contact.any(axis=1)] |= motion.FLAG_NO_FINGER_CONTACT

    outcome = np.full(n, FAILED, dtype=np.int8)
    reason = np.full(n, "", dtype=object)
    ok = ~infeasible & ~warned & ~tunnelled
    outcome[ok & beyond & monitor.touched] = EJECTED
    outcome[ok & beyond & ~monitor.touched] = MISSED
    at_rest = ok & ~beyond & settled
    outcome[at_rest & in_goal] = ACQUIRED
    away = at_rest & ~in_goal
    outcome[away & contact.any(axis=1)] = HELD
    outcome[away & ~contact.any(axis=1) & monitor.touched] = EJECTED
    outcome[away & ~contact.any(axis=1) & ~monitor.touched] = MISSED
    # Unsettled but clearly free of the hand: an object drifting away in the fluid.
    drifting = ok & ~beyond & ~settled & ~contact.any(axis=1) & ~in_goal
    outcome[drifting & monitor.touched] = EJECTED
    outcome[drifting & ~monitor.touched] = MISSED
    unsettled = ok & (outcome == FAILED)
    reason[infeasible] = "infeasible-start"
    reason[~infeasible & warned] = "simulation-warning"
    reason[~infeasible & ~warned & tunnelled] = "tunnelled"
    reason[unsettled & (flags & motion.FLAG_LIMIT_CYCLE > 0)] = "limit-cycle"
    reason[unsettled & (flags & motion.FLAG_CREEP > 0)] = "creep"
    return DirectTestResult(
        starts=nominal,
        outcome=outcome,
        reason=reason.astype(str),
        flags=flags,
        final_position=final,
        final_time=final_time,
        finger_contact=contact,
        touched=monitor.touched,
        max_penetration=monitor.max_penetration,
        object_radius=float(object_radius),
        friction=float(friction),
        medium=medium,
        design=fm.design,
        goal=goal,
        engine=engine,
        run=run,
    )
