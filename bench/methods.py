"""Speed of methods 1 and 2 beside method 3, on the paper hand (s = 50 mm, r = 40 mm).

Prints method 1 starts/s, method 2 directions/s and method 3 (whole-hand
force_field) points/s, each on one thread, and their ratios.
Run: python bench/methods.py [n_starts] [n_directions] [n_points]
"""

import math
import sys
import time

import numpy as np

import handeval
from handeval.methods import direct_test, pullout_test

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


def main(n_starts: int = 64, n_directions: int = 8, n_points: int = 64) -> None:
    design = handeval.with_layout(handeval.load_design(ROOT / "examples" / "paper_hand.toml"), math.radians(120), 0.05)
    r = 0.04
    rng = np.random.default_rng(0)
    from handeval.methods.direct import start_overlaps
    from handeval.methods.freebody import build_free_object_model
    from handeval.methods.medium import MEDIA

    # feasible starts only (an overlapping start costs nothing and would flatter method 1)
    candidates = np.column_stack([rng.uniform(-0.08, 0.08, (20 * n_starts, 2)), rng.uniform(r, 0.16, 20 * n_starts)])
    free = build_free_object_model(design, object_radius=r, medium=MEDIA["water"])
    starts = candidates[~start_overlaps(free, candidates)][:n_starts]
    n_starts = len(starts)
    t = time.perf_counter()
    direct = direct_test(design, object_radius=r, starts=starts)
    t1 = time.perf_counter() - t
    t = time.perf_counter()
    pullout_test(design, object_radius=r, directions=n_directions)
    t2 = time.perf_counter() - t
    points = starts[:n_points]
    t = time.perf_counter()
    handeval.force_field(design, object_radius=r, points=points)
    t3 = time.perf_counter() - t
    m1, m2, m3 = n_starts / t1, n_directions / t2, len(points) / t3
    print(f"method 1 (direct test):  {m1:8.2f} starts/s      ({n_starts} starts, {t1:.1f} s; {direct.counts()})")
    print(f"method 2 (pull-out):     {m2:8.2f} directions/s  ({n_directions} directions, {t2:.1f} s)")
    print(f"method 3 (force field):  {m3:8.2f} points/s      ({len(points)} points, 8 levels, {t3:.1f} s)")
    print(f"ratios: method 3 / method 1 = {m3 / m1:.1f}, method 3 / method 2 = {m3 / m2:.1f}")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:]))
