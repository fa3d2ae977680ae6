"""``handeval planar``: Analysis I, the planar coupled two-finger hand (paper Figs. 4 and 5)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from handeval.cli.app import app, output_path, quantity_option
from handeval.design import load_design
from handeval.design.errors import DesignError


@app.command("planar")
def planar_command(
    design_file: Path = typer.Argument(..., help="Planar coupled hand design (two fingers at 0 and 180 deg, coupled)."),
    output: Path = typer.Option(Path("planar"), "-o", "--output", help="Folder for the figure, the view and the data."),
    resolution: str = typer.Option(
        "coarse", "--resolution", help="Grid: test (20 mm, 2 levels), coarse (10 mm, 3 levels) or paper (5 mm, 4 levels)."
    ),
    radius: Optional[str] = typer.Option(None, "--radius", help="Disc radius, e.g. 30mm (default: the design's first object_radii)."),
    spacing: Optional[str] = typer.Option(None, "--spacing", help="Grid spacing instead of the resolution's, e.g. 7.5mm."),
    levels: Optional[int] = typer.Option(None, "--levels", help="Actuator-force levels instead of the resolution's."),
    threads: int = typer.Option(1, "--threads", help="Simulation threads (0: every CPU)."),
    goal: str = typer.Option("stable", "--goal", help="stable (default: a stable rest against the palm) or paper (the paper's goal)."),
) -> None:
    """Force field on a disc, acquisition region, its area, a Fig. 5 PNG, an HTML view, report.md and report.html
    (one offline page) and the data (netCDF, CSV)."""
    from handeval.analysis.planar import RESOLUTIONS, planar_analysis, save_planar
    from handeval.analysis.planar_plot import fig5_html, fig5_png
    from handeval.analysis.planar_report import write_planar_report
    from handeval.analysis.planar_settle import CoupledSettings

    if resolution not in RESOLUTIONS:
        raise DesignError("--resolution", resolution, f"one of {', '.join(RESOLUTIONS)}")
    if threads < 0:
        raise DesignError("--threads", threads, "0 (every CPU) or a positive thread count")
    if levels is not None and levels < 1:
        raise DesignError("--levels", levels, "at least one level")
    if goal not in ("stable", "paper"):
        raise DesignError("--goal", goal, "stable or paper")
    grid, default_levels = RESOLUTIONS[resolution]
    if spacing is not None:
        grid = quantity_option(spacing, "length", "--spacing")
        if not grid > 0:
            raise DesignError("--spacing", spacing, "a positive length")
    object_radius = None if radius is None else quantity_option(radius, "length", "--radius")
    if object_radius is not None and not object_radius > 0:
        raise DesignError("--radius", radius, "a positive length")
    design = load_design(design_file)
    settings = CoupledSettings(levels=levels or default_levels, nthread=threads)
    analysis = planar_analysis(design, object_radius=object_radius, spacing=grid, settings=settings, goal=goal)
    folder = output_path(output, folder=True)
    paths = save_planar(analysis, folder)
    png = fig5_png(analysis, folder / "planar_fig5.png")
    html = fig5_html(analysis, folder / "planar_fig5.html")
    reports = write_planar_report(analysis, folder, list(paths.values()))
    summary = analysis.summary()
    typer.echo(
        f"acquisition region: {summary['count']} of {summary['n_elements']} triangles, "
        f"area {summary['area_m2'] * 1e4:.4g} cm^2 under the {summary['goal']} goal (goal {summary['goal_area_m2'] * 1e4:.4g} cm^2; "
        f"{summary['area_stable_m2'] * 1e4:.4g} cm^2 stable, {summary['area_paper_m2'] * 1e4:.4g} cm^2 paper; {summary['seat']}); "
        f"{summary['travel_limit_points']} points at the travel limit; "
        + ", ".join(f"{count} {name}" for name, count in summary["status_counts"].items() if count)
    )
    for path in (*reports, png, html, *paths.values()):
        typer.echo(f"wrote {path}")
