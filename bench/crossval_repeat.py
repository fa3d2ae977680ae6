"""Method 1 against itself: how far its region moves when its starts are released a fraction of a millimetre elsewhere.

Usage::

    python bench/crossval.py --dump out/crossval                 # first: the suite's simulations (release seed 0)
    python bench/crossval_repeat.py --reuse out/crossval         # method 1 again with release seeds 1 and 2

The suite's method 1 releases each start 0.2 mm off its grid node (``SYMMETRY_BREAK``), in a direction drawn from
seed 0. This runs method 1 again on every case with other seeds (same distance, other directions) and prints, per
case, the Jaccard of method 1's region (stable goal: at rest on the palm, half an element's vertices or more)
against itself under each seed, beside method 3's Jaccard against it (``bench/crossval.py``'s stable reading),
then the medians, frictionless and with friction. Method 1's agreement with itself under a release 0.2 mm away is
as much agreement as any other method can be asked to show with it.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path


ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("suite", nargs="?", default=str(ROOT / "examples" / "crossval_suite.toml"))
    parser.add_argument("--reuse", required=True, help="DIR of bench/crossval.py --dump (seed 0's simulations)")
    parser.add_argument("--seeds", default="1,2", help="the other release seeds, comma-separated")
    parser.add_argument("--threads", type=int, default=2, help="MuJoCo batch threads")
    args = parser.parse_args()

    from handeval.methods.compare import region_overlap
    from handeval.methods.crossval import load_suite, simulate_case, stable_comparison, stored_case
    from handeval.region import Triangulation

    seeds = [int(s) for s in args.seeds.split(",")]
    grid, cases = load_suite(args.suite)
    print(f"machine: {platform.node()} {platform.machine()}, {os.cpu_count()} CPUs, {time.strftime('%Y-%m-%d %H:%M')}, "
          f"load {os.getloadavg()[0]:.1f}; release seeds 0 (the suite's) and {', '.join(map(str, seeds))}")
    medians: dict[bool, dict[str, list[float]]] = {False: {"method 3": []}, True: {"method 3": []}}
    for i, case in enumerate(cases):
        arrays = stored_case(case, grid, args.reuse, i, nthread=args.threads)
        tri = Triangulation(arrays["points"])
        base = stable_comparison(case, arrays, tri)
        against3 = region_overlap(base.method1, base.method3, tri.volumes)
        parts = [f"method 3 {against3['jaccard']:.2f}" if against3["method1_volume"] or against3["method3_volume"]
                 else "method 3 nothing to compare"]
        comparable = bool(against3["method1_volume"] or against3["method3_volume"])
        if comparable:
            medians[case.friction > 0]["method 3"].append(against3["jaccard"])
        start = time.perf_counter()
        for seed in seeds:
            again, _ = simulate_case(case, grid, nthread=args.threads, release_seed=seed, method3=False)
            other = stable_comparison(case, arrays, tri, outcome=again["outcome"], held_on_palm=again["held_on_palm"])
            both = base.compared & other.compared  # elements neither release failed at, nor method 3 excluded
            self_overlap = region_overlap(base.method1 & both, other.method1 & both, tri.volumes)
            if self_overlap["method1_volume"] == 0 and self_overlap["method3_volume"] == 0:
                parts.append(f"seed {seed} nothing to compare")
                continue
            parts.append(f"seed {seed} {self_overlap['jaccard']:.2f} ({self_overlap['method3_volume'] * 1e6:.3g} cm3)")
            if comparable:
                medians[case.friction > 0].setdefault(f"seed {seed}", []).append(self_overlap["jaccard"])
        print(f"{case.name}: method 1 {against3['method1_volume'] * 1e6:.3g} cm3; Jaccard against method 1 (seed 0): "
              f"{', '.join(parts)}; {time.perf_counter() - start:.0f} s")
    for friction, label in ((False, "frictionless"), (True, "with friction")):
        line = ", ".join(f"{name} {statistics.median(values):.2f} ({len(values)} cases)" for name, values in medians[friction].items() if values)
        print(f"median Jaccard against method 1 (seed 0), {label}, cases method 3 can be compared on: {line or 'none'}")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
