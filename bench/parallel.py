"""Parallel efficiency of the force-field stage, and the Dask LocalCluster's overhead against local processes.

    python bench/parallel.py [--points 96] [--chunk 16] [--levels 8]

Runs the same single-finger field (the paper finger, a 40 mm sphere, the
default engine and settling) into a fresh store with

- one core: the serial executor, MuJoCo batch on 1 thread;
- local processes: ``ProcessExecutor(2)``, 1 thread each;
- Dask: a ``LocalCluster`` of 2 worker processes, 1 thread each;

checks that the three fields are bit-identical, and prints the speed-up over
one core (target >= 1.7x on 2 cores) and Dask's overhead against local
processes (target <= 15%). Pool and cluster start-up are included (a study
pays them once) and reported separately.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(executor, store: Path, points, levels: int, chunk: int):
    from handeval import load_design
    from handeval.study import open_study

    design = load_design(ROOT / "examples" / "paper_hand.toml")
    start = time.perf_counter()
    with open_study(store, name="bench", executor=executor, quiet=True) as study:
        field = study.finger_field(design, object_radius=0.04, points=points, tendon_levels=levels, chunk_points=chunk)
    return time.perf_counter() - start, field


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=96)
    parser.add_argument("--chunk", type=int, default=16, help="points per chunk (a study uses 512)")
    parser.add_argument("--levels", type=int, default=8)
    args = parser.parse_args()

    from handeval.field import grid_points
    from handeval.study import DaskExecutor, ProcessExecutor, SerialExecutor

    grid = grid_points("x=0:150:10mm,y=-60:60:10mm,z=0:150:10mm")
    points = grid[:: max(1, len(grid) // args.points)][: args.points]
    tmp = Path(tempfile.mkdtemp(prefix="handeval-bench-"))
    print(f"machine: {platform.node()}, {os.cpu_count()} CPUs, {platform.processor() or platform.machine()}; "
          f"{time.strftime('%Y-%m-%d %H:%M')}")
    print(f"field: {len(points)} points, {args.levels} levels, chunks of {args.chunk}")

    serial_s, serial = run(SerialExecutor(threads=1), tmp / "serial", points, args.levels, args.chunk)
    print(f"one core (serial, 1 thread):   {serial_s:7.2f} s  {len(points) / serial_s:7.1f} points/s")

    start = time.perf_counter()
    with ProcessExecutor(2, threads_per_worker=1) as executor:
        list(executor.map(len, [[0]] * 2))  # start the workers
        startup_p = time.perf_counter() - start
        process_s, processes = run(executor, tmp / "processes", points, args.levels, args.chunk)
    print(f"local processes (2 x 1 thread): {process_s:7.2f} s  (+{startup_p:.2f} s pool start-up)")

    start = time.perf_counter()
    with DaskExecutor(n_workers=2, threads_per_worker=1, processes=True) as executor:
        startup_d = time.perf_counter() - start
        dask_s, dask = run(executor, tmp / "dask", points, args.levels, args.chunk)
    print(f"Dask LocalCluster (2 x 1):      {dask_s:7.2f} s  (+{startup_d:.2f} s cluster start-up)")

    identical = serial.dataset.identical(processes.dataset) and serial.dataset.identical(dask.dataset)
    print(f"bit-identical fields: {identical}")
    speedup = serial_s / (process_s + startup_p)
    speedup_warm = serial_s / process_s
    overhead = (dask_s + startup_d) / (process_s + startup_p) - 1
    overhead_warm = dask_s / process_s - 1
    print(f"parallel speed-up on 2 cores: {speedup:.2f}x with pool start-up, {speedup_warm:.2f}x without "
          f"(target >= 1.7x)")
    print(f"Dask overhead vs local processes: {100 * overhead:+.1f}% with start-up, {100 * overhead_warm:+.1f}% "
          f"without (target <= 15%)")


if __name__ == "__main__":
    main()
