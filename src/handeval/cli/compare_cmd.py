"""``handeval compare``: cross-validate method 3 against methods 1 and 2 on one design."""

from __future__ import annotations

from pathlib import Path

import typer

from handeval.cli.app import app, output_path, quantity_option
from handeval.design import load_design
from handeval.design.errors import DesignError


@app.command("compare")
def compare_command(
    design_file: Path = typer.Argument(..., help="Hand design TOML file."),
    radius: str = typer.Option(..., "--radius", help="Sphere radius, e.g. 40mm."),
    output: Path = typer.Option(Path("compare"), "-o", "--output", help="Folder for report.md, figures and data."),
    resolution: str = typer.Option("quick", "--resolution", help="test (CI, seconds), quick (minutes) or full."),
    friction: float = typer.Option(0.5, "--friction", help="Coulomb coefficient of the second case (the first is frictionless)."),
    medium: str = typer.Option("water", "--medium", help="Methods 1 and 2: water, water-gravity, air, air-no-gravity."),
    goal: str = typer.Option("stable", "--goal", help="Method 3's goal: stable (default) or paper (the paper's disc)."),
) -> None:
    """Compare methods 1, 2 and 3 on DESIGN_FILE and write a report (report.md, PNG figures, report.html) to -o."""
    from handeval.methods.compare import compare_methods, resolve_resolution
    from handeval.methods.compare_report import regions_figure, write_report
    from handeval.report.html import ReportFigure, write_html_report
    from handeval.methods.medium import resolve_medium

    design = load_design(design_file)
    object_radius = quantity_option(radius, "length", "--radius")
    if not object_radius > 0:
        raise DesignError("--radius", radius, "a positive radius, e.g. 40mm")
    res = resolve_resolution(resolution)
    resolve_medium(medium)
    if goal not in ("stable", "paper"):
        raise DesignError("--goal", goal, "stable or paper")
    comparison = compare_methods(
        design, object_radius=object_radius, resolution=res, friction=friction, medium=medium, goal=goal,
        progress=lambda line: typer.echo(line, err=True),
    )  # fmt: skip
    folder = output_path(output, folder=True)
    path = write_report(comparison, folder)
    page = write_html_report(folder, title=f"Cross-validation of method 3: {design.name}", markdown=path.read_text(),
                             figures=[ReportFigure(regions_figure(comparison), "Element centroids by the method that "
                                                   "acquires them, in 3-D (the x-z projection is regions.png).")])  # fmt: skip
    typer.echo(f"wrote {path}, {page}")
