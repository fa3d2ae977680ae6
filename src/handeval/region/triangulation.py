"""A reusable simplicial mesh of the sample points: Delaunay (any points) or Kuhn (grids).

A study triangulates its hand points once and evaluates many force fields on
them, so everything that depends only on the points lives here: the elements,
their neighbours, centroids, volumes and barycentric gradients (used to find
the face a ray leaves through). Per-field work lives in
:mod:`handeval.region.successor`.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
from scipy.spatial import Delaunay, QhullError

from handeval.design.errors import DesignError

#: An element is *flat* (zero volume: four coplanar vertices in 3-D, three
#: collinear in 2-D) when its volume is below this fraction of the mean element
#: volume. Qhull produces many such elements on regular grids (co-spherical
#: points); scattered points practically never do.
FLAT_RTOL = 1e-9

METHODS = ("auto", "delaunay", "grid")


def _validated_points(points: object, name: str = "points") -> np.ndarray:
    try:
        arr = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise DesignError(name, type(points).__name__, "an (n, 2) or (n, 3) array of floats, m") from exc
    if arr.ndim != 2 or arr.shape[1] not in (2, 3):
        raise DesignError(name, f"shape {arr.shape}", "an (n, 2) or (n, 3) array, m")
    if arr.shape[0] < arr.shape[1] + 1:
        raise DesignError(name, f"{arr.shape[0]} points", f"at least {arr.shape[1] + 1} points in {arr.shape[1]}-D")
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise DesignError(name, f"{int(bad.sum())} non-finite points (first: index {first})", "finite coordinates")
    return arr


def _check_duplicates(points: np.ndarray) -> None:
    order = np.lexsort(points.T[::-1])
    sorted_pts = points[order]
    same = (sorted_pts[1:] == sorted_pts[:-1]).all(axis=1)
    if same.any():
        k = int(np.flatnonzero(same)[0])
        i, j = sorted(int(x) for x in (order[k], order[k + 1]))
        raise DesignError(
            "points",
            f"{int(same.sum())} duplicate points (first: index {j} equals index {i})",
            "distinct points",
        )


def grid_axes(points: np.ndarray) -> list[np.ndarray] | None:
    """The axes of a full rectilinear grid, or None when ``points`` is not one.

    Parameters
    ----------
    points : (n, d) float
        Points in any order.

    Returns
    -------
    list of d sorted 1-D arrays whose Cartesian product is exactly the point
    set, or None.
    """
    axes = [np.unique(points[:, k]) for k in range(points.shape[1])]
    if math.prod(len(a) for a in axes) != len(points) or any(len(a) < 2 for a in axes):
        return None
    idx = np.stack([np.searchsorted(a, points[:, k]) for k, a in enumerate(axes)], axis=1)
    flat = np.ravel_multi_index(idx.T, tuple(len(a) for a in axes))
    if len(np.unique(flat)) != len(points):
        return None
    return axes


def _kuhn_simplices(points: np.ndarray, axes: list[np.ndarray]) -> np.ndarray:
    """Kuhn (Freudenthal) triangulation of a rectilinear grid: d! simplices per cell.

    Every cell's vertices lie on the cell's circumsphere, which holds no other
    grid point, so this is a Delaunay triangulation of the grid (one of the
    many that co-spherical points admit), with no flat elements. Element
    ``c * d! + i`` is the simplex of cell c (C order over the cells) and the
    i-th axis permutation p (``itertools.permutations`` order): its vertex j is
    the cell's lowest corner stepped by one along axes ``p[:j]``.
    """
    d = points.shape[1]
    shape = tuple(len(a) for a in axes)
    idx = np.stack([np.searchsorted(a, points[:, k]) for k, a in enumerate(axes)], axis=1)
    point_of = np.empty(shape, dtype=np.int64)
    point_of[tuple(idx.T)] = np.arange(len(points))
    cell_shape = tuple(s - 1 for s in shape)
    cells = np.stack(np.unravel_index(np.arange(math.prod(cell_shape)), cell_shape), axis=1)
    out = []
    for perm in itertools.permutations(range(d)):
        corner = cells.copy()
        verts = [point_of[tuple(corner.T)]]
        for axis in perm:
            corner = corner.copy()
            corner[:, axis] += 1
            verts.append(point_of[tuple(corner.T)])
        out.append(np.stack(verts, axis=1))
    # Order simplices cell by cell, so neighbours are close in memory.
    return np.stack(out, axis=1).reshape(-1, d + 1)


def _kuhn_neighbors(axes: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Neighbours of the Kuhn triangulation (:func:`_kuhn_simplices` order), from its structure.

    For the simplex of cell c and permutation p, the face opposite vertex 0 is
    shared with the simplex of cell ``c + e[p[0]]`` and permutation
    ``p[1:] + p[:1]`` (its face opposite vertex d), the face opposite vertex d
    with cell ``c - e[p[-1]]`` and ``p[-1:] + p[:-1]`` (its face opposite vertex
    0), and the face opposite vertex 0 < k < d with the same cell's simplex
    whose permutation swaps ``p[k-1]`` and ``p[k]`` (its face k).

    Returns
    -------
    neighbors : (m, d+1) int
        As :attr:`Triangulation.neighbors`, -1 on the hull.
    mirror : (m, d+1) int
        Local index of the same face in the neighbour, -1 on the hull.
    """
    d = len(axes)
    cell_shape = tuple(len(a) - 1 for a in axes)
    n_cells = math.prod(cell_shape)
    perms = list(itertools.permutations(range(d)))
    n_perm = len(perms)
    perm_index = {p: i for i, p in enumerate(perms)}
    stride = [math.prod(cell_shape[k + 1:]) for k in range(d)]
    cell = np.arange(n_cells, dtype=np.int64)
    # Whether a cell has a neighbouring cell above / below along each axis.
    grid = np.indices(cell_shape, sparse=True)
    has_up = [np.broadcast_to(grid[k] < cell_shape[k] - 1, cell_shape).ravel() for k in range(d)]
    has_down = [np.broadcast_to(grid[k] > 0, cell_shape).ravel() for k in range(d)]
    nb = np.empty((n_cells, n_perm, d + 1), dtype=np.int64)
    mirror = np.empty((n_cells, n_perm, d + 1), dtype=np.int64)
    for i, p in enumerate(perms):
        up = (cell + stride[p[0]]) * n_perm + perm_index[p[1:] + p[:1]]
        nb[:, i, 0] = np.where(has_up[p[0]], up, -1)
        mirror[:, i, 0] = np.where(has_up[p[0]], d, -1)
        down = (cell - stride[p[-1]]) * n_perm + perm_index[p[-1:] + p[:-1]]
        nb[:, i, d] = np.where(has_down[p[-1]], down, -1)
        mirror[:, i, d] = np.where(has_down[p[-1]], 0, -1)
        for k in range(1, d):
            q = list(p)
            q[k - 1], q[k] = q[k], q[k - 1]
            nb[:, i, k] = cell * n_perm + perm_index[tuple(q)]
            mirror[:, i, k] = k
    return nb.reshape(-1, d + 1), mirror.reshape(-1, d + 1)


def _kuhn_shapes(axes: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The distinct edge matrices of the Kuhn triangulation, and element centroids, from the axes.

    Row j of the edge matrix of (cell c, permutation p) is ``v[j+1] - v[0]``:
    ``axes[k][c_k + 1] - axes[k][c_k]`` on the axes ``p[:j+1]``, 0 on the others.
    Grid spacings repeat (up to round-off, exactly for uniform grids), so few
    matrices are distinct; they are the same floating-point values as the
    per-element differences of vertex coordinates.

    Returns
    -------
    edges : (s, d, d) float, m
        The distinct edge matrices (rows = edges), one per shape.
    shape_of : (m,) int
        Shape index of every element, in :func:`_kuhn_simplices` order.
    centroids : (m, d) float, m
        Mean of the vertices, summed in vertex order as ``mean(axis=1)`` does.
    """
    d = len(axes)
    cell_shape = tuple(len(a) - 1 for a in axes)
    perms = list(itertools.permutations(range(d)))
    spacings, code = zip(*(np.unique(np.diff(a), return_inverse=True) for a in axes))
    n_spacing = tuple(len(s) for s in spacings)
    n_combo = math.prod(n_spacing)
    combo = np.stack(np.unravel_index(np.arange(n_combo), n_spacing), axis=1)  # (n_combo, d)
    edges = np.zeros((len(perms), n_combo, d, d))
    for i, p in enumerate(perms):
        for j in range(d):
            for axis in p[: j + 1]:
                edges[i, :, j, axis] = spacings[axis][combo[:, axis]]
    grid = np.ix_(*code)
    cell_combo = np.ravel_multi_index(tuple(np.broadcast_arrays(*grid)), n_spacing).ravel()
    shape_of = (np.arange(len(perms))[None, :] * n_combo + cell_combo[:, None]).ravel()
    centroids = np.empty((len(cell_combo), len(perms), d))
    for i, p in enumerate(perms):
        for axis in range(d):
            lo, hi = axes[axis][:-1], axes[axis][1:]
            first_high = p.index(axis) + 1  # vertices j >= first_high are stepped along axis
            total = lo.copy()
            for j in range(1, d + 1):
                total = total + (hi if j >= first_high else lo)
            view = [1] * d
            view[axis] = -1
            centroids[:, i, axis] = np.broadcast_to((total / (d + 1)).reshape(view), cell_shape).ravel()
    return edges.reshape(-1, d, d), shape_of, centroids.reshape(-1, d)


class Triangulation:
    """A simplicial mesh of points, built once and reused for many force fields.

    Parameters
    ----------
    points : (n, d) float, m
        Sample points, d = 2 (triangles) or 3 (tetrahedra). Duplicates,
        non-finite values and point sets that do not span d dimensions
        (collinear in 2-D, coplanar in 3-D) raise
        :class:`~handeval.design.DesignError`.
    method : {"auto", "delaunay", "grid"}
        ``"delaunay"``: :class:`scipy.spatial.Delaunay` (Qhull). ``"grid"``: the
        Kuhn triangulation of a full rectilinear grid (every cell split into d!
        simplices along its main diagonal), which is a Delaunay triangulation
        of the grid without Qhull's flat elements and far faster. ``"auto"``
        (default) uses ``"grid"`` when the points form a full rectilinear grid.

    Attributes
    ----------
    points : (n, d) float, m
    simplices : (m, d+1) int
        Vertex indices of each element.
    neighbors : (m, d+1) int
        ``neighbors[e, k]`` is the element across the face opposite vertex k,
        -1 on the hull (the SciPy convention).
    centroids : (m, d) float, m
    volumes : (m,) float, m^3 (m^2 in 2-D)
    flat : (m,) bool
        Elements of (numerically) zero volume, see :data:`FLAT_RTOL`.
    bary_grad : (m, d+1, d) float, 1/m
        Gradient of each barycentric coordinate in each element (0 for flat elements).
    grad_table : (s, d+1, d) float, 1/m
        The distinct gradients: a Kuhn grid's s element shapes (``bary_grad ==
        grad_table[shape_of]``), otherwise ``bary_grad`` itself.
    shape_of : (m,) int or None
        Each element's row of ``grad_table``; None when every element is its own.
    unused_points : (k,) int
        Points that are no vertex of any element (Qhull's ``coplanar``:
        points it merged with a near-coincident one). Reported, never hidden.
    method : str
        ``"delaunay"`` or ``"grid"``, the method actually used.
    delaunay : scipy.spatial.Delaunay or None
        The Qhull result (None for the grid method).
    """

    def __init__(self, points: object, *, method: str = "auto"):
        pts = _validated_points(points)
        if method not in METHODS:
            raise DesignError("method", method, f"one of {', '.join(METHODS)}")
        _check_duplicates(pts)
        self.points = pts
        self.ndim = pts.shape[1]
        axes = grid_axes(pts) if method in ("auto", "grid") else None
        if method == "grid" and axes is None:
            raise DesignError("points", f"{len(pts)} points", "a full rectilinear grid for method='grid'")
        self.delaunay: Delaunay | None = None
        self._axes = axes
        self._mirror: np.ndarray | None = None
        if axes is not None:
            self.method = "grid"
            self.simplices = _kuhn_simplices(pts, axes)
            self.neighbors, self._mirror = _kuhn_neighbors(axes)
            self.unused_points = np.zeros(0, dtype=np.int64)
        else:
            self.method = "delaunay"
            try:
                tri = Delaunay(pts)
            except QhullError as exc:
                raise DesignError(
                    "points",
                    f"{len(pts)} points",
                    f"points spanning {self.ndim}-D (not all {'collinear' if self.ndim == 2 else 'coplanar'}):"
                    f" Qhull says {str(exc).splitlines()[0] if str(exc) else 'degenerate input'}",
                ) from exc
            self.delaunay = tri
            self.simplices = np.ascontiguousarray(tri.simplices, dtype=np.int64)
            self.neighbors = np.ascontiguousarray(tri.neighbors, dtype=np.int64)
            used = np.zeros(len(pts), dtype=bool)
            used[self.simplices.ravel()] = True
            self.unused_points = np.flatnonzero(~used)
        self._geometry(*(_kuhn_shapes(axes) if axes is not None else ()))

    # -- geometry that depends on the points only ---------------------------
    def _geometry(
        self, edges: np.ndarray | None = None, shape_of: np.ndarray | None = None, centroids: np.ndarray | None = None
    ) -> None:
        """Centroids, volumes, flat elements and barycentric gradients.

        Without arguments, per element. A Kuhn grid passes its distinct edge
        matrices ``edges`` (s, d, d), every element's ``shape_of`` (m,) and the
        ``centroids`` (see :func:`_kuhn_shapes`): determinants and inverses are
        then computed once per shape, the same values as per element.
        """
        d = self.ndim
        if edges is None:
            verts = self.points[self.simplices]  # (m, d+1, d)
            centroids = verts.mean(axis=1)
            edges = verts[:, 1:, :] - verts[:, :1, :]  # (m, d, d), rows = edges
        assert centroids is not None  # computed above, or given with a Kuhn grid's edges
        self.centroids: np.ndarray = centroids
        shape_volume = np.abs(np.linalg.det(edges)) / math.factorial(d)
        self.volumes = shape_volume if shape_of is None else shape_volume[shape_of]
        mean_volume = float(self.volumes.mean())
        shape_flat = shape_volume <= FLAT_RTOL * mean_volume
        self.flat = shape_flat if shape_of is None else shape_flat[shape_of]
        # Barycentric gradients: lambda_j(x) = row j-1 of E^-T (x - v0) for j >= 1,
        # with E the matrix whose rows are the edges; lambda_0 = 1 - sum.
        grads = np.zeros((len(edges), d + 1, d))
        ok = ~shape_flat
        inv = np.linalg.inv(edges[ok])  # (k, d, d): x = v0 + lambda @ E  ->  lambda = (x - v0) @ inv
        g = np.transpose(inv, (0, 2, 1))  # row j-1: gradient of lambda_j
        grads[ok, 1:, :] = g
        grads[ok, 0, :] = -g.sum(axis=1)
        self.grad_table = grads
        self.shape_of = shape_of
        self.bary_grad = grads if shape_of is None else np.take(grads, shape_of, axis=0)
        self._flat_data: dict | None = None
        self._tree: Any = None  # scipy.spatial.cKDTree of the centroids, built on demand
        #: Per-triangulation memo of goal elements (see PalmGoal.elements).
        self.cache: dict = {}

    @property
    def mirror(self) -> np.ndarray:
        """(m, d+1) int: ``mirror[e, k]`` is the local index of face k of e in its neighbour, -1 on the hull.

        So ``neighbors[neighbors[e, k], mirror[e, k]] == e``. Computed once, on demand
        (a Kuhn grid has it from its structure).
        """
        if self._mirror is None:
            nb = self.neighbors
            mirror = np.full(nb.shape, -1, dtype=np.int64)
            has = nb >= 0
            owner = np.nonzero(has)[0]
            mirror[has] = np.argmax(nb[nb[has]] == owner[:, None], axis=1)
            self._mirror = mirror
        return self._mirror

    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def n_elements(self) -> int:
        return len(self.simplices)

    @property
    def coplanar(self) -> np.ndarray:
        """Alias of :attr:`unused_points` (SciPy's name)."""
        return self.unused_points

    def find_simplex(self, x: np.ndarray) -> np.ndarray:
        """Element containing each query point, -1 outside the mesh.

        Parameters
        ----------
        x : (q, d) or (d,) float, m

        Returns
        -------
        (q,) int (or a scalar int for one point): the lowest-numbered element
        containing the point. On a Kuhn grid the candidates are the elements of
        the cells around the point's cell; otherwise those with the nearest
        centroids, and all elements (O(m)) when none of those contains it.
        Meant for a handful of queries.
        """
        q = np.atleast_2d(np.asarray(x, dtype=np.float64))
        out = np.full(len(q), -1, dtype=np.int64)
        tol = 1e-12
        for i, p in enumerate(q):
            for cand in self._candidates(p):
                cand = cand[~self.flat[cand]]
                v0 = self.points[self.simplices[cand, 0]]
                lam = np.einsum("ekj,ej->ek", self.bary_grad[cand], p - v0)
                lam[:, 0] += 1.0
                inside = np.flatnonzero((lam >= -tol).all(axis=1))
                if len(inside):
                    out[i] = cand[inside].min()
                    break
        return out if np.ndim(x) > 1 else out[0]

    def _candidates(self, p: np.ndarray):
        """Candidate element sets for :meth:`find_simplex` at point ``p`` (d,), tried in turn."""
        if self._axes is not None:
            # Every element within round-off of p lies in p's cell or one next to it.
            ranges = []
            for a, c in zip(self._axes, p):
                j = int(np.clip(np.searchsorted(a, c, side="right") - 1, 0, len(a) - 2))
                ranges.append(np.arange(max(j - 1, 0), min(j + 2, len(a) - 1)))
            cells = np.ravel_multi_index(np.ix_(*ranges), tuple(len(a) - 1 for a in self._axes)).ravel()
            per_cell = math.factorial(self.ndim)
            yield (np.sort(cells)[:, None] * per_cell + np.arange(per_cell)).ravel()
            return
        if self._tree is None:
            from scipy.spatial import cKDTree

            self._tree = cKDTree(self.centroids)
        # The containing element's centroid is among the nearest ones; fall back to all.
        _, near = self._tree.query(p, k=min(64, self.n_elements))
        yield np.atleast_1d(near)
        yield np.arange(self.n_elements)

    def flat_data(self) -> dict:
        """Per flat element: plane normal and, per face, the side of the neighbour.

        Used by the successor rule of flat elements (see
        :func:`handeval.region.successor.exit_faces`). Computed once, on demand.
        """
        if self._flat_data is not None:
            return self._flat_data
        idx = np.flatnonzero(self.flat)
        d = self.ndim
        verts = self.points[self.simplices[idx]]  # (f, d+1, d)
        centroids = self.centroids[idx]
        if len(idx):
            _, _, vt = np.linalg.svd(verts - centroids[:, None, :])
            normal = vt[:, -1, :]
        else:
            normal = np.zeros((0, d))
        nb = self.neighbors[idx]  # (f, d+1)
        side = np.zeros(nb.shape)
        scale = np.cbrt(self.volumes.mean()) if d == 3 else np.sqrt(self.volumes.mean())
        for k in range(d + 1):
            has = nb[:, k] >= 0
            rows = np.flatnonzero(has)
            other = nb[rows, k]
            # The neighbour's vertex opposite the shared face: the one not in this element.
            cand = self.simplices[other]  # (r, d+1)
            mine = self.simplices[idx[rows]]
            not_mine = ~(cand[:, :, None] == mine[:, None, :]).any(axis=2)
            w = cand[np.arange(len(rows)), np.argmax(not_mine, axis=1)]
            dist = np.einsum("rj,rj->r", self.points[w] - centroids[rows], normal[rows])
            s = np.sign(dist)
            s[np.abs(dist) <= 1e-9 * scale] = 0.0
            side[rows, k] = s
        face_centroids = (verts.sum(axis=1)[:, None, :] - verts) / d  # (f, d+1, d): face opposite k
        self._flat_data = {
            "index": idx,
            "normal": normal,
            "side": side,
            "face_dir": face_centroids - centroids[:, None, :],
        }
        return self._flat_data

    def __repr__(self) -> str:
        return (
            f"Triangulation({self.n_points} points, {self.n_elements} elements, {self.ndim}-D, "
            f"method={self.method!r}, flat={int(self.flat.sum())}, unused={len(self.unused_points)})"
        )
