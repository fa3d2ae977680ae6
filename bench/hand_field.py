"""Benchmark of the whole-hand field: the paper hand at theta = 120 deg, s = 70 mm, a 40 mm sphere, 8 levels.

The points: a 12 mm grid over the palm disc (|xy| <= 120 mm), from 5 mm above
the object resting on the palm up to z = 153 mm (3,130 points; the object clear
of the palm). Prints points/s of ``force_field(design, finger=None)`` (the
decomposed engine, handeval.field.hand), the steps it simulated on the
single-finger model and on hand models (points simulated whole where fingers
meet, and free groups), the raw steps/s of both models (mujoco.batch stepping
with the settle damping, no settling logic), and the ratio

    (finger steps / raw finger steps/s + hand steps / raw hand steps/s) / wall time

(1 = no overhead beyond stepping; for one model it is points/s x steps/point /
raw steps/s). The previous engine (``hand_engine="coupled"``: every point
simulated whole) runs on a random subset in the same run, for the ratio of the
two. Every figure is printed; with ``--memory`` also the traced memory beyond
the output arrays at the grid and at twice as many points.

    python bench/hand_field.py [--threads N] [--baseline-points N] [--memory]
"""

from __future__ import annotations

import argparse
import copy
import math
import os
import platform
import time
import tracemalloc
from pathlib import Path

import mujoco
import numpy as np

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=0, help="batch threads (0: every CPU)")
    parser.add_argument("--baseline-points", type=int, default=300, help="points of the previous engine's run")
    parser.add_argument("--memory", action="store_true", help="also trace the memory at 1x and 2x the points")
    args = parser.parse_args()
    design = handeval.with_layout(handeval.load_design(ROOT / "examples" / "paper_hand.toml"), math.radians(120), 0.07)
    points = hand_points()
    settle = SettleSettings(nthread=args.threads)
    threads = args.threads or len(os.sched_getaffinity(0))
    print(f"machine: {platform.machine()}, {os.cpu_count()} CPUs, {threads} threads, mujoco {mujoco.__version__}")
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    handeval.force_field(design, object_radius=RADIUS, points=points[:8], tendon_levels=8, settle=settle)  # warm up

    from handeval.field import hand as hand_module

    reports = []
    settle_hand = hand_module.settle_hand

    def recorded(*a, **k):
        reports.append(settle_hand(*a, **k))
        return reports[-1]

    hand_module.settle_hand = recorded
    start = time.perf_counter()
    field = handeval.force_field(design, object_radius=RADIUS, points=points, tendon_levels=8, settle=settle)
    wall = time.perf_counter() - start
    hand_module.settle_hand = settle_hand
    report = reports[-1]
    ds = field.dataset
    n = len(points)
    coupled = ds["coupled"].values.astype(bool)
    hand_model = build_field_model(design, object_radius=RADIUS, engine=FIELD_ENGINE)
    finger_model = build_field_model(design, object_radius=RADIUS, finger=0, engine=FIELD_ENGINE)
    feasible = (ds["status"].values != 3).all(axis=1)
    tension = design.actuator.force
    local = handeval.design.layout.finger_transforms(design)[0].inverse().apply(points[feasible])
    raw_finger = raw_rate(finger_model, local, tension, settle, args.threads)
    raw_hand = raw_rate(hand_model, points[coupled | feasible], tension, settle, args.threads)
    ideal = report.finger_steps / raw_finger + report.hand_steps / raw_hand
    print(f"points: {n} ({feasible.sum()} feasible), 8 levels, in {wall:.2f} s")
    print(f"points/s: {n / wall:.0f}")
    print(f"points simulated whole (fingers meet): {coupled.sum()} ({coupled.sum() / max(feasible.sum(), 1):.1%} of the feasible)")
    print(f"free jammed groups: {sorted(report.groups)}; points with a jammed group: {(ds['free_group'].values > 0).sum()}")
    print(f"steps simulated per point: finger model {report.finger_steps / n:.0f}, hand models {report.hand_steps / n:.0f}")
    print(f"raw steps/s: finger model {raw_finger:.0f}, hand model {raw_hand:.0f}")
    print(f"ratio (steps at the raw rates) / wall time: {ideal / wall:.2f}")
    print(f"wall time share of the points simulated whole (at the raw rate): {report.hand_steps / raw_hand / wall:.2f}")
    statuses = {name: int((ds["status"].values == code).sum()) for code, name in handeval.field.STATUS_NAMES.items()}
    print(f"statuses (point-levels): {statuses}")
    # the previous engine, every point simulated whole, on a random subset of the same points
    rng = np.random.default_rng(0)
    subset = points[np.sort(rng.choice(n, min(args.baseline_points, n), replace=False))]
    start = time.perf_counter()
    handeval.force_field(design, object_radius=RADIUS, points=subset, tendon_levels=8, settle=settle, hand_engine="coupled")
    base = time.perf_counter() - start
    start = time.perf_counter()
    handeval.force_field(design, object_radius=RADIUS, points=subset, tendon_levels=8, settle=settle)
    new = time.perf_counter() - start
    print(
        f"same {len(subset)} points: coupled engine {len(subset) / base:.0f} points/s, decomposed {len(subset) / new:.0f} points/s,"
        f" ratio {base / new:.1f}"
    )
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
