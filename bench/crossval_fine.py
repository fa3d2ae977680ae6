"""Method 3 on a finer grid against method 1 on the suite's: does halving method 3's spacing close the gap?

Usage::

    python bench/crossval.py --dump out/crossval                       # first: the suite's simulations
    python bench/crossval_fine.py --reuse out/crossval                 # 5 mm whole-hand fields, frictionless cases
    python bench/crossval_fine.py --reuse out/crossval --spacing 5mm --all --fine-dump out/crossval-5mm

For each frictionless case of the suite whose regions are comparable on the suite's grid (method 1's or method
3's region under the stable goal is not empty), and for every case with ``--all``: method 3's whole-hand field on a
grid of ``--spacing`` over the same box (the mirror-symmetric layouts simulate half of it), its stable region on
its own triangulation, and that region read on the suite grid's elements (``handeval.region.covered_elements``: an
element is method 3's when at least 3 of 5 sample points in it, its centroid and the midpoints from it towards its
four vertices, lie in an element of the fine region). Method 1's region (at rest on the palm anywhere, half its vertices or more) and the elements
compared are those of the suite's grid (``bench/crossval.py``'s stable reading). Prints per case the volumes (cm^3)
and the Jaccard on the suite's grid and on the fine one, then the medians.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
def jaccard_text(overlap: dict) -> str:
    """A region_overlap's Jaccard, or "nothing to compare" where both regions are empty (never agreement)."""
    if overlap["method1_volume"] == 0 and overlap["method3_volume"] == 0:
        return "nothing to compare"
    return f"Jaccard {overlap['jaccard']:.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("suite", nargs="?", default=str(ROOT / "examples" / "crossval_suite.toml"))
    parser.add_argument("--reuse", required=True, help="DIR of bench/crossval.py --dump: the suite grid's simulations")
    parser.add_argument("--spacing", default="5mm", help="method 3's finer grid spacing")
    parser.add_argument("--all", action="store_true", help="every case, not only the comparable frictionless ones")
    parser.add_argument("--fine-dump", help="DIR to keep (and reuse) each case's fine field")
    parser.add_argument("--threads", type=int, default=2, help="MuJoCo batch threads")
    args = parser.parse_args()

    from handeval.design.units import parse_scalar
    from handeval.methods.compare import region_overlap
    from handeval.methods.crossval import load_suite, read_dump, simulate_case, stable_comparison, stored_case
    from handeval.region import Triangulation, acquisition_region, covered_elements, goal_for

    grid, cases = load_suite(args.suite)
    fine_grid = dataclasses.replace(grid, spacing=parse_scalar(args.spacing, "length", "--spacing"))
    print(f"machine: {platform.node()} {platform.machine()}, {os.cpu_count()} CPUs, {time.strftime('%Y-%m-%d %H:%M')}, "
          f"load {os.getloadavg()[0]:.1f}")
    print(f"suite {args.suite}: method 1 on {grid.spacing * 1e3:g} mm, method 3 also on {fine_grid.spacing * 1e3:g} mm")
    coarse_j, fine_j = [], []
    for i, case in enumerate(cases):
        if case.friction > 0 and not args.all:
            continue
        arrays = stored_case(case, grid, args.reuse, i, nthread=args.threads)
        tri = Triangulation(arrays["points"])
        coarse = stable_comparison(case, arrays, tri)
        before = region_overlap(coarse.method1, coarse.method3, tri.volumes)
        if not args.all and before["method1_volume"] == 0 and before["method3_volume"] == 0:
            continue  # nothing to compare on the suite's grid
        fine_dump = Path(args.fine_dump) / f"case-{i}.npz" if args.fine_dump else None
        previous = read_dump(fine_dump) if fine_dump is not None else None
        start = time.perf_counter()
        fine, _ = simulate_case(case, fine_grid, modes=(), reuse=previous, nthread=args.threads)
        spent = "reused" if previous is not None else f"{time.perf_counter() - start:.0f} s"
        if fine_dump is not None:
            fine_dump.parent.mkdir(parents=True, exist_ok=True)
            np.savez_compressed(fine_dump, allow_pickle=False, **fine)
        fine_tri = Triangulation(fine["points"])
        valid = fine["valid"][:, -1]
        region = acquisition_region(None, np.where(valid[:, None], fine["force"][:, -1], 0.0),
                                    goal_for("stable", case.radius, case.friction), valid=valid, triangulation=fine_tri)
        own = float((fine_tri.volumes * region.reaches_goal).sum())
        method3 = covered_elements(tri, fine_tri, region.reaches_goal) & coarse.compared
        after = region_overlap(coarse.method1, method3, tri.volumes)
        if all(o["method1_volume"] or o["method3_volume"] for o in (before, after)):  # comparable on both grids
            coarse_j.append(before["jaccard"])
            fine_j.append(after["jaccard"])
        print(f"{case.name}: method 1 {before['method1_volume'] * 1e6:.3g} cm3; method 3 on "
              f"{grid.spacing * 1e3:g} mm {before['method3_volume'] * 1e6:.3g} cm3, {jaccard_text(before)}; on "
              f"{fine_grid.spacing * 1e3:g} mm {own * 1e6:.3g} cm3 ({len(fine['points'])} points, {spent}), read on "
              f"the {grid.spacing * 1e3:g} mm elements {after['method3_volume'] * 1e6:.3g} cm3, {jaccard_text(after)}")
    if not coarse_j:
        print("median Jaccard: nothing to compare (no case has a region on both grids)")
    else:
        print(f"median Jaccard over {len(coarse_j)} cases comparable on both grids: {statistics.median(coarse_j):.2f} on "
              f"{grid.spacing * 1e3:g} mm, {statistics.median(fine_j):.2f} on {fine_grid.spacing * 1e3:g} mm")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
