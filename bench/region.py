"""Benchmark of the acquisition region (issue 4): prints its figures.

    python bench/region.py            # all figures (about 1.5 minutes on 2 cores)
    python bench/region.py --quick    # smaller meshes

Figures:
1. a 1,000,000-element mesh: triangulation time and region time (Kuhn grid and
   scattered Sobol points, the latter through Qhull); for the grid also the first
   region on a new triangulation (it builds the cached path geometry) and the
   total from scratch, triangulation + first region, against the issue's 10 s;
2. one region per layout with a prebuilt triangulation on a ~50k-point 3-D grid;
3. the sector spread of a rotationally symmetric sink: grid against scattered points;
4. convergence of the sink region to its ball as the spacing shrinks (h = R_c/40: the test's fine grid).
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from datetime import date
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "region"))
from region_fields import GOAL_RADIUS, OBJECT_RADIUS, ball_measure, scatter_box, sink_field, sink_grid  # noqa: E402

from handeval.region import PalmGoal, Triangulation, acquisition_region, lattice_points, sector_volumes  # noqa: E402

GOAL = PalmGoal(OBJECT_RADIUS, radius=GOAL_RADIUS, clearance=GOAL_RADIUS)


def timed(fn, repeat=1):
    best = np.inf
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return out, best


def million(quick: bool) -> None:
    n_side = 30 if quick else 56  # 55^3 cells x 6 = 998,250 elements
    ax = np.linspace(-0.07, 0.07, n_side)
    pts = lattice_points(ax, ax, ax + 0.07)
    tri, t_tri = timed(lambda: Triangulation(pts))
    force = sink_field(pts, radius=np.inf)  # every element moves: the full successor cost
    # The first region on a triangulation also builds its cached path geometry (successor.py).
    _, t_first = timed(lambda: acquisition_region(None, force, GOAL, triangulation=tri))
    reg, t_reg = timed(lambda: acquisition_region(None, force, GOAL, triangulation=tri), repeat=3)
    print(f"[1M grid]      {tri.n_elements:>9,d} elements ({len(pts):,d} points, Kuhn): "
          f"triangulation {t_tri:6.2f} s, region {t_reg:6.3f} s (first call {t_first:6.3f} s), "
          f"total {t_tri + t_first:6.2f} s from scratch  (target <= 10 s)")
    n = 20_000 if quick else 170_000
    pts = scatter_box(3, n, seed=1, margin=0.02)
    tri, t_tri = timed(lambda: Triangulation(pts))
    force = sink_field(pts, radius=np.inf)
    reg, t_reg = timed(lambda: acquisition_region(None, force, GOAL, triangulation=tri), repeat=3)
    print(f"[1M scattered] {tri.n_elements:>9,d} elements ({len(pts):,d} Sobol points, Qhull): "
          f"triangulation {t_tri:6.2f} s, region {t_reg:6.3f} s, total {t_tri + t_reg:6.2f} s")


def per_layout(quick: bool) -> None:
    n_side = 20 if quick else 37  # 37^3 = 50,653 points
    ax = np.linspace(-0.06, 0.06, n_side)
    pts = lattice_points(ax, ax, np.linspace(0.0, 0.12, n_side))
    tri, t_tri = timed(lambda: Triangulation(pts))
    rng = np.random.default_rng(0)
    times = []
    for k in range(8):  # eight different "layouts": sinks of varying radius and centre
        centre = np.array([0.01 * rng.standard_normal(), 0.01 * rng.standard_normal(), OBJECT_RADIUS])
        force = sink_field(pts, radius=0.03 + 0.004 * k, center=centre)
        _, t = timed(lambda: acquisition_region(None, force, GOAL, triangulation=tri))
        times.append(t)
    _, t_full = timed(lambda: acquisition_region(pts, force, GOAL))
    print(f"[per layout]   {len(pts):,d}-point grid, {tri.n_elements:,d} elements: triangulate once {t_tri:.2f} s; "
          f"region with prebuilt triangulation median {np.median(times) * 1e3:.0f} ms (max {max(times) * 1e3:.0f} ms); "
          f"without it {t_full:.2f} s (x{t_full / np.median(times):.1f})")


def sectors(quick: bool) -> None:
    print("[sectors]      spread (max-min)/mean of 3 sectors, sink of radius 30 mm:")
    for per_radius in ((6, 8) if quick else (6, 8, 11)):
        pts = sink_grid(3, per_radius)
        s = sector_volumes(acquisition_region(pts, sink_field(pts), GOAL), 3)
        print(f"                 grid      {len(pts):>7,d} points: {100 * s.spread:5.2f} %")
        for method in ("sobol", "halton", "random"):
            from handeval.region import scattered_points

            half = 0.03 + 2 * 0.03 / per_radius
            box = [[-half, half], [-half, half], [OBJECT_RADIUS - half, OBJECT_RADIUS + half]]
            sp = scattered_points(box, len(pts), seed=3, method=method)
            s = sector_volumes(acquisition_region(sp, sink_field(sp), GOAL), 3)
            print(f"                 {method:<9} {len(sp):>7,d} points: {100 * s.spread:5.2f} %")


def convergence(quick: bool) -> None:
    print("[convergence]  sink of radius R_c = 30 mm, Kuhn grid, region volume / ball volume:")
    prev = None
    for per_radius in ((5, 10, 20) if quick else (5, 10, 20, 30, 40)):
        pts = sink_grid(3, per_radius)
        v = acquisition_region(pts, sink_field(pts), GOAL).volume
        change = "" if prev is None else f", change from the previous {100 * (v / prev - 1):+5.1f} %"
        print(f"                 h = R_c/{per_radius:<3d} ({len(pts):>7,d} points): {v / ball_measure(3):.4f}{change}")
        prev = v


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    print(f"bench/region.py  {date.today()}  {platform.machine()} {platform.processor() or ''}  "
          f"python {platform.python_version()}")
    million(args.quick)
    per_layout(args.quick)
    sectors(args.quick)
    convergence(args.quick)


if __name__ == "__main__":
    main()
