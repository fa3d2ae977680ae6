"""Determinism (batched, threaded, one at a time), save/load round trip, grids, engine inputs."""

import dataclasses

import numpy as np
import pytest

from handeval import DesignError, force_field, load_field
from handeval.field import FIELD_ENGINE, SettleSettings, build_field_model, grid_points, settle_levels
from handeval.field.engine import START_OVERLAP_DEPTH, default_penetration_limit


@pytest.fixture(scope="module")
def sample_points():
    rng = np.random.default_rng(7)
    return np.column_stack([rng.uniform(0.0, 0.13, 24), rng.uniform(-0.03, 0.03, 24), rng.uniform(0.0, 0.14, 24)])


def test_batch_threaded_and_single_are_bit_identical(paper_design, sample_points):
    model = build_field_model(paper_design, object_radius=0.04, finger=0, engine=FIELD_ENGINE)
    tensions = np.linspace(5, 40, 8)[:, None]
    threaded = settle_levels(model, sample_points, tensions, SettleSettings(nthread=2, batch_size=64))
    serial = settle_levels(model, sample_points, tensions, SettleSettings(nthread=1, batch_size=7))
    singles = [settle_levels(model, p[None], tensions, SettleSettings(nthread=1, batch_size=1)) for p in sample_points[:6]]
    assert 0 < threaded.simulated_steps == serial.simulated_steps <= threaded.steps.sum()
    for field in dataclasses.fields(threaded):
        if field.name == "simulated_steps":  # a cost, not a result: a single point shares no free closing
            continue
        a, b = getattr(threaded, field.name), getattr(serial, field.name)
        np.testing.assert_array_equal(a, b, err_msg=field.name)
        for i, single in enumerate(singles):
            np.testing.assert_array_equal(a[i], getattr(single, field.name)[0], err_msg=field.name)



def test_points_starting_at_a_later_level_run_as_in_a_call_of_their_own(paper_design, sample_points):
    # settle_levels(start_level=...): the whole hand's points simulated from rest and those continued from a
    # later level run in one batch (handeval.field.hand); each must be bit-identical to its own call
    model = build_field_model(paper_design, object_radius=0.04, finger=0, engine=FIELD_ENGINE)
    tensions = np.linspace(5, 40, 4)[:, None]
    settings = SettleSettings(nthread=2)
    points = sample_points[:12]
    ramp = settle_levels(model, points, tensions, settings)
    later = np.arange(len(points)) % 3  # levels 0, 1, 2
    start = np.where((later > 0)[:, None], ramp.qpos[np.arange(len(points)), np.maximum(later - 1, 0)], model.qpos0)
    limit = default_penetration_limit(model)  # as the hand passes for the starts it continues from
    mixed = settle_levels(
        model, points, tensions, settings, initial_qpos=start, start_level=later,
        start_overlap_depth=np.where(later > 0, limit, START_OVERLAP_DEPTH),
    )
    for first in (0, 1, 2):
        rows = np.flatnonzero(later == first)
        alone = settle_levels(
            model, points[rows], tensions[first:], settings, initial_qpos=start[rows], start_overlap_depth=limit if first else START_OVERLAP_DEPTH
        )
        feasible = rows[mixed.status[rows, first] != 3]
        for name in ("force", "moment", "contact_count", "status", "qpos", "steps", "max_depth"):
            np.testing.assert_array_equal(getattr(mixed, name)[rows, first:], getattr(alone, name), err_msg=name)
            assert not getattr(mixed, name)[feasible, :first].any(), name  # the levels before are left empty
        np.testing.assert_array_equal(mixed.timestep[rows], alone.timestep)
    np.testing.assert_array_equal(mixed.force[later == 0], ramp.force[later == 0])  # from rest: the plain call's numbers
    assert (mixed.contact_count[later > 0] > 0).any()

def test_save_load_round_trip(paper_design, tmp_path):
    field = force_field(paper_design, object_radius=0.04, points="x=40:100:30mm,y=0mm,z=40:100:30mm", finger=0,
                        field_engine="mujoco")
    path = field.save(tmp_path / "f.nc")
    loaded = load_field(path)
    assert loaded.dataset.identical(field.dataset)
    assert loaded == field
    assert loaded.dataset["status"].dtype == np.int8 and loaded.dataset["contact_count"].dtype == np.int32
    assert loaded.design() == paper_design
    attrs = loaded.dataset.attrs
    assert attrs["finger"] == 0 and attrs["frame"] == "finger" and attrs["object_radius"] == 0.04
    assert attrs["engine_integrator"] == "discrete" and "mujoco_version" in attrs and "handeval_version" in attrs


def test_whole_hand_field(paper_design):
    ds = force_field(paper_design, object_radius=0.02, points=np.array([(0.0, 0.0, 0.1)])).dataset
    assert ds.attrs["frame"] == "hand" and ds.attrs["finger"] == -1
    assert (ds["status"].values[0] == 0).all()
    assert (ds["contact_count"].values[0] == 3).all()
    # three fingers at 0, +120 and -120 deg squeeze a sphere on the palm axis: the
    # lateral components cancel and the net force points down the axis, to the palm
    final = ds["force"].values[0, -1]
    assert final[2] < 0
    assert np.linalg.norm(final[:2]) < 1e-6 * np.linalg.norm(final)


def test_grid_points_inclusive_and_ordered():
    points = grid_points("x=0:10:5mm,y=-5:5:5mm,z=0:1cm:1cm".replace("0:1cm:1cm", "0:1:1cm"))
    assert points.shape == (3 * 3 * 2, 3)
    np.testing.assert_allclose(points[0], [0, -0.005, 0])
    np.testing.assert_allclose(points[-1], [0.01, 0.005, 0.01])


@pytest.mark.parametrize("spec", ["", "x=0:10:5mm", "x=0:10:5,y=0mm,z=0mm", "x=0:10:-5mm,y=0mm,z=0mm", "q=1mm,y=0mm,z=0mm"])
def test_bad_grid_specs(spec):
    with pytest.raises(DesignError):
        grid_points(spec)


def test_bad_inputs(paper_design):
    with pytest.raises(DesignError):
        force_field(paper_design, object_radius=-1.0, points=np.zeros((1, 3)), finger=0)
    with pytest.raises(DesignError):
        force_field(paper_design, object_radius=0.04, points=np.zeros((2, 2)), finger=0)
    with pytest.raises(DesignError):
        force_field(paper_design, object_radius=0.04, points=np.zeros((1, 3)), finger=0, tendon_levels=0)
    model = build_field_model(paper_design, object_radius=0.04, finger=0)
    with pytest.raises(DesignError):
        settle_levels(model, np.zeros((1, 3)), np.ones((3, 2)))


def test_settings_left_unset_survive_the_round_trip(paper_design, tmp_path):
    settle = SettleSettings(release_check_calls=None, release_check_timestep_factor=None, joint_damping=None)
    field = force_field(paper_design, object_radius=0.04, points="x=60:90:30mm,y=0mm,z=60mm", finger=0, settle=settle,
                        field_engine="mujoco")
    loaded = load_field(field.save(tmp_path / "f.nc"))
    assert loaded.dataset.attrs["settle_release_check_calls"] == "none"
    assert loaded.dataset.identical(field.dataset)
