"""Benchmark of ``handeval paper``: wall time per stage, and one layout's superposition + region.

Usage::

    python bench/paper.py                       # one layout on the quick grid (needs one finger field, ~1 min)
    python bench/paper.py --stages quick        # also the whole run at a resolution, stage by stage

Prints: the time of one superposition + acquisition region on the quick grid
(target: at most 1 s), its two parts, and with ``--stages`` the wall time of
every stage of ``handeval paper`` and the total (target for quick: 5 minutes).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import tempfile
import time

LAYOUT_TARGET_S = 1.0
QUICK_TARGET_S = 300.0


def one_layout(repeats: int = 5) -> None:
    from handeval.analysis.paper import paper_study
    from handeval.region import PalmGoal, Triangulation, acquisition_region
    from handeval.region.superpose import superpose
    from handeval.study.runner import LayoutContext, LayoutJob, field_specs, hand_point_set, run_fields, superpose_and_region
    from handeval.study.executors import SerialExecutor
    from handeval.study.sweep import set_value

    full, res = paper_study("quick")
    cylinder = dataclasses.replace(full.series[0], object_radii=(0.04,))
    study = dataclasses.replace(full, series=(cylinder,))
    specs, keys, cases = field_specs(study, res.tendon_levels)
    start = time.perf_counter()
    fields, _ = run_fields(specs, SerialExecutor())
    field_s = time.perf_counter() - start
    points = hand_point_set(full)  # the quick run's hand points (all radii)
    start = time.perf_counter()
    tri = Triangulation(points)
    tri_s = time.perf_counter() - start
    context = LayoutContext.build(points, tri, fields, study.grid.level, study.grid.goal)
    design = set_value(set_value(cylinder.design, "layout.theta", 2.0943951023931953), "layout.spacing", 0.06)
    key = keys[(0, 0.04)]
    job = LayoutJob(0, design, key, 0.04)
    superpose_and_region(context, job)  # warm-up (imports, memoised goal)
    totals, sups, regions = [], [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sup = superpose(fields[key], design, points, interpolator=context.interpolators[key])
        t1 = time.perf_counter()
        region = acquisition_region(None, sup.force, PalmGoal(0.04), valid=sup.valid, triangulation=tri)
        t2 = time.perf_counter()
        sups.append(t1 - t0)
        regions.append(t2 - t1)
        totals.append(t2 - t0)
    best = min(totals)
    print(f"machine: {platform.node()} {platform.machine()}, {os.cpu_count()} CPUs, {time.strftime('%Y-%m-%d %H:%M')}")
    print(f"quick grid: finger field {fields[key].sizes['point']} points ({field_s:.1f} s to simulate), "
          f"{len(points)} hand points, {tri.n_elements} tetrahedra (triangulated once: {tri_s:.2f} s)")
    print(f"one layout (theta 120 deg, s 60 mm, r 40 mm): region {region.count} elements, {region.volume * 1e6:.1f} cm^3")
    print(f"  superposition  median {statistics.median(sups):.3f} s")
    print(f"  region         median {statistics.median(regions):.3f} s")
    print(f"  together       best {best:.3f} s, median {statistics.median(totals):.3f} s "
          f"= {best / LAYOUT_TARGET_S:.2f} x the {LAYOUT_TARGET_S:g} s target")


def stages(resolution: str) -> None:
    from handeval.analysis.paper_run import run_paper
    from handeval.study.executors import make_executor

    with tempfile.TemporaryDirectory() as out, make_executor() as executor:
        start = time.perf_counter()
        run = run_paper(out, resolution=resolution, executor=executor)
        total = time.perf_counter() - start
    print(f"handeval paper --resolution {resolution} on {platform.node()} ({os.cpu_count()} CPUs, "
          f"{executor.describe()}), {time.strftime('%Y-%m-%d %H:%M')}:")
    for name, seconds in run.timings.items():
        print(f"  {name:14s} {seconds:8.2f} s")
    target = f" = {total / QUICK_TARGET_S:.2f} x the 5-minute target" if resolution == "quick" else ""
    print(f"  {'wall':14s} {total:8.2f} s{target}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stages", metavar="RESOLUTION", help="also time a whole run (test, quick or fine)")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    one_layout(args.repeats)
    if args.stages:
        stages(args.stages)


if __name__ == "__main__":
    main()
