"""The Markdown report of ``handeval paper``: the paper's findings against our data, checks, timings.

Every number in it is formatted from the findings, checks and timings passed
in (themselves computed from the results table and the fields), never typed.
"""

from __future__ import annotations

import math
import platform
import time
from pathlib import Path
from typing import Any, Sequence

from handeval.report.findings import AGREES, BOX_ONLY, NEITHER, UNCHECKED, verdict
from handeval.report.table import select


def _f(value: float | None, digits: int = 1) -> str:
    return "n/a" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def _pct(value: float) -> str:
    return "n/a" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{100 * value:.1f}%"


def _s(value: float) -> str:
    """A spacing in mm, or a dash when undefined (every region of that radius is empty)."""
    return "- (all regions empty)" if math.isnan(value) else f"{value:g}"


def _ratio_cell(ratio: float | None, outcome: str) -> str:
    """Finding 3's ratio at one radius, or why there is none (:func:`handeval.report.findings.box_ratio`)."""
    if outcome == BOX_ONLY:
        return "none: box acquires, cylinder does not"
    if outcome == NEITHER:
        return "none: neither acquires"
    return _f(ratio, 2)


def _said(finding: dict[str, Any]) -> str:
    """A finding's verdict (:func:`handeval.report.findings.verdict`) in bold words."""
    said = verdict(finding)
    if said == UNCHECKED:
        return "**cannot be checked** (no region to judge it)"
    if said == BOX_ONLY:
        return "**box only**"  # the ratio cell beside it says why: the box acquires, the cylinder does not
    return "**agrees**" if said == AGREES else "**does not agree**"


def write_paper_report(
    path: Path,
    rows: Sequence[dict[str, Any]],
    findings: dict[str, Any],
    checks: dict[str, Any],
    timings: dict[str, float],
    meta: dict[str, Any],
    by_goal: dict[str, Any] | None = None,
) -> Path:
    """Write ``report.md``; returns its path.

    ``by_goal`` (:func:`handeval.report.findings.findings_by_goal`) adds the
    section that sets the findings under the stable goal beside the paper's.
    """
    lines: list[str] = []
    add = lines.append
    res = meta["resolution_settings"]
    add("# Analysis II: finger layout and acquisition volume")
    add("")
    add(f"Resolution `{meta['resolution']}`: finger field grid {_f(res['finger_spacing_mm'], 3)} mm, hand points "
        f"{_f(res['hand_spacing_mm'], 3)} mm ({res['hand_points']} points, {res['elements']} tetrahedra, triangulated once), "
        f"{res['tendon_levels']} tendon levels up to the actuator force; {res['fields']} finger fields for "
        f"{res['layouts']} layout-radius combinations. Run on {platform.node()} ({platform.machine()}), "
        f"{time.strftime('%Y-%m-%d')}. Volumes are true volumes of the region's tetrahedra (cm^3); the paper's "
        "measure, the element count, is in `results.csv`.")
    add("")
    goal = meta.get("goal", "stable")
    add(f"Goal: `{goal}` ({GOAL_TEXT[goal]}). The findings below use it; `results.csv` holds the volume under both "
        "goals (`volume_stable_cm3`, `volume_paper_cm3`) and each layout's seat (`seat`).")
    add("")
    if by_goal is not None:
        lines.extend(goal_section(by_goal))

    conv = checks["convergence"]
    finer = _finer_hint(meta["resolution"])
    if _all_empty(conv):
        add("**Resolution caveat.** The convergence check below cannot be made: the reference layout's region is "
            f"empty at every spacing it compares. {finer}")
        add("")
    elif not _within(conv, 0.05):
        add(f"**Resolution caveat.** The convergence check below is not met at this resolution: the reference "
            f"layout's volume {_change_text(conv['double_to_run_change'], conv['double_volume_cm3'])} from twice the "
            f"spacing to this run's and {_change_text(conv['hand_half_change'], conv['volume_cm3'])} when the hand "
            f"points halve. Read the findings as preliminary; {finer}")
        add("")
    add("## Reading of the paper")
    add("")
    reading = meta.get("reading", "as-written")
    add(f"This run is the reading `{reading}` of the paper (docs/readings.md): "
        + ("Table III as written (10 mm finger diameter, sphere radii 20-50 mm), the fingers standing straight at "
           "rest with their base joints 10 mm above the palm, spacing 0-70 mm as in Fig. 9. "
           if reading == "as-written" else "see `../report.md` for what it changes. ")
        + "The paper is silent or inconsistent on some of these choices. `handeval readings -o DIR` runs every "
        "named reading (20 mm fingers, sizes read as diameters, splayed rest, base heights, both goals) with the "
        "spacing swept to 100 mm, and its `DIR/report.md` and `DIR/verdicts.csv` say which reading agrees with "
        "which finding, with the numbers behind each verdict.")
    add("")
    sp = findings["spacing"]
    add("## Finding 1: finger spacing")
    add("")
    add(f"Paper: spacings of {sp['paper_range_mm'][0]:g}-{sp['paper_range_mm'][1]:g} mm give the best overall volume. "
        "Ours (best spacing = largest volume averaged over theta):")
    add("")
    add("| radius [mm] | best s [mm] | mean volume there [cm^3] |")
    add("| --- | --- | --- |")
    for radius, info in sp["per_radius"].items():
        add(f"| {radius:g} | {_s(info['best_s_mm'])} | {_f(info['best_mean_volume_cm3'])} |")
    add("")
    if sp["overall"] is not None:
        add(f"Overall best spacing (mean over radii of the volume normalised by each radius's best): "
            f"**{sp['overall']['best_s_mm']:g} mm**. The paper's finding: {_said(sp)}.")
    else:
        add("No radius has a non-empty region: the overall best spacing is undefined, and the finding **cannot be checked**.")
    add("")

    ori = findings["orientation"]
    add("## Finding 2: orientation")
    add("")
    add("Paper: orientation has no strong effect on the volume for most objects. Ours: the spread "
        "(max - min) / mean of the volume over theta at each radius's best spacing "
        f"(weak when at most {_pct(ori['threshold'])}):")
    add("")
    add("| radius [mm] | s [mm] | volume by theta [cm^3] | spread |")
    add("| --- | --- | --- | --- |")
    for radius, info in ori["per_radius"].items():
        by_theta = ", ".join(f"{t:g} deg: {_f(v)}" for t, v in info["volume_cm3_by_theta"].items())
        add(f"| {radius:g} | {_s(info['s_mm'])} | {by_theta} | {_pct(info['spread'])} |")
    add("")
    add(f"Weak for {ori['weak_count']} of {ori['radii']} radii: the paper's finding: {_said(ori)}.")
    add("")

    box = findings["box"]
    add("## Finding 3: box phalanges")
    add("")
    add("Paper: 60 mm wide box phalanges give a much larger volume than cylinders. Ours, at theta = 120 deg "
        f"(\"much larger\": a ratio of at least {box['threshold']:g}):")
    add("")
    add("| radius [mm] | cylinder: best s, volume | box: best s, volume | box / cylinder (each at its best s) | at the cylinder's best s |")
    add("| --- | --- | --- | --- | --- |")
    for radius, info in box["per_radius"].items():
        add(f"| {radius:g} | {info['cylinder_best_s_mm']:g} mm, {_f(info['cylinder_volume_cm3'])} cm^3 | "
            f"{info['box_best_s_mm']:g} mm, {_f(info['box_volume_cm3'])} cm^3 | "
            f"{_ratio_cell(info['ratio_best'], info['outcome_best'])} | "
            f"{_ratio_cell(info['ratio_at_cylinder_best_s'], info['outcome_at_cylinder_best_s'])} |")
    add("")
    if box["verdict"] == BOX_ONLY:
        add(f"The paper's finding **holds only in a degenerate sense**: {box['reason']}.")
    else:
        add(f"The paper's finding: {_said(box)}.")
    add("")

    add("## Grid artefact")
    add("")
    lay = checks["layout"]
    grid, scat = checks["grid"], checks["scattered"]
    add(f"theta = {lay['theta_deg']:g} deg, s = {lay['s_mm']:g} mm, r = {lay['radius_mm']:g} mm: the region's volume in "
        "the three 120-degree sectors centred on the fingers (a symmetric hand gives three equal sectors).")
    add("")
    add("| points | volume [cm^3] | sector volumes [cm^3] | spread (max - min) / mean |")
    add("| --- | --- | --- | --- |")
    add(f"| grid ({_f(grid['hand_spacing_mm'], 1)} mm, {grid['points']} points) | {_f(grid['volume_cm3'])} | {', '.join(_f(v) for v in grid['volumes_cm3'])} | {_pct(grid['spread'])} |")
    add(f"| scattered (Sobol, seed {scat['seed']}, {scat['points']} points) | {_f(scat['volume_cm3'])} | "
        f"{', '.join(_f(v) for v in scat['volumes_cm3'])} | {_pct(scat['spread'])} |")
    add("")
    target = 0.02
    if not scat["volume_cm3"] > 0:
        add("The region of this layout is empty on the scattered points: there are no sectors to compare, and the "
            "grid artefact **cannot be measured** here (an empty region is not a symmetric one).")
    else:
        add(f"Target for scattered points: spread below {_pct(target)}: "
            f"{'met' if scat['spread'] < target else '**not met**'}.")
    add("")

    add("## Convergence")
    add("")
    add(f"Same layout. Hand points at half the spacing ({_f(conv['hand_spacing_mm'] / 2, 2)} mm, same field): "
        f"{_f(conv['hand_half_volume_cm3'])} cm^3 against {_f(conv['volume_cm3'])} cm^3, a change of "
        f"{_pct(conv['hand_half_change'])}. From twice the spacing (finger field subsampled to "
        f"{_f(2 * conv['finger_spacing_mm'], 2)} mm, hand points at {_f(2 * conv['hand_spacing_mm'], 2)} mm: "
        f"{_f(conv['double_volume_cm3'])} cm^3) to this run's spacing: "
        f"{_change_text(conv['double_to_run_change'], conv['double_volume_cm3'])}. "
        + ("Target: at most 5%: **cannot be checked** (the region is empty at every spacing)." if _all_empty(conv)
           else f"Target: at most 5%: {'met' if _within(conv, 0.05) else '**not met**'}."))
    add("")

    add("## Infeasible positions and flagged layouts")
    add("")
    add("`positions`: hand points where the object clears the palm; `infeasible`: those where it overlaps a finger "
        "at rest (excluded from the region); `failed`: points that used a failed simulation (excluded); "
        "`finger-contact`: fingers touch each other at rest (computed anyway; superposition ignores the contact).")
    add("")
    add("| series | theta [deg] | s [mm] | radius [mm] | positions | infeasible | failed | volume, stable goal [cm^3] "
        "| volume, paper goal [cm^3] | seat | flags |")
    add("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for row in rows:
        add(f"| {row['series']} | {row['theta_deg']:g} | {row['s_mm']:g} | {row['radius_mm']:g} | {row['positions']} | "
            f"{row['infeasible']} | {row['failed']} | {_f(row['volume_stable_cm3'])} | {_f(row['volume_paper_cm3'])} | "
            f"{row['seat']} | {row['flags'] or '-'} |")
    add("")
    for series in sorted({r["series"] for r in rows}):
        touching = sorted({(r["theta_deg"], r["s_mm"]) for r in select(rows, series=series) if "finger-contact" in r["flags"]})
        add(f"Layouts of `{series}` whose fingers touch at rest: "
            f"{', '.join(f'({t:g} deg, {s:g} mm)' for t, s in touching) or 'none'}.")
    add("")

    add("## Wall time per stage")
    add("")
    add("| stage | seconds |")
    add("| --- | --- |")
    for stage, seconds in timings.items():
        add(f"| {stage} | {_f(seconds, 2)} |")
    add("")
    from handeval.study.stage import stage_sentence

    for stage in meta.get("field_stages", []):
        add(stage_sentence(stage))
        add("")
    mirror = meta.get("mirror", {})
    if mirror:
        ok = all(mirror.values())
        add(f"Mirror symmetry (y -> -y): {'used for every field' if ok else 'not used for some fields'}; each field "
            "simulated y >= 0 and a sample of mirrored points, whose statuses matched and forces agreed within 1e-3 N"
            f"{'' if ok else ' except where the full grid was then simulated'}.")
        add("")
    path.write_text("\n".join(lines) + "\n")
    return path


GOAL_TEXT = {
    "stable": "an element counts when its quasi-static path comes to a stable rest against the palm",
    "paper": "the paper's geometric disc at the palm, whose elements count as acquired by definition",
}


def _verdicts(findings: dict[str, Any]) -> dict[str, str]:
    """One line per finding: the verdict and the numbers behind it."""
    sp, ori, box = findings["spacing"], findings["orientation"], findings["box"]
    best = ", ".join(f"{_s(v['best_s_mm'])}" for v in sp["per_radius"].values())
    spacing = (f"best s = {best} mm; overall {sp['overall']['best_s_mm']:g} mm" if sp["overall"] is not None
               else "every region empty")
    ratios = ", ".join(_ratio_cell(v["ratio_best"], v["outcome_best"]) for v in box["per_radius"].values()) or "n/a"
    return {
        "1. spacings of 30-50 mm are best": f"{spacing}: {_said(sp)}",
        "2. orientation has no strong effect": f"weak for {ori['weak_count']} of {ori['radii']} radii: {_said(ori)}",
        "3. box phalanges give a much larger volume": f"box / cylinder = {ratios}: {_said(box)}",
    }


def goal_section(by_goal: dict[str, Any]) -> list[str]:
    """The findings under each goal side by side, and how many layouts have a stable seat."""
    out = ["## The goal: a stable rest against the palm, or the paper's disc", ""]
    out.append("The paper counts an element as acquired when its path reaches a disc at the palm. Nothing in that "
               "checks that the object can stay there, and the direct test (method 1) ejects objects from seats where "
               "the force along the palm points outward. The stable goal counts only paths that end at a stable rest "
               "against the palm, found from the field itself (`docs/regions.md`).")
    out.append("")
    verdicts = {goal: _verdicts(f) for goal, f in by_goal["findings"].items()}
    goals = list(verdicts)
    out.append("| finding | " + " | ".join(f"{g} goal" for g in goals) + " |")
    out.append("| --- | " + " | ".join("---" for _ in goals) + " |")
    for finding in verdicts[goals[0]]:
        out.append(f"| {finding} | " + " | ".join(verdicts[g][finding] for g in goals) + " |")
    out.append("")
    keys = dict(zip(verdicts[goals[0]], ("spacing", "orientation", "box")))
    changed = [f for f, key in keys.items() if len({verdict(by_goal["findings"][g][key]) for g in goals}) > 1]
    out.append(f"Verdicts that change with the goal: {', '.join(changed) if changed else 'none'}.")
    out.append("")
    out.append("Layouts with a stable seat (frictionless field), per series and radius:")
    out.append("")
    out.append("| series | radius [mm] | layouts with a stable seat |")
    out.append("| --- | --- | --- |")
    total_with = total = 0
    for series, per in by_goal["stable_seats"].items():
        for radius, (with_seat, of) in sorted(per.items()):
            out.append(f"| {series} | {radius:g} | {with_seat} of {of} |")
            if series == "cylinder":
                total_with, total = total_with + with_seat, total + of
    out.append("")
    if total:
        if total_with * 2 < total:
            out.append(f"**Most cylinder layouts have no stable frictionless seat** ({total - total_with} of {total}): "
                       "the object placed at the palm slides out along it, and under the stable goal their volume is 0.")
        else:
            out.append(f"{total_with} of {total} cylinder layouts have a stable frictionless seat.")
        out.append("")
    return out


def _change_text(change: float | None, before_cm3: float) -> str:
    """A relative change in words: "changes by -48.9%", or what it is when the volume it starts from is empty."""
    if change is None or math.isnan(change):
        return "grows from an empty region (no relative change)" if before_cm3 == 0 else "changes by n/a"
    return f"changes by {_pct(change)}"


def _finer_hint(resolution: str) -> str:
    """Where a finer answer comes from, after a resolution caveat."""
    if resolution == "fine":
        return ("`fine` is the finest built-in resolution: a study file (`handeval study`, `[grid]` finger_spacing and "
                "hand_spacing) goes finer.")
    return "`--resolution fine` halves the spacings."


def _all_empty(conv: dict[str, Any]) -> bool:
    """Whether the convergence check's layout has an empty region at all three spacings (no change to measure)."""
    return all(conv[k] == 0 for k in ("volume_cm3", "hand_half_volume_cm3", "double_volume_cm3"))


def _within(conv: dict[str, Any], limit: float) -> bool:
    values = [conv["hand_half_change"], conv["double_to_run_change"]]
    return all(v is not None and not math.isnan(v) and abs(v) <= limit for v in values)
