"""Benchmarks of handeval.optimize (issue 12). Each part prints its figures.

(a) layout only: theta in [90, 180] deg, s in [0, 100] mm, the paper finger, four radii. The dense grid
    (5 deg x 2.5 mm: 19 x 41 = 779 layouts) against TPE with at most a tenth of its evaluations, at the
    same resolution; passes when the optimiser's best is within 2 % of the grid's.
(b) whole design: layout + link lengths (total length <= 140 mm) + pulley radii + stiffness + phalanx
    diameter. TPE, CMA-ES and random search at an equal budget of finger designs (inner layout search),
    the joint search (all parameters in one space) beside the nested one, and the TPE winner confirmed
    against the Table III finger at its best grid layout.
(c) the cost of one finger-design evaluation (four radii, quick) against one layout evaluation.

    python bench/optimize.py [--part a,b,c] [--resolution quick] [--workers N] [--trials-b N] [--inner-b N] [--joint]
                             [--confirm quick]

Each part runs in a fresh temporary store (nothing cached from earlier runs) unless --store DIR is given.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DESIGN = ROOT / "examples" / "paper_hand.toml"
RADII = "20, 30, 40, 50 mm"

LAYOUT_PROBLEM = """
name = "bench_layout"
design = "{design}"
[parameters]
"layout.theta" = "90:180{theta_step} deg"
"layout.spacing" = "0:100{s_step} mm"
[objective]
object_radii = "{radii}"
goal = "{goal}"
[search]
sampler = "{sampler}"
seed = {seed}
trials = {trials}
parallel = 4
resolution = "{resolution}"
"""

WHOLE_PROBLEM = """
name = "bench_whole_{sampler}_{mode}"
design = "{design}"
[parameters]
"layout.theta" = "90:180 deg"
"layout.spacing" = "0:100 mm"
"finger.phalanges[0].length" = "40:75 mm"
"finger.phalanges[1].length" = "25:55 mm"
"finger.phalanges[2].length" = "15:40 mm"
"finger.joints[0].pulley_radius" = "8:16 mm"
"finger.joints[1].pulley_radius" = "5:12 mm"
"finger.joints[2].pulley_radius" = "2:6 mm"
"finger.joints[*].stiffness" = "0.05:0.2 N*m/rad"
"finger.phalanges[*].diameter" = "6:16 mm"
[objective]
object_radii = "{radii}"
[constraints]
total_length_max = "140 mm"
[search]
sampler = "{sampler}"
seed = 0
trials = {trials}
parallel = 2
resolution = "{resolution}"
confirm_resolution = "{confirm}"
confirm_top = 2
layout_search = "{mode}"
inner_trials = {inner}
whole_hand = false
direct_test = false
"""


def problem(template: str, **values):
    from handeval.optimize.problem import problem_from_dict

    text = template.format(design=DESIGN, radii=RADII, **values)
    return problem_from_dict(tomllib.loads(text), ROOT, source=text)


def session(store: Path, workers: int | None):
    from handeval.study import open_study

    return open_study(store, name="bench-optimize", workers=workers, quiet=True)


def header() -> None:
    load = os.getloadavg()
    print(f"machine: {platform.node()}, {os.cpu_count()} CPUs, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")


def part_a(base: Path, args) -> None:
    from handeval.design.layout import paper_layout
    from handeval.optimize.constraints import layout_violations
    from handeval.optimize.evaluate import Evaluator
    from handeval.optimize.search import normalisation_used, objective_value, reference_volumes, run_search

    thetas = [math.radians(90 + 5 * k) for k in range(19)]
    spacings = [2.5e-3 * k for k in range(41)]
    grid_n = len(thetas) * len(spacings)
    budget = grid_n // 10
    prob = layout_problem(args, sampler="tpe", trials=budget)
    with session(base / "store", args.workers) as s:
        evaluator = Evaluator(prob, prob.search.resolution, s)
        start = time.perf_counter()
        reference = reference_volumes(prob, evaluator)
        layouts = [prob.design.replace(fingers=paper_layout(t, sp)) for t in thetas for sp in spacings]
        feasible = [d for d in layouts if not layout_violations(d, prob.constraints)]
        fields_start = time.perf_counter()
        volumes = evaluator.evaluate(feasible, stage="grid layouts")
        grid_s = time.perf_counter() - start
        scored = [(objective_value(prob, v, reference), d) for v, d in zip(volumes, feasible) if v is not None]
        grid_best, grid_design = max(scored, key=lambda x: x[0])
        from handeval.study.sweep import paper_layout_of

        gt, gs = paper_layout_of(grid_design)
        print(f"(a) grid: {grid_n} layouts ({len(feasible)} feasible, {grid_n - len(feasible)} with fingers touching "
              f"at rest), {len(feasible) * len(prob.objective.radii)} layout evaluations, {grid_s:.1f} s "
              f"(of which fields and reference {fields_start - start:.1f} s); best objective {grid_best:.4f} at "
              f"theta {math.degrees(gt):.0f} deg, s {gs * 1e3:.1f} mm; goal {prob.objective.goal}, normalised by "
              f"{normalisation_used(prob, reference)}; load average {os.getloadavg()[0]:.1f}", flush=True)
        landscape(scored, grid_best, thetas, spacings)
        for space in args.spaces.split(","):
            for sampler in args.samplers.split(","):
                passed = []
                for seed in args.seeds:
                    p = layout_problem(args, sampler=sampler, trials=budget, seed=seed, lattice=space == "lattice")
                    start = time.perf_counter()
                    result = run_search(p, base / f"a_{space}_{sampler}_{seed}", s)
                    wall = time.perf_counter() - start
                    best = result.best
                    evaluations = sum(t.feasible for t in result.trials) * len(prob.objective.radii)
                    reached = next((i + 1 for i, v in enumerate(result.best_so_far()) if v >= 0.98 * grid_best), None)
                    passed.append(best.value >= 0.98 * grid_best)
                    print(f"(a) {space} {sampler} seed {seed}: {len(result.trials)} trials (1/{grid_n / len(result.trials):.1f} "
                          f"of the grid), {evaluations} layout evaluations, {wall:.1f} s; best {best.value:.4f} = "
                          f"{best.value / grid_best:.4f} x the grid's at theta {math.degrees(best.params['layout.theta']):.1f} "
                          f"deg, s {best.params['layout.spacing'] * 1e3:.1f} mm; within 2 % after "
                          f"{reached if reached else 'never'} trials -> {'PASS' if passed[-1] else 'FAIL'}", flush=True)
                if len(args.seeds) > 1:
                    print(f"(a) {space} {sampler}: within 2 % of the grid's best with {sum(passed)} of {len(passed)} seeds")


def layout_problem(args, *, sampler: str, trials: int, seed: int = 0, lattice: bool = False):
    """(a)'s problem; ``lattice``: theta and s stepped as the dense grid (the search sees only grid nodes)."""
    return problem(LAYOUT_PROBLEM, sampler=sampler, trials=trials, resolution=args.resolution, goal=args.goal, seed=seed,
                   theta_step=":5" if lattice else "", s_step=":2.5" if lattice else "")


def landscape(scored, best: float, thetas, spacings) -> None:
    """How the grid's objective is shaped: zeros, how many nodes are near the best, how rough it is."""
    import statistics

    from handeval.study.sweep import paper_layout_of

    value = {}
    for v, d in scored:
        t, sp = paper_layout_of(d)
        value[(round(math.degrees(t)), round(sp * 1e4))] = v
    ds = round(1e4 * (spacings[1] - spacings[0]))
    steps = [abs(value[(t, s + ds)] - v) / max(v, value[(t, s + ds)]) for (t, s), v in value.items()
             if (t, s + ds) in value and min(v, value[(t, s + ds)]) > 0.1 * best]
    print(f"(a) grid landscape: {sum(v == 0 for v in value.values())} of {len(value)} feasible layouts score 0; "
          f"{sum(v >= 0.98 * best for v in value.values())} within 2 % of the best, "
          f"{sum(v >= 0.9 * best for v in value.values())} within 10 %; between neighbours 2.5 mm apart in s (both above "
          f"a tenth of the best) the objective changes by {statistics.median(steps):.0%} (median of {len(steps)})"
          if steps else "(a) grid landscape: too few non-zero neighbours to measure", flush=True)


def part_c(base: Path, args) -> None:
    from handeval.optimize.evaluate import Evaluator

    prob = layout_problem(args, sampler="tpe", trials=1)
    with session(base / "store_c", args.workers) as s:
        evaluator = Evaluator(prob, prob.search.resolution, s)
        start = time.perf_counter()
        evaluator.triangulation
        tri_s = time.perf_counter() - start
        start = time.perf_counter()
        keys = evaluator.load_fields([prob.design])
        field_s = time.perf_counter() - start
        start = time.perf_counter()
        evaluator.volumes([prob.design], keys, stage="one layout")
        layout_s = time.perf_counter() - start
        from handeval.design.layout import paper_layout

        designs = [prob.design.replace(fingers=paper_layout(math.radians(t), 0.04)) for t in range(100, 180, 5)]
        start = time.perf_counter()
        evaluator.volumes(designs, keys * len(designs), stage="16 layouts")
        batch_s = (time.perf_counter() - start) / len(designs)
    points = sum(int(r["points_computed"]) for r in evaluator.field_summaries)
    n = len(prob.objective.radii)
    print(f"(c) one finger design, {n} radii, {args.resolution}: fields {field_s:.1f} s ({points} simulated points), "
          f"then superposition + region {layout_s:.2f} s for its {n} radii (one layout), {batch_s:.2f} s per layout "
          f"in a batch of 16; triangulation of {len(evaluator.hand_points)} hand points (once) {tri_s:.1f} s; "
          f"a finger design costs {field_s / batch_s:.0f} layouts")


def part_b(base: Path, args) -> None:
    """TPE, then random search at the same budget, then the TPE winner's confirmation, then CMA-ES (and the joint
    search): each line printed as it ends, so a run cut short still reports the first comparisons."""
    from handeval.optimize.confirm import confirm
    from handeval.optimize.search import run_search

    with session(base / "store_b", args.workers) as s:
        runs = [("tpe", "inner"), ("random", "inner"), ("confirm", ""), ("cmaes", "inner")]
        for sampler, mode in runs + ([("tpe", "joint")] if args.joint else []):
            if sampler == "confirm":
                prob = problem(WHOLE_PROBLEM, sampler="tpe", mode="inner", trials=args.trials_b, resolution=args.resolution,
                               confirm=args.confirm, inner=args.inner_b)
                start = time.perf_counter()
                c = confirm(prob, run_search(prob, base / "b_tpe_inner", s), s)
                print_confirmation(c, args.confirm, time.perf_counter() - start)
                continue
            prob = problem(WHOLE_PROBLEM, sampler=sampler, mode=mode, trials=args.trials_b, resolution=args.resolution,
                           confirm=args.confirm, inner=args.inner_b)
            start, cpu = time.perf_counter(), time.process_time()
            result = run_search(prob, base / f"b_{sampler}_{mode}", s)
            wall = time.perf_counter() - start
            best = result.best
            feasible = sum(t.feasible for t in result.trials)
            print(f"(b) {sampler} {mode}: {len(result.trials)} trials ({feasible} feasible), "
                  f"{sum(t.layouts for t in result.trials)} layouts, {wall:.1f} s wall ({time.process_time() - cpu:.1f} s "
                  f"CPU in this process); best objective {best.value if best else float('nan'):.4f}"
                  f"; best so far "
                  f"{' '.join(f'{v:.3g}' for v in result.best_so_far())}; load average {os.getloadavg()[0]:.1f}",
                  flush=True)
            if best is not None:
                print(f"(b) {sampler} {mode} best: " + ", ".join(f"{k} {v:.4g}" for k, v in best.params.items()), flush=True)


def print_confirmation(c, resolution: str, wall: float) -> None:
    w, b = c.winner, c.baseline
    for cand in c.candidates:
        print(f"(b) candidate {cand.label}: search {cand.search_value:.4f}, confirmed {cand.confirmed_value:.4f}")
    print(f"(b) baseline {b.label}: {b.confirmed_value:.4f}")
    gain = w.confirmed_value / b.confirmed_value - 1 if b.confirmed_value > 0 else math.inf
    print(f"(b) confirmation at {resolution} ({wall:.1f} s): winner {w.label} {w.confirmed_value:.4f} "
          f"({w.method}) vs {b.label} {b.confirmed_value:.4f}: {gain:+.1%}; "
          f"{'; '.join(c.demotions) or 'no demotion'}", flush=True)


def _layout(design) -> str:
    from handeval.study.sweep import paper_layout_of

    layout = paper_layout_of(design)
    return "not the paper's layout" if layout is None else f"theta {math.degrees(layout[0]):.1f} deg, s {layout[1] * 1e3:.1f} mm"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--part", default="a,c", help="comma-separated parts: a, b, c")
    parser.add_argument("--resolution", default="quick")
    parser.add_argument("--confirm", default="quick", help="(b) confirmation resolution")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--trials-b", type=int, default=24, help="(b) finger designs per search")
    parser.add_argument("--goal", default="stable", help="(a, c) the acquisition measure: stable (default) or paper")
    parser.add_argument("--seeds", type=lambda text: [int(x) for x in text.split(",")], default=[0],
                        help="(a) comma-separated search seeds (a success rate over several)")
    parser.add_argument("--spaces", default="continuous",
                        help="(a) comma-separated: continuous (the box), lattice (the grid's own nodes only)")
    parser.add_argument("--samplers", default="tpe,cmaes,random", help="(a) comma-separated samplers")
    parser.add_argument("--inner-b", type=int, default=16, help="(b) layouts per finger design (inner search)")
    parser.add_argument("--joint", action="store_true", help="(b) also the joint search (every parameter in one space)")
    parser.add_argument("--store", type=Path, default=None, help="keep the stores here (default: a temporary folder)")
    args = parser.parse_args()
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    header()
    with tempfile.TemporaryDirectory(prefix="handeval-bench-optimize-") as tmp:
        base = args.store or Path(tmp)
        for part in args.part.split(","):
            {"a": part_a, "b": part_b, "c": part_c}[part.strip()](base, args)
    header()


if __name__ == "__main__":
    main()
