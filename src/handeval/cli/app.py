"""The typer application and the error handling shared by every command."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Sequence

import typer

from handeval.design.errors import DesignError
from handeval.design.units import parse_scalar

app = typer.Typer(
    name="handeval",
    help="Design and evaluate compliant, tendon-driven, under-actuated robot hands by simulation.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # plain help: rich's help formatting costs 0.2 s of every start (bench/cli.py)
)


@app.callback()
def _root() -> None:
    """Design and evaluate compliant, tendon-driven, under-actuated robot hands by simulation."""


class UsageError(Exception):
    """Bad command-line input: printed as one line, exit code 2."""


def quantity_option(text: str, dimension: str, option: str) -> float:
    """Parse a CLI quantity such as ``--radius 40mm`` to SI."""
    return parse_scalar(text, dimension, option)


def output_path(path: Path, *, folder: bool = False) -> Path:
    """Prepare ``-o``: create its parent folder (or itself, for folder outputs)."""
    target = path if folder else path.parent
    target.mkdir(parents=True, exist_ok=True)
    return path


def run_app(argv: Sequence[str]) -> int:
    """Run the CLI on ``argv`` and return the exit code."""
    try:
        app(list(argv), standalone_mode=False)
    except (DesignError, UsageError) as error:
        print(f"handeval: error: {error}", file=sys.stderr)
        return 2
    except FileNotFoundError as error:
        print(f"handeval: error: {error.filename}: no such file", file=sys.stderr)
        return 2
    except typer.Exit as done:
        return int(done.exit_code or 0)
    except typer.Abort:
        print("handeval: aborted", file=sys.stderr)
        return 130
    except Exception as error:
        # click's usage errors (typer ships its own copy of click, so match by shape)
        if hasattr(error, "format_message") and getattr(error, "exit_code", None) == 2:
            print(f"handeval: error: {error.format_message()}", file=sys.stderr)
            return 2
        raise
    return 0
