"""The acquisition region (paper, section IV-B): elements whose force path reaches the goal."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from handeval.design.errors import DesignError
from handeval.region.goal import PalmGoal, StableGoal, goal_elements_from_points
from handeval.region.reach import reaches_goal
from handeval.region.rests import PALM_HEIGHT_TOLERANCE_M, Rests, find_rests
from handeval.region.seats import palm_seats
from handeval.region.successor import LOOKAHEAD, element_forces, successors, successors_sharing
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
        field itself (see :mod:`handeval.region.rests`; with ``slide``, a seat
        narrower than an element ends the paths that enter it, see
        :mod:`handeval.region.seats`). :class:`PalmGoal`:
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
    return acquisition_regions(
        points, forces, (goal,), palm_normal=palm_normal, palm_center=palm_center, valid=valid,
        triangulation=triangulation, sink_rtol=sink_rtol, sink_atol=sink_atol, slide=slide, palm_height=palm_height,
        lookahead=lookahead,
    )[0]


def acquisition_regions(
    points: object,
    forces: object,
    goals: Sequence[object],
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
) -> list[Region]:
    """The regions of one field under several goals: :func:`acquisition_region` for each goal, in their order.

    Each region equals its own :func:`acquisition_region` call bit for bit;
    what the goals share is computed once: the element forces, sinks and
    walls, and the streamlines of goals with the same walls and friction (a
    :class:`PalmGoal`'s streamlines are those of a :class:`StableGoal` of the
    same radius cut where they enter its disc, see
    :func:`handeval.region.successor.successors_sharing`). The arguments are
    those of :func:`acquisition_region`, ``goals`` a sequence of its ``goal``.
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
    goal_elements = [_goal_elements(goal, tri, center, normal, n, excluded) for goal in goals]
    heights = [
        goal.object_radius if palm_height is None and isinstance(goal, (PalmGoal, StableGoal)) else palm_height
        for goal in goals
    ]
    frictions = [float(getattr(goal, "friction", 0.0)) for goal in goals]
    walls: dict[float | None, np.ndarray] = {}
    for height in heights:
        if height not in walls:
            walls[height] = (
                wall_faces(tri, excluded, center, normal, height) if slide else np.zeros(tri.neighbors.shape, dtype=bool)
            )
    # Seats inside palm elements (handeval.region.seats), per seat height: the stable goal's streamlines
    # end on entering one. Only with sliding: without it no path moves along the palm.
    seats: dict[float | None, np.ndarray] = {}
    for i, goal in enumerate(goals):
        height = heights[i]
        if isinstance(goal, StableGoal) and slide and height is not None and height not in seats:
            faces = palm_faces(tri, excluded, center, normal, height)
            seats[height] = palm_seats(tri, f, faces, center, normal, threshold) & moving
    stops = [goal_elements[i] if goal_elements[i] is not None else seats.get(heights[i]) for i in range(len(goals))]
    # One pass of streamlines per (walls, friction): goals with a goal set (or seats) stop on entering it.
    paths: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
    for height, friction in dict.fromkeys(zip(heights, frictions)):
        members = [i for i in range(len(goals)) if heights[i] == height and frictions[i] == friction]
        wall = walls[height]
        if len(members) == 1:
            i = members[0]
            stop = ~moving if stops[i] is None else ~moving | stops[i]
            paths[i] = successors(tri, ef, moving, wall, threshold, stop=stop, lookahead=lookahead, friction=friction)
            continue
        cut = [i for i in members if stops[i] is not None]
        masks = tuple(mask for mask in (stops[i] for i in cut) if mask is not None)
        base, extra = successors_sharing(
            tri, ef, moving, wall, threshold, stop=~moving, lookahead=lookahead, friction=friction, also_stop=masks
        )
        for i in members:
            paths[i] = base
        for i, result in zip(cut, extra):
            paths[i] = result
    for i, goal in enumerate(goals):
        seat = seats.get(heights[i]) if isinstance(goal, StableGoal) else None
        if seat is not None and seat.any():
            # A seat element is where its paths end: no successor, held there.
            succ, exits, held, path_end = paths[i]
            paths[i] = (np.where(seat, -1, succ), exits & ~seat, held | seat,
                        np.where(seat, np.arange(len(seat)), path_end))

    regions = []
    for i, goal in enumerate(goals):
        succ, exits, held, path_end = paths[i]
        rests = None
        if isinstance(goal, StableGoal):
            rests = find_rests(
                tri, succ, exits, path_end, excluded, ef, threshold, center, normal, seat_height=goal.object_radius,
                clearance=goal.goal_clearance, stable_fraction=goal.stable_fraction, point_force=f,
                friction=frictions[i], seats=seats.get(heights[i]),
            )
            goal_el = rests.goal_elements()
            reach = rests.in_stable_rest()
        else:
            palm_goal = goal_elements[i]
            assert palm_goal is not None  # only a StableGoal has none
            goal_el = palm_goal
            reach = reaches_goal(succ, goal_el)
        regions.append(Region(
            triangulation=tri,
            element_force=ef,
            successor=succ,
            goal=goal_el,
            reaches_goal=reach,
            excluded=excluded,
            sink=sink,
            exits=exits,
            held=held,
            wall=walls[heights[i]],
            force_threshold=threshold,
            palm_center=center,
            palm_normal=normal,
            n_invalid_points=int((~valid_mask).sum()),
            rests=rests,
        ))
    return regions


def _goal_elements(
    goal: object, tri: Triangulation, center: np.ndarray, normal: np.ndarray, n: int, excluded: np.ndarray
) -> np.ndarray | None:
    """A goal's goal elements, (m,) bool, without excluded ones; None for a :class:`StableGoal` (found from the paths)."""
    if isinstance(goal, StableGoal):
        return None
    if isinstance(goal, PalmGoal):
        goal_el = goal.elements(tri, center, normal)
    else:
        gmask = np.asarray(goal)
        if gmask.shape != (n,) or gmask.dtype != bool:
            raise DesignError("goal", f"{gmask.dtype} array of shape {gmask.shape}", f"a ({n},) bool point mask or a PalmGoal")
        goal_el = goal_elements_from_points(tri, gmask)
    return goal_el & ~excluded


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
        out |= palm_faces(tri, excluded, palm_center, palm_normal, palm_height)
    out &= ~excluded[:, None]
    return out


def palm_faces(
    tri: Triangulation, excluded: np.ndarray, palm_center: np.ndarray, palm_normal: np.ndarray, palm_height: float,
) -> np.ndarray:
    """Hull faces where the object touches the palm, (m, d+1) bool.

    ``out[e, k]``: the face opposite vertex k of the non-excluded element e is
    a hull face whose vertices all lie at most ``palm_height`` (m, plus
    :data:`PALM_HEIGHT_TOLERANCE_M`) above the palm.
    """
    if not (math.isfinite(palm_height)):
        raise DesignError("palm_height", palm_height, "a finite height above the palm, m")
    low = (tri.points - palm_center) @ palm_normal <= palm_height + PALM_HEIGHT_TOLERANCE_M
    low_el = low[tri.simplices]  # (m, d+1)
    # The face opposite vertex k is low when every vertex but k is low.
    n_low = low_el.sum(axis=1, keepdims=True)
    face_low = (n_low - low_el) == tri.ndim
    return (tri.neighbors < 0) & face_low & ~excluded[:, None]
