"""Where the methods say the object rests: method 3 at method 1's rests, method 1 at method 3's seats, per case.

Usage::

    python bench/crossval_rests.py --reuse out/crossval                 # the suite's stored simulations (bench/crossval.py --dump)
    python bench/crossval_rests.py examples/crossval_holdout.toml --reuse out/holdout --all   # every case, with friction too

For each case (frictionless only, unless ``--all``) whose method 1 holds the sphere somewhere or whose method 3
region is not empty, prints:

- method 3's whole-hand force at full tension at method 1's most common rests (where the free sphere lay still on
  the palm): the force along the palm against the force into it. A single-valued field has a negligible force along
  the palm at a rest;
- method 1 released at rest at method 3's largest stable rests at the palm: whether the free sphere stays.

What the stored simulations lack is simulated (``handeval.methods.crossval.simulate_case``; minutes per case).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    from handeval.methods.compare import SYMMETRY_BREAK
    from handeval.methods.crossval import load_suite, simulate_case
    from handeval.methods.freebody import with_friction
    from handeval.methods.rest_checks import rest_checks
    from handeval.region import StableGoal, Triangulation, acquisition_region

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("suite", nargs="?", default=str(ROOT / "examples" / "crossval_suite.toml"))
    parser.add_argument("--reuse", help="DIR of bench/crossval.py --dump (case-N.npz)")
    parser.add_argument("--all", action="store_true", help="also the cases with friction")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rests", type=int, default=6, help="method 1 rests per case")
    parser.add_argument("--seats", type=int, default=5, help="method 3 seats per case")
    args = parser.parse_args()
    grid, cases = load_suite(args.suite)
    print(f"{args.suite}: {len(cases)} cases; load average {os.getloadavg()[0]:.2f}")
    held_total = seats_total = 0
    for i, case in enumerate(cases):
        if case.friction > 0 and not args.all:
            continue
        dump = Path(args.reuse) / f"case-{i}.npz" if args.reuse else None
        t0 = time.perf_counter()
        previous = None
        if dump is not None and dump.exists():
            with np.load(dump) as stored:
                previous = {k: stored[k] for k in stored.files}
        arrays, _ = simulate_case(case, grid, nthread=args.threads, reuse=previous)  # simulates only what is missing
        points, force, valid = arrays["points"], arrays["force"][:, -1], arrays["valid"][:, -1]
        design = with_friction(case.design, case.friction)
        region = acquisition_region(None, np.where(valid[:, None], force, 0.0), StableGoal(case.radius, friction=case.friction),
                                    valid=valid, triangulation=Triangulation(points))
        held = arrays["held_on_palm"]
        if not held.any() and region.volume == 0:
            print(f"\n{case.name}: nothing to check (method 1 holds nothing, method 3's region is empty)")
            continue
        print(f"\n{case.name}: method 1 holds {int(held.sum())} starts; method 3 region {region.volume * 1e6:.1f} cm3 (every element, failed starts too)")
        checks = rest_checks(design, case.radius, arrays["final_position"], held, region, friction=case.friction,
                             nthread=args.threads, symmetry_break=SYMMETRY_BREAK, rests=args.rests, seats=args.seats)
        for check in checks.method1_rests:
            print(f"  method 1 rest {np.round(check.position * 1e3, 1)} mm ({check.weight:.0f} starts): method 3 "
                  f"{check.along_palm:6.2f} N along the palm, {check.into_palm:6.2f} N into it (status {check.status})")
        for check in checks.method3_seats:
            print(f"  method 3 seat {np.round(check.position * 1e3, 1)} mm (basin {check.weight * 1e6:.1f} cm3): "
                  f"method 1 {check.outcome}{', at rest on the palm' if check.held_on_palm else ''}")
        held_total += checks.seats_held
        seats_total += len(checks.method3_seats)
        print(f"  ({time.perf_counter() - t0:.1f} s)")
    print(f"\nmethod 1 holds the sphere released at {held_total} of {seats_total} of method 3's seats")


if __name__ == "__main__":
    main()
