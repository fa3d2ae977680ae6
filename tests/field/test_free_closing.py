"""The shared free closing and the explicit contact pairs are exact: they change no result (issue 3, speed).

- ``SettleSettings.share_free_closing`` simulates the finger's free closing once
  and starts each point where the finger first comes near its object; the
  forces, moments, contacts and statuses must be bit-identical to simulating
  every point from rest (a released finger that rejoins the free closing takes
  its poses, which agree within the rejoin tolerance).
- ``build_field_model`` replaces MuJoCo's dynamic collision filter by explicit
  contact pairs; the pairs must be exactly the geom pairs the filter lets through.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from handeval import load_design
from handeval.field import FIELD_ENGINE, SettleSettings, build_field_model, grid_points, settle_levels
from handeval.field.api import tension_levels
from handeval.field.engine import SettleResult, default_penetration_limit
from handeval.field.free_closing import FAR_AWAY
from handeval.field.link_chains import LinkChains
from handeval.field.scheduler import Scheduler
from handeval.field.free_closing import divergent_calls
from handeval.field.model import _colliding_geom_pairs
from handeval.model.build import ObjectSpec, build_spec
from tolerances import FIELD_REJOIN_DEPTH_ATOL_M, FIELD_REJOIN_QPOS_ATOL_RAD

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.mark.parametrize(
    "example, levels, radius, grid",
    [
        ("paper_hand", 8, 0.03, "x=0:140:20mm,y=-20:20:20mm,z=0:150:15mm"),
        ("paper_hand_box", 8, 0.03, "x=0:140:20mm,y=-20:20:20mm,z=0:150:15mm"),
        # 4 levels: the free finger hits the palm hard enough at the last level to be
        # flagged penetrated at 10 ms, so rejoining must not copy that level
        ("paper_hand", 4, 0.04, "x=-75:125:12.5mm,y=0:25:12.5mm,z=30:160:12.5mm"),
    ],
)
def test_sharing_the_free_closing_changes_no_result(example, levels, radius, grid):
    design = load_design(EXAMPLES / f"{example}.toml")
    model = build_field_model(design, object_radius=radius, finger=0, engine=FIELD_ENGINE)
    points = grid_points(grid)
    tensions = tension_levels(design, levels)[:, None]
    shared = settle_levels(model, points, tensions, SettleSettings())
    alone = settle_levels(model, points, tensions, SettleSettings(share_free_closing=False))
    for name in ("force", "moment", "contact_count", "status", "timestep"):
        np.testing.assert_array_equal(getattr(shared, name), getattr(alone, name), err_msg=name)
    # levels a released finger spends free are the free closing's: the same equilibrium, settled apart
    np.testing.assert_allclose(shared.qpos, alone.qpos, rtol=0, atol=FIELD_REJOIN_QPOS_ATOL_RAD)
    differs = (shared.qpos != alone.qpos).any(axis=2) | (shared.max_depth != alone.max_depth)
    assert (shared.contact_count[differs] == 0).all(), "only free levels may take the free closing's values"
    # a first run's free levels are the free closing's at the same step: the palm depths agree closely
    first_run = (shared.timestep == model.opt.timestep)[:, None] & (shared.contact_count == 0)
    np.testing.assert_allclose(
        shared.max_depth[first_run], alone.max_depth[first_run], rtol=0, atol=FIELD_REJOIN_DEPTH_ATOL_M
    )
    # the sharing must save work, or it is not doing anything
    assert shared.simulated_steps < 0.95 * alone.simulated_steps


def test_sharing_the_free_closing_for_the_whole_hand():
    # three fingers close together (they touch each other at the palm centre with no object)
    design = load_design(EXAMPLES / "paper_hand.toml")
    model = build_field_model(design, object_radius=0.03, finger=None, engine=FIELD_ENGINE)
    points = grid_points("x=-60:60:30mm,y=-60:60:30mm,z=30:130:50mm")
    tensions = np.repeat(tension_levels(design, 4)[:, None], model.nu, axis=1)  # one tendon per finger
    shared = settle_levels(model, points, tensions, SettleSettings())
    alone = settle_levels(model, points, tensions, SettleSettings(share_free_closing=False))
    for name in ("force", "moment", "contact_count", "status", "timestep"):
        np.testing.assert_array_equal(getattr(shared, name), getattr(alone, name), err_msg=name)
    np.testing.assert_allclose(shared.qpos, alone.qpos, rtol=0, atol=FIELD_REJOIN_QPOS_ATOL_RAD)
    assert shared.simulated_steps < alone.simulated_steps


def test_points_beyond_reach_never_run_their_own_simulation():
    design = load_design(EXAMPLES / "paper_hand.toml")
    model = build_field_model(design, object_radius=0.03, finger=0, engine=FIELD_ENGINE)
    far = np.array([[0.0, 0.3, 0.1], [0.5, 0.0, 0.1]])  # far off the finger's plane / beyond its length
    near = np.array([[0.045, 0.0, 0.08]])  # in the closing finger's path, 10 mm from it at rest
    trace = []
    free = SettleResult.empty(1, 8, model.nq)
    runner = Scheduler(
        model, FAR_AWAY[None], tension_levels(design, 8)[None, :, None], model.key_qpos[:1], SettleSettings(),
        default_penetration_limit(model), free, None, trace,
    )
    runner.run(np.zeros(1, dtype=int), None)
    first, _ = divergent_calls(model, np.vstack([far, near]), 0.03, trace, LinkChains(model), model.geom("object_geom").id)
    assert (first[:2] == len(trace)).all()
    assert first[2] < len(trace) and trace[first[2]].level == 0


@pytest.mark.parametrize("finger", [0, None])
def test_explicit_pairs_are_the_pairs_the_filter_lets_through(finger):
    design = load_design(EXAMPLES / "paper_hand.toml")
    paired = build_field_model(design, object_radius=0.04, finger=finger, engine=FIELD_ENGINE)
    assert paired.npair > 0 and not paired.geom_contype.any()
    names = lambda m, pairs: {tuple(sorted((m.geom(a).name, m.geom(b).name))) for a, b in pairs}
    listed = names(paired, zip(paired.pair_geom1, paired.pair_geom2))
    original = build_spec(design, finger=finger, obj=ObjectSpec(radius=0.04), engine=FIELD_ENGINE).compile()
    assert listed == names(original, _colliding_geom_pairs(original))
    # and MuJoCo's own collision, in random poses, finds contacts only between listed pairs
    data = mujoco.MjData(original)
    rng = np.random.default_rng(7)
    seen = set()
    for _ in range(300):
        data.qpos[:] = rng.uniform(original.jnt_range[:, 0], original.jnt_range[:, 1])
        data.mocap_pos[0] = rng.uniform([-0.1, -0.1, 0.0], [0.15, 0.1, 0.15])
        mujoco.mj_forward(original, data)
        seen |= names(original, [(c.geom1, c.geom2) for c in data.contact[: data.ncon]])
    assert seen and seen <= listed
    # every pair carries the geoms' own contact parameters
    for i in range(paired.npair):
        g = paired.pair_geom1[i]
        np.testing.assert_array_equal(paired.pair_solref[i], paired.geom_solref[g])
        np.testing.assert_array_equal(paired.pair_solimp[i], paired.geom_solimp[g])
        assert paired.pair_dim[i] == paired.geom_condim[g]
