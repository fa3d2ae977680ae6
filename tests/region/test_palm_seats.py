"""Seats narrower than an element: stable zeros of the force along the palm, interpolated on a palm face (issue 11)."""

from __future__ import annotations

import numpy as np
import pytest
from region_fields import OBJECT_RADIUS

from handeval.region import StableGoal, Triangulation, acquisition_region, lattice_points
from handeval.region.acquisition import palm_faces
from handeval.region.seats import palm_seats, tangent_basis

H = 0.01  # m: a coarse grid, as the cross-validation suite's
PRESS_N = 5.0  # N: every field presses the object onto the palm with this
SEAT = np.array([0.0033, 0.0021])  # m: the seat, inside a palm face (no grid node, edge or diagonal)
STIFFNESS = 600.0  # N/m: along the palm, per metre from the seat
THRESHOLD = 1e-3 * PRESS_N  # N: the sink threshold the fields below get (1e-3 of their largest force, about)


def coarse_grid(layers: int = 4) -> np.ndarray:
    """(n, 3) m: |x|, |y| <= 30 mm at 10 mm, from the object resting on the palm (z = radius) up."""
    ax = H * np.arange(-3, 4)
    return lattice_points(ax, ax, OBJECT_RADIUS + H * np.arange(layers))


def seats_of(points: np.ndarray, force: np.ndarray) -> tuple[Triangulation, np.ndarray]:
    tri = Triangulation(points)
    excluded = np.zeros(tri.n_elements, dtype=bool)
    faces = palm_faces(tri, excluded, np.zeros(3), np.array([0.0, 0.0, 1.0]), OBJECT_RADIUS)
    return tri, palm_seats(tri, force, faces, np.zeros(3), np.array([0.0, 0.0, 1.0]), THRESHOLD)


def linear_field(points: np.ndarray, jacobian: np.ndarray, press: float = PRESS_N) -> np.ndarray:
    """(n, 3) N: along the palm J (x - seat), into the palm ``press``."""
    along = (points[:, :2] - SEAT) @ np.asarray(jacobian).T
    return np.column_stack([along, np.full(len(points), -press)])


def test_tangent_basis_is_orthonormal_and_in_the_plane():
    for normal in (np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0]), np.array([1.0, 2.0, 2.0]) / 3.0):
        basis = tangent_basis(normal)
        assert basis.shape == (len(normal) - 1, len(normal))
        np.testing.assert_allclose(basis @ basis.T, np.eye(len(normal) - 1), atol=1e-12)
        np.testing.assert_allclose(basis @ normal, 0.0, atol=1e-12)


def test_a_stable_zero_inside_a_face_is_one_seat_there():
    pts = coarse_grid(2)
    tri, seats = seats_of(pts, linear_field(pts, -STIFFNESS * np.eye(2)))
    assert seats.sum() == 1
    element = np.flatnonzero(seats)[0]
    # The seat's element has the seat on its palm face.
    assert element == tri.find_simplex(np.array([*SEAT, OBJECT_RADIUS + 1e-4]))


@pytest.mark.parametrize(
    "jacobian, what",
    [
        (np.diag([-STIFFNESS, STIFFNESS]), "saddle"),
        (STIFFNESS * np.eye(2), "unstable node"),
        (np.array([[0.0, -STIFFNESS], [STIFFNESS, 0.0]]) + 0.2 * STIFFNESS * np.eye(2), "outward spiral"),
    ],
)
def test_a_zero_that_paths_leave_is_no_seat(jacobian, what):
    pts = coarse_grid(2)
    _, seats = seats_of(pts, linear_field(pts, jacobian))
    assert not seats.any(), what


def test_an_inward_spiral_is_a_seat():
    pts = coarse_grid(2)
    jacobian = np.array([[0.0, -STIFFNESS], [STIFFNESS, 0.0]]) - 0.2 * STIFFNESS * np.eye(2)
    _, seats = seats_of(pts, linear_field(pts, jacobian))
    assert seats.sum() == 1


def test_a_zero_that_does_not_press_onto_the_palm_is_no_seat():
    pts = coarse_grid(2)
    _, seats = seats_of(pts, linear_field(pts, -STIFFNESS * np.eye(2), press=-PRESS_N))  # lifts off the palm
    assert not seats.any()


def test_a_nearly_neutral_direction_is_a_seat_within_the_tolerance_only():
    """Inward along x, and along y a growth below threshold / h (a box finger's face): the object stays put.
    Ten times the tolerance along y is a saddle."""
    pts = coarse_grid(2)
    tolerance = THRESHOLD / H  # N/m
    _, slight = seats_of(pts, linear_field(pts, np.diag([-STIFFNESS, 0.5 * tolerance])))
    _, saddle = seats_of(pts, linear_field(pts, np.diag([-STIFFNESS, 10 * tolerance])))
    assert slight.sum() == 1 and not saddle.any()


def notch_field(points: np.ndarray, jacobian: np.ndarray) -> np.ndarray:
    """A seat narrower than an element: a drift of 3 N along +x everywhere but at the four palm nodes around
    the seat, where the force along the palm is J (x - seat). The element-wise mean force of the palm
    elements around the seat mixes both, and the element-wise streamlines slide through it (the ring test
    finds 3 % of the ring flowing in). Pressing onto the palm everywhere."""
    out = np.column_stack([np.full(len(points), 3.0), np.zeros(len(points)), np.full(len(points), -PRESS_N)])
    notch = np.isclose(points[:, 2], OBJECT_RADIUS) & (np.abs(points[:, :2] - SEAT).max(axis=1) < H)
    out[notch, :2] = (points[notch, :2] - SEAT) @ np.asarray(jacobian).T
    return out


def test_a_notch_narrower_than_an_element_holds_the_object():
    """Without the interpolated seat the element-wise paths slide through the notch and leave along +x
    (the region was empty: ring fraction 0.03, inward share 0.6)."""
    pts = coarse_grid()
    tri = Triangulation(pts)
    region = acquisition_region(None, notch_field(pts, -STIFFNESS * np.eye(2)), StableGoal(OBJECT_RADIUS),
                                triangulation=tri)
    rests = region.rests
    seated = np.flatnonzero(rests.seated)
    assert len(seated) == 1 and rests.stable[seated[0]] and rests.at_palm[seated[0]]
    assert region.volume > 0
    # Paths from the notch's own element end there; the seat's rest lies at the notch.
    notch = int(tri.find_simplex(np.array([*SEAT, OBJECT_RADIUS + 1e-4])))
    assert region.reaches_goal[notch]
    assert np.linalg.norm(rests.position[seated[0]][:2] - SEAT) < H
    # The drift above the palm layer carries objects from above down to the notch: the region is more
    # than the palm layer's elements, and it is the seat's basin.
    assert region.centroids[region.reaches_goal][:, 2].max() > OBJECT_RADIUS + H
    assert region.volume == pytest.approx(rests.basin_volume[seated[0]], rel=1e-12)


def test_a_saddle_notch_holds_nothing():
    pts = coarse_grid()
    region = acquisition_region(pts, notch_field(pts, np.diag([-STIFFNESS, STIFFNESS])), StableGoal(OBJECT_RADIUS))
    assert not region.rests.seated.any()
    assert region.count == 0


def test_seats_on_the_palm_line_in_2d():
    """The planar hand (Analysis I): the palm face is an edge, the force along the palm a scalar."""
    ax = H * np.arange(-3, 4)
    pts = lattice_points(ax, OBJECT_RADIUS + H * np.arange(4))
    force = np.column_stack([np.full(len(pts), 3.0), np.full(len(pts), -PRESS_N)])
    palm = np.isclose(pts[:, 1], OBJECT_RADIUS)
    force[palm, 0] = -STIFFNESS * (pts[palm, 0] - SEAT[0])
    region = acquisition_region(pts, force, StableGoal(OBJECT_RADIUS), palm_normal=[0.0, 1.0])
    assert region.rests.seated.sum() == 1 and region.volume > 0
    force[palm, 0] *= -1.0  # outward: an unstable zero
    region = acquisition_region(pts, force, StableGoal(OBJECT_RADIUS), palm_normal=[0.0, 1.0])
    assert not region.rests.seated.any() and region.count == 0
