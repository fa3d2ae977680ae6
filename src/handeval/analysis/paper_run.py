"""``handeval paper``: Analysis II end to end, into one output folder.

Writes ``results.csv`` (one row per layout and radius), ``findings.json``,
``report.md``, the figures ``fig7_force_fields.png``, ``fig8_regions.png``,
``fig9_volume_curves.png``, and ``report.html``: the report with every
figure, Figs. 7 and 8 interactive (offline: ``plotly.min.js`` beside it).

Besides the sweep, the report's checks use the same fields:

* grid artefact: for theta = 120 deg, r = 40 mm and the best spacing, the
  region's volume in the three 120-degree sectors centred on the fingers, on
  a hand grid of half the run's spacing and on as many scattered (scrambled
  Sobol) points;
* convergence: the same layout's volume when the hand point spacing halves
  (same field), and from twice the spacing (finger field subsampled to every
  other node, hand grid at twice the spacing) to the run's spacing.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from handeval.analysis.paper import FIG7_RADIUS_MM, FIG8_RADIUS_MM, REFERENCE_SPACING_MM, REFERENCE_THETA_DEG, paper_study
from handeval.design.errors import DesignError
from handeval.design.layout import finger_transforms
from handeval.report.findings import findings_by_goal, paper_findings
from handeval.report.table import select, write_csv
from handeval.study.runner import (
    LayoutContext,
    LayoutJob,
    StudyResult,
    finger_grid_axes,
    hand_point_set,
    quantized,
    run_study,
    superpose_and_region,
)
from handeval.study.sweep import paper_layout_of

ARTEFACT_SEED = 0
# Sector boundaries at -60, 60, 180 deg: each 120-degree sector holds one finger (at 0, 120, -120 deg).
SECTOR_START_RAD = -math.pi / 3


@dataclasses.dataclass
class PaperRun:
    """What :func:`run_paper` produced (the files are in ``out_dir``)."""

    out_dir: Path
    result: StudyResult
    findings: dict[str, Any]
    checks: dict[str, Any]
    timings: dict[str, float]
    files: list[Path]


def case_index(result: StudyResult, series: str, theta_deg: float, s_mm: float) -> int:
    """The index of the case of ``series`` with the paper layout (theta, s)."""
    for i, case in enumerate(result.cases):
        layout = paper_layout_of(case.design)
        if case.series == series and layout is not None:
            if math.isclose(math.degrees(layout[0]), theta_deg, abs_tol=1e-6) and math.isclose(layout[1] * 1e3, s_mm, abs_tol=1e-6):
                return i
    raise DesignError("layout", f"{series}, theta {theta_deg:g} deg, s {s_mm:g} mm", "a layout of the study")


def nearest(values: list[float], wanted: float) -> float:
    return min(values, key=lambda v: abs(v - wanted))


def region_on_points(result: StudyResult, index: int, radius: float, points: np.ndarray, field: Any = None) -> tuple[Any, Any]:
    """Superposition and region of case ``index`` at ``radius`` on other hand points (own triangulation)."""
    from handeval.region import Triangulation

    key = result.field_keys[(index, radius)]
    fields = {key: result.fields[key] if field is None else field}
    context = LayoutContext.build(points, Triangulation(points), fields, result.study.grid.level, result.study.grid.goal)
    return superpose_and_region(context, LayoutJob(index, result.cases[index].design, key, radius))


def subsample_field(field: Any, design: Any, radius: float, spacing: float, z_anchor: float) -> Any:
    """The nodes of ``field`` on the grid of twice its spacing (the same anchors): a coarser field, no new simulation."""
    axes = finger_grid_axes(design, radius, 2.0 * spacing, z_anchor=z_anchor, mirror=False)
    pts = quantized(field["points"].values)
    keep = np.ones(len(pts), dtype=bool)
    for k, axis in enumerate(axes):
        keep &= np.isin(pts[:, k], axis)
    return field.isel(point=np.flatnonzero(keep))


def sector_spread(region: Any) -> dict[str, Any]:
    from handeval.region.sectors import sector_volumes

    sectors = sector_volumes(region, 3, start_angle=SECTOR_START_RAD)
    return {"volumes_cm3": [float(v) * 1e6 for v in sectors.volumes], "spread": float(sectors.spread),
            "volume_cm3": region.volume * 1e6}


def run_checks(result: StudyResult, findings: dict[str, Any]) -> dict[str, Any]:
    """Grid artefact and convergence for theta = 120 deg, r = 40 mm (or the nearest), at the best spacing."""
    rows = result.rows
    radii = sorted({r["radius_mm"] for r in select(rows, series="cylinder")})
    radius_mm = nearest(radii, FIG8_RADIUS_MM)
    radius = radius_mm * 1e-3
    thetas = sorted({r["theta_deg"] for r in select(rows, series="cylinder")})
    theta = nearest(thetas, REFERENCE_THETA_DEG)
    candidates = sorted(select(rows, series="cylinder", radius_mm=radius_mm, theta_deg=theta), key=lambda r: r["s_mm"])
    s_mm = max(candidates, key=lambda r: r["volume_cm3"])["s_mm"]  # the first largest (the smallest s on ties)
    index = case_index(result, "cylinder", theta, s_mm)
    study = result.study
    grid = study.grid
    checks: dict[str, Any] = {"layout": {"theta_deg": theta, "s_mm": s_mm, "radius_mm": radius_mm}}

    _, grid_region = result.layout(index, radius)
    base = grid_region.volume
    # The artefact is measured on the finer hand points (half the spacing), where a sector holds
    # enough elements: the grid there and as many scattered points, on the same field.
    fine_grid = grid.replace(hand_spacing=grid.hand_spacing / 2)
    half = hand_point_set(dataclasses.replace(study, grid=fine_grid))
    _, half_region = region_on_points(result, index, radius, half)
    checks["grid"] = sector_spread(half_region)
    checks["grid"]["points"] = int(len(half))
    checks["grid"]["hand_spacing_mm"] = fine_grid.hand_spacing * 1e3
    scattered = hand_point_set(dataclasses.replace(study, grid=fine_grid.replace(hand_points="scattered", seed=ARTEFACT_SEED)))
    _, scattered_region = region_on_points(result, index, radius, scattered)
    checks["scattered"] = sector_spread(scattered_region)
    checks["scattered"]["points"] = int(len(scattered))
    checks["scattered"]["seed"] = ARTEFACT_SEED

    double = hand_point_set(dataclasses.replace(study, grid=grid.replace(hand_spacing=grid.hand_spacing * 2)))
    key = result.field_keys[(index, radius)]
    coarse_field = subsample_field(result.fields[key], result.cases[index].design, radius, grid.finger_spacing,
                                   min(study.radii))
    from scipy.spatial import QhullError

    try:
        coarse_volume = region_on_points(result, index, radius, double, field=coarse_field)[1].volume
    except QhullError:  # the subsampled finger grid is flat (too few nodes at a coarse resolution): no check
        coarse_volume = math.nan

    def change(new: float, old: float) -> float:
        return float((new - old) / old) if old > 0 else math.nan

    checks["convergence"] = {
        "hand_spacing_mm": grid.hand_spacing * 1e3,
        "finger_spacing_mm": grid.finger_spacing * 1e3,
        "volume_cm3": base * 1e6,
        "hand_half_volume_cm3": half_region.volume * 1e6,
        "hand_half_change": change(half_region.volume, base),
        "double_volume_cm3": coarse_volume * 1e6,
        "double_to_run_change": change(base, coarse_volume),
    }
    return checks


def figure_panels(result: StudyResult, findings: dict[str, Any]) -> dict[str, Any]:
    """The inputs of Figs. 7 and 8, from the study's fields."""
    from handeval.design.layout import RigidTransform
    from handeval.region.superpose import field_arrays
    from handeval.report.figures import finger_rest_parts, quiver_panel

    rows = result.rows
    radii = sorted({r["radius_mm"] for r in select(rows, series="cylinder")})
    thetas = sorted({r["theta_deg"] for r in select(rows, series="cylinder")})
    spacings = sorted({r["s_mm"] for r in select(rows, series="cylinder")})
    theta_ref = nearest(thetas, REFERENCE_THETA_DEG)

    r7 = nearest(radii, FIG7_RADIUS_MM)
    s7 = nearest(spacings, REFERENCE_SPACING_MM)
    i7 = case_index(result, "cylinder", theta_ref, s7)
    design7 = result.cases[i7].design
    arrays = field_arrays(result.fields[result.field_keys[(i7, r7 * 1e-3)]], result.study.grid.level)
    usable = ~(arrays["infeasible"] | arrays["failed"])
    finger_panel = quiver_panel(arrays["points"], arrays["force"], usable)
    sup, _ = result.layout(i7, r7 * 1e-3)
    hand_panel = quiver_panel(sup.points, sup.force, sup.valid)
    identity = RigidTransform(np.eye(3), np.zeros(3))
    fig7 = [
        (f"(a) one finger, r = {r7:g} mm (finger frame)", finger_panel, finger_rest_parts(design7, [identity])),
        (f"(b) hand, theta = {theta_ref:g} deg, s = {s7:g} mm, r = {r7:g} mm", hand_panel,
         finger_rest_parts(design7, finger_transforms(design7))),
    ]

    r8 = nearest(radii, FIG8_RADIUS_MM)
    s8 = findings["spacing"]["per_radius"][r8]["best_s_mm"]
    if math.isnan(s8):  # every region of this radius is empty: show the reference spacing
        s8 = nearest(spacings, REFERENCE_SPACING_MM)
    fig8 = []
    for letter, theta in zip("abcd", thetas):
        i = case_index(result, "cylinder", theta, s8)
        _, region = result.layout(i, r8 * 1e-3)
        design = result.cases[i].design
        fig8.append((f"({letter}) cylinders, theta = {theta:g} deg: {region.volume * 1e6:.1f} cm^3, {region.count} elements",
                     region, finger_rest_parts(design, finger_transforms(design))))
    box_rows = select(rows, series="box", radius_mm=r8)
    if box_rows:
        i = case_index(result, "box", theta_ref, nearest(sorted({r["s_mm"] for r in box_rows}), s8))
        _, region = result.layout(i, r8 * 1e-3)
        design = result.cases[i].design
        fig8.append((f"(e) boxes, theta = {theta_ref:g} deg: {region.volume * 1e6:.1f} cm^3, {region.count} elements",
                     region, finger_rest_parts(design, finger_transforms(design))))
    return {"fig7": fig7, "fig8": fig8, "fig8_s_mm": s8, "fig8_radius_mm": r8, "fig7_radius_mm": r7}


def run_paper(
    out_dir: str | Path,
    *,
    resolution: str = "quick",
    goal: str = "stable",
    executor: Any = None,
    store: Any = None,
    progress: Any = None,
    design: Any = None,
    design_source: str | None = None,
    whole_hand: str | None = None,
) -> PaperRun:
    """Run Analysis II at ``resolution`` under ``goal`` ("stable" or "paper") and write every output into ``out_dir``.

    ``design`` (a HandDesign with the paper's layout; ``design_source``: the file it came from, for the report)
    replaces the Table III hand (:func:`handeval.analysis.paper.paper_study`). ``whole_hand`` ("best", "flagged",
    "off"; default: the resolution's) is the superposition check's ``[grid] whole_hand``.
    """
    study, res = paper_study(resolution, goal, design, whole_hand)
    started = time.perf_counter()
    result = run_study(study, executor=executor, store=store, progress=progress, tendon_levels=res.tendon_levels)
    note = None
    if design is not None:
        where = f" (`{design_source}`)" if design_source else ""
        note = (f"**Design**: `{design.name}`{where} replaces the Table III hand: the series `cylinder` is this design "
                "at the paper's layouts, `box` its finger with the paper's 60 x 10 mm boxes.")
    return write_paper_outputs(out_dir, result, resolution, started=started, note=note)


def insert_note(report: Path, note: str) -> None:
    """Put ``note`` (one markdown paragraph) under the report's title."""
    lines = report.read_text().split("\n")
    lines[1:1] = ["", note]
    report.write_text("\n".join(lines))


def write_paper_outputs(out_dir: str | Path, result: StudyResult, resolution: str, *, started: float | None = None,
                        reading: str = "as-written", note: str | None = None) -> PaperRun:
    """Checks, figures and report of a finished paper study, written into ``out_dir``.

    ``reading`` names the reading of the paper the study is (:mod:`handeval.analysis.readings`); the report says it.
    ``note`` (markdown) goes under the report's title.
    """
    from handeval.analysis.paper import RESOLUTIONS
    from handeval.report.figures import fig7, fig7_figure, fig8, fig8_figure, fig9
    from handeval.report.html import ReportFigure, write_html_report
    from handeval.report.paper_report import write_paper_report

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res = RESOLUTIONS[resolution]
    study = result.study
    started = time.perf_counter() - sum(result.timings.values()) if started is None else started
    timings = dict(result.timings)
    files = [write_csv(result.rows, out / "results.csv")]
    findings = paper_findings(result.rows)
    by_goal = findings_by_goal(result.rows)

    start = time.perf_counter()
    checks = run_checks(result, findings)
    timings["checks"] = time.perf_counter() - start

    start = time.perf_counter()
    panels = figure_panels(result, findings)
    interactive7 = fig7_figure(panels["fig7"], study.grid.hand_spacing * 1e3)
    interactive8 = fig8_figure(panels["fig8"])
    files += fig7(out, panels["fig7"], study.grid.hand_spacing * 1e3)
    files += fig8(out, panels["fig8"])
    files += fig9(out, result.rows, {r: v["best_s_mm"] for r, v in findings["spacing"]["per_radius"].items()})
    timings["figures"] = time.perf_counter() - start

    start = time.perf_counter()
    meta = {
        "resolution": resolution,
        "resolution_settings": {
            "finger_spacing_mm": res.finger_spacing * 1e3,
            "hand_spacing_mm": res.hand_spacing * 1e3,
            "tendon_levels": res.tendon_levels,
            "hand_points": len(result.hand_points),
            "elements": int(result.triangulation.n_elements),
            "fields": len(result.fields),
            "field_points": {field_label(k): int(v.sizes["point"]) for k, v in result.fields.items()},
            "layouts": len(result.rows),
        },
        "mirror": {field_label(k): v for k, v in result.mirror_checked.items()},
        "field_stages": result.stage_summaries,
        "counters": result.counters,
        "fig8_s_mm": panels["fig8_s_mm"],
        "fig8_radius_mm": panels["fig8_radius_mm"],
        "fig7_radius_mm": panels["fig7_radius_mm"],
        "reading": reading,
    }
    timings["report"] = 0.0
    timings["total"] = time.perf_counter() - started
    meta["goal"] = study.grid.goal
    document = {"findings": findings, "findings_by_goal": by_goal, "checks": checks, "timings_s": timings,
                "meta": _jsonable(meta), "superposition_check": superposition_check(result)}
    (out / "findings.json").write_text(json.dumps(_jsonable(document), indent=1, sort_keys=True))
    files.append(out / "findings.json")
    report = write_paper_report(out / "report.md", result.rows, findings, checks, timings, meta, by_goal)
    files.append(report)
    append_superposition_check(report, document["superposition_check"])
    if note:
        insert_note(report, note)
    files.append(write_html_report(out, title="Analysis II: finger layout and acquisition volume", markdown=report.read_text(),
                                   figures=[
                                       ReportFigure(interactive7, f"Fig. 7: force fields at r = {panels['fig7_radius_mm']:g} mm "
                                                    "(cones: direction and |F|; drag to turn)."),
                                       ReportFigure(interactive8, f"Fig. 8: acquisition regions at r = {panels['fig8_radius_mm']:g} mm, "
                                                    f"s = {panels['fig8_s_mm']:g} mm (boundary surfaces; fingers at rest)."),
                                       ReportFigure(out / "fig9_volume_curves.png", "Fig. 9: volume against orientation and spacing."),
                                   ]))  # fmt: skip
    timings["report"] = time.perf_counter() - start
    return PaperRun(out, result, findings, checks, timings, files)


def superposition_check(result: StudyResult) -> dict[str, Any]:
    """The whole-hand checks of the study (:mod:`handeval.study.whole_hand`) and whether they change a finding."""
    from handeval.study.whole_hand import verdicts_changed

    verdicts = verdicts_changed(result.rows, result.whole_hand, paper_findings) if result.whole_hand else None
    return {"layouts": result.whole_hand, "verdicts": verdicts, "mode": result.study.grid.whole_hand}


def append_superposition_check(report: Path, check: dict[str, Any]) -> None:
    """Append the section "Superposition against the whole hand" to a written report."""
    from handeval.study.whole_hand import check_lines

    lines = check_lines(check["layouts"], check["verdicts"], check["mode"])
    if lines:
        intro = ("The best layout of each series and radius, computed again with the whole-hand field on the same "
                 "hand points (fingers settled alone and added, the hand simulated whole where fingers meet); "
                 "force errors relative, volumes under the study's goal.")
        with report.open("a") as handle:
            handle.write("\n".join(["", "## Superposition against the whole hand", "", intro, "", *lines]) + "\n")


def field_label(key: str) -> str:
    """A short name of a field key: phalanx shape and object radius."""
    from handeval.design.toml_format import design_from_toml

    design = design_from_toml(key)
    radius = float(key.rstrip().splitlines()[-1].split("=")[1].split()[0])
    shapes = "+".join(sorted({p.shape for p in design.finger.phalanges}))
    return f"{shapes}, r = {radius * 1e3:g} mm"


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {(f"{k:g}" if isinstance(k, float) else str(k)): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return None if math.isnan(float(value)) else float(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    return value
