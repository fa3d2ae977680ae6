"""Equations (2)-(4) of the coupled tendon against values computed by hand.

The geometry x_gap = 60 mm, y_gap = 40 mm makes the initial gap a 3-4-5
triangle: L_gap0 = sqrt(60^2 + 4 * 40^2) = 100 mm, sin(theta0) = 0.6,
cos(theta0) = 0.8. The poses below take up 25 mm and 37.5 mm more tendon, so
L_gap = 75 mm (sin 0.8, cos 0.6) and 62.5 mm (sin 0.96, cos 0.28, a 7-24-25
triangle), then exactly the travel (L_gap = x_gap) and beyond it.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from handeval import load_design
from handeval.design import DesignError
from handeval.model.transmission import CoupledTendon, actuator_force, gap_angle, tension_from_force
from tolerances import TRANSMISSION_RTOL

F_ACT = 10.0
R = (0.0125, 0.00875, 0.0035)
LOWER = (0.0, -math.radians(20.0), 0.0)


@pytest.fixture
def tendon() -> CoupledTendon:
    return CoupledTendon(x_gap=0.06, y_gap=0.04, pulley_radii=R, lower_limits=LOWER, rest_pose=(0.0, 0.0, 0.0), c=0.005)


def test_initial_gap_and_total_length(tendon):
    assert tendon.initial_gap == pytest.approx(0.1, rel=TRANSMISSION_RTOL)
    # rest take-up: both fingers' middle joints sit 20 deg above their lower stop
    rest_take_up = 2 * 0.00875 * math.radians(20.0)
    assert tendon.rest_take_up == pytest.approx(rest_take_up, rel=TRANSMISSION_RTOL)
    assert tendon.total_length == pytest.approx(0.1 + 0.005 + rest_take_up, rel=TRANSMISSION_RTOL)
    assert tendon.travel == pytest.approx(0.04, rel=TRANSMISSION_RTOL)
    rest = np.zeros((2, 3))
    assert float(tendon.gap_length(rest)) == pytest.approx(0.1, rel=TRANSMISSION_RTOL)
    state = tendon.state(rest, F_ACT)
    assert float(state.theta) == pytest.approx(math.asin(0.6), rel=TRANSMISSION_RTOL)
    assert float(state.tension) == pytest.approx(F_ACT / (2 * 0.8), rel=TRANSMISSION_RTOL)  # 6.25 N
    assert not bool(state.at_travel_limit)


def test_closed_pose(tendon):
    # both base joints at 1 rad: take-up 2 * 12.5 mm = 25 mm -> L_gap = 75 mm
    q = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    state = tendon.state(q, F_ACT)
    assert float(state.gap_length) == pytest.approx(0.075, rel=TRANSMISSION_RTOL)
    assert float(state.theta) == pytest.approx(math.asin(0.8), rel=TRANSMISSION_RTOL)
    assert float(state.tension) == pytest.approx(F_ACT / (2 * 0.6), rel=TRANSMISSION_RTOL)  # 8.333 N
    assert float(state.travel_left) == pytest.approx(0.015, rel=TRANSMISSION_RTOL)
    # flat qpos order (finger-major) gives the same
    assert float(tendon.gap_length(q.ravel())) == pytest.approx(0.075, rel=TRANSMISSION_RTOL)


def test_approach_to_travel_limit(tendon):
    # finger 1's middle joint adds 12.5 mm more: L_gap = 62.5 mm, cos(theta) = 0.28
    near = np.array([[1.0, 0.0, 0.0], [1.0, 0.0125 / 0.00875, 0.0]])
    state = tendon.state(near, F_ACT)
    assert float(state.gap_length) == pytest.approx(0.0625, rel=TRANSMISSION_RTOL)
    assert math.cos(float(state.theta)) == pytest.approx(0.28, rel=1e-9)
    assert float(state.tension) == pytest.approx(F_ACT / (2 * 0.28), rel=TRANSMISSION_RTOL)  # 17.857 N
    # along the way T rises monotonically and without bound
    gaps = 0.06 * (1.0 + np.logspace(-1, -9, 9))
    tensions = tension_from_force(F_ACT, gaps, 0.06)
    assert np.all(np.diff(tensions) > 0)
    assert tensions[-1] > 1e4 * F_ACT
    # eq. (3) recovers F_act from T everywhere before the limit
    np.testing.assert_allclose(actuator_force(tensions, gaps, 0.06), F_ACT, rtol=1e-6)


def test_at_and_beyond_travel_limit(tendon):
    # 2.5 mm more at finger 1's distal joint: the take-up is the whole 40 mm travel
    at = np.array([[1.0, 0.0, 0.0], [1.0, 0.0125 / 0.00875, 0.0025 / 0.0035]])
    beyond = at + np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.1]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no division by zero, no invalid value
        with np.errstate(all="raise"):
            states = [tendon.state(q, F_ACT) for q in (at, beyond)]
            clipped = tendon.clipped_tension(tendon.take_up(np.stack([at, beyond])), F_ACT, 200.0)
    for state in states:
        assert bool(state.at_travel_limit)
        assert float(state.tension) == math.inf
        assert float(state.theta) == pytest.approx(math.pi / 2, rel=TRANSMISSION_RTOL)
    assert float(states[0].travel_left) == pytest.approx(0.0, abs=1e-15)
    assert float(states[1].travel_left) == pytest.approx(-0.1 * 0.0035, rel=1e-9)
    np.testing.assert_array_equal(clipped, [200.0, 200.0])
    # eq. (3) at the limit: a straight span carries no actuator force (cos 90 deg, to round-off)
    assert abs(float(actuator_force(5.0, 0.06, 0.06))) < 1e-15


def test_virtual_work():
    """T dL_gap = F_act dy with y the V's depth: (3) is the statics of the actuator pulley."""
    x = 0.06
    gaps = np.linspace(0.065, 0.12, 12)
    depth = lambda L: 0.5 * np.sqrt(L**2 - x**2)  # noqa: E731
    h = 1e-7
    dy_dL = (depth(gaps + h) - depth(gaps - h)) / (2 * h)
    np.testing.assert_allclose(tension_from_force(F_ACT, gaps, x), F_ACT * dy_dL, rtol=1e-7)
    np.testing.assert_allclose(np.sin(gap_angle(gaps, x)), x / gaps, rtol=TRANSMISSION_RTOL)


def test_c_only_shifts_total_length(tendon):
    q = np.array([[0.3, 0.2, 0.1], [0.5, -0.1, 0.4]])
    other = CoupledTendon(x_gap=0.06, y_gap=0.04, pulley_radii=R, lower_limits=LOWER, rest_pose=(0, 0, 0), c=0.0)
    assert float(other.gap_length(q)) == pytest.approx(float(tendon.gap_length(q)), rel=TRANSMISSION_RTOL)
    assert tendon.total_length - other.total_length == pytest.approx(0.005, rel=1e-9)


def test_from_design(examples_dir):
    design = load_design(examples_dir / "planar_coupled.toml")
    tendon = CoupledTendon.from_design(design)
    coupling = design.actuator.coupling
    assert tendon.initial_gap == pytest.approx(math.hypot(coupling.x_gap, 2 * coupling.y_gap), rel=TRANSMISSION_RTOL)
    assert tendon.n_fingers == 2
    np.testing.assert_array_equal(tendon.coefficients, np.tile(design.finger.pulley_radii, 2))
    with pytest.raises(DesignError, match="actuator.transmission"):
        CoupledTendon.from_design(load_design(examples_dir / "paper_hand.toml"))
    with pytest.raises(DesignError, match="q"):
        tendon.take_up(np.zeros(5))
