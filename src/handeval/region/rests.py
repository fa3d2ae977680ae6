"""Where quasi-static paths end: rests, their basins, and which rests are stable seats on the palm.

Every element has at most one successor (:func:`handeval.region.successor.successors`),
so the successor graph is a functional graph: each weakly connected component
holds exactly one *terminal*, an element with no successor (a sink, an element
whose path stalls against walls, or one whose path leaves the mesh) or a cycle
(paths that chase each other around a rest between elements). The component
is the terminal's *basin*, and the terminal's path *ends* in one element: where
it stalls, where it leaves the mesh, or the terminal itself (a sink, a cycle).

A *rest* is a cluster of basins whose paths end in elements that touch each
other (share a vertex): near a rest the element-wise constant force scatters
the end points of paths over a few neighbouring elements, and they are one
place. Basins whose paths leave the sampled space form rests of their own kind
(``"leaves"``): where the object leaves. A rest that stays is

- *at the palm* when one of its end elements has its centroid within
  ``clearance`` of the seat height (one object radius above the palm), and
  the hand presses it onto the palm: the force at its end elements (weighted
  by the volume ending at each) pushes into the palm by more than the sink
  threshold. (A plateau of zero force on the palm, beyond the fingers' reach,
  is no grasp: the object lies there, but nothing holds it.)
- *stable* when the paths that start near it end there too: of the volume of
  the non-excluded elements that share a vertex with its end elements (its
  *ring*), at least ``stable_fraction`` lies in its basin. At a saddle (inward
  along one direction, outward along another) about half the ring flows away;
  at a stable seat all of it flows in. A rest is stable also when its paths
  end in an element whose palm face holds a *seat*: a stable zero of the
  force along the palm, interpolated linearly between the face's vertices
  (:mod:`handeval.region.seats`). A seat narrower than an element (a notch a
  few millimetres wide on a 10 mm grid) has too few elements around it for
  the ring test, and the element-wise streamlines slide through it.

The stable goal (:class:`handeval.region.goal.StableGoal`) takes the basins of
the stable rests at the palm as the region, and their end elements as its goal
elements.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from handeval.region.triangulation import Triangulation

#: A stable rest needs more than this share of its palm-level vertices pushing towards it along the
#: palm: a majority. At a saddle half of them push away; at a corner where paths only stall, most of
#: them. (Not the ring's 3/4: a rest on a coarse grid has few vertices, e.g. 3 on Analysis I's 20 mm grid,
#: and the element-wise rest position is off by up to an element, which turns one of them.)
INWARD_MAJORITY = 0.5

#: Round-off allowance when a point is tested against the palm height (the palm's wall faces, the
#: vertices where friction acts), m.
PALM_HEIGHT_TOLERANCE_M = 1e-9

#: Kinds of a rest (see :attr:`Rests.kind`): its paths leave the sampled space; they end where
#: no force acts (the hand lets go of the object); they end at a rest the field holds.
REST_KINDS = ("leaves", "free", "rest")


@dataclass(frozen=True, eq=False)
class Rests:
    """The attractors of a successor graph, grouped into rests, with their basins.

    Attributes
    ----------
    label : (m,) int
        Rest of every element's path (an index into the per-rest arrays), -1 for
        excluded elements.
    end_element : (m,) int
        The element where every element's path ends, -1 for excluded elements.
    attractor : (m,) bool
        Elements where paths end: where a path stalls against walls, where it
        leaves the mesh, a sink, or an element of a cycle.
    position : (k, d) float, m
        Mean centroid of the elements where each rest's paths end, weighted by
        the volume of the paths ending at each.
    leaves : (k,) bool
        The rest's paths leave the sampled space (kind ``"leaves"``).
    free : (k,) bool
        The rest's paths end where no force acts, in sinks (kind ``"free"``).
    at_palm : (k,) bool
        The rest lies against the palm (see the module docstring).
    stable_fraction : (k,) float
        Volume fraction of the rest's ring that flows into it (NaN for rests
        that leave, and for rests with no ring).
    inward_share : (k,) float
        Of the palm-level vertices of a rest's end elements where the force
        along the palm is above the sink threshold (and outside the friction
        cone), the share where it points towards the rest (NaN where not
        computed). When no vertex has such a force the rest is neutral: 0
        frictionless (nothing draws the object there), 1 with friction (the
        cone holds it everywhere).
    sticks : (k,) bool
        With friction: the rest is at the palm and friction holds the object
        there. At least one palm-level vertex of its end elements is pressed
        onto the palm (by more than the sink threshold) with its force along
        the palm inside the friction cone: the object placed there does not
        move, and the paths that end at the rest ended by sticking. Always
        False frictionless.
    seated : (k,) bool
        Paths of the rest end in an element whose palm face holds a seat: a
        stable zero of the force along the palm, interpolated linearly between
        the face's vertices (:mod:`handeval.region.seats`).
    stable : (k,) bool
        At the palm, not leaving, and either converging (``stable_fraction >=
        threshold`` and a majority of inward vertices), held by friction
        (``sticks``) or seated (``seated``).
    basin_volume : (k,) float, m^3 (m^2 in 2-D)
        Volume of the elements whose paths end at the rest.
    height : (k,) float, m
        Height of ``position`` above the palm.
    """

    label: np.ndarray
    end_element: np.ndarray
    attractor: np.ndarray
    position: np.ndarray
    leaves: np.ndarray
    free: np.ndarray
    at_palm: np.ndarray
    stable_fraction: np.ndarray
    inward_share: np.ndarray
    sticks: np.ndarray
    seated: np.ndarray
    stable: np.ndarray
    basin_volume: np.ndarray
    height: np.ndarray
    _centroids: np.ndarray
    _palm_center: np.ndarray
    _palm_normal: np.ndarray

    @property
    def n_rests(self) -> int:
        return len(self.position)

    @property
    def kind(self) -> list[str]:
        """``"leaves"``, ``"free"`` or ``"rest"`` per rest (:data:`REST_KINDS`)."""
        return [REST_KINDS[0] if out else REST_KINDS[1] if free else REST_KINDS[2]
                for out, free in zip(self.leaves, self.free)]

    def in_stable_rest(self) -> np.ndarray:
        """Elements whose paths end at a stable rest at the palm (the stable goal's region), (m,) bool."""
        ok = np.zeros(self.n_rests + 1, dtype=bool)
        ok[:-1] = self.stable
        return ok[self.label]

    def goal_elements(self) -> np.ndarray:
        """Elements where paths come to a stable rest at the palm, (m,) bool."""
        return self.attractor & self.in_stable_rest()

    def fate(self, elements: np.ndarray, volume: np.ndarray) -> list[dict]:
        """Where the paths of ``elements`` (m,) bool end: one entry per rest reached, largest volume first.

        Each entry: ``kind``, ``stable``, ``at_palm``, ``position_m`` (d,) and
        ``height_m`` (the mean centroid of the elements where the paths of
        ``elements`` end, weighted by their volume; its height above the palm),
        ``volume`` (of ``elements`` ending there, m^3) and ``share`` (of their volume).
        """
        mask = elements & (self.label >= 0)
        lab, vol = self.label[mask], volume[mask]
        total = float(vol.sum())
        if total <= 0:
            return []
        per = np.bincount(lab, weights=vol, minlength=self.n_rests)
        ends = self._centroids[self.end_element[mask]]
        where = np.column_stack(
            [np.bincount(lab, weights=vol * ends[:, j], minlength=self.n_rests) for j in range(ends.shape[1])]
        ) / np.maximum(per, 1e-300)[:, None]
        kinds = self.kind
        out = []
        for k in np.argsort(-per, kind="stable"):
            if per[k] <= 0:
                break
            out.append(
                {
                    "kind": kinds[k],
                    "stable": bool(self.stable[k]),
                    "at_palm": bool(self.at_palm[k]),
                    "position_m": [float(v) for v in where[k]],
                    "height_m": float((where[k] - self._palm_center) @ self._palm_normal),
                    "volume": float(per[k]),
                    "share": float(per[k] / total),
                }
            )
        return out


def _terminals(successor: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weak component of every element and the terminal each path ends in.

    Returns ``component`` (m,) int (-1 for elements not in ``valid``) and
    ``last`` (m,) int: the element a path from each element reaches after at
    least ``m`` successor steps (a terminal element, or an element of its cycle).
    """
    m = len(successor)
    nxt = np.where(successor >= 0, successor, np.arange(m))
    # Pointer doubling: after k rounds nxt is the 2^k-th successor (terminal elements are fixed points).
    for _ in range(max(1, int(np.ceil(np.log2(max(m, 2))))) + 1):
        jumped = nxt[nxt]
        if np.array_equal(jumped, nxt):
            break
        nxt = jumped
    src = np.flatnonzero((successor >= 0) & valid)
    graph = sp.csr_matrix((np.ones(len(src), dtype=np.int8), (src, successor[src])), shape=(m, m))
    _, comp = connected_components(graph, directed=True, connection="weak")
    # Number the components of the valid elements 0..n-1 (invalid elements are components of their own).
    out = np.full(m, -1, dtype=np.int64)
    out[valid] = np.unique(comp[valid], return_inverse=True)[1].ravel()
    return out, nxt


def find_rests(
    tri: Triangulation,
    successor: np.ndarray,
    exits: np.ndarray,
    path_end: np.ndarray,
    excluded: np.ndarray,
    force: np.ndarray,
    threshold: float,
    palm_center: np.ndarray,
    palm_normal: np.ndarray,
    *,
    seat_height: float,
    clearance: float,
    stable_fraction: float,
    point_force: np.ndarray | None = None,
    friction: float = 0.0,
    seats: np.ndarray | None = None,
) -> Rests:
    """Group the ends of all paths into rests and test each for stability (module docstring).

    Parameters
    ----------
    tri : Triangulation
    successor : (m,) int
        Successor of every element, -1 for none.
    exits : (m,) bool
        Elements whose path leaves the mesh through a hull face that is no wall.
    path_end : (m,) int
        Where the streamline of a held element stalls, and the element an exit leaves from; -1 elsewhere
        (:func:`handeval.region.successor.successors`).
    excluded : (m,) bool
        Elements with an invalid vertex (never part of a path).
    force : (m, d) float, N
        Element forces.
    threshold : float, N
        The sink threshold: a rest at the palm must be pressed onto it by more.
    palm_center, palm_normal : (d,) float
    seat_height : float, m
        Height above the palm of the object resting on it (its radius).
    clearance : float, m
        A rest is at the palm when it lies at most this far from ``seat_height``.
    stable_fraction : float
        Volume fraction of the ring that must flow into a stable rest (and more
        than :data:`INWARD_MAJORITY` of the rest's palm-level vertices must
        push towards it along the palm).
    point_force : (n, d) float, N, optional
        The field at the points (the vertex forces the element forces are means
        of); without it the inward test is skipped.
    friction : float
        Coulomb coefficient at the palm: a vertex whose force along the palm
        lies inside the friction cone does not move the object, and does not
        count in the inward test.
    seats : (m,) bool, optional
        Elements holding a stable zero of the force along the palm on a palm
        face (:func:`handeval.region.seats.palm_seats`; their paths end in
        them): a rest at the palm whose paths end in one is stable.
    """
    m = tri.n_elements
    dp1 = tri.simplices.shape[1]
    valid = ~excluded
    comp, last = _terminals(successor, valid)
    n_comp = int(comp.max()) + 1 if valid.any() else 0
    vol = tri.volumes
    # One terminal per component (for a cycle: the element the pointer doubling lands on from the
    # component's first element), and the element where its path ends: where a held path stalls,
    # where an exit leaves the mesh, the terminal itself for sinks and cycles.
    valid_idx = np.flatnonzero(valid)
    _, first_of_comp = np.unique(comp[valid_idx], return_index=True)
    terminal = last[valid_idx[first_of_comp]]
    place = np.where(path_end[terminal] >= 0, path_end[terminal], terminal)
    leaving = exits[terminal] & (successor[terminal] < 0)
    basin = np.bincount(comp[valid_idx], weights=vol[valid_idx], minlength=n_comp)

    # Components whose places share a vertex (and are of one kind) are one rest: the components of the
    # bipartite graph component -- vertex of its place, with one copy of the vertices per kind.
    # Three kinds never join: paths that stay (pressed, held), paths that leave, and paths that end in a
    # sink (no force: a plateau where nothing holds the object must not lend its volume to a seat beside it).
    sink_place = (np.linalg.norm(force[place], axis=1) <= threshold) & ~leaving
    kind = np.where(leaving, 1, np.where(sink_place, 2, 0))
    vertex_node = n_comp + tri.simplices[place] + (kind * tri.n_points)[:, None]  # (n_comp, d+1)
    n_nodes = n_comp + 3 * tri.n_points
    link = sp.csr_matrix(
        (np.ones(n_comp * dp1, dtype=np.int8), (np.repeat(np.arange(n_comp), dp1), vertex_node.ravel())),
        shape=(n_nodes, n_nodes),
    )
    _, node_rest = connected_components(link, directed=False)
    rest_of_comp = node_rest[:n_comp]
    # Renumber rests in order of their first element, so labels do not depend on SciPy's numbering.
    _, first, inverse = np.unique(rest_of_comp, return_index=True, return_inverse=True)
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    rest = rank[inverse.ravel()]  # (n_comp,)
    k = len(first)
    label = np.full(m, -1, dtype=np.int64)
    label[valid] = rest[comp[valid]]
    attractor = np.zeros(m, dtype=bool)
    attractor[place] = True

    # Per rest, weighted by the basin volume of each component: where it is, whether it leaves,
    # whether the hand presses it onto the palm.
    def mean_over_rest(values: np.ndarray) -> np.ndarray:
        return np.bincount(rest, weights=basin * values, minlength=k) / np.maximum(
            np.bincount(rest, weights=basin, minlength=k), 1e-300
        )

    centroids = tri.centroids[place]
    position = np.column_stack([mean_over_rest(centroids[:, j]) for j in range(tri.ndim)])
    leaves = np.bincount(rest[leaving], minlength=k) > 0
    # Free: every path of the rest ends in a sink (no force: the hand does not hold the object there).
    in_sink = np.linalg.norm(force[place], axis=1) <= threshold
    free = (np.bincount(rest[~in_sink], minlength=k) == 0) & ~leaves
    place_height = (centroids - palm_center) @ palm_normal
    near = np.bincount(rest[np.abs(place_height - seat_height) <= clearance], minlength=k) > 0
    # Pressed onto the palm: the force where paths end pushes into it by more than the sink threshold.
    # A zero-force plateau on the palm (beyond the fingers' reach) is no grasp.
    pressing = mean_over_rest(-(force[place] @ palm_normal))
    at_palm = near & ~leaves & (pressing > threshold)
    height = (position - palm_center) @ palm_normal
    basin_volume = np.bincount(rest, weights=basin, minlength=k)

    # Rings: non-excluded elements sharing a vertex with a candidate rest's places. Candidate
    # rests share no vertex with each other (they would be one rest), so each vertex has one rest.
    fraction = np.full(k, np.nan)
    if at_palm.any():
        cand = np.flatnonzero(at_palm[rest])  # components of candidate rests
        vertex_rest = np.full(tri.n_points, -1, dtype=np.int64)
        vertex_rest[tri.simplices[place[cand]].ravel()] = np.repeat(rest[cand], dp1)
        touched = vertex_rest[tri.simplices]  # (m, d+1)
        near_el = np.flatnonzero(valid & (touched >= 0).any(axis=1))
        pairs = np.unique(
            np.column_stack([np.repeat(near_el, dp1), touched[near_el].ravel()])[touched[near_el].ravel() >= 0], axis=0
        )
        rows, cols = pairs[:, 1], pairs[:, 0]
        inside = label[cols] == rows
        total = np.bincount(rows, weights=vol[cols], minlength=k)
        flowing_in = np.bincount(rows[inside], weights=vol[cols[inside]], minlength=k)
        with np.errstate(invalid="ignore", divide="ignore"):
            fraction = np.where(at_palm & (total > 0), flowing_in / total, np.nan)
    inward = np.full(k, np.nan)
    if at_palm.any() and point_force is not None:
        inward = _inward_share(tri, place, rest, at_palm, position, point_force, palm_center, palm_normal,
                               seat_height, clearance, threshold, friction)
    converging = np.nan_to_num(inward, nan=1.0) > INWARD_MAJORITY
    sticks = np.zeros(k, dtype=bool)
    if friction > 0 and at_palm.any() and point_force is not None:
        sticks = _sticks(tri, place, rest, at_palm, point_force, palm_center, palm_normal, seat_height, threshold,
                         friction)
    seated = np.zeros(k, dtype=bool)
    if seats is not None:
        seated = np.bincount(rest[seats[place]], minlength=k) > 0
    stable = at_palm & (((np.nan_to_num(fraction, nan=0.0) >= stable_fraction) & converging) | sticks | seated)
    end_element = np.full(m, -1, dtype=np.int64)
    end_element[valid] = place[comp[valid]]
    return Rests(
        label=label,
        end_element=end_element,
        attractor=attractor,
        position=position,
        leaves=leaves,
        free=free,
        at_palm=at_palm,
        stable_fraction=fraction,
        inward_share=inward,
        sticks=sticks,
        seated=seated,
        stable=stable,
        basin_volume=basin_volume,
        height=height,
        _centroids=tri.centroids,
        _palm_center=palm_center,
        _palm_normal=palm_normal,
    )


def _rest_vertices(tri: Triangulation, place: np.ndarray, rest: np.ndarray,
                   at_palm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The (rest, vertex) pairs of the end elements of the rests at the palm, each once: two (q,) int arrays."""
    cand = np.flatnonzero(at_palm[rest])
    pairs = np.unique(np.column_stack([np.repeat(rest[cand], tri.simplices.shape[1]), tri.simplices[place[cand]].ravel()]),
                      axis=0)
    return pairs[:, 0], pairs[:, 1]


def _inward_share(
    tri: Triangulation, place: np.ndarray, rest: np.ndarray, at_palm: np.ndarray, position: np.ndarray,
    point_force: np.ndarray, palm_center: np.ndarray, palm_normal: np.ndarray, seat_height: float,
    clearance: float, threshold: float, friction: float = 0.0,
) -> np.ndarray:
    """Per rest at the palm: the share of its palm-level vertices whose force along the palm points to it.

    Where the force along the palm is negligible and the paths around converge,
    the vertices around a seat push the object towards it. A rest where paths
    only stall (pressed into a corner of walls, e.g. positions the object
    cannot occupy at the grid's resolution) has a force along the palm that
    points the same way at every vertex, half of them away from it.
    """
    k = len(position)
    out = np.full(k, np.nan)
    r, v = _rest_vertices(tri, place, rest, at_palm)
    rel = tri.points[v] - palm_center
    height = rel @ palm_normal
    low = np.abs(height - seat_height) <= clearance
    offset = (tri.points[v] - position[r]) - ((tri.points[v] - position[r]) @ palm_normal)[:, None] * palm_normal
    f = point_force[v]
    along = f - (f @ palm_normal)[:, None] * palm_normal
    into = np.maximum(-(f @ palm_normal), 0.0)
    strong = np.linalg.norm(along, axis=1) > np.maximum(threshold, friction * into)
    away = np.linalg.norm(offset, axis=1) > 1e-9
    counted = low & strong & away
    inward = counted & (np.einsum("ij,ij->i", along, offset) < 0)
    n_counted = np.bincount(r[counted], minlength=k)
    n_inward = np.bincount(r[inward], minlength=k)
    # No vertex with a force along the palm: frictionless, a neutral rest (nothing draws the object
    # there: a plateau), not a stable one; with friction, every vertex inside the cone holds the object.
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(n_counted > 0, n_inward / np.maximum(n_counted, 1), 1.0 if friction > 0 else 0.0)
    out[at_palm] = share[at_palm]
    return out


def _sticks(
    tri: Triangulation, place: np.ndarray, rest: np.ndarray, at_palm: np.ndarray, point_force: np.ndarray,
    palm_center: np.ndarray, palm_normal: np.ndarray, seat_height: float, threshold: float, friction: float,
) -> np.ndarray:
    """Per rest: friction holds the object at it (:attr:`Rests.sticks`), (k,) bool.

    A frictional rest is no seat that draws the object in: it is a patch of the
    palm where the force along it stays inside the cone, and the paths that
    reach the patch stop. The ring and inward tests of a frictionless seat do
    not apply to it: the patch's own edge is where the cone gives way, so part of
    its ring slides off outward, and the vertices beyond the edge push away.
    """
    k = int(rest.max()) + 1 if len(rest) else 0
    r, v = _rest_vertices(tri, place, rest, at_palm)
    # Only where the object touches the palm does the cone act: the vertices of the palm's wall faces.
    height = (tri.points[v] - palm_center) @ palm_normal
    low = height <= seat_height + PALM_HEIGHT_TOLERANCE_M
    f = point_force[v]
    into = -(f @ palm_normal)
    along = np.linalg.norm(f - (f @ palm_normal)[:, None] * palm_normal, axis=1)
    holds = low & (into > threshold) & (along <= friction * into)
    return np.bincount(r[holds], minlength=k) > 0


def _where_text(position: np.ndarray, height: float, palm_center: np.ndarray, palm_normal: np.ndarray) -> str:
    """A position as 'azimuth deg, distance from the palm axis mm, height mm' (3-D) or 'offset mm, height mm'."""
    rel = position - palm_center
    lateral = rel - height * palm_normal
    if len(position) == 3:
        azimuth = float(np.degrees(np.arctan2(lateral[1], lateral[0])))
        return f"azimuth {azimuth:.0f} deg, {np.linalg.norm(lateral) * 1e3:.0f} mm from the palm axis, {height * 1e3:.0f} mm up"
    return f"{lateral[0] * 1e3:.0f} mm across, {height * 1e3:.0f} mm up"


def seat_summary(stable_region, seat_elements: np.ndarray) -> dict:
    """Whether a region under the stable goal has a stable seat, and where the seat's paths end if not.

    Parameters
    ----------
    stable_region : Region
        A region computed with a :class:`~handeval.region.goal.StableGoal` (it has ``rests``).
    seat_elements : (m,) bool
        Elements at the seat whose fate is reported, e.g. the paper goal's
        disc (``acquisition_region(..., PalmGoal(r)).goal`` on the same mesh).

    Returns
    -------
    dict
        ``stable_seats`` (int): stable rests at the palm; ``fate``: where the
        seat's paths end (:meth:`Rests.fate`); ``text``: one line for tables,
        e.g. ``"1 stable"`` or ``"no stable seat: leaves at azimuth 60 deg, 95 mm
        from the palm axis, 52 mm up (100 %)"``.
    """
    rests = stable_region.rests
    n_stable = int(rests.stable.sum())
    fate = rests.fate(seat_elements, stable_region.triangulation.volumes)
    if n_stable:
        text = f"{n_stable} stable"
    elif not fate:
        text = "no stable seat: the object cannot reach the palm centre"
    else:
        top = fate[0]
        if top["kind"] == "leaves":
            what = "leaves at"
        elif top["kind"] == "free":
            what = "is let go (no force) at"
        elif top["at_palm"]:
            what = "unstable rest at"
        else:
            what = "comes to rest, not pressed onto the palm, at"
        where = _where_text(
            np.asarray(top["position_m"]), top["height_m"], stable_region.palm_center, stable_region.palm_normal
        )
        text = f"no stable seat: {what} {where} ({top['share']:.0%})"
    return {"stable_seats": n_stable, "fate": fate, "text": text}
