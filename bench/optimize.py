"""Benchmarks of handeval.optimize (issue 12). Each part prints its figures.

(a) layout only: theta in [90, 180] deg, s in [0, 100] mm, the paper finger, four radii. The dense grid
    (5 deg x 2.5 mm: 19 x 41 = 779 layouts) against TPE, CMA-ES and random search with 64 trials (at most a
    tenth of its evaluations), at the same resolution, in the continuous box and on the grid's own lattice (whose
    trials read the grid's values); passes as stated when the optimiser's best is within 2 % of the grid's. Also:
    the grid's landscape, and each method's best layouts measured at --rotations rotations of the hand about the
    palm axis (a physical no-op; the spread is the discretisation's), the best mean being its pick, against the
    grid's pick made the same way. --grid-from reads an earlier run's grid.csv (checked on 16 nodes).
(b) whole design: layout + link lengths (total length <= 140 mm) + pulley radii + stiffness + phalanx
    diameter. TPE, CMA-ES and random search at an equal budget of finger designs (inner layout search),
    the joint search (all parameters in one space) beside the nested one, and the TPE winner confirmed
    against the Table III finger at its best grid layout: at --confirm (fine) by superposition over 4
    rotations, the whole-hand field (at the search resolution where the confirmation grid is too large), the
    direct test on starts drawn from each region (--direct-starts-b); every part's wall and CPU time.
(c) the cost of one finger-design evaluation (four radii, quick; the session's first and a second one) against
    one layout evaluation, with the search's layout task and the study's.

(w) the whole-hand field near the superposed region (the confirmation's default scope) against every hand point, at
    --resolution, on (b)'s top TPE trial and the Table III finger at its best baseline layout (after (b), same --store).

    python bench/optimize.py [--part a,b,c,w] [--resolution quick] [--workers N] [--trials-b N] [--inner-b N] [--joint]
                             [--confirm fine] [--field-engine auto] [--engine-b auto] [--confirm-engine-b auto]
                             [--whole-hand-b on] [--direct-b on] [--direct-starts-b region] [--direct-samples-b 32]
                             [--direct-spacing-b 20] [--baseline-pick-b search]
                             [--seeds 0] [--lattice-seeds 0,1,2] [--spaces lattice,continuous] [--samplers ...]
                             [--rotations 8] [--confirm-top 2] [--grid-from FILE] [--store DIR] [--radii-w "20, 30 mm"]

Every part computes its fields with the tool's default engine (auto: the exact statics for these frictionless,
gravity-free fingers) unless told otherwise; before the grazing-contact fix of 2026-12-19 (8ec6355) (a) and the
confirmation used MuJoCo's.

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
field_engine = "{engine}"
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
whole_hand = {whole_hand}
direct_test = {direct}
direct_spacing = "{direct_spacing} mm"
direct_starts = "{direct_starts}"
direct_samples = {direct_samples}
baseline_pick = "{baseline_pick}"
field_engine = "{engine}"
confirm_field_engine = "{confirm_engine}"
"""


def design_with(design, values):
    from handeval.optimize.problem import design_with as with_values

    return with_values(design, values)


def problem(template: str, **values):
    from handeval.optimize.problem import problem_from_dict

    text = template.format(design=DESIGN, radii=values.pop("radii", RADII), **values)
    return problem_from_dict(tomllib.loads(text), ROOT, source=text)


def session(store: Path, workers: int | None):
    from handeval.study import open_study

    return open_study(store, name="bench-optimize", workers=workers, quiet=True)


def header() -> None:
    load = os.getloadavg()
    print(f"machine: {platform.node()}, {os.cpu_count()} CPUs, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")


def part_a(base: Path, args) -> None:
    from handeval.optimize.constraints import layout_violations
    from handeval.optimize.evaluate import Evaluator
    from handeval.optimize.search import normalisation_used, objective_value, reference_volumes, run_search

    lattice = layout_problem(args, sampler="tpe", trials=1, lattice=True)
    theta_p, s_p = lattice.parameters  # the grid's nodes are the lattice's, bit for bit (shared stored results)
    thetas = [theta_p.value(k) for k in range(theta_p.steps + 1)]
    spacings = [s_p.value(k) for k in range(s_p.steps + 1)]
    grid_n = len(thetas) * len(spacings)
    prob = layout_problem(args, sampler="tpe", trials=1)
    with session(base / "store", args.workers) as s:
        evaluator = Evaluator(prob, prob.search.resolution, s)
        start, cpu = time.perf_counter(), time.process_time()
        reference = reference_volumes(prob, evaluator)
        layouts = [design_with(prob.design, {"layout.theta": t, "layout.spacing": sp}) for t in thetas for sp in spacings]
        feasible = [d for d in layouts if not layout_violations(d, prob.constraints)]
        if args.grid_from:
            volumes = grid_from(args.grid_from, feasible, prob, evaluator, args.goal)
        else:
            volumes = evaluator.evaluate(feasible, stage="grid layouts")
            write_grid(base / "grid.csv", feasible, volumes, args.goal)
        grid_s = time.perf_counter() - start
        lookup = GridLookup(feasible, volumes)
        scored = [(objective_value(prob, v, reference), d) for v, d in zip(volumes, feasible) if v is not None]
        scored.sort(key=lambda x: -x[0])
        grid_best, grid_design = scored[0]
        evaluations = len(feasible) * len(prob.objective.radii)
        budget = len(feasible) // 10  # trials; each costs at most one feasible layout: <= 1/10 of the grid's evaluations
        print(f"(a) grid: {grid_n} layouts ({len(feasible)} feasible, {grid_n - len(feasible)} with fingers touching "
              f"at rest), {evaluations} layout evaluations, {grid_s:.1f} s wall ({time.process_time() - cpu:.1f} s CPU "
              f"in this process); best objective {grid_best:.4f} at {_layout(grid_design)}; goal {prob.objective.goal}, "
              f"normalised by {normalisation_used(prob, reference)}, field engine {args.field_engine}; load average "
              f"{os.getloadavg()[0]:.1f}", flush=True)
        landscape(scored, grid_best, thetas, spacings)
        # the same hand turned about the palm axis on the same hand points: what the discretisation alone does
        k = args.rotations
        top = [d for _, d in scored[: args.confirm_top]]
        grid_pick = rotation_confirm(prob, evaluator, reference, top, k, "grid")
        rows = []
        for space in args.spaces.split(","):
            for sampler in args.samplers.split(","):
                for seed in (args.lattice_seeds or args.seeds) if space == "lattice" else args.seeds:
                    p = layout_problem(args, sampler=sampler, trials=budget, seed=seed, lattice=space == "lattice")
                    start = time.perf_counter()
                    # on the lattice every trial is a grid node: its value is the grid's (GridLookup), not recomputed
                    result = run_search(p, base / f"a_{space}_{sampler}_{seed}", s,
                                        evaluator=lookup if space == "lattice" else evaluator)
                    wall = time.perf_counter() - start
                    best = result.best
                    used = sum(t.feasible for t in result.trials) * len(prob.objective.radii)
                    reached = next((i + 1 for i, v in enumerate(result.best_so_far()) if v >= 0.98 * grid_best), None)
                    stated = best.value >= 0.98 * grid_best
                    ranked = sorted((t for t in result.trials if t.feasible), key=lambda t: (-t.value, t.number))
                    picks, seen = [], set()
                    for t in ranked:
                        key = (round(t.params["layout.theta"], 12), round(t.params["layout.spacing"], 12))
                        if key not in seen:
                            seen.add(key)
                            picks.append(design_with(prob.design, t.params))
                        if len(picks) == args.confirm_top:
                            break
                    pick = rotation_confirm(prob, evaluator, reference, picks, k, f"{space} {sampler} seed {seed}")
                    aware = pick[0] >= 0.98 * grid_pick[0]
                    rows.append((space, sampler, stated, aware))
                    print(f"(a) {space} {sampler} seed {seed}: {len(result.trials)} trials, {used} layout evaluations "
                          f"(1/{evaluations / used:.1f} of the grid's), {wall:.1f} s; best {best.value:.4f} = "
                          f"{best.value / grid_best:.4f} x the grid's best at {_layout(design_with(prob.design, best.params))}; "
                          f"within 2 % after {reached if reached else 'never'} trials -> {'PASS' if stated else 'FAIL'} "
                          f"(as stated); its pick over {k} rotations {pick[0]:.4f} = {pick[0] / grid_pick[0]:.3f} x the "
                          f"grid's pick -> {'PASS' if aware else 'FAIL'} (rotation mean); load average "
                          f"{os.getloadavg()[0]:.1f}", flush=True)
        for space in args.spaces.split(","):
            for sampler in args.samplers.split(","):
                mine = [r for r in rows if r[0] == space and r[1] == sampler]
                print(f"(a) {space} {sampler}: within 2 % of the grid's best with {sum(r[2] for r in mine)} of "
                      f"{len(mine)} seeds as stated; {sum(r[3] for r in mine)} of {len(mine)} by the rotation mean")


def _node(design) -> tuple[int, int]:
    from handeval.study.sweep import paper_layout_of

    t, sp = paper_layout_of(design)
    return round(math.degrees(t) * 1000), round(sp * 1e6)  # millidegrees, micrometres


class GridLookup:
    """Stands for the evaluator on the lattice: a node's volumes are the grid's (the same designs, bit for bit)."""

    field_summaries: list = []

    def __init__(self, designs, volumes):
        self.table = {_node(d): v for d, v in zip(designs, volumes)}

    def evaluate(self, designs, stage: str = ""):
        return [self.table[_node(d)] for d in designs]


def write_grid(path: Path, designs, volumes, goal: str) -> None:
    """The grid's volumes, one row per (layout, radius): theta (deg), s (mm), r_mm, <goal>_cm3."""
    import csv

    from handeval.study.sweep import paper_layout_of

    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["theta", "s", "r_mm", f"{goal}_cm3"])
        for d, v in zip(designs, volumes):
            t, sp = paper_layout_of(d)
            for r, x in (v or {}).items():
                w.writerow([repr(math.degrees(t)), repr(sp * 1e3), repr(r * 1e3), repr(x * 1e6)])


def grid_from(path: Path, designs, prob, evaluator, goal: str):
    """The grid's volumes from an earlier run's CSV (write_grid's columns), checked: 16 seeded random nodes are
    evaluated again and must give the same volumes (else the CSV is refused: another code or engine made it)."""
    import csv
    import random

    table: dict = {}
    for row in csv.DictReader(open(path)):
        key = (round(float(row["theta"]) * 1000), round(float(row["s"]) * 1000))
        table.setdefault(key, {})[round(float(row["r_mm"]) * 1e-3, 9)] = float(row[f"{goal}_cm3"])
    radii = prob.objective.radii
    volumes, cm3 = [], []  # m^3 for the objective; cm^3 as written, to compare with a fresh evaluation
    for d in designs:
        entry = table.get(_node(d))
        if entry is None or set(entry) != {round(r, 9) for r in radii}:
            raise SystemExit(f"--grid-from {path}: no row for every radius at {_layout(d)}")
        volumes.append({r: entry[round(r, 9)] * 1e-6 for r in radii})
        cm3.append({r: entry[round(r, 9)] for r in radii})
    check = random.Random(0).sample(range(len(designs)), 16)
    fresh = evaluator.evaluate([designs[i] for i in check], stage="grid check")
    bad = [i for i, v in zip(check, fresh) if v is None or any(v[r] * 1e6 != cm3[i][r] for r in radii)]
    print(f"(a) grid read from {path}: {len(designs)} layouts; 16 seeded random nodes evaluated again: "
          f"{16 - len(bad)} identical", flush=True)
    if bad:
        raise SystemExit(f"--grid-from {path}: {len(bad)} of 16 nodes differ (e.g. {_layout(designs[bad[0]])}): "
                         "computed by other code or another engine")
    return volumes


def rotation_confirm(prob, evaluator, reference, designs, count: int, label: str) -> tuple[float, object]:
    """Each design's objective averaged over ``count`` rotations of the hand; prints them; the best (mean, design)."""
    import statistics

    from handeval.optimize.evaluate import rotation_volumes
    from handeval.optimize.search import objective_value

    start = time.perf_counter()
    out = []
    for design, vols in zip(designs, rotation_volumes(evaluator, designs, count)):
        values = [objective_value(prob, v, reference) for v in vols if v is not None]
        mean = statistics.fmean(values)
        out.append((mean, design))
        spread = statistics.stdev(values) / mean if mean > 0 and len(values) > 1 else math.nan
        print(f"(a)   {label}: {_layout(design)}: {' '.join(f'{v:.3f}' for v in values)}; mean {mean:.4f}, "
              f"sd/mean {spread:.0%}, as searched (0 deg) {values[0]:.4f}", flush=True)
    best = max(out, key=lambda x: x[0])
    print(f"(a)   {label}: pick {_layout(best[1])}, rotation mean {best[0]:.4f} ({len(designs) * count} layouts, "
          f"{time.perf_counter() - start:.1f} s)", flush=True)
    return best


def layout_problem(args, *, sampler: str, trials: int, seed: int = 0, lattice: bool = False):
    """(a)'s problem; ``lattice``: theta and s stepped as the dense grid (the search sees only grid nodes)."""
    return problem(LAYOUT_PROBLEM, sampler=sampler, trials=trials, resolution=args.resolution, goal=args.goal, seed=seed,
                   theta_step=":5" if lattice else "", s_step=":2.5" if lattice else "", engine=args.field_engine,
                   radii=args.radii)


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
    top = sorted(value.items(), key=lambda kv: -kv[1])[:6]
    print("(a) grid's best nodes: " + "; ".join(f"{v:.3f} at {t} deg, {sp / 10:g} mm" for (t, sp), v in top), flush=True)
    print(f"(a) grid landscape: {sum(v == 0 for v in value.values())} of {len(value)} feasible layouts score 0; "
          f"{sum(v >= 0.98 * best for v in value.values())} within 2 % of the best, "
          f"{sum(v >= 0.9 * best for v in value.values())} within 10 %; between neighbours 2.5 mm apart in s (both above "
          f"a tenth of the best) the objective changes by {statistics.median(steps):.0%} (median of {len(steps)})"
          if steps else "(a) grid landscape: too few non-zero neighbours to measure", flush=True)


def part_c(base: Path, args) -> None:
    from handeval.design.layout import paper_layout
    from handeval.optimize.evaluate import Evaluator
    from handeval.study.runner import layout_task

    prob = layout_problem(args, sampler="tpe", trials=1)
    n = len(prob.objective.radii)
    with session(base / "store_c", args.workers) as s:
        evaluator = Evaluator(prob, prob.search.resolution, s)
        start = time.perf_counter()
        evaluator.triangulation
        tri_s = time.perf_counter() - start
        start, cpu = time.perf_counter(), time.process_time()
        keys = evaluator.load_fields([prob.design])
        field_s, field_cpu = time.perf_counter() - start, time.process_time() - cpu
        # a second finger design in the same session (its workers warm: what a search's next finger design costs)
        from handeval.optimize.problem import design_with as with_values

        other = with_values(prob.design, {"finger.phalanges[*].diameter": 0.011})
        start = time.perf_counter()
        evaluator.load_fields([other])
        warm_s = time.perf_counter() - start
        keys = evaluator.load_fields([prob.design])
        designs = [prob.design.replace(fingers=paper_layout(math.radians(t), 0.04)) for t in range(100, 180, 5)]
        per_layout = {}
        for name, task in (("objective", evaluator.task), ("study", layout_task)):  # the search's task, the study's
            evaluator.task = task
            start = time.perf_counter()
            vols = evaluator.volumes(designs, keys * len(designs), stage=f"16 layouts, {name} task")
            per_layout[name] = ((time.perf_counter() - start) / len(designs), vols)
    (objective_s, v_objective), (study_s, v_study) = per_layout["objective"], per_layout["study"]
    same = v_objective == v_study
    points = int(evaluator.field_summaries[0]["points_computed"])
    print(f"(c) one finger design, {n} radii, {args.resolution}, field engine {args.field_engine}: fields {field_s:.1f} s "
          f"wall ({points} simulated points; {field_cpu:.1f} s CPU in this process; the first in the session), another "
          f"finger design's (diameter 11 mm) in the same session {warm_s:.1f} s, then per layout (its {n} radii, in a "
          f"batch of 16) {objective_s:.2f} s with the search's task (the objective's goal only) against {study_s:.2f} s "
          f"with the study's (both goals and the finger-contact test): {study_s / objective_s:.2f} x; volumes "
          f"{'identical' if same else 'DIFFERENT'}; triangulation of {len(evaluator.hand_points)} hand points (once) "
          f"{tri_s:.1f} s; a finger design's fields cost {field_s / objective_s:.0f} layouts; load average "
          f"{os.getloadavg()[0]:.1f}", flush=True)


def whole_problem(args, sampler: str, mode: str = "inner"):
    return problem(WHOLE_PROBLEM, sampler=sampler, mode=mode, trials=args.trials_b, resolution=args.resolution,
                   confirm=args.confirm, inner=args.inner_b, engine=args.engine_b, confirm_engine=args.confirm_engine_b,
                   whole_hand=str(args.whole_hand_b).lower(), direct=str(args.direct_b).lower(),
                   direct_spacing=args.direct_spacing_b, baseline_pick=args.baseline_pick_b,
                   direct_starts=args.direct_starts_b, direct_samples=args.direct_samples_b)


def part_b(base: Path, args) -> None:
    """TPE, then random search at the same budget, then CMA-ES, then the TPE winner's confirmation (and the joint
    search): each line printed as it ends, so a run cut short still reports the first comparisons."""
    from handeval.optimize.confirm import confirm
    from handeval.optimize.search import run_search

    parts: dict[str, tuple[float, float, float]] = {}  # wall s, CPU s of this process, load average at the end
    results = {}
    with session(base / "store_b", args.workers) as s:
        runs = [("tpe", "inner"), ("random", "inner"), ("cmaes", "inner"), ("confirm", "")]
        for sampler, mode in runs + ([("tpe", "joint")] if args.joint else []):
            if sampler == "confirm":
                prob = whole_problem(args, "tpe")
                start, cpu = time.perf_counter(), time.process_time()
                c = confirm(prob, run_search(prob, base / "b_tpe_inner", s), s)
                parts["confirmation"] = (time.perf_counter() - start, time.process_time() - cpu, os.getloadavg()[0])
                print_confirmation(c, args.confirm, parts["confirmation"][0])
                continue
            prob = whole_problem(args, sampler, mode)
            start, cpu = time.perf_counter(), time.process_time()
            result = run_search(prob, base / f"b_{sampler}_{mode}", s)
            wall, used = time.perf_counter() - start, time.process_time() - cpu
            parts[f"{sampler} {mode}"] = (wall, used, os.getloadavg()[0])
            results[(sampler, mode)] = result
            best = result.best
            feasible = sum(t.feasible for t in result.trials)
            print(f"(b) {sampler} {mode}: {len(result.trials)} trials ({feasible} feasible), "
                  f"{sum(t.layouts for t in result.trials)} layouts, {wall:.1f} s wall ({used:.1f} s "
                  f"CPU in this process; {wall / max(feasible, 1):.1f} s per feasible finger design); best objective "
                  f"{best.value if best else float('nan'):.4f}; best so far "
                  f"{' '.join(f'{v:.3g}' for v in result.best_so_far())}; load average {os.getloadavg()[0]:.1f}",
                  flush=True)
            if best is not None:
                print(f"(b) {sampler} {mode} best: " + ", ".join(f"{k} {v:.4g}" for k, v in best.params.items()), flush=True)
    random = results.get(("random", "inner"))
    if random is not None and random.best is not None:
        for key in (("tpe", "inner"), ("cmaes", "inner")):
            other = results.get(key)
            if other is None or other.best is None:
                continue
            mine, theirs = other.best_so_far(), random.best_so_far()
            ahead = sum(a > b for a, b in zip(mine, theirs))
            print(f"(b) {key[0]} against random search at equal budget ({len(mine)} finger designs each): best "
                  f"{other.best.value:.4f} against {random.best.value:.4f} = {other.best.value / random.best.value:.2f} x; "
                  f"best so far ahead after {ahead} of {len(mine)} trial counts, behind after "
                  f"{sum(a < b for a, b in zip(mine, theirs))}", flush=True)
    total = sum(p[0] for p in parts.values())
    print("(b) wall time of each part: " + "; ".join(f"{k} {w:.0f} s wall, {u:.0f} s CPU in this process (load {load:.1f})"
                                                  for k, (w, u, load) in parts.items())
          + f"; total {total:.0f} s = {total / 60:.1f} min", flush=True)


def part_w(base: Path, args) -> None:
    """The whole-hand field near the superposed region (whole_hand_scope = "region") against every hand point
    ("all"), at --resolution, on (b)'s TPE top trial and the Table III finger at its best baseline layout (picked at
    the search resolution), for --radii-w; each one's wall and CPU time and points simulated. Run after (b) with the
    same --store (its journal gives the trial)."""
    from handeval.optimize.confirm import pick_baseline, top_trials, whole_hand_selections, whole_hand_volumes
    from handeval.optimize.evaluate import Evaluator
    from handeval.optimize.problem import design_with as with_values
    from handeval.optimize.search import run_search
    from handeval.study.sweep import parse_values

    radii = parse_values(args.radii_w, "length", "--radii-w")
    with session(base / "store_b", args.workers) as s:
        prob = whole_problem(args, "tpe")
        top = top_trials(prob, run_search(prob, base / "b_tpe_inner", s))[0]
        evaluator = Evaluator(prob, prob.search.resolution, s)
        baseline, _, _ = pick_baseline(prob, evaluator, evaluator)
        margin = 2 * prob.search.resolution.hand_spacing if args.margin_w is None else args.margin_w * 1e-3
        for label, design in ((f"trial {top.number}", with_values(prob.design, dict(top.params))),
                              (f"Table III at {_layout(baseline)}", baseline)):
            for scope in args.scopes_w.split(","):
                start, cpu = time.perf_counter(), time.process_time()
                selections = whole_hand_selections(evaluator, design, radii, scope, margin)
                got, simulated, converged = whole_hand_volumes(prob, evaluator, design, selections,
                                                               margin if scope == "region" else None)
                volumes = got or {}
                wall, used = time.perf_counter() - start, time.process_time() - cpu
                sup = {r: x[3] for r, x in whole_hand_selections(evaluator, design, radii, "region", 0.0).items()}
                print(f"(w) {label}, whole hand at {prob.search.resolution.name}, scope {scope}"
                      f"{f' (margin {margin * 1e3:g} mm)' if scope == 'region' else ''}: "
                      f"{simulated} points simulated (first {sum(len(x[0]) for x in selections.values())}; "
                      f"{'converged' if converged else 'NOT converged'}) of {len(evaluator.hand_points)} per radius; "
                      f"{wall:.0f} s wall, {used:.0f} s CPU in this process; "
                      "whole / superposed cm^3: " + ", ".join(f"r = {r * 1e3:g} mm {volumes.get(r, math.nan) * 1e6:.1f}"
                                                            f"/{sup[r] * 1e6:.1f}" for r in radii)
                      + f"; load average {os.getloadavg()[0]:.1f}", flush=True)


def print_confirmation(c, resolution: str, wall: float) -> None:
    w, b = c.winner, c.baseline
    for cand in [*c.candidates, b]:
        whole = ""
        if cand.whole_hand is not None:
            whole = (f"; whole-hand field at {cand.whole_hand_resolution} ({cand.whole_hand_scope}, "
                     f"{cand.whole_hand_points} points simulated{'' if cand.whole_hand_converged else ', NOT converged'}) "
                     f"{cand.whole_hand_value:.4f} (superposition there "
                     f"{cand.whole_hand_superposed_value:.4f}; per radius whole / superposed cm^3: "
                     + ", ".join(f"{r * 1e3:g} mm {cand.whole_hand[r] * 1e6:.1f}/"
                                 f"{(cand.whole_hand_superposed or {}).get(r, math.nan) * 1e6:.1f}" for r in cand.whole_hand)
                     + ")")
        print(f"(b) {'candidate' if cand is not b else 'baseline'} {cand.label}: search {cand.search_value:.4f}, "
              f"{resolution} superposition {cand.superposed_value:.4f} (rotations: "
              f"{' '.join(f'{v:.3f}' for v in cand.rotation_values)}; per radius cm^3: "
              + ", ".join(f"{r * 1e3:g} mm {v * 1e6:.1f}" for r, v in cand.superposed.items())
              + f"), confirmed {cand.confirmed_value:.4f} ({cand.method}){whole}; {_layout(cand.design)}", flush=True)
    if c.direct is not None:
        d = c.direct
        for who in [w for w in ("candidate", "baseline") if w in d]:
            x = d[who]
            if d["starts"] == "region":
                print(f"(b) direct test (method 1) r = {d['radius_m'] * 1e3:g} mm, {who} {x['design']}: {x['starts']} starts "
                      f"drawn from method 3's region ({x['method3_volume_m3'] * 1e6:.1f} cm^3 at {resolution}), "
                      f"{x['acquired']} acquired ({x['fraction']:.0%}), {x['failed']} failed; outcomes {x.get('outcomes')}: "
                      f"method 1 confirms {x['volume_m3'] * 1e6:.1f} +- {x['stderr_m3'] * 1e6:.1f} cm^3", flush=True)
                continue
            ran = max(x["simulated"] - x["failed"], 1)
            print(f"(b) direct test (method 1) r = {d['radius_m'] * 1e3:g} mm, starts every {d['spacing_m'] * 1e3:g} mm, "
                  f"{who} {x['design']}: {x['starts']} starts ({x['simulated']} within reach simulated, {x['failed']} "
                  f"failed), {x['acquired']} acquired ({x['acquired'] / ran:.1%} of the simulated feasible), acquired "
                  f"volume {x['volume_m3'] * 1e6:.1f} cm^3 against method 3's region {x['method3_volume_m3'] * 1e6:.1f} "
                  f"cm^3 at {resolution}", flush=True)
    gain = w.confirmed_value / b.confirmed_value - 1 if b.confirmed_value > 0 else math.inf
    print(f"(b) confirmation at {resolution} ({wall:.1f} s; "
          + "; ".join(f"{k} {t[0]:.0f} s wall, {t[1]:.0f} s CPU" for k, t in c.timings.items())
          + f"): winner {w.label} {w.confirmed_value:.4f} ({w.method}) vs {b.label} {b.confirmed_value:.4f}: {gain:+.1%}; "
          f"{'; '.join(c.demotions) or 'no demotion'}; load average {os.getloadavg()[0]:.1f}", flush=True)
    if c.verdict is not None:
        print(f"(b) verdict: {c.verdict.text()}", flush=True)


def _layout(design) -> str:
    from handeval.study.sweep import paper_layout_of

    layout = paper_layout_of(design)
    return "not the paper's layout" if layout is None else f"theta {math.degrees(layout[0]):.1f} deg, s {layout[1] * 1e3:.1f} mm"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--part", default="a,c", help="comma-separated parts: a, b, c")
    parser.add_argument("--resolution", default="quick")
    parser.add_argument("--confirm", default="fine", help="(b) confirmation resolution")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--trials-b", type=int, default=24, help="(b) finger designs per search")
    parser.add_argument("--goal", default="stable", help="(a, c) the acquisition measure: stable (default) or paper")
    parser.add_argument("--seeds", type=lambda text: [int(x) for x in text.split(",")], default=[0],
                        help="(a) comma-separated search seeds (a success rate over several)")
    parser.add_argument("--lattice-seeds", type=lambda text: [int(x) for x in text.split(",")], default=None,
                        help="(a) seeds of the lattice searches (default --seeds; they cost no layout evaluation)")
    parser.add_argument("--spaces", default="continuous",
                        help="(a) comma-separated: continuous (the box), lattice (the grid's own nodes only)")
    parser.add_argument("--samplers", default="tpe,cmaes,random", help="(a) comma-separated samplers")
    parser.add_argument("--inner-b", type=int, default=16, help="(b) layouts per finger design (inner search)")
    parser.add_argument("--joint", action="store_true", help="(b) also the joint search (every parameter in one space)")
    parser.add_argument("--store", type=Path, default=None, help="keep the stores here (default: a temporary folder)")
    parser.add_argument("--field-engine", default="auto",
                        help="(a, c) finger fields' engine ([search] field_engine): auto (default: the exact statics "
                             "where it applies), statics, mujoco")
    parser.add_argument("--grid-from", type=Path, default=None,
                        help="(a) the dense grid's volumes from an earlier run's grid.csv (checked on 16 nodes)")
    parser.add_argument("--radii", default=RADII, help="(a, c) the objective's sphere radii (default the four)")
    parser.add_argument("--engine-b", default="auto", help="(b) the search's field engine (default the tool's, auto)")
    parser.add_argument("--confirm-engine-b", default="auto",
                        help="(b) the confirmation's field engine (default the tool's, auto: the exact statics)")
    parser.add_argument("--whole-hand-b", type=lambda t: t == "on", default=True,
                        help="(b) on (default) / off: the whole-hand field in the confirmation")
    parser.add_argument("--direct-b", type=lambda t: t == "on", default=True,
                        help="(b) on (default) / off: the direct test on the winner and the baseline")
    parser.add_argument("--direct-spacing-b", default="20", help="(b) the direct test's grid spacing, mm (with grid starts)")
    parser.add_argument("--direct-starts-b", default="region",
                        help="(b) the direct test's starts: region (default: samples of method 3's region) or grid")
    parser.add_argument("--direct-samples-b", type=int, default=32, help="(b) starts drawn from each region (default 32)")
    parser.add_argument("--baseline-pick-b", default="search",
                        help="(b) where the Table III finger's best grid layout is picked: search (default) or confirm")
    parser.add_argument("--rotations", type=int, default=8,
                        help="(a) rotations of the hand about the palm axis (0 to 45 deg) each pick is measured at")
    parser.add_argument("--confirm-top", type=int, default=3, help="(a) distinct best layouts of each method measured so")
    parser.add_argument("--radii-w", default="20, 30 mm", help="(w) the radii of the whole-hand comparison")
    parser.add_argument("--scopes-w", default="region,all", help="(w) the scopes compared")
    parser.add_argument("--margin-w", type=float, default=None, help="(w) the region scope's margin, mm (default two "
                        "hand spacings)")
    args = parser.parse_args()
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    header()
    with tempfile.TemporaryDirectory(prefix="handeval-bench-optimize-") as tmp:
        base = args.store or Path(tmp)
        for part in args.part.split(","):
            {"a": part_a, "b": part_b, "c": part_c, "w": part_w}[part.strip()](base, args)
    header()


if __name__ == "__main__":
    main()
