"""The paper's three findings (Section V), computed from a results table.

Every number comes from the rows (see :mod:`handeval.report.table`); the
thresholds that turn a number into "agrees" are named constants here.

1. Finger spacing: for each radius, the spacing with the largest volume
   averaged over the orientations; overall, the spacing that maximises the
   mean over radii of the volume normalised by that radius's best. The paper
   says 30-50 mm.
2. Orientation: for each radius, at its best spacing, the spread
   ``(max - min) / mean`` of the volume over theta. The paper says it is not
   strong "for most of the objects": we call a spread of at most
   :data:`ORIENTATION_WEAK_SPREAD` weak, and agree when most radii are weak.
3. Phalanx shape: box-to-cylinder volume ratio at theta = 120 deg, each at its
   best spacing, and at the cylinder's best spacing. The paper says "much
   larger": we agree when the ratio is at least :data:`BOX_MUCH_LARGER` at
   every radius. Where the cylinder acquires nothing (0 cm^3) there is no
   ratio: the radius's outcome is :data:`BOX_ONLY` ("the box acquires, the
   cylinder does not") or :data:`NEITHER`, its ratio is None (``null`` in
   JSON), and the finding does not agree; when every other radius agrees it is
   :data:`BOX_ONLY` rather than "disagrees" (:func:`verdict`).

A finding with no data to judge (every region empty: no best spacing, no
spread over theta, neither series acquiring) is :data:`UNCHECKED`, never
"disagrees": an empty region says nothing about the paper's claim.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from handeval.report.table import select

PAPER_BEST_SPACING_MM = (30.0, 50.0)
ORIENTATION_WEAK_SPREAD = 0.25
BOX_MUCH_LARGER = 1.5
BOX_THETA_DEG = 120.0

#: Outcomes of finding 3 at one radius: a ratio (the cylinder acquires), only the box acquires, neither does.
RATIO, BOX_ONLY, NEITHER = "ratio", "box only", "neither"
#: Verdicts of a finding (:func:`verdict`); BOX_ONLY is finding 3's third one; UNCHECKED: no data to judge it.
AGREES, DISAGREES, UNCHECKED = "agrees", "disagrees", "cannot be checked"


def _values(rows: Sequence[dict[str, Any]], key: str) -> list[float]:
    return sorted({float(r[key]) for r in rows if not math.isnan(float(r[key]))})


def volume_grid(rows: Sequence[dict[str, Any]], series: str, radius_mm: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(thetas deg, spacings mm, volumes cm^3 of shape (n_theta, n_s)) of one series and radius; NaN where missing."""
    part = select(rows, series=series, radius_mm=radius_mm)
    thetas = np.array(_values(part, "theta_deg"))
    spacings = np.array(_values(part, "s_mm"))
    volume = np.full((len(thetas), len(spacings)), np.nan)
    for row in part:
        i = int(np.argmin(np.abs(thetas - row["theta_deg"])))
        j = int(np.argmin(np.abs(spacings - row["s_mm"])))
        volume[i, j] = row["volume_cm3"]
    return thetas, spacings, volume


def best_spacings(rows: Sequence[dict[str, Any]], series: str = "cylinder") -> dict[str, Any]:
    """Finding 1: best spacing per radius (mean over theta) and overall (mean of normalised volumes)."""
    radii = _values(select(rows, series=series), "radius_mm")
    per_radius = {}
    normalised = []
    spacings_all = None
    for radius in radii:
        thetas, spacings, volume = volume_grid(rows, series, radius)
        mean = np.nanmean(volume, axis=0)
        best = int(np.argmax(mean))
        per_radius[radius] = {
            # no spacing is best when every region of this radius is empty
            "best_s_mm": float(spacings[best]) if mean[best] > 0 else math.nan,
            "best_mean_volume_cm3": float(mean[best]),
            "mean_volume_cm3": {float(s): float(v) for s, v in zip(spacings, mean)},
        }
        if spacings_all is None:
            spacings_all = spacings
        if mean[best] > 0 and np.array_equal(spacings, spacings_all):
            normalised.append(mean / mean[best])
    overall: dict[str, Any] | None = None
    if normalised:
        assert spacings_all is not None  # set with the first normalised radius
        score = np.mean(normalised, axis=0)
        overall = {"best_s_mm": float(spacings_all[int(np.argmax(score))]),
                   "score": {float(s): float(v) for s, v in zip(spacings_all, score)}}
    lo, hi = PAPER_BEST_SPACING_MM
    agrees = overall is not None and lo <= overall["best_s_mm"] <= hi
    said = UNCHECKED if overall is None else (AGREES if agrees else DISAGREES)
    return {"per_radius": per_radius, "overall": overall, "paper_range_mm": [lo, hi], "agrees": bool(agrees),
            "verdict": said}


def orientation_effect(rows: Sequence[dict[str, Any]], series: str = "cylinder") -> dict[str, Any]:
    """Finding 2: spread of the volume over theta at each radius's best spacing."""
    best = best_spacings(rows, series)["per_radius"]
    per_radius: dict[Any, dict[str, Any]] = {}
    for radius, info in best.items():
        thetas, spacings, volume = volume_grid(rows, series, radius)
        if math.isnan(info["best_s_mm"]):
            per_radius[radius] = {"s_mm": math.nan, "volume_cm3_by_theta": {}, "spread": math.nan, "weak": False}
            continue
        j = int(np.argmin(np.abs(spacings - info["best_s_mm"])))
        column = volume[:, j]
        mean = float(np.nanmean(column))
        spread = float((np.nanmax(column) - np.nanmin(column)) / mean) if mean > 0 else math.nan
        per_radius[radius] = {
            "s_mm": info["best_s_mm"],
            "volume_cm3_by_theta": {float(t): float(v) for t, v in zip(thetas, column)},
            "spread": spread,
            "weak": bool(not math.isnan(spread) and spread <= ORIENTATION_WEAK_SPREAD),
        }
    weak = sum(v["weak"] for v in per_radius.values())
    agrees = bool(per_radius and weak > len(per_radius) / 2)
    judged = any(not math.isnan(v["spread"]) for v in per_radius.values())
    return {
        "per_radius": per_radius,
        "weak_count": int(weak),
        "radii": len(per_radius),
        "threshold": ORIENTATION_WEAK_SPREAD,
        "agrees": agrees,
        "verdict": (AGREES if agrees else DISAGREES) if judged else UNCHECKED,
    }


def box_ratio(rows: Sequence[dict[str, Any]], cylinder: str = "cylinder", box: str = "box") -> dict[str, Any]:
    """Finding 3: box / cylinder volume at theta = 120 deg, per radius the box series has.

    Per radius: both volumes at their best s, ``ratio_best`` (None where the
    cylinder's volume is 0: no ratio) and ``outcome_best`` (:data:`RATIO`,
    :data:`BOX_ONLY` or :data:`NEITHER`), and the same at the cylinder's best s.
    ``agrees`` when every radius has a ratio of at least :data:`BOX_MUCH_LARGER`;
    ``verdict`` (:func:`verdict`) and ``reason`` say it in words.
    """
    per_radius: dict[float, dict[str, Any]] = {}
    for radius in _values(select(rows, series=box), "radius_mm"):
        cyl = select(rows, series=cylinder, radius_mm=radius, theta_deg=BOX_THETA_DEG)
        bx = select(rows, series=box, radius_mm=radius, theta_deg=BOX_THETA_DEG)
        if not cyl or not bx:
            continue
        cyl_by_s = {r["s_mm"]: r["volume_cm3"] for r in cyl}
        box_by_s = {r["s_mm"]: r["volume_cm3"] for r in bx}
        cyl_best_s = max(sorted(cyl_by_s), key=lambda s: cyl_by_s[s])
        box_best_s = max(sorted(box_by_s), key=lambda s: box_by_s[s])
        best_ratio, best_outcome = _ratio(box_by_s[box_best_s], cyl_by_s[cyl_best_s])
        same_ratio, same_outcome = _ratio(box_by_s.get(cyl_best_s, math.nan), cyl_by_s[cyl_best_s])
        per_radius[radius] = {
            "cylinder_best_s_mm": float(cyl_best_s),
            "cylinder_volume_cm3": float(cyl_by_s[cyl_best_s]),
            "box_best_s_mm": float(box_best_s),
            "box_volume_cm3": float(box_by_s[box_best_s]),
            "ratio_best": best_ratio,
            "outcome_best": best_outcome,
            "ratio_at_cylinder_best_s": same_ratio,
            "outcome_at_cylinder_best_s": same_outcome,
        }
    # (a failed layout's NaN volume leaves its radius out, as it leaves out its ratio)
    judged = [v for v in per_radius.values() if not (v["outcome_best"] == RATIO and math.isnan(v["ratio_best"]))]
    large = [v["outcome_best"] == RATIO and v["ratio_best"] >= BOX_MUCH_LARGER for v in judged]
    box_only = [float(r) for r, v in per_radius.items() if v["outcome_best"] == BOX_ONLY]
    agrees = bool(large and all(large))
    if agrees:
        said, reason = AGREES, f"box/cylinder >= {BOX_MUCH_LARGER:g} at every radius"
    elif box_only and sum(large) + len(box_only) == len(large):
        said = BOX_ONLY
        reason = (f"the box acquires and the cylinder does not (0 cm^3) at r {', '.join(f'{r:g}' for r in box_only)} mm: "
                  "no ratio; the finding holds only in that degenerate sense")
    elif not per_radius or all(v["outcome_best"] == NEITHER for v in per_radius.values()):
        said = UNCHECKED
        reason = "neither series acquires at any radius" if per_radius else "no radius with both series"
    else:
        said = DISAGREES
        reason = f"box/cylinder below {BOX_MUCH_LARGER:g}, or neither acquires, at some radius"
    return {
        "per_radius": per_radius,
        "threshold": BOX_MUCH_LARGER,
        "agrees": agrees,
        "verdict": said,
        "reason": reason,
        "box_only_radii_mm": box_only,
    }


def _ratio(box: float, cylinder: float) -> tuple[float | None, str]:
    """box / cylinder volume and its outcome: (ratio, RATIO) when the cylinder acquires, else (None, BOX_ONLY or NEITHER).

    A missing box volume (NaN) beside an acquiring cylinder gives (NaN, RATIO).
    """
    if cylinder > 0:
        return float(box / cylinder), RATIO
    return None, (BOX_ONLY if box > 0 else NEITHER)


def verdict(data: dict[str, Any]) -> str:
    """A finding's verdict: :data:`AGREES`, :data:`DISAGREES`, :data:`UNCHECKED` or (finding 3) :data:`BOX_ONLY`."""
    if "verdict" in data:
        return str(data["verdict"])
    return AGREES if data["agrees"] else DISAGREES


def paper_findings(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """All three findings, as JSON-ready data."""
    return {
        "spacing": best_spacings(rows),
        "orientation": orientation_effect(rows),
        "box": box_ratio(rows),
    }


#: The goals whose volumes every results table carries (``volume_<goal>_cm3``), in report order.
TABLE_GOALS = ("stable", "paper")


def rows_under_goal(rows: Sequence[dict[str, Any]], goal: str) -> list[dict[str, Any]]:
    """The rows with ``volume_cm3`` taken from the goal's own column ``volume_<goal>_cm3``."""
    column = f"volume_{goal}_cm3"
    return [{**row, "volume_cm3": row[column]} for row in rows]


def findings_by_goal(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The three findings under each goal of :data:`TABLE_GOALS`, and how many layouts have a stable seat.

    Returns ``{"findings": {goal: paper_findings}, "stable_seats": {series: {radius_mm: [with, of]}}}``.
    """
    seats: dict[str, dict[float, list[int]]] = {}
    for row in rows:
        per = seats.setdefault(row["series"], {}).setdefault(float(row["radius_mm"]), [0, 0])
        per[0] += int(row["stable_seats"] > 0)
        per[1] += 1
    return {
        "findings": {goal: paper_findings(rows_under_goal(rows, goal)) for goal in TABLE_GOALS},
        "stable_seats": seats,
    }
