"""Benchmark of the command line's start: ``handeval --help`` and an argument error, beside ``import numpy``.

Usage::

    python bench/cli.py            # 15 runs of each
    python bench/cli.py --runs 30

Each case runs in a fresh interpreter (``python -m handeval.cli``, what the
``handeval`` console script runs). Prints the median and the best wall time of
each, its median CPU time (user + system: close to the wall time an idle
machine would show, on a shared one), and both against ``python -c "import
numpy"`` (target: ``--help`` and an argument error in at most 0.4 s). ``--src DIR`` times another checkout's
``src`` (e.g. the code before a change) the same way.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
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


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def timed(command: list[str], expected: int) -> tuple[float, float]:
    """Wall time and CPU time (user + system) of one run, s; CPU time hardly depends on the machine's load."""
    cpu, start = _children_cpu(), time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True)
    elapsed, cpu = time.perf_counter() - start, _children_cpu() - cpu
    if done.returncode != expected:
        raise SystemExit(f"{command}: exit {done.returncode}, expected {expected}\n{done.stderr}")
    return elapsed, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=15)
    parser.add_argument("--src", type=Path, default=None, help="Put this src folder first on PYTHONPATH.")
    args = parser.parse_args()
    if args.src is not None:
        os.environ["PYTHONPATH"] = os.pathsep.join([str(args.src.resolve()), os.environ.get("PYTHONPATH", "")])
    wall: dict[str, list[float]] = {name: [] for name in CASES}
    cpu: dict[str, list[float]] = {name: [] for name in CASES}
    for _ in range(args.runs):  # interleaved, so a load change hits every case alike
        for name, (command, expected) in CASES.items():
            w, c = timed(command, expected)
            wall[name].append(w)
            cpu[name].append(c)
    numpy_wall = statistics.median(wall['python -c "import numpy"'])
    numpy_cpu = statistics.median(cpu['python -c "import numpy"'])
    print(f"{platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
          f"load average {os.getloadavg()[0]:.2f}, {args.runs} runs each, src {args.src or 'as installed / PYTHONPATH'}")
    print(f"{'case':<42} {'wall median':>11} {'best':>7} {'/ numpy':>8} {'CPU median':>11} {'/ numpy':>8}")
    for name in CASES:
        w, c = statistics.median(wall[name]), statistics.median(cpu[name])
        print(f"{name:<42} {w:10.3f}s {min(wall[name]):6.3f}s {w / numpy_wall:8.2f} {c:10.3f}s {c / numpy_cpu:8.2f}")
    handeval_cases = [name for name in CASES if name.startswith("handeval")]
    worst_wall = max(statistics.median(wall[name]) for name in handeval_cases)
    worst_cpu = max(statistics.median(cpu[name]) for name in handeval_cases)
    print(f"slowest handeval case: wall median {worst_wall:.3f} s, CPU median {worst_cpu:.3f} s "
          f"(target <= {TARGET_S} s: {'met' if worst_wall <= TARGET_S else 'NOT met'} by wall time, "
          f"{'met' if worst_cpu <= TARGET_S else 'NOT met'} by CPU time)")

if __name__ == "__main__":
    main()
