"""The options the long commands share (``paper``, ``study``, ``compare``, ``planar``, ``field``).

Use them as parameter defaults of a typer command and pass the values on::

    from handeval.cli import options as opt

    def study_command(..., workers: Optional[int] = opt.WORKERS, scheduler: Optional[str] = opt.SCHEDULER,
                      cluster: Optional[Path] = opt.CLUSTER, quiet: bool = opt.QUIET):
        with open_study(out / "store", name=..., **opt.session_options(workers, scheduler, cluster, quiet)) as study:
            ...
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

WORKERS = typer.Option(
    None, "--workers", help="Local worker processes (default: one per CPU; 1 runs serially with MuJoCo's threads)."
)
SCHEDULER = typer.Option(None, "--scheduler", help="Run on a running Dask cluster, e.g. tcp://HOST:8786.")
CLUSTER = typer.Option(
    None, "--cluster", help="Start a Dask cluster on SLURM or PBS from this TOML file (docs/studies.md)."
)
QUIET = typer.Option(False, "--quiet", "-q", help="No progress output (plain log lines are used under CI=true).")
STORE = typer.Option(True, "--store/--no-store", help="Keep finger-field chunks in a store (reuse, resume).")
STORE_DIR = typer.Option(None, "--store-dir", help="The store's folder (default: OUTPUT/store).")


def session_options(workers: int | None, scheduler: str | None, cluster: Path | None, quiet: bool) -> dict[str, Any]:
    """Keyword arguments of :func:`handeval.study.open_study` from the shared options."""
    return {"workers": workers, "scheduler": scheduler, "cluster": cluster, "quiet": quiet}

# Names the CLI checks before it imports the (heavy) modules that define them;
# tests/cli/test_shared_options.py checks they are exactly those modules' names.
PAPER_RESOLUTIONS = ("test", "quick", "fine")  # handeval.analysis.paper.RESOLUTIONS
COMPARE_RESOLUTIONS = ("test", "quick", "full")  # handeval.methods.compare.RESOLUTIONS
GOALS = ("stable", "paper")  # handeval.region.GOAL_NAMES
METHOD1_MODES = ("water", "quasi-static")  # handeval.methods.crossval.METHOD1_MODES
WHOLE_HAND_MODES = ("best", "flagged", "off")  # handeval.study.whole_hand.WHOLE_HAND_MODES


def check_choice(option: str, value: str, choices: tuple[str, ...]) -> None:
    """Reject ``value`` of ``option`` unless it is one of ``choices`` (:class:`DesignError`: one line, exit 2)."""
    if value not in choices:
        from handeval.design.errors import DesignError

        raise DesignError(option, value, f"one of {', '.join(choices)}")
