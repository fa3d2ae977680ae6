"""``handeval compare``: cross-validate method 3 against methods 1 and 2 on one design."""

from __future__ import annotations

from pathlib import Path

import typer

from handeval.cli import options as opt
from handeval.cli.app import app, output_path, quantity_option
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
    method1: str = typer.Option("water", "--method1", help="Method 1's loading path, the reference: water (default) or "
                                "quasi-static (viscous medium, 4 s ramp: the limit method 3 describes)."),
    quiet: bool = opt.QUIET,
) -> None:
    """Compare methods 1, 2 and 3 on DESIGN_FILE and write a report (report.md, PNG figures, report.html) to -o."""
    import math

    from handeval.methods.medium import MEDIA

    # Every argument is checked before anything is computed or shown.
    object_radius = quantity_option(radius, "length", "--radius")
    if not object_radius > 0:
        raise DesignError("--radius", radius, "a positive radius, e.g. 40mm")
    if not (math.isfinite(friction) and friction >= 0):
        raise DesignError("--friction", friction, "a non-negative Coulomb coefficient")
    if medium not in MEDIA:
        raise DesignError("--medium", medium, f"one of {', '.join(MEDIA)}")
    opt.check_choice("--goal", goal, opt.GOALS)
    opt.check_choice("--method1", method1, opt.METHOD1_MODES)
    opt.check_choice("--resolution", resolution, opt.COMPARE_RESOLUTIONS)
    from handeval.methods.compare import compare_methods, resolve_resolution

    res = resolve_resolution(resolution)
    from handeval.design import load_design
    from handeval.methods.compare_report import regions_figure, write_report
    from handeval.report.html import ReportFigure, write_html_report

    design = load_design(design_file)
    comparison = compare_methods(
        design, object_radius=object_radius, resolution=res, friction=friction, medium=medium, goal=goal,
        method1_mode=method1, progress=None if quiet else (lambda line: typer.echo(line, err=True)),
    )  # fmt: skip
    folder = output_path(output, folder=True)
    path = write_report(comparison, folder)
    page = write_html_report(folder, title=f"Cross-validation of method 3: {design.name}", markdown=path.read_text(),
                             figures=[ReportFigure(regions_figure(comparison), "Element centroids by the method that "
                                                   "acquires them, in 3-D (the x-z projection is regions.png).")])  # fmt: skip
    typer.echo(f"wrote {path}, {page}")
