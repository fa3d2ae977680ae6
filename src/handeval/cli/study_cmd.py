"""``handeval study``: run a study file (designs, parameters, radii, grid) and write its table and report."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from handeval.study import cli_options as opt
from handeval.cli.app import app, output_path
from handeval.cli.paper_cmd import store_session, study_execution


def with_overrides(study, finger_spacing: Optional[str], hand_spacing: Optional[str], radii: Optional[str]):
    """``study`` with the grid spacings and radii the command line overrides (quantities with units)."""
    import dataclasses

    from handeval.design.errors import DesignError
    from handeval.design.units import parse_list, parse_scalar

    grid = study.grid
    for option, text, name in (("--finger-spacing", finger_spacing, "finger_spacing"), ("--hand-spacing", hand_spacing, "hand_spacing")):
        if text is not None:
            value = parse_scalar(text, "length", option)
            if not value > 0:
                raise DesignError(option, text, "a positive length")
            grid = grid.replace(**{name: value})
    series = study.series
    if radii is not None:
        values = parse_list(radii, "length", "--radii")
        if not all(v > 0 for v in values):
            raise DesignError("--radii", radii, "positive radii")
        series = tuple(dataclasses.replace(s, object_radii=values) for s in series)
    return dataclasses.replace(study, grid=grid, series=series)


@app.command("study")
def study_command(
    study_file: Path = typer.Argument(..., help="Study TOML file (see examples/paper_analysis2.toml)."),
    output: Path = typer.Option(Path("study"), "-o", "--output", help="Output folder."),
    tendon_levels: int = typer.Option(8, "--tendon-levels", help="Levels of the tendon ramp of each field."),
    finger_spacing: Optional[str] = typer.Option(None, "--finger-spacing", help="Override [grid] finger_spacing, e.g. 10mm."),
    hand_spacing: Optional[str] = typer.Option(None, "--hand-spacing", help="Override [grid] hand_spacing, e.g. 10mm."),
    radii: Optional[str] = typer.Option(None, "--radii", help="Override every series' object radii, e.g. '30, 40 mm'."),
    workers: Optional[int] = opt.WORKERS,
    scheduler: Optional[str] = opt.SCHEDULER,
    cluster: Optional[Path] = opt.CLUSTER,
    store: bool = opt.STORE,
    store_dir: Optional[Path] = opt.STORE_DIR,
    quiet: bool = opt.QUIET,
) -> None:
    """Run STUDY_FILE: one finger field per finger design and radius, superposed for every layout.

    Writes results.csv, report.md, volume_by_parameter.png and report.html (all in one page) into OUTPUT.
    """
    from handeval.design.errors import DesignError
    from handeval.report.study_report import write_study_outputs
    from handeval.study.runner import run_study
    from handeval.study.sweep import load_study

    if tendon_levels < 1:
        raise DesignError("--tendon-levels", tendon_levels, "at least one level")
    study = with_overrides(load_study(study_file), finger_spacing, hand_spacing, radii)
    folder = output_path(output, folder=True)
    executor, result_store, progress = study_execution(workers, scheduler, cluster, store, folder, quiet, store_dir)
    with executor, store_session(result_store):
        result = run_study(study, executor=executor, store=result_store, progress=progress, tendon_levels=tendon_levels)
    files = write_study_outputs(folder, result)
    typer.echo(f"wrote {', '.join(str(f) for f in files)}")
