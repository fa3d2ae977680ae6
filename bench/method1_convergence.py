"""Is method 1 (the direct test) converged? Outcomes when the time step halves and when the ramp slows.

Usage::

    python bench/method1_convergence.py            # three cases, starts on a 10 mm grid near the palm (y >= 0)

For each design it runs the same starts with: the default (1 ms step, 1 s ramp, water), half the
step (0.5 ms), a ramp twice as slow (2 s, 12 s to settle), and the quasi-static mode (viscous
medium, 4 s ramp). It prints the outcome counts of each and the share of starts whose outcome is
the default's (failed starts, e.g. infeasible ones, are left out of the share).
"""

from __future__ import annotations

import dataclasses
import math
import os
import platform
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    from handeval import load_design, with_layout
    from handeval.methods.crossval import SuiteGrid, suite_points
    from handeval.methods.direct import FAILED, RunSettings, default_engine, direct_test

    cases = [
        ("cylinder 120 deg / 70 mm, r 50, mu 0", "paper_hand.toml", 0.05, 0.0),
        ("box 120 deg / 70 mm, r 40, mu 0.5", "paper_hand_box.toml", 0.04, 0.5),
        # frictionless and held at the palm from many starts (the first case ejects every start it touches)
        ("cylinder 120 deg / 70 mm, r 20, mu 0", "paper_hand.toml", 0.02, 0.0),
    ]
    grid = SuiteGrid(spacing=0.01, half_width=0.04, height=0.04)
    print(f"machine: {platform.node()} {platform.machine()}, {os.cpu_count()} CPUs, {time.strftime('%Y-%m-%d %H:%M')}, "
          f"load {os.getloadavg()[0]:.1f}")
    for name, file, radius, mu in cases:
        design = with_layout(load_design(ROOT / "examples" / file), math.radians(120), 0.07)
        starts = suite_points(radius, grid)
        starts = starts[starts[:, 1] >= 0]
        base_engine = default_engine(mu)
        variants = {
            "default (1 ms, ramp 1 s)": {},
            "step halved (0.5 ms)": {"engine": dataclasses.replace(base_engine, timestep=base_engine.timestep / 2)},
            "ramp twice as slow (2 s)": {"run": RunSettings(ramp_time=2.0, max_time=12.0)},
            "quasi-static (viscous, ramp 4 s)": {"quasi_static": True},
        }
        print(f"\n{name}: {len(starts)} starts")
        base = None
        for label, kwargs in variants.items():
            t0 = time.perf_counter()
            res = direct_test(design, object_radius=radius, starts=starts, friction=mu, nthread=2, **kwargs)
            seconds = time.perf_counter() - t0
            counts = ", ".join(f"{k} {v}" for k, v in res.counts().items() if v)
            if base is None:
                base = res.outcome
                same = "reference"
            else:
                ok = (base != FAILED) & (res.outcome != FAILED)
                same = f"{np.mean(res.outcome[ok] == base[ok]):.0%} of {int(ok.sum())} same as default"
            print(f"  {label:34s} {counts}; {same} ({seconds:.0f} s)")


if __name__ == "__main__":
    main()
