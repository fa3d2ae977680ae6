"""The acquisition region (paper, section IV-B): elements whose force path reaches the goal."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from handeval.design.errors import DesignError
from handeval.region.goal import PalmGoal, StableGoal, goal_elements_from_points
from handeval.region.reach import reaches_goal
from handeval.region.rests import PALM_HEIGHT_TOLERANCE_M, Rests, find_rests
from handeval.region.successor import LOOKAHEAD, element_forces, successors
from handeval.region.triangulation import Triangulation, _validated_points

#: Default sink threshold: an element whose mean force is at most this fraction
#: of the field's force scale (the largest vertex force magnitude among valid
#: points) does not move. 1e-3 of the largest force is below anything a real
#: hand resolves, and well above round-off and settling noise.
SINK_RTOL = 1e-3


@dataclass(frozen=True, eq=False)
class Region:
    """An acquisition region on a simplicial mesh.

    Attributes
    ----------
    triangulation : Triangulation
        The mesh (its ``simplices``, ``neighbors``, ``points``, ``find_simplex``
        follow SciPy's Delaunay; ``triangulation.delaunay`` is the SciPy object
        when Qhull built it).
    element_force : (m, d) float, N
        Mean vertex force of each element, applied at its centroid.
    successor : (m,) int
        Next element along the force, -1 for none.
    goal : (m,) bool
        Goal elements.
    reaches_goal : (m,) bool
        Elements whose successor path reaches the goal (goal included): the region.
    excluded : (m,) bool
        Elements with an invalid vertex (positions the object cannot occupy):
        never in the region, never sinks.
    sink : (m,) bool
        Non-excluded elements with negligible force (``|F| <= force_threshold``).
    exits : (m,) bool
        Elements whose ray leaves the mesh through a hull face that is no wall
        (the object leaves the sampled space).
    held : (m,) bool
        Moving elements pressed onto walls (the palm, a finger at rest) with a
        negligible tangential force: the object rests against the wall.
    wall : (m, d+1) bool
        ``wall[e, k]``: the face opposite vertex k of element e is a wall.
    force_threshold : float, N
        The sink threshold used.
    palm_center, palm_normal : (d,) float
        The palm frame used for the goal and for sector analysis.
    n_invalid_points : int
        Points flagged invalid by the ``valid`` mask.
    """

    triangulation: Triangulation
    element_force: np.ndarray
    successor: np.ndarray
    goal: np.ndarray
    reaches_goal: np.ndarray
    excluded: np.ndarray
    sink: np.ndarray
    exits: np.ndarray
    held: np.ndarray
    wall: np.ndarray
    force_threshold: float
    palm_center: np.ndarray
    palm_normal: np.ndarray
    n_invalid_points: int
    rests: Rests | None = None

    @property
    def ndim(self) -> int:
        return self.triangulation.ndim

    @property
    def centroids(self) -> np.ndarray:
        """(m, d) element centroids, m."""
        return self.triangulation.centroids

    @property
    def element_volume(self) -> np.ndarray:
        """(m,) element volumes, m^3 (m^2 in 2-D)."""
        return self.triangulation.volumes

    @property
    def count(self) -> int:
        """Elements reaching the goal (the paper's measure)."""
        return int(self.reaches_goal.sum())

    @property
    def volume(self) -> float:
        """True volume of the region, m^3 (area in m^2 in 2-D)."""
        return float(self.triangulation.volumes[self.reaches_goal].sum())

    @property
    def goal_count(self) -> int:
        return int(self.goal.sum())

    @property
    def goal_volume(self) -> float:
        """Volume of the goal elements, m^3 (m^2 in 2-D)."""
        return float(self.triangulation.volumes[self.goal].sum())

    @property
    def n_excluded(self) -> int:
        """Elements with an invalid vertex."""
        return int(self.excluded.sum())

    @property
    def n_sinks(self) -> int:
        return int(self.sink.sum())

    @property
    def n_elements(self) -> int:
        return self.triangulation.n_elements

    def summary(self) -> dict[str, float | int]:
        """Counts and volumes as a flat dict (volumes in m^3, or m^2 in 2-D)."""
        return {
            "count": self.count,
            "volume": self.volume,
            "n_elements": self.n_elements,
            "goal_count": self.goal_count,
            "goal_volume": self.goal_volume,
            "n_excluded": self.n_excluded,
            "n_invalid_points": self.n_invalid_points,
            "n_sinks": self.n_sinks,
            "n_exits": int(self.exits.sum()),
            "n_held": int(self.held.sum()),
            "n_wall_faces": int(self.wall.sum()),
            "n_flat": int(self.triangulation.flat.sum()),
            "n_unused_points": len(self.triangulation.unused_points),
            "force_threshold": self.force_threshold,
        }

    def __repr__(self) -> str:
        unit = "m^3" if self.ndim == 3 else "m^2"
        return (
            f"Region(count={self.count}/{self.n_elements}, volume={self.volume:.6g} {unit}, "
            f"goal={self.goal_count}, excluded={self.n_excluded}, sinks={self.n_sinks})"
        )


def _unit_vector(value: object, d: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (d,) or not np.isfinite(arr).all() or np.linalg.norm(arr) == 0:
        raise DesignError(name, value, f"a non-zero, finite {d}-vector")
    return arr / np.linalg.norm(arr)


def acquisition_region(
    points: object,
    forces: object,
    goal: object,
    *,
    palm_normal: object = None,
    palm_center: object = None,
    valid: object = None,
    triangulation: Triangulation | None = None,
    sink_rtol: float = SINK_RTOL,
    sink_atol: float | None = None,
    slide: bool = True,
    palm_height: float | None = None,
    lookahead: int = LOOKAHEAD,
) -> Region:
    """The region from which a quasi-static object is drawn into the goal.

    Parameters
    ----------
    points : (n, d) float, m
        Sample points (object centres), d = 2 or 3. Ignored in favour of
        ``triangulation.points`` when a triangulation is given (they must match).
    forces : (n, d) float, N
        Force on the object at each point. NaN is allowed only where ``valid``
        is false.
    goal : StableGoal, PalmGoal or (n,) bool array
        :class:`StableGoal` (the default of studies): the goal elements are
        where paths come to a stable rest against the palm, found from the
        field itself (see :mod:`handeval.region.rests`). :class:`PalmGoal`:
        the paper's geometric disc at the palm, acquired by definition. A
        point mask: an element is a goal element when all its vertices are
        goal points.
    palm_normal : (d,) float, optional
        Palm axis, pointing out of the palm. Default +z in 3-D, +y in 2-D.
    palm_center : (d,) float, m, optional
        Palm centre. Default the origin.
    valid : (n,) bool, optional
        False where the object cannot be (overlaps a finger or the palm).
        Elements with an invalid vertex are excluded: counted in
        ``Region.excluded``, never in the region, never sinks.
    triangulation : Triangulation, optional
        A prebuilt mesh of the same points (build one per study and reuse it).
    sink_rtol : float
        Sink threshold relative to the force scale (largest valid vertex force
        magnitude); default :data:`SINK_RTOL`.
    sink_atol : float, N, optional
        Absolute sink threshold; overrides ``sink_rtol``.
    slide : bool
        Let the object slide along walls (default) instead of stopping there.
        Walls are the faces between an element and an excluded one (positions
        the object cannot occupy: it would cut the palm or overlap a finger at
        rest) and the hull faces that lie on the palm (every vertex at most
        ``palm_height`` above it). A ray that meets a wall continues with the
        force projected onto the wall (the quasi-static motion of a
        frictionless object pressed against the palm or a finger, see
        :func:`handeval.region.successor.successors`); without sliding it
        leads nowhere.
    palm_height : float, m, optional
        Height above the palm of the lowest object centre (the object resting
        on the palm). Default: the goal's ``object_radius`` when ``goal`` is a
        :class:`PalmGoal`, otherwise no hull face is a palm wall.
    lookahead : int
        Element crossings per successor (default
        :data:`~handeval.region.successor.LOOKAHEAD`): an element's successor
        is where the exact streamline of the element-wise constant force from
        its centroid is after that many crossings (or the first goal, sink or
        excluded element it enters). ``lookahead=1, slide=False`` is the
        paper's rule as written: the neighbour the centroid's force points into.

    Returns
    -------
    Region
    """
    if triangulation is None:
        tri = Triangulation(points)
    else:
        if not isinstance(triangulation, Triangulation):
            raise DesignError("triangulation", type(triangulation).__name__, "a handeval.region.Triangulation")
        tri = triangulation
        if points is not None:
            pts = _validated_points(points)
            if pts.shape != tri.points.shape or not (pts is tri.points or np.array_equal(pts, tri.points)):
                raise DesignError("points", f"shape {pts.shape}", "the points the triangulation was built from")
    n, d = tri.points.shape

    if valid is None:
        valid_mask = np.ones(n, dtype=bool)
    else:
        valid_mask = np.asarray(valid)
        if valid_mask.shape != (n,) or valid_mask.dtype != bool:
            raise DesignError("valid", f"{valid_mask.dtype} array of shape {valid_mask.shape}", f"a ({n},) bool mask")

    f = np.asarray(forces, dtype=np.float64)
    if f.shape != (n, d):
        raise DesignError("forces", f"shape {f.shape}", f"({n}, {d}) forces, one per point")
    bad = ~np.isfinite(f).all(axis=1) & valid_mask
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise DesignError(
            "forces",
            f"{int(bad.sum())} non-finite forces at valid points (first: index {first})",
            "finite forces (mark positions the object cannot occupy with valid=False)",
        )
    if not valid_mask.all():
        f = np.where(valid_mask[:, None], f, 0.0)

    normal = _unit_vector(np.eye(d)[-1] if palm_normal is None else palm_normal, d, "palm_normal")
    center = np.zeros(d) if palm_center is None else np.asarray(palm_center, dtype=np.float64)
    if center.shape != (d,) or not np.isfinite(center).all():
        raise DesignError("palm_center", palm_center, f"a finite {d}-vector, m")

    if sink_atol is not None:
        if not (math.isfinite(sink_atol) and sink_atol >= 0):
            raise DesignError("sink_atol", sink_atol, "a non-negative, finite force, N")
        threshold = float(sink_atol)
    else:
        if not (math.isfinite(sink_rtol) and sink_rtol >= 0):
            raise DesignError("sink_rtol", sink_rtol, "a non-negative, finite fraction")
        mags = np.linalg.norm(f, axis=1)
        scale = float(mags.max()) if n else 0.0
        threshold = sink_rtol * scale

    excluded = ~valid_mask[tri.simplices].all(axis=1)
    ef = element_forces(tri, f)
    magnitude = np.linalg.norm(ef, axis=1)
    sink = (magnitude <= threshold) & ~excluded
    moving = ~sink & ~excluded
    stable = isinstance(goal, StableGoal)
    if stable:
        goal_el = np.zeros(len(excluded), dtype=bool)  # found from the paths' ends below
    elif isinstance(goal, PalmGoal):
        goal_el = goal.elements(tri, center, normal)
    else:
        gmask = np.asarray(goal)
        if gmask.shape != (n,) or gmask.dtype != bool:
            raise DesignError("goal", f"{gmask.dtype} array of shape {gmask.shape}", f"a ({n},) bool point mask or a PalmGoal")
        goal_el = goal_elements_from_points(tri, gmask)
    goal_el = goal_el & ~excluded

    if palm_height is None and isinstance(goal, (PalmGoal, StableGoal)):
        palm_height = goal.object_radius
    wall = wall_faces(tri, excluded, center, normal, palm_height) if slide else np.zeros(tri.neighbors.shape, dtype=bool)
    friction = float(getattr(goal, "friction", 0.0))
    succ, exits, held, path_end = successors(
        tri, ef, moving, wall, threshold, stop=~moving | goal_el, lookahead=lookahead, friction=friction
    )

    rests = None
    if isinstance(goal, StableGoal):
        rests = find_rests(
            tri, succ, exits, path_end, excluded, ef, threshold, center, normal, seat_height=goal.object_radius,
            clearance=goal.goal_clearance, stable_fraction=goal.stable_fraction, point_force=f, friction=friction,
        )
        goal_el = rests.goal_elements()
        reach = rests.in_stable_rest()
    else:
        reach = reaches_goal(succ, goal_el)
    return Region(
        triangulation=tri,
        element_force=ef,
        successor=succ,
        goal=goal_el,
        reaches_goal=reach,
        excluded=excluded,
        sink=sink,
        exits=exits,
        held=held,
        wall=wall,
        force_threshold=threshold,
        palm_center=center,
        palm_normal=normal,
        n_invalid_points=int((~valid_mask).sum()),
        rests=rests,
    )



def wall_faces(
    tri: Triangulation, excluded: np.ndarray, palm_center: np.ndarray, palm_normal: np.ndarray,
    palm_height: float | None,
) -> np.ndarray:
    """Faces the object cannot cross but slides along, (m, d+1) bool.

    ``out[e, k]`` is true for a face opposite vertex k of a non-excluded
    element e when the element across it is excluded, or, with ``palm_height``
    (m), when it is a hull face whose vertices all lie at most ``palm_height``
    (plus :data:`PALM_HEIGHT_TOLERANCE_M`) above the palm.
    """
    nb = tri.neighbors
    out = (nb >= 0) & excluded[np.maximum(nb, 0)]
    if palm_height is not None:
        if not (math.isfinite(palm_height)):
            raise DesignError("palm_height", palm_height, "a finite height above the palm, m")
        low = (tri.points - palm_center) @ palm_normal <= palm_height + PALM_HEIGHT_TOLERANCE_M
        low_el = low[tri.simplices]  # (m, d+1)
        # The face opposite vertex k is low when every vertex but k is low.
        n_low = low_el.sum(axis=1, keepdims=True)
        face_low = (n_low - low_el) == tri.ndim
        out |= (nb < 0) & face_low
    out &= ~excluded[:, None]
    return out
