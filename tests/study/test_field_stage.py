"""Finger-field chunks through the store: equal to one force_field call, cached, reused across layouts."""

import common
import numpy as np
import pytest

from handeval import with_layout
from handeval.field import force_field
from handeval.study import ENGINE_ERROR, SerialExecutor, open_study


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    store = tmp_path_factory.mktemp("store")
    with open_study(store, name="t", executor=SerialExecutor(threads=1), quiet=True) as study:
        field = study.finger_field(common.design(), **common.field_kwargs())
        summary = study.summaries[-1]
    return store, field, summary


def test_chunked_field_equals_one_force_field_call(first_run):
    _, field, summary = first_run
    kwargs = common.field_kwargs()
    kwargs.pop("chunk_points")
    direct = force_field(common.design(), finger=0, **kwargs)
    assert summary.chunks == 8 and summary.chunks_computed == 8
    for name in direct.dataset.variables:
        assert field.dataset[name].identical(direct.dataset[name]), name
    for name, value in direct.attrs.items():
        if name not in ("design_toml", "design_name", "settle_nthread", "settle_batch_size"):
            assert np.array_equal(field.attrs[name], value), name


def test_unchanged_rerun_computes_nothing(first_run):
    store, field, _ = first_run
    with open_study(store, name="t", executor=SerialExecutor(threads=1), quiet=True) as study:
        again = study.finger_field(common.design(), **common.field_kwargs())
        summary = study.summaries[-1]
        assert study.store.stats.committed == 0
    assert summary.chunks_computed == 0 and summary.points_computed == 0
    assert summary.points_cached == len(common.points())
    assert again.dataset.identical(field.dataset)
    assert summary.flagged == first_run[2].flagged


def test_layout_change_reuses_the_finger_field_and_a_spring_change_does_not(first_run):
    store, field, _ = first_run
    design = common.design()
    relaid = with_layout(design, np.radians(100.0), 0.050)
    joints = tuple(j.__class__(**{**j.__dict__, "stiffness": 2 * j.stiffness}) for j in design.finger.joints)
    stiffer = design.replace(finger=design.finger.__class__(phalanges=design.finger.phalanges, joints=joints))
    with open_study(store, name="t", executor=SerialExecutor(threads=1), quiet=True) as study:
        same = study.finger_field(relaid, **common.field_kwargs())
        assert study.summaries[-1].chunks_computed == 0
        assert same.dataset.identical(field.dataset)
        kwargs = common.field_kwargs()
        kwargs["points"] = kwargs["points"][:20]  # the first chunks only: keep it quick
        changed = study.finger_field(stiffer, **kwargs)
        assert study.summaries[-1].chunks_computed == 2
    assert changed.attrs["design_toml"] != field.attrs["design_toml"]


def test_a_failing_point_is_flagged_and_the_rest_is_computed(tmp_path):
    kwargs = common.field_kwargs()
    points = kwargs["points"][:16].copy()
    points[3] = np.nan  # force_field refuses it: the chunk falls back to one point at a time
    kwargs["points"] = points
    with open_study(tmp_path, name="t", executor=SerialExecutor(threads=1), quiet=True) as study:
        field = study.finger_field(common.design(), **kwargs)
        summary = study.summaries[-1]
    status = field.status.values
    assert (status[3] == ENGINE_ERROR).all() and not np.isnan(field.force.values).any()
    assert (field.force.values[3] == 0).all()
    assert (status[np.arange(16) != 3] != ENGINE_ERROR).all()
    assert summary.flagged["engine-error"] == 1
    assert summary.chunks_failed == 0 and summary.chunks_computed == 1
    assert '"point": 3' in field.attrs["study_errors"]
    good = force_field(common.design(), finger=0, object_radius=common.RADIUS, points=points[4:8],
                       tendon_levels=common.LEVELS, settle=common.settle())
    assert np.array_equal(field.force.values[4:8], good.force.values)


def test_the_field_engine_is_part_of_the_chunk_key_and_of_the_study_grid():
    from handeval.design.errors import DesignError
    from handeval.study.field_chunks import field_chunk_tasks
    from handeval.study.sweep import GridSpec, grid_from_dict

    kwargs = common.field_kwargs()
    keys = {
        engine: [t.key for t in field_chunk_tasks(common.design(), field_engine=engine, **kwargs)]
        for engine in ("auto", "statics", "mujoco")
    }
    assert keys["auto"] == keys["statics"]  # "auto" is the engine it resolves to
    assert not set(keys["statics"]) & set(keys["mujoco"])
    assert GridSpec().field_engine == "auto" and grid_from_dict({"field_engine": "mujoco"}).field_engine == "mujoco"
    with pytest.raises(DesignError, match="grid.field_engine"):
        grid_from_dict({"field_engine": "exact"})
