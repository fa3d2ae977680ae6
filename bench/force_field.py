"""Benchmark of method 3: the paper finger, a 40 mm sphere, 8 levels, 2,205 grid points, both field engines.

The exact-statics engine (handeval.field.statics_engine, the default where it applies) and
the MuJoCo settling engine run alternately in the same process: the bench prints each one's
points/s (best of --repeats) and CPU seconds, their ratio, and the accuracy of both against
the exact statics in NumPy (handeval.statics.solve_points: median and 99th percentile of the
relative force error over the point-levels in contact, classification differences), the
statics engine's first call in this process (loading numba's cache, or compiling) and, with
--compile-cost, the first call in a fresh process with an empty numba cache (compilation).

For the MuJoCo engine it also prints:

Prints points/s, mean steps/point, the raw steps/s of the same compiled model
(mujoco.batch stepping the feasible positions at the last level's tension with the
settle damping, no settling logic), the ratio
points/s x steps/point / raw steps/s (1 = no overhead beyond stepping), the
statuses, the share of the run spent inside Batch.rollout (the overhead measured directly),
the peak memory before and after, and the traced memory beyond the output
arrays at the benchmark grid and at a 7x larger one (it must stay flat: the simulations
run in SettleSettings.batch_size slots). The engine run and the raw measurement
alternate --repeats times (3); the fastest engine run and the highest raw rate are
used (each the least disturbed by other work on a shared machine), every one printed.

    python bench/force_field.py [--threads N] [--grid SPEC] [--repeats N] [--no-extrapolate] [--compile-cost]
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from handeval import load_design
from handeval.field import FIELD_ENGINE, STATUS_NAMES, SettleSettings, build_field_model, grid_points, settle_levels
from handeval.field.api import tension_levels
from handeval.field.statics_engine import settle_statics
from handeval.statics import solve_points

ROOT = Path(__file__).resolve().parents[1]
GRID = "x=0:140:10mm,y=-30:30:10mm,z=0:150:7.5mm"
MEMORY_GRID = "x=0:140:5mm,y=-30:30:5mm,z=0:150:3.75mm"  # 7x the points


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def raw_steps_per_second(model: mujoco.MjModel, positions: np.ndarray, tension: float, nthread: int) -> float:
    """Steps/s of plain batch stepping of the same model (object placed, tendon pulled)."""
    n = min(len(positions), 512)
    batch = mjbatch.Batch(model, nsim=n, nthread=nthread)
    mocap = int(model.body_mocapid[model.body("object").id])
    batch.bind("mocap_pos")[:, mocap] = positions[:n]
    batch.bind("ctrl")[:] = tension
    batch.forward()
    batch.step(nstep=20)  # warm up
    nstep = 200
    start = time.perf_counter()
    batch.step(nstep=nstep)
    return n * nstep / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=0, help="batch threads (0: every CPU)")
    parser.add_argument("--grid", default=GRID)
    parser.add_argument("--repeats", type=int, default=3, help="engine runs and raw measurements (the best of each is used)")
    parser.add_argument("--memory-grid", default=MEMORY_GRID, help="a larger grid for the memory figure")
    parser.add_argument(
        "--no-extrapolate", action="store_true", help="turn SettleSettings.extrapolate off (the baseline)"
    )
    parser.add_argument(
        "--compile-cost", action="store_true", help="also time the statics engine's first call with an empty numba cache"
    )
    args = parser.parse_args()
    design = load_design(ROOT / "examples" / "paper_hand.toml")
    points = grid_points(args.grid)
    tensions = tension_levels(design, 8)[:, None]
    settle = SettleSettings(nthread=args.threads, extrapolate=not args.no_extrapolate)
    model = build_field_model(design, object_radius=0.04, finger=0, engine=FIELD_ENGINE)
    threads = args.threads or len(os.sched_getaffinity(0))
    print(f"machine: {platform.machine()}, {os.cpu_count()} CPUs, {threads} threads, mujoco {mujoco.__version__}")
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    print(f"engine: {FIELD_ENGINE.integrator} dt={FIELD_ENGINE.timestep * 1e3:g} ms; settle: {settle}")
    settle_levels(model, points[:16], tensions, settle)  # warm up
    start, cpu = time.perf_counter(), time.process_time()
    settle_statics(design, 0.04, points[1000:1010], tensions[:, 0], nthread=args.threads)  # numba: load the cache or compile
    print(f"statics engine, first call in this process: {time.perf_counter() - start:.2f} s wall, "
          f"{time.process_time() - cpu:.2f} s CPU (numba cache load, or compilation)")
    if args.compile_cost:
        print(f"statics engine, first call with an empty numba cache (compiling): {compile_cost():.1f} s wall")
    rss_before = peak_rss_mib()
    stepping = [0.0]  # wall time inside Batch.rollout: MuJoCo's stepping
    rollout = mjbatch.Batch.rollout

    def timed_rollout(self, *a, **k):
        t0 = time.perf_counter()
        try:
            return rollout(self, *a, **k)
        finally:
            stepping[0] += time.perf_counter() - t0

    # raw stepping of what the engine steps: its model (the settle damping in place of the
    # design's) at the feasible positions (an object overlapping the finger at rest is never simulated)
    stepped = copy.copy(model)
    if settle.joint_damping is not None:
        stepped.dof_damping[:] = settle.joint_damping
    # The engine run and the raw rate alternate, --repeats times; the best of each is reported (the
    # run least disturbed by the other sessions on this shared machine), every run is printed.
    runs, raws, shares = [], [], []
    statics_runs, statics_cpu, mujoco_cpu = [], [], []
    for _ in range(args.repeats):
        start, cpu = time.perf_counter(), time.process_time()
        exact_engine = settle_statics(design, 0.04, points, tensions[:, 0], nthread=args.threads)
        statics_runs.append(time.perf_counter() - start)
        statics_cpu.append(time.process_time() - cpu)
        cpu = time.process_time()
        stepping[0] = 0.0
        mjbatch.Batch.rollout = timed_rollout
        start = time.perf_counter()
        result = settle_levels(model, points, tensions, settle)
        runs.append(time.perf_counter() - start)
        mujoco_cpu.append(time.process_time() - cpu)
        mjbatch.Batch.rollout = rollout
        shares.append(stepping[0] / runs[-1])
        feasible = (result.status != 3).all(axis=1)
        raws.append(raw_steps_per_second(stepped, points[feasible], float(tensions[-1, 0]), args.threads))
    elapsed, raw = min(runs), max(raws)
    rss_after = peak_rss_mib()
    print(f"engine runs: {', '.join(f'{t:.2f}' for t in runs)} s; raw rates: {', '.join(f'{r / 1e3:.0f}k' for r in raws)} steps/s")
    # the cost: steps simulated, the shared free closing once (result.steps counts
    # each point's whole trajectory, the shared part included)
    steps_per_point = result.simulated_steps / len(points)
    feasible = (result.status != 3).all(axis=1)
    points_per_s = len(points) / elapsed
    print(f"points: {len(points)} ({feasible.sum()} feasible) x 8 levels in {elapsed:.2f} s")
    print(f"points/s: {points_per_s:.0f}")
    print(f"mean steps/point simulated: {steps_per_point:.0f} (feasible points: {result.simulated_steps / feasible.sum():.0f})")
    print(
        f"mean trajectory steps/point (shared free closing counted per point): {result.steps.sum(axis=1).mean():.0f}"
    )
    print(f"raw steps/s (same model, batch.step): {raw:.0f}")
    print(f"ratio points/s x steps/point / raw steps/s: {points_per_s * steps_per_point / raw:.2f}")
    print(f"share of the run inside Batch.rollout (MuJoCo stepping): {shares[runs.index(elapsed)]:.2f}")
    counts = {name: int((result.status == code).sum()) for code, name in STATUS_NAMES.items()}
    print(f"statuses (point-levels): {counts}")
    per_level = result.steps[feasible].mean(axis=0)
    print(f"mean steps per level (feasible points, all runs): {' '.join(f'{x:.0f}' for x in per_level)}")
    reruns = (result.timestep < model.opt.timestep).sum()
    print(f"points rerun at a smaller step (after the release checks): {reruns}")
    print("targets: points/s >= 1000, steps/point <= 300, ratio >= 0.7")
    print(f"peak RSS: {rss_before:.0f} MiB before, {rss_after:.0f} MiB after")
    # memory beyond the output arrays, traced (not timed): it must not grow with the number of points
    for spec in (args.grid, args.memory_grid):
        grid = grid_points(spec)
        tracemalloc.start()
        traced = settle_levels(model, grid, tensions, settle)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        outputs = sum(getattr(traced, f.name).nbytes for f in dataclasses.fields(traced) if f.name != "simulated_steps")
        print(f"memory beyond the output arrays: {(peak - outputs) / 2**20:.1f} MiB at {len(grid)} points")
    # the two engines, measured in the same run
    best = min(statics_runs)
    print(f"statics engine runs: {', '.join(f'{t:.2f}' for t in statics_runs)} s "
          f"(CPU {', '.join(f'{t:.2f}' for t in statics_cpu)} s); MuJoCo engine CPU {', '.join(f'{t:.2f}' for t in mujoco_cpu)} s")
    print(f"statics engine points/s: {len(points) / best:.0f}; MuJoCo engine points/s: {points_per_s:.0f}; "
          f"ratio {elapsed / best:.2f} (wall, best of {args.repeats}), {min(mujoco_cpu) / min(statics_cpu):.2f} (CPU)")
    exact = solve_points(design, points, 0.04, tensions[:, 0])
    for name, field in (("statics engine", exact_engine), ("MuJoCo engine", result)):
        median, p99, differs, flagged = accuracy(field, exact)
        print(f"{name} against the exact statics (NumPy): median {median:.2e}, p99 {p99:.2e}, "
              f"classification differs at {differs} point-levels, {flagged} flagged point-levels")
    print("targets: statics engine >= 2500 points/s, median <= 1e-3, p99 <= 1e-2, no classification difference")
    for spec in (args.grid, args.memory_grid):
        grid = grid_points(spec)
        tracemalloc.start()
        traced = settle_statics(design, 0.04, grid, tensions[:, 0], nthread=args.threads)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        outputs = sum(getattr(traced, f.name).nbytes for f in dataclasses.fields(traced) if f.name != "simulated_steps")
        print(f"statics engine memory beyond the output arrays: {(peak - outputs) / 2**20:.1f} MiB at {len(grid)} points")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


def accuracy(field, exact) -> tuple[float, float, int, int]:
    """Median and p99 relative force error over the point-levels in contact, classification differences, flagged."""
    feasible = ~np.asarray(exact.infeasible)[:, None]
    flagged = feasible & ((field.status == 1) | (field.status == 4))
    usable = feasible & np.asarray(exact.converged) & ~flagged
    in_contact = usable & np.asarray(exact.in_contact)
    differs = int(((field.contact_count > 0) != np.asarray(exact.in_contact))[usable].sum())
    reference = np.asarray(exact.force)[in_contact]
    error = np.linalg.norm(field.force[in_contact] - reference, axis=-1) / np.linalg.norm(reference, axis=-1)
    return float(np.median(error)), float(np.percentile(error, 99)), differs, int(flagged.sum())


def compile_cost() -> float:
    """Wall seconds of the statics engine's first call in a fresh process with an empty numba cache."""
    code = (
        "import time; from handeval import load_design; from handeval.field.statics_engine import settle_statics; "
        "import numpy as np; d = load_design(%r); t = time.perf_counter(); "
        "settle_statics(d, 0.04, np.array([[0.08, 0.0, 0.08]]), np.array([1.0, 2.0])); print(time.perf_counter() - t)"
    ) % str(ROOT / "examples" / "paper_hand.toml")
    with tempfile.TemporaryDirectory() as cache:
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                              env={**os.environ, "NUMBA_CACHE_DIR": cache})
    return float(done.stdout.strip().splitlines()[-1])


if __name__ == "__main__":
    main()
