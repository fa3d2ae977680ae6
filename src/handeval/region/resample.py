"""A region of one mesh read on the elements of another (a region computed on a finer grid, compared on a coarser one)."""

from __future__ import annotations

import numpy as np

# An element of the target mesh is covered when at least this many of its sample points (5 in 3-D) lie in the region.
COVERED_SAMPLES = 3


def sample_points(tri) -> np.ndarray:
    """(n_elements, d + 2, d) m: each element's centroid and the midpoints from it towards its d + 1 vertices.

    Every sample lies strictly inside its element (for a non-degenerate element), so a mesh read on itself is itself.
    """
    centroid = tri.centroids
    corners = tri.points[tri.simplices]  # (n_elements, d + 1, d)
    return np.concatenate([centroid[:, None], 0.5 * (centroid[:, None] + corners)], axis=1)


def covered_elements(target, source, region: np.ndarray, needed: int = COVERED_SAMPLES) -> np.ndarray:
    """(target.n_elements,) bool: the elements of ``target`` whose samples lie in ``region`` of ``source``.

    ``target`` and ``source``: :class:`~handeval.region.Triangulation` of the same space (m); ``region``
    (source.n_elements,) bool, e.g. a :class:`~handeval.region.Region`'s ``reaches_goal``. An element is covered
    when at least ``needed`` of its :func:`sample_points` (its centroid and the midpoints towards its vertices,
    5 in 3-D) fall in elements of ``region``; samples outside ``source`` count as outside the region.
    """
    region = np.asarray(region, dtype=bool)
    if region.shape != (source.n_elements,):
        from handeval.design.errors import DesignError

        raise DesignError("region", region.shape, f"a ({source.n_elements},) bool array, one per source element")
    samples = sample_points(target)
    found = source.find_simplex(samples.reshape(-1, samples.shape[-1])).reshape(samples.shape[:2])
    inside = np.where(found >= 0, region[np.maximum(found, 0)], False)
    return inside.sum(axis=1) >= needed
