"""Superposition checked where it matters: the whole-hand field of a study's best layouts, and of flagged ones.

A study builds every layout's field by superposition of one finger's field
(:mod:`handeval.study.runner`). That is exact only while no two fingers touch,
and the layouts a study finds best are often wide ones whose fingers close
together. Here the whole-hand field (``force_field(design, finger=None)``,
:mod:`handeval.field.hand`) is computed on the study's own hand points for:

* the best layout of each (series, radius) (largest ``volume_cm3``, the first
  on ties): the superposition's force error (median and 95th percentile of the
  relative difference where either force is above 1e-3 of the largest), the
  volume under both fields and their Jaccard index (element volume), under the
  study's goal (:func:`handeval.methods.superposition.compare_fields`), at the
  field's full-tension level;
* with ``[grid] whole_hand = "flagged"``, every row gets the column
  ``field`` and the flag ``fingers-close-together`` where its fingers touch
  at rest or while all close together with no object
  (:func:`handeval.methods.superposition.fingers_interfere`); every such
  layout is computed with the whole-hand field, whose volumes then replace the
  superposition's in its row (``field = "whole-hand"``).

Whether superposition changed a verdict is computed, not asserted: the best
layout of each (series, radius) is kept if its whole-hand volume is still at
least every other layout's volume of that series and radius (the others as the
table has them); :func:`verdicts_changed` also re-runs a findings function on
the rows with the checked layouts' whole-hand volumes.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Sequence

import numpy as np

#: ``[grid] whole_hand``: "best" checks each (series, radius)'s best layout; "flagged" also computes
#: the layouts flagged fingers-close-together with the whole-hand field; "off" (the default) checks nothing.
WHOLE_HAND_MODES = ("best", "flagged", "off")

#: The row flag of a layout whose fingers touch at rest or while closing together with no object.
CLOSING_FLAG = "fingers-close-together"


def whole_hand_field(result: Any, case_index: int, radius: float) -> Any:
    """The whole-hand ForceField of case ``case_index`` at ``radius`` on the study's hand points (its fields' levels)."""
    from handeval.field import force_field

    key = result.field_keys[(case_index, radius)]
    levels = int(result.fields[key].sizes["level"])
    design = result.cases[case_index].design
    return force_field(design, object_radius=radius, points=result.hand_points, finger=None, tendon_levels=levels)


def _case_of(result: Any, row_index: int) -> tuple[int, float]:
    """(case index, radius) of results row ``row_index`` (rows follow cases, then their series' radii)."""
    pairs = [(i, r) for i, case in enumerate(result.cases) for r in _radii(result, case.series)]
    return pairs[row_index]


def _radii(result: Any, series: str) -> tuple[float, ...]:
    return next(s.object_radii for s in result.study.series if s.name == series)


def check_layout(result: Any, row_index: int) -> tuple[dict[str, Any], Any]:
    """Whole hand against superposition for results row ``row_index``: (errors, volumes and Jaccard; the whole-hand field)."""
    from handeval.methods.superposition import compare_fields

    case_index, radius = _case_of(result, row_index)
    design = result.cases[case_index].design
    full = whole_hand_field(result, case_index, radius)
    finger = result.fields[result.field_keys[(case_index, radius)]]
    error = compare_fields(design, full, finger, triangulation=result.triangulation, goal=result.study.grid.goal)
    row = result.rows[row_index]
    coupled = full.dataset["coupled"].values.astype(bool) if "coupled" in full.dataset else np.zeros(full.n_points, bool)
    return {
        "series": row["series"],
        "theta_deg": row["theta_deg"],
        "s_mm": row["s_mm"],
        "radius_mm": row["radius_mm"],
        "median_force_error": error.median,
        "p95_force_error": error.p95,
        "compared_points": int(np.isfinite(error.relative_difference).sum()),
        "superposed_volume_cm3": error.superposed_volume * 1e6,
        "whole_hand_volume_cm3": error.full_volume * 1e6,
        "volume_jaccard": error.volume_jaccard,
        "fingers_interfere": bool(error.fingers_interfere),
        "points_simulated_whole": int(coupled.sum()),
        "goal": result.study.grid.goal,
    }, full


def best_rows(rows: Sequence[dict[str, Any]]) -> list[int]:
    """Index of the best row (largest ``volume_cm3``, the first on ties) of each (series, radius), in table order.

    A (series, radius) whose regions are all empty has no best layout (as in
    :func:`handeval.report.findings.best_spacings`).
    """
    best: dict[tuple[str, float], int] = {}
    for i, row in enumerate(rows):
        key = (row["series"], row["radius_mm"])
        if key not in best or row["volume_cm3"] > rows[best[key]]["volume_cm3"]:
            best[key] = i
    return sorted(i for i in best.values() if rows[i]["volume_cm3"] > 0)


def _still_best(rows: Sequence[dict[str, Any]], index: int, volume_cm3: float) -> bool:
    row = rows[index]
    others = [r["volume_cm3"] for i, r in enumerate(rows) if i != index and (r["series"], r["radius_mm"]) == (row["series"], row["radius_mm"])]
    return all(volume_cm3 >= v for v in others if not math.isnan(v))


def flag_closing_together(result: Any) -> None:
    """Add :data:`CLOSING_FLAG` to the ``flags`` of every row whose design's fingers close together (in place)."""
    from handeval.methods.superposition import fingers_interfere

    interferes = {i: fingers_interfere(case.design) for i, case in enumerate(result.cases)}
    for index, row in enumerate(result.rows):
        if interferes[_case_of(result, index)[0]]:
            row["flags"] = ";".join([f for f in row["flags"].split(";") if f] + [CLOSING_FLAG])


def apply_whole_hand(result: Any) -> list[dict[str, Any]]:
    """The study's ``[grid] whole_hand`` step on a finished :class:`~handeval.study.runner.StudyResult` (rows in place).

    Returns the checks (one dict per checked layout, see :func:`check_layout`;
    ``replaced`` says whether the row now holds the whole-hand volumes and
    ``still_best`` whether a best layout stays best under its whole-hand volume).
    """
    mode = getattr(result.study.grid, "whole_hand", "best")
    if mode == "off":
        return []
    if mode == "flagged":  # the rows say which field they come from, and which layouts close together
        for row in result.rows:
            row.setdefault("field", "superposition")
        flag_closing_together(result)
    best = set(best_rows(result.rows))
    flagged = {i for i, r in enumerate(result.rows) if CLOSING_FLAG in r["flags"].split(";")} if mode == "flagged" else set()
    before = [dict(r) for r in result.rows]
    checks = []
    for index in sorted(best | flagged):
        check, full = check_layout(result, index)
        check["best"] = index in best
        check["still_best"] = _still_best(before, index, check["whole_hand_volume_cm3"]) if index in best else None
        check["replaced"] = index in flagged
        if index in flagged:
            _replace_volume(result, index, full)
        checks.append(check)
    return checks


def _replace_volume(result: Any, index: int, full: Any) -> None:
    """Row ``index``'s volumes (every goal) and counts from its whole-hand field ``full`` instead of the superposition."""
    from handeval.region import GOAL_NAMES, acquisition_region, goal_for

    radius = _case_of(result, index)[1]
    valid = full.valid[:, -1]
    force = np.where(valid[:, None], full.dataset["force"].values[:, -1], 0.0)
    row = result.rows[index]
    for name in GOAL_NAMES:
        region = acquisition_region(None, force, goal_for(name, radius), valid=valid, triangulation=result.triangulation)
        row[f"volume_{name}_cm3"] = region.volume * 1e6
        if name == result.study.grid.goal:
            row["volume_cm3"] = region.volume * 1e6
            row["count"] = region.count
    row["field"] = "whole-hand"


def verdicts_changed(
    rows: Sequence[dict[str, Any]], checks: Sequence[dict[str, Any]], findings: Callable[[Sequence[dict[str, Any]]], dict]
) -> dict[str, Any]:
    """Which verdicts change when the checked layouts take their whole-hand volumes.

    ``findings`` maps rows to a findings dict (e.g. :func:`handeval.report.findings.paper_findings`);
    every ``agrees`` and ``best_s_mm`` in it is compared. Returns
    ``{"best_layout_changed": [...], "findings_changed": [...], "changed": bool}``.
    """
    lookup = {(c["series"], c["radius_mm"], c["theta_deg"], c["s_mm"]): c for c in checks if not c.get("replaced")}
    whole = []
    for row in rows:
        check = lookup.get((row["series"], row["radius_mm"], row["theta_deg"], row["s_mm"]))
        whole.append(dict(row, volume_cm3=check["whole_hand_volume_cm3"]) if check else row)
    lost = [f"{c['series']}, r = {c['radius_mm']:g} mm: theta {c['theta_deg']:g} deg, s {c['s_mm']:g} mm"
            for c in checks if c.get("best") and c.get("still_best") is False]
    a, b = _verdicts(findings(rows)), _verdicts(findings(whole))
    changed = sorted(k for k in set(a) | set(b) if not _same(a.get(k), b.get(k)))
    return {"best_layout_changed": lost, "findings_changed": changed, "changed": bool(lost or changed)}


def _same(x: Any, y: Any) -> bool:
    if isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y):
        return True
    return x == y


def _verdicts(tree: Any, path: str = "") -> dict[str, Any]:
    """Every ``agrees`` and ``best_s_mm`` leaf of a findings dict, by its path."""
    out: dict[str, Any] = {}
    if isinstance(tree, dict):
        for key, value in tree.items():
            where = f"{path}.{key}" if path else str(key)
            if key in ("agrees", "best_s_mm"):
                out[where] = value
            else:
                out.update(_verdicts(value, where))
    return out


def check_lines(checks: Sequence[dict[str, Any]], verdicts: dict[str, Any] | None, mode: str = "best") -> list[str]:
    """Markdown: the table of the checks and the verdict sentence."""
    if mode == "off":
        return ["Not checked in this run (`[grid] whole_hand = \"off\"`, a study file's default, or `handeval paper "
                "--whole-hand off`: a whole-hand field on every hand point costs minutes per layout at quick and tens "
                "of minutes at fine). `[grid] whole_hand = \"best\"` in a study file, or `handeval paper` (its "
                "default), checks each radius's best layout."]
    if not checks:
        return ["No layout was checked: every region of each series and radius is empty (no best layout), and no "
                "layout was asked for (`[grid] whole_hand`)."]
    lines = [
        "| series | theta (deg) | s (mm) | r (mm) | best | force error median | p95 | V superposed (cm³) | V whole hand (cm³) "
        "| Jaccard | points simulated whole | row uses |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for c in checks:
        lines.append(
            f"| {c['series']} | {c['theta_deg']:g} | {c['s_mm']:g} | {c['radius_mm']:g} | {'yes' if c['best'] else 'no'} "
            f"| {c['median_force_error']:.3g} | {c['p95_force_error']:.3g} | {c['superposed_volume_cm3']:.4g} "
            f"| {c['whole_hand_volume_cm3']:.4g} | {c['volume_jaccard']:.3g} | {c['points_simulated_whole']} "
            f"| {'whole hand' if c['replaced'] else 'superposition'} |"
        )
    if verdicts is not None:
        if not verdicts["changed"]:
            lines += ["", "Superposition changed no verdict: every checked best layout stays best under its whole-hand "
                      "volume, and the findings are the same with the whole-hand volumes."]
        else:
            parts = []
            if verdicts["best_layout_changed"]:
                parts.append("best layouts no longer best under the whole-hand field: " + "; ".join(verdicts["best_layout_changed"]))
            if verdicts["findings_changed"]:
                parts.append("findings that change with the whole-hand volumes: " + ", ".join(verdicts["findings_changed"]))
            lines += ["", "Superposition changed a verdict: " + "; ".join(parts) + "."]
    return lines
