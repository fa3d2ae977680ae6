"""A reusable simplicial mesh of the sample points: Delaunay (any points) or Kuhn (grids).

A study triangulates its hand points once and evaluates many force fields on
them, so everything that depends only on the points lives here: the elements,
their neighbours, centroids, volumes and barycentric gradients (used to find
the face a ray leaves through). Per-field work lives in
:mod:`handeval.region.successor`.
"""

from __future__ import annotations

import math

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
    many that co-spherical points admit), with no flat elements.
    """
    d = points.shape[1]
    shape = tuple(len(a) for a in axes)
    idx = np.stack([np.searchsorted(a, points[:, k]) for k, a in enumerate(axes)], axis=1)
    point_of = np.empty(shape, dtype=np.int64)
    point_of[tuple(idx.T)] = np.arange(len(points))
    cell_shape = tuple(s - 1 for s in shape)
    cells = np.stack(np.unravel_index(np.arange(math.prod(cell_shape)), cell_shape), axis=1)
    import itertools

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


def _neighbors_from_simplices(simplices: np.ndarray) -> np.ndarray:
    """neighbors[e, k]: the element sharing the face opposite vertex k of e, or -1."""
    m, dp1 = simplices.shape
    faces = np.empty((m, dp1, dp1 - 1), dtype=np.int64)
    for k in range(dp1):
        faces[:, k] = np.delete(simplices, k, axis=1)
    faces = np.sort(faces.reshape(m * dp1, dp1 - 1), axis=1)
    n_vert = int(simplices.max()) + 1
    bits = max(1, n_vert - 1).bit_length()
    if bits * (dp1 - 1) <= 63:
        # One int64 key per face: a single argsort instead of a lexsort.
        key = faces[:, 0].copy()
        for j in range(1, dp1 - 1):
            key = (key << bits) | faces[:, j]
        order = np.argsort(key, kind="stable")
        sk = key[order]
        same = sk[1:] == sk[:-1]
    else:
        order = np.lexsort(faces.T[::-1])
        sf = faces[order]
        same = (sf[1:] == sf[:-1]).all(axis=1)
    a = order[:-1][same]
    b = order[1:][same]
    nb = np.full(m * dp1, -1, dtype=np.int64)
    nb[a] = b // dp1
    nb[b] = a // dp1
    return nb.reshape(m, dp1)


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
        if axes is not None:
            self.method = "grid"
            self.simplices = _kuhn_simplices(pts, axes)
            self.neighbors = _neighbors_from_simplices(self.simplices)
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
        self._geometry()

    # -- geometry that depends on the points only ---------------------------
    def _geometry(self) -> None:
        d = self.ndim
        verts = self.points[self.simplices]  # (m, d+1, d)
        self.centroids = verts.mean(axis=1)
        edges = verts[:, 1:, :] - verts[:, :1, :]  # (m, d, d), rows = edges
        det = np.linalg.det(edges)
        self.volumes = np.abs(det) / math.factorial(d)
        mean_volume = float(self.volumes.mean())
        self.flat = self.volumes <= FLAT_RTOL * mean_volume
        # Barycentric gradients: lambda_j(x) = row j-1 of E^-T (x - v0) for j >= 1,
        # with E the matrix whose rows are the edges; lambda_0 = 1 - sum.
        grads = np.zeros((len(self.simplices), d + 1, d))
        ok = ~self.flat
        inv = np.linalg.inv(edges[ok])  # (k, d, d): x = v0 + lambda @ E  ->  lambda = (x - v0) @ inv
        g = np.transpose(inv, (0, 2, 1))  # row j-1: gradient of lambda_j
        grads[ok, 1:, :] = g
        grads[ok, 0, :] = -g.sum(axis=1)
        self.bary_grad = grads
        self._flat_data: dict | None = None
        self._tree = None
        #: Per-triangulation memo of goal elements (see PalmGoal.elements).
        self.cache: dict = {}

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
        (q,) int (or a scalar int for one point). Brute force over the
        elements (O(q m)); meant for a handful of queries.
        """
        q = np.atleast_2d(np.asarray(x, dtype=np.float64))
        out = np.full(len(q), -1, dtype=np.int64)
        tol = 1e-12
        if self._tree is None:
            from scipy.spatial import cKDTree

            self._tree = cKDTree(self.centroids)
        k = min(64, self.n_elements)
        for i, p in enumerate(q):
            # The containing element's centroid is among the nearest ones; fall back to all.
            _, near = self._tree.query(p, k=k)
            for cand in (np.atleast_1d(near), np.arange(self.n_elements)):
                cand = cand[~self.flat[cand]]
                v0 = self.points[self.simplices[cand, 0]]
                lam = np.einsum("ekj,ej->ek", self.bary_grad[cand], p - v0)
                lam[:, 0] += 1.0
                inside = np.flatnonzero((lam >= -tol).all(axis=1))
                if len(inside):
                    out[i] = cand[inside].min()
                    break
        return out if np.ndim(x) > 1 else out[0]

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
