"""A tiny optimisation end to end through the CLI, its best design's round trip, bad input."""

from __future__ import annotations

import csv
import math

import pytest

from handeval.cli import run_app


TINY = """
name = "tiny"
design = "{design}"
[parameters]
"layout.theta" = "100:160 deg"
"layout.spacing" = "30:90:10 mm"
[objective]
object_radii = "40 mm"
goal = "paper"
[search]
trials = 4
parallel = 2
resolution = "test"
confirm_resolution = "test"
confirm_top = 2
whole_hand = true
direct_test = true
direct_starts = "region"
direct_samples = 4
baseline_thetas = "120 deg"
baseline_spacings = "30, 60 mm"
"""


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory, examples_dir):
    folder = tmp_path_factory.mktemp("optimize")
    problem = folder / "tiny.toml"
    problem.write_text(TINY.format(design=examples_dir / "paper_hand.toml"))
    out = folder / "out"
    assert run_app(["optimize", str(problem), "-o", str(out), "--workers", "1", "--quiet"]) == 0
    return problem, out


def test_tiny_optimisation_writes_every_output(tiny_run):
    _, out = tiny_run
    for name in ("best_design.toml", "best_study.toml", "trials.csv", "convergence.png", "parameter_slices.png",
                 "regions.png", "report.md", "report.html", "optuna.journal", "verdict.json"):
        assert (out / name).stat().st_size > 0, name
    rows = list(csv.DictReader((out / "trials.csv").open()))
    assert [r["sampler"] for r in rows] == ["tpe"] * 4 + ["random"] * 4
    feasible = [float(r["objective"]) for r in rows[:4] if r["feasible"] == "yes"]
    best = max(feasible)
    assert math.isclose(float(rows[3]["best_so_far"]), best)
    report = (out / "report.md").read_text()
    assert f"{best:.4g}" in report  # the report's best objective is the table's


def test_best_design_round_trips_and_runs_in_the_other_commands(tiny_run, tmp_path):
    from handeval import load_design
    from handeval.design.toml_format import design_from_toml
    from handeval.study.sweep import load_study

    _, out = tiny_run
    text = (out / "best_design.toml").read_text()
    design = load_design(out / "best_design.toml")
    assert design == design_from_toml(text)
    assert design.to_toml() == text
    study = load_study(out / "best_study.toml")
    assert study.series[0].design == design
    assert run_app(["model", str(out / "best_design.toml"), "-o", str(tmp_path / "hand.xml")]) == 0


def test_best_design_runs_in_handeval_paper(tiny_run, tmp_path):
    """`handeval paper --design best_design.toml`: Analysis II on the optimised hand instead of the Table III one."""
    from handeval import load_design
    from handeval.report.table import read_csv

    _, out = tiny_run
    design = load_design(out / "best_design.toml")
    paper = tmp_path / "paper"
    args = ["paper", "--design", str(out / "best_design.toml"), "--resolution", "test", "-o", str(paper),
            "--store-dir", str(out / "store"), "--workers", "1", "--quiet"]
    assert run_app(args) == 0
    rows = read_csv(paper / "results.csv")
    assert {r["series"] for r in rows} == {"cylinder", "box"} and rows
    assert f"`{design.name}`" in (paper / "report.md").read_text().split("\n## ")[0]


def test_handeval_paper_refuses_a_design_without_the_paper_layout(tmp_path, examples_dir, capsys):
    args = ["paper", "--design", str(examples_dir / "single_finger.toml"), "--resolution", "test", "-o", str(tmp_path / "p")]
    assert run_app(args) == 2
    message = capsys.readouterr().err.strip()
    assert "--design" in message and "\n" not in message
    assert not (tmp_path / "p").exists()


def test_rerun_resumes_and_computes_nothing(tiny_run, capsys):
    import json

    problem, out = tiny_run
    before = (out / "trials.csv").read_text()
    capsys.readouterr()
    assert run_app(["optimize", str(problem), "-o", str(out), "--workers", "1", "--quiet"]) == 0
    verdict = json.loads((out / "verdict.json").read_text())["verdict"]
    assert f"verdict: {verdict} for trial" in capsys.readouterr().out  # the CLI says it, quiet or not
    after = (out / "trials.csv").read_text()
    strip = lambda text: [line.split(",")[:6] for line in text.splitlines()]  # noqa: E731 - wall times differ
    assert strip(after) == strip(before)
    report = (out / "report.md").read_text()
    cost = report.split("## Cost")[1].split("Wall time")[0]
    computed = [int(line.split("|")[3]) for line in cost.splitlines() if line.startswith("| ") and "stage" not in line and "---" not in line]
    assert computed and all(c == 0 for c in computed)  # every field and layout came from the store


@pytest.mark.parametrize(
    "change, field",
    [
        (('"layout.spacing" = "30:90:10 mm"', '"layout.spacing" = "90:30 mm"'), "parameters.layout.spacing"),
        (('"layout.spacing" = "30:90:10 mm"', '"layout.spacing" = "30:90 deg"'), "parameters.layout.spacing"),
        (('"layout.spacing" = "30:90:10 mm"', '"finger.joints[9].stiffness" = "0.1:0.2 N*m/rad"'), "finger.joints[9].stiffness"),
        (('trials = 4', 'trials = 0'), "search.trials"),
        (('parallel = 2', 'sampler = "grid"'), "search.sampler"),
        (('object_radii = "40 mm"', 'object_radii = "40 mm"\ncombine = "best"'), "objective.combine"),
        (('object_radii = "40 mm"', 'object_radii = "40 mm"\nweights = [1, 2]'), "objective.weights"),
        (('resolution = "test"', 'resolution = "ultra"'), "search.resolution"),
        (('parallel = 2', 'parallel = 2\nfield_engine = "fast"'), "search.field_engine"),
        (('parallel = 2', 'parallel = 2\nconfirm_rotations = 0'), "search.confirm_rotations"),
    ],
)
def test_bad_input_names_the_field(tmp_path, examples_dir, capsys, change, field):
    text = TINY.format(design=examples_dir / "paper_hand.toml").replace(*change)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert run_app(["optimize", str(path), "-o", str(tmp_path / "out")]) == 2
    message = capsys.readouterr().err.strip()
    assert message.startswith("handeval: error:") and field in message and "\n" not in message


def test_resolutions_are_handeval_papers():
    from handeval.analysis.paper import RESOLUTIONS as PAPER
    from handeval.optimize.problem import RESOLUTIONS

    for name, (finger, hand, levels) in RESOLUTIONS.items():
        assert (PAPER[name].finger_spacing, PAPER[name].hand_spacing, PAPER[name].tendon_levels) == (finger, hand, levels)


def test_search_layout_task_gives_the_study_tasks_volumes_and_rotations_are_reported(tiny_run):
    # the search's task finds the objective's goal only; the study's finds both goals: the same volume under the goal
    import math as m

    from handeval.optimize.evaluate import Evaluator, rotation_angles, rotated
    from handeval.optimize.problem import load_problem
    from handeval.study import open_study
    from handeval.study.runner import layout_task

    problem_path, out = tiny_run
    problem = load_problem(problem_path)
    designs = [problem.design, rotated(problem.design, m.radians(90))]
    with open_study(out / "store", name="check", workers=1, quiet=True) as session:
        evaluator = Evaluator(problem, problem.search.resolution, session)
        ours = evaluator.evaluate(designs)
        evaluator.task = layout_task
        theirs = evaluator.evaluate(designs)
    assert ours == theirs and all(v is not None for v in ours)
    assert rotation_angles(4) == [0.0, m.pi / 16, m.pi / 8, 3 * m.pi / 16]
    assert [f.angle for f in designs[1].fingers] == [f.angle + m.radians(90) for f in problem.design.fingers]
    report = (out / "report.md").read_text()
    assert "superposition (mean of 4 rotations)" in report and "sd / mean over the rotations" in report


def test_the_verdict_follows_its_checks_in_every_output(tiny_run):
    """verdict.json, report.md and best_design.toml say the same, and the verdict is its checks' (real values: the
    whole-hand field on the top candidate and the baseline, like for like, and the direct test on both)."""
    import json

    from handeval import load_design
    from handeval.optimize.verdict import CONFIRMED, Check, decide

    _, out = tiny_run
    data = json.loads((out / "verdict.json").read_text())
    checks = [Check(c["check"], c["how"], *(math.nan if c[k] is None else c[k] for k in ("candidate", "baseline")),
                    c["says"]) for c in data["checks"]]
    assert [c.name for c in checks] == ["superposition", "whole-hand field", "direct test"]
    whole = checks[1]
    assert math.isfinite(whole.candidate) and math.isfinite(whole.baseline)  # both computed
    assert data["verdict"] == decide(checks)
    for c in checks[:2]:  # a value check says the candidate exactly where it scores more
        assert c.says == ("candidate" if c.candidate > c.baseline else "baseline")
    report = (out / "report.md").read_text()
    assert f"**Verdict: {data['verdict']}" in report
    best = load_design(out / "best_design.toml")
    if data["verdict"] == CONFIRMED:
        assert data["best_design_is"] == "candidate" and not (out / "candidate_design.toml").exists()
    else:
        assert data["best_design_is"] == "baseline"
        assert load_design(out / "candidate_design.toml").fingers != best.fingers


def test_the_whole_hand_near_the_region_gives_the_whole_hands_volume(tiny_run):
    """The region scope (whole hand on the superposed region and a margin, grown off the seam) against the whole
    hand at every hand point, on the tiny run's top candidate: the same volume, with fewer points simulated."""
    from handeval.optimize.confirm import top_trials, whole_hand_selections, whole_hand_volumes
    from handeval.optimize.evaluate import Evaluator
    from handeval.optimize.problem import design_with, load_problem
    from handeval.optimize.search import run_search
    from handeval.study import open_study

    problem_path, out = tiny_run
    problem = load_problem(problem_path)
    radii = problem.objective.radii
    with open_study(out / "store", name="check", workers=1, quiet=True) as session:
        evaluator = Evaluator(problem, problem.search.confirm_resolution, session)
        top = top_trials(problem, run_search(problem, out, session))[0]
        design = design_with(problem.design, dict(top.params))
        margin = 2 * evaluator.res.hand_spacing  # the default, as in the run (its points come from the store)
        near, near_points, converged = whole_hand_volumes(
            problem, evaluator, design, whole_hand_selections(evaluator, design, radii, "region", margin), margin)
        every, every_points, _ = whole_hand_volumes(
            problem, evaluator, design, whole_hand_selections(evaluator, design, radii, "all", 0.0))
    assert converged and near is not None and every is not None
    assert near == every and every[radii[0]] > 0
    assert near_points < every_points
