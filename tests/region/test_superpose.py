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
from tolerances import SUPERPOSE_EXACT_ATOL_N, SUPERPOSE_FULL_HAND_RTOL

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


def overlaps_a_rest_finger(design, p, radius=RADIUS):
    """Independent check: within radius + 5 mm of a straight finger's axis (a capped cylinder), hand frame."""
    hit = np.zeros(len(p), dtype=bool)
    for t in finger_transforms(design):
        base = t.translation
        rel = p - base
        along = rel[:, 2]
        radial = np.maximum(np.hypot(rel[:, 0], rel[:, 1]) - 0.005, 0.0)
        axial = np.maximum(np.abs(along - 0.0625) - 0.0625, 0.0)
        hit |= np.hypot(radial, axial) < radius - 1e-6
    return hit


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
    np.testing.assert_array_equal(result.valid, ~overlaps_a_rest_finger(tri_design, p))
    assert result.valid.sum() > 200
    ok = result.valid
    np.testing.assert_allclose(result.force[ok], expected[ok], rtol=0, atol=SUPERPOSE_EXACT_ATOL_N)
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
    np.testing.assert_array_equal(turned.valid, base.valid)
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
    np.testing.assert_array_equal(scattered_result.valid, grid_result.valid)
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


def test_infeasible_positions_come_from_the_rest_geometry_and_the_palm(paper_design):
    """Exact: the object overlaps a rest finger (any shape) or cuts the palm plane."""
    from handeval.region.superpose import rest_overlap

    rng = np.random.default_rng(8)
    for shape, design in (("cylinder", paper_design), ("box", None)):
        if design is None:
            from handeval.analysis.paper import paper_hand

            design = paper_hand("box")
        q = np.column_stack([rng.uniform(-0.08, 0.08, 4000), rng.uniform(-0.08, 0.08, 4000), rng.uniform(-0.05, 0.2, 4000)])
        hit = rest_overlap(design.finger, q, RADIUS)
        half_x, half_y = (0.005, 0.005) if shape == "cylinder" else (0.005, 0.030)
        # far from the finger: never; deep inside the finger's slab: always
        far = (np.abs(q[:, 0]) > half_x + RADIUS) | (np.abs(q[:, 1]) > half_y + RADIUS) | (q[:, 2] > 0.125 + RADIUS)
        assert not hit[far].any()
        inside = (np.abs(q[:, 0]) < half_x) & (np.abs(q[:, 1]) < half_y) & (q[:, 2] > 0) & (q[:, 2] < 0.125)
        assert hit[inside].all()
        if shape == "cylinder":
            radial = np.maximum(np.hypot(q[:, 0], q[:, 1]) - 0.005, 0.0)
            axial = np.maximum(np.abs(q[:, 2] - 0.0625) - 0.0625, 0.0)
            np.testing.assert_array_equal(hit, np.hypot(radial, axial) < RADIUS - 1e-6)
    design = with_layout(paper_design, np.radians(120.0), 0.06)
    points = covering_grid()
    field = synthetic_field(points, linear_force(points))
    p = hand_points(rng, 500)
    p[:20, 2] = RADIUS - 0.002  # cuts the palm
    result = superpose(field, design, p)
    assert result.infeasible[:20].all()
    np.testing.assert_array_equal(result.infeasible[20:], overlaps_a_rest_finger(design, p[20:]))


def test_nodes_without_data_never_leak_zero_forces(tri_design):
    """A constant field with infeasible and failed nodes: every valid point gets the constant exactly."""
    points = covering_grid()
    rng = np.random.default_rng(9)
    status = np.zeros(len(points), dtype=np.int8)
    status[rng.random(len(points)) < 0.15] = 3
    status[rng.random(len(points)) < 0.05] = 4
    constant = np.array([0.4, -1.0, 2.5])
    field = synthetic_field(points, np.tile(constant, (len(points), 1)), status=status)
    p = hand_points(rng, 1500)
    result = superpose(field, tri_design, p)
    expected = sum(constant @ t.rotation.T for t in finger_transforms(tri_design))
    ok = result.valid
    assert ok.sum() > 500
    np.testing.assert_allclose(result.force[ok], np.tile(expected, (ok.sum(), 1)), rtol=0, atol=SUPERPOSE_EXACT_ATOL_N)
    assert result.failed.sum() > 0 and result.patched.sum() > 0
    assert not (result.valid & result.failed).any() and not (result.valid & result.infeasible).any()
    np.testing.assert_array_equal(result.force[~ok], 0.0)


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


def test_superposition_matches_a_full_hand_simulation(paper_design, capsys):
    """Three fingers press on one object: full hand = sum of the three fingers, while they do not touch each other.

    (tests/methods covers two far-apart fingers; here three forces add.) Hand
    points on the palm axis map to the same finger-frame node for all three
    fingers, so no interpolation enters: the difference is the engine's alone.
    Whether the fingers touch each other is read from the full hand's settled
    pose at each tendon level; they do once they wrap over the object, and the
    difference there is printed, not bounded.
    """
    import mujoco

    from handeval.field import force_field
    from handeval.model import build_model

    spacing, radius, levels = 0.07, RADIUS, 4
    design = with_layout(paper_design, np.radians(120.0), spacing)
    h = design.palm.base_height
    heights = np.array([0.05, 0.07, 0.09])
    hand = np.column_stack([np.zeros(3), np.zeros(3), heights])
    finger_points = grid_points_from_axes((np.array([spacing - 0.01, spacing]), np.array([0.0, 0.01]), heights - h))
    # the fingers of the whole hand on the same engine as the finger field (its default settles them with the exact statics)
    full = force_field(design, object_radius=radius, points=hand, finger=None, tendon_levels=levels, field_engine="mujoco").dataset
    single = force_field(design, object_radius=radius, points=finger_points, finger=0, tendon_levels=levels,
                         field_engine="mujoco")
    model = build_model(design, allow_finger_contact=True)
    data = mujoco.MjData(model)
    owner = [model.geom(g).name.split("_")[0] for g in range(model.ngeom)]
    apart, touching = [], []
    for level in range(levels):
        sup = superpose(single, design, hand, level=level)
        assert sup.valid.all()
        for k in range(len(hand)):
            data.qpos[:] = full["qpos"].values[k, level]
            mujoco.mj_kinematics(model, data)
            mujoco.mj_collision(model, data)
            meet = any(
                owner[c.geom[0]] != owner[c.geom[1]] and "palm" not in (owner[c.geom[0]], owner[c.geom[1]])
                for c in data.contact[: data.ncon]
                if c.dist < 0
            )
            f_full = full["force"].values[k, level]
            if np.linalg.norm(f_full) < 1.0 or full["status"].values[k, level] > 1:
                continue
            rel = float(np.linalg.norm(f_full - sup.force[k]) / np.linalg.norm(f_full))
            (touching if meet else apart).append((heights[k], level, rel))
    with capsys.disabled():
        print("\nfull hand vs superposition on the palm axis (theta 120 deg, s 70 mm, r 40 mm), relative difference:")
        for name, cases in (("fingers apart", apart), ("fingers touching", touching)):
            print(f"  {name}: " + ", ".join(f"z={z * 1e3:g} mm level {lv}: {rel:.2e}" for z, lv, rel in cases))
    assert len(apart) >= 2
    assert max(rel for _, _, rel in apart) <= SUPERPOSE_FULL_HAND_RTOL
