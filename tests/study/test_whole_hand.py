"""Superposition checked against the whole-hand field in a study (handeval.study.whole_hand)."""

import math

import numpy as np
import pytest

from handeval.analysis.paper import paper_hand
from handeval.design import DesignError
from handeval.field import force_field
from handeval.region import acquisition_region, goal_for
from handeval.study.runner import run_study
from handeval.study.sweep import GridSpec, Parameter, Series, Study, grid_from_dict
from handeval.study.whole_hand import CLOSING_FLAG, best_rows, verdicts_changed


def _row(series, radius, s, volume):
    return {"series": series, "radius_mm": radius, "theta_deg": 120.0, "s_mm": s, "volume_cm3": volume}


def test_best_rows_are_the_largest_per_series_and_radius_and_none_where_every_region_is_empty():
    rows = [_row("a", 40, 0, 1.0), _row("a", 40, 30, 3.0), _row("a", 40, 60, 3.0), _row("a", 20, 0, 0.0),
            _row("b", 40, 0, 2.0)]  # fmt: skip
    assert best_rows(rows) == [1, 4]  # the first of a tie; (a, 20 mm) has no best


def test_a_best_layout_that_loses_its_lead_under_the_whole_hand_is_a_changed_verdict():
    rows = [_row("a", 40, 0, 1.0), _row("a", 40, 30, 3.0)]
    check = dict(rows[1], best=True, replaced=False, whole_hand_volume_cm3=0.5)

    def findings(table):  # the best spacing, as the paper's finding 1 computes it
        return {"spacing": {"best_s_mm": max(table, key=lambda r: r["volume_cm3"])["s_mm"]}}

    lost = verdicts_changed(rows, [dict(check, still_best=False)], findings)
    assert lost["changed"] and lost["findings_changed"] == ["spacing.best_s_mm"] and len(lost["best_layout_changed"]) == 1
    kept = verdicts_changed(rows, [dict(check, whole_hand_volume_cm3=2.5, still_best=True)], findings)
    assert kept == {"best_layout_changed": [], "findings_changed": [], "changed": False}


def test_the_grid_option_is_read_and_checked():
    assert grid_from_dict({"whole_hand": "flagged"}).whole_hand == "flagged"
    assert GridSpec().whole_hand == "off"  # a whole-hand field per layout costs minutes: asked for, not default
    with pytest.raises(DesignError, match="grid.whole_hand"):
        grid_from_dict({"whole_hand": "always"})


def test_flagged_layouts_take_the_whole_hand_volumes_and_the_check_reports_both():
    """A wide layout whose fingers close together, on a coarse hand grid: the row holds the whole-hand volumes."""
    mm = 1e-3
    sweep = (Parameter("layout.theta", (math.radians(140),), "angle"), Parameter("layout.spacing", (60 * mm,), "length"))
    grid = GridSpec(finger_spacing=25 * mm, hand_spacing=20 * mm, hand_radius=60 * mm, hand_top=0.1, goal="paper",
                    whole_hand="flagged")  # fmt: skip
    study = Study(name="whole_hand_check", series=(Series("cylinder", paper_hand("cylinder"), (40 * mm,), sweep),), grid=grid)
    result = run_study(study, tendon_levels=2)
    (row,), (check,) = result.rows, result.whole_hand
    assert CLOSING_FLAG in row["flags"].split(";") and check["replaced"] and row["field"] == "whole-hand"
    # the superposition's volume is the study's own layout region; the whole hand's, a region of force_field(finger=None)
    _, region = result.layout(0, 40 * mm)
    assert check["superposed_volume_cm3"] == pytest.approx(region.volume * 1e6, rel=1e-12)
    full = force_field(result.cases[0].design, object_radius=40 * mm, points=result.hand_points, tendon_levels=2)
    valid = full.valid[:, -1]
    force = np.where(valid[:, None], full.dataset["force"].values[:, -1], 0.0)
    whole = acquisition_region(None, force, goal_for("paper", 40 * mm), valid=valid, triangulation=result.triangulation)
    assert row["volume_cm3"] == pytest.approx(whole.volume * 1e6, rel=1e-12) == check["whole_hand_volume_cm3"]
    assert whole.volume > 0  # a region to compare
    assert np.isfinite(check["median_force_error"]) and 0.0 <= check["volume_jaccard"] <= 1.0
    assert check["points_simulated_whole"] == int(full.dataset["coupled"].values.sum())
