"""A finished study run again: its time against the first run's (target: at most 10 %).

    python bench/rerun.py [--radii "30, 40 mm"] [--workers N] [--cli]

The study: the paper hand's cylinder series on the quick grids of ``handeval
paper`` (12.5 mm finger grid, 10 mm hand points, 8 tendon levels), 4
orientations x 8 spacings = 32 layouts, at two radii. It is run into a fresh
store, then run again on that store. Each run gets a fresh executor (local
processes by default, their start-up included); the libraries are imported
before the first run, so neither run pays for imports. Prints both times,
their ratio, and what each run computed (points simulated, layouts
computed, from :attr:`handeval.study.runner.StudyResult.counters`).

With ``--cli``, also times the whole ``handeval study`` command in a fresh
process, run then rerun into one output folder (imports, the table, the
figure and the report included).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_RATIO = 0.10
ROOT = Path(__file__).resolve().parents[1]


def bench_study(radii: str):
    from handeval.analysis.paper import paper_study
    from handeval.design.units import parse_list

    full, res = paper_study("quick")
    cylinder = dataclasses.replace(full.series[0], object_radii=parse_list(radii, "length", "--radii"))
    return dataclasses.replace(full, series=(cylinder,)), res.tendon_levels


def timed_run(study, levels: int, store_dir: Path, workers: int | None):
    from handeval.study.executors import make_executor
    from handeval.study.runner import run_study
    from handeval.study.store import ResultStore

    start = time.perf_counter()
    with make_executor(workers=workers) as executor:
        result = run_study(study, executor=executor, store=ResultStore.open(store_dir), tendon_levels=levels)
    return time.perf_counter() - start, result


def in_process(radii: str, workers: int | None) -> None:
    import h5netcdf  # noqa: F401  (imported before timing: neither run pays for it)
    import mujoco  # noqa: F401
    import scipy.interpolate  # noqa: F401
    import xarray  # noqa: F401

    import handeval.field  # noqa: F401
    import handeval.region  # noqa: F401

    study, levels = bench_study(radii)
    with tempfile.TemporaryDirectory() as tmp:
        first_s, first = timed_run(study, levels, Path(tmp), workers)
        again_s, again = timed_run(study, levels, Path(tmp), workers)
    assert again.rows == first.rows, "the rerun's table differs from the first run's"
    ratio = again_s / first_s
    print(f"study: cylinder series, {len(study.cases())} layouts x {len(study.radii)} radii ({radii}), quick grids, "
          f"executor {workers or os.cpu_count()} worker(s)")
    print(f"  first run  {first_s:7.2f} s  ({fmt(first.counters)}; stages: {stages(first.timings)})")
    print(f"  rerun      {again_s:7.2f} s  ({fmt(again.counters)}; stages: {stages(again.timings)})")
    print(f"  rerun / first = {ratio:.3f} (target <= {TARGET_RATIO:.2f}: {'met' if ratio <= TARGET_RATIO else 'NOT met'})")


def cli(radii: str, workers: int | None) -> None:
    command = [sys.executable, "-c", "from handeval.cli import main; main()", "study", str(ROOT / "examples" / "paper_analysis2.toml"),
               "--finger-spacing", "12.5mm", "--hand-spacing", "10mm", "--radii", radii, "--quiet"]
    if workers is not None:
        command += ["--workers", str(workers)]
    with tempfile.TemporaryDirectory() as tmp:
        times = []
        for _ in range(2):
            start = time.perf_counter()
            subprocess.run([*command, "-o", str(Path(tmp) / "out")], check=True, stdout=subprocess.DEVNULL)
            times.append(time.perf_counter() - start)
    print(f"handeval study examples/paper_analysis2.toml (both series, 64 layouts x {radii}, quick grids), "
          f"fresh process each: first {times[0]:.2f} s, rerun {times[1]:.2f} s, ratio {times[1] / times[0]:.3f}")


def fmt(counters: dict[str, int]) -> str:
    return (f"{counters['points_computed']} points simulated, {counters['points_cached']} from the store, "
            f"{counters['layouts_computed']} layouts computed, {counters['layouts_cached']} from the store")


def stages(timings: dict[str, float]) -> str:
    return ", ".join(f"{k} {v:.2f} s" for k, v in timings.items())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--radii", default="30, 40 mm", help="object radii of the study")
    parser.add_argument("--workers", type=int, default=None, help="executor workers (default: one per CPU)")
    parser.add_argument("--cli", action="store_true", help="also time `handeval study` run then rerun")
    args = parser.parse_args()
    print(f"machine: {platform.node()} {platform.machine()}, {os.cpu_count()} CPUs, {time.strftime('%Y-%m-%d %H:%M %Z')}; "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    in_process(args.radii, args.workers)
    if args.cli:
        cli(args.radii, args.workers)
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
