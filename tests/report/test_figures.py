"""Fingers at rest in Figs. 7 and 8: round phalanges as segments, box phalanges as boxes of their own size."""

from __future__ import annotations

import numpy as np
import pytest

from handeval import load_design
from handeval.design.layout import RigidTransform, finger_transforms
from handeval.report.figures import BOX_EDGES, BOX_QUADS, fig8_figure, finger_rest_parts
from tolerances import KINEMATICS_ATOL_M


def test_box_phalanges_are_boxes_of_their_size(examples_dir):
    design = load_design(examples_dir / "paper_hand_box.toml")
    identity = RigidTransform(np.eye(3), np.zeros(3))
    parts = finger_rest_parts(design, [identity])
    assert [p.shape for p in parts] == [(8, 3)] * len(design.finger.phalanges)
    base = 0.0
    for corners, phalanx in zip(parts, design.finger.phalanges):  # straight at rest: axis-aligned boxes
        lo, hi = corners.min(axis=0), corners.max(axis=0)
        np.testing.assert_allclose(hi - lo, [phalanx.depth, phalanx.width, phalanx.length], atol=KINEMATICS_ATOL_M)
        assert lo[2] == pytest.approx(base, abs=KINEMATICS_ATOL_M)
        base += phalanx.length
        edges = [np.linalg.norm(corners[a] - corners[b]) for a, b in BOX_EDGES]  # 4 edges of each size
        np.testing.assert_allclose(sorted(edges), sorted([phalanx.width] * 4 + [phalanx.depth] * 4 + [phalanx.length] * 4),
                                   atol=KINEMATICS_ATOL_M)  # fmt: skip
        for quad in BOX_QUADS:  # each face: four corners in one plane of the (axis-aligned) box
            assert np.sum(np.ptp(corners[list(quad)], axis=0) < KINEMATICS_ATOL_M) == 1
    hand = finger_rest_parts(design, finger_transforms(design))
    assert len(hand) == 3 * len(design.finger.phalanges)


def test_round_phalanges_are_segments_and_fig8_draws_boxes_as_meshes(examples_dir):
    cylinders = load_design(examples_dir / "paper_hand.toml")
    identity = RigidTransform(np.eye(3), np.zeros(3))
    parts = finger_rest_parts(cylinders, [identity])
    assert [p.shape for p in parts] == [(2, 3)] * len(cylinders.finger.phalanges)
    np.testing.assert_allclose([np.linalg.norm(p[1] - p[0]) for p in parts], [p.length for p in cylinders.finger.phalanges])

    from handeval.region import PalmGoal, acquisition_region

    axis = np.linspace(0.0, 0.04, 3)
    points = np.stack(np.meshgrid(axis, axis, axis + 0.02, indexing="ij"), axis=-1).reshape(-1, 3)
    region = acquisition_region(points, np.zeros_like(points), PalmGoal(object_radius=0.02, radius=0.005, clearance=0.005),
                                palm_normal=[0, 0, 1])  # fmt: skip
    boxes = load_design(examples_dir / "paper_hand_box.toml")
    figure = fig8_figure([("cylinders", region, parts), ("boxes", region, finger_rest_parts(boxes, [identity]))])
    fingers = [t for t in figure.data if t.hoverinfo == "skip"]  # the region's own surface is hoverable
    assert [(t.type, t.scene) for t in fingers] == [("scatter3d", "scene"), ("mesh3d", "scene2"), ("scatter3d", "scene2")]
    assert len(fingers[1].i) == 12 * len(boxes.finger.phalanges)  # two triangles per face, six faces per box
    assert len(fingers[2].x) == 3 * 12 * len(boxes.finger.phalanges)  # their 12 edges: (start, end, gap) each
