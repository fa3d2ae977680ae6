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

#: Streamlines followed together (a block's arrays stay in the CPU cache; results do not depend on it).
PATH_BLOCK = 1 << 16


def successors(
    tri: Triangulation,
    force: np.ndarray,
    moving: np.ndarray,
    wall: np.ndarray | None = None,
    threshold: float = 0.0,
    *,
    stop: np.ndarray | None = None,
    lookahead: int = 1,
    friction: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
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
    friction : float
        Coulomb coefficient between the object and the walls: an object pressed
        onto walls sticks (is *held*) where the force along them is at most
        ``friction`` times the force into them. 0 (default): frictionless sliding.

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
    end : (m,) int
        For held elements the element where the streamline stalls, for exits
        the element it leaves the mesh from; -1 elsewhere.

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
    base, _ = successors_sharing(
        tri, force, moving, wall, threshold, stop=stop, lookahead=lookahead, friction=friction
    )
    return base


Successors = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def successors_sharing(
    tri: Triangulation,
    force: np.ndarray,
    moving: np.ndarray,
    wall: np.ndarray | None = None,
    threshold: float = 0.0,
    *,
    stop: np.ndarray | None = None,
    lookahead: int = 1,
    friction: float = 0.0,
    also_stop: tuple[np.ndarray, ...] = (),
) -> tuple[Successors, list[Successors]]:
    """:func:`successors`, and those of the same streamlines stopped also on entering each mask of ``also_stop``.

    Parameters
    ----------
    tri, force, moving, wall, threshold, stop, lookahead, friction
        As :func:`successors`.
    also_stop : tuple of (m,) bool
        Further stop sets, e.g. the goal elements of a goal whose streamlines
        end on entering its goal (:class:`~handeval.region.goal.PalmGoal`),
        beside one whose streamlines go on (:class:`~handeval.region.goal.StableGoal`).

    Returns
    -------
    base : (successor, exits, held, end)
        :func:`successors` with ``stop``.
    extra : list of (successor, exits, held, end)
        Per mask of ``also_stop``: :func:`successors` with ``stop | mask``,
        the same arrays, computed from the same streamlines in one pass.

    Notes
    -----
    A streamline stopped on entering a mask is the streamline that goes on,
    cut at its first entry into the mask: every crossing before it is the same
    arithmetic on the same row (the loop works row by row), so each extra
    result equals a separate :func:`successors` call bit for bit
    (``tests/region/test_shared_successors.py``). The pass costs about one
    call, the one whose streamlines go furthest.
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
    end = np.full(m, -1, dtype=np.int64)
    geo = _path_geometry(tri)
    # Per element, gathered by rows at every crossing (separate arrays: contiguous rows, numpy's
    # fast loops). With the rates of the barycentric coordinates along the element's own force,
    # a streamline that moves with it (the common case) looks them up instead of recomputing them.
    record = (geo["vertex0"], np.ascontiguousarray(force), *_falling_rates(tri.bary_grad, force))
    # A flat element slides along no wall. Streamlines end on entering a flat element, so
    # only a starting element can be flat, and its entry face is -1.
    face_code = geo["face_code"] | (wall & ~tri.flat[:, None]).ravel()
    halt = stop | tri.flat
    own = np.flatnonzero(moving)
    masks = tuple(np.asarray(mask, dtype=bool) for mask in also_stop)
    firsts = tuple(np.full(m, -1, dtype=np.int64) for _ in masks)  # per mask: the first of its elements entered
    # Streamlines are independent: follow them in blocks that keep the loop's arrays in cache.
    for start in range(0, len(own), PATH_BLOCK):
        _follow(
            tri, record, face_code, own[start:start + PATH_BLOCK], force, threshold, halt, lookahead, succ, exits, held,
            end, friction, masks, firsts,
        )
    extra = []
    for entered in firsts:
        # Entering the mask before the streamline ends otherwise: it ends there (a successor, no exit, not held).
        cut = entered >= 0
        extra.append((np.where(cut, entered, succ), exits & ~cut, held & ~cut, np.where(cut, -1, end)))
    return (succ, exits, held, end), extra


def _follow(
    tri: Triangulation, record: tuple, face_code: np.ndarray, own: np.ndarray, force: np.ndarray,
    threshold: float, halt: np.ndarray, lookahead: int, succ: np.ndarray, exits: np.ndarray, held: np.ndarray,
    end: np.ndarray, friction: float = 0.0, masks: tuple[np.ndarray, ...] = (), firsts: tuple[np.ndarray, ...] = (),
) -> None:
    """Follow the streamlines of elements ``own`` (k,), writing ``succ``, ``exits``, ``held``, ``end`` in place.

    ``record``: per element its first vertex (m, d), its force (m, d), and the
    negated rates and floors (m, d+1) of its barycentric coordinates along that
    force (see :func:`_falling_rates`). ``face_code`` (m*(d+1),) int: per face
    ``(neighbour + 1) << 4 | (mirror + 1) << 1 | wall`` (see :func:`_path_geometry`),
    so that one gather fetches all three; walls are never flat elements' faces.
    ``halt`` (m,) bool: streamlines end on entering these elements.
    ``masks`` (m,) bool each, ``firsts`` (m,) int each: per mask, the first
    element of the mask each streamline enters is written to ``firsts`` (where
    it is still -1); the streamline goes on.
    """
    d = tri.ndim
    dp1 = d + 1
    # Kuhn grids have few distinct gradients: gather them from the small table (same values).
    grad_table, shape_of = (tri.grad_table, tri.shape_of) if tri.shape_of is not None else (tri.bary_grad, None)
    # One row per streamline; rows that end are dropped (all arrays together) once enough have.
    el = own.copy()
    x = tri.centroids[own].copy()
    f = force[own].copy()
    blocked = np.zeros((len(own), dp1), dtype=bool)
    crossings = np.zeros(len(own), dtype=np.int64)
    entry = np.full(len(own), -1, dtype=np.int64)  # local index of the face the streamline came in through
    active = np.ones(len(own), dtype=bool)
    fresh = np.zeros(len(own), dtype=bool)  # entered a new element: f is that element's force
    fresh_all = False
    first = True
    while len(own):
        if first:
            face = exit_faces(tri, force[own], own)
            step = np.full(len(own), np.nan)
            live = active
        else:
            # np.take gathers whole rows about twice as fast as fancy indexing (same values).
            v0, f_el, neg_rate, floor = (np.take(a, el, axis=0) for a in record)
            grad = np.take(grad_table, el if shape_of is None else np.take(shape_of, el), axis=0)
            if fresh_all:
                f = f_el
            else:
                # np.where(fresh, new, f) without the (k, d) select: copy back the few rows that keep f
                # (a force projected onto walls), and compute their rates.
                keep = np.flatnonzero(~fresh)
                f_el[keep] = f[keep]
                f = f_el
                neg_rate[keep], floor[keep] = _falling_rates(grad[keep], f[keep])
            if blocked.any():
                np.copyto(floor, np.inf, where=blocked)
            face, step = _leaving_face(grad, v0, x, neg_rate, floor)
            _prefer_walls_at_start(face, step, grad, v0, x, neg_rate, floor, face_code, el, dp1)
            stalled = ~np.isfinite(step)  # no direction left that leaves the element
            if stalled.any():
                held[own[active & stalled]] = True
                end[own[active & stalled]] = el[active & stalled]
                live = active & ~stalled
            else:
                live = active
        at = el * dp1 + face
        # Back out through the face it came in: both elements push onto their common face,
        # and the object slides along it (treated as a wall for this visit).
        code = face_code[at]
        hit_wall = ((code & 1).astype(bool) | (face == entry)) & live
        # Walls: slide within the element, with the force projected onto every wall met.
        rows = np.flatnonzero(hit_wall)
        if len(rows):
            if first:
                step[rows] = _distance_to_face(tri, el[rows], x[rows], f[rows], face[rows])
            x[rows] += step[rows, None] * f[rows]
            blocked[rows, face[rows]] = True
            # Normals only of the elements met at a wall, kept on the mesh for the next call.
            normals, face_q = _wall_frames(tri, el[rows])
            f[rows] = _project_out(force[el[rows]], normals, blocked[rows], face_q)
            along = np.linalg.norm(f[rows], axis=1)
            weak = along <= threshold
            if friction > 0:
                # Sticks inside the friction cone: the force along the walls at most mu times the force into them.
                weak |= along <= friction * np.linalg.norm(force[el[rows]] - f[rows], axis=1)
            weak |= blocked[rows].sum(axis=1) >= d
            held[own[rows[weak]]] = True
            end[own[rows[weak]]] = el[rows[weak]]
        # Crossings into the neighbour.
        cross = live & ~hit_wall
        nxt = (code >> 4) - 1
        outside = nxt < 0
        if outside.any():
            exits[own[cross & outside]] = True
            end[own[cross & outside]] = el[cross & outside]
            inside = cross & ~outside
        else:
            inside = cross
        crossings += inside
        nxt_el = np.where(inside, nxt, 0)
        for mask, entered in zip(masks, firsts):
            enters = np.flatnonzero(inside & mask[nxt_el])
            if len(enters):
                starts = own[enters]
                new = entered[starts] < 0
                entered[starts[new]] = nxt[enters[new]]
        ends = inside & (halt[nxt_el] | (crossings >= lookahead))
        if ends.any():
            succ[own[ends]] = nxt[ends]
            go = inside & ~ends
        else:
            go = inside
        n_go = np.count_nonzero(go)
        alive = go.copy()
        if len(rows):
            alive[rows[~weak]] = True
        fresh = go
        fresh_all = n_go == len(go)
        if fresh_all and not first:
            # Every streamline crosses (the common case): update in place, same arithmetic.
            x += step[:, None] * f
            entry = ((code >> 1) & 7) - 1
            el = nxt_el
            blocked[:] = False
        elif n_go:
            if first:
                g_rows = np.flatnonzero(go)
                step[g_rows] = _distance_to_face(tri, el[g_rows], x[g_rows], f[g_rows], face[g_rows])
            # np.where(go, moved, unchanged) for each array, as a copy back of the rows that do not go.
            keep = np.flatnonzero(~go)
            with np.errstate(invalid="ignore"):  # rows that do not go may hold step = inf
                x_new = x + step[:, None] * f
            x_new[keep] = x[keep]
            x = x_new
            entry_new = ((code >> 1) & 7) - 1
            entry_new[keep] = entry[keep]
            entry = entry_new
            el_new = nxt_el.copy()
            el_new[keep] = el[keep]
            el = el_new
            blocked_new = np.zeros_like(blocked)
            blocked_new[keep] = blocked[keep]
            blocked = blocked_new
        first = False
        n_alive = int(alive.sum())
        if n_alive < 0.875 * len(own):
            own, el, x, f, blocked, crossings, entry, fresh = (
                a[alive] for a in (own, el, x, f, blocked, crossings, entry, fresh)
            )
            fresh_all = bool(fresh.all())
            active = np.ones(n_alive, dtype=bool)
        else:
            active = alive


def _path_geometry(tri: Triangulation) -> dict:
    """Per-triangulation arrays of the streamline loop, computed once and cached in ``tri.cache``.

    ``vertex0`` (m, d): each element's first vertex; ``face_code`` (m*(d+1),) int:
    for face k of e (raveled ``neighbors`` order) ``(neighbour + 1) << 4 | (mirror + 1) << 1``,
    where mirror is the local index of the same face in the neighbour across it (-1 on
    the hull); bit 0 is left for the call's wall flag.
    """
    geo = tri.cache.get("successor/path_geometry")
    if geo is not None:
        return geo
    nb = np.ascontiguousarray(tri.neighbors).ravel().astype(np.int64)
    geo = {
        "vertex0": tri.points[tri.simplices[:, 0]],
        "face_code": ((nb + 1) << 4) | ((tri.mirror.ravel() + 1) << 1),
    }
    tri.cache["successor/path_geometry"] = geo
    return geo


def _barycentric(tri: Triangulation, el: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Barycentric coordinates of points ``x`` (k, d) in elements ``el`` (k,): (k, d+1)."""
    v0 = tri.points[tri.simplices[el, 0]]
    lam = np.einsum("ekj,ej->ek", tri.bary_grad[el], x - v0)
    lam[:, 0] += 1.0
    return lam


def _falling_rates(grad: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Negated rates ``-grad(lambda_k) . f`` (k, d+1), and floors (k, d+1): 0 where the coordinate falls, inf where not.

    ``grad`` (k, d+1, d) barycentric gradients, ``f`` (k, d) directions. A
    coordinate that falls at a rate below round-off of the others does not count.
    """
    rate = np.einsum("ekj,ej->ek", grad, f)
    size = np.abs(rate)
    scale = size[:, 0]
    for k in range(1, size.shape[1]):
        scale = np.maximum(scale, size[:, k])  # the row's largest |rate| (exact, any order)
    floor = np.where(rate < -1e-12 * scale[:, None], 0.0, np.inf)
    return np.negative(rate, out=rate), floor


def _leaving_face(
    grad: np.ndarray, v0: np.ndarray, x: np.ndarray, neg_rate: np.ndarray, floor: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Face through which the ray ``x + t f`` leaves each element, and its length t (inf: it does not).

    ``grad`` (k, d+1, d) and ``v0`` (k, d) are the elements' barycentric
    gradients and first vertices; ``x`` (k, d); ``neg_rate`` (k, d+1) the
    negated rates of the coordinates along f and ``floor`` (k, d+1) inf at
    the faces it cannot leave through (coordinates that do not fall, blocked
    faces), 0 elsewhere, see :func:`_falling_rates`.
    """
    lam = np.einsum("ekj,ej->ek", grad, x - v0)
    lam[:, 0] += 1.0
    np.maximum(lam, 0.0, out=lam)
    # Divide everywhere, then keep the falling entries: faster than a masked divide or a
    # select, same values: fmax(t, inf) is inf (t NaN included), fmax(t, 0) is t as t >= 0 there
    # (a -0 may come back as +0: the same number).
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.divide(lam, neg_rate, out=lam)
    np.fmax(t, floor, out=t)
    # np.argmin(t, axis=1) and its value, column by column (faster on d+1 columns): the row
    # minimum, then the first column holding it (the count of leading columns that do not).
    # (x, the gradients and the rates are finite, so t holds no NaN.)
    best = t[:, 0]
    for k in range(1, t.shape[1]):
        best = np.minimum(best, t[:, k])
    before = t[:, 0] != best
    face = before.astype(np.intp)
    for k in range(1, t.shape[1] - 1):
        before &= t[:, k] != best
        face += before
    return face, best


#: A barycentric coordinate at most this is on its face (round-off of points computed on faces).
ON_FACE_LAMBDA = 1e-10


def _prefer_walls_at_start(
    face: np.ndarray, step: np.ndarray, grad: np.ndarray, v0: np.ndarray, x: np.ndarray, neg_rate: np.ndarray,
    floor: np.ndarray, face_code: np.ndarray, el: np.ndarray, dp1: int,
) -> None:
    """Where a ray leaves at once through several faces (``x`` on their common edge), take a wall among them.

    An object sliding along the palm enters the next element on an edge that
    lies on the palm. Its force presses into the palm and may also fall across
    the face it came in through, both at distance 0; taking that face would
    count as sliding back (both elements pushing onto their common face) and,
    with the palm met next, stall the object in the element's corner although
    the force along the palm moves it on. The wall comes first: the force is
    projected onto the palm, and the object slides on. Rewrites ``face`` in place.
    """
    # The rows whose ray leaves within round-off of where it is: the chosen face's coordinate, step x its
    # falling rate (the clamped coordinate _leaving_face divided), is ~ 0. Only those rows are looked at.
    rate_at = np.take_along_axis(neg_rate, face[:, None], axis=1)[:, 0]
    with np.errstate(invalid="ignore"):
        rows = np.flatnonzero(step * rate_at <= ON_FACE_LAMBDA)
    if not len(rows):
        return
    lam = np.einsum("ekj,ej->ek", grad[rows], x[rows] - v0[rows])
    lam[:, 0] += 1.0
    # Faces the ray leaves through at once: on the face with a falling coordinate.
    at_once = (lam <= ON_FACE_LAMBDA) & (floor[rows] == 0.0) & (neg_rate[rows] > 0.0)
    walls = (face_code[el[rows, None] * dp1 + np.arange(dp1)] & 1).astype(bool)
    pick = at_once & walls
    has = pick.any(axis=1)
    face[rows[has]] = np.argmax(pick[has], axis=1)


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


def _wall_frames(tri: Triangulation, el: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals of the faces of elements ``el`` (k, d+1, d), and their QR factors Q (k, d+1, d, 1).

    Both are computed once per element, when a streamline first meets a wall
    in it, and kept in ``tri.cache`` for later calls on the same mesh (the
    layouts of a study): the values :func:`_outward_normals` and
    ``np.linalg.qr`` of one normal give (element by element, the same numbers).
    """
    m, dp1 = tri.simplices.shape
    d = tri.ndim
    frames = tri.cache.get("successor/wall_frames")
    if frames is None:
        frames = {"have": np.zeros(m, dtype=bool), "normal": np.zeros((m, dp1, d)), "q": np.zeros((m, dp1, d, 1))}
        tri.cache["successor/wall_frames"] = frames
    have = frames["have"]
    need = el[~have[el]]
    if len(need):
        need = np.unique(need)
        with np.errstate(divide="ignore", invalid="ignore"):
            normal = _outward_normals(tri, need)
        q, _ = np.linalg.qr(normal.reshape(len(need) * dp1, d, 1))
        frames["normal"][need] = normal
        frames["q"][need] = q.reshape(len(need), dp1, d, 1)
        have[need] = True
    return frames["normal"][el], frames["q"][el]


def _project_out(
    force: np.ndarray, normal: np.ndarray, blocked: np.ndarray, face_q: np.ndarray | None = None
) -> np.ndarray:
    """Force minus its part in the span of the blocked faces' normals. (k, d).

    ``face_q`` (k, d+1, d, 1), optional: the QR factor Q of each face's normal
    alone (:func:`_wall_frames`), used where one face is blocked instead of
    factorising it again (the same numbers).
    """
    out = force.copy()
    counts = blocked.sum(axis=1)
    for c in range(1, blocked.shape[1] + 1):
        rows = np.flatnonzero(counts == c)
        if not len(rows):
            continue
        cols = np.nonzero(blocked[rows])[1].reshape(len(rows), c)
        if c == 1 and face_q is not None:
            q = face_q[rows, cols[:, 0]]  # (r, d, 1)
        else:
            basis = normal[rows[:, None], cols]  # (r, c, d): rows are normals
            # Orthonormalise (the normals of distinct faces are independent) and subtract.
            q, _ = np.linalg.qr(np.transpose(basis, (0, 2, 1)))  # (r, d, c)
        out[rows] -= np.einsum("rdc,rc->rd", q, np.einsum("rdc,rd->rc", q, force[rows]))
    return out
