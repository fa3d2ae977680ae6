"""The linear-time reachability equals the paper's literal Eq. (1) closure (issue 4)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from handeval.region import Triangulation, acquisition_region, closure_eq1, reaches_goal, reaches_goal_eq1
from handeval.region.reach import adjacency


def random_case(rng: np.random.Generator, d: int, n_points: int, kind: str):
    pts = rng.random((n_points, d))
    if kind == "random":
        force = rng.standard_normal((n_points, d))
        force[rng.random(n_points) < 0.1] = 0.0  # some sinks
    elif kind == "sink":
        force = 0.5 - pts + 0.3 * rng.standard_normal((n_points, d))
    else:  # swirl: cycles are common
        c = pts - 0.5
        force = np.zeros_like(pts)
        force[:, 0], force[:, 1] = -c[:, 1], c[:, 0]
        force -= 0.05 * c
    goal = np.linalg.norm(pts - 0.5, axis=1) < 0.2
    valid = rng.random(n_points) > 0.03
    return pts, force, goal, valid


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("kind", ["random", "sink", "swirl"])
def test_fast_path_equals_eq1_on_random_meshes(d, kind):
    rng = np.random.default_rng(100 * d + len(kind))
    checked = reached_off_goal = moving_lost = 0
    for n_points in (12, 60, 200, 320 if d == 3 else 1000):
        pts, force, goal, valid = random_case(rng, d, n_points, kind)
        tri = Triangulation(pts)
        assert tri.n_elements <= 2000
        reg = acquisition_region(pts, force, goal, valid=valid, triangulation=tri)
        oracle = reaches_goal_eq1(reg.successor, reg.goal)
        np.testing.assert_array_equal(reg.reaches_goal, oracle)
        checked += tri.n_elements
        reached_off_goal += int((reg.reaches_goal & ~reg.goal).sum())
        moving_lost += int((~reg.reaches_goal & (reg.successor >= 0)).sum())
    assert checked > 1500
    # Non-trivial cases: paths of length >= 1 into the goal, and moving elements that miss it.
    assert reached_off_goal > 0 and moving_lost > 0


def test_dense_and_sparse_eq1_agree_and_match_hand_example():
    # 0 -> 1 -> 2 (goal), 3 -> 3 is impossible (no self loops), 3 -> 4 -> 3 cycle, 5 sink.
    succ = np.array([1, 2, -1, 4, 3, -1])
    goal = np.array([False, False, True, False, False, False])
    expected = np.array([True, True, True, False, False, False])
    np.testing.assert_array_equal(reaches_goal(succ, goal), expected)
    np.testing.assert_array_equal(reaches_goal_eq1(succ, goal), expected)
    np.testing.assert_array_equal(reaches_goal_eq1(succ, goal, dense=True), expected)
    b, iterations = closure_eq1(adjacency(succ))
    assert iterations == 2  # B1 = A + A^2 adds 0->2, 3->3, 4->4; B2 adds nothing: stop
    assert b[0, 2] and b[0, 1] and b[1, 2] and not b[2, 0]
    assert b[3, 3] and b[4, 4]  # the cycle closes on itself


def test_eq1_closure_on_random_functional_graph():
    rng = np.random.default_rng(3)
    m = 400
    succ = rng.integers(-1, m, size=m)
    succ[succ == np.arange(m)] = -1
    goal = rng.random(m) < 0.05
    np.testing.assert_array_equal(reaches_goal(succ, goal), reaches_goal_eq1(succ, goal))
    # The closure is the transitive closure: b = A + A b.
    a = adjacency(succ)
    b, _ = closure_eq1(a)
    assert ((a @ b + a).astype(bool) != b).nnz == 0
    assert isinstance(b, sp.csr_matrix)


def test_no_goal_means_empty_region():
    succ = np.array([1, -1, 0])
    assert not reaches_goal(succ, np.zeros(3, dtype=bool)).any()
