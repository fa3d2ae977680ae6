"""Benchmark of ``handeval readings``: wall and CPU time of every reading at a resolution, against the budget.

Usage::

    python bench/readings.py                    # all readings at quick (the budget: 10 minutes on 2 cores)
    python bench/readings.py --resolution test  # the CI run

Prints the machine, its load average, each reading's wall time, the total wall
and CPU time of this process and its workers, and the total as a ratio of the
budget (quick only). A fresh store is used, so every field is simulated (the
box fields shared between readings come from it once).
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import tempfile
import time

QUICK_BUDGET_S = 600.0


def cpu_seconds() -> float:
    """User + system CPU time of this process and its finished children, s."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", default="quick", help="test, quick or fine")
    parser.add_argument("--workers", type=int, default=None, help="local worker processes (default: one per CPU)")
    args = parser.parse_args()
    from handeval.analysis.readings_run import run_readings
    from handeval.study.executors import make_executor
    from handeval.study.store import ResultStore

    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as out, make_executor(workers=args.workers) as executor:
        store = ResultStore.open(os.path.join(out, "store"))
        cpu0, start = cpu_seconds(), time.perf_counter()
        with store.session():
            run = run_readings(out, resolution=args.resolution, executor=executor, store=store)
        wall = time.perf_counter() - start
    cpu = cpu_seconds() - cpu0  # the workers' CPU counts once they have exited (with the executor)
    print(f"handeval readings --resolution {args.resolution} on {platform.node()} ({os.cpu_count()} CPUs, "
          f"{executor.describe()}), {time.strftime('%Y-%m-%d %H:%M')}, load average before "
          f"{load_before[0]:.1f} and after {os.getloadavg()[0]:.1f}:")
    for name, seconds in run.timings.items():
        print(f"  {name:22s} {seconds:8.1f} s")
    budget = f" = {wall / QUICK_BUDGET_S:.2f} x the 10-minute budget" if args.resolution == "quick" else ""
    print(f"  {'wall':22s} {wall:8.1f} s{budget}")
    print(f"  {'CPU (all processes)':22s} {cpu:8.1f} s = {cpu / wall:.2f} cores busy on average")


if __name__ == "__main__":
    main()
