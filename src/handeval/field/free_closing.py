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
_CALLS = 8  # traced calls measured together by the distance test (a centre decided early skips the later ones)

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


def _near_calls(centres: np.ndarray, segments: list, reach: np.ndarray) -> np.ndarray:
    """(n, calls) bool: some pose of each call (its segments, two (P, G, 3) arrays, m) brings a finger geom near each centre (n, 3).

    A centre is near a geom's segment when it lies within ``reach`` (G,) of
    it; only the centres in the box of the call's segments (grown by the
    largest reach) and in the box of that geom's segments (grown by its reach)
    are measured, every (centre, call) pair of them in one pass per geom.
    """
    n, calls = len(centres), len(segments)
    out = np.zeros((n, calls), dtype=bool)
    if not n or not calls:
        return out
    width, longest = segments[0][0].shape[1], max(len(s) for s, _ in segments)
    start, end = np.empty((calls, longest, width, 3)), np.empty((calls, longest, width, 3))
    for i, (a, b) in enumerate(segments):  # a call's last pose repeated up to the longest call's length
        start[i, : len(a)], start[i, len(a) :] = a, a[-1]
        end[i, : len(b)], end[i, len(b) :] = b, b[-1]
    low = np.minimum(start.min(axis=1), end.min(axis=1))  # (calls, G, 3)
    high = np.maximum(start.max(axis=1), end.max(axis=1))
    box = (low.min(axis=1) - reach.max(), high.max(axis=1) + reach.max())  # (calls, 3) each
    for lo in range(0, n, _BLOCK):  # memory stays flat in the number of points
        c = centres[lo : lo + _BLOCK, None, :]  # (m, 1, 3)
        block = out[lo : lo + _BLOCK]
        inside = ((c >= box[0]) & (c <= box[1])).all(axis=2)  # (m, calls)
        for g in range(width):
            pairs = np.nonzero(inside & ~block & ((c >= low[:, g] - reach[g]) & (c <= high[:, g] + reach[g])).all(axis=2))
            for first in range(0, len(pairs[0]), _BLOCK):  # (centre, call) pairs, (k, P) temporaries
                rows, at = pairs[0][first : first + _BLOCK], pairs[1][first : first + _BLOCK]
                cx, cy, cz = (c[rows, :, i] for i in range(3))  # (k, 1) each: by component, no size-3 reductions
                ax, ay, az = start[at, :, g, 0], start[at, :, g, 1], start[at, :, g, 2]  # (k, P)
                bx, by, bz = end[at, :, g, 0] - ax, end[at, :, g, 1] - ay, end[at, :, g, 2] - az
                length2 = np.maximum(bx * bx + by * by + bz * bz, 1e-300)
                rx, ry, rz = cx - ax, cy - ay, cz - az
                t = np.clip((rx * bx + ry * by + rz * bz) / length2, 0.0, 1.0)
                gx, gy, gz = rx - t * bx, ry - t * by, rz - t * bz
                block[rows, at] = (gx * gx + gy * gy + gz * gz < reach[g] ** 2).any(axis=1)
    return out


def _comes_near(near: np.ndarray, centres: np.ndarray, call: TracedCall, chains) -> np.ndarray:
    """(n,) bool: the call brings a finger geom near each centre (n, 3), or a link could sweep across it.

    ``near`` (n,) bool: the centres the call's poses bring a geom near (:func:`_near_calls`).
    """
    near = near.copy()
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
        for lo in range(0, len(order), _CALLS):  # a centre is decided by the first call in this order that comes near it
            calls = order[lo : lo + _CALLS]
            near = _near_calls(centres[undecided], [segments[i] for i in calls], reach)  # (u, len(calls))
            row = np.arange(len(undecided))  # each undecided centre's row of near
            for j, i in enumerate(calls):
                near_i = _comes_near(near[row, j], centres[undecided], trace[i], chains)
                out[undecided[near_i]] = i
                undecided, row = undecided[~near_i], row[~near_i]
                if not len(undecided):
                    break
            if not len(undecided):
                break
    return first, last
