"""The planar link chains of the fingers: the pass-through ("tunnelling") check of the engine.

The exact test (:meth:`LinkChains.crossed`) runs after every batch call in which a
finger moved far enough; it is a compiled loop (numba, ``cache=True``) that goes
through each simulation's poses once and stops at its first crossing.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from handeval.field.kernels import compiled_entry
from handeval.field.sensors import OBJECT_GEOM


class LinkChains:
    """The planar link chains of the fingers, for the pass-through check."""

    def __init__(self, model: mujoco.MjModel):
        self.fingers = []
        self.tails = []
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
            # from each joint to the finger's tip along the chain, m: no link point beyond the
            # joint is farther from it, so a turn of the joint by d moves none by more than d times this
            self.tails.append(np.cumsum(lengths[::-1])[::-1])
            i += 1
        # the chains as padded arrays for the compiled test: (nf, 3, 3), (nf, 3), (nf, J) int (-1: none), (nf, J), (nf,)
        width = max((len(f[2]) for f in self.fingers), default=0)
        nf = len(self.fingers)
        self.rotations = np.array([f[0] for f in self.fingers]).reshape(nf, 3, 3)
        self.origins = np.array([f[1] for f in self.fingers]).reshape(nf, 3)
        self.joint_table = np.full((nf, width), -1, dtype=np.int64)
        self.length_table, self.tail_table = np.zeros((nf, width)), np.zeros((nf, width))
        for f, ((_, _, joints, links, _), tails) in enumerate(zip(self.fingers, self.tails)):
            self.joint_table[f, : len(joints)], self.length_table[f, : len(joints)], self.tail_table[f, : len(joints)] = joints, links, tails
        self.near = np.array([f[4] for f in self.fingers], dtype=float)

    def may_cross(self, jumps: np.ndarray) -> np.ndarray:
        """(n,) bool: a jump of the joints by ``jumps`` (n, nq) rad could move a link point by the object's radius.

        A turn of joint i by d moves no point of the links beyond it by more
        than d times the chain's length from joint i to the tip; a link outside
        the sphere whose points all move less than the radius cannot sweep
        across its centre.
        """
        return self._moves(np.abs(jumps)) >= self.radius

    def may_sweep(self, before: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """(n,) bool: the steps from ``before`` (n, nq) through ``poses`` (n, k, nq) could move a link point by half the radius.

        The path's joint travel bounds how far any link point moved (as in
        :meth:`may_cross`); a link that moved less than half the object's
        radius cannot have swept across the centre of an object it does not
        already half enclose.
        """
        travel = np.abs(poses[:, 0] - before)  # (n, nq)
        if poses.shape[1] > 1:
            travel += np.abs(poses[:, 1:] - poses[:, :-1]).sum(axis=1)
        return self.travel_may_sweep(travel)

    def travel_may_sweep(self, travel: np.ndarray) -> np.ndarray:
        """(n,) bool: joint travels ``travel`` (n, nq) >= 0 rad (summed over a path's steps) could move a link point
        by half the object's radius (:meth:`may_sweep` on the path's travel)."""
        return self._moves(travel) >= 0.5 * self.radius

    def _moves(self, turns: np.ndarray) -> np.ndarray:
        """(n,) the farthest any link point can move for joint turns ``turns`` (n, nq) >= 0 rad, m (largest over fingers)."""
        return _moves(np.ascontiguousarray(turns, dtype=float), self.joint_table, self.tail_table)

    def crossed(self, centres: np.ndarray, before: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """(n,) bool: some link swept across the object's centre during these steps.

        ``centres`` (n, 3) m; ``before`` (n, nq) the poses before the steps;
        ``poses`` (n, k, nq) the poses after each step. A link (a segment from
        one joint to the next, in its finger's plane) sweeps across a centre when
        the centre changes sides of the link's line between two consecutive poses
        while its projection lies on the link at both; only centres within reach
        of the chain (in its plane, and nearer than the sphere's radius plus the
        phalanx's half-width to the plane) are tested.
        """
        return _crossed(
            np.ascontiguousarray(centres, dtype=float), np.ascontiguousarray(before, dtype=float),
            np.ascontiguousarray(poses, dtype=float), self.rotations, self.origins, self.joint_table, self.length_table, self.near,
        )


@compiled_entry
def _moves(turns, adr, tails):
    out = np.zeros(turns.shape[0])
    for i in range(turns.shape[0]):
        for f in range(adr.shape[0]):
            moved = 0.0
            for j in range(adr.shape[1]):
                if adr[f, j] >= 0:
                    moved += turns[i, adr[f, j]] * tails[f, j]
            out[i] = moved if (moved >= out[i] or moved != moved) else out[i]
    return out


@compiled_entry
def _crossed(centres, before, poses, rotations, origins, adr, lengths, near):
    n, k = poses.shape[0], poses.shape[1]
    out = np.zeros(n, dtype=np.bool_)
    side_before = np.empty(adr.shape[1])
    inside_before = np.empty(adr.shape[1], dtype=np.bool_)
    for f in range(adr.shape[0]):
        links = 0
        total = 0.0
        for j in range(adr.shape[1]):
            if adr[f, j] >= 0:
                links += 1
                total += lengths[f, j]
        reach = total * (1 + 1e-9)  # a link sweeps across a centre only through it: within the chain's length of its base
        for i in range(n):
            if out[i]:
                continue
            rel0, rel1, rel2 = centres[i, 0] - origins[f, 0], centres[i, 1] - origins[f, 1], centres[i, 2] - origins[f, 2]
            lx = rel0 * rotations[f, 0, 0] + rel1 * rotations[f, 1, 0] + rel2 * rotations[f, 2, 0]  # the finger frame
            ly = rel0 * rotations[f, 0, 1] + rel1 * rotations[f, 1, 1] + rel2 * rotations[f, 2, 1]
            lz = rel0 * rotations[f, 0, 2] + rel1 * rotations[f, 1, 2] + rel2 * rotations[f, 2, 2]
            if not (abs(ly) < near[f] and lx * lx + lz * lz <= reach * reach):
                continue
            for step in range(k + 1):
                theta, x, z = 0.0, 0.0, 0.0  # the link's start in (x, z)
                for j in range(links):
                    theta += before[i, adr[f, j]] if step == 0 else poses[i, step - 1, adr[f, j]]
                    dx, dz = math.sin(theta), math.cos(theta)  # the link's direction
                    rx, rz = lx - x, lz - z  # the centre relative to the link's start
                    side = dx * rz - dz * rx
                    along = (dx * rx + dz * rz) / lengths[f, j]
                    inside = along >= 0.0 and along <= 1.0
                    if step > 0 and inside and inside_before[j] and (
                        (side > 0.0 and side_before[j] < 0.0) or (side < 0.0 and side_before[j] > 0.0)
                    ):
                        out[i] = True
                    side_before[j], inside_before[j] = side, inside
                    x += dx * lengths[f, j]
                    z += dz * lengths[f, j]
                if out[i]:
                    break
    return out
