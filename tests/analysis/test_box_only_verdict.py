"""Finding 3 where the cylinder acquires nothing: no ratio, an explicit verdict, valid JSON, no best pick from it."""

from __future__ import annotations

import json

from handeval.analysis.paper_run import _jsonable
from handeval.analysis.readings_run import best_variant, evidence, judge, verdict_rows
from handeval.report.findings import (
    AGREES,
    BOX_MUCH_LARGER,
    BOX_ONLY,
    DISAGREES,
    NEITHER,
    RATIO,
    UNCHECKED,
    best_spacings,
    box_ratio,
    orientation_effect,
)


def _rows(volumes: dict[tuple[str, float], dict[float, float]]) -> list[dict]:
    """Result rows at theta 120 deg: volumes[(series, radius_mm)] = {s_mm: cm^3} (both goals alike)."""
    return [
        {"series": series, "radius_mm": radius, "theta_deg": 120.0, "s_mm": s, "volume_cm3": v,
         "volume_stable_cm3": v, "volume_paper_cm3": v}
        for (series, radius), by_s in volumes.items() for s, v in by_s.items()
    ]


def test_box_only_has_no_ratio_and_does_not_agree():
    data = box_ratio(_rows({("cylinder", 40.0): {30.0: 0.0, 60.0: 0.0}, ("box", 40.0): {30.0: 12.0, 60.0: 80.0}}))
    info = data["per_radius"][40.0]
    assert info["ratio_best"] is None and info["outcome_best"] == BOX_ONLY
    assert info["box_volume_cm3"] == 80.0 and info["cylinder_volume_cm3"] == 0.0
    assert info["ratio_at_cylinder_best_s"] is None and info["outcome_at_cylinder_best_s"] == BOX_ONLY
    assert data["agrees"] is False and data["verdict"] == BOX_ONLY and data["box_only_radii_mm"] == [40.0]
    assert "box acquires and the cylinder does not" in data["reason"]
    # strict JSON: no Infinity, no NaN
    json.dumps(_jsonable(data), allow_nan=False)
    text = evidence("box", data)
    assert "box acquires, cylinder does not (80.0 / 0.0 cm^3)" in text and "degenerate" in text


def test_a_ratio_agrees_or_not_by_the_threshold_and_neither_cannot_be_checked():
    big = box_ratio(_rows({("cylinder", 40.0): {30.0: 10.0}, ("box", 40.0): {30.0: 10.0 * BOX_MUCH_LARGER}}))
    assert big["per_radius"][40.0]["outcome_best"] == RATIO and big["agrees"] and big["verdict"] == AGREES
    small = box_ratio(_rows({("cylinder", 40.0): {30.0: 10.0}, ("box", 40.0): {30.0: 11.0}}))
    assert small["per_radius"][40.0]["ratio_best"] == 1.1 and not small["agrees"] and small["verdict"] == DISAGREES
    none = box_ratio(_rows({("cylinder", 40.0): {30.0: 0.0}, ("box", 40.0): {30.0: 0.0}}))
    assert none["per_radius"][40.0]["outcome_best"] == NEITHER and none["verdict"] == UNCHECKED
    # neither acquiring at one radius beside a ratio below the threshold at another: that disagrees
    part = box_ratio(_rows({("cylinder", 20.0): {30.0: 0.0}, ("box", 20.0): {30.0: 0.0},
                            ("cylinder", 40.0): {30.0: 10.0}, ("box", 40.0): {30.0: 11.0}}))
    assert part["verdict"] == DISAGREES
    # one radius box-only beside one below the threshold: that disagrees
    mixed = box_ratio(_rows({("cylinder", 20.0): {30.0: 0.0}, ("box", 20.0): {30.0: 5.0},
                             ("cylinder", 40.0): {30.0: 10.0}, ("box", 40.0): {30.0: 11.0}}))
    assert mixed["verdict"] == DISAGREES and mixed["box_only_radii_mm"] == [20.0]


def test_the_best_pick_prefers_a_real_ratio_and_the_table_says_box_only():
    """A reading whose finding 3 holds only because its cylinder acquires nothing is not picked over a real ratio.

    Both readings agree with finding 1 and not with finding 2; counting the box-only finding 3 as agreement
    would tie them and pick the first, the degenerate one.
    """
    at_100 = [{"series": "cylinder", "radius_mm": 40.0, "theta_deg": 100.0, "s_mm": 30.0, "volume_cm3": v,
               "volume_stable_cm3": v, "volume_paper_cm3": v} for v in (10.0, 30.0)]
    degenerate = _rows({("cylinder", 40.0): {30.0: 0.0}, ("box", 40.0): {30.0: 50.0}}) + at_100[:1]
    real = _rows({("cylinder", 40.0): {30.0: 10.0}, ("box", 40.0): {30.0: 40.0}}) + at_100[1:]
    verdicts = [judge(degenerate, "as-written", "stable"), judge(real, "sizes-are-diameters", "stable")]
    for v in verdicts:
        assert v["findings"]["spacing"]["agrees"] and not v["findings"]["orientation"]["agrees"]
    assert [v["findings"]["box"]["verdict"] for v in verdicts] == [BOX_ONLY, AGREES]
    assert [v["agrees"] for v in verdicts] == [1, 2]
    assert best_variant(verdicts)["reading"] == "sizes-are-diameters"
    table = {(r["reading"], r["finding"]): r for r in verdict_rows(verdicts)}
    assert table[("as-written", "box")]["verdict"] == BOX_ONLY and table[("as-written", "box")]["agrees"] is False
    assert table[("sizes-are-diameters", "box")]["verdict"] == AGREES


def test_findings_without_any_region_cannot_be_checked_and_never_disagree():
    """Every cylinder region empty: no best spacing and no spread over theta, so findings 1 and 2 are unchecked,
    not "disagrees"; one region somewhere gives both a verdict again."""
    empty = [{"series": "cylinder", "radius_mm": 40.0, "theta_deg": t, "s_mm": s, "volume_cm3": 0.0}
             for t in (100.0, 120.0) for s in (30.0, 60.0)]
    assert best_spacings(empty)["verdict"] == UNCHECKED and not best_spacings(empty)["agrees"]
    assert orientation_effect(empty)["verdict"] == UNCHECKED and not orientation_effect(empty)["agrees"]
    one = [dict(r, volume_cm3=5.0) if (r["theta_deg"], r["s_mm"]) == (120.0, 60.0) else r for r in empty]
    assert best_spacings(one)["verdict"] == DISAGREES  # best s 60 mm, outside 30-50 mm
    assert orientation_effect(one)["verdict"] == DISAGREES  # 0 and 5 cm^3 over theta: spread 200 %
