"""A whole study through the store: one chunk type for every path, reruns that compute nothing."""

from __future__ import annotations

import dataclasses
import shutil

import common
import pytest

from handeval.study import SerialExecutor, open_study
from handeval.study.runner import field_specs, run_study
from handeval.study.store import ResultStore
from handeval.study.sweep import study_from_dict

LEVELS = 2


def tiny_study(**grid):
    """Two layouts of the paper hand at one radius, on coarse grids (one field of 120 points)."""
    table = {
        "grid": {"finger_spacing": "40 mm", "hand_spacing": "20 mm", **grid},
        "series": [{"name": "cylinder", "design": "paper_hand.toml", "object_radii": "40 mm",
                    "vary": {"layout.theta": "100, 120 deg"}}],
    }
    return study_from_dict(table, common.DESIGN_FILE.parent)


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    store_dir = tmp_path_factory.mktemp("study-store")
    store = ResultStore.open(store_dir)
    result = run_study(tiny_study(), executor=SerialExecutor(threads=1), store=store, tendon_levels=LEVELS)
    return store_dir, result


def test_the_session_finds_every_field_chunk_a_study_computed(first_run):
    # open_study().finger_field and handeval paper/study build the same chunks with the same keys:
    # the study's finger, even on another layout and palm, is found whole in the store.
    store_dir, result = first_run
    study = tiny_study()
    (spec,), _, cases = field_specs(study, LEVELS)
    design = cases[1].design.replace(palm=dataclasses.replace(cases[1].design.palm, radius=0.2))
    with open_study(store_dir, name="session", executor=SerialExecutor(threads=1), quiet=True) as session:
        field = session.finger_field(design, object_radius=spec.radius, points=spec.points, tendon_levels=LEVELS)
        summary = session.summaries[-1]
    assert summary.chunks == 1 and summary.chunks_computed == 0 and summary.points_cached == len(spec.points)
    stored = result.fields[spec.key]
    half = stored.isel(point=slice(0, len(spec.points)))
    assert field.dataset["force"].identical(half["force"]) and field.dataset["status"].identical(half["status"])


def run_again(store_dir, study=None):
    return run_study(study or tiny_study(), executor=SerialExecutor(threads=1), store=ResultStore.open(store_dir),
                     tendon_levels=LEVELS)


def test_the_first_run_computed_every_point_and_layout(first_run):
    _, result = first_run
    (spec,), _, _ = field_specs(tiny_study(), LEVELS)
    assert result.counters["layouts_computed"] == len(result.rows) == 2
    assert result.counters["layouts_cached"] == 0
    assert result.counters["points_computed"] > len(spec.points)  # the half grid and the mirror check
    assert result.counters["points_cached"] == 0


def test_a_finished_study_run_again_computes_nothing(first_run):
    store_dir, result = first_run
    again = run_again(store_dir)
    assert again.counters["points_computed"] == 0 and again.counters["layouts_computed"] == 0
    assert again.counters["layouts_cached"] == 2 and again.counters["points_cached"] == result.counters["points_computed"]
    assert [s["unit"] for s in again.stage_summaries] == ["points", "layouts"]
    assert again.rows == result.rows


@pytest.mark.parametrize("setting", [{"goal": "paper"}, {"level": 0}], ids=["goal", "level"])
def test_changing_the_goal_or_a_region_setting_recomputes_the_regions_and_reuses_every_field_chunk(
    first_run, tmp_path, setting
):
    store_dir, result = first_run
    assert result.study.grid.goal == "stable"
    copy = tmp_path / "store"
    shutil.copytree(store_dir, copy)
    other = run_again(copy, tiny_study(**setting))
    assert other.counters["points_computed"] == 0
    assert other.counters["points_cached"] == result.counters["points_computed"]
    assert other.counters["layouts_computed"] == 2 and other.counters["layouts_cached"] == 0
    for index, row in enumerate(other.rows):  # each row is the region under the new setting
        _, region = other.layout(index, 0.04)
        assert row["goal"] == other.study.grid.goal
        assert (row["count"], row["excluded_elements"]) == (region.count, region.n_excluded)


def test_a_rerun_after_deleting_one_layout_chunk_computes_exactly_that_layout(first_run, tmp_path):
    store_dir, result = first_run
    copy = tmp_path / "store"
    shutil.copytree(store_dir, copy)
    store = ResultStore.open(copy)
    layouts = [r for r in store.records() if r.stage == "superposition + regions"]
    assert len(layouts) == 2
    gone = layouts[0]
    for path in (copy / "chunks").rglob(f"{gone.key}.*"):
        path.unlink()
    again = run_again(copy)
    assert again.counters["points_computed"] == 0
    assert again.counters["layouts_computed"] == 1 and again.counters["layouts_cached"] == 1
    (layout_stage,) = [s for s in again.stage_summaries if s["unit"] == "layouts"]
    assert layout_stage["chunks_computed"] == 1
    assert ResultStore.open(copy).record(gone.key) is not None
    assert again.rows == result.rows


def test_a_failed_layout_is_a_flagged_row_and_the_others_are_kept(first_run):
    from handeval.study.runner import LAYOUT_FAILED_FLAG, LayoutJob, _layout_rows

    store_dir, result = first_run
    store = ResultStore.open(store_dir)
    (first,) = [r for r in store.records() if r.stage == "superposition + regions" and "theta 100 deg" in r.label]
    _, dataset = store.lookup(first.key)
    study = tiny_study()
    jobs = [LayoutJob(i, case.design, result.field_keys[(i, 0.04)], 0.04) for i, case in enumerate(result.cases)]
    rows = _layout_rows(study, result.cases, jobs, [dataset, None])  # the second layout's task failed
    assert rows[0] == result.rows[0]
    assert rows[1]["flags"] == LAYOUT_FAILED_FLAG and rows[1]["count"] == -1 and rows[1]["volume_cm3"] != rows[1]["volume_cm3"]
    assert rows[1]["theta_deg"] == result.rows[1]["theta_deg"]
