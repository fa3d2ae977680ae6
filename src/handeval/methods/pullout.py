"""Method 2, the pull-out test: prescribed force, calculated position.

1. **Grasp.** The object starts at the lowest point of the palm axis where it
   clears the resting fingers, is pushed gently towards the palm
   (``seat_force``) while the tendons ramp to the actuator force, then the push
   is removed and everything settles. That state is the stable grasp at the
   palm, shared by every direction.
2. **Pull.** For each direction ``d`` (one batch simulation each) an external
   force ``F d`` on the object's centre (``xfrc_applied``) rises through
   geometrically spaced levels; at each level the simulation settles (see
   :class:`SettleCriteria`) and the mean position over the settling window is
   recorded: the force/displacement curve. The path is continued from level to
   level (quasi-static loading), never restarted.
3. **Release.** The object is released when it has moved more than
   ``release_distance`` (default: out of the hand's reach) and touches no finger.
   The force between the last level held and the first released is then
   bisected from the saved held state (``bisections`` times). The pull-out
   force is the largest force held; ``release_force`` the smallest released.

With friction the answer depends on the loading path; that is the physics of
friction, not an error. Creep, limit cycles and tunnelling are flagged per
direction (bits of :mod:`handeval.methods.motion`), never hidden.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from handeval.design.errors import DesignError
from handeval.design.types import HandDesign
from handeval.methods import motion
from handeval.methods.direct import PALM_CENTER, PALM_NORMAL, Monitor, check_friction, default_engine, hand_reach, start_overlaps
from handeval.methods.freebody import FreeObjectModel, build_free_object_model
from handeval.region.goal import PalmGoal
from handeval.methods.medium import Medium, resolve_medium
from handeval.model.settings import EngineSettings

# Direction status codes.
PULLED_OUT, NEVER_RELEASED, NO_GRASP, FAILED = 0, 1, 2, 3
PULL_STATUS_NAMES = {PULLED_OUT: "pulled-out", NEVER_RELEASED: "never-released", NO_GRASP: "no-grasp", FAILED: "failed"}


def hemisphere_directions(n: int) -> np.ndarray:
    """(n, 3) unit vectors spread evenly over the hemisphere z > 0 (a Fibonacci lattice).

    The first one is the closest to the palm normal; z = (i + 1/2) / n reversed so
    that direction 0 has the largest z.
    """
    if n < 1:
        raise DesignError("directions", n, "at least one direction")
    i = np.arange(n)
    z = 1.0 - (i + 0.5) / n
    phi = i * math.pi * (3.0 - math.sqrt(5.0))
    rho = np.sqrt(1.0 - z * z)
    return np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])


@dataclass(frozen=True)
class PullSettings:
    """The loading schedule of the pull-out test.

    Attributes
    ----------
    first_force : float
        The first force level, N.
    growth : float
        Ratio between successive levels (> 1).
    max_force : float
        Give up (``never-released``) above this force, N.
    bisections : int
        Halvings of the bracket [held, released] after the first release.
    level_time : float
        Most simulated time at one level before it counts as not settled, s.
    release_distance : float or None
        Displacement from the grasp beyond which an object that touches no
        finger counts as released, m; None: the hand's reach
        (:func:`handeval.methods.direct.hand_reach`), where no finger can touch it any more.
    seat_force : float
        Push towards the palm while the grasp forms, N.
    grasp_time : float
        Tendon ramp time of the grasp, s.
    grasp_settle_time : float
        Most simulated time for the grasp to settle after the ramp, s.
    chunk_time : float
        Monitor sampling interval, s.
    criteria : SettleCriteria
    """

    first_force: float = 0.1
    growth: float = 1.5
    max_force: float = 500.0
    bisections: int = 4
    level_time: float = 1.0
    release_distance: float | None = None
    seat_force: float = 1.0
    grasp_time: float = 1.0
    grasp_settle_time: float = 5.0
    chunk_time: float = 0.02
    criteria: motion.SettleCriteria = motion.SettleCriteria(window=0.1)

    def __post_init__(self) -> None:
        if not self.first_force > 0:
            raise DesignError("pull.first_force", self.first_force, "a positive force in N")
        if not self.growth > 1:
            raise DesignError("pull.growth", self.growth, "a ratio above 1")
        if not self.max_force > self.first_force:
            raise DesignError("pull.max_force", self.max_force, "a force above first_force")
        if self.bisections < 0:
            raise DesignError("pull.bisections", self.bisections, "a non-negative integer")

    def levels(self) -> np.ndarray:
        n = int(math.floor(math.log(self.max_force / self.first_force) / math.log(self.growth))) + 1
        return self.first_force * self.growth ** np.arange(n)


@dataclass
class PullOutResult:
    """What method 2 found, per direction (hand frame, SI).

    Attributes
    ----------
    directions : (m, 3) float, unit vectors
    pullout_force : (m,) float, N: the largest force held (NaN without a grasp)
    release_force : (m,) float, N: the smallest force that released it (inf if none did)
    status : (m,) int8, codes of :data:`PULL_STATUS_NAMES`
    flags : (m,) int32, bits of :mod:`handeval.methods.motion` (any level)
    curve_force : (m, k) float, N: force of each loading level (NaN past the end)
    curve_position : (m, k, 3) float, m: settled object centre at each level
    curve_displacement : (m, k) float, m: displacement from the grasp along the direction
    curve_flags : (m, k) int32
    grasp_position : (3,) float, m: object centre in the grasp
    grasp_contacts : (n_fingers,) bool
    object_radius, friction, medium, design
    """

    directions: np.ndarray
    pullout_force: np.ndarray
    release_force: np.ndarray
    status: np.ndarray
    flags: np.ndarray
    curve_force: np.ndarray
    curve_position: np.ndarray
    curve_displacement: np.ndarray
    curve_flags: np.ndarray
    grasp_position: np.ndarray
    grasp_contacts: np.ndarray
    object_radius: float
    friction: float
    medium: Medium
    design: HandDesign
    engine: EngineSettings
    pull: PullSettings

    def to_dataset(self):
        """An ``xarray.Dataset`` with dims ``direction``, ``level``, ``axis``."""
        import xarray as xr

        return xr.Dataset(
            {
                "directions": (("direction", "axis"), self.directions),
                "pullout_force": ("direction", self.pullout_force),
                "release_force": ("direction", self.release_force),
                "status": ("direction", self.status),
                "flags": ("direction", self.flags),
                "curve_force": (("direction", "level"), self.curve_force),
                "curve_position": (("direction", "level", "axis"), self.curve_position),
                "curve_displacement": (("direction", "level"), self.curve_displacement),
                "curve_flags": (("direction", "level"), self.curve_flags),
                "grasp_position": ("axis", self.grasp_position),
            },
            coords={"axis": ["x", "y", "z"]},
            attrs={
                "object_radius": self.object_radius,
                "friction": self.friction,
                "medium": self.medium.name,
                "design_toml": self.design.to_toml(),
                "mujoco_version": mujoco.__version__,
            },
        )

    def plot(self, path=None):
        """Force-displacement curves and the pull-out force per direction; a matplotlib Figure.

        Saved to ``path`` (PNG, SVG, ...) when given.
        """
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, (ax_curve, ax_dir) = plt.subplots(1, 2, figsize=(11, 4.5))
        colours = plt.cm.viridis(np.linspace(0, 1, len(self.directions)))
        for i, colour in enumerate(colours):
            ok = np.isfinite(self.curve_force[i])
            ax_curve.plot(self.curve_displacement[i, ok] * 1e3, self.curve_force[i, ok], ".-", color=colour, lw=1)
        ax_curve.set_xlabel("displacement along the pull direction (mm)")
        ax_curve.set_ylabel("applied force (N)")
        ax_curve.set_yscale("log")
        ax_curve.set_title(f"force-displacement, r = {self.object_radius * 1e3:g} mm, mu = {self.friction:g}")
        elevation = np.degrees(np.arcsin(np.clip(self.directions[:, 2], -1, 1)))
        azimuth = np.degrees(np.arctan2(self.directions[:, 1], self.directions[:, 0]))
        force = np.where(np.isfinite(self.pullout_force), self.pullout_force, np.nan)
        points = ax_dir.scatter(azimuth, elevation, c=force, cmap="viridis", s=60)
        ax_dir.set_xlabel("azimuth (deg)")
        ax_dir.set_ylabel("elevation above the palm (deg)")
        ax_dir.set_title("pull-out force per direction (N)")
        fig.colorbar(points, ax=ax_dir)
        fig.tight_layout()
        if path is not None:
            fig.savefig(path, dpi=120)
        return fig


def _lowest_clear_start(fm: FreeObjectModel, object_radius: float) -> np.ndarray | None:
    """The lowest object centre on the palm axis that clears the resting fingers, or None."""
    reach = hand_reach(fm.design, object_radius)
    heights = object_radius + 1e-4 + np.arange(0.0, reach, 1e-3)
    candidates = np.column_stack([np.zeros_like(heights), np.zeros_like(heights), heights])
    clear = ~start_overlaps(fm, candidates)
    if not clear.any():
        return None
    return candidates[int(np.argmax(clear))]


def _settle(batch, fm, ids, monitor, chunk, window_chunks, max_chunks, criteria, release, grasp_pos, reach):
    """Step ``ids`` until each settles, is released, or hits the cap. Returns per-id (settled, released, flags)."""
    n = len(ids)
    settled = np.zeros(n, dtype=bool)
    released = np.zeros(n, dtype=bool)
    flags = np.zeros(n, dtype=np.int32)
    active = np.ones(n, dtype=bool)
    qpos = batch.bind("qpos")
    monitor.samples[ids] = 0
    tunnel = motion.tunnel_depth(fm.object_radius, min(p.half_depth for p in fm.design.finger.phalanges), criteria)
    for _ in range(max_chunks):
        run = ids[active]
        if len(run) == 0:
            break
        try:
            out = batch.rollout(chunk, record=("sensordata",), ids=run)
        except mujoco.batch.SimulationError as error:
            bad = np.isin(ids, np.asarray(error.ids))
            flags[bad] |= motion.FLAG_WARNING
            active &= ~bad
            continue
        sensors = out["sensordata"]
        monitor.record(run, qpos[run], sensors)
        local = np.flatnonzero(active)
        centre = qpos[run][:, fm.object_qpos][:, :3]
        moved = np.linalg.norm(centre - grasp_pos, axis=1)
        free = ~fm.finger_contact(sensors[:, -1]).any(axis=1)
        gone = (moved > release) & free
        bad = ~np.all(np.isfinite(qpos[run]), axis=1) | (batch.warning[run, :, 0].sum(axis=1) > 0)
        deep = monitor.max_penetration[run] > tunnel
        flags[local[bad]] |= motion.FLAG_WARNING
        flags[local[deep]] |= motion.FLAG_TUNNELLED
        released[local[gone]] = True
        stop = gone | bad
        if monitor.samples[run].min() > window_chunks:
            moving = monitor.motion(run, window_chunks * chunk * fm.model.opt.timestep, criteria)
            settled[local] = moving.settled
            stop |= moving.settled
        active[local[stop]] = False
    still = np.flatnonzero(active)
    if len(still):
        flags[still] |= monitor.unsettled_flags(ids[still], window_chunks * chunk * fm.model.opt.timestep, criteria)
    return settled, released, flags


def pullout_test(
    design: HandDesign,
    *,
    object_radius: float,
    directions: "np.ndarray | int",
    friction: float = 0.0,
    medium: "str | Medium" = "water",
    pull: PullSettings | None = None,
    goal: PalmGoal | None = None,
    engine: EngineSettings | None = None,
    nthread: int = 1,
) -> PullOutResult:
    """Method 2: pull the grasped object out along each direction with a slowly rising force.

    Parameters
    ----------
    design : HandDesign
    object_radius : float
        m.
    directions : (m, 3) float or int
        Pull directions in the hand frame (normalised here), or a count for
        :func:`hemisphere_directions`.
    friction : float
        Coulomb coefficient of every contact.
    medium : str or Medium
        See :func:`handeval.direct_test`.
    pull : PullSettings or None
    goal : PalmGoal or None
        The grasp must settle in this goal region or touching the palm (else
        status ``no-grasp``).
    engine : EngineSettings or None
    nthread : int
        Batch threads (results are bit-identical at any count).
    """
    from mujoco.batch import Batch

    if isinstance(directions, (int, np.integer)):
        directions = hemisphere_directions(int(directions))
    directions = np.asarray(directions, dtype=float)
    if directions.ndim != 2 or directions.shape[1] != 3 or len(directions) == 0:
        raise DesignError("directions", directions.shape, "an (m, 3) array of directions or a count")
    norms = np.linalg.norm(directions, axis=1)
    if not np.all(norms > 0):
        raise DesignError("directions", "a zero vector", "non-zero direction vectors")
    directions = np.asarray(directions / norms[:, None])
    check_friction(friction)
    medium = resolve_medium(medium)
    pull = pull or PullSettings()
    goal = goal or PalmGoal(object_radius)
    engine = engine or default_engine(friction)
    fm = build_free_object_model(design, object_radius=object_radius, medium=medium, friction=friction, engine=engine)
    model = fm.model
    dt = model.opt.timestep
    chunk = max(1, round(pull.chunk_time / dt))
    chunk_time = chunk * dt
    window_chunks = max(2, round(pull.criteria.window / chunk_time))
    reach = hand_reach(fm.design, object_radius)
    release = reach if pull.release_distance is None else pull.release_distance
    m = len(directions)
    levels = pull.levels()
    k = len(levels) + pull.bisections

    def empty(status: int) -> PullOutResult:
        return PullOutResult(
            directions, np.full(m, np.nan), np.full(m, np.inf), np.full(m, status, np.int8), np.zeros(m, np.int32),
            np.full((m, k), np.nan), np.full((m, k, 3), np.nan), np.full((m, k), np.nan), np.zeros((m, k), np.int32),
            np.full(3, np.nan), np.zeros(fm.n_fingers, bool), float(object_radius), float(friction), medium,
            fm.design, engine, pull,
        )  # fmt: skip

    # 1. the grasp, in one simulation
    start = _lowest_clear_start(fm, object_radius)
    if start is None:
        return empty(NO_GRASP)
    grasp = Batch(model, 1, nthread=1)
    grasp.reset(keyframe=model.key("rest").id)
    grasp.bind("qpos")[0, fm.object_qpos] = [*start, 1.0, 0.0, 0.0, 0.0]
    xfrc, ctrl = grasp.bind("xfrc_applied"), grasp.bind("ctrl")
    grasp_monitor = Monitor(fm, 1, window_chunks)
    ramp_chunks = math.ceil(pull.grasp_time / chunk_time)
    for c in range(ramp_chunks):
        ctrl[0] = fm.tensions(min(1.0, c * chunk_time / pull.grasp_time))
        xfrc[0, fm.object_body, :3] = [0.0, 0.0, -pull.seat_force]
        out = grasp.rollout(chunk, record=("sensordata",))
        grasp_monitor.record(np.array([0]), grasp.bind("qpos")[:1], out["sensordata"])
    ctrl[0] = fm.tensions(1.0)
    xfrc[0] = 0.0
    ids0 = np.array([0])
    pos0 = grasp.bind("qpos")[0, fm.object_qpos][:3].copy()
    settled, _, grasp_flags = _settle(
        grasp, fm, ids0, grasp_monitor, chunk, window_chunks, math.ceil(pull.grasp_settle_time / chunk_time), pull.criteria, np.inf, pos0, reach
    )
    qpos_g = grasp.bind("qpos")[0].copy()
    grasp_pos = qpos_g[fm.object_qpos][:3].copy()
    contacts = fm.finger_contact(grasp_monitor.last_sensors[0])
    if not contacts.any():
        grasp_flags[0] |= motion.FLAG_NO_FINGER_CONTACT  # caged at the palm by the closed fingers
    at_palm = goal.contains(grasp_pos[None], PALM_CENTER, PALM_NORMAL)[0] or fm.palm_contact(grasp_monitor.last_sensors[0])
    if not at_palm or not settled[0]:
        result = empty(NO_GRASP)
        result.grasp_position, result.grasp_contacts = grasp_pos, contacts
        result.flags[:] = grasp_flags[0]
        return result

    # 2. pull, one simulation per direction, all from the grasp state
    batch = Batch(model, m, nthread=nthread)
    batch.state[:] = grasp.state[0]
    monitor = Monitor(fm, m, window_chunks)
    xfrc = batch.bind("xfrc_applied")
    max_chunks = max(window_chunks + 1, math.ceil(pull.level_time / chunk_time))
    curve_force = np.full((m, k), np.nan)
    curve_pos = np.full((m, k, 3), np.nan)
    curve_flags = np.zeros((m, k), np.int32)
    held = np.zeros(m)  # largest force held
    released_at = np.full(m, np.inf)
    flags = np.zeros(m, np.int32)
    failed = np.zeros(m, dtype=bool)
    saved = batch.state.copy()
    all_ids = np.arange(m)
    running = np.ones(m, dtype=bool)
    level_of = 0
    for force in levels:
        ids = all_ids[running]
        if len(ids) == 0:
            break
        xfrc[ids, fm.object_body, :3] = force * directions[ids]
        _, rel, fl = _settle(batch, fm, ids, monitor, chunk, window_chunks, max_chunks, pull.criteria, release, grasp_pos, reach)
        flags[ids] |= fl
        bad = (fl & (motion.FLAG_WARNING | motion.FLAG_TUNNELLED)) > 0
        failed[ids[bad]] = True
        keep = ~rel & ~bad
        curve_force[ids[keep], level_of] = force
        curve_pos[ids[keep], level_of] = monitor.object_hist[ids[keep], -window_chunks:].mean(axis=1)
        curve_flags[ids[keep], level_of] = fl[keep]
        held[ids[keep]] = force
        saved[ids[keep]] = batch.state[ids[keep]]
        released_at[ids[rel & ~bad]] = force
        running[ids[~keep]] = False
        level_of += 1
    never = running.copy()
    # 3. bisect [held, released] from the saved held state
    bisect = ~failed & np.isfinite(released_at)
    for b in range(pull.bisections):
        ids = all_ids[bisect]
        if len(ids) == 0:
            break
        batch.state[ids] = saved[ids]
        mid = np.where(held[ids] > 0, np.sqrt(held[ids] * released_at[ids]), 0.5 * released_at[ids])
        xfrc[ids, fm.object_body, :3] = mid[:, None] * directions[ids]
        _, rel, fl = _settle(batch, fm, ids, monitor, chunk, window_chunks, max_chunks, pull.criteria, release, grasp_pos, reach)
        column = len(levels) + b
        flags[ids] |= fl
        ok = ~rel
        curve_force[ids[ok], column] = mid[ok]
        curve_pos[ids[ok], column] = monitor.object_hist[ids[ok], -window_chunks:].mean(axis=1)
        curve_flags[ids[ok], column] = fl[ok]
        held[ids[ok]] = mid[ok]
        saved[ids[ok]] = batch.state[ids[ok]]
        released_at[ids[rel]] = mid[rel]
    # Sort each curve by force so the bisection points fall in place.
    order = np.argsort(np.where(np.isfinite(curve_force), curve_force, np.inf), axis=1)
    curve_force = np.take_along_axis(curve_force, order, axis=1)
    curve_pos = np.take_along_axis(curve_pos, order[:, :, None], axis=1)
    curve_flags = np.take_along_axis(curve_flags, order, axis=1)
    displacement = np.einsum("mkd,md->mk", curve_pos - grasp_pos, directions)
    status = np.full(m, PULLED_OUT, np.int8)
    status[never] = NEVER_RELEASED
    status[failed] = FAILED
    pullout = np.where(failed, np.nan, held)
    return PullOutResult(
        directions=directions,
        pullout_force=pullout,
        release_force=np.where(failed, np.nan, released_at),
        status=status,
        flags=flags,
        curve_force=curve_force,
        curve_position=curve_pos,
        curve_displacement=displacement,
        curve_flags=curve_flags,
        grasp_position=grasp_pos,
        grasp_contacts=contacts,
        object_radius=float(object_radius),
        friction=float(friction),
        medium=medium,
        design=fm.design,
        engine=engine,
        pull=pull,
    )
