"""The confirmation's verdict: disagreeing checks are inconclusive, never a confirmed gain nor silently no gain."""

from __future__ import annotations

import math

from handeval.optimize.verdict import CONFIRMED, INCONCLUSIVE, NO_GAIN, Verdict, decide, direct_check, value_check


def bench_b_checks():
    """The three checks of bench (b), 2026-12-20 (docs/optimize.md): TPE's trial 16 against the Table III finger at
    theta 120 deg, s 50 mm. Fine superposition (4 rotations) 1.409 against 2.131; the whole-hand field at quick 1.354
    against 0.002; method 1 (r = 20 mm, 32 starts from each region) 66 +- 16 against 75 +- 21 cm^3."""
    return [value_check("superposition", "at fine, mean of 4 rotations", 1.409, 2.131),
            value_check("whole-hand field", "at quick, every hand point, 0 deg", 1.354, 0.002),
            direct_check("method 1, r = 20 mm", 66e-6, 75e-6, 16e-6, 21e-6)]


def test_the_bench_b_disagreement_is_inconclusive():
    checks = bench_b_checks()
    assert [c.says for c in checks] == ["baseline", "candidate", "undecided"]
    verdict = Verdict.of("trial 16", "the baseline", checks)
    assert verdict.status == INCONCLUSIVE
    text = verdict.text()
    assert text.startswith("inconclusive for trial 16: superposition")
    assert "says the baseline" in text and "says trial 16" in text and "cannot tell" in text
    data = verdict.to_dict()
    assert data["verdict"] == INCONCLUSIVE and [c["says"] for c in data["checks"]] == ["baseline", "candidate", "undecided"]


def test_agreeing_checks_decide_and_undecided_ones_do_not_vote():
    sup, whole, direct = bench_b_checks()
    assert decide([sup, value_check("whole-hand field", "", 0.001, 0.002), direct]) == NO_GAIN
    assert decide([value_check("superposition", "", 2.2, 2.131), whole, direct]) == CONFIRMED
    assert decide([direct]) == INCONCLUSIVE  # nothing decides
    assert decide([sup], has_candidate=False) == NO_GAIN


def test_a_tie_is_no_gain_and_the_direct_test_separates_only_beyond_its_noise():
    assert value_check("superposition", "", 1.0, 1.0).says == "baseline"
    assert value_check("whole-hand field", "", math.nan, 1.0).says == "undecided"
    assert direct_check("", 0.0, 0.0).says == "undecided"  # neither acquires
    assert direct_check("", 1e-6, 0.0).says == "candidate"  # grid starts: exact counts
    # 2 standard errors of the difference: sqrt(16^2 + 21^2) = 26.4 cm^3
    assert direct_check("", 75e-6 + 52e-6, 75e-6, 16e-6, 21e-6).says == "undecided"
    assert direct_check("", 75e-6 + 54e-6, 75e-6, 16e-6, 21e-6).says == "candidate"
