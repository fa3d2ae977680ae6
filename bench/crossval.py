"""Cross-validation benchmark: method 3's region against method 1 (the direct test), case by case.

Usage::

    python bench/crossval.py                                   # examples/crossval_suite.toml, its 10 mm grid
    python bench/crossval.py examples/crossval_holdout.toml    # designs the suite does not contain
    python bench/crossval.py --spacing 20mm --json out.json    # a coarser grid; write every number
    python bench/crossval.py --quasi-static --reuse out/crossval   # also method 1's quasi-static mode; keep and
                                                               # reuse each case's simulations in out/crossval

Prints per case: method 1 and method 3 volumes, their Jaccard, method 3's precision and recall
against method 1, and where they disagree (near the palm, at the edge of reach, between fingers,
in front of a finger), for three readings of method 3: the stable goal at full tension (the
default), the paper's goal, and the stable goal followed along the tension ramp. Then the median
Jaccard per reading, frictionless and with friction (cases where both regions are empty have no
Jaccard: nothing to compare). With ``--quasi-static`` the same readings against method 1's
quasi-static mode, and method 1 in water against method 1 quasi-static (how far the reference's
own answer moves with its loading path).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def fmt(value: float, digits: int = 3) -> str:
    return "n/a" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}g}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("suite", nargs="?", default=str(ROOT / "examples" / "crossval_suite.toml"))
    parser.add_argument("--spacing", help="grid spacing instead of the suite's, e.g. 20mm")
    parser.add_argument("--threads", type=int, default=2, help="MuJoCo batch threads")
    parser.add_argument("--json", help="write every number to this file")
    parser.add_argument("--dump", help="write each case's simulated arrays to DIR/case-N.npz (run_case's dump)")
    parser.add_argument("--reuse", help="DIR of an earlier --dump: reuse each case's arrays (same case, grid and "
                        "settings only), simulate what is missing, and write them back")
    parser.add_argument("--quasi-static", action="store_true", help="also run method 1 in its quasi-static mode")
    args = parser.parse_args()

    import dataclasses

    from handeval.design.units import parse_scalar
    from handeval.methods.crossval import load_suite, run_case, suite_summary

    grid, cases = load_suite(args.suite)
    if args.spacing:
        grid = dataclasses.replace(grid, spacing=parse_scalar(args.spacing, "length", "--spacing"))
    print(f"machine: {platform.node()} {platform.machine()}, {os.cpu_count()} CPUs, {time.strftime('%Y-%m-%d %H:%M')}, "
          f"load {os.getloadavg()[0]:.1f}")
    print(f"suite {args.suite}: {len(cases)} cases, grid {grid.spacing * 1e3:g} mm, |x|,|y| <= {grid.half_width * 1e3:g} mm, "
          f"height {grid.height * 1e3:g} mm")
    results = []
    for case in cases:
        dump = reuse = None
        folder = args.dump or args.reuse
        if folder:
            Path(folder).mkdir(parents=True, exist_ok=True)
            dump = Path(folder) / f"case-{len(results)}.npz"
            reuse = dump if args.reuse else None
        res = run_case(case, grid, nthread=args.threads, dump=dump, reuse=reuse, quasi_static=args.quasi_static)
        results.append(res)
        outcomes = ", ".join(f"{k} {v}" for k, v in res["method1_outcomes"].items() if v)
        spent = ", ".join(f"{k} {v:.0f} s" for k, v in res["seconds"].items()) or "all reused"
        print(f"\n{res['name']}: {res['points']} points ({res['simulated_starts']} simulated), method 1: {outcomes}; "
              f"{spent}")
        for label, against in (("readings", ""), ("readings_quasi_static", " vs quasi-static m1")):
            for reading, r in res.get(label, {}).items():
                jac = "nothing to compare" if r["nothing_to_compare"] else fmt(r["jaccard"])
                only3 = ", ".join(f"{k} {fmt(v)}" for k, v in r["method3_only_cm3"].items() if v > 0) or "-"
                only1 = ", ".join(f"{k} {fmt(v)}" for k, v in r["method1_only_cm3"].items() if v > 0) or "-"
                print(f"  {reading + against:32s} m1 {fmt(r['method1_volume_cm3'])} cm3, m3 {fmt(r['method3_volume_cm3'])} "
                      f"cm3, Jaccard {jac}, precision {fmt(r['precision'])}, recall {fmt(r['recall'])}; "
                      f"m3 only: {only3}; m1 only: {only1}")
        for goal, r in res.get("method1_modes", {}).items():
            jac = "nothing to compare" if r["nothing_to_compare"] else fmt(r["jaccard"])
            print(f"  method 1 water vs quasi-static, {goal} goal: {fmt(r['water_cm3'])} / {fmt(r['quasi_static_cm3'])} "
                  f"cm3, Jaccard {jac}")
    summary = suite_summary(results)
    print("\nmedian Jaccard (cases with something to compare):")
    for reading, per in summary.items():
        parts = [f"{label} {fmt(v['median_jaccard'])} ({v['cases'] - v['nothing_to_compare']} of {v['cases']} cases)"
                 for label, v in per.items()]
        print(f"  {reading:32s} " + "; ".join(parts))
    if args.json:
        Path(args.json).write_text(json.dumps({"grid": dataclasses.asdict(grid), "cases": results, "summary": summary},
                                              indent=1, allow_nan=True))


if __name__ == "__main__":
    main()
