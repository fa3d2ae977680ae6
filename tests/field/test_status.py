"""Statuses: far points (no contact, zero force), overlapping points (infeasible), tunnelling (penetrated)."""

import numpy as np

from handeval import force_field
from handeval.field import STATUS_NAMES
from handeval.model.settings import EngineSettings
from field_designs import one_phalanx_design


def test_status_names():
    assert STATUS_NAMES == {0: "converged", 1: "step-capped", 2: "no-contact", 3: "infeasible-start", 4: "penetrated"}


def test_far_points_no_contact_and_overlaps_infeasible(paper_design):
    far = [(0.5, 0.0, 0.1), (0.0, 0.4, 0.1), (-0.3, 0.0, 0.3)]
    overlapping = [(0.0, 0.0, 0.06), (0.02, 0.0, 0.1)]  # the sphere contains part of the straight finger
    below_palm = [(0.1, 0.0, -0.02)]  # the sphere cuts the palm plate
    points = np.array(far + overlapping + below_palm)
    ds = force_field(paper_design, object_radius=0.04, points=points, finger=0, field_engine="mujoco").dataset
    status = ds["status"].values
    assert (status[:3] == 2).all()
    assert (ds["force"].values[:3] == 0).all() and (ds["contact_count"].values[:3] == 0).all()
    assert (status[3:] == 3).all()
    assert (ds["force"].values[3:] == 0).all()
    assert np.isfinite(ds["force"].values).all()


def test_tunnelling_is_caught_as_penetrated():
    # A 1 mm phalanx, a 1 s time step and a soft spring whose equilibrium lies far
    # beyond the sphere: the first step swings the link from upright past the sphere.
    design = one_phalanx_design(diameter=0.001, force=40.0, stiffness=0.01)
    engine = EngineSettings(integrator="discrete", timestep=1.0)
    from handeval.field import SettleSettings

    settle = SettleSettings(retries=0, joint_damping=0.0)
    ds = force_field(
        design, object_radius=0.015, points=np.array([(0.04, 0.0, 0.06)]), finger=0, engine=engine, settle=settle,
        field_engine="mujoco",
    ).dataset
    status = ds["status"].values[0]
    assert (status == 4).any(), status
    assert (ds["force"].values[0][status == 4] == 0).all()
    # the same point with the default engine settles in contact
    ok = force_field(design, object_radius=0.015, points=np.array([(0.04, 0.0, 0.06)]), finger=0,
                    field_engine="mujoco").dataset
    assert (ok["status"].values[0] == 0).all()


def test_a_simulation_that_goes_unstable_is_flagged_not_reset(paper_design):
    # A tendon tension of 1e14 N blows the acceleration up; MuJoCo warns and resets the
    # simulation to rest, where it would look settled with no contact. It must be flagged.
    from handeval.field import FIELD_ENGINE, SettleSettings, build_field_model, settle_levels

    model = build_field_model(paper_design, object_radius=0.04, finger=0, engine=FIELD_ENGINE)
    points = np.array([[0.08, 0.0, 0.08], [0.3, 0.0, 0.1]])  # touching the closed finger, and far from it
    result = settle_levels(model, points, np.array([[1e14]]), SettleSettings())
    assert (result.status == 4).all(), result.status
    assert np.isfinite(result.force).all() and (result.force == 0).all()
