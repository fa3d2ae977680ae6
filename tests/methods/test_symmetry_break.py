"""Method 1's symmetry break: a start on the palm axis of a symmetric hand must not stay at an unstable seat."""

from __future__ import annotations

import math

import numpy as np
import pytest

from handeval import load_design, with_layout
from handeval.design import DesignError
from handeval.methods.compare import SYMMETRY_BREAK
from handeval.methods.direct import ACQUIRED, EJECTED, direct_test, release_offsets


def test_release_offsets_lie_in_the_palm_plane_at_the_distance_and_repeat():
    a, b = release_offsets(50, 2e-4, seed=3), release_offsets(50, 2e-4, seed=3)
    assert np.array_equal(a, b)
    assert np.allclose(np.linalg.norm(a, axis=1), 2e-4, rtol=1e-12) and np.all(a[:, 2] == 0)
    assert not np.array_equal(a, release_offsets(50, 2e-4, seed=4))
    assert np.all(release_offsets(5, 0.0) == 0)


def test_a_symmetry_break_of_the_object_radius_or_more_is_refused(examples_dir):
    design = load_design(examples_dir / "paper_hand.toml")
    with pytest.raises(DesignError, match="symmetry_break"):
        direct_test(design, object_radius=0.02, starts=np.array([[0.0, 0.0, 0.03]]), symmetry_break=0.02)


def test_on_axis_starts_leave_the_unstable_seat_once_the_symmetry_is_broken(examples_dir):
    """Paper hand at 120 deg / 70 mm, r = 50 mm, frictionless: the field pushes outward in every
    direction at the seat (docs/methods.md). Released exactly on the axis the sphere stays there
    (nothing breaks the symmetry); released SYMMETRY_BREAK off it, it is ejected, as a real object is."""
    design = with_layout(load_design(examples_dir / "paper_hand.toml"), theta=math.radians(120), spacing=0.07)
    starts = np.array([[0.0, 0.0, 0.0501], [0.0, 0.0, 0.07]])
    exact = direct_test(design, object_radius=0.05, starts=starts)
    broken = direct_test(design, object_radius=0.05, starts=starts, symmetry_break=SYMMETRY_BREAK)
    assert np.all(exact.outcome == ACQUIRED) and np.all(exact.held_on_palm)
    assert np.all(broken.outcome == EJECTED) and not broken.held_on_palm.any()
    assert np.array_equal(broken.starts, starts)  # the result names the nominal starts
