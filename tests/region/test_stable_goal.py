"""The stable goal: a region counts only paths that come to a stable rest against the palm (issue 11)."""

from __future__ import annotations

import numpy as np
from region_fields import OBJECT_RADIUS
from tolerances import STABLE_BASIN_RTOL

from handeval.region import (
    GOAL_NAMES,
    PalmGoal,
    StableGoal,
    Triangulation,
    acquisition_region,
    goal_for,
    lattice_points,
)

H = 0.0025  # m: grid spacing of the synthetic fields
HALF = 0.03  # m: the grid spans |x|, |y| <= HALF
TOP = 0.03  # m: and z from the seat height up by TOP
PRESS_N = 1.0  # N: every field presses the object onto the palm with this
STIFFNESS = 100.0  # N/m: horizontal force per metre from the rest


def palm_grid(top: float = TOP) -> np.ndarray:
    """(n, 3) m: a grid whose bottom layer is the object resting on the palm (z = object radius)."""
    ax = H * np.arange(-round(HALF / H), round(HALF / H) + 1)
    z = OBJECT_RADIUS + H * np.arange(round(top / H) + 1)
    return lattice_points(ax, ax, z)


def test_goal_names_and_default():
    assert GOAL_NAMES[0] == "stable"
    assert isinstance(goal_for("stable", 0.04), StableGoal)
    assert isinstance(goal_for("paper", 0.04), PalmGoal)


def test_saddle_at_the_seat_holds_nothing_under_the_stable_goal():
    """Inward along x, outward along y: the seat is a saddle. The paper's disc counts anyway."""
    pts = palm_grid()
    force = np.column_stack([-STIFFNESS * pts[:, 0], STIFFNESS * pts[:, 1], np.full(len(pts), -PRESS_N)])
    tri = Triangulation(pts)
    stable = acquisition_region(None, force, StableGoal(OBJECT_RADIUS), triangulation=tri)
    paper = acquisition_region(None, force, PalmGoal(OBJECT_RADIUS), triangulation=tri)
    assert stable.count == 0 and stable.volume == 0.0
    assert paper.goal_count > 0 and paper.volume >= paper.goal_volume > 0
    # The seat's paths leave the sampled space along y: the rests say so.
    fate = stable.rests.fate(paper.goal, tri.volumes)
    leaving = [f for f in fate if f["kind"] == "leaves"]
    assert sum(f["share"] for f in leaving) > 0.9
    # They leave on both sides of the saddle, along y (the start of their last leg is past half-way).
    assert sorted(np.sign(f["position_m"][1]) for f in leaving) == [-1.0, 1.0]
    assert all(abs(f["position_m"][1]) > HALF / 2 > abs(f["position_m"][0]) for f in leaving)


def test_stable_sink_on_the_palm_gives_its_basin():
    """Inward within R_c of the axis, outward beyond it: the basin is the cylinder of radius R_c."""
    pts = palm_grid()
    rc = 0.02
    rho = np.hypot(pts[:, 0], pts[:, 1])
    radial = -STIFFNESS * (1.0 - rho / rc)  # inward inside rc, outward outside
    force = np.column_stack([radial * pts[:, 0], radial * pts[:, 1], np.full(len(pts), -PRESS_N)])
    tri = Triangulation(pts)
    region = acquisition_region(None, force, StableGoal(OBJECT_RADIUS), triangulation=tri)
    cylinder = np.pi * rc**2 * TOP
    assert abs(region.volume / cylinder - 1) < STABLE_BASIN_RTOL
    stable = np.flatnonzero(region.rests.stable)
    assert len(stable) == 1
    assert np.linalg.norm(region.rests.position[stable[0]][:2]) < 2 * H
    # The paper's disc lies inside the basin, so both goals give the same region here.
    paper = acquisition_region(None, force, PalmGoal(OBJECT_RADIUS), triangulation=tri)
    both = (region.reaches_goal & paper.reaches_goal) @ tri.volumes
    either = (region.reaches_goal | paper.reaches_goal) @ tri.volumes
    assert both / either > 1 - STABLE_BASIN_RTOL


def test_sink_off_the_palm_is_not_acquired():
    """Paths that converge on a point 25 mm above the seat rest there, not against the palm."""
    pts = palm_grid(top=0.05)
    center = np.array([0.0, 0.0, OBJECT_RADIUS + 0.025])
    rel = pts - center
    force = -STIFFNESS * rel
    tri = Triangulation(pts)
    region = acquisition_region(None, force, StableGoal(OBJECT_RADIUS), triangulation=tri)
    assert region.count == 0
    rests = region.rests
    main = int(np.argmax(rests.basin_volume))
    assert not rests.at_palm[main] and not rests.leaves[main]
    assert np.linalg.norm(rests.position[main] - center) < 2 * H


def test_stable_sink_in_2d():
    """The planar case (Analysis I) uses the same goal: an inward field on the palm line gives its basin."""
    ax = H * np.arange(-12, 13)
    z = OBJECT_RADIUS + H * np.arange(9)
    pts = lattice_points(ax, z)
    rc = 0.015
    radial = -STIFFNESS * (1.0 - np.abs(pts[:, 0]) / rc)
    force = np.column_stack([radial * pts[:, 0], np.full(len(pts), -PRESS_N)])
    region = acquisition_region(pts, force, StableGoal(OBJECT_RADIUS), palm_normal=[0.0, 1.0])
    band = 2 * rc * (z[-1] - z[0])
    assert abs(region.volume / band - 1) < STABLE_BASIN_RTOL


def test_friction_holds_what_slides_out_without_it():
    """An outward push along the palm of 0.3 N against 1 N into it: frictionless the object slides out,
    with friction 0.5 it sticks inside the friction cone at the palm (and stays there)."""
    pts = palm_grid()
    rho = np.hypot(pts[:, 0], pts[:, 1])
    outward = np.where(rho[:, None] > 0, pts[:, :2] / np.maximum(rho, 1e-300)[:, None], 0.0) * 0.3
    force = np.column_stack([outward, np.full(len(pts), -PRESS_N)])
    tri = Triangulation(pts)
    slides = acquisition_region(None, force, StableGoal(OBJECT_RADIUS), triangulation=tri)
    sticks = acquisition_region(None, force, StableGoal(OBJECT_RADIUS, friction=0.5), triangulation=tri)
    assert slides.count == 0
    seat_el = int(tri.find_simplex(np.array([0.0, 0.0, OBJECT_RADIUS + H / 4])))
    assert sticks.reaches_goal[seat_el] and sticks.volume > 0.5 * tri.volumes.sum()


def test_a_patch_where_friction_holds_is_a_stable_rest():
    """The real hand's frictional seat: the push along the palm grows outward from the axis
    (33 N/m x rho against 1 N into the palm), so friction 0.5 holds the object within 15 mm of the
    axis and lets it slide out beyond. The patch is a stable rest although its edge pushes away
    (no inward majority) and part of its ring slides off; frictionless nothing holds."""
    pts = palm_grid()
    k = 0.5 * PRESS_N / 0.015  # N/m: the cone gives way 15 mm from the axis
    force = np.column_stack([k * pts[:, 0], k * pts[:, 1], np.full(len(pts), -PRESS_N)])
    tri = Triangulation(pts)
    slides = acquisition_region(None, force, StableGoal(OBJECT_RADIUS), triangulation=tri)
    sticks = acquisition_region(None, force, StableGoal(OBJECT_RADIUS, friction=0.5), triangulation=tri)
    assert slides.count == 0
    rests = sticks.rests
    seat_el = int(tri.find_simplex(np.array([0.0, 0.0, OBJECT_RADIUS + H / 4])))
    seat_rest = rests.label[seat_el]
    assert sticks.reaches_goal[seat_el] and rests.sticks[seat_rest] and rests.stable[seat_rest]
    assert not rests.inward_share[seat_rest] > 0.5  # the frictionless test alone would call it unstable
    # Beyond the cone's edge the object on the palm slides out: not acquired.
    centroid = tri.centroids
    on_palm = centroid[:, 2] < OBJECT_RADIUS + H / 2
    far = on_palm & (np.hypot(centroid[:, 0], centroid[:, 1]) > 0.02)
    assert far.any() and not sticks.reaches_goal[far].any()
    assert 0 < sticks.volume < 0.9 * tri.volumes.sum()
