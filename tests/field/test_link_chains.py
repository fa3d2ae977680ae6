"""The pass-through check's motion bound holds: no link point moves farther than ``LinkChains`` says it can.

``may_cross`` and ``may_sweep`` skip the exact pass-through test for motions
whose bound on every link point's displacement is below the object's radius
(half of it for a path of steps); a bound that is too small would let a
tunnelling finger through unflagged. The reference is MuJoCo's own forward
kinematics of the finger, on the paper finger and the box variant.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from handeval import load_design
from handeval.field import FIELD_ENGINE, build_field_model
from handeval.field.link_chains import LinkChains

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _chain_points(model: mujoco.MjModel, data: mujoco.MjData, qpos: np.ndarray) -> np.ndarray:
    """(P, 3) world positions of every joint and the tip of finger 0 at ``qpos``, m."""
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    points, j = [], 0
    while mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"f0_j{j}") >= 0:
        points.append(data.xanchor[model.joint(f"f0_j{j}").id].copy())
        j += 1
    points.append(data.site("f0_tip").xpos.copy())
    return np.array(points)


@pytest.mark.parametrize("example", ["paper_hand", "paper_hand_box"])
def test_no_link_point_moves_farther_than_the_bound(example):
    model = build_field_model(load_design(EXAMPLES / f"{example}.toml"), object_radius=0.04, finger=0, engine=FIELD_ENGINE)
    data = mujoco.MjData(model)
    chains = LinkChains(model)
    rng = np.random.default_rng(7)
    low, high = model.jnt_range[:, 0], model.jnt_range[:, 1]
    tightest = 0.0
    for scale in (0.01, 0.1, 0.5):
        for _ in range(200):
            start = rng.uniform(low, high)
            turn = rng.normal(scale=scale, size=model.nq)
            moved = np.linalg.norm(_chain_points(model, data, start + turn) - _chain_points(model, data, start), axis=1)
            bound = chains._moves(np.abs(turn)[None])[0]
            # link points are affine combinations of a link's two ends, which move rigidly
            assert moved.max() <= bound * (1 + 1e-12), (start, turn)
            tightest = max(tightest, moved.max() / bound)
    assert tightest > 0.5  # the bound is not vacuous: some motions come close to it
    # the thresholds: a jump's bound against the radius, a path's against half of it
    turn = np.zeros((1, model.nq))
    turn[0, -1] = 0.99 * chains.radius / chains.tails[0][-1]  # the distal joint alone, just short of the radius
    assert not chains.may_cross(turn)[0]
    turn *= 1.02
    assert chains.may_cross(turn)[0]
    path = np.linspace(0.0, 1.0, 11)[:, None] * turn  # the same turn in 10 steps: a path of the same travel
    assert chains.may_sweep(path[:1], path[None, 1:])[0]
    assert not chains.may_sweep(path[:1], 0.49 * path[None, 1:])[0]
