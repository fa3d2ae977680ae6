"""Finger layouts: the transform of each finger into the hand frame."""

from __future__ import annotations

import math

import numpy as np
import pytest
from tolerances import KINEMATICS_ATOL_M

from handeval.design import finger_transform, finger_transforms, paper_layout, with_layout
from handeval.design.types import FingerPlacement, Palm


def _rz(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("spacing", [0.0, 0.03, 0.07])
def test_theta_120_maps_finger_1_onto_2_and_3(paper_design, spacing):
    design = with_layout(paper_design, math.radians(120), spacing)
    t1, t2, t3 = finger_transforms(design)
    for other, angle in ((t2, 120), (t3, -120)):
        turn = _rz(math.radians(angle))
        np.testing.assert_allclose(other.rotation, turn @ t1.rotation, atol=1e-15)
        np.testing.assert_allclose(other.translation, turn @ t1.translation, atol=KINEMATICS_ATOL_M)
        rng = np.random.default_rng(angle + 1000)
        points = rng.uniform(-0.1, 0.1, (50, 3))
        np.testing.assert_allclose(other.apply(points), t1.apply(points) @ turn.T, atol=KINEMATICS_ATOL_M)


def test_finger_frame_convention():
    """Base at (s cos phi, s sin phi, h); x towards the palm axis; z the palm axis; y = z cross x."""
    palm = Palm(base_height=0.01)
    for angle in (0.0, 0.7, -2.1, math.pi):
        t = finger_transform(FingerPlacement(angle, 0.04), palm)
        np.testing.assert_allclose(t.translation, [0.04 * math.cos(angle), 0.04 * math.sin(angle), 0.01], atol=1e-15)
        # the palm centre on the palm surface is at x = s, z = -h in the finger frame
        np.testing.assert_allclose(t.apply(np.array([[0.04, 0.0, -0.01]])), [[0.0, 0.0, 0.0]], atol=KINEMATICS_ATOL_M)
        np.testing.assert_allclose(t.rotation @ t.rotation.T, np.eye(3), atol=1e-15)
        assert np.linalg.det(t.rotation) == pytest.approx(1.0)
        np.testing.assert_allclose(t.rotation[:, 2], [0, 0, 1], atol=1e-15)
        inverse = t.inverse()
        point = np.array([[0.01, 0.02, 0.03]])
        np.testing.assert_allclose(inverse.apply(t.apply(point)), point, atol=KINEMATICS_ATOL_M)
        np.testing.assert_allclose(t.matrix()[:3, 3], t.translation)


def test_paper_layout_order():
    layout = paper_layout(math.radians(100), 0.05)
    assert [p.angle for p in layout] == pytest.approx([0.0, math.radians(100), -math.radians(100)])
    assert all(p.spacing == 0.05 for p in layout)
