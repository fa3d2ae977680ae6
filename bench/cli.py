"""Benchmark of the command line's start: ``handeval --help`` and an argument error, beside ``import numpy``.

Usage::

    python bench/cli.py            # 15 runs of each
    python bench/cli.py --runs 30

Each case runs in a fresh interpreter (``python -m handeval.cli``, what the
``handeval`` console script runs). Prints the median and the best wall time of
each, and each against ``python -c "import numpy"`` (target: ``--help`` and an
argument error in at most 0.4 s). ``--src DIR`` times another checkout's
``src`` (e.g. the code before a change) the same way.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

TARGET_S = 0.4
ROOT = Path(__file__).resolve().parents[1]
PAPER = str(ROOT / "examples" / "paper_hand.toml")
STUDY = str(ROOT / "examples" / "paper_analysis2.toml")
CLI = [sys.executable, "-m", "handeval.cli"]

CASES = {
    "python -c pass": ([sys.executable, "-c", "pass"], 0),
    'python -c "import numpy"': ([sys.executable, "-c", "import numpy"], 0),
    'python -c "import handeval"': ([sys.executable, "-c", "import handeval"], 0),
    "handeval --help": ([*CLI, "--help"], 0),
    "handeval field --help": ([*CLI, "field", "--help"], 0),
    "handeval field ... --radius 40 (no unit)": (
        [*CLI, "field", PAPER, "--radius", "40", "--grid", "x=0:10:10mm,y=0mm,z=0:10:10mm", "-o", os.devnull], 2
    ),
    "handeval paper --resolution bogus": ([*CLI, "paper", "--resolution", "bogus"], 2),
    "handeval study ... --radii 40 (no unit)": ([*CLI, "study", STUDY, "--radii", "40", "-o", os.devnull], 2),
}


def wall_time(command: list[str], expected: int) -> float:
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    if done.returncode != expected:
        raise SystemExit(f"{command}: exit {done.returncode}, expected {expected}\n{done.stderr}")
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=15)
    parser.add_argument("--src", type=Path, default=None, help="Put this src folder first on PYTHONPATH.")
    args = parser.parse_args()
    if args.src is not None:
        os.environ["PYTHONPATH"] = os.pathsep.join([str(args.src.resolve()), os.environ.get("PYTHONPATH", "")])
    times: dict[str, list[float]] = {name: [] for name in CASES}
    for _ in range(args.runs):  # interleaved, so a load change hits every case alike
        for name, (command, expected) in CASES.items():
            times[name].append(wall_time(command, expected))
    numpy_median = statistics.median(times['python -c "import numpy"'])
    print(f"{platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
          f"load average {os.getloadavg()[0]:.2f}, {args.runs} runs each, src {args.src or 'as installed / PYTHONPATH'}")
    print(f"{'case':<42} {'median':>8} {'best':>8} {'/ numpy':>8}")
    for name, values in times.items():
        median = statistics.median(values)
        print(f"{name:<42} {median:7.3f}s {min(values):7.3f}s {median / numpy_median:8.2f}")
    worst = max(statistics.median(times[name]) for name in CASES if name.startswith("handeval"))
    print(f"slowest handeval case: median {worst:.3f} s (target <= {TARGET_S} s): {'met' if worst <= TARGET_S else 'NOT met'}")


if __name__ == "__main__":
    main()
