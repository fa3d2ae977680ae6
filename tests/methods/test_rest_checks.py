"""Rests checked by the other method (issue 11): method 3 where method 1's free sphere rests, on real simulations."""

from __future__ import annotations

import numpy as np
import pytest

from handeval.methods import direct_test
from handeval.methods.compare import SYMMETRY_BREAK
from handeval.methods.crossval import load_suite
from handeval.methods.freebody import with_friction
from handeval.methods.rest_checks import REST_BIN_M, SEAT_LIFT_M, method1_rests, method3_at_method1_rests

# The suite's box hand at 100 deg / 70 mm, r = 20 mm, frictionless: the free sphere released on the palm axis at
# x = -20 mm rolls to x = 24.3 mm against the box finger (bench/crossval_rests.py), where the fingers do not meet.
BOX_CASE = "box 100 deg / 70 mm, r 20, mu 0"
BOX_START = np.array([[-0.02, 0.0, 0.04]])


def test_method1_rests_bins_the_ends_and_raises_them_to_the_palm():
    ends = np.array([[0.0243, 0.0, 0.01999], [0.0244, 0.0001, 0.01999], [0.0, 0.03, 0.02], [0.05, 0.05, 0.05]])
    held = np.array([True, True, True, False])
    rests = method1_rests(ends, held, 0.02, 5)
    assert [n for _, n in rests] == [2, 1]  # the two ends within a bin count once, the one not held not at all
    np.testing.assert_allclose(rests[0][0], [0.0243, 0.0, 0.02 + SEAT_LIFT_M])
    assert REST_BIN_M > np.linalg.norm(ends[0, :2] - ends[1, :2])
    assert method1_rests(ends, np.zeros(4, dtype=bool), 0.02, 5) == []


def test_method3_has_no_force_along_the_palm_where_the_free_sphere_rests(examples_dir):
    """Two independent methods agree on an equilibrium: method 1's sphere lies still on the palm, and method 3's
    whole-hand field at that point presses it onto the palm with (almost) nothing along it."""
    _, cases = load_suite(examples_dir / "crossval_suite.toml")
    case = next(c for c in cases if c.name == BOX_CASE)
    hand = with_friction(case.design, case.friction)
    m1 = direct_test(hand, object_radius=case.radius, starts=BOX_START, friction=case.friction, symmetry_break=SYMMETRY_BREAK)
    assert m1.held_on_palm[0]
    (check,) = method3_at_method1_rests(hand, case.radius, m1.final_position, m1.held_on_palm, count=3)
    assert check.status == 0 and check.weight == 1
    assert check.into_palm > 10.0  # N: the finger presses the sphere onto the palm
    # Along the palm method 1's sphere is at rest (drag only); method 3's force there is a fraction of a percent of
    # the pressing force (0.01 against 19 N measured), where a field that disagrees gives 5-50 N.
    assert check.along_palm < 0.02 * check.into_palm
    assert check.position[0] == pytest.approx(0.0243, abs=0.002)
