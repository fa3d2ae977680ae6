"""Element forces and the successor of every element (the paper's matrix A, one entry per row).

Each element carries the mean force of its vertices, applied at its centroid.
Its successor is the neighbour across the face that the ray from the centroid
along that force leaves through. With barycentric coordinates ``lambda_k``
(all equal to 1/(d+1) at the centroid) the ray leaves through the face
opposite the vertex whose coordinate falls fastest, ``argmin_k grad(lambda_k) . F``,
so one small matrix product per element finds it.
"""

from __future__ import annotations

import numpy as np

from handeval.region.triangulation import Triangulation


def element_forces(tri: Triangulation, forces: np.ndarray) -> np.ndarray:
    """Mean of the vertex forces of every element.

    Parameters
    ----------
    tri : Triangulation
    forces : (n, d) float, N

    Returns
    -------
    (m, d) float, N
    """
    d = tri.ndim
    out = forces[tri.simplices[:, 0]].copy()
    for k in range(1, d + 1):
        out += forces[tri.simplices[:, k]]
    out /= d + 1
    return out


def exit_faces(tri: Triangulation, force: np.ndarray, elements: np.ndarray | None = None) -> np.ndarray:
    """Local index (0..d) of the face each element's centroid ray leaves through.

    Parameters
    ----------
    tri : Triangulation
    force : (m, d) float
        Element forces (only their directions matter).
    elements : (k,) int, optional
        Restrict to these elements (``force`` is then (k, d)).

    Returns
    -------
    (m,) or (k,) int
        Face k is the face opposite vertex k (SciPy's ``neighbors`` convention).

    Notes
    -----
    Ties (a ray through an edge or a vertex) go to the lowest local index:
    deterministic, part of the mesh artefact.

    Flat elements (zero volume, see :data:`~handeval.region.triangulation.FLAT_RTOL`)
    have no barycentric coordinates. Their faces lie on two sides of their
    plane; the ray leaves towards the side the force points to (faces whose
    neighbour lies on that side), and among those through the face whose centre
    is most nearly in the force's direction. A force in the plane only uses the
    second criterion.
    """
    idx = np.arange(tri.n_elements) if elements is None else np.asarray(elements)
    rates = np.einsum("ekj,ej->ek", tri.bary_grad[idx], force)
    faces = np.argmin(rates, axis=1)
    flat = tri.flat[idx]
    if flat.any():
        fd = tri.flat_data()
        pos = np.searchsorted(fd["index"], idx[flat])
        f = force[flat]
        fnorm = np.linalg.norm(f, axis=1)
        fnorm[fnorm == 0] = 1.0
        through = np.einsum("fj,fj->f", f, fd["normal"][pos]) / fnorm
        through[np.abs(through) <= 1e-9] = 0.0
        primary = fd["side"][pos] * np.sign(through)[:, None]  # +1 favourable side, -1 wrong side
        face_dir = fd["face_dir"][pos]
        dn = np.linalg.norm(face_dir, axis=2)
        dn[dn == 0] = 1.0
        secondary = np.einsum("fkj,fj->fk", face_dir, f) / (dn * fnorm[:, None])
        faces[flat] = np.argmax(4.0 * primary + secondary, axis=1)
    return faces


#: Element crossings a successor looks ahead by default (see :func:`successors`).
#: With one crossing (the paper's rule) the path restarts from a centroid after
#: every element, and the restarts bend it: on a grid a slightly tilted force
#: keeps leaving through the same face (the tilt is lost), on scattered points
#: the path takes a random walk. When the region's boundary runs along the
#: flow (the object dropping onto the palm beside the goal) that error decides
#: membership: for the paper hand at theta = 120 deg, s = 70 mm, r = 40 mm the
#: three sectors spread 12 % on Sobol points with one crossing, 1.0 % with 32
#: (1.0 % also with the exact streamline), at about 0.5 s for 450,000 elements.
LOOKAHEAD = 32


def successors(
    tri: Triangulation,
    force: np.ndarray,
    moving: np.ndarray,
    wall: np.ndarray | None = None,
    threshold: float = 0.0,
    *,
    stop: np.ndarray | None = None,
    lookahead: int = 1,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Successor of every element: where its centroid's streamline is after ``lookahead`` element crossings.

    Parameters
    ----------
    tri : Triangulation
    force : (m, d) float, N
        Element forces (constant over each element).
    moving : (m,) bool
        Elements that move (force above the sink threshold, not excluded).
    wall : (m, d+1) bool, optional
        ``wall[e, k]``: the face opposite vertex k of e is a wall, a boundary
        the object cannot cross but slides along (the palm, a finger at rest;
        see :func:`handeval.region.acquisition_region`). Default: no walls.
    threshold : float, N
        A force projected onto the walls it presses on that is at most this
        large holds the object there (the element is *held*).
    stop : (m,) bool, optional
        Elements where a streamline ends early (goal, sink, excluded): the
        successor is the first such element it enters. Default: not moving.
    lookahead : int
        Element crossings per successor. 1 is the paper's rule: the
        neighbour across the face the centroid's ray leaves through. More
        crossings follow the exact streamline of the element-wise constant
        force (straight within an element, continued from the point where it
        enters the next one) and restart from a centroid only every
        ``lookahead`` crossings (see :data:`LOOKAHEAD`).

    Returns
    -------
    successor : (m,) int
        The element reached, -1 for none (sinks, excluded and held elements,
        streamlines leaving the hull).
    exits : (m,) bool
        Moving elements whose streamline leaves the mesh through a hull face
        that is no wall.
    held : (m,) bool
        Moving elements whose streamline ends pressed onto walls with a
        negligible tangential force (or in a corner of d walls): the object
        rests against the wall there.

    Notes
    -----
    Sliding is the quasi-static, frictionless motion along a constraint: when
    a streamline meets a wall face with outward unit normal ``n`` (the force
    presses on the wall, ``F . n > 0``), the wall's reaction removes the
    normal part and the object moves along ``F - (F . n) n``, within the same
    element, until it leaves through another face; a second wall leaves the
    direction along both (an edge, in 3-D), a d-th none. Entering the next
    element, the object takes that element's force again. A streamline that
    would leave an element back through the face it entered by (both
    elements push onto their common face: the object slides along it, a
    Filippov sliding mode) treats that face as a wall: its force is projected
    onto it. Without this, it would zig-zag across the face and spend its
    crossings without getting anywhere.

    The first crossing from the centroid uses :func:`exit_faces` (so flat
    elements follow their own rule); a streamline that enters a flat element
    ends there (its successor is that element).
    """
    m, dp1 = tri.simplices.shape
    if wall is None:
        wall = np.zeros((m, dp1), dtype=bool)
    if stop is None:
        stop = ~moving
    if not (isinstance(lookahead, (int, np.integer)) and lookahead >= 1):
        from handeval.design.errors import DesignError

        raise DesignError("lookahead", lookahead, "a positive integer (element crossings per successor)")
    succ = np.full(m, -1, dtype=np.int64)
    exits = np.zeros(m, dtype=bool)
    held = np.zeros(m, dtype=bool)
    own = np.flatnonzero(moving)
    el = own.copy()
    x = tri.centroids[own].copy()
    f = force[own].copy()
    blocked = np.zeros((len(own), dp1), dtype=bool)
    crossings = np.zeros(len(own), dtype=np.int64)
    entry = np.full(len(own), -1, dtype=np.int64)  # local index of the face the streamline came in through
    first = True
    while len(own):
        if first:
            face = exit_faces(tri, force[own], own)
            step = np.full(len(own), np.nan)
            first = False
        else:
            face, step = _leaving_face(tri, el, x, f, blocked)
            stalled = ~np.isfinite(step)
            held[own[stalled]] = True
            keep = ~stalled
            own, el, x, f, blocked, crossings, entry, face, step = (
                a[keep] for a in (own, el, x, f, blocked, crossings, entry, face, step)
            )
        # Back out through the face it came in: both elements push onto their common face,
        # and the object slides along it (treated as a wall for this visit).
        hit_wall = (wall[el, face] | (face == entry)) & ~tri.flat[el]
        # Walls: slide within the element, with the force projected onto every wall met.
        rows = np.flatnonzero(hit_wall)
        if len(rows):
            if np.isnan(step[rows]).any():
                fresh = rows[np.isnan(step[rows])]
                step[fresh] = _distance_to_face(tri, el[fresh], x[fresh], f[fresh], face[fresh])
            x[rows] += step[rows, None] * f[rows]
            blocked[rows, face[rows]] = True
            normal = _outward_normals(tri, el[rows])
            f[rows] = _project_out(force[el[rows]], normal, blocked[rows])
            weak = np.linalg.norm(f[rows], axis=1) <= threshold
            weak |= blocked[rows].sum(axis=1) >= tri.ndim
            held[own[rows[weak]]] = True
        # Crossings into the neighbour.
        cross = np.flatnonzero(~hit_wall)
        nxt = tri.neighbors[el[cross], face[cross]]
        outside = nxt < 0
        exits[own[cross[outside]]] = True
        inside = cross[~outside]
        nxt = nxt[~outside]
        crossings[inside] += 1
        ends = stop[nxt] | tri.flat[nxt] | (crossings[inside] >= lookahead)
        succ[own[inside[ends]]] = nxt[ends]
        go = inside[~ends]
        if len(go):
            gstep = step[go]
            fresh = np.isnan(gstep)
            if fresh.any():
                gstep[fresh] = _distance_to_face(tri, el[go[fresh]], x[go[fresh]], f[go[fresh]], face[go[fresh]])
            x[go] += gstep[:, None] * f[go]
            came_from = el[go]
            el[go] = nxt[~ends]
            entry[go] = np.argmax(tri.neighbors[el[go]] == came_from[:, None], axis=1)
            f[go] = force[el[go]]
            blocked[go] = False
        alive = np.zeros(len(own), dtype=bool)
        alive[go] = True
        if len(rows):
            alive[rows[~weak]] = True
        own, el, x, f, blocked, crossings, entry = (a[alive] for a in (own, el, x, f, blocked, crossings, entry))
    return succ, exits, held


def _barycentric(tri: Triangulation, el: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Barycentric coordinates of points ``x`` (k, d) in elements ``el`` (k,): (k, d+1)."""
    v0 = tri.points[tri.simplices[el, 0]]
    lam = np.einsum("ekj,ej->ek", tri.bary_grad[el], x - v0)
    lam[:, 0] += 1.0
    return lam


def _leaving_face(
    tri: Triangulation, el: np.ndarray, x: np.ndarray, f: np.ndarray, blocked: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Face through which the ray ``x + t f`` leaves element ``el``, and its length t (inf: it does not)."""
    lam = np.maximum(_barycentric(tri, el, x), 0.0)
    rate = np.einsum("ekj,ej->ek", tri.bary_grad[el], f)
    # A coordinate that falls at a rate below round-off of the others does not count.
    scale = np.abs(rate).max(axis=1, keepdims=True)
    falling = (rate < -1e-12 * scale) & ~blocked
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(falling, lam / np.where(falling, -rate, 1.0), np.inf)
    face = np.argmin(t, axis=1)
    return face, t[np.arange(len(el)), face]


def _distance_to_face(tri: Triangulation, el: np.ndarray, x: np.ndarray, f: np.ndarray, face: np.ndarray) -> np.ndarray:
    """Ray parameter t at which ``x + t f`` reaches face ``face`` of ``el`` (k,)."""
    lam = _barycentric(tri, el, x)[np.arange(len(el)), face]
    rate = np.einsum("ej,ej->e", tri.bary_grad[el, face], f)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(rate < 0, np.maximum(lam, 0.0) / -rate, 0.0)
    return t


def _outward_normals(tri: Triangulation, el: np.ndarray) -> np.ndarray:
    """Outward unit normals of the faces of elements ``el``: (k, d+1, d) (face k opposite vertex k)."""
    grad = tri.bary_grad[el]
    return -grad / np.linalg.norm(grad, axis=2, keepdims=True)


def _project_out(force: np.ndarray, normal: np.ndarray, blocked: np.ndarray) -> np.ndarray:
    """Force minus its part in the span of the blocked faces' normals. (k, d)."""
    out = force.copy()
    counts = blocked.sum(axis=1)
    for c in np.unique(counts):
        if c == 0:
            continue
        rows = np.flatnonzero(counts == c)
        cols = np.nonzero(blocked[rows])[1].reshape(len(rows), c)
        basis = normal[rows[:, None], cols]  # (r, c, d): rows are normals
        # Orthonormalise (the normals of distinct faces are independent) and subtract.
        q, _ = np.linalg.qr(np.transpose(basis, (0, 2, 1)))  # (r, d, c)
        out[rows] -= np.einsum("rdc,rc->rd", q, np.einsum("rdc,rd->rc", q, force[rows]))
    return out
