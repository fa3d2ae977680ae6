"""``handeval store ls|info|gc DIR``: what a result store holds, and removing what nothing refers to."""

from __future__ import annotations

import datetime
from collections import defaultdict
from pathlib import Path

import typer

from handeval.cli.app import app

store_app = typer.Typer(help="Inspect and clean a study's result store (docs/studies.md).", no_args_is_help=True)
app.add_typer(store_app, name="store")

STORE_HELP = "The store: a directory with store.json, or a study output folder holding one in store/."


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024  # type: ignore[assignment]
    return f"{n} B"


@store_app.command("ls")
def ls_command(directory: Path = typer.Argument(..., help=STORE_HELP)) -> None:
    """List every stored chunk: key, stage, points, flagged points, size, label."""
    from handeval.study.store import ResultStore

    store = ResultStore.locate(directory)
    for record in store.records():
        flagged = sum(record.flags.values())
        state = "FAILED " + (record.failure or "") if record.failure else _size(record.size)
        typer.echo(f"{record.key[:16]}  {record.stage:<28} {record.points:>7} pts  {flagged:>5} flagged  {state}  {record.label}")


@store_app.command("info")
def info_command(directory: Path = typer.Argument(..., help=STORE_HELP)) -> None:
    """Summarise the store: chunks and points per stage, flags, failures, studies, size."""
    from handeval.study.store import ResultStore

    store = ResultStore.locate(directory)
    records = store.records()
    per_stage: dict[str, list[int]] = defaultdict(lambda: [0, 0, 0, 0])
    for record in records:
        row = per_stage[record.stage]
        row[0] += 1
        row[1] += record.points
        row[2] += sum(record.flags.values())
        row[3] += record.failure is not None
    typer.echo(f"store {store.root}: {len(records)} chunks, {_size(store.total_bytes())}")
    for stage, (chunks, points, flagged, failed) in sorted(per_stage.items()):
        typer.echo(f"  {stage}: {chunks} chunks, {points} points, {flagged} flagged, {failed} failed")
    studies = store.studies()
    referenced = set()
    for name, document in studies.items():
        keys = document.get("keys", [])
        referenced.update(keys)
        when = datetime.datetime.fromtimestamp(document.get("updated", 0)).isoformat(timespec="seconds")
        typer.echo(f"  study {name}: {len(keys)} chunks, updated {when}")
    orphans = sum(1 for r in records if r.key not in referenced)
    typer.echo(f"  unreferenced chunks (removed by gc): {orphans}")


@store_app.command("gc")
def gc_command(
    directory: Path = typer.Argument(..., help=STORE_HELP),
    failed: bool = typer.Option(False, "--failed", help="Also remove recorded failures, so the next run retries them."),
    dry_run: bool = typer.Option(False, "--dry-run", help="Only say what would be removed."),
) -> None:
    """Remove chunks no study refers to, broken chunks and temporary files (refused while a study runs)."""
    from handeval.study.store import ResultStore

    store = ResultStore.locate(directory)
    report = store.gc(failures=failed, dry_run=dry_run)
    verb = "would remove" if dry_run else "removed"
    typer.echo(
        f"{verb} {len(report.removed)} chunks ({_size(report.bytes)}) and {report.tmp_files} temporary files; "
        f"kept {report.kept} chunks"
    )
