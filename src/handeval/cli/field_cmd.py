"""``handeval field`` (compute a force field) and ``handeval field-plot`` (draw a slice of one)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from handeval.cli import options as opt
from handeval.cli.app import UsageError, app, output_path, quantity_option
from handeval.design.errors import DesignError

# force_field's field_engine values (handeval.field.statics_engine.FIELD_ENGINES; not imported: NumPy)
ENGINE_CHOICES = ("auto", "statics", "mujoco")


def _field_in_chunks(design, store_dir: Optional[Path], progress, *, executor_options: dict, **field_options):
    """One finger's field computed in chunks through an executor and a store (a temporary one without ``store_dir``).

    Bit-identical to :func:`handeval.force_field` with ``finger`` (every finger
    of a design is the same finger); see :meth:`handeval.study.StudySession.finger_field`.
    """
    import contextlib
    import tempfile

    from handeval.study.session import open_study

    with contextlib.ExitStack() as stack:
        if store_dir is None:
            store_dir = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="handeval-field-")))
        study = stack.enter_context(open_study(store_dir, name="field", progress=progress, **executor_options))
        return study.finger_field(design, stage="field", **field_options)


def _check_against_statics(field, design, count: int, seed: int) -> None:
    """Re-solve ``count`` random points with the exact statics and print the force errors."""
    import numpy as np

    from handeval.statics import solve_points

    ds = field.dataset
    rng = np.random.default_rng(seed)
    candidates = np.flatnonzero((ds["status"].values <= 2).all(axis=1))
    if len(candidates) == 0:
        typer.echo("check: no point has valid data at every level")
        return
    chosen = np.sort(rng.choice(candidates, size=min(count, len(candidates)), replace=False))
    points = ds["points"].values[chosen]
    tensions = ds["tension"].values
    exact = solve_points(design, points, float(ds.attrs["object_radius"]), tensions)
    sim = ds["force"].values[chosen]
    in_contact = np.asarray(exact.in_contact) & np.asarray(exact.converged)
    sim_contact = ds["contact_count"].values[chosen] > 0
    mismatch = int((sim_contact != np.asarray(exact.in_contact))[np.asarray(exact.converged)].sum())
    magnitude = np.linalg.norm(exact.force, axis=-1)
    error = np.linalg.norm(sim - exact.force, axis=-1)[in_contact] / magnitude[in_contact]
    typer.echo(f"check: {len(chosen)} points x {len(tensions)} levels re-solved with handeval.statics")
    if error.size:
        typer.echo(
            f"check: relative force error over {error.size} contacts: median {np.median(error):.3%}, "
            f"99th percentile {np.percentile(error, 99):.3%}, max {error.max():.3%}"
        )
    typer.echo(f"check: contact classification differs at {mismatch} point-levels")


@app.command("field")
def field_command(
    design_file: Path = typer.Argument(..., help="Hand design TOML file."),
    radius: str = typer.Option(..., "--radius", help="Sphere radius, e.g. 40mm."),
    grid: Optional[str] = typer.Option(None, "--grid", help="Grid spec, e.g. 'x=0:150:5mm,y=-60:60:5mm,z=0:150:5mm'."),
    points_file: Optional[Path] = typer.Option(None, "--points", help="An .npy file of (n, 3) object centres in m."),
    finger: Optional[int] = typer.Option(None, "--finger", help="Simulate this finger alone, in its own frame."),
    levels: int = typer.Option(8, "--levels", help="Number of tendon levels up to the actuator force."),
    output: Path = typer.Option(Path("field.nc"), "-o", "--output", help="netCDF file to write."),
    check: int = typer.Option(0, "--check", help="Re-solve this many random points with the exact statics."),
    seed: int = typer.Option(0, "--seed", help="Seed for the --check sample."),
    threads: int = typer.Option(0, "--threads", help="Batch threads (0: every CPU)."),
    engine: str = typer.Option(
        "auto", "--engine",
        help="auto (exact statics for a frictionless finger without gravity, else MuJoCo), statics or mujoco.",
    ),
    workers: Optional[int] = opt.WORKERS,
    scheduler: Optional[str] = opt.SCHEDULER,
    cluster: Optional[Path] = opt.CLUSTER,
    store_dir: Optional[Path] = typer.Option(
        None, "--store-dir", help="With --workers, --scheduler or --cluster: keep the field's chunks here (reuse, resume; default: a temporary store)."
    ),
    quiet: bool = opt.QUIET,
) -> None:
    """Compute the force field of DESIGN_FILE on a fixed sphere (the paper's method 3)."""
    from handeval.cli.model_cmd import check_finger_option

    # Every argument is checked before anything heavy is imported or shown.
    if (grid is None) == (points_file is None):
        raise UsageError("give exactly one of --grid and --points")
    if check < 0:
        raise UsageError(f"--check: got {check}, expected a non-negative number of points")
    if check and finger is None:
        raise UsageError("--check needs --finger: the exact statics solves one finger")
    if levels < 1:
        raise DesignError("--levels", levels, "at least one level")
    if threads < 0:
        raise DesignError("--threads", threads, "0 (every CPU) or a positive thread count")
    if engine not in ENGINE_CHOICES:
        raise UsageError(f"--engine: got {engine!r}, expected one of {', '.join(ENGINE_CHOICES)}")
    in_chunks = workers is not None or scheduler is not None or cluster is not None
    if in_chunks and finger is None:
        raise UsageError("--workers, --scheduler and --cluster need --finger: a single finger's field runs in chunks")
    if store_dir is not None and not in_chunks:
        raise UsageError("--store-dir needs --workers, --scheduler or --cluster")
    object_radius = quantity_option(radius, "length", "--radius")
    if not object_radius > 0:
        raise DesignError("--radius", radius, "a positive radius, e.g. 40mm")
    from handeval.design import load_design
    from handeval.field.grid import grid_points, load_points

    points = grid_points(grid) if grid is not None else load_points(points_file)  # type: ignore[arg-type]
    design = load_design(design_file)
    check_finger_option(design, finger)
    from handeval.field.statics_engine import resolve_field_engine

    try:
        resolve_field_engine(engine, design, finger)
    except DesignError as error:
        raise DesignError("--engine", engine, error.expected) from None
    if in_chunks:
        from handeval.study.executors import check_executor_options

        check_executor_options(workers=workers, scheduler=scheduler, cluster=cluster)
    from handeval.field import SettleSettings, force_field
    from handeval.study.progress import Progress

    settle = SettleSettings(nthread=threads)
    progress = Progress.from_env(quiet=quiet)
    if in_chunks:
        field = _field_in_chunks(
            design, store_dir, progress, object_radius=object_radius, points=points, tendon_levels=levels, settle=settle,
            field_engine=engine, executor_options={"workers": workers, "scheduler": scheduler, "cluster": cluster},
        )  # fmt: skip
    else:
        with progress.stage("field", len(points)) as bar:
            field = force_field(
                design,
                object_radius=object_radius,
                points=points,
                tendon_levels=levels,
                finger=finger,
                settle=settle,
                progress=bar.advance,
                field_engine=engine,
            )
    field.save(output_path(output))
    from handeval.field import STATUS_NAMES

    status = field.dataset["status"].values[:, -1]
    counts = ", ".join(f"{name} {int((status == code).sum())}" for code, name in STATUS_NAMES.items())
    typer.echo(
        f"wrote {output}: {len(points)} points x {levels} levels, engine {field.dataset.attrs['field_engine']} "
        f"(last level: {counts})"
    )
    if check:
        _check_against_statics(field, design, check, seed)


@app.command("field-plot")
def field_plot_command(
    field_file: Path = typer.Argument(..., help="A field written by `handeval field`."),
    output: Path = typer.Option(Path("field.png"), "-o", "--output", help="Image to write (png, pdf, svg)."),
    axis: str = typer.Option("y", "--axis", help="Slice normal: x, y or z."),
    at: Optional[str] = typer.Option(None, "--at", help="Slice position, e.g. 0mm (default: the middle grid value)."),
    level: int = typer.Option(-1, "--level", help="Tendon level (0-based; -1 the last)."),
) -> None:
    """Draw a quiver slice through a force field."""
    from handeval.field import load_field
    from handeval.field.plot import plot_slice

    if axis not in ("x", "y", "z"):
        raise UsageError(f"--axis: got {axis!r}, expected x, y or z")
    field = load_field(field_file)
    position = None if at is None else quantity_option(at, "length", "--at")
    plot_slice(field, output_path(output), axis=axis, at=position, level=level)
    typer.echo(f"wrote {output}")
