"""A toy evaluator with a known optimum, for the search tests; run as a script it is a search to kill.

The toy "volume" of a design is an analytic function of its layout and first
link length (no simulation): the search machinery (Optuna, the journal,
batches, constraints) is what these tests are about, and it runs for real.

    python toy.py OUT_DIR SAMPLER TRIALS    # prints one line per batch (flushed)
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DESIGN = ROOT / "examples" / "paper_hand.toml"

# The toy optimum: theta = 150 deg, s = 60 mm; volume grows with the first link's length.
THETA_OPT = math.radians(150.0)
S_OPT = 0.060
PEAK_M3 = 1e-4


def toy_volume(design) -> float:
    from handeval.study.sweep import paper_layout_of

    theta, s = paper_layout_of(design)
    length = design.finger.phalanges[0].length
    shape = math.exp(-((theta - THETA_OPT) / math.radians(25.0)) ** 2 - ((s - S_OPT) / 0.02) ** 2)
    return PEAK_M3 * shape * (length / 0.057)


class ToyEvaluator:
    """Stands where :class:`handeval.optimize.evaluate.Evaluator` does (``evaluate`` and ``field_summaries``)."""

    def __init__(self, radii, delay_s: float = 0.0):
        self.radii = radii
        self.delay_s = delay_s
        self.field_summaries: list = []

    def evaluate(self, designs, stage="layouts"):
        time.sleep(self.delay_s)
        return [{r: toy_volume(d) for r in self.radii} for d in designs]

    def load_fields(self, designs):
        self.fingers_loaded = getattr(self, "fingers_loaded", 0) + len(designs)
        return [{r: "toy" for r in self.radii} for _ in designs]

    def volumes(self, designs, field_keys, stage="layouts"):
        return self.evaluate(designs, stage)


def toy_problem(sampler: str = "tpe", trials: int = 12, parallel: int = 3, parameters: str = "", constraints: str = ""):
    from handeval.optimize.problem import problem_from_dict
    import tomllib

    text = f"""
design = "{DESIGN}"
[parameters]
"layout.theta" = "90:180 deg"
"layout.spacing" = "20:100 mm"
{parameters}
[objective]
object_radii = "40 mm"
normalise = "object"
[constraints]
finger_contact = "allowed"
{constraints}
[search]
sampler = "{sampler}"
seed = 3
trials = {trials}
parallel = {parallel}
layout_search = "joint"
"""
    return problem_from_dict(tomllib.loads(text), ROOT)


def run(out_dir, sampler="tpe", trials=12, delay_s=0.0, log=None, problem=None, evaluator=None):
    from handeval.optimize.search import run_search

    problem = problem or toy_problem(sampler, trials)
    evaluator = evaluator or ToyEvaluator(problem.objective.radii, delay_s)
    return run_search(problem, out_dir, None, log=log, evaluator=evaluator)


if __name__ == "__main__":
    out, sampler, trials = sys.argv[1], sys.argv[2], int(sys.argv[3])
    run(out, sampler, trials, delay_s=0.15, log=lambda line: print(line, flush=True))
    print("done", flush=True)
