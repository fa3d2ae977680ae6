"""The whole-hand field: every finger settled alone by the finger engine, the hand simulated whole where fingers meet.

With a fixed object and an independent transmission the fingers of a hand
interact only through finger-finger contact (the object does not move, the
palm is static, each tendon pulls one finger). Where no two fingers touch, the
hand's equilibrium at each tendon level is each finger's own equilibrium, so
the engine does not step the hand model there: each hand point is mapped into
every finger's frame and all ``n_fingers x n`` finger simulations run in one
call of :func:`~handeval.field.engine.settle_levels` on the single-finger
model (its batch scheduler, shared free closing and extrapolation; each
distinct point once, mirror images included: :func:`settle_mirrored`), and the
finger forces are rotated into the hand frame and added. Where the fingers
meet, the point is simulated whole, on the hand model, whose finger-finger
contacts MuJoCo resolves (the same engine, ``settle_levels`` on the hand).

Where the fingers meet
----------------------
For each hand point, the fingers that touch the object at some level (in
their own simulations) are the *holding* fingers; the others close freely.
Free fingers that would touch each other jam together (a wide layout closing
on its centre): their joint poses are then those of their group's own free
closing, simulated once per group on a hand model of just those fingers with
no object (the group's force on the object is zero). A point is decomposed
(``coupled = 0``) when, at every level, every finger's settled geoms (their
bounding capsules, :func:`~handeval.field.free_closing.object_capsules`) keep
:data:`FINGER_CLEARANCE` from every other finger's, and the free fingers'
from the object; otherwise it is simulated whole (``coupled = 1``). The
capsules are a first, vectorised pass; the poses they flag are checked on the
hand model's own geoms (:class:`_ExactGap`). The check is made on the settled
poses of every level, i.e. on the quasi-static path the engine samples: an
equilibrium in which no two fingers touch needs no finger-finger force, so it
is an equilibrium of the whole hand too. A point whose fingers first meet at
level L >= 1, every level before settled, continues on the hand model from the
decomposed equilibrium of level L - 1 (the whole hand's); the others are
simulated whole from rest. The test
``tests/field/test_hand.py`` checks both halves: on a hand whose fingers never
meet, the decomposed field equals ``handeval.superpose`` of the finger field
within 1e-9; on a hand whose fingers meet, the coupled points are simulated
on the hand model (never NaN, bit-identical serial and parallel), and at every
decomposed point MuJoCo finds no finger-finger contact at any level's pose.

A layout that is its own mirror image (the fingers renumbered,
:mod:`~handeval.field.hand_mirror`) simulates one point of each mirror pair
simulated whole from the same start, and mirrors its levels onto the other
(``settle_hand(mirror_whole=False)`` simulates both).

Memory stays flat in the number of points: hand points are processed in
chunks of :data:`CHUNK_POINTS`.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Callable

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from handeval.design.layout import finger_transforms
from handeval.design.types import HandDesign
from handeval.field.capsule_distance import capsules_within
from handeval.field.engine import START_OVERLAP_DEPTH, SettleSettings, default_penetration_limit, settle_levels, start_overlaps
from handeval.field.free_closing import FAR_AWAY, object_capsules
from handeval.field.hand_mirror import hand_mirror_permutation, mirror_qpos_index, mirror_rows, mirror_wrench
from handeval.field.sensors import OBJECT_GEOM
from handeval.field.settle_result import CONVERGED, INFEASIBLE_START, NO_CONTACT, PENETRATED, STEP_CAPPED, SettleResult
from handeval.field.statics_engine import MUJOCO, STATICS

# Settled geoms of two different fingers (bounding capsules, margins included) closer than this
# count as meeting, and so do a free finger's and the object, m. Any positive value keeps the
# decomposition's premise (no finger-finger contact force) with room for the settle tolerance
# (poses within ~3e-4 rad of the equilibrium move no finger point by 0.05 mm).
FINGER_CLEARANCE = 1e-3

# Finger points (after the mirroring) closer than this in every coordinate share one simulation, m:
# a grid's mirror images differ by a few ulps (1e-17 m), far below anything the field resolves.
MERGE_DISTANCE = 1e-12

# How the hand models settle the points simulated whole, beyond the caller's settings. Where fingers
# meet, a level that does not settle is mostly the jam's limit cycle of finger-finger contacts (the
# three free fingers at the palm centre at 5 N and at 30 N, nothing touching the object), which a
# smaller step does not settle either: a level capped while nothing touches the object is kept
# (step-capped, zero force; the next level goes on from its pose) instead of rerun, and so are the
# shared free closing's caps when a point rejoins it; a level still moving after 20 calls (200 steps)
# with nothing touching the object is capped then (the free levels that settle take 40 steps at the
# median, 110 at the 90th percentile, counted from the last touch); a rerun is at half the step, not a
# quarter. Measured on the 169 points of bench/hand_field.py simulated whole from rest (2026-12-19):
# 257,560 -> 115,120 steps, against the reference setting (time step / 2, cap x 2; 60 points)
# median 8.8e-4 instead of 1.3e-3, p95 0.53 in both, 3 contact / no-contact disagreements instead of
# 10; 42 more of the 1,352 point-levels step-capped (contactless levels the quarter step had settled).
# A level whose state repeats (a limit cycle, handeval.field.cycles) skips to its last call: measured
# on the same bench (2026-12-20, 178 points simulated whole after the mirroring), 107,780 -> 95,710 hand
# steps, forces within 6e-10 relative of running every call, statuses and contacts identical.
# Frictionless designs only: a frictional hand keeps the caller's settings.
HAND_SETTINGS = {"rerun_contactless_caps": False, "contactless_cap_calls": 20, "retry_timestep_factor": 0.5, "cycle_calls": 32}

# Of HAND_SETTINGS, what the free groups' closings take (the rest are the caller's). The three free fingers'
# jam at the palm centre (group (0, 1, 2) of bench/hand_field.py) caps level 0 at 10 ms and again at the
# quarter step in a limit cycle of finger-finger contacts; the cycle skip ends each cap in fewer calls
# (3,330 -> 2,190 steps, 333 -> 219 batch calls of one simulation; 2026-12-20). The poses it restores repeat
# the cycle's to 1e-10 rad (the jammed points' poses move by that much), every other value of the bench's
# field is bit-identical. The other settings would move the jam itself (its level 0 kept at 10 ms: levels 1-4
# settle 0.1-0.2 rad elsewhere, level 5 capped), where the jammed points take that closing's statuses.
GROUP_SETTINGS = ("cycle_calls",)

# Hand points per chunk: bounds the memory of the finger simulations and distance tests.
CHUNK_POINTS = 4096

_FORWARD_SLOTS = 1024  # simulations of the batch that computes the finger geoms' poses

# Worst status first: a level's status is the worst of its fingers'.
_STATUS_ORDER = (PENETRATED, STEP_CAPPED, CONVERGED, NO_CONTACT)


@dataclass
class HandSettleResult:
    """A :class:`SettleResult` of the hand model's layout, and how each point was computed.

    ``result`` has the hand model's joints (qpos (n, n_levels, nq_hand)), forces
    in the hand frame; ``coupled`` (n,) bool: simulated whole on the hand model
    (fingers meet), ``coupled_level`` (n,) int: the first level at which they
    meet (-1: never); ``free_group`` (n,) int: bit i set where finger i closes
    freely jammed with the others set (their group's own free closing; 0: none); ``finger_steps`` and ``hand_steps``: the steps simulated on the
    single-finger model and on hand models (whole-hand points and free groups);
    ``warm_started`` (n,) bool: simulated whole from the level the fingers meet
    at, continuing from the decomposed equilibrium of the level before;
    ``finger_points``: the finger simulations run (distinct points after the
    mirroring, of ``n_fingers x n``); ``finger_engine``: what settled the
    fingers alone (``"statics"``: the exact-statics engine, whose
    ``finger_steps`` are 0; ``"mujoco"``); ``finger_seconds``: the wall time of
    those finger solves, s; ``mirrored`` (n,) bool: simulated whole as the
    mirror image of another point (:func:`settle_hand`'s ``mirror_whole``).
    """

    result: SettleResult
    coupled: np.ndarray
    coupled_level: np.ndarray
    free_group: np.ndarray
    finger_steps: int = 0
    hand_steps: int = 0
    groups: dict = field(default_factory=dict)
    warm_started: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    finger_points: int = 0
    finger_engine: str = MUJOCO
    finger_seconds: float = 0.0
    mirrored: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))


@dataclass
class _Mirrored(SettleResult):
    """A :class:`SettleResult` of :func:`settle_mirrored`, and how many distinct points it simulated."""

    distinct: int = 0


def mirror_symmetric(model: mujoco.MjModel) -> bool:
    """Whether a single-finger model is its own mirror image in its x-z plane (y -> -y), exactly.

    True when every body, geom and site lies in the plane (y = 0) and turns only
    about y, every joint turns about y (or slides in the plane), and gravity lies in the plane.
    """
    def in_plane_rotation(quat: np.ndarray) -> bool:  # (k, 4) w, x, y, z: a rotation about y has x = z = 0
        return bool((quat[:, 1] == 0).all() and (quat[:, 3] == 0).all())

    return bool(
        (model.body_pos[:, 1] == 0).all()
        and (model.body_ipos[:, 1] == 0).all()
        and in_plane_rotation(model.body_quat)
        and in_plane_rotation(model.body_iquat)
        and (model.geom_pos[:, 1] == 0).all()
        and in_plane_rotation(model.geom_quat)
        and (model.site_pos[:, 1] == 0).all()
        and in_plane_rotation(model.site_quat)
        and (model.jnt_pos[:, 1] == 0).all()
        and all(
            (kind == mujoco.mjtJoint.mjJNT_HINGE and axis[0] == 0 and axis[2] == 0)
            or (kind == mujoco.mjtJoint.mjJNT_SLIDE and axis[1] == 0)
            for kind, axis in zip(model.jnt_type, model.jnt_axis)
        )
        and model.opt.gravity[1] == 0
    )


def settle_mirrored(
    model: mujoco.MjModel,
    positions: np.ndarray,
    tensions: np.ndarray,
    settings: SettleSettings,
    symmetric: bool,
    solve: Callable[[np.ndarray], SettleResult] | None = None,
) -> "_Mirrored":
    """:func:`settle_levels` of a finger at ``positions`` (n, 3) m, each distinct point simulated once.

    ``solve`` (points (k, 3) m -> :class:`SettleResult`) replaces
    ``settle_levels(model, points, tensions, settings)``: the exact-statics
    engine (:func:`~handeval.field.statics_engine.settle_statics`), whose
    arithmetic is mirror exact too (tests/field/test_hand.py).

    With ``symmetric`` (:func:`mirror_symmetric`) a point with y < 0 is
    simulated as its mirror image (y -> -y) and mirrored back: the same joint
    poses, statuses and steps, the force's y negated, the moment's x and z
    negated (a pseudovector). MuJoCo's arithmetic is mirror exact on such a model
    (tests/field/test_hand.py compares bit for bit), so the result is that of
    simulating every point; a hand's mirror-symmetric layout on a mirror-symmetric
    grid simulates about half of its finger points. Points that coincide (after
    the mirroring, within :data:`MERGE_DISTANCE` in every coordinate: a grid's
    mirror images differ by rounding) are simulated once, at the first one's coordinates.
    """
    canonical = positions + 0.0  # a copy, -0.0 made 0.0
    flip = np.zeros(len(positions), dtype=bool)
    if symmetric:
        flip = canonical[:, 1] < 0
        canonical[:, 1] = np.abs(canonical[:, 1])
    # coinciding within MERGE_DISTANCE: a grid's mirror images (-0.12 + 3 * 0.012 is not -(-0.12 + 17 * 0.012))
    key = np.round(canonical / MERGE_DISTANCE)
    _, index, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    order = np.argsort(index)  # the distinct points in their first appearance's order (a stable, input-only order)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    distinct = canonical[index[order]]  # each class's first point, exactly
    settled = settle_levels(model, distinct, tensions, settings) if solve is None else solve(distinct)
    pick = rank[inverse]
    out = _Mirrored(
        force=settled.force[pick],
        moment=settled.moment[pick],
        contact_count=settled.contact_count[pick],
        status=settled.status[pick],
        qpos=settled.qpos[pick],
        steps=settled.steps[pick],
        max_depth=settled.max_depth[pick],
        timestep=settled.timestep[pick],
        simulated_steps=settled.simulated_steps,
    )
    out.distinct = len(order)
    out.force[flip], out.moment[flip] = mirror_wrench(out.force[flip], out.moment[flip])
    return out


class _FingerGeometry:
    """The bounding capsules of a finger model's geoms, posed in the hand frame for each finger placement.

    One batch of :data:`_FORWARD_SLOTS` simulations on ``nthread`` threads computes the geoms' poses for
    every call (0: every CPU; ``mujoco.batch`` is bit-identical at any thread count).
    """

    def __init__(self, finger_model: mujoco.MjModel, design: HandDesign, nthread: int = 0):
        self.model = finger_model
        self.capsules = object_capsules(finger_model, finger_model.geom(OBJECT_GEOM).id)
        self.transforms = finger_transforms(design)
        self.mirror_symmetric = mirror_symmetric(finger_model)
        self.nthread = nthread
        self._batch: tuple | None = None

    def _forward_batch(self) -> tuple:
        """The batch and its bound ``qpos``, ``geom_xpos``, ``geom_xmat`` (made on first use, bound before any call)."""
        if self._batch is None:
            batch = mjbatch.Batch(self.model, nsim=_FORWARD_SLOTS, nthread=self.nthread)
            self._batch = (batch, batch.bind("qpos"), batch.bind("geom_xpos"), batch.bind("geom_xmat"))
        return self._batch

    def segments(self, poses: np.ndarray, finger: int) -> tuple[np.ndarray, np.ndarray]:
        """Capsule segments (start, direction), two (P, G, 3) arrays in the hand frame, m, for finger poses (P, nq) rad."""
        caps, n = self.capsules, len(poses)
        start, direction = np.empty((n, len(caps.geoms), 3)), np.empty((n, len(caps.geoms), 3))
        if not n:
            return start, direction
        batch, qpos, xpos, xmat = self._forward_batch()
        transform = self.transforms[finger]
        for lo in range(0, n, _FORWARD_SLOTS):
            m = min(_FORWARD_SLOTS, n - lo)
            ids = np.arange(m, dtype=np.int32)
            qpos[:m] = poses[lo : lo + m]
            batch.forward(ids=ids, stage=mujoco.mjtStage.mjSTAGE_POS)
            centre = xpos[:m, caps.geoms]
            axis = xmat[:m, caps.geoms].reshape(m, -1, 3, 3)[:, :, :, 2] * caps.half_length[None, :, None]
            a = transform.apply((centre - axis).reshape(-1, 3)).reshape(m, -1, 3)
            b = transform.apply((centre + axis).reshape(-1, 3)).reshape(m, -1, 3)
            start[lo : lo + m], direction[lo : lo + m] = a, b - a
        return start, direction


class _SegmentTable:
    """Finger ``finger``'s capsule segments at every distinct pose looked up so far (one chunk's: memory stays flat).

    ``poses`` (D, nq) rad, ``start`` and ``direction`` (D, G, 3) m in the hand
    frame; a pose is computed (:meth:`_FingerGeometry.segments`) the first time
    it is looked up, so the check on the poses after the jammed groups'
    closings computes only the groups' poses, not again every finger's own.
    """

    def __init__(self, geometry: _FingerGeometry, finger: int):
        self.geometry, self.finger = geometry, finger
        width = len(geometry.capsules.geoms)
        self.poses = np.empty((0, geometry.model.nq))
        self.start, self.direction = np.empty((0, width, 3)), np.empty((0, width, 3))

    def lookup(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``poses`` (P, nq) rad: the table's start and direction (D, G, 3) m and (P,) each row's entry."""
        distinct, inverse = _unique_rows(poses)
        entry = np.full(len(distinct), -1, dtype=np.intp)
        for lo in range(0, len(self.poses), _FORWARD_SLOTS):  # (k, block) comparisons
            same = (distinct[:, None, :] == self.poses[None, lo : lo + _FORWARD_SLOTS]).all(axis=2)
            found = same.any(axis=1) & (entry < 0)
            entry[found] = lo + same[found].argmax(axis=1)
        new = np.flatnonzero(entry < 0)
        if len(new):
            start, direction = self.geometry.segments(distinct[new], self.finger)
            entry[new] = len(self.poses) + np.arange(len(new))
            self.poses = np.concatenate([self.poses, distinct[new]])
            self.start = np.concatenate([self.start, start])
            self.direction = np.concatenate([self.direction, direction])
        return self.start, self.direction, entry[inverse]


def _unique_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(rows, axis=0, return_inverse=True)`` of a (P, k) float array, by one lexsort (several times faster)."""
    if not len(rows):
        return rows[:0], np.zeros(0, dtype=np.intp)
    order = np.lexsort(rows.T[::-1])
    ordered = rows[order]
    new = np.ones(len(rows), dtype=bool)
    new[1:] = (ordered[1:] != ordered[:-1]).any(axis=1)
    inverse = np.empty(len(rows), dtype=np.intp)
    inverse[order] = np.cumsum(new) - 1
    return ordered[new], inverse


def _segments_meet(geometry: _FingerGeometry, first: tuple, second: tuple) -> np.ndarray:
    """(P,) bool: two fingers' capsule segments (:meth:`_SegmentTable.lookup`, P poses each) come within FINGER_CLEARANCE.

    Each distinct pair of distinct poses is measured once.
    """
    caps = geometry.capsules
    reach = caps.radius[:, None] + caps.radius[None, :] + FINGER_CLEARANCE  # (G, G)
    (si, di, inv_i), (sk, dk, inv_k) = first, second
    pair, back = np.unique(inv_i.astype(np.int64) * len(sk) + inv_k, return_inverse=True)
    return capsules_within(si, di, sk, dk, pair // len(sk), pair % len(sk), reach)[back.reshape(-1)]


def _near_object(table: _SegmentTable, entries: np.ndarray, centres: np.ndarray, radius: float) -> np.ndarray:
    """(P,) bool: the table's finger posed at its poses ``entries`` (P,) comes within FINGER_CLEARANCE of the sphere at ``centres`` (P, 3)."""
    start, direction = table.start[entries], table.direction[entries]
    rel = centres[:, None, :] - start
    t = np.clip((rel * direction).sum(-1) / np.maximum((direction * direction).sum(-1), 1e-300), 0.0, 1.0)
    gap = rel - t[..., None] * direction
    dist = np.sqrt((gap * gap).sum(-1))
    return (dist < table.geometry.capsules.radius[None] + radius + FINGER_CLEARANCE).any(axis=1)


class _ExactGap:
    """Whether fingers meet, on the hand model's own geoms (``mj_geomDistance``), at poses the bounding capsules flag.

    A bounding capsule reaches a cylinder's radius beyond its flat end, so two
    fingertips the capsules put within :data:`FINGER_CLEARANCE` may be millimetres
    apart. MuJoCo makes a contact between two geoms only when their distance is
    below the pair's margin; a pose at which every pair that can collide keeps
    margin + :data:`FINGER_CLEARANCE` has no finger-finger (or free finger-object)
    contact, exactly as the capsule test's premise.
    """

    def __init__(self, hand_model: mujoco.MjModel, finger_model: mujoco.MjModel, adr: list[np.ndarray]):
        self.model, self.data, self.adr = hand_model, mujoco.MjData(hand_model), adr
        self.mocap = int(hand_model.body_mocapid[hand_model.body("object").id])
        names = [finger_model.geom(g).name for g in range(finger_model.ngeom)]
        local = [name.split("_", 1)[1] for name in names if name.startswith("f0_")]
        geoms = [[hand_model.geom(f"f{i}_{part}").id for part in local] for i in range(len(adr))]
        obj = hand_model.geom(OBJECT_GEOM).id
        margin = _pair_margins(hand_model)
        self.pairs = {  # (i, k): [(geom of i, geom of k, reach)] of every pair that can collide
            (i, k): [(a, b, margin[a, b] + FINGER_CLEARANCE) for a in geoms[i] for b in geoms[k] if np.isfinite(margin[a, b])]
            for i in range(len(adr))
            for k in range(i + 1, len(adr))
        }
        self.to_object = [[(a, obj, margin[a, obj] + FINGER_CLEARANCE) for a in geoms[i] if np.isfinite(margin[a, obj])] for i in range(len(adr))]

    def _close(self, pairs) -> bool:
        return any(mujoco.mj_geomDistance(self.model, self.data, a, b, reach, None) < reach for a, b, reach in pairs)

    def first_meeting(self, candidates: np.ndarray, poses: dict, jammed: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """(m,) int16: the first level at which fingers meet on the geoms (-1: never), checked where ``candidates`` (m, n_levels) is set.

        ``poses``: finger i's settled poses (m, n_levels, nq) rad; ``jammed``
        (nf, m): finger i closes freely in a jammed group (no check against the
        other fingers of its group, a check against the object); ``positions``
        (m, 3) m.
        """
        first = np.full(len(candidates), -1, dtype=np.int16)
        data, nf = self.data, len(self.adr)
        for row, level in zip(*np.nonzero(candidates)):
            if first[row] >= 0:
                continue  # an earlier level met
            for i in range(nf):
                data.qpos[self.adr[i]] = poses[i][row, level]
            data.mocap_pos[self.mocap] = positions[row]
            mujoco.mj_kinematics(self.model, data)
            met = any(
                self._close(pairs) for (i, k), pairs in self.pairs.items() if not (jammed[i, row] and jammed[k, row])
            ) or any(self._close(self.to_object[i]) for i in range(nf) if jammed[i, row])
            if met:
                first[row] = level
        return first


def _pair_margins(model: mujoco.MjModel) -> np.ndarray:
    """(ngeom, ngeom) float: the margin of each geom pair that can collide (explicit pair or contype/conaffinity), inf otherwise, m."""
    n = model.ngeom
    margin = np.full((n, n), np.inf)
    for a in range(n):
        for b in range(n):
            body_a, body_b = model.geom_bodyid[a], model.geom_bodyid[b]
            filtered = (model.geom_contype[a] & model.geom_conaffinity[b]) or (model.geom_contype[b] & model.geom_conaffinity[a])
            if filtered and body_a != body_b:
                margin[a, b] = max(model.geom_margin[a], model.geom_margin[b])
    for a, b, value in zip(model.pair_geom1, model.pair_geom2, model.pair_margin):
        margin[a, b] = margin[b, a] = value
    return margin


def _free_group_closing(design, group, object_radius, engine, tensions, settings) -> SettleResult:
    """The free closing (no object near) of a hand of just the fingers ``group``: one row, their joints in group order."""
    from handeval.field.model import build_field_model

    sub = design.replace(fingers=tuple(design.fingers[i] for i in group))
    model = build_field_model(sub, object_radius=object_radius, engine=engine)
    per_level = np.repeat(tensions[:, None], model.nu, axis=1)
    return settle_levels(model, FAR_AWAY[None], per_level, settings.replace(share_free_closing=False))


def _worst(statuses: list[np.ndarray]) -> np.ndarray:
    out = np.full(statuses[0].shape, NO_CONTACT, dtype=np.int8)
    for code in _STATUS_ORDER[::-1]:  # later (worse) codes overwrite
        for status in statuses:
            out[status == code] = code
    return out


def settle_hand(
    design: HandDesign,
    hand_model: mujoco.MjModel,
    finger_model: mujoco.MjModel,
    positions: np.ndarray,
    tensions: np.ndarray,
    settings: SettleSettings,
    engine,
    *,
    progress: Callable[[int], None] | None = None,
    finger_engine: str = MUJOCO,
    mirror_whole: bool = True,
) -> HandSettleResult:
    """The whole-hand field's settle results at hand-frame ``positions`` (n, 3) m, levels ``tensions`` (n_levels,) N.

    ``hand_model`` and ``finger_model``: :func:`~handeval.field.build_field_model`
    of ``design`` with ``finger=None`` and ``finger=0`` (every finger of a
    design is the same finger, so one single-finger model serves all), both
    compiled with ``engine`` (:class:`~handeval.model.settings.EngineSettings`,
    also used for the free groups' hand models). ``finger_engine``: what
    settles each finger alone, ``"mujoco"`` (``settle_levels`` on
    ``finger_model``) or ``"statics"`` (the exact-statics engine,
    :func:`~handeval.field.statics_engine.settle_statics`: frictionless, gravity
    off; the caller resolves it); the hand model is always MuJoCo's.
    ``mirror_whole``: where the hand model is its own mirror image
    (:func:`~handeval.field.hand_mirror.hand_mirror_permutation`), a point
    simulated whole whose mirror image is simulated whole from the same start
    takes that one's levels, mirrored (False simulates both).
    """
    n, n_levels, nf = len(positions), len(tensions), design.n_fingers
    out = SettleResult.empty(n, n_levels, hand_model.nq)
    # measured on frictionless contacts only: with friction the hand needs the smaller step (a frictional hand at
    # half the step penetrated where the quarter step held, tests/methods/test_compare.py)
    hand_settings = settings.replace(**HAND_SETTINGS) if design.contact.friction == 0 else settings
    coupled = np.zeros(n, dtype=bool)
    report = HandSettleResult(
        out, coupled, np.full(n, -1, dtype=np.int16), np.zeros(n, dtype=np.int8), finger_engine=finger_engine,
        mirrored=np.zeros(n, dtype=bool),
    )
    geometry = _FingerGeometry(finger_model, design, settings.nthread)
    adr = [
        np.array([hand_model.jnt_qposadr[hand_model.joint(f"f{i}_j{j}").id] for j in range(finger_model.njnt)])
        for i in range(nf)
    ]
    radius = float(finger_model.geom_size[finger_model.geom(OBJECT_GEOM).id][0])
    exact = _ExactGap(hand_model, finger_model, adr)
    for lo in range(0, n, CHUNK_POINTS):
        rows = np.arange(lo, min(n, lo + CHUNK_POINTS))
        _decomposed_chunk(design, geometry, exact, finger_model, positions[rows], tensions, settings, hand_settings, engine, radius, adr, report, rows)
        if progress is not None:
            progress(int((~coupled[rows]).sum()))
    per_level = np.repeat(tensions[:, None], hand_model.nu, axis=1)
    level = report.coupled_level.astype(int)
    before = np.arange(n_levels)[None, :] < level[:, None]  # the levels before the fingers meet
    settled = np.isin(out.status, (CONVERGED, NO_CONTACT)) | ~before
    warm = coupled & (level >= 1) & settled.all(axis=1)
    report.warm_started = warm
    # fingers that first meet at level L >= 1 after settled levels: the decomposed equilibrium of level
    # L - 1 is the whole hand's (no finger-finger force), so the hand continues from it at level L
    # (at rest, the holding fingers pressing on the object within the penetration limit); the others
    # are simulated from rest. Both in one batch (settle_levels' start_level: each simulation runs as
    # it would alone, so the numbers are those of one call per start level, in fewer batch calls),
    # but a start level whose points all start from one pose: alone, they share a free closing.
    limit = settings.penetration_limit or default_penetration_limit(hand_model)
    separate = [first for first in np.unique(level[warm]).tolist() if _share_start(hand_model, positions, out, warm & (level == first), first, limit)]
    # a point whose mirror image (the hand's own, fingers renumbered) is simulated whole from the same start
    # takes that one's levels, mirrored (hand_mirror): the mirror-symmetric layout's grid simulates about half
    perm = hand_mirror_permutation(hand_model) if mirror_whole else None
    qpos_image = mirror_qpos_index(hand_model, perm) if perm is not None else None
    targets, sources = _mirror_pairs(positions, out, coupled, level, warm, qpos_image)
    report.mirrored[targets] = True
    simulate = coupled & ~report.mirrored
    together = np.flatnonzero(simulate & ~np.isin(level, separate) | simulate & ~warm)
    start_level = np.where(warm[together], level[together], 0)
    if len(together):
        start = np.where(warm[together, None], out.qpos[together, np.maximum(start_level - 1, 0)], _rest_pose(hand_model))
        part = settle_levels(
            hand_model, positions[together], per_level, hand_settings, initial_qpos=start, progress=progress,
            start_overlap_depth=np.where(start_level > 0, limit, START_OVERLAP_DEPTH), start_level=start_level,
        )
        report.hand_steps += part.simulated_steps
        _merge_whole(out, part, together, start_level)
    for first in separate:
        rows = np.flatnonzero(simulate & warm & (level == first))
        if not len(rows):
            continue
        part = settle_levels(
            hand_model, positions[rows], per_level[first:], hand_settings, initial_qpos=out.qpos[rows, first - 1],
            progress=progress, start_overlap_depth=limit,
        )
        report.hand_steps += part.simulated_steps
        shifted = SettleResult.empty(len(rows), n_levels, hand_model.nq)
        for name in ("force", "moment", "contact_count", "status", "qpos", "steps", "max_depth"):
            getattr(shifted, name)[:, first:] = getattr(part, name)
        shifted.timestep[:] = part.timestep
        _merge_whole(out, shifted, rows, np.full(len(rows), first))
    if len(targets):
        assert qpos_image is not None
        own = np.arange(n_levels)[None, :] < np.where(warm[targets], level[targets], 0)[:, None]  # its decomposed levels
        mirror_rows(out, sources, out, targets, qpos_image, ~own)
        if progress is not None:
            progress(len(targets))
    out.simulated_steps = report.finger_steps + report.hand_steps
    return report


def _mirror_pairs(positions, out, coupled, level, warm, qpos_image) -> tuple[np.ndarray, np.ndarray]:
    """The points simulated whole (``targets``, y < 0) that take the mirror image of another's (``sources``, y > 0).

    ``qpos_image``: :func:`~handeval.field.hand_mirror.mirror_qpos_index` of the
    hand model under its mirror permutation (None: the hand is not its own mirror
    image, no pairs). A pair's points coincide with each other's mirror
    image (within :data:`MERGE_DISTANCE` in every coordinate), meet at the same
    level and start the same way: both from rest, or both from the level before
    they meet at decomposed poses that are each other's mirror image exactly.
    Returns two (k,) int arrays.
    """
    none = np.zeros(0, dtype=np.intp)
    if qpos_image is None:
        return none, none
    key = {tuple(k): i for i, k in zip(np.flatnonzero(coupled), np.round(positions[coupled] / MERGE_DISTANCE).astype(np.int64).tolist())}
    targets, sources = [], []
    for j in np.flatnonzero(coupled & (positions[:, 1] < 0)).tolist():
        c = key.get(tuple(np.round(positions[j] * [1.0, -1.0, 1.0] / MERGE_DISTANCE).astype(np.int64).tolist()))
        if c is None or positions[c, 1] <= 0 or level[c] != level[j] or warm[c] != warm[j]:
            continue
        if warm[j] and not np.array_equal(out.qpos[j, level[j] - 1], out.qpos[c, level[c] - 1][qpos_image]):
            continue
        targets.append(j)
        sources.append(c)
    return np.array(targets, dtype=np.intp), np.array(sources, dtype=np.intp)


def _rest_pose(model: mujoco.MjModel) -> np.ndarray:
    """(nq,) rad: the start pose of a simulation from rest (the ``rest`` keyframe, else qpos0), as settle_levels takes it."""
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "rest")
    return model.key_qpos[key] if key >= 0 else model.qpos0


def _share_start(hand_model, positions, out, rows, first, limit) -> bool:
    """Whether the points ``rows`` (bool) continued from level ``first`` would share a free closing in a call of their own.

    (Every feasible one starts from the same pose: settle_levels' shares_free_closing.)
    """
    idx = np.flatnonzero(rows)
    start = out.qpos[idx, first - 1]
    feasible = ~start_overlaps(hand_model, positions[idx], start, limit)
    return bool(feasible.sum() > 1 and (start[feasible] == start[feasible][:1]).all())


def _merge_whole(out: SettleResult, part: SettleResult, rows: np.ndarray, start_level: np.ndarray) -> None:
    """Write the hand model's levels ``start_level`` onward of ``part`` (rows as ``rows``) into ``out``.

    A point simulated from rest (start level 0) takes every level and the hand's
    time step; one continued from level L >= 1 keeps its decomposed levels before
    L, and its time step is the smaller of the two (a statics-settled level has
    none, 0: the hand's is the point's then).
    """
    levels = np.arange(out.status.shape[1])[None, :] >= start_level[:, None]  # (k, n_levels)
    for name in ("force", "moment", "contact_count", "status", "qpos", "steps", "max_depth"):
        target, value = getattr(out, name), getattr(part, name)
        mask = levels.reshape(levels.shape + (1,) * (value.ndim - 2))
        target[rows] = np.where(mask, value, target[rows])
    mine = out.timestep[rows]
    warm = start_level > 0
    out.timestep[rows] = np.where(warm, np.where(mine > 0, np.minimum(mine, part.timestep), part.timestep), part.timestep)


def _decomposed_chunk(design, geometry, exact, finger_model, positions, tensions, settings, hand_settings, engine, radius, adr, report, rows) -> None:
    """Settle one chunk of hand points finger by finger; mark in ``report.coupled`` the points whose fingers meet."""
    m, n_levels, nf = len(positions), len(tensions), design.n_fingers
    out = report.result
    transforms = geometry.transforms
    local = np.concatenate([t.inverse().apply(positions) for t in transforms])
    started = time.perf_counter()
    if report.finger_engine == STATICS:
        from handeval.field.statics_engine import settle_statics_free_shared

        def solve(points: np.ndarray) -> SettleResult:  # most fingers of a hand point never near its object
            return settle_statics_free_shared(design, radius, points, tensions, nthread=settings.nthread)

        # the exact statics is planar: mirror exact whatever the MuJoCo model's symmetry
        fingers = settle_mirrored(finger_model, local, tensions[:, None], settings, True, solve)
    else:
        fingers = settle_mirrored(finger_model, local, tensions[:, None], settings, geometry.mirror_symmetric)
    report.finger_seconds += time.perf_counter() - started
    report.finger_steps += fingers.simulated_steps
    report.finger_points += fingers.distinct

    def part(name, i):
        return getattr(fingers, name)[i * m : (i + 1) * m]

    infeasible = np.zeros(m, dtype=bool)
    for i in range(nf):
        infeasible |= (part("status", i) == INFEASIBLE_START).all(axis=1)
    holding = np.stack([(part("contact_count", i) > 0).any(axis=1) for i in range(nf)])  # (nf, m)
    poses = {i: part("qpos", i).copy() for i in range(nf)}  # (m, n_levels, nq) each, replaced for jammed free groups
    flat = {i: p.reshape(-1, p.shape[-1]) for i, p in poses.items()}
    tables = {i: _SegmentTable(geometry, i) for i in range(nf)}
    segments = {i: tables[i].lookup(flat[i]) for i in range(nf)}  # each finger's capsules at its own poses
    entries = {i: segments[i][2].reshape(m, n_levels).copy() for i in range(nf)}  # each row's pose in the table, as poses
    meet_single = {}  # (i, k) -> (m, n_levels) bool: the fingers' own settled poses meet
    for i in range(nf):
        for k in range(i + 1, nf):
            meet_single[i, k] = _segments_meet(geometry, segments[i], segments[k]).reshape(m, n_levels)
    status = [part("status", i) for i in range(nf)]
    # free fingers that would meet each other jam: they take the free closing of their group
    free = ~holding & ~infeasible[None]
    jammed = np.zeros((nf, m), dtype=bool)
    for (i, k), own in meet_single.items():
        both = free[i] & free[k] & own.any(axis=1)
        jammed[i] |= both
        jammed[k] |= both
    mask = (jammed.astype(np.int64) << np.arange(nf)[:, None]).sum(axis=0)  # (m,) the jammed fingers of each point
    report.free_group[rows] = mask
    nq = finger_model.nq
    values = np.unique(mask[mask > 0]).tolist()
    # one simulation per group, whose levels every jammed point takes: the caller's settings and the hand's
    # limit-cycle skip (GROUP_SETTINGS); the new groups' closings run side by side on the settings' threads
    # (each is one simulation; MuJoCo's stepping and the compiled checks release the GIL)
    new = [key for key in (tuple(i for i in range(nf) if value >> i & 1) for value in values) if key not in report.groups]
    group_settings = settings.replace(**{name: getattr(hand_settings, name) for name in GROUP_SETTINGS})
    threads = min(len(new), settings.nthread or len(os.sched_getaffinity(0)))
    if threads > 1:
        with ThreadPoolExecutor(threads) as pool:
            closings = list(pool.map(lambda key: _free_group_closing(design, key, radius, engine, tensions, group_settings), new))
    else:
        closings = [_free_group_closing(design, key, radius, engine, tensions, group_settings) for key in new]
    for key, closing in zip(new, closings):
        report.groups[key] = closing
        report.hand_steps += closing.simulated_steps
    for value in values:
        group = [i for i in range(nf) if value >> i & 1]
        closing = report.groups[tuple(group)]
        members = np.flatnonzero(mask == value)
        for x, i in enumerate(group):
            poses[i][members] = closing.qpos[0, :, x * nq : (x + 1) * nq]
            entries[i][members] = tables[i].lookup(closing.qpos[0, :, x * nq : (x + 1) * nq])[2]
            status[i] = status[i].copy()
            status[i][members] = closing.status[0]
    # the check on the poses each finger takes: no two fingers meet, no free finger near the object
    segments.update({i: (tables[i].start, tables[i].direction, entries[i].reshape(-1)) for i in range(nf) if jammed[i].any()})
    meet = np.zeros((m, n_levels), dtype=bool)
    for (i, k), own in meet_single.items():
        if jammed[i].any() or jammed[k].any():
            pair = _segments_meet(geometry, segments[i], segments[k]).reshape(m, n_levels)
            # two fingers of one jammed group touch by construction: the group's own closing holds that contact
            same_group = jammed[i] & jammed[k]
            meet |= pair & ~same_group[:, None]
        else:
            meet |= own
    for i in range(nf):
        if jammed[i].any():
            rows_i = np.flatnonzero(jammed[i])
            near = _near_object(
                tables[i], entries[i][rows_i].reshape(-1), np.repeat(positions[rows_i], n_levels, axis=0), radius
            ).reshape(len(rows_i), n_levels)
            meet[rows_i] |= near
    meet &= ~infeasible[:, None]
    first = exact.first_meeting(meet, poses, jammed, positions)  # the bounding capsules' candidates, checked on the geoms
    report.coupled[rows] = first >= 0
    report.coupled_level[rows] = first
    # the decomposed points: the holding fingers' forces, rotated into the hand frame, added
    force = np.zeros((m, n_levels, 3))
    moment = np.zeros((m, n_levels, 3))
    count = np.zeros((m, n_levels), dtype=np.int32)
    depth = np.full((m, n_levels), -np.inf)
    steps = np.zeros((m, n_levels), dtype=np.int32)
    timestep = np.full(m, np.inf)
    for i, transform in enumerate(transforms):
        pressing = ~jammed[i][:, None, None]  # a jammed free finger takes its group's closing: no force on the object
        force += pressing * transform.apply_vector(part("force", i).reshape(-1, 3)).reshape(m, n_levels, 3)
        moment += pressing * transform.apply_vector(part("moment", i).reshape(-1, 3)).reshape(m, n_levels, 3)
        count += part("contact_count", i) * ~jammed[i][:, None]
        depth = np.maximum(depth, part("max_depth", i))
        steps += part("steps", i)
        timestep = np.minimum(timestep, part("timestep", i))
        out.qpos[rows[:, None, None], np.arange(n_levels)[None, :, None], adr[i][None, None, :]] = poses[i]
    combined = _worst(status)
    combined[infeasible] = INFEASIBLE_START
    bad = np.isin(combined, (INFEASIBLE_START, PENETRATED))
    force[bad] = 0.0
    moment[bad] = 0.0
    out.force[rows], out.moment[rows], out.contact_count[rows] = force, moment, count
    out.status[rows], out.max_depth[rows], out.steps[rows], out.timestep[rows] = combined, depth, steps, timestep

