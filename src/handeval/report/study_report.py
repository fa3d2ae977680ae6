"""Outputs of a general study (``handeval study``): the results table, a figure and a Markdown report."""

from __future__ import annotations

import math
import platform
import time
from pathlib import Path
from typing import Any

from handeval.report.table import write_csv


def write_study_outputs(out_dir: str | Path, result: Any) -> list[Path]:
    """Write ``results.csv``, ``volume_by_parameter.png``, ``report.md`` and ``report.html`` (the report and its
    figure in one offline page) of a :class:`StudyResult`."""
    from handeval.report.figures import parameter_curves
    from handeval.report.html import ReportFigure, write_html_report

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = result.rows
    files = [write_csv(rows, out / "results.csv")]
    columns = []
    for parameter in result.study.parameters:
        column = {"layout.theta": "theta_deg", "layout.spacing": "s_mm"}.get(parameter.path, parameter.column)
        columns.append(column)
    start = time.perf_counter()
    files += parameter_curves(out, rows, columns)
    timings = dict(result.timings)
    timings["figures"] = time.perf_counter() - start

    lines = [f"# Study `{result.study.name}`", ""]
    grid = result.study.grid
    lines.append(
        f"{len(result.fields)} finger fields (finger grid {grid.finger_spacing * 1e3:g} mm), {len(rows)} layout-radius "
        f"combinations on {len(result.hand_points)} hand points ({grid.hand_points}, {grid.hand_spacing * 1e3:g} mm; "
        f"{result.triangulation.n_elements} elements, triangulated once). Run on {platform.node()}, {time.strftime('%Y-%m-%d')}."
    )
    lines += ["", "## Results", ""]
    keys = [k for k in rows[0] if k not in ("goal_count", "excluded_elements")] if rows else []
    lines.append("| " + " | ".join(keys) + " |")
    lines.append("| " + " | ".join("---" for _ in keys) + " |")
    for row in rows:
        lines.append("| " + " | ".join(_cell(row[k]) for k in keys) + " |")
    lines += ["", "## Wall time per stage", "", "| stage | seconds |", "| --- | --- |"]
    lines += [f"| {name} | {seconds:.2f} |" for name, seconds in timings.items()]
    from handeval.study.stage import stage_sentence

    for stage in result.stage_summaries:
        lines += ["", stage_sentence(stage)]
    flagged = [r for r in rows if r["flags"]]
    lines += ["", f"Flagged rows: {len(flagged)} of {len(rows)} (finger-contact: fingers touch at rest; "
              "failed-points / outside-points: hand points excluded because a simulation failed or lay off the field)."]
    report = out / "report.md"
    report.write_text("\n".join(lines) + "\n")
    files.append(report)
    files.append(write_html_report(out, title=f"Study {result.study.name}", markdown=report.read_text(),
                                   figures=[ReportFigure(p, "Acquisition volume against each varied parameter.")
                                            for p in files if p.suffix == ".png"]))  # fmt: skip
    return files


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return "-" if math.isnan(value) else f"{value:.4g}"
    return str(value) if value != "" else "-"
