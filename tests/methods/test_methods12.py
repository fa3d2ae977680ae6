"""Methods 1 (direct test) and 2 (pull-out test) on real MuJoCo simulations."""

import math

import numpy as np
import pytest

from handeval import with_layout
from handeval.design import DesignError
from handeval.methods import direct_test, hemisphere_directions, pullout_test
from handeval.methods.direct import ACQUIRED, FAILED, MISSED, hand_reach
from handeval.methods.motion import FLAG_INFEASIBLE
from handeval.region import PalmGoal
from tests.tolerances import PULLOUT_BRACKET_RTOL, UNTOUCHED_DRIFT_M

RADIUS = 0.04


@pytest.fixture(scope="module")
def wide_hand(paper_design):
    # s = 50 mm > object radius + finger radius: a 40 mm sphere can sit on the palm.
    return with_layout(paper_design, math.radians(120), 0.05)


@pytest.fixture(scope="module")
def direct_result(wide_hand):
    reach = hand_reach(wide_hand, RADIUS)
    starts = np.array(
        [
            [0.0, 0.0, RADIUS + 0.001],  # at the palm seat
            [reach + 0.05, 0.0, 0.05],  # beyond every finger's reach
            [0.05, 0.0, 0.06],  # overlapping finger 0 at rest
        ]
    )
    return direct_test(wide_hand, object_radius=RADIUS, starts=starts)


def test_start_at_palm_seat_is_acquired(direct_result):
    assert direct_result.outcome[0] == ACQUIRED
    goal = PalmGoal(RADIUS)
    assert goal.contains(direct_result.final_position[:1], np.zeros(3), np.array([0.0, 0.0, 1.0]))[0]
    assert direct_result.finger_contact[0].any()


def test_start_beyond_reach_is_not_acquired(direct_result):
    assert direct_result.outcome[1] == MISSED
    assert not direct_result.touched[1]
    drift = np.abs(direct_result.final_position[1] - direct_result.starts[1]).max()
    assert drift <= UNTOUCHED_DRIFT_M


def test_overlapping_start_fails_with_reason(direct_result):
    assert direct_result.outcome[2] == FAILED
    assert direct_result.reason[2] == "infeasible-start"
    assert direct_result.flags[2] & FLAG_INFEASIBLE


def test_direct_rejects_bad_starts(wide_hand):
    with pytest.raises(DesignError, match="starts"):
        direct_test(wide_hand, object_radius=RADIUS, starts=np.zeros((2, 2)))
    with pytest.raises(DesignError, match="medium"):
        direct_test(wide_hand, object_radius=RADIUS, starts=np.zeros((1, 3)), medium="honey")


def test_hemisphere_directions_are_unit_and_above_palm():
    d = hemisphere_directions(17)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, rtol=1e-14)
    assert (d[:, 2] > 0).all()
    assert d[0, 2] == d[:, 2].max()


@pytest.fixture(scope="module")
def normal_pulls(paper_design):
    # The paper hand (s = 30 mm) with its smallest sphere, 20 mm, pulled along the palm normal.
    normal = np.array([[0.0, 0.0, 1.0]])
    return [pullout_test(paper_design, object_radius=0.02, directions=normal, friction=mu) for mu in (0.0, 1.0)]


def test_pullout_force_along_normal_positive_and_finite(normal_pulls):
    for result in normal_pulls:
        force = result.pullout_force[0]
        assert np.isfinite(force) and force > 0
        assert result.status[0] == 0  # pulled out
        # the bracket [held, released] is as narrow as the schedule says
        assert result.pullout_force[0] < result.release_force[0] <= force * (1 + PULLOUT_BRACKET_RTOL) * (1 + 1e-12)
        held = np.isfinite(result.curve_force[0])
        assert result.curve_force[0, held].max() == force


def test_pullout_force_larger_with_friction(normal_pulls):
    frictionless, frictional = normal_pulls
    assert frictional.pullout_force[0] > frictionless.pullout_force[0] * (1 + 2 * PULLOUT_BRACKET_RTOL)
