"""``handeval optimize``: search a design space (optimisation file) and confirm the best design."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from handeval.cli.app import app, output_path
from handeval.cli import options as opt


@app.command("optimize")
def optimize_command(
    problem_file: Path = typer.Argument(..., help="Optimisation TOML file (see examples/optimize_paper_hand.toml)."),
    output: Path = typer.Option(Path("optimize"), "-o", "--output", help="Output folder (also the journal and store: rerun to resume)."),
    trials: Optional[int] = typer.Option(None, "--trials", help="Override the number of trials of the file's search table."),
    workers: Optional[int] = opt.WORKERS,
    scheduler: Optional[str] = opt.SCHEDULER,
    cluster: Optional[Path] = opt.CLUSTER,
    quiet: bool = opt.QUIET,
) -> None:
    """Search PROBLEM_FILE's parameters for the largest acquisition region, confirm the best, write a report.

    Writes best_design.toml, best_study.toml, trials.csv, convergence.png, parameter_slices.png,
    regions.png, report.md, report.html (the regions interactive) and verdict.json (confirmed gain, no
    confirmed gain or inconclusive, with every check; candidate_design.toml unless the gain is confirmed)
    into OUTPUT, and prints the verdict.
    """
    from handeval.design.errors import DesignError
    from handeval.study.executors import check_executor_options

    # the arguments first (one line, exit 2, nothing written), then the heavy imports
    if trials is not None and trials < 1:
        raise DesignError("--trials", trials, "at least one trial")
    check_executor_options(workers=workers, scheduler=scheduler, cluster=cluster)

    from handeval.optimize.problem import load_problem
    from handeval.optimize.run import optimize
    from handeval.report.optimize_report import write_optimize_outputs
    from handeval.study import open_study

    problem = load_problem(problem_file)
    if trials is not None:
        problem = problem.with_search(trials=trials)
    folder = output_path(output, folder=True)
    log = (lambda line: None) if quiet else (lambda line: typer.echo(line, err=True))
    with open_study(folder / "store", name=f"optimize-{problem.name}",
                    **opt.session_options(workers, scheduler, cluster, quiet)) as session:
        run = optimize(problem, folder, session, log=log)
        files = write_optimize_outputs(folder, problem, run.results, run.confirmation, run.region_panels,
                                       session.summary_rows(), run.timings)
    typer.echo(f"wrote {', '.join(str(f) for f in files)}")
    if run.confirmation is not None and run.confirmation.verdict is not None:
        typer.echo(f"verdict: {run.confirmation.verdict.text()} (best_design.toml: "
                   f"{'the top candidate' if run.confirmation.gain_survived else 'the baseline'}; verdict.json)")
