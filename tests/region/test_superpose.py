"""Superposition of one finger's field into a hand (handeval.region.superpose).

Synthetic fields here are xarray Datasets in the documented ForceField schema
(docs/interfaces.md), so the superposition is checked against closed forms:
trilinear interpolation reproduces a linear field exactly, and three copies at
0 and +-120 deg must give a field with exact three-fold symmetry.
"""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from handeval.design import DesignError, finger_transforms, with_layout
from handeval.region.superpose import (
    finger_reach_box,
    finger_workspace_bounds,
    grid_points_from_axes,
    superpose,
)
from tolerances import SUPERPOSE_EXACT_ATOL_N

RADIUS = 0.04


def synthetic_field(points, force, *, radius=RADIUS, status=None, n_levels=2):
    """A finger-frame ForceField dataset: ``force`` (n, 3) at the last level, half of it below."""
    n = len(points)
    status = np.zeros(n, dtype=np.int8) if status is None else np.asarray(status, dtype=np.int8)
    scale = np.linspace(0.0, 1.0, n_levels + 1)[1:]
    forces = np.stack([s * force for s in scale], axis=1)
    forces[status >= 3] = 0.0
    return xr.Dataset(
        {
            "points": (("point", "axis"), points),
            "force": (("point", "level", "axis"), forces),
            "moment": (("point", "level", "axis"), np.zeros_like(forces)),
            "tension": (("level",), 40.0 * scale),
            "contact_count": (("point", "level"), np.ones((n, n_levels), dtype=np.int32)),
            "status": (("point", "level"), np.repeat(status[:, None], n_levels, axis=1)),
        },
        coords={"axis": ["x", "y", "z"]},
        attrs={"object_radius": radius, "finger": 0, "frame": "finger"},
    )


def covering_grid(spacing=0.01, half=0.3):
    """A finger-frame grid large enough to hold every hand point used below, in every finger frame."""
    axis = np.arange(-half, half + 1e-12, spacing)
    return grid_points_from_axes((axis, axis, np.arange(-0.05, 0.3 + 1e-12, spacing)))


A = np.array([[0.3, -1.2, 0.5], [0.7, 0.2, -0.4], [-0.9, 0.1, 1.1]])  # N/m
B = np.array([1.5, -0.5, 2.0])  # N


def linear_force(q):
    return q @ A.T + B


def hand_points(rng, n=400):
    return np.column_stack([rng.uniform(-0.1, 0.1, n), rng.uniform(-0.1, 0.1, n), rng.uniform(RADIUS, 0.2, n)])


@pytest.fixture
def tri_design(paper_design):
    return with_layout(paper_design, np.radians(120.0), 0.03)


def test_three_copies_equal_the_direct_sum_of_the_rotated_fields(tri_design):
    """A linear field is reproduced exactly by linear interpolation: the sum is known in closed form."""
    points = covering_grid()
    field = synthetic_field(points, linear_force(points))
    p = hand_points(np.random.default_rng(1))
    result = superpose(field, tri_design, p)
    expected = np.zeros_like(p)
    for transform in finger_transforms(tri_design):
        local = (p - transform.translation) @ transform.rotation  # R^T (p - t)
        expected += linear_force(local) @ transform.rotation.T
    assert result.valid.all()
    np.testing.assert_allclose(result.force, expected, rtol=0, atol=SUPERPOSE_EXACT_ATOL_N)
    np.testing.assert_allclose(result.finger_forces.sum(axis=0), result.force, rtol=0, atol=SUPERPOSE_EXACT_ATOL_N)


def test_three_copies_at_120_deg_give_a_three_fold_symmetric_field(tri_design):
    """For any (nonlinear) finger field, F(R p) = R F(p) for R = rotation by 120 deg about the palm axis."""
    points = covering_grid(spacing=0.02)
    q = points
    force = np.column_stack([np.sin(20 * q[:, 0]) * q[:, 2], np.cos(15 * q[:, 1]), q[:, 0] * q[:, 1] * 50])
    field = synthetic_field(points, force)
    p = hand_points(np.random.default_rng(2))
    c, s = np.cos(np.radians(120.0)), np.sin(np.radians(120.0))
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    base = superpose(field, tri_design, p)
    turned = superpose(field, tri_design, p @ rot.T)
    np.testing.assert_allclose(turned.force, base.force @ rot.T, rtol=0, atol=SUPERPOSE_EXACT_ATOL_N)
    # and each finger's share moves to the next finger (0 -> +theta -> -theta -> 0)
    np.testing.assert_allclose(turned.finger_forces[1], base.finger_forces[0] @ rot.T, atol=SUPERPOSE_EXACT_ATOL_N)


def test_scattered_finger_points_interpolate_a_linear_field_exactly(tri_design):
    rng = np.random.default_rng(3)
    points = np.column_stack([rng.uniform(-0.3, 0.3, 3000), rng.uniform(-0.3, 0.3, 3000), rng.uniform(-0.05, 0.3, 3000)])
    corners = grid_points_from_axes((np.array([-0.3, 0.3]), np.array([-0.3, 0.3]), np.array([-0.05, 0.3])))
    points = np.vstack([corners, points])
    field = synthetic_field(points, linear_force(points))
    p = hand_points(rng, 100)
    grid_result = superpose(synthetic_field(covering_grid(), linear_force(covering_grid())), tri_design, p)
    scattered_result = superpose(field, tri_design, p)
    np.testing.assert_allclose(scattered_result.force, grid_result.force, rtol=0, atol=SUPERPOSE_EXACT_ATOL_N)


def test_beyond_reach_contributes_zero_and_inside_reach_off_grid_is_flagged(paper_design):
    """A field on part of the reach box: points off it but within reach are 'outside', far points are zero."""
    design = with_layout(paper_design, np.radians(120.0), 0.03)
    lo, hi = finger_workspace_bounds(design, RADIUS)
    axes = tuple(np.linspace(lo[k], hi[k], int(np.ceil((hi[k] - lo[k]) / 0.01)) + 1) for k in range(3))
    full = grid_points_from_axes(axes)
    force = np.tile([0.0, 0.0, -1.0], (len(full), 1))
    field = synthetic_field(full, force)
    far = np.array([[0.0, 0.0, 0.5], [0.4, 0.4, 0.1]])  # beyond every finger's reach: zero, valid
    result = superpose(field, design, far)
    assert result.valid.all()
    np.testing.assert_array_equal(result.force, 0.0)

    # Crop the field to x < 0.05 m: hand points that fall in the cropped-away part but within reach are flagged.
    keep = full[:, 0] < 0.05
    cropped = synthetic_field(full[keep], force[keep])
    p = hand_points(np.random.default_rng(4), 300)
    whole = superpose(field, design, p)
    part = superpose(cropped, design, p)
    assert whole.outside.sum() == 0
    assert part.outside.sum() > 0
    assert not part.valid[part.outside.any(axis=1)].any()
    ok = ~part.outside.any(axis=1)
    np.testing.assert_allclose(part.force[ok], whole.force[ok], atol=SUPERPOSE_EXACT_ATOL_N)
    np.testing.assert_array_equal(part.outside_count, part.outside.sum(axis=0))


def test_infeasible_nodes_and_palm_make_hand_points_infeasible(tri_design):
    points = covering_grid()
    status = np.zeros(len(points), dtype=np.int8)
    # the object overlaps the rest finger within 12 mm of its axis (a column x = y = 0 in the finger frame)
    status[np.hypot(points[:, 0], points[:, 1]) < 0.012] = 3
    failed_node = np.array([0.1, 0.0, 0.1])
    status[np.all(np.abs(points - failed_node) < 1e-9, axis=1)] = 4  # one failed simulation
    assert (status == 4).sum() == 1
    field = synthetic_field(points, linear_force(points), status=status)
    p = hand_points(np.random.default_rng(5), 2000)
    p[:5, 2] = RADIUS - 0.002  # cuts the palm
    finger0 = finger_transforms(tri_design)[0]
    p[5] = finger0.apply(failed_node[None, :] + 0.004)[0]  # in a cell next to the failed node of finger 0
    result = superpose(field, tri_design, p)
    assert result.infeasible[:5].all()
    assert result.failed[5] and not result.valid[5]
    reach = 0.012 + 0.01 * np.sqrt(2)  # a cell's nodes lie within one cell diagonal (in x-y) of the point
    near_any = np.zeros(len(p), dtype=bool)
    for transform in finger_transforms(tri_design):
        local = transform.inverse().apply(p)
        radial = np.hypot(local[:, 0], local[:, 1])
        assert result.infeasible[radial < 0.012 - 0.01 * np.sqrt(2)].all()
        near_any |= radial <= reach
    # away from every infeasible column, and from the palm, the point is valid and the force exact
    clear = ~near_any & (p[:, 2] >= RADIUS) & ~result.failed
    assert clear.sum() > 0.3 * len(p)
    assert result.valid[clear].all()
    assert not result.valid[result.infeasible | result.failed].any()
    np.testing.assert_array_equal(result.force[~result.valid], 0.0)


def test_reach_box_bounds_the_finger_in_every_pose(paper_design):
    """Random poses within the joint limits: every phalanx end lies in the box shrunk by the pads."""
    finger = paper_design.finger
    lo, hi = finger_reach_box(finger, 0.0)
    rng = np.random.default_rng(6)
    q = rng.uniform(finger.lower_limits, finger.upper_limits, size=(20000, finger.n_joints))
    angle = np.cumsum(q, axis=1)
    lengths = np.array([p.length for p in finger.phalanges])
    x = np.cumsum(lengths * np.sin(angle), axis=1)
    z = np.cumsum(lengths * np.cos(angle), axis=1)
    half = max(p.half_depth for p in finger.phalanges)
    assert x.min() - half >= lo[0] and x.max() + half <= hi[0]
    assert z.min() - half >= lo[2] and z.max() + half <= hi[2]
    # and it is tight: within 2 mm of the sampled extremes
    assert x.max() + half > hi[0] - 0.002 and z.max() + half > hi[2] - 0.002


def test_a_hand_frame_field_is_refused(tri_design):
    points = covering_grid(spacing=0.05)
    field = synthetic_field(points, linear_force(points))
    field.attrs["frame"] = "hand"
    with pytest.raises(DesignError, match="frame"):
        superpose(field, tri_design, hand_points(np.random.default_rng(7), 5))
