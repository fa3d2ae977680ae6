"""Benchmark of the whole-hand field: the paper hand at theta = 120 deg, s = 70 mm, a 40 mm sphere, 8 levels.

The points: a 12 mm grid over the palm disc (|xy| <= 120 mm), from 5 mm above
the object resting on the palm up to z = 153 mm (3,170 points; the object clear
of the palm). Prints points/s (wall and process CPU time, with the load average)
of ``force_field(design, finger=None)`` (the decomposed engine,
handeval.field.hand; the fingers alone on the exact-statics engine, "auto"),
the wall time of those finger solves, the finger points solved (distinct points after the
mirroring) of the n_fingers x n mapped, the steps it simulated on the
single-finger model and on hand models (points simulated whole where fingers
meet, those continued from the level before they meet, and free groups), the
raw steps/s of both models (mujoco.batch stepping with the settle damping, no
settling logic), and the ratio

    (finger steps / raw finger steps/s + hand steps / raw hand steps/s) / wall time

(1 = no overhead beyond stepping; for one model it is points/s x steps/point /
raw steps/s), over the wall time beside the statics fingers' (they take no
steps). The engine run and the raw measurements alternate ``--repeats`` times
(default 9) and the best of each is used, as in bench/force_field.py: on a
shared host the raw rate measured once beside one run moved by 29k-49k steps/s
within an hour and decided the printed ratio more than the engine did, and on
another host 86k-150k steps/s within minutes (with 3 repeats the printed ratio
of one engine ranged 0.62-0.68 and of the next 0.66-0.74; with 9, 0.66-0.67 and
0.75-0.77). The same points with the fingers on the MuJoCo finger model
(``field_engine="mujoco"``) run in the same run, for the ratio of the two and
their agreement. The previous engine (``hand_engine="coupled"``: every point
simulated whole) runs on a random subset in the same run, for the ratio of the
two, and for the agreement of the two engines (relative force difference at
the levels both converged, where either force is above 1e-3 of the largest).
How the points simulated whole are checked: against their mirror images (the
layout is symmetric about the hand's x-z plane: F(x, -y, z) is F(x, y, z) with
y negated), and against a reference setting (half the time step, twice the step
cap) on a subset. With ``--memory`` also the traced memory beyond the output
arrays at the grid and at twice as many points.

    python bench/hand_field.py [--threads N] [--baseline-points N] [--reference-points N] [--memory]
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import functools
import math
import os
import platform
import time
import tracemalloc
from pathlib import Path

import mujoco
import numpy as np
import xarray as xr

import handeval
from handeval.field import FIELD_ENGINE, SettleSettings, build_field_model, grid_points

ROOT = Path(__file__).resolve().parents[1]
GRID = "x=-120:120:12mm,y=-120:120:12mm,z=45:153:12mm"
RADIUS = 0.04


def hand_points(spec: str = GRID) -> np.ndarray:
    points = grid_points(spec)
    return points[np.hypot(points[:, 0], points[:, 1]) <= 0.12 + 1e-12]


def raw_rate(model, positions, tension, settle, nthread) -> float:
    """Steps/s of plain batch stepping of ``model`` with the settle damping, the object at ``positions``."""
    from force_field import raw_steps_per_second  # bench/force_field.py (this script's folder is on sys.path)

    model = copy.copy(model)
    if settle.joint_damping is not None:
        model.dof_damping[:] = settle.joint_damping
    return raw_steps_per_second(model, positions, tension, nthread)


def force_difference(a, b, levels):
    """Relative force differences |F_a - F_b| / max(|F_a|, |F_b|) at ``levels`` (n, n_levels) bool where either force is above 1e-3 of the largest."""
    fa, fb = np.linalg.norm(a["force"].values, axis=-1), np.linalg.norm(b["force"].values, axis=-1)
    scale = max(float(fa.max()), float(fb.max()), 1e-300)
    use = levels & (np.maximum(fa, fb) > 1e-3 * scale)
    diff = np.linalg.norm(a["force"].values - b["force"].values, axis=-1)
    return diff[use] / np.maximum(fa, fb)[use]


def summary(rel) -> str:
    if not len(rel):
        return "no levels compared"
    return f"median {np.median(rel):.2e}, p95 {np.percentile(rel, 95):.2e}, max {rel.max():.2e} ({len(rel)} point-levels)"


def both(a, b, code):
    return (a["status"].values == code) & (b["status"].values == code)


def contact_disagreements(a, b) -> int:
    """Point-levels valid in both (converged or no-contact) where one touches the object and the other not."""
    valid = np.isin(a["status"].values, (0, 2)) & np.isin(b["status"].values, (0, 2))
    return int(((a["contact_count"].values > 0) != (b["contact_count"].values > 0))[valid].sum())


def mirror_index(points: np.ndarray) -> np.ndarray:
    """(n,) int: the index of each point's mirror image (x, -y, z) in ``points``, -1 where there is none."""
    key = {tuple(np.round(p / 1e-9).astype(np.int64)): i for i, p in enumerate(points)}
    return np.array([key.get(tuple(np.round(p * [1, -1, 1] / 1e-9).astype(np.int64)), -1) for p in points])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=0, help="batch threads (0: every CPU)")
    parser.add_argument("--baseline-points", type=int, default=300, help="points of the previous engine's run (0: none)")
    parser.add_argument("--reference-points", type=int, default=60, help="points simulated whole rerun at the reference setting (0: none)")
    parser.add_argument("--memory", action="store_true", help="also trace the memory at 1x and 2x the points")
    parser.add_argument("--repeats", type=int, default=9,
                        help="engine runs and raw measurements, alternating (the best of each is used; fields are bit-identical)")
    args = parser.parse_args()
    design = handeval.with_layout(handeval.load_design(ROOT / "examples" / "paper_hand.toml"), math.radians(120), 0.07)
    points = hand_points()
    settle = SettleSettings(nthread=args.threads)
    threads = args.threads or len(os.sched_getaffinity(0))
    print(f"machine: {platform.machine()}, {os.cpu_count()} CPUs, {threads} threads, mujoco {mujoco.__version__}, {time.strftime('%Y-%m-%d %H:%M')}")
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    handeval.force_field(design, object_radius=RADIUS, points=points[:8], tendon_levels=8, settle=settle)  # warm up

    from handeval.field import hand as hand_module

    reports = []
    settle_hand = hand_module.settle_hand

    def recorded(*a, **k):
        reports.append(settle_hand(*a, **k))
        return reports[-1]

    hand_module.settle_hand = recorded
    hand_model = build_field_model(design, object_radius=RADIUS, engine=FIELD_ENGINE)
    finger_model = build_field_model(design, object_radius=RADIUS, finger=0, engine=FIELD_ENGINE)
    tension = design.actuator.force
    n = len(points)
    # Engine runs and raw measurements alternate, and the best of each is used (as bench/force_field.py does): on a
    # shared host one raw measurement beside one run decides the ratio more than the engine does.
    runs, raw_fingers, raw_hands, loads = [], [], [], []
    for _ in range(max(1, args.repeats)):
        start, cpu0 = time.perf_counter(), time.process_time()
        field = handeval.force_field(design, object_radius=RADIUS, points=points, tendon_levels=8, settle=settle)
        wall, main_cpu = time.perf_counter() - start, time.process_time() - cpu0
        report = reports[-1]
        # the exact-statics fingers take no steps: the ratio is that of the MuJoCo part (the wall time beside them)
        runs.append((wall - (report.finger_seconds if report.finger_engine == "statics" else 0.0), wall, main_cpu, report))
        loads.append(os.getloadavg()[0])
        ds = field.dataset
        coupled = ds["coupled"].values.astype(bool)
        feasible = (ds["status"].values != 3).all(axis=1)
        local = handeval.design.layout.finger_transforms(design)[0].inverse().apply(points[feasible])
        raw_fingers.append(raw_rate(finger_model, local, tension, settle, args.threads))
        raw_hands.append(raw_rate(hand_model, points[coupled | feasible], tension, settle, args.threads))
    hand_module.settle_hand = settle_hand
    mujoco_wall, wall, main_cpu, report = min(runs, key=lambda run: run[0])
    raw_finger, raw_hand = max(raw_fingers), max(raw_hands)
    load = max(loads)
    ideal = report.finger_steps / raw_finger + report.hand_steps / raw_hand
    print(f"{len(runs)} runs: MuJoCo part {', '.join(f'{r[0]:.2f}' for r in runs)} s; raw hand steps/s "
          f"{', '.join(f'{r:.0f}' for r in raw_hands)}; load averages {', '.join(f'{v:.2f}' for v in loads)} (best of each used)")
    print(f"points: {n} ({feasible.sum()} feasible), 8 levels, in {wall:.2f} s wall, {main_cpu:.2f} s CPU (load average {load:.2f})")
    print(f"points/s: {n / wall:.0f} wall, {n / main_cpu:.0f} per CPU second")
    print(f"fingers settled alone by the {report.finger_engine} engine: {report.finger_seconds:.2f} s wall")
    print(f"finger simulations: {report.finger_points} distinct of {design.n_fingers * n} mapped (mirror images and coinciding points simulated once)")
    warm = report.warm_started
    print(
        f"points simulated whole (fingers meet): {coupled.sum()} ({coupled.sum() / max(feasible.sum(), 1):.1%} of the feasible);"
        f" {warm.sum()} of them continued from the level before the fingers meet"
    )
    print(f"first level at which fingers meet: {np.bincount(ds['coupled_level'].values[coupled], minlength=8).tolist()}")
    print(f"free jammed groups: {sorted(report.groups)}; points with a jammed group: {(ds['free_group'].values > 0).sum()}")
    print(f"steps simulated per point: finger model {report.finger_steps / n:.0f}, hand models {report.hand_steps / n:.0f}")
    print(f"raw steps/s: finger model {raw_finger:.0f}, hand model {raw_hand:.0f}")
    print(f"ratio (steps at the raw rates) / wall time of the MuJoCo part: {ideal / mujoco_wall:.2f}")
    print(f"wall time share of the points simulated whole (at the raw rate): {report.hand_steps / raw_hand / wall:.2f}")
    statuses = {name: int((ds["status"].values == code).sum()) for code, name in handeval.field.STATUS_NAMES.items()}
    print(f"statuses (point-levels): {statuses}")
    print(f"statuses of the points simulated whole: { {name: int((ds['status'].values[coupled] == code).sum()) for code, name in handeval.field.STATUS_NAMES.items()} }")
    # the points simulated whole against their mirror images, each simulated directly: the points that took
    # their mirror image's levels (report.mirrored) are simulated again here, with settle_hand's mirror_whole off
    mirrored = np.flatnonzero(report.mirrored)
    direct = ds.copy(deep=True)
    if len(mirrored):
        hand_module.settle_hand = functools.partial(settle_hand, mirror_whole=False)
        again = handeval.force_field(design, object_radius=RADIUS, points=points[mirrored], tendon_levels=8, settle=settle).dataset
        hand_module.settle_hand = settle_hand
        for name, variable in again.data_vars.items():
            if "point" in variable.dims:
                direct[name][{"point": mirrored}] = variable.values
    print(f"points simulated whole as the mirror image of another (the layout is its own mirror image): {len(mirrored)}"
          f" of {coupled.sum()}; against simulating them: {summary(force_difference(ds.isel(point=mirrored), direct.isel(point=mirrored), both(ds.isel(point=mirrored), direct.isel(point=mirrored), 0)))}")
    mirror = mirror_index(points)
    pairs = np.flatnonzero(coupled & (mirror >= 0) & (mirror != np.arange(n)))
    a, b = direct.isel(point=pairs), direct.isel(point=mirror[pairs])
    b = b.assign(force=b["force"] * xr.DataArray([1.0, -1.0, 1.0], dims="axis"))
    print(f"points simulated whole (each simulated) against their mirror images ({len(pairs)} points), converged in both: {summary(force_difference(a, b, both(a, b, 0)))};"
          f" contact / no contact disagreements {contact_disagreements(a, b)}")
    # ... and against the reference setting (half the time step, twice the cap) on a subset
    rng = np.random.default_rng(0)
    whole = np.flatnonzero(coupled)
    if args.reference_points > 0 and len(whole):
        subset = np.sort(rng.choice(whole, min(args.reference_points, len(whole)), replace=False))
        reference_engine = dataclasses.replace(FIELD_ENGINE, timestep=FIELD_ENGINE.timestep / 2)
        start = time.perf_counter()
        ref = handeval.force_field(
            design, object_radius=RADIUS, points=points[subset], tendon_levels=8, settle=settle.replace(max_steps=2 * settle.max_steps),
            engine=reference_engine,
        ).dataset
        a = ds.isel(point=subset)
        print(f"{len(subset)} points simulated whole against the reference setting (time step / 2, cap x 2; {time.perf_counter() - start:.0f} s),"
              f" converged in both: {summary(force_difference(a, ref, both(a, ref, 0)))}; contact / no contact disagreements {contact_disagreements(a, ref)}")
    # the previous engine, every point simulated whole, on a random subset of the same points
    if args.baseline_points > 0:
        subset = np.sort(rng.choice(n, min(args.baseline_points, n), replace=False))
        start, cpu = time.perf_counter(), time.process_time()
        old = handeval.force_field(design, object_radius=RADIUS, points=points[subset], tendon_levels=8, settle=settle, hand_engine="coupled").dataset
        base, base_cpu = time.perf_counter() - start, time.process_time() - cpu
        start, cpu = time.perf_counter(), time.process_time()
        handeval.force_field(design, object_radius=RADIUS, points=points[subset], tendon_levels=8, settle=settle)
        new, new_cpu = time.perf_counter() - start, time.process_time() - cpu
        print(
            f"same {len(subset)} points: coupled engine {len(subset) / base:.0f} points/s, decomposed {len(subset) / new:.0f} points/s,"
            f" ratio {base / new:.1f} (CPU time ratio {base_cpu / new_cpu:.1f}; load average {os.getloadavg()[0]:.2f})"
        )
        a = ds.isel(point=subset)
        apart = ~coupled[subset][:, None] & both(a, old, 0)
        print(f"decomposed points against the coupled engine, converged in both: {summary(force_difference(a, old, apart))}")
    if report.finger_engine == "statics":
        # the fingers on the MuJoCo finger model instead (the engine before the statics fingers), same points
        start, cpu = time.perf_counter(), time.process_time()
        alone = handeval.force_field(design, object_radius=RADIUS, points=points, tendon_levels=8, settle=settle, field_engine="mujoco").dataset
        base, base_cpu = time.perf_counter() - start, time.process_time() - cpu
        print(
            f"the same {n} points with the fingers on the MuJoCo finger model: {n / base:.0f} points/s wall, {n / base_cpu:.0f} per CPU second;"
            f" statics fingers / MuJoCo fingers: {base / wall:.2f} wall, {base_cpu / main_cpu:.2f} CPU (load average {os.getloadavg()[0]:.2f})"
        )
        apart = ~coupled[:, None] & ~alone["coupled"].values.astype(bool)[:, None] & both(ds, alone, 0)
        print(f"  decomposed in both, converged in both: {summary(force_difference(ds, alone, apart))};"
              f" contact / no contact disagreements {contact_disagreements(ds, alone)}")
        print(f"  points simulated whole: {coupled.sum()} against {int(alone['coupled'].values.sum())}")
    print("targets: points/s >= 400, ratio >= 0.7")
    if args.memory:
        for spec in (GRID, "x=-120:120:12mm,y=-120:120:6mm,z=45:153:12mm"):
            grid = hand_points(spec)
            tracemalloc.start()
            traced = handeval.force_field(design, object_radius=RADIUS, points=grid, tendon_levels=8, settle=settle)
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
            outputs = sum(v.values.nbytes for v in traced.dataset.data_vars.values())
            print(f"memory beyond the output arrays: {(peak - outputs) / 2**20:.1f} MiB at {len(grid)} points")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
