"""Acquisition regions of synthetic fields with known answers (issue 4)."""

from __future__ import annotations

import numpy as np
import pytest
from region_fields import (
    GOAL_RADIUS,
    OBJECT_RADIUS,
    ball_measure,
    random_rotation,
    scatter_box,
    seat,
    sink_field,
    sink_grid,
)
from tolerances import (
    REGION_BALL_RICHARDSON_RTOL,
    REGION_BALL_RTOL,
    REGION_CONVERGENCE_RTOL,
    REGION_ROTATION_GRID_RTOL,
    REGION_ROTATION_SCATTERED_RTOL,
)

import handeval
from handeval.region import PalmGoal, Triangulation, acquisition_region, scattered_points

GOAL = PalmGoal(OBJECT_RADIUS, radius=GOAL_RADIUS, clearance=GOAL_RADIUS)


def sink_volume(d: int, per_radius: int) -> float:
    pts = sink_grid(d, per_radius)
    return acquisition_region(pts, sink_field(pts), GOAL).volume


def test_public_names():
    assert handeval.acquisition_region is acquisition_region
    assert handeval.Region is handeval.region.Region


def test_sink_disc_2d_fine():
    """2-D: the region of a sink of radius R_c converges to the disc of radius R_c."""
    v = sink_volume(2, 40)
    assert abs(v / ball_measure(2) - 1) < REGION_BALL_RTOL


def test_sink_converges_2d():
    """Halving the spacing changes the area by at most 5%, and the error shrinks."""
    v20, v40 = sink_volume(2, 20), sink_volume(2, 40)
    assert abs(v40 / v20 - 1) < REGION_CONVERGENCE_RTOL
    assert abs(v40 - ball_measure(2)) < abs(v20 - ball_measure(2))


def test_sink_ball_3d():
    """3-D: the region converges to the ball, within 5% at h = R_c/40.

    The region overshoots the ball by about one element layer (the elements
    with a vertex inside it), an O(h) error: measured +16.3% at h = R_c/10,
    +8.24% at R_c/20, +5.61% at R_c/30 and +4.18% at R_c/40 (3.6 million
    elements, about 12 s on 2 cores). Its Richardson limit is the ball.
    """
    exact = ball_measure(3)
    v10, v20, v40 = sink_volume(3, 10), sink_volume(3, 20), sink_volume(3, 40)
    assert v10 > v20 > v40 > exact  # overshoot by a shrinking boundary layer
    assert abs(v40 / exact - 1) < REGION_BALL_RTOL
    assert abs((2 * v40 - v20) / exact - 1) < REGION_BALL_RICHARDSON_RTOL


def test_region_is_within_the_sink_support():
    pts = sink_grid(3, 8)
    reg = acquisition_region(pts, sink_field(pts), GOAL)
    # Every region element has a vertex inside the ball (else its force is 0).
    inside = np.linalg.norm(pts - seat(3), axis=1) < 0.03
    has_inside = inside[reg.triangulation.simplices].any(axis=1)
    assert np.all(has_inside[reg.reaches_goal & ~reg.goal])
    # And every element with all vertices inside reaches the goal.
    assert np.all(reg.reaches_goal[inside[reg.triangulation.simplices].all(axis=1)])


@pytest.mark.parametrize("d", [2, 3])
def test_field_pointing_away_gives_goal_only(d):
    pts = sink_grid(d, 6)
    away = -sink_field(pts, radius=np.inf)
    reg = acquisition_region(pts, away, GOAL)
    assert reg.goal_count > 0
    np.testing.assert_array_equal(reg.reaches_goal, reg.goal)
    assert reg.volume == pytest.approx(reg.goal_volume, rel=1e-12)
    assert reg.exits.sum() > 0  # the hull elements' rays leave the mesh


@pytest.mark.parametrize("d", [2, 3])
def test_zero_field_gives_goal_only(d):
    pts = sink_grid(d, 6)
    reg = acquisition_region(pts, np.zeros_like(pts), GOAL)
    assert reg.goal_count > 0
    np.testing.assert_array_equal(reg.reaches_goal, reg.goal)
    assert reg.n_sinks == reg.n_elements


def test_point_mask_goal():
    """A point mask: goal elements are those whose vertices are all goal points."""
    pts = sink_grid(2, 6)
    mask = np.linalg.norm(pts - seat(2), axis=1) <= 0.011
    reg = acquisition_region(pts, sink_field(pts), mask)
    np.testing.assert_array_equal(reg.goal, mask[reg.triangulation.simplices].all(axis=1))
    assert reg.count > reg.goal_count


def test_uniform_field_towards_goal_strip_reaches_everything():
    ax = np.linspace(0.0, 0.1, 11)
    pts = handeval.region.lattice_points(ax, ax, ax)
    goal = pts[:, 0] <= 0.01 + 1e-12
    force = np.tile([-1.0, 0.2, 0.1], (len(pts), 1))
    reg = acquisition_region(pts, force, goal)
    # Elements at the +y/+z hull may exit before reaching x = 0; all others flow in.
    assert reg.count + int(reg.exits.sum()) >= 0.5 * reg.n_elements
    force = np.tile([-1.0, 0.0, 0.0], (len(pts), 1))
    reg = acquisition_region(pts, force, goal)
    assert reg.count == reg.n_elements


@pytest.mark.parametrize("kind", ["grid", "scattered"])
def test_rotation_invariance(kind):
    """Rotating points, forces and palm frame together keeps the volume (grid: within the artefact)."""
    rng = np.random.default_rng(7)
    if kind == "grid":
        pts = sink_grid(3, 8)
        tol = REGION_ROTATION_GRID_RTOL
    else:
        pts = scatter_box(3, 4000, seed=11)
        tol = REGION_ROTATION_SCATTERED_RTOL
    force = sink_field(pts)
    base = acquisition_region(pts, force, GOAL)
    rot = random_rotation(3, rng)
    turned = acquisition_region(
        pts @ rot.T, force @ rot.T, GOAL, palm_normal=rot @ [0.0, 0.0, 1.0], palm_center=np.zeros(3)
    )
    assert turned.volume == pytest.approx(base.volume, rel=tol)


def test_invalid_points_are_excluded_not_sinks():
    pts = sink_grid(3, 6)
    force = sink_field(pts)
    valid = np.linalg.norm(pts - (seat(3) + [0.015, 0.0, 0.0]), axis=1) > 0.008  # an obstacle
    force[~valid] = np.nan  # allowed where invalid
    reg = acquisition_region(pts, force, GOAL, valid=valid)
    full = acquisition_region(pts, sink_field(pts), GOAL)
    excluded = ~valid[reg.triangulation.simplices].all(axis=1)
    np.testing.assert_array_equal(reg.excluded, excluded)
    assert reg.n_excluded > 0 and reg.n_invalid_points == int((~valid).sum())
    assert not np.any(reg.reaches_goal & reg.excluded)
    assert not np.any(reg.sink & reg.excluded)
    assert not np.any(reg.goal & reg.excluded)
    assert reg.count < full.count
    assert reg.summary()["n_excluded"] == reg.n_excluded


def test_sink_threshold_is_relative_and_overridable():
    pts = sink_grid(2, 6)
    force = sink_field(pts)
    weak = force.copy()
    far = np.linalg.norm(pts - seat(2), axis=1) > 0.02
    weak[far] *= 1e-4  # below the default 1e-3 of the force scale
    reg = acquisition_region(pts, weak, GOAL)
    assert reg.force_threshold == pytest.approx(handeval.region.SINK_RTOL * 1.0)
    loose = acquisition_region(pts, weak, GOAL, sink_atol=0.0)
    assert loose.force_threshold == 0.0
    assert loose.count > reg.count
    scaled = acquisition_region(pts, 250.0 * weak, GOAL)  # relative threshold: scale-free
    np.testing.assert_array_equal(scaled.reaches_goal, reg.reaches_goal)


def test_prebuilt_triangulation_gives_the_same_region():
    pts = scatter_box(3, 1500, seed=2)
    tri = Triangulation(pts)
    a = acquisition_region(pts, sink_field(pts), GOAL)
    b = acquisition_region(None, sink_field(pts), GOAL, triangulation=tri)
    np.testing.assert_array_equal(a.reaches_goal, b.reaches_goal)
    np.testing.assert_array_equal(a.successor, b.successor)
    assert b.triangulation is tri


def test_qhull_grid_with_flat_elements_agrees_with_kuhn():
    """Qhull splits grid cells with flat elements; the flat-element rule keeps the flow going."""
    pts = sink_grid(3, 8)
    qhull = acquisition_region(pts, sink_field(pts), GOAL, triangulation=Triangulation(pts, method="delaunay"))
    kuhn = acquisition_region(pts, sink_field(pts), GOAL)
    assert qhull.triangulation.flat.sum() > 0 and kuhn.triangulation.flat.sum() == 0
    assert qhull.volume == pytest.approx(kuhn.volume, rel=REGION_ROTATION_GRID_RTOL)


def test_scattered_points_reproducible():
    box = [[0, 1], [0, 2], [0, 3]]
    for method in ("sobol", "halton", "random"):
        a = scattered_points(box, 100, seed=5, method=method)
        b = scattered_points(box, 100, seed=5, method=method)
        np.testing.assert_array_equal(a, b)
        assert a.shape == (100, 3)
        assert np.all(a >= 0) and np.all(a <= [1, 2, 3])
        assert not np.array_equal(a, scattered_points(box, 100, seed=6, method=method))
    withc = scattered_points(box, 100, seed=5, corners=True)
    assert len(withc) == 108
