"""Goal regions: where an acquired object ends up (the paper's green region at the palm)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from handeval.design.errors import DesignError
from handeval.region.triangulation import Triangulation


@dataclass(frozen=True)
class PalmGoal:
    """The object resting on the palm, near the palm centre.

    A position (object centre) ``p`` is a goal position when, with the palm
    centre ``c`` and unit palm normal ``n`` (both given to
    :func:`~handeval.region.acquisition_region`), its height above the palm
    ``h = (p - c) . n`` and its distance from the palm axis
    ``rho = |p - c - h n|`` satisfy::

        rho <= radius   and   |h - object_radius| <= clearance

    i.e. the object touches the palm (its centre is one object radius above
    it), give or take ``clearance``, within ``radius`` of the palm axis: a
    disc (a segment in 2-D) of thickness ``2 clearance`` around the seat
    point ``c + object_radius n``.

    An element is a goal element when its centroid is a goal position, or when
    it contains the seat point, so the goal is never empty while the seat lies
    in the mesh. Elements with an invalid vertex are never goal elements.

    Parameters
    ----------
    object_radius : float, m
        Sphere (disc) radius: the seat's height above the palm.
    radius : float, m, optional
        Largest distance from the palm axis. Default ``object_radius / 2``.
    clearance : float, m, optional
        Allowed gap (or overlap) between object and palm. Default
        ``object_radius / 2``. Choose it at least one grid spacing, so a whole
        layer of elements lies in the goal.
    """

    object_radius: float
    radius: float | None = None
    clearance: float | None = None

    def __post_init__(self) -> None:
        for name in ("object_radius", "radius", "clearance"):
            value = getattr(self, name)
            if value is None and name != "object_radius":
                continue
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise DesignError(f"goal.{name}", value, "a positive, finite length, m")

    @property
    def goal_radius(self) -> float:
        """Largest distance from the palm axis, m."""
        return 0.5 * self.object_radius if self.radius is None else float(self.radius)

    @property
    def goal_clearance(self) -> float:
        """Allowed gap between object and palm, m."""
        return 0.5 * self.object_radius if self.clearance is None else float(self.clearance)

    def seat(self, palm_center: np.ndarray, palm_normal: np.ndarray) -> np.ndarray:
        """The object centre resting on the palm centre, (d,) m."""
        return palm_center + self.object_radius * palm_normal

    def contains(self, x: np.ndarray, palm_center: np.ndarray, palm_normal: np.ndarray) -> np.ndarray:
        """Goal-position test for (q, d) positions, m. Returns (q,) bool."""
        rel = np.asarray(x, dtype=np.float64) - palm_center
        h = rel @ palm_normal
        rho = np.linalg.norm(rel - h[:, None] * palm_normal, axis=1)
        return (rho <= self.goal_radius) & (np.abs(h - self.object_radius) <= self.goal_clearance)

    def elements(self, tri: Triangulation, palm_center: np.ndarray, palm_normal: np.ndarray) -> np.ndarray:
        """Goal elements of ``tri``, (m,) bool (memoised on ``tri`` for repeated layouts)."""
        key = ("PalmGoal", self, palm_center.tobytes(), palm_normal.tobytes())
        cached = tri.cache.get(key)
        if cached is not None:
            return cached.copy()
        out = self.contains(tri.centroids, palm_center, palm_normal)
        seat_element = int(tri.find_simplex(self.seat(palm_center, palm_normal)))
        if seat_element >= 0:
            out[seat_element] = True
        tri.cache[key] = out.copy()
        return out


#: Volume fraction of a rest's ring that must flow into it for the rest to be stable
#: (:mod:`handeval.region.rests`). At a saddle about half of the ring flows away, at a
#: stable seat all of it flows in; 3/4 leaves room for the paths near a seat that the
#: element-wise constant force scatters onto a neighbouring rest of the same seat.
STABLE_FRACTION = 0.75


@dataclass(frozen=True)
class StableGoal:
    """The object comes to rest against the palm, at a stable rest (the default goal).

    An element is in the region when its quasi-static path (the one the region
    follows, sliding along the palm and along positions the object cannot
    occupy) ends at a rest that lies against the palm and is stable: the paths
    that start near it end there too (:mod:`handeval.region.rests`). Unlike
    :class:`PalmGoal` nothing counts by definition: a seat where the force along
    the palm pushes the object away, or a saddle, holds nothing, and a design
    with no stable seat has an empty region.

    Parameters
    ----------
    object_radius : float, m
        Sphere (disc) radius: the seat's height above the palm.
    clearance : float, m, optional
        A rest is against the palm when it lies within this of the seat height.
        Default ``object_radius / 2`` (as :class:`PalmGoal`).
    stable_fraction : float
        Volume fraction of a rest's ring that must flow into it, in (0, 1].
        Default :data:`STABLE_FRACTION`.
    """

    object_radius: float
    clearance: float | None = None
    stable_fraction: float = STABLE_FRACTION

    def __post_init__(self) -> None:
        for name in ("object_radius", "clearance"):
            value = getattr(self, name)
            if value is None and name != "object_radius":
                continue
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise DesignError(f"goal.{name}", value, "a positive, finite length, m")
        f = self.stable_fraction
        if not (isinstance(f, (int, float)) and math.isfinite(f) and 0 < f <= 1):
            raise DesignError("goal.stable_fraction", f, "a fraction in (0, 1]")

    @property
    def goal_clearance(self) -> float:
        """Largest distance of a rest from the seat height, m."""
        return 0.5 * self.object_radius if self.clearance is None else float(self.clearance)


#: Goal names accepted by :func:`goal_for` (studies' ``[grid] goal``, ``--goal``); the first is the default.
GOAL_NAMES = ("stable", "paper")
DEFAULT_GOAL = GOAL_NAMES[0]


def goal_for(name: str, object_radius: float) -> "StableGoal | PalmGoal":
    """The goal called ``name`` for a sphere of ``object_radius`` m.

    ``"stable"``: :class:`StableGoal` (the object rests against the palm at a
    stable rest). ``"paper"``: :class:`PalmGoal`, the paper's geometric disc at
    the palm, whose elements count as acquired by definition.
    """
    if name == "stable":
        return StableGoal(object_radius)
    if name == "paper":
        return PalmGoal(object_radius)
    raise DesignError("goal", name, f"one of {', '.join(GOAL_NAMES)}")


def goal_elements_from_points(tri: Triangulation, goal_points: np.ndarray) -> np.ndarray:
    """Elements all of whose vertices are goal points. (m,) bool."""
    return goal_points[tri.simplices].all(axis=1)
