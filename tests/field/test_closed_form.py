"""A one-phalanx finger against a sphere: |F| = (T r - k (q - q_ref)) / lever arm, along the contact normal."""

import numpy as np
import pytest

from handeval import force_field
from tolerances import FIELD_CLOSED_FORM_RTOL, FIELD_DIRECTION_ATOL, FIELD_FREE_ANGLE_ATOL_RAD, FIELD_MOMENT_ATOL_NM


def closed_form(center, object_radius, link_radius, tension, pulley, stiffness):
    """Equilibrium of a link from the origin along (sin q, 0, cos q) touching a sphere at ``center`` (x, 0, z)."""
    d = np.hypot(center[0], center[2])
    phi = np.arctan2(center[0], center[2])
    q = phi - np.arcsin((object_radius + link_radius) / d)
    lever = d * np.cos(phi - q)
    axis = np.array([np.sin(q), 0.0, np.cos(q)])
    normal = (np.asarray(center) - lever * axis) / np.linalg.norm(np.asarray(center) - lever * axis)
    magnitude = (tension * pulley - stiffness * q) / lever
    return q, magnitude, normal


@pytest.mark.parametrize("engine", ["mujoco", "statics"])
@pytest.mark.parametrize("center", [(0.06, 0.0, 0.06), (0.05, 0.0, 0.08), (0.07, 0.0, 0.04)])
def test_one_phalanx_force_matches_closed_form(one_phalanx, center, engine):
    radius = 0.02
    field = force_field(one_phalanx, object_radius=radius, points=np.array([center]), finger=0, tendon_levels=4,
                        field_engine=engine)
    assert field.attrs["field_engine"] == engine
    ds = field.dataset
    joint = one_phalanx.finger.joints[0]
    touching = 0
    for level, tension in enumerate(ds["tension"].values):
        q, magnitude, normal = closed_form(center, radius, 0.005, tension, joint.pulley_radius, joint.stiffness)
        force = ds["force"].values[0, level]
        free_angle = tension * joint.pulley_radius / joint.stiffness
        if free_angle < q:  # the spring stops the link short of the sphere
            assert ds["status"].values[0, level] == 2
            assert (force == 0).all()
            assert ds["qpos"].values[0, level, 0] == pytest.approx(free_angle, abs=FIELD_FREE_ANGLE_ATOL_RAD)
            continue
        touching += 1
        assert ds["status"].values[0, level] == 0
        assert np.linalg.norm(force) == pytest.approx(magnitude, rel=FIELD_CLOSED_FORM_RTOL)
        np.testing.assert_allclose(force / np.linalg.norm(force), normal, atol=FIELD_DIRECTION_ATOL)
        assert ds["qpos"].values[0, level, 0] == pytest.approx(q, abs=1e-3)
        assert np.abs(ds["moment"].values[0, level]).max() < FIELD_MOMENT_ATOL_NM
    assert touching >= 3
