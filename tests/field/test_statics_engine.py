"""The exact-statics field engine (handeval.field.statics_engine) against the MuJoCo engine and the NumPy statics.

Paper finger (examples/paper_hand.toml, finger 0), 40 mm sphere, 8 levels. Each
engine checks the other: on 200 random points the two fields agree within the
accuracy targets of issue 3 (median relative force error <= 0.1 %, 99th
percentile <= 1 %) with the same in/out-of-contact classification (but at snap-through branch points, FIELD_BRANCH_FRACTION). The compiled
engine is a transcription of handeval.statics.solve_points: it agrees with it to
round-off. Determinism: bit-identical at any thread count and in any split of the points.
"""

import dataclasses

import numpy as np
import pytest

from handeval import force_field
from handeval.design.errors import DesignError
from handeval.field import settle_statics, tension_levels
from handeval.statics import solve_points
from tolerances import FIELD_BRANCH_FRACTION, FIELD_STATICS_MEDIAN_RTOL, FIELD_STATICS_P99_RTOL, STATICS_ENGINE_RTOL

N_POINTS = 200


def _random_points(n, seed):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0.03, 0.14, n), rng.uniform(-0.03, 0.03, n), rng.uniform(0.0, 0.15, n)])


@pytest.fixture(scope="module")
def both_engines(paper_design):
    points = _random_points(N_POINTS, 14)
    statics = force_field(paper_design, object_radius=0.04, points=points, finger=0, field_engine="statics").dataset
    mujoco = force_field(paper_design, object_radius=0.04, points=points, finger=0, field_engine="mujoco").dataset
    return statics, mujoco


def test_the_engines_agree_on_200_random_points(both_engines):
    statics, mujoco = both_engines
    assert statics.attrs["field_engine"] == "statics" and mujoco.attrs["field_engine"] == "mujoco"
    np.testing.assert_array_equal(statics["status"].values == 3, mujoco["status"].values == 3)  # the same infeasible starts
    valid = (statics["status"].values <= 2) & (mujoco["status"].values <= 2)
    feasible = statics["status"].values != 3
    assert valid.sum() >= 0.98 * feasible.sum()
    in_statics, in_mujoco = statics["contact_count"].values > 0, mujoco["contact_count"].values > 0
    # the same classification wherever both are valid, but at snap-through branch points (as in test_accuracy.py:
    # seen here, 1 of 1,104 point-levels)
    assert (in_statics != in_mujoco)[valid].sum() <= FIELD_BRANCH_FRACTION * valid.sum()
    both = valid & in_statics
    assert (both.any(axis=1)).sum() >= 100, "at least 100 points in contact"
    reference = statics["force"].values[both]
    error = np.linalg.norm(mujoco["force"].values[both] - reference, axis=-1) / np.linalg.norm(reference, axis=-1)
    print(f"median {np.median(error):.2e}, p99 {np.percentile(error, 99):.2e}, max {error.max():.2e}, n {error.size}")
    assert np.median(error) <= FIELD_STATICS_MEDIAN_RTOL
    assert np.percentile(error, 99) <= FIELD_STATICS_P99_RTOL


def test_the_compiled_engine_is_the_numpy_statics(paper_design, both_engines):
    statics, _ = both_engines
    points = statics["points"].values[:60]
    exact = solve_points(paper_design, points, 0.04, statics["tension"].values)
    ds = statics.isel(point=slice(0, 60))
    np.testing.assert_array_equal(ds["status"].values == 3, np.broadcast_to(np.asarray(exact.infeasible)[:, None], (60, 8)))
    feasible = ~np.asarray(exact.infeasible)
    assert np.asarray(exact.converged)[feasible].all() and (ds["status"].values[feasible] != 1).all()
    np.testing.assert_array_equal(ds["contact_count"].values > 0, np.asarray(exact.in_contact) & feasible[:, None])
    force = np.where(np.asarray(exact.in_contact)[..., None], np.asarray(exact.force), 0.0)
    scale = np.abs(force).max()
    np.testing.assert_allclose(ds["force"].values, force, rtol=0, atol=STATICS_ENGINE_RTOL * scale)
    np.testing.assert_allclose(ds["qpos"].values[feasible], np.asarray(exact.q)[feasible], rtol=0, atol=STATICS_ENGINE_RTOL)
    np.testing.assert_array_equal(ds["steps"].values[feasible], np.asarray(exact.iterations)[feasible])


def test_bit_identical_at_any_thread_count_and_split(paper_design, both_engines):
    statics, _ = both_engines
    points = statics["points"].values
    tensions = tension_levels(paper_design, 8)
    one = settle_statics(paper_design, 0.04, points, tensions, nthread=1)
    two = settle_statics(paper_design, 0.04, points, tensions, nthread=2)
    parts = [settle_statics(paper_design, 0.04, points[a:b], tensions, nthread=2) for a, b in ((0, 37), (37, 200))]
    for name in ("force", "moment", "qpos", "status", "contact_count", "steps", "max_depth"):
        np.testing.assert_array_equal(getattr(one, name), getattr(two, name))
        np.testing.assert_array_equal(getattr(one, name), np.concatenate([getattr(p, name) for p in parts]))
        np.testing.assert_array_equal(getattr(one, name), statics[name].values)


def test_far_points_no_contact_overlaps_infeasible_and_zero_moments(paper_design, both_engines):
    statics, _ = both_engines
    points = np.array([(0.5, 0.0, 0.1), (0.0, 0.4, 0.1), (0.0, 0.0, 0.06), (0.1, 0.0, -0.02)])
    ds = force_field(paper_design, object_radius=0.04, points=points, finger=0, field_engine="statics").dataset
    assert (ds["status"].values[:2] == 2).all() and (ds["force"].values[:2] == 0).all()
    assert (ds["status"].values[2:] == 3).all() and (ds["force"].values[2:] == 0).all()
    # every normal passes through the centre of the frictionless sphere
    assert np.abs(statics["moment"].values).max() < 1e-9
    assert (statics["max_depth"].values < 1e-9).all()


def test_auto_picks_the_statics_where_it_applies(paper_design):
    from handeval.field.statics_engine import resolve_field_engine

    rough = dataclasses.replace(paper_design, contact=dataclasses.replace(paper_design.contact, friction=0.5))
    assert resolve_field_engine("auto", paper_design, 0) == "statics"
    assert resolve_field_engine("auto", paper_design, None) == "mujoco"
    assert resolve_field_engine("mujoco", paper_design, 0) == "mujoco"
    assert resolve_field_engine("auto", rough, 0) == "mujoco"
    with pytest.raises(DesignError, match="field_engine"):
        resolve_field_engine("statics", rough, 0)
    with pytest.raises(DesignError, match="field_engine"):
        resolve_field_engine("statics", paper_design, None)
    with pytest.raises(DesignError, match="field_engine"):
        force_field(paper_design, object_radius=0.04, points=np.zeros((1, 3)), finger=0, field_engine="exact")


def test_free_finger_shared_where_the_object_is_clear_of_its_path(paper_design):
    """settle_statics_free_shared against settle_statics: the same forces, contacts and statuses, poses to round-off.

    Points clear of the free finger's path take its one solution; the rest are solved.
    """
    from handeval.field.statics_engine import free_path_clear, settle_statics, settle_statics_free_shared

    rng = np.random.default_rng(8)
    near = np.column_stack([rng.uniform(-0.02, 0.12, 200), rng.uniform(-0.03, 0.03, 200), rng.uniform(0.0, 0.13, 200)])
    wide = np.column_stack([rng.uniform(-0.15, 0.2, 100), rng.uniform(-0.08, 0.08, 100), rng.uniform(-0.05, 0.2, 100)])
    points = np.vstack([near, wide])
    tensions = np.array([10.0, 25.0, 40.0])
    solved = settle_statics(paper_design, 0.03, points, tensions)
    shared = settle_statics_free_shared(paper_design, 0.03, points, tensions)
    free = settle_statics(paper_design, 0.03, np.array([[1e3, 0.0, 1e3]]), tensions)
    clear = free_path_clear(paper_design, 0.03, points, free.qpos[0])
    assert clear.sum() >= 50 and (solved.contact_count > 0).any(axis=1).sum() >= 50  # both kinds are there
    assert (solved.contact_count[clear] == 0).all() and (solved.status[clear] == 2).all()
    for name in ("force", "moment", "contact_count", "status"):
        assert np.array_equal(getattr(solved, name), getattr(shared, name)), name
    np.testing.assert_allclose(shared.qpos, solved.qpos, rtol=0, atol=1e-9)


def test_a_sphere_grazing_a_phalanx_side_is_no_contact(paper_design):
    """The 20 mm sphere at |y| = r + d/2 = 25 mm touches the 10 mm cylinder's side exactly: its gap does not
    change to first order with the joints, so no joint can press on it. Both exact engines report no force on the
    object there, as MuJoCo's soft contact does (they used to report 1.6e10 N), while 0.1 mm further in the contact
    is real and the two exact engines agree on it."""
    points = np.array([[12.5, 25.0, 22.5], [12.5, 24.9, 22.5]]) * 1e-3
    tensions = tension_levels(paper_design, 8)
    exact = solve_points(paper_design, points, 0.02, tensions)
    statics = force_field(paper_design, object_radius=0.02, points=points, finger=0, field_engine="statics").dataset
    mujoco = force_field(paper_design, object_radius=0.02, points=points, finger=0, field_engine="mujoco").dataset
    for force in (exact.force[0], statics["force"].values[0], mujoco["force"].values[0]):
        assert np.all(force == 0.0)
    assert np.all(statics["status"].values[0] != 1)  # not step-capped: the solve converges
    inside = np.linalg.norm(statics["force"].values[1, -1])
    assert inside > 100.0  # the real contact is kept (MuJoCo: about 214 N)
    np.testing.assert_allclose(statics["force"].values[1], exact.force[1], rtol=STATICS_ENGINE_RTOL, atol=1e-9)


def test_no_rigid_equilibrium_is_flagged_and_left_out_of_regions(paper_design):
    """Two rigid contacts without a finite equilibrium, found on the fine grids of the readings (base height 0 and
    10 mm). The 30 mm sphere on the straight finger's tip (z = 125 mm + r, base joints on the palm): its gap is
    -2.8e-17 m by round-off and has a kink (the tip's far edge rises as the finger closes); it gave 1.4e20 N. The
    10 mm sphere against the proximal phalanx at its pivot (x = r + d/2, z = 0): the contact has no lever arm.
    Both exact engines flag these point-levels step-capped (the NumPy statics: not converged); they report no force
    beyond a physical one, and a region never uses them: field_arrays counts them failed. MuJoCo's soft contact
    resolves both (0 N and about 315 N) and converges, and its fields are used as they are."""
    from handeval.region.superpose import field_arrays
    from handeval.study.field_chunks import finger_design

    cases = [(0.0, 0.03, [0.0, 0.0, 0.155]), (0.01, 0.01, [0.015, 0.0, 0.0])]
    for base_height, radius, point in cases:
        design = finger_design(dataclasses.replace(paper_design,
                                                   palm=dataclasses.replace(paper_design.palm, base_height=base_height)))
        points = np.array([point])
        statics = force_field(design, object_radius=radius, points=points, finger=0, field_engine="statics")
        ds = statics.dataset
        assert np.all(ds["status"].values == 1), (base_height, radius)
        assert np.linalg.norm(ds["force"].values, axis=-1).max() < 1e3  # never the 1e7-1e20 N it was
        if base_height == 0.0:  # the NumPy statics agree (one level: it iterates to its cap, ~10 s a level)
            assert not solve_points(design, points, radius, tension_levels(design, 8)[-1:]).converged.any()
        assert field_arrays(statics)["failed"].all()
        mujoco = force_field(design, object_radius=radius, points=points, finger=0, field_engine="mujoco",
                             tendon_levels=2)
        assert not field_arrays(mujoco)["failed"].any()
