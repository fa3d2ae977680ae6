"""``handeval readings --resolution test`` end to end: a verdict for every reading, goal and finding, from its own data."""

from __future__ import annotations

import csv
import json
import math

import pytest

from handeval.analysis.readings import READING_NAMES, available_goals, goal_rows
from handeval.analysis.readings_run import FINDINGS
from handeval.cli import run_app
from handeval.report.findings import paper_findings, verdict
from handeval.report.table import read_csv


def read_table(path):
    """A CSV of text and numbers (verdicts.csv, best_spacing.csv): numbers as floats, the rest as text."""
    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    for row in rows:
        for key in ("radius_mm", "best_s_mm", "best_mean_volume_cm3"):
            if key in row:
                row[key] = float(row[key])
    return rows


@pytest.fixture(scope="module")
def readings_run(tmp_path_factory, shared_store):
    out = tmp_path_factory.mktemp("readings")
    code = run_app(["readings", "--resolution", "test", "-o", str(out), "--store-dir", str(shared_store),
                    "--workers", "1", "--quiet"])
    assert code == 0
    return out


def test_every_reading_goal_and_finding_has_a_verdict(readings_run):
    rows = read_table(readings_run / "verdicts.csv")
    expected = {(r, g, f) for r in READING_NAMES for g in available_goals() for f in FINDINGS}
    assert {(row["reading"], row["goal"], row["finding"]) for row in rows} == expected
    assert len(rows) == len(expected)
    assert all(row["agrees"] in ("true", "false") and row["evidence"] for row in rows)
    assert all(row["verdict"] in ("agrees", "disagrees", "box only", "cannot be checked") for row in rows)
    json.loads((readings_run / "readings.json").read_text(), parse_constant=_no_constant)  # strict JSON: no Infinity/NaN


def _no_constant(name):
    raise AssertionError(f"readings.json holds {name}")


def test_verdicts_are_computed_from_each_readings_own_results(readings_run):
    verdicts = {(r["reading"], r["goal"], r["finding"]): r for r in read_table(readings_run / "verdicts.csv")}
    best = {(r["reading"], r["goal"], r["radius_mm"]): r for r in read_table(readings_run / "best_spacing.csv")}
    document = json.loads((readings_run / "readings.json").read_text())
    for name in READING_NAMES:
        results = read_csv(readings_run / name / "results.csv")
        assert results, name
        for goal in available_goals():
            findings = paper_findings(goal_rows(results, goal))
            for finding in FINDINGS:
                row = verdicts[(name, goal, finding)]
                assert str(row["agrees"]).lower() == str(findings[finding]["agrees"]).lower(), (name, goal, finding)
                assert row["verdict"] == verdict(findings[finding]), (name, goal, finding)
            for radius, data in findings["spacing"]["per_radius"].items():
                got = best[(name, goal, radius)]["best_s_mm"]
                assert (math.isnan(got) and math.isnan(data["best_s_mm"])) or got == data["best_s_mm"]
            overall = findings["spacing"]["overall"]
            if overall is not None:
                assert f"overall best s {overall['best_s_mm']:g} mm" in verdicts[(name, goal, "spacing")]["evidence"]
    assert document["best"] in {f"{r}, {g} goal" for r in READING_NAMES for g in available_goals()}


def test_the_readings_differ_where_they_should(readings_run):
    """Different fingers, sizes, tilts and heights give different results (a run that ignored a reading would not)."""
    tables = {name: read_csv(readings_run / name / "results.csv") for name in READING_NAMES}
    # both goals' volumes: at the test resolution every stable region may be empty in two readings alike
    def key(r):
        return (r["series"], r["theta_deg"], r["s_mm"], r["volume_stable_cm3"], r["volume_paper_cm3"])

    base = [key(r) for r in tables["as-written"]]
    for name in READING_NAMES[1:]:
        rows = [key(r) for r in tables[name]]
        assert rows != base, name
    assert max(r["s_mm"] for r in tables["as-written"]) > 70.0  # the sweep goes past the paper's range


def test_report_and_best_figures(readings_run):
    report = (readings_run / "report.md").read_text()
    for name in READING_NAMES:
        assert f"`{name}`" in report
    assert (readings_run / "best" / "fig9_volume_curves.png").read_bytes().startswith(b"\x89PNG")
    assert "## Reading of the paper" in (readings_run / "best" / "report.md").read_text()
    page = (readings_run / "report.html").read_text()
    assert "Verdicts" in page and 'src="best/fig9_volume_curves.png"' in page


def test_confirmation_compares_the_verdicts_of_two_results(readings_run):
    """confirmation_rows judges the second results itself: the same rows flip nothing, another reading's rows
    flip exactly the verdicts in which the two readings differ (each judged from its own results.csv)."""
    from types import SimpleNamespace

    from handeval.analysis.readings_run import confirmation_rows, judge

    tables = {name: read_csv(readings_run / name / "results.csv") for name in READING_NAMES}
    verdicts = [judge(tables["as-written"], "as-written", goal) for goal in available_goals()]
    same = confirmation_rows(verdicts, SimpleNamespace(rows=tables["as-written"]), "as-written", "test", "fine")
    assert len(same) == len(available_goals()) * len(FINDINGS) and not any(c["flips"] for c in same)
    assert all(c["evidence_test"] == c["evidence_fine"] for c in same)
    for other in READING_NAMES[1:]:
        rows = confirmation_rows(verdicts, SimpleNamespace(rows=tables[other]), "as-written", "test", "fine")
        theirs = {(g, f): verdict(paper_findings(goal_rows(tables[other], g))[f])
                  for g in available_goals() for f in FINDINGS}
        for c in rows:
            assert c["fine"] == theirs[(c["goal"], c["finding"])]
            assert c["flips"] == (c["test"] != c["fine"])


@pytest.mark.parametrize("args, field", [(["--resolution", "coarse"], "--resolution"), (["--only", "as-read"], "reading"),
                                         (["--confirm", "finer"], "--resolution"), (["--confirm", "quick"], "--confirm"),
                                         (["--only", ","], "--only")])
def test_bad_options_are_one_line_errors(tmp_path, capsys, args, field):
    code = run_app(["readings", "-o", str(tmp_path / "out"), "--quiet", *args])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and field in err
