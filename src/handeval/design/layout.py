"""Finger layouts on the palm and the transform of each finger into the hand frame.

See :mod:`handeval.design.types` for the frame conventions.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from handeval.design.types import FingerPlacement, HandDesign, Palm


@dataclasses.dataclass(frozen=True)
class RigidTransform:
    """``x_hand = rotation @ x_finger + translation``.

    Attributes
    ----------
    rotation : (3, 3) float
    translation : (3,) float, m
    """

    rotation: np.ndarray
    translation: np.ndarray

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Map (n, 3) points from the finger frame to the hand frame."""
        return np.asarray(points) @ self.rotation.T + self.translation

    def apply_vector(self, vectors: np.ndarray) -> np.ndarray:
        """Rotate (n, 3) free vectors (forces, moments) into the hand frame."""
        return np.asarray(vectors) @ self.rotation.T

    def inverse(self) -> "RigidTransform":
        rotation_t = self.rotation.T
        return RigidTransform(rotation_t, -rotation_t @ self.translation)

    def matrix(self) -> np.ndarray:
        """The (4, 4) homogeneous matrix."""
        out = np.eye(4)
        out[:3, :3] = self.rotation
        out[:3, 3] = self.translation
        return out


def paper_layout(theta: float, spacing: float) -> tuple[FingerPlacement, ...]:
    """The paper's three-finger layout (Fig. 6).

    Finger 1 at angle 0, fingers 2 and 3 at +theta and -theta about the palm
    axis, all at the same spacing and all closing towards the palm centre.

    Parameters
    ----------
    theta : float
        Orientation, rad.
    spacing : float
        Distance ``s`` of each base joint from the palm centre, m.
    """
    return (
        FingerPlacement(0.0, spacing),
        FingerPlacement(theta, spacing),
        FingerPlacement(-theta, spacing),
    )


def with_layout(design: HandDesign, theta: float, spacing: float) -> HandDesign:
    """A copy of ``design`` with the paper's three-finger layout (theta rad, spacing m)."""
    return design.replace(fingers=paper_layout(theta, spacing))


def finger_transform(placement: FingerPlacement, palm: Palm) -> RigidTransform:
    """The transform from a finger's frame to the hand frame.

    The finger frame's x axis (closing direction) points from the base towards
    the palm axis, its z axis is the palm axis, and its origin is the base joint
    at ``palm.base_height`` above the palm surface.
    """
    c, s = np.cos(placement.angle), np.sin(placement.angle)
    x_axis = np.array([-c, -s, 0.0])
    z_axis = np.array([0.0, 0.0, 1.0])
    y_axis = np.cross(z_axis, x_axis)
    rotation = np.column_stack([x_axis, y_axis, z_axis])
    translation = np.array([placement.spacing * c, placement.spacing * s, palm.base_height])
    return RigidTransform(rotation, translation)


def base_tilt_rotation(base_tilt: float) -> np.ndarray:
    """(3, 3) rotation of a finger's tilted base in its finger frame.

    A turn by ``-base_tilt`` (rad) about the joint axis +y: it maps the base's
    z axis (the straight finger) to ``(-sin tau, 0, cos tau)``, leaning away
    from the palm centre (see :attr:`handeval.design.types.Palm.base_tilt`).
    """
    c, s = np.cos(base_tilt), np.sin(base_tilt)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def finger_transforms(design: HandDesign) -> tuple[RigidTransform, ...]:
    """:func:`finger_transform` for every finger of ``design``, in order."""
    return tuple(finger_transform(p, design.palm) for p in design.fingers)
