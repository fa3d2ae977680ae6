"""Successors along streamlines (look-ahead) and sliding along walls (the palm, fingers at rest)."""

from __future__ import annotations

import numpy as np
import pytest
from region_fields import OBJECT_RADIUS, scatter_box
from tolerances import REGION_DRIFT_RTOL

from handeval.design import DesignError
from handeval.region import PalmGoal, Triangulation, acquisition_region, lattice_points, scattered_points
from handeval.region.successor import exit_faces

H = 0.005  # m: grid spacing of these tests


def palm_grid(z_low: float = OBJECT_RADIUS, half: float = 0.05, top: float = 0.09) -> np.ndarray:
    """A grid over the palm, its lowest layer at ``z_low`` (m); the palm plane z = 0."""
    ax = np.arange(-half, half + H / 2, H)
    return lattice_points(ax, ax, np.arange(z_low, top + H / 2, H))


def inward_and_down(points: np.ndarray, slope: float) -> np.ndarray:
    """Force pressing the object onto the palm, tilted towards the palm axis by ``slope`` (tangent). (n, 3) N."""
    rho = np.linalg.norm(points[:, :2], axis=1)
    out = np.zeros_like(points)
    out[:, :2] = -slope * points[:, :2] / np.maximum(rho, 1e-12)[:, None]
    out[:, 2] = -1.0
    return out


GOAL = PalmGoal(OBJECT_RADIUS, radius=0.01, clearance=0.5 * H)


def test_object_pressed_onto_the_palm_off_centre_slides_into_the_goal():
    """A frictionless object pushed into the palm and inward moves along the palm to its centre.

    The force points down (into the palm) and slightly inward: every path
    reaches the palm far from the goal. Without sliding (the paper's rule) it
    leads nowhere there and the region is little more than the column above the
    goal; with the palm's reaction removing the normal part, the object slides
    inward along the palm, so every element reaches the goal.
    """
    pts = palm_grid()
    force = inward_and_down(pts, slope=0.3)
    paper = acquisition_region(pts, force, GOAL, slide=False, lookahead=1)
    sliding = acquisition_region(pts, force, GOAL)
    assert paper.count < 0.5 * paper.n_elements
    assert paper.exits.sum() > 0  # lost through the palm (the hull face at z = r)
    assert sliding.count == sliding.n_elements
    assert sliding.wall.any() and not sliding.exits.any()


def test_palm_below_the_lowest_feasible_height_is_a_wall_too():
    """Points under z = r (the object would cut the palm) are invalid; their faces are walls alike."""
    pts = palm_grid(z_low=OBJECT_RADIUS - 2 * H)
    valid = pts[:, 2] >= OBJECT_RADIUS - 1e-12
    force = inward_and_down(pts, slope=0.3)
    reg = acquisition_region(pts, force, GOAL, valid=valid)
    feasible = ~reg.excluded
    assert np.all(reg.reaches_goal[feasible])
    paper = acquisition_region(pts, force, GOAL, valid=valid, slide=False)
    assert paper.count < 0.5 * feasible.sum()


def test_straight_into_the_palm_holds_the_object_where_it_lands():
    """No tangential force: the palm's reaction balances it, the object stays (held), off the goal."""
    pts = palm_grid()
    force = inward_and_down(pts, slope=0.0)
    reg = acquisition_region(pts, force, GOAL)
    assert reg.held.sum() > 0
    rho = np.linalg.norm(reg.centroids[:, :2], axis=1)
    # What falls onto the goal disc reaches it; what lands beyond it stays there.
    assert np.all(reg.reaches_goal[rho < 0.01 - 2 * H])
    assert not np.any(reg.reaches_goal[rho > 0.01 + 2 * H])


def test_outward_on_the_palm_leads_away_from_the_goal():
    """Pressed onto the palm and pushed outward, the object slides off: sliding adds nothing."""
    pts = palm_grid()
    force = inward_and_down(pts, slope=-0.3)
    reg = acquisition_region(pts, force, GOAL)
    no_slide = acquisition_region(pts, force, GOAL, slide=False)
    np.testing.assert_array_equal(reg.reaches_goal, no_slide.reaches_goal)
    assert reg.count > reg.goal_count  # the cone above the goal disc, falling onto it


@pytest.mark.parametrize("kind", ["grid", "scattered"])
def test_streamline_keeps_a_small_tilt_that_the_paper_rule_loses(kind):
    """A uniform force tilted by 0.2 (tangent): what reaches the goal at height z lies 0.2 z upstream.

    The exact motion is a straight line: the region is the oblique column over
    the goal disc, its axis at x = -0.2 (z - r). The paper's rule restarts at a
    centroid after each element: on a grid a slightly tilted force keeps
    leaving through the floor, so the column stands upright (the tilt is
    lost); the look-ahead streamline keeps it.
    """
    slope = 0.2
    if kind == "grid":
        ax = np.arange(-0.06, 0.06 + H / 2, H)
        pts = lattice_points(ax, ax[np.abs(ax) <= 0.03 + 1e-12], np.arange(OBJECT_RADIUS, 0.12 + H / 2, H))
    else:
        # Sobol points over the palm and a 2-D Sobol layer on the palm plane z = r (as
        # handeval.study.runner.hand_point_set makes them): without the layer the mesh's
        # floor is a few huge slivers between the box corners.
        box = [[-0.06, 0.06], [-0.03, 0.03]]
        bulk = scattered_points(box + [[OBJECT_RADIUS, 0.12]], 12000, seed=4, corners=True)
        floor = np.column_stack([scattered_points(box, 700, seed=5), np.full(700, OBJECT_RADIUS)])
        pts = np.concatenate([bulk, floor])
    force = np.tile([slope, 0.0, -1.0], (len(pts), 1))
    goal = PalmGoal(OBJECT_RADIUS, radius=0.015, clearance=H)

    def axis_drift(reg):
        c = reg.centroids
        high = reg.reaches_goal & (c[:, 2] > OBJECT_RADIUS + 0.03)
        weights = reg.element_volume[high]
        x = np.average(c[high, 0], weights=weights)
        height = np.average(c[high, 2], weights=weights) - OBJECT_RADIUS
        return x / (-slope * height)  # 1 when the column leans along the force

    # No sliding: on the palm the object would slide along x through the goal disc.
    streamline = acquisition_region(pts, force, goal, slide=False)
    assert axis_drift(streamline) == pytest.approx(1.0, rel=REGION_DRIFT_RTOL)
    if kind == "grid":
        paper = acquisition_region(pts, force, goal, slide=False, lookahead=1)
        assert abs(axis_drift(paper)) < 0.5


def test_one_crossing_without_walls_is_the_paper_rule():
    """lookahead=1, slide=False: the successor is the neighbour across the face the centroid's ray leaves."""
    pts = scatter_box(3, 1200, seed=8)
    rng = np.random.default_rng(3)
    force = rng.standard_normal(pts.shape)
    valid = rng.random(len(pts)) > 0.05
    reg = acquisition_region(pts, force, GOAL, valid=valid, slide=False, lookahead=1, sink_atol=0.0)
    tri = reg.triangulation
    moving = np.flatnonzero(~reg.excluded & ~reg.sink)
    faces = exit_faces(tri, reg.element_force[moving], moving)
    np.testing.assert_array_equal(reg.successor[moving], tri.neighbors[moving, faces])
    assert not reg.wall.any() and not reg.held.any()


def test_walls_are_the_faces_to_excluded_elements_and_the_palm_hull():
    pts = palm_grid(z_low=OBJECT_RADIUS - H)
    valid = pts[:, 2] >= OBJECT_RADIUS - 1e-12
    tri = Triangulation(pts)
    reg = acquisition_region(None, np.zeros_like(pts), GOAL, valid=valid, triangulation=tri)
    nb = tri.neighbors
    to_excluded = (nb >= 0) & reg.excluded[np.maximum(nb, 0)] & ~reg.excluded[:, None]
    np.testing.assert_array_equal(reg.wall, to_excluded)  # the palm hull (z = r - H) is below r: no wall
    on_palm = acquisition_region(pts[valid], np.zeros((valid.sum(), 3)), GOAL)
    hull_low = (on_palm.triangulation.neighbors < 0) & on_palm.wall
    assert hull_low.sum() == 2 * (len(np.unique(pts[:, 0])) - 1) ** 2  # the z = r face: 2 triangles per cell
    with pytest.raises(DesignError, match="lookahead"):
        acquisition_region(pts, np.zeros_like(pts), GOAL, lookahead=0)
