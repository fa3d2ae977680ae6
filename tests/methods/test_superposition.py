"""Full-hand field against the superposed single-finger field (method 3, fixed object)."""

import math

import numpy as np
import pytest

from handeval.design import FingerPlacement, Palm
from handeval.methods.superposition import fingers_interfere, superposition_error
from tests.tolerances import SUPERPOSITION_P95_RTOL

RADIUS = 0.03
SPACING = 0.12


def _grid(*axes):
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([m.ravel() for m in mesh])


@pytest.fixture(scope="module")
def far_apart(paper_design):
    # Two opposed fingers 240 mm apart: they never touch each other, even fully closed.
    return paper_design.replace(
        fingers=(FingerPlacement(0.0, SPACING), FingerPlacement(math.pi, SPACING)), palm=Palm(radius=0.25)
    )


def test_far_apart_fingers_do_not_interfere(far_apart, paper_design):
    assert not fingers_interfere(far_apart)
    # the paper layout's fingers meet at the palm centre when they close without an object
    assert fingers_interfere(paper_design)


def test_full_hand_equals_superposition_when_fingers_are_far_apart(far_apart):
    h = 0.02
    base = far_apart.palm.base_height
    z = np.array([0.05, 0.08])
    # Hand points within finger 0's reach; finger-frame nodes that coincide with them
    # (finger 0: x_f = s - x_h; finger 1: x_f = s + x_h), so interpolation adds no error.
    hand = _grid(np.array([0.04, 0.06, 0.08]), np.array([-h, 0.0, h]), z)
    finger = _grid(np.round(np.arange(0.04, 0.2001, h), 12), np.array([-h, 0.0, h]), z - base)
    error = superposition_error(
        far_apart, object_radius=RADIUS, hand_points=hand, finger_points=finger, tendon_levels=2
    )
    assert error.valid.sum() >= 6
    compared = np.isfinite(error.relative_difference)
    assert compared.sum() >= 3  # finger 0 touches the object at several points
    assert error.p95 <= SUPERPOSITION_P95_RTOL
    assert error.volume_jaccard == 1.0 or error.full_volume == error.superposed_volume
