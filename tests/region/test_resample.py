"""A region of one mesh read on the elements of another (handeval.region.covered_elements)."""

from __future__ import annotations

import numpy as np
import pytest

from handeval.design.errors import DesignError
from handeval.region import Triangulation, covered_elements
from handeval.region.resample import sample_points


def _grid(spacing: float) -> np.ndarray:
    """A box 60 x 60 x 30 mm sampled every ``spacing``, m."""
    axis, height = np.arange(0.0, 0.06 + 1e-12, spacing), np.arange(0.0, 0.03 + 1e-12, spacing)
    return np.stack(np.meshgrid(axis, axis, height, indexing="ij"), axis=-1).reshape(-1, 3)


@pytest.mark.parametrize("method", ["grid", "delaunay"])
def test_a_mesh_read_on_itself_is_itself(method):
    points = _grid(0.01)
    if method == "delaunay":  # scattered points: Qhull on a regular grid leaves flat elements, which have no inside
        points = points + np.random.default_rng(2).uniform(-2e-3, 2e-3, points.shape)
    tri = Triangulation(points, method=method)
    region = np.random.default_rng(1).random(tri.n_elements) < 0.4
    assert np.array_equal(covered_elements(tri, tri, region), region)
    # every sample lies inside its own element
    samples = sample_points(tri)
    assert samples.shape == (tri.n_elements, 5, 3)
    assert (tri.find_simplex(samples.reshape(-1, 3)).reshape(-1, 5) == np.arange(tri.n_elements)[:, None]).all()


def test_a_fine_half_space_covers_the_coarse_elements_on_its_side():
    # x < 30 mm on a 5 mm grid; the 10 mm grid's elements lie on one side of that plane or the other
    coarse, fine = Triangulation(_grid(0.01)), Triangulation(_grid(0.005))
    region = fine.centroids[:, 0] < 0.03
    covered = covered_elements(coarse, fine, region)
    assert np.array_equal(covered, coarse.centroids[:, 0] < 0.03)
    assert covered.any() and (~covered).any()
    # a sample outside the source mesh counts as outside the region
    outside = Triangulation(_grid(0.01) + [0.03, 0.0, 0.0])
    assert not covered_elements(outside, fine, np.ones(fine.n_elements, dtype=bool))[outside.centroids[:, 0] > 0.06].any()


def test_a_region_of_the_wrong_size_is_refused():
    tri = Triangulation(_grid(0.01))
    with pytest.raises(DesignError, match="region"):
        covered_elements(tri, tri, np.ones(tri.n_elements + 1, dtype=bool))
