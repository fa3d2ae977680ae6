"""The free closing trajectory that the simulations of a field share until the finger nears the object.

Every simulation of a field starts from the same pose under the same tension
ramp; only the object's position differs. Until a finger geom touches the
object, the object plays no part in the dynamics (it has no contact, and the
engine's sensors read zero for it), so each simulation's trajectory is bit for
bit the trajectory of a finger closing with no object at all. The engine runs
that free trajectory once, records the full MuJoCo state (mjSTATE_INTEGRATION)
at the start of each of its batch calls, and starts each point's simulation at
the first call in which its trajectory could differ: the first call in which
some pose the engine evaluates (a step's pose, or a pose an extrapolation jump
tries) brings a finger geom's bounding capsule within :data:`CLEARANCE` of the
object, or in which a link could sweep across the object's centre. A point
that never gets that close takes the free trajectory's results for every level
(no contact) without being simulated. The bound is conservative, so a point
enters its own simulation early rather than late, and the results are
identical to simulating every point from rest (tests/field/test_free_closing.py).

A finger that lets go of its object later closes freely too: when it settles a
level without contact within :data:`REJOIN_TOLERANCE` of the free closing's
settled pose (the free finger has one equilibrium per tension), at a level
after the free closing last came near the object, it takes the free closing's
results for its remaining levels (no contact, zero force, the free closing's
poses, which differ from its own by less than the tolerance).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
from mujoco import batch as mjbatch

# Extra gap between a finger geom's bounding capsule and the object below which a
# point runs its own simulation, m. Any positive value keeps the results exact
# (MuJoCo makes a contact only below the geoms' margins); a larger one enters more
# points early, which costs steps and nothing else.
CLEARANCE = 1e-3

# A simulation that let go of its object and settled a level within this of the
# free closing's pose there (every joint, rad) takes the free closing's later levels,
# provided the free closing never comes near its object after that level. Both poses
# are settled to the engine's speed tolerance (~3e-4 rad apart at most on the paper
# finger); 1e-3 rad moves no finger point by more than ~0.13 mm, well inside CLEARANCE.
REJOIN_TOLERANCE = 1e-3

_BLOCK = 1024  # object centres per block of the distance test (bounds its temporaries)

# Where the free trajectory's object is held: far from any finger, m.
FAR_AWAY = np.array([1e3, 1e3, 1e3])



@dataclass
class TracedCall:
    """One batch call of the free trajectory.

    Attributes
    ----------
    level : int
        The level the call belongs to.
    steps : int
        Steps the level had taken before the call.
    depth : float
        Deepest palm contact of the level before the call, m.
    state : (nstate,) float64
        The simulation's mjSTATE_INTEGRATION row before the call.
    before : (nq,) float64
        The pose before the call, rad.
    poses : (k, nq) float64
        The pose after each step of the call, rad.
    jumps : list of (nq,) float64
        The poses an extrapolation jump tried after the call, rad.
    """

    level: int
    steps: int
    depth: float
    state: np.ndarray
    before: np.ndarray
    poses: np.ndarray
    jumps: list = field(default_factory=list)


@dataclass(frozen=True)
class Capsules:
    """Bounding capsules of the geoms that can touch the object.

    Each capsule is the geom's local z axis segment of half-length
    ``half_length`` (m), swollen by ``radius`` (m); a box is bounded by the
    circle through its cross-section's corners, any other shape by its
    bounding sphere.
    """

    geoms: np.ndarray
    radius: np.ndarray
    half_length: np.ndarray


def object_capsules(model: mujoco.MjModel, object_geom: int) -> Capsules:
    """The bounding capsules of every geom that can collide with ``object_geom``."""
    obj_body = model.geom_bodyid[object_geom]
    geoms, radius, half = [], [], []
    paired = {int(g) for a, b in zip(model.pair_geom1, model.pair_geom2) for g in (a, b) if object_geom in (a, b)}
    for g in range(model.ngeom):
        if g == object_geom or model.geom_bodyid[g] == obj_body:
            continue
        filtered = (model.geom_contype[g] & model.geom_conaffinity[object_geom]) or (
            model.geom_contype[object_geom] & model.geom_conaffinity[g]
        )
        if not filtered and g not in paired:
            continue
        size = model.geom_size[g]
        kind = model.geom_type[g]
        if kind in (mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_CAPSULE):
            r, h = size[0], size[1]
        elif kind == mujoco.mjtGeom.mjGEOM_BOX:
            r, h = np.hypot(size[0], size[1]), size[2]
        elif kind == mujoco.mjtGeom.mjGEOM_PLANE:
            raise ValueError("a plane that can touch the object: every position would touch it")
        else:
            r, h = model.geom_rbound[g], 0.0
        geoms.append(g)
        radius.append(r + model.geom_margin[g] + model.geom_margin[object_geom])
        half.append(h)
    return Capsules(np.array(geoms, dtype=int), np.array(radius), np.array(half))


def _segments(model: mujoco.MjModel, capsules: Capsules, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Capsule segment ends for each pose (P, nq) rad: two (P, G, 3) arrays, m."""
    batch = mjbatch.Batch(model, nsim=len(poses), nthread=1)
    xpos, xmat = batch.bind("geom_xpos"), batch.bind("geom_xmat")  # bound before the call that computes them
    batch.bind("qpos")[:] = poses
    batch.forward(stage=mujoco.mjtStage.mjSTAGE_POS)
    centre = xpos[:, capsules.geoms]
    axis = xmat[:, capsules.geoms].reshape(len(poses), -1, 3, 3)[:, :, :, 2] * capsules.half_length[None, :, None]
    return centre - axis, centre + axis


def _near(centres: np.ndarray, start: np.ndarray, end: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """(n,) bool: a centre lies within ``reach`` (G,) of a segment (P, G) of some pose."""
    out = np.zeros(len(centres), dtype=bool)
    for g in range(start.shape[1]):
        # only centres in the box of this geom's segments, grown by its reach, can be near them
        ends = np.concatenate([start[:, g], end[:, g]])
        low, high = ends.min(axis=0) - reach[g], ends.max(axis=0) + reach[g]
        rows = np.flatnonzero(((centres >= low) & (centres <= high)).all(axis=1) & ~out)
        if not len(rows):
            continue
        cx, cy, cz = (centres[rows, i : i + 1] for i in range(3))  # (m, 1) each: by component, no size-3 reductions
        ax, ay, az = start[:, g, 0], start[:, g, 1], start[:, g, 2]  # (P,)
        bx, by, bz = end[:, g, 0] - ax, end[:, g, 1] - ay, end[:, g, 2] - az
        length2 = np.maximum(bx * bx + by * by + bz * bz, 1e-300)
        rx, ry, rz = cx - ax, cy - ay, cz - az  # (m, P)
        t = np.clip((rx * bx + ry * by + rz * bz) / length2, 0.0, 1.0)
        gx, gy, gz = rx - t * bx, ry - t * by, rz - t * bz
        out[rows] = (gx * gx + gy * gy + gz * gz < reach[g] ** 2).any(axis=1)
    return out


def _comes_near(segments, reach, centres, call: TracedCall, chains) -> np.ndarray:
    """(n,) bool: the call brings a finger geom near each centre (n, 3), or a link could sweep across it.

    ``segments``: the call's capsule segment ends (two (P, G, 3) arrays, m).
    """
    start, end = segments
    ends = np.concatenate([start, end]).reshape(-1, 3)
    box = (ends.min(axis=0) - reach.max(), ends.max(axis=0) + reach.max())
    inside = np.flatnonzero(((centres >= box[0]) & (centres <= box[1])).all(axis=1))  # the rest are far
    near = np.zeros(len(centres), dtype=bool)
    for lo in range(0, len(inside), _BLOCK):  # memory stays flat in the number of points
        block = inside[lo : lo + _BLOCK]
        near[block] = _near(centres[block], start, end, reach)
    sweeps = []  # (pose before, poses after): the call's steps, and each jump it tried
    if chains.may_sweep(call.before[None], call.poses[None])[0]:
        sweeps.append((call.before, call.poses))
    last = call.poses[-1]
    sweeps += [(last, target[None]) for target in call.jumps if chains.may_cross((target - last)[None])[0]]
    for before, after in sweeps:
        rest = np.flatnonzero(~near)
        for lo in range(0, len(rest), _BLOCK):  # the pass-through check, in blocks too
            block = rest[lo : lo + _BLOCK]
            m = len(block)
            near[block[chains.crossed(
                centres[block], np.broadcast_to(before, (m, len(before))), np.broadcast_to(after, (m, *after.shape))
            )]] = True
    return near


def divergent_calls(
    model: mujoco.MjModel,
    centres: np.ndarray,
    object_radius: float,
    trace: list[TracedCall],
    chains,
    object_geom: int,
) -> tuple[np.ndarray, np.ndarray]:
    """For each object centre (n, 3) m, the first and the last traced call that comes near it.

    Returns two (n,) int arrays; ``len(trace)`` (first) and -1 (last) for a
    centre the free trajectory never comes near. A point's simulation must
    run itself from its first such call; after its last, the free closing
    never comes near it again. ``chains`` is the engine's link-chain model
    (its ``crossed`` pass-through check).
    """
    n = len(centres)
    first = np.full(n, len(trace), dtype=int)
    last = np.full(n, -1, dtype=int)
    if not trace:
        return first, last
    capsules = object_capsules(model, object_geom)
    reach = capsules.radius + object_radius + CLEARANCE
    blocks = [np.concatenate([call.before[None], call.poses] + [j[None] for j in call.jumps]) for call in trace]
    start, end = _segments(model, capsules, np.concatenate(blocks))  # every pose in one batch call
    bounds = np.cumsum([0] + [len(b) for b in blocks])
    segments = [(start[a:b], end[a:b]) for a, b in zip(bounds[:-1], bounds[1:])]
    for out, order in ((first, range(len(trace))), (last, range(len(trace) - 1, -1, -1))):
        # the last near call exists only where a first one does (at or after it)
        undecided = np.arange(n) if out is first else np.flatnonzero(first < len(trace))
        for i in order:  # a centre is decided by the first call in this order that comes near it
            near = _comes_near(segments[i], reach, centres[undecided], trace[i], chains)
            out[undecided[near]] = i
            undecided = undecided[~near]
            if not len(undecided):
                break
    return first, last
