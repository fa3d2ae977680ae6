"""Constraints: the free closing path (closed form) and finger-finger contact found by MuJoCo's collision."""

from __future__ import annotations

import math

import numpy as np

from handeval.design.layout import paper_layout
from handeval.optimize.constraints import closing_contact, closing_path, design_violations
from handeval.optimize.problem import Constraints


def test_closing_path_is_the_spring_balance_clipped_to_the_limits(paper_design):
    path = closing_path(paper_design, poses=5)
    finger = paper_design.finger
    assert np.allclose(path[0], finger.rest_pose)  # no tension: the springs hold the rest pose
    tension = paper_design.actuator.force / 4  # the second pose
    for j, joint in enumerate(finger.joints):
        balance = joint.springref + joint.pulley_radius * tension / joint.stiffness  # k (q - q_ref) = r T
        assert math.isclose(path[1, j], min(max(balance, joint.lower), joint.upper))
    # at 40 N the first two joints reach their upper limits; the distal one balances at r T / k = 1.4 rad
    assert np.allclose(path[-1], [finger.upper_limits[0], finger.upper_limits[1], 0.0035 * 40 / 0.1])


def test_finger_contact_at_rest_and_while_closing(paper_design):
    together = paper_design.replace(fingers=paper_layout(math.radians(120), 0.0))  # every base at the centre
    assert closing_contact(together, poses=1) != ""
    apart = paper_design.replace(fingers=paper_layout(math.radians(120), 0.03))
    assert closing_contact(apart, poses=1) == ""  # the paper layout: clear at rest
    assert closing_contact(apart) != ""  # but the closed fingers meet near the palm centre
    wide = paper_design.replace(fingers=paper_layout(math.radians(120), 0.3))  # bases 300 mm out: never meet
    assert closing_contact(wide) == ""


def test_length_and_force_limits(paper_design):
    assert design_violations(paper_design, Constraints(total_length_max=0.125, actuator_force_max=40.0)) == []
    reasons = design_violations(paper_design, Constraints(total_length_max=0.12, actuator_force_max=30.0))
    assert len(reasons) == 2 and "finger length 125 mm" in reasons[0] and "actuator force 40 N" in reasons[1]
