"""The report of ``handeval planar``: ``report.md`` and ``report.html`` (Fig. 5 interactive), from the summary.

Every number is formatted from :meth:`PlanarAnalysis.summary` (the same
numbers as ``planar_summary.json``), never typed.
"""

from __future__ import annotations

from pathlib import Path
from collections.abc import Sequence

from handeval.analysis.planar import PlanarAnalysis


def planar_markdown(summary: dict, data_files: Sequence[Path]) -> str:
    """The report text of one planar analysis; ``summary``: :meth:`PlanarAnalysis.summary`."""
    radius_mm = summary["object_radius_m"] * 1e3
    statuses = ", ".join(f"{name} {count}" for name, count in summary["status_counts"].items() if count) or "none"
    lines = [
        f"# Analysis I: planar coupled hand `{summary['design']}`, disc r = {radius_mm:g} mm",
        "",
        (f"{summary['n_points']} object positions in the hand's (x, z) plane, actuator force "
         f"{summary['actuator_force_N']:g} N at the last level."),
        "",
        "## Acquisition region",
        "",
        "| quantity | value |",
        "| --- | --- |",
        f"| triangles leading to the palm | {summary['count']} of {summary['n_elements']} |",
        f"| area [cm^2] | {summary['area_m2'] * 1e4:.4g} |",
        f"| goal at the palm [cm^2] | {summary['goal_area_m2'] * 1e4:.4g} ({summary['goal_count']} triangles) |",
        f"| triangles left out (object overlaps the hand or a failed point) | {summary['n_excluded']} |",
        f"| points at the tendon's travel limit | {summary['travel_limit_points']} |",
        "",
        f"Point statuses at the last level: {statuses}.",
        "",
        "![Fig. 5](planar_fig5.png)",
        "",
        "Data: " + ", ".join(f"`{Path(p).name}`" for p in data_files) + ".",
    ]
    return "\n".join(lines) + "\n"


def write_planar_report(analysis: PlanarAnalysis, folder: Path, data_files: Sequence[Path]) -> list[Path]:
    """Write ``report.md`` and ``report.html`` (with the interactive Fig. 5) into ``folder``; returns both paths.

    ``folder`` must already hold ``planar_fig5.png`` (:func:`handeval.analysis.planar_plot.fig5_png`).
    """
    from handeval.analysis.planar_plot import fig5_figure
    from handeval.report.html import ReportFigure, write_html_report

    folder = Path(folder)
    summary = analysis.summary()
    text = planar_markdown(summary, data_files)
    report = folder / "report.md"
    report.write_text(text)
    page = write_html_report(folder, title=f"Analysis I: {summary['design']}", markdown=text,
                             figures=[ReportFigure(fig5_figure(analysis), "Fig. 5, interactive: |F| and direction of "
                                                   "each triangle on hover; zoom and pan.", height_px=700)])  # fmt: skip
    return [report, page]
