"""Regions under several goals from one pass of streamlines equal separate calls, bit for bit.

``acquisition_regions`` follows the streamlines of goals with the same walls and
friction once (``successors_sharing``): a PalmGoal's streamlines are the stable
goal's, cut where they first enter its disc. Every array of every region must
be the one a separate ``acquisition_region`` call gives, on the pinned cases of
``successor_pin.py`` (walls, flat elements, excluded points, sinks, 2-D, short
look-aheads, the paper's one-crossing rule), and the cut PalmGoal's successors
must be the pinned ones.
"""

from __future__ import annotations

import numpy as np
import pytest
from successor_pin import CASES, DATA, OBJECT_RADIUS

from handeval.region import PalmGoal, StableGoal, acquisition_region
from handeval.region.acquisition import acquisition_regions
from handeval.region.successor import successors, successors_sharing

ARRAYS = ("element_force", "successor", "goal", "reaches_goal", "excluded", "sink", "exits", "held", "wall")
PINNED_GOAL = PalmGoal(OBJECT_RADIUS, radius=0.012, clearance=0.006)  # the goal of successor_pin.py


def _case(name: str):
    return CASES[name](np.random.default_rng(sum(map(ord, name))))


def _same(a, b) -> None:
    for name in ARRAYS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.volume == b.volume and a.force_threshold == b.force_threshold
    assert (a.rests is None) == (b.rests is None)
    if a.rests is not None:
        assert np.array_equal(a.rests.goal_elements(), b.rests.goal_elements())
        assert np.array_equal(a.rests.in_stable_rest(), b.rests.in_stable_rest())


@pytest.mark.parametrize("name", list(CASES))
def test_shared_pass_equals_separate_calls(name):
    # fresh meshes for each side: the wall-frame cache of one cannot serve the other
    tri, force, valid, options = _case(name)
    goals = [StableGoal(OBJECT_RADIUS), PINNED_GOAL, PalmGoal(OBJECT_RADIUS)]
    shared = acquisition_regions(None, force, goals, valid=valid, triangulation=tri, **options)
    tri2, force2, valid2, _ = _case(name)
    for goal, region in zip(goals, shared):
        _same(acquisition_region(None, force2, goal, valid=valid2, triangulation=tri2, **options), region)
    with np.load(DATA) as pinned:
        assert np.array_equal(shared[1].successor, pinned[f"{name}/successor"])
        assert np.array_equal(shared[1].exits, pinned[f"{name}/exits"])
        assert np.array_equal(shared[1].held, pinned[f"{name}/held"])


def test_goals_with_other_friction_get_their_own_pass():
    """A frictional stable goal does not share the frictionless paper goal's streamlines, and still matches."""
    tri, force, valid, options = _case("palm_grid")
    goals = [StableGoal(OBJECT_RADIUS, friction=0.5), PINNED_GOAL]
    shared = acquisition_regions(None, force, goals, valid=valid, triangulation=tri, **options)
    tri2, force2, valid2, _ = _case("palm_grid")
    for goal, region in zip(goals, shared):
        _same(acquisition_region(None, force2, goal, valid=valid2, triangulation=tri2, **options), region)
    assert not np.array_equal(shared[0].held, shared[1].held)  # friction holds where sliding does not


def test_cut_streamlines_are_the_stopped_ones():
    """successors_sharing's extra results are successors() with the mask added to the stop set."""
    tri, force, valid, _ = _case("sobol")
    moving = valid[tri.simplices].all(axis=1) & (np.linalg.norm(force[tri.simplices].mean(axis=1), axis=1) > 1e-3)
    ef = force[tri.simplices].mean(axis=1)
    rng = np.random.default_rng(5)
    masks = (rng.random(tri.n_elements) < 0.05, tri.centroids[:, 2] < OBJECT_RADIUS + 0.01)
    base, extra = successors_sharing(tri, ef, moving, stop=~moving, lookahead=8, also_stop=masks)
    for got, want in zip(base, successors(tri, ef, moving, stop=~moving, lookahead=8)):
        assert np.array_equal(got, want)
    for mask, result in zip(masks, extra):
        for got, want in zip(result, successors(tri, ef, moving, stop=~moving | mask, lookahead=8)):
            assert np.array_equal(got, want)
    assert any(not np.array_equal(r[0], base[0]) for r in extra)  # the masks cut some streamlines
