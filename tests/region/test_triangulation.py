"""Triangulation: Delaunay and Kuhn meshes, and degenerate input (issue 4)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import Delaunay

from handeval.design import DesignError
from handeval.region import PalmGoal, Triangulation, acquisition_region, lattice_points


@pytest.mark.parametrize("d", [2, 3])
def test_kuhn_grid_is_a_delaunay_triangulation(d):
    axes = [np.array([0.0, 0.01, 0.03, 0.04]), np.array([0.0, 0.02, 0.025]), np.array([-0.01, 0.0, 0.01])][:d]
    pts = lattice_points(*axes)
    tri = Triangulation(pts)
    assert tri.method == "grid"
    cells = np.prod([len(a) - 1 for a in axes])
    assert tri.n_elements == cells * (2 if d == 2 else 6)
    assert not tri.flat.any()
    box = np.prod([a[-1] - a[0] for a in axes])
    assert tri.volumes.sum() == pytest.approx(box, rel=1e-12)
    # Empty circumsphere (up to the co-spherical ties every grid has).
    for s in tri.simplices:
        v = pts[s]
        a = 2 * (v[1:] - v[0])
        b = (v[1:] ** 2).sum(1) - (v[0] ** 2).sum()
        c = np.linalg.solve(a, b)
        r2 = ((v[0] - c) ** 2).sum()
        assert np.all(((pts - c) ** 2).sum(1) >= r2 * (1 - 1e-9))
    # Neighbours are symmetric and share d vertices.
    for e, row in enumerate(tri.neighbors):
        for k, nb in enumerate(row):
            if nb >= 0:
                assert e in tri.neighbors[nb]
                assert set(np.delete(tri.simplices[e], k)) <= set(tri.simplices[nb])
    # Hull faces: 2 per boundary cell edge (2-D), 2 triangles per boundary square (3-D).
    cells_per_axis = [len(a) - 1 for a in axes]
    if d == 2:
        expected_hull = 2 * sum(cells_per_axis)
    else:
        nx, ny, nz = cells_per_axis
        expected_hull = 2 * 2 * (nx * ny + ny * nz + nx * nz)
    assert (tri.neighbors < 0).sum() == expected_hull


def test_delaunay_attributes_match_scipy():
    rng = np.random.default_rng(0)
    pts = rng.random((300, 3))
    tri = Triangulation(pts)
    ref = Delaunay(pts)  # SciPy's own .transform is avoided: it is slow under a loaded BLAS
    assert tri.method == "delaunay"
    np.testing.assert_array_equal(tri.simplices, ref.simplices)
    np.testing.assert_array_equal(tri.neighbors, ref.neighbors)
    # Barycentric gradients: lambda_k(v_j) = delta_kj at every element's vertices.
    v = pts[tri.simplices]  # (m, 4, 3)
    lam = np.einsum("ekj,eij->eik", tri.bary_grad, v - v[:, :1, :])
    lam[:, :, 0] += 1.0
    np.testing.assert_allclose(lam, np.broadcast_to(np.eye(4), lam.shape), atol=1e-9)
    # find_simplex: the containing element, checked by volumes (sub-simplices sum to the element).
    q = np.vstack([rng.random((20, 3)), [[2.0, 2.0, 2.0]]])
    found = tri.find_simplex(q)
    assert found[-1] == -1
    for p, e in zip(q, found):
        vols = np.zeros(len(v))
        for k in range(4):
            w = v.copy()
            w[:, k] = p
            vols += np.abs(np.linalg.det(w[:, 1:] - w[:, :1])) / 6
        containing = np.flatnonzero(np.isclose(vols, tri.volumes, rtol=1e-9, atol=0))
        if e >= 0:
            assert e in containing
        else:
            assert len(containing) == 0


def test_collinear_and_coplanar_points_raise():
    line = np.c_[np.arange(6.0), 2 * np.arange(6.0)]
    with pytest.raises(DesignError, match="collinear"):
        Triangulation(line)
    rng = np.random.default_rng(1)
    plane = np.c_[rng.random((30, 2)), np.zeros(30)]
    with pytest.raises(DesignError, match="coplanar"):
        Triangulation(plane)


def test_duplicates_raise_with_indices():
    rng = np.random.default_rng(2)
    pts = rng.random((40, 2))
    pts[31] = pts[7]
    with pytest.raises(DesignError, match="index 31 equals index 7"):
        Triangulation(pts)


@pytest.mark.parametrize(
    "points, match",
    [
        (np.zeros((10, 4)), "shape"),
        (np.zeros(10), "shape"),
        (np.zeros((3, 3)), "at least 4 points"),
        (np.array([[0.0, 0.0], [1.0, np.nan], [0.0, 1.0], [1.0, 1.0]]), "non-finite"),
        ("abc", "array"),
    ],
)
def test_bad_points_raise(points, match):
    with pytest.raises(DesignError, match=match):
        Triangulation(points)


def test_near_coincident_points_are_reported():
    rng = np.random.default_rng(3)
    pts = rng.random((200, 3))
    pts = np.vstack([pts, pts[5] + 1e-15])
    tri = Triangulation(pts)
    assert len(tri.unused_points) == 1
    reg = acquisition_region(pts, np.zeros_like(pts), np.zeros(len(pts), bool))
    assert reg.summary()["n_unused_points"] == 1


def test_bad_forces_goal_and_masks_raise():
    pts = lattice_points(*[np.linspace(0, 0.1, 5)] * 3)
    f = np.zeros_like(pts)
    goal = PalmGoal(0.02)
    with pytest.raises(DesignError, match="forces"):
        acquisition_region(pts, f[:, :2], goal)
    bad = f.copy()
    bad[17, 1] = np.nan
    with pytest.raises(DesignError, match="index 17"):
        acquisition_region(pts, bad, goal)
    valid = np.ones(len(pts), bool)
    valid[17] = False
    acquisition_region(pts, bad, goal, valid=valid)  # NaN allowed where invalid
    with pytest.raises(DesignError, match="valid"):
        acquisition_region(pts, f, goal, valid=np.ones(3, bool))
    with pytest.raises(DesignError, match="goal"):
        acquisition_region(pts, f, np.ones(len(pts)))  # not bool
    with pytest.raises(DesignError, match="palm_normal"):
        acquisition_region(pts, f, goal, palm_normal=[0, 0, 0])
    with pytest.raises(DesignError, match="goal.radius"):
        PalmGoal(0.02, radius=-1.0)
    with pytest.raises(DesignError, match="points"):
        acquisition_region(pts[::-1], f, goal, triangulation=Triangulation(pts))
    with pytest.raises(DesignError, match="method"):
        Triangulation(pts, method="voronoi")
    with pytest.raises(DesignError, match="grid"):
        Triangulation(np.random.default_rng(0).random((20, 3)), method="grid")


def _face_neighbors(simplices):
    """Oracle: neighbours and mirror faces by matching sorted face tuples."""
    owner = {}
    nb = np.full(simplices.shape, -1)
    mirror = np.full(simplices.shape, -1)
    for e, s in enumerate(simplices):
        for k in range(len(s)):
            face = tuple(sorted(np.delete(s, k)))
            if face in owner:
                f, j = owner.pop(face)
                nb[e, k], mirror[e, k], nb[f, j], mirror[f, j] = f, j, e, k
            else:
                owner[face] = (e, k)
    return nb, mirror


@pytest.mark.parametrize("d", [2, 3])
def test_kuhn_structure_equals_the_per_element_construction(d):
    """Neighbours from the grid's structure, and geometry per element shape, are the generic results exactly."""
    rng = np.random.default_rng(7)
    axes = [np.cumsum(rng.uniform(0.5, 1.5, n)) * 0.01 for n in (5, 4, 6)[:d]]
    axes[0][2:] = axes[0][1] + 0.01 * np.arange(1, len(axes[0]) - 1)  # repeated spacings share a shape
    pts = lattice_points(*axes)
    pts = pts[rng.permutation(len(pts))]  # any point order
    tri = Triangulation(pts)
    assert tri.method == "grid" and tri.shape_of is not None
    assert len(tri.grad_table) < tri.n_elements
    nb, mirror = _face_neighbors(tri.simplices)
    np.testing.assert_array_equal(tri.neighbors, nb)
    np.testing.assert_array_equal(tri.mirror, mirror)
    verts = pts[tri.simplices]
    edges = verts[:, 1:] - verts[:, :1]
    np.testing.assert_array_equal(tri.centroids, verts.mean(axis=1))
    np.testing.assert_array_equal(tri.volumes, np.abs(np.linalg.det(edges)) / math.factorial(d))
    g = np.transpose(np.linalg.inv(edges), (0, 2, 1))
    np.testing.assert_array_equal(tri.bary_grad, np.concatenate([-g.sum(axis=1, keepdims=True), g], axis=1))
    np.testing.assert_array_equal(tri.bary_grad, tri.grad_table[tri.shape_of])
    # find_simplex: the lowest-numbered element containing the point, as a search over all elements finds.
    queries = np.vstack([pts[rng.choice(len(pts), 8)], rng.uniform(pts.min(0), pts.max(0), (8, d)), pts.max(0) + 1])
    lam = np.einsum("ekj,eqj->eqk", tri.bary_grad, queries[None] - verts[:, :1])
    lam[:, :, 0] += 1.0
    inside = (lam >= -1e-12).all(axis=2)  # (m, q)
    expected = np.where(inside.any(axis=0), np.argmax(inside, axis=0), -1)
    np.testing.assert_array_equal(tri.find_simplex(queries), expected)
