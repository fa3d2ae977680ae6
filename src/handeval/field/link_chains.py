"""The planar link chains of the fingers: the pass-through ("tunnelling") check of the engine."""

from __future__ import annotations

import mujoco
import numpy as np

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
        return self._moves(travel) >= 0.5 * self.radius

    def _moves(self, turns: np.ndarray) -> np.ndarray:
        """(n,) the farthest any link point can move for joint turns ``turns`` (n, nq) >= 0 rad, m (largest over fingers)."""
        out = np.zeros(len(turns))
        for (_, _, adr, _, _), tails in zip(self.fingers, self.tails):
            out = np.maximum(out, turns[:, adr] @ tails)
        return out

    def crossed(self, centres: np.ndarray, before: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """(n,) bool: some link swept across the object's centre during these steps.

        ``centres`` (n, 3) m; ``before`` (n, nq) the poses before the steps;
        ``poses`` (n, k, nq) the poses after each step.
        """
        out = np.zeros(len(centres), dtype=bool)
        for rotation, origin, adr, lengths, near in self.fingers:
            local = (centres - origin) @ rotation  # finger frame
            # a link sweeps across a centre only through it: within the chain's length of the base
            reach = lengths.sum() * (1 + 1e-9)
            close = (np.abs(local[:, 1]) < near) & (local[:, 0] ** 2 + local[:, 2] ** 2 <= reach * reach)
            if not close.any():
                continue
            rows = np.flatnonzero(close)
            q = np.concatenate([before[rows][:, None, adr], poses[rows][:, :, adr]], axis=1)  # (m, k+1, nj)
            theta = np.cumsum(q, axis=2)
            dx, dz = np.sin(theta), np.cos(theta)  # each link's direction in (x, z), by component
            sx, sz = dx * lengths, dz * lengths
            rx = local[rows, 0, None, None] - (np.cumsum(sx, axis=2) - sx)  # centre relative to each link's start
            rz = local[rows, 2, None, None] - (np.cumsum(sz, axis=2) - sz)
            side = dx * rz - dz * rx
            along = (dx * rx + dz * rz) / lengths
            inside = (along >= 0.0) & (along <= 1.0)
            flip = (np.sign(side[:, 1:]) * np.sign(side[:, :-1]) < 0) & inside[:, 1:] & inside[:, :-1]
            out[rows] |= flip.any(axis=(1, 2))
        return out
