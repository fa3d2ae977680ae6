"""The paper report's convergence wording: a change from an empty region is said as such, and the fine run's caveat
does not send the reader to --resolution fine."""

from __future__ import annotations

import math

from handeval.report.paper_report import _change_text, _finer_hint


def test_a_change_from_an_empty_region_is_named_not_n_a():
    assert _change_text(-0.489, 5.5) == "changes by -48.9%"
    assert _change_text(math.nan, 0.0) == "grows from an empty region (no relative change)"
    assert _change_text(None, 0.0) == "grows from an empty region (no relative change)"


def test_the_fine_caveat_points_past_the_built_in_resolutions():
    assert "--resolution fine" in _finer_hint("quick")
    assert "--resolution fine" not in _finer_hint("fine") and "handeval study" in _finer_hint("fine")
