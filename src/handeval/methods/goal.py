"""The palm goal region of the free-object methods (1 and 2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeval.design.errors import DesignError
from handeval.design.types import HandDesign


@dataclass(frozen=True)
class PalmGoal:
    """The object is "at the palm": its centre at most ``height_tolerance`` above
    resting on the palm, within ``radius`` of the palm axis (hand frame).

    Attributes
    ----------
    height_tolerance : float
        m above the height ``object_radius`` at which the sphere rests on the palm.
    radius : float or None
        m from the palm axis; None takes the largest finger spacing, or the
        object radius if that is larger (the region between the finger bases).
    """

    height_tolerance: float = 0.005
    radius: float | None = None

    def __post_init__(self) -> None:
        if not self.height_tolerance > 0:
            raise DesignError("goal.height_tolerance", self.height_tolerance, "a positive height in m")
        if self.radius is not None and not self.radius > 0:
            raise DesignError("goal.radius", self.radius, "a positive radius in m")

    def goal_radius(self, design: HandDesign, object_radius: float) -> float:
        """The radial extent of the goal, m."""
        if self.radius is not None:
            return self.radius
        return max(max(p.spacing for p in design.fingers), object_radius)

    def contains(self, centres: np.ndarray, design: HandDesign, object_radius: float) -> np.ndarray:
        """(n,) bool for (n, 3) object centres in the hand frame, m."""
        centres = np.asarray(centres, dtype=float)
        height_ok = centres[..., 2] <= object_radius + self.height_tolerance
        radial_ok = np.hypot(centres[..., 0], centres[..., 1]) <= self.goal_radius(design, object_radius)
        return height_ok & radial_ok
