"""``handeval paper``: the paper's Analysis II (three-finger layout study) end to end."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from handeval.cli import options as opt
from handeval.cli.app import app, output_path


def study_execution(workers: Optional[int], scheduler: Optional[str], cluster: Optional[Path], store: bool,
                    out_dir: Path, quiet: bool, store_dir: Optional[Path] = None):
    """The executor, result store (``store_dir``, default OUT_DIR/store) and progress display the CLI options ask for."""
    from handeval.study.executors import make_executor
    from handeval.study.progress import Progress

    executor = make_executor(workers=workers, scheduler=scheduler, cluster=cluster)
    result_store = None
    if store:
        from handeval.study.store import ResultStore

        result_store = ResultStore.open(store_dir if store_dir is not None else out_dir / "store")
    return executor, result_store, Progress.from_env(quiet=quiet)


def store_session(result_store):
    """The store's study session (shared lock), or nothing without a store."""
    import contextlib

    return result_store.session() if result_store is not None else contextlib.nullcontext()


@app.command("paper")
def paper_command(
    output: Path = typer.Option(Path("paper_analysis2"), "-o", "--output", help="Output folder."),
    resolution: str = typer.Option(
        "quick", "--resolution", help="test (tiny, for CI), quick (default, minutes) or fine (5 mm grids, the paper's fidelity)."
    ),
    goal: str = typer.Option(
        "stable", "--goal", help="stable (default: a stable rest against the palm) or paper (the paper's disc at the palm)."
    ),
    design: Optional[Path] = typer.Option(
        None, "--design", help="A design file (the paper's layout) instead of the Table III hand, e.g. handeval optimize's best_design.toml."
    ),
    whole_hand: Optional[str] = typer.Option(
        None, "--whole-hand", help="Check superposition against the whole-hand field: best (default; each radius's "
        "best layout), flagged (also compute the layouts whose fingers close together with it) or off (the default at "
        "--resolution test). At fine it costs minutes per layout."
    ),
    workers: Optional[int] = opt.WORKERS,
    scheduler: Optional[str] = opt.SCHEDULER,
    cluster: Optional[Path] = opt.CLUSTER,
    store: bool = opt.STORE,
    store_dir: Optional[Path] = opt.STORE_DIR,
    quiet: bool = opt.QUIET,
) -> None:
    """Analysis II of Aukes & Cutkosky: volume against finger orientation and spacing, 4 spheres, box variant.

    Writes results.csv, findings.json, report.md, Figs. 7-9 (PNG) and report.html (the report with every figure,
    the 3-D ones interactive; opens offline) into OUTPUT.
    """
    opt.check_choice("--resolution", resolution, opt.PAPER_RESOLUTIONS)
    opt.check_choice("--goal", goal, opt.GOALS)
    if whole_hand is not None:
        opt.check_choice("--whole-hand", whole_hand, opt.WHOLE_HAND_MODES)
    from handeval.study.executors import check_executor_options

    check_executor_options(workers=workers, scheduler=scheduler, cluster=cluster)
    hand = None
    if design is not None:
        from handeval.analysis.paper import paper_study
        from handeval.design.toml_format import load_design

        hand = load_design(design)
        paper_study(resolution, goal, hand, whole_hand)  # refuses a design without the paper's layout, before anything runs
    from handeval.analysis.paper_run import run_paper

    folder = output_path(output, folder=True)
    executor, result_store, progress = study_execution(workers, scheduler, cluster, store, folder, quiet, store_dir)
    with executor, store_session(result_store):
        run = run_paper(folder, resolution=resolution, goal=goal, executor=executor, store=result_store, progress=progress,
                        design=hand, design_source=None if design is None else str(design), whole_hand=whole_hand)
    stages = ", ".join(f"{name} {seconds:.1f} s" for name, seconds in run.timings.items())
    typer.echo(f"wrote {folder}/report.html, report.md, results.csv and figures ({stages})")
