"""A whole study through the store: one chunk type for every path, reruns that compute nothing."""

from __future__ import annotations

import dataclasses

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
