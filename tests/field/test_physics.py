"""Physics checks on the paper finger: zero moment on a frictionless sphere, and mirror symmetry y -> -y."""

import numpy as np
import pytest

from handeval import force_field
from tolerances import FIELD_MIRROR_ATOL_N, FIELD_MOMENT_ATOL_NM


@pytest.fixture(scope="module")
def mirrored_fields(paper_design):
    rng = np.random.default_rng(3)
    points = np.column_stack([rng.uniform(0.03, 0.12, 24), rng.uniform(0.002, 0.03, 24), rng.uniform(0.03, 0.13, 24)])
    mirror = points * np.array([1.0, -1.0, 1.0])
    field = force_field(paper_design, object_radius=0.04, points=np.vstack([points, mirror]), finger=0,
                        field_engine="mujoco")
    return field.dataset, len(points)


def test_frictionless_sphere_has_zero_moment(mirrored_fields):
    ds, _ = mirrored_fields
    valid = ds["status"].values <= 1
    assert valid.sum() > 50
    assert np.abs(ds["moment"].values[valid]).max() < FIELD_MOMENT_ATOL_NM


def test_mirror_symmetry_across_finger_plane(mirrored_fields):
    ds, n = mirrored_fields
    status = ds["status"].values
    np.testing.assert_array_equal(status[:n], status[n:])
    both = status[:n] <= 2
    force, mirrored = ds["force"].values[:n], ds["force"].values[n:] * np.array([1.0, -1.0, 1.0])
    assert np.abs(force[both] - mirrored[both]).max() < FIELD_MIRROR_ATOL_N
    assert (np.linalg.norm(force[both], axis=-1) > 0).sum() > 20
