"""``handeval readings``: every named reading of the paper, and which one reproduces which finding."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from handeval.cli.app import app, output_path
from handeval.cli.paper_cmd import store_session, study_execution
from handeval.cli import options as opt


@app.command("readings")
def readings_command(
    output: Path = typer.Option(Path("readings"), "-o", "--output", help="Output folder."),
    resolution: str = typer.Option(
        "quick", "--resolution", help="test (tiny, for CI), quick (default, minutes) or fine (5 mm grids)."
    ),
    only: Optional[str] = typer.Option(
        None, "--only", help="Comma-separated reading names (default: all; see docs/readings.md)."
    ),
    confirm: Optional[str] = typer.Option(
        None, "--confirm", help="Run the readings that agree with at least one finding again at this resolution "
        "(e.g. fine; with --only, of those named) and report every verdict that flips."
    ),
    workers: Optional[int] = opt.WORKERS,
    scheduler: Optional[str] = opt.SCHEDULER,
    cluster: Optional[Path] = opt.CLUSTER,
    store: bool = opt.STORE,
    store_dir: Optional[Path] = opt.STORE_DIR,
    quiet: bool = opt.QUIET,
) -> None:
    """Run every reading of the paper (as-written, finger-20mm, sizes-are-diameters, splayed-rest, base heights)
    under each goal, spacing to 100 mm, and judge the paper's three findings for each.

    Writes verdicts.csv, best_spacing.csv, readings.json, report.md, each reading's results.csv and the best
    reading's figures (best/) into OUTPUT.
    """
    from handeval.analysis.readings import reading, readings_resolution
    from handeval.design.errors import DesignError

    readings_resolution(resolution)
    if confirm is not None:
        readings_resolution(confirm)
        if confirm == resolution:
            raise DesignError("--confirm", confirm, f"a resolution other than --resolution ({resolution})")
    names = None if only is None else [n.strip() for n in only.split(",") if n.strip()]
    for name in names or ():
        reading(name)
    if names is not None and not names:
        raise DesignError("--only", only, "at least one reading name")
    from handeval.analysis.readings_run import run_readings

    folder = output_path(output, folder=True)
    executor, result_store, progress = study_execution(workers, scheduler, cluster, store, folder, quiet, store_dir)
    with executor, store_session(result_store):
        run = run_readings(folder, resolution=resolution, names=names, confirm=confirm, executor=executor,
                           store=result_store, progress=progress)
    agree = ", ".join(f"{v['variant']} {v['agrees']}/3" for v in run.verdicts)
    typer.echo(f"wrote {folder}/report.md, verdicts.csv, best_spacing.csv ({run.timings['total']:.1f} s); "
               f"findings agreeing: {agree}; best: {run.best['variant']}")
