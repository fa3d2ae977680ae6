"""The search: a known optimum is found, infeasible designs are never the best, a SIGKILL resumes to the same trials."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
import toy  # noqa: E402

from tests.tolerances import OPTIMIZE_TOY_REL  # noqa: E402


def test_toy_optimum_is_found(tmp_path):
    problem = toy.toy_problem("tpe", trials=32, parallel=4)
    result = toy.run(tmp_path, problem=problem)
    best = result.best
    peak = toy.PEAK_M3 / (4 / 3 * math.pi * 0.04**3)  # the objective at the optimum (normalised by the sphere)
    assert best.value >= (1 - OPTIMIZE_TOY_REL) * peak
    assert abs(best.params["layout.theta"] - toy.THETA_OPT) < math.radians(15)
    assert abs(best.params["layout.spacing"] - toy.S_OPT) < 0.01
    # random search at the same budget does worse than TPE on this smooth peak (seeded, so this is fixed)
    random = toy.run(tmp_path / "random", problem=problem.with_search(sampler="random"))
    assert len(random.trials) == len(result.trials) == 32
    assert random.best.value <= best.value


def test_inner_layout_search_per_finger_design(tmp_path):
    # one finger parameter outside, the layout searched inside: each trial is one finger design
    problem = toy.toy_problem("tpe", trials=4, parallel=2, parameters='"finger.phalanges[0].length" = "40:60 mm"')
    problem = problem.with_search(layout_search="inner", inner_trials=8)
    evaluator = toy.ToyEvaluator(problem.objective.radii)
    result = toy.run(tmp_path, problem=problem, evaluator=evaluator)
    assert problem.nested and evaluator.fingers_loaded == 4  # one field set per finger design, none per layout
    assert all(t.layouts == 8 and "layout.theta" in t.params for t in result.trials)
    best = result.best
    design = toy.toy_problem().design
    from handeval.optimize.problem import design_with

    expected = toy.toy_volume(design_with(design, best.params)) / (4 / 3 * math.pi * 0.04**3)
    assert math.isclose(best.value, expected)  # the trial's value is its recorded layout's


def test_infeasible_designs_never_become_the_best(tmp_path):
    # The toy volume grows with the first link; a total length of at most 120 mm caps it at 52 mm.
    problem = toy.toy_problem("tpe", trials=16, parallel=4, parameters='"finger.phalanges[0].length" = "30:90 mm"',
                              constraints='total_length_max = "120 mm"')
    result = toy.run(tmp_path, problem=problem)
    infeasible = [t for t in result.trials if not t.feasible]
    assert infeasible, "the bounds reach past the constraint: some trials must be infeasible"
    assert all("finger length" in t.reason and math.isnan(t.value) for t in infeasible)
    assert all(t.params["finger.phalanges[0].length"] > 0.052 for t in infeasible)
    assert result.best.feasible and result.best.params["finger.phalanges[0].length"] <= 0.052 + 1e-12
    from handeval.optimize.confirm import top_trials

    assert all(t.feasible for t in top_trials(problem.with_search(confirm_top=16), result))


def _signature(result):
    return [(t.number, sorted(t.params.items()), t.value if t.feasible else None) for t in result.trials]


@pytest.mark.parametrize("sampler", ["tpe"])
def test_sigkill_then_same_command_gives_the_same_trials(tmp_path, sampler):
    trials = 12
    reference = toy.run(tmp_path / "uninterrupted", sampler, trials)
    out = tmp_path / "killed"
    command = [sys.executable, str(Path(toy.__file__)), str(out), sampler, str(trials)]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(toy.ROOT / "src"), str(toy.ROOT)])}
    process = subprocess.Popen(command, stdout=subprocess.PIPE, text=True, env=env)
    lines = []
    while len(lines) < 2:  # two batches told, the third being evaluated
        line = process.stdout.readline()
        assert line, "the search ended before it could be killed"
        lines.append(line)
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert process.returncode == -signal.SIGKILL
    import optuna

    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(out / "optuna.journal")))
    partial = optuna.load_study(study_name=toy.toy_problem().name, storage=storage).get_trials()
    assert 0 < sum(t.state.is_finished() for t in partial) < trials
    resumed = subprocess.run(command, capture_output=True, text=True, env=env, timeout=120)
    assert resumed.returncode == 0, resumed.stderr
    again = toy.run(out, sampler, trials)  # everything told: loads the journal, asks nothing
    assert _signature(again) == _signature(reference)


class _FixedVolumes:
    """An evaluator whose every design has the given volume per radius."""

    def __init__(self, volumes):
        self.volumes_by_radius = volumes

    def evaluate(self, designs, stage="layouts"):
        return [dict(self.volumes_by_radius) for _ in designs]


def test_base_normalisation_is_one_scale_for_every_radius():
    import dataclasses

    from handeval.optimize.search import normalisation_used, reference_volumes, sphere_volumes

    problem = toy.toy_problem()
    radii = (0.02, 0.04)
    problem = dataclasses.replace(problem, objective=dataclasses.replace(problem.objective, radii=radii, weights=(1.0, 1.0),
                                                                         normalise="base"))
    base = {0.02: 3e-6, 0.04: 5e-6}
    assert reference_volumes(problem, _FixedVolumes(base)) == base
    assert normalisation_used(problem, base) == "base"
    # an empty base region at one radius: that ratio is undefined, so every radius takes the sphere's volume
    reference = reference_volumes(problem, _FixedVolumes({0.02: 3e-6, 0.04: 0.0}))
    assert reference == sphere_volumes(radii) and normalisation_used(problem, reference) == "object"
    default = dataclasses.replace(problem, objective=dataclasses.replace(problem.objective, normalise="object"))
    assert reference_volumes(default, _FixedVolumes(base)) == sphere_volumes(radii)


def test_stepped_range_is_searched_on_every_node_including_the_last(tmp_path):
    # "90:180:5 deg" in radians is no whole number of steps in Optuna's decimal check; as step indices it is
    problem = toy.toy_problem("random", trials=40, parallel=4).replace(parameters=())
    from handeval.optimize.problem import parameter_from_toml

    theta = parameter_from_toml("layout.theta", "90:180:5 deg", problem.design)
    spacing = parameter_from_toml("layout.spacing", "20:100:2.5 mm", problem.design)
    # every node is the float "<number> deg" gives in a design file: 125 deg is math.radians(125), bit for bit
    assert theta.steps == 18 and theta.value(18) == theta.high == math.radians(180)
    assert all(theta.value(k) == math.radians(90 + 5 * k) for k in range(19))
    assert theta.distribution().high == 18 and spacing.distribution().high == 32
    result = toy.run(tmp_path, problem=problem.replace(parameters=(theta, spacing)))
    for t in result.trials:
        k = (t.params["layout.theta"] - theta.low) / theta.step
        assert abs(k - round(k)) < 1e-9 and theta.low <= t.params["layout.theta"] <= theta.high
        k = (t.params["layout.spacing"] - spacing.low) / spacing.step
        assert abs(k - round(k)) < 1e-9
