"""Every command's --help, the options the long commands share, and bad arguments rejected before any output (issue 15)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import typer

from handeval.cli import app, run_app
from handeval.cli import options as opt

ROOT = Path(__file__).resolve().parents[2]
PAPER = str(ROOT / "examples" / "paper_hand.toml")
PLANAR = str(ROOT / "examples" / "planar_coupled.toml")
STUDY = str(ROOT / "examples" / "paper_analysis2.toml")
SLURM = str(ROOT / "examples" / "slurm.toml")
GRID = "x=20:60:20mm,y=0mm,z=30:70:20mm"
LONG_COMMANDS = ("paper", "study", "compare", "planar", "field")
# The commands whose work runs through the study executors (local processes, Dask, a SLURM/PBS cluster).
EXECUTOR_COMMANDS = ("paper", "study", "field")


def _commands(group, prefix=()):
    for name, command in group.commands.items():
        yield (*prefix, name), command
        if hasattr(command, "commands"):
            yield from _commands(command, (*prefix, name))


COMMANDS = dict(_commands(typer.main.get_command(app)))


def _options(path: tuple[str, ...]) -> set[str]:
    return {flag for param in COMMANDS[path].params for flag in getattr(param, "opts", []) + getattr(param, "secondary_opts", [])}


@pytest.mark.parametrize("path", sorted(COMMANDS), ids=" ".join)
def test_every_command_has_help(path, capsys):
    assert run_app([*path, "--help"]) == 0
    captured = capsys.readouterr()
    assert captured.out.startswith("Usage: ") and " ".join(path) in captured.out.splitlines()[0]
    assert captured.err == ""


@pytest.mark.parametrize("command", LONG_COMMANDS)
def test_long_commands_share_output_and_quiet(command):
    assert {"-o", "--output", "--quiet", "-q"} <= _options((command,))


@pytest.mark.parametrize("command", EXECUTOR_COMMANDS)
def test_executor_commands_share_workers_scheduler_cluster(command):
    assert {"--workers", "--scheduler", "--cluster", "--store-dir"} <= _options((command,))


def test_the_names_the_cli_checks_first_are_the_api_names():
    """The CLI checks --resolution and --goal before it imports the modules that define them: the same names."""
    from handeval.analysis.paper import RESOLUTIONS as PAPER_RESOLUTIONS
    from handeval.methods.compare import RESOLUTIONS as COMPARE_RESOLUTIONS
    from handeval.region import GOAL_NAMES

    assert opt.PAPER_RESOLUTIONS == tuple(PAPER_RESOLUTIONS)
    assert opt.COMPARE_RESOLUTIONS == tuple(COMPARE_RESOLUTIONS)
    assert opt.GOALS == tuple(GOAL_NAMES)
    from handeval.study.whole_hand import WHOLE_HAND_MODES

    assert opt.WHOLE_HAND_MODES == WHOLE_HAND_MODES


QUIET = ["--quiet"]
WORKERS = ["--workers", "2"]
BAD = [
    # (command line before -o, the option the error must name)
    (["paper", "--resolution", "bogus", *WORKERS, *QUIET], "--resolution"),
    (["paper", "--workers", "0", *QUIET], "--workers"),
    (["paper", "--goal", "anywhere", *WORKERS, *QUIET], "--goal"),
    (["paper", "--whole-hand", "all", *WORKERS, *QUIET], "--whole-hand"),
    (["paper", "--scheduler", "tcp://127.0.0.1:1", "--cluster", SLURM, *QUIET], "--scheduler"),
    (["study", STUDY, "--radii", "40", *WORKERS, *QUIET], "--radii"),
    (["study", STUDY, "--tendon-levels", "0", *WORKERS, *QUIET], "--tendon-levels"),
    (["compare", PAPER, "--radius", "40", *QUIET], "--radius"),
    (["compare", PAPER, "--radius", "40mm", "--medium", "oil", *QUIET], "--medium"),
    (["compare", PAPER, "--radius", "40mm", "--resolution", "bogus", *QUIET], "--resolution"),
    (["compare", PAPER, "--radius", "40mm", "--friction", "-1", *QUIET], "--friction"),
    (["compare", PAPER, "--radius", "40mm", "--goal", "anywhere", *QUIET], "--goal"),
    (["planar", PLANAR, "--resolution", "bogus", *QUIET], "--resolution"),
    (["planar", PLANAR, "--spacing", "5", *QUIET], "--spacing"),
    (["planar", PLANAR, "--goal", "anywhere", *QUIET], "--goal"),
    (["planar", PAPER, "--resolution", "test", *QUIET], "actuator.transmission"),  # not the planar coupled hand
    (["field", PAPER, "--radius", "40", "--grid", GRID], "--radius"),  # the case, with the progress display on
    (["field", PAPER, "--radius", "40mm", "--grid", "x=0:10mm"], "grid"),
    (["field", PAPER, "--radius", "40mm", "--grid", GRID, "--levels", "0"], "--levels"),
    (["field", PAPER, "--radius", "40mm", "--grid", GRID, "--finger", "3"], "--finger"),
    (["field", PAPER, "--radius", "40mm", "--grid", GRID, *WORKERS], "--finger"),
    (["field", PAPER, "--radius", "40mm", "--grid", GRID, "--finger", "0", "--workers", "0"], "--workers"),
    (["field", PAPER, "--radius", "40mm", "--grid", GRID, "--no-such-option"], "--no-such-option"),
]


@pytest.mark.parametrize("argv, option", BAD, ids=[f"{a[0]}-{o}-{i}" for i, (a, o) in enumerate(BAD)])
def test_a_bad_argument_is_one_line_exit_2_before_any_output(tmp_path, capsys, argv, option):
    out = tmp_path / "out"
    target = out / "field.nc" if argv[0] == "field" else out
    assert run_app([*argv, "-o", str(target)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("handeval: error: ") and option in lines[0], captured.err
    assert "Traceback" not in captured.err
    assert not out.exists()


def test_field_through_workers_equals_the_plain_field(tmp_path, capsys):
    """--workers runs one finger's field in chunks in worker processes: the same numbers as the one-process run."""
    from handeval.field import load_field

    common = ["field", PAPER, "--radius", "40mm", "--finger", "1", "--grid", GRID, "--levels", "2", "--quiet"]
    assert run_app([*common, "--threads", "1", "-o", str(tmp_path / "plain.nc")]) == 0
    store = tmp_path / "store"
    assert run_app([*common, *WORKERS, "--store-dir", str(store), "-o", str(tmp_path / "workers.nc")]) == 0
    captured = capsys.readouterr()
    assert "handeval: field" not in captured.err  # --quiet: no progress lines
    plain = load_field(tmp_path / "plain.nc").dataset
    chunked = load_field(tmp_path / "workers.nc").dataset
    assert int((plain["status"].values <= 2).sum()) > 0  # some points have data
    for name in ("force", "moment", "status", "contact_count"):
        if name in plain:
            np.testing.assert_array_equal(chunked[name].values, plain[name].values, err_msg=name)
    assert (store / "store.json").exists()
