"""``handeval readings``: every named reading of the paper through the study runner, and which one agrees.

For each reading of :mod:`handeval.analysis.readings` the readings study (the
paper's Analysis II, spacing swept to 100 mm) runs through
:func:`handeval.study.runner.run_study` with one shared result store, so that
readings with the same finger (the same finger field key) simulate it once:
the store's chunks are content-addressed. Each reading is then judged under
every goal its rows carry, with the rules of :mod:`handeval.report.findings`.

Writes into the output folder:

* ``verdicts.csv``: one row per reading, goal and finding: agrees or not and
  the numbers behind the verdict;
* ``best_spacing.csv``: per reading, goal and radius, the best spacing and its
  mean volume over the orientations;
* ``readings.json``: the full findings of every reading and goal, timings;
* ``<reading>/results.csv``: each reading's results table;
* ``best/``: the reading that agrees best, as ``handeval paper`` writes it
  (its figures 7-9, results, findings and report);
* ``report.md`` and ``report.html`` (the same, with the best reading's figures, offline).

With ``confirm`` (a resolution), the readings that agree with at least one
finding (:func:`readings_to_confirm`) run again at that resolution, and
``confirmation.csv`` (written after each of them) and the report list every
verdict that flips between the two.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path
from typing import Any, Sequence

from handeval.analysis.paper_run import _jsonable
from handeval.analysis.readings import (
    READING_NAMES,
    available_goals,
    goal_rows,
    reading,
    reading_study,
    readings_resolution,
    variant_name,
    with_goal,
)
from handeval.design.errors import DesignError
from handeval.report.findings import BOX_ONLY, NEITHER, PAPER_BEST_SPACING_MM, paper_findings, verdict
from handeval.report.table import write_csv
from handeval.study.runner import StudyResult, run_study

FINDINGS = ("spacing", "orientation", "box")
FINDING_TITLES = {
    "spacing": "1. best spacing 30-50 mm",
    "orientation": "2. orientation has no strong effect",
    "box": "3. boxes give a much larger volume",
}
BEST_FOLDER = "best"


@dataclasses.dataclass
class ReadingsRun:
    """What :func:`run_readings` produced (the files are in ``out_dir``).

    Attributes
    ----------
    verdicts : list of dict
        One per (reading, goal): ``reading``, ``goal``, ``variant``, and per finding its findings data.
    results : dict of str to StudyResult
        Per reading (at the run's resolution).
    best : dict
        The verdict entry of the reading that agrees best.
    confirmation : list of dict
        Per confirmed (reading, goal, finding): both verdicts and whether it flips.
    timings : dict of str to float
        Seconds per reading (and ``confirm <reading>``, ``outputs``, ``total``).
    """

    out_dir: Path
    resolution: str
    verdicts: list[dict[str, Any]]
    results: dict[str, StudyResult]
    best: dict[str, Any]
    confirmation: list[dict[str, Any]]
    timings: dict[str, float]
    files: list[Path]


def judge(rows: Sequence[dict[str, Any]], name: str, goal: str) -> dict[str, Any]:
    """The verdicts of reading ``name`` under ``goal``: :func:`paper_findings` of its rows for that goal."""
    findings = paper_findings(goal_rows(list(rows), goal))
    agrees = sum(bool(findings[f]["agrees"]) for f in FINDINGS)
    return {"reading": name, "goal": goal, "variant": variant_name(name, goal), "findings": findings, "agrees": agrees}


def evidence(finding: str, data: dict[str, Any]) -> str:
    """The numbers behind one verdict, in words (from the findings data only)."""
    if finding == "spacing":
        per = ", ".join(f"r {r:g}: {_mm(v['best_s_mm'])}" for r, v in data["per_radius"].items())
        overall = data["overall"]["best_s_mm"] if data["overall"] else math.nan
        lo, hi = data["paper_range_mm"]
        return f"overall best s {_mm(overall)} (paper {lo:g}-{hi:g} mm); per radius (mm) {per}"
    if finding == "orientation":
        spreads = ", ".join(f"r {r:g}: {_pct(v['spread'])}" for r, v in data["per_radius"].items())
        return (f"{data['weak_count']} of {data['radii']} radii weak (spread <= {_pct(data['threshold'])}); "
                f"spread (max-min)/mean over theta at the best s: {spreads}")
    ratios = ", ".join(f"r {r:g}: {_box_outcome(v)} ({v['box_volume_cm3']:.1f} / {v['cylinder_volume_cm3']:.1f} cm^3)"
                       for r, v in data["per_radius"].items())
    text = f"box/cylinder volume at theta 120 deg, each at its best s (needs >= {data['threshold']:g}): {ratios or 'no data'}"
    return text + (f"; {data['reason']}" if data.get("verdict") == BOX_ONLY else "")


def _box_outcome(info: dict[str, Any]) -> str:
    """One radius of finding 3: its ratio, or why it has none."""
    if info["outcome_best"] == BOX_ONLY:
        return "box acquires, cylinder does not"
    if info["outcome_best"] == NEITHER:
        return "neither acquires"
    return _x(info["ratio_best"])


def _mm(value: float) -> str:
    return "none (all regions empty)" if value is None or math.isnan(value) else f"{value:g} mm"


def _pct(value: float) -> str:
    return "n/a" if value is None or math.isnan(value) else f"{100 * value:.0f}%"


def _x(value: float) -> str:
    return "n/a" if value is None or math.isnan(value) else f"{value:.2f}x"


def verdict_rows(verdicts: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """``verdicts.csv``: one row per reading, goal and finding."""
    return [
        {"reading": v["reading"], "goal": v["goal"], "finding": f, "agrees": bool(v["findings"][f]["agrees"]),
         "verdict": verdict(v["findings"][f]), "evidence": evidence(f, v["findings"][f])}
        for v in verdicts for f in FINDINGS
    ]


def best_spacing_rows(verdicts: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """``best_spacing.csv``: per reading, goal and radius, the best spacing (mean volume over theta)."""
    return [
        {"reading": v["reading"], "goal": v["goal"], "radius_mm": float(r), "best_s_mm": float(d["best_s_mm"]),
         "best_mean_volume_cm3": float(d["best_mean_volume_cm3"])}
        for v in verdicts for r, d in v["findings"]["spacing"]["per_radius"].items()
    ]


def best_variant(verdicts: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The verdict entry with the most agreeing findings (the first such, in the readings' order).

    Finding 3 at a radius where only the box acquires has no ratio and does not agree
    (:func:`handeval.report.findings.box_ratio`), so it adds nothing here.
    """
    return max(verdicts, key=lambda v: v["agrees"])


def readings_to_confirm(verdicts: Sequence[dict[str, Any]]) -> list[str]:
    """The readings that agree with at least one finding under any goal, in the verdicts' order.

    These are the verdicts a reader would take as reproduced, so these are confirmed at a finer resolution
    (``--confirm``; ``--only`` runs fewer).
    """
    out: list[str] = []
    for v in verdicts:
        if any(v["findings"][f]["agrees"] for f in FINDINGS) and v["reading"] not in out:
            out.append(v["reading"])
    return out


def confirmation_rows(verdicts: Sequence[dict[str, Any]], fine: StudyResult, name: str, resolution: str,
                      confirm: str) -> list[dict[str, Any]]:
    """Per goal and finding of reading ``name``: its verdict at ``resolution`` (``verdicts``) and at ``confirm``
    (the rows of ``fine``), whether it flips, and the numbers at ``confirm``."""
    rows = []
    for v in (v for v in verdicts if v["reading"] == name):
        again = judge(fine.rows, name, v["goal"])
        for f in FINDINGS:
            before, after = verdict(v["findings"][f]), verdict(again["findings"][f])
            rows.append({"reading": name, "goal": v["goal"], "finding": f, resolution: before, confirm: after,
                         "flips": before != after, "evidence_" + resolution: evidence(f, v["findings"][f]),
                         "evidence_" + confirm: evidence(f, again["findings"][f])})
    return rows


def run_reading(name: str, resolution: str, *, executor: Any = None, store: Any = None, progress: Any = None) -> StudyResult:
    """One reading's study at ``resolution`` through the study runner."""
    study, res = reading_study(name, resolution)
    if progress is not None:
        progress.log(f"reading {name} ({resolution})")
    return run_study(study, executor=executor, store=store, progress=progress, tendon_levels=res.tendon_levels)


def run_readings(
    out_dir: str | Path,
    *,
    resolution: str = "quick",
    names: Sequence[str] | None = None,
    confirm: str | None = None,
    executor: Any = None,
    store: Any = None,
    progress: Any = None,
) -> ReadingsRun:
    """Run every reading (or ``names``) at ``resolution`` and write the outputs into ``out_dir``."""
    readings_resolution(resolution)  # a bad resolution is an error before any work
    if confirm is not None:
        readings_resolution(confirm)
        if confirm == resolution:
            raise DesignError("--confirm", confirm, f"a resolution other than --resolution ({resolution})")
    names = list(READING_NAMES if names is None else names)
    for name in names:
        reading(name)
    if not names:
        raise DesignError("--only", names, "at least one reading")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    goals = available_goals()
    timings: dict[str, float] = {}
    results: dict[str, StudyResult] = {}
    verdicts: list[dict[str, Any]] = []
    for name in names:
        start = time.perf_counter()
        results[name] = run_reading(name, resolution, executor=executor, store=store, progress=progress)
        timings[name] = time.perf_counter() - start
        verdicts += [judge(results[name].rows, name, goal) for goal in goals]

    confirmation: list[dict[str, Any]] = []
    if confirm is not None:
        for name in readings_to_confirm(verdicts):
            start = time.perf_counter()
            fine = run_reading(name, confirm, executor=executor, store=store, progress=progress)
            timings[f"confirm {name}"] = time.perf_counter() - start
            confirmation += confirmation_rows(verdicts, fine, name, resolution, confirm)
            # written after each reading, so that a long run stopped part way keeps what it confirmed
            write_csv(confirmation, out / "confirmation.csv")

    start = time.perf_counter()
    best = best_variant(verdicts)
    files = write_readings_outputs(out, resolution, confirm, results, verdicts, best, confirmation, timings)
    timings["outputs"] = time.perf_counter() - start
    timings["total"] = time.perf_counter() - started
    (out / "readings.json").write_text(json.dumps(_jsonable(
        {"resolution": resolution, "confirm": confirm, "goals": list(goals), "verdicts": verdicts,
         "best": best["variant"], "confirmation": confirmation, "timings_s": timings}), indent=1, sort_keys=True))
    files.append(out / "readings.json")
    # the report's timings table shows the total too
    from handeval.report.readings_report import write_readings_report

    files.append(write_readings_report(out / "report.md", _report_data(resolution, confirm, goals, verdicts, best,
                                                                       confirmation, timings, results)))
    files.append(write_html(out, files))
    return ReadingsRun(out, resolution, verdicts, results, best, confirmation, timings, files)


def write_readings_outputs(out: Path, resolution: str, confirm: str | None, results: dict[str, StudyResult],
                           verdicts: list[dict[str, Any]], best: dict[str, Any], confirmation: list[dict[str, Any]],
                           timings: dict[str, float]) -> list[Path]:
    """The tables, each reading's results and the best reading's figures (see the module docstring)."""
    from handeval.analysis.paper_run import write_paper_outputs

    files = [write_csv(verdict_rows(verdicts), out / "verdicts.csv"),
             write_csv(best_spacing_rows(verdicts), out / "best_spacing.csv")]
    if confirmation:
        files.append(write_csv(confirmation, out / "confirmation.csv"))
    for name, result in results.items():
        folder = out / name
        folder.mkdir(exist_ok=True)
        files.append(write_csv(result.rows, folder / "results.csv"))
    result = results[best["reading"]]
    chosen = dataclasses.replace(result, rows=goal_rows(result.rows, best["goal"]),
                                 study=with_goal(result.study, best["goal"]))
    paper = write_paper_outputs(out / BEST_FOLDER, chosen, resolution, reading=best["variant"])
    files += paper.files
    return files


def write_html(out: Path, files: Sequence[Path]) -> Path:
    """``report.html``: ``report.md`` and the best reading's PNG figures, one offline page (:mod:`handeval.report.html`)."""
    from handeval.report.html import ReportFigure, write_html_report

    figures = [ReportFigure(f, f"{f.relative_to(out)}: a figure of the reading that agrees best")
               for f in files if f.suffix == ".png"]
    return write_html_report(out, title="Readings of the paper: which one reproduces its findings",
                             markdown=(out / "report.md").read_text(), figures=figures)


def _report_data(resolution: str, confirm: str | None, goals: Sequence[str], verdicts: list[dict[str, Any]],
                 best: dict[str, Any], confirmation: list[dict[str, Any]], timings: dict[str, float],
                 results: dict[str, StudyResult]) -> dict[str, Any]:
    res = readings_resolution(resolution)
    any_result = next(iter(results.values()))
    return {
        "resolution": resolution,
        "confirm": confirm,
        "goals": list(goals),
        "readings": [reading(name) for name in results],
        "verdicts": [{**v, "evidence": {f: evidence(f, v["findings"][f]) for f in FINDINGS}} for v in verdicts],
        "best": best,
        "best_folder": BEST_FOLDER,
        "to_confirm": readings_to_confirm(verdicts),
        "confirmation": confirmation,
        "timings": timings,
        "settings": {
            "finger_spacing_mm": res.finger_spacing * 1e3,
            "hand_spacing_mm": res.hand_spacing * 1e3,
            "tendon_levels": res.tendon_levels,
            "spacings_mm": [s * 1e3 for s in res.spacings],
            "thetas_deg": [math.degrees(t) for t in res.thetas],
            "hand_points": {name: len(r.hand_points) for name, r in results.items()},
            "fields": {name: len(r.fields) for name, r in results.items()},
            "layouts": {name: len(r.rows) for name, r in results.items()},
            "field_stages": {name: r.stage_summaries for name, r in results.items()},
            "paper_range_mm": list(PAPER_BEST_SPACING_MM),
        },
        "finding_titles": FINDING_TITLES,
        "findings": FINDINGS,
        "example_study": any_result.study.name,
    }


__all__ = ["run_readings", "ReadingsRun", "judge", "evidence", "verdict_rows", "best_spacing_rows", "best_variant"]
