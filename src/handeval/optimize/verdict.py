"""The confirmation's verdict: what its independent checks say about the top candidate against the baseline.

Each check compares the search's top candidate (after the confirmation's
ranking) with the baseline, like for like (same resolution, same method,
same alignment):

- *superposition* at the confirmation resolution (mean over the rotations);
- the *whole-hand field* (every finger simulated together, so fingers that
  meet count), on both designs at the same resolution and scope;
- the *direct test* (method 1) at one radius.

A check *says* ``"candidate"`` (the candidate scores more), ``"baseline"``
(it does not: a tie is no gain) or ``"undecided"`` (not computed, or the
direct test cannot separate the two within its noise). The verdict:

- ``"confirmed gain"``: every check that decides says the candidate;
- ``"no confirmed gain"``: every check that decides says the baseline (or there is no candidate);
- ``"inconclusive"``: the deciding checks disagree, or none decides.

Only a confirmed gain makes the candidate the result; the other two keep the
baseline as ``best_design.toml``, and the report, the CLI and ``verdict.json``
say which it is and which check said what.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

CONFIRMED = "confirmed gain"
NO_GAIN = "no confirmed gain"
INCONCLUSIVE = "inconclusive"

# The direct test on starts drawn from a region estimates a volume with a binomial standard error: two volumes
# closer than this many standard errors of their difference (about 95 % two-sided) are not told apart.
DIRECT_SEPARATION = 2.0


@dataclasses.dataclass(frozen=True)
class Check:
    """One check of the candidate against the baseline.

    Attributes
    ----------
    name : str
        ``"superposition"``, ``"whole-hand field"`` or ``"direct test"``.
    how : str
        Where and how it was measured, in words (resolution, rotations, scope, radius).
    candidate, baseline : float
        The two values: objectives (superposition, whole hand) or volumes in m^3 (direct test); NaN where not computed.
    says : str
        ``"candidate"``, ``"baseline"`` or ``"undecided"``.
    candidate_se, baseline_se : float
        Standard errors of the values (the direct test on region starts), else NaN.
    unit : str
        ``""`` for objectives, ``"cm^3"`` for volumes (the values stay SI; the unit is for display).
    """

    name: str
    how: str
    candidate: float
    baseline: float
    says: str
    candidate_se: float = math.nan
    baseline_se: float = math.nan
    unit: str = ""

    @property
    def outcome(self) -> str:
        """What the check found, in words: ``"candidate"``, ``"baseline"``, ``"cannot tell"`` (both values
        computed, undecided) or ``"not computed"``."""
        if self.says != "undecided":
            return self.says
        return "cannot tell" if math.isfinite(self.candidate) and math.isfinite(self.baseline) else "not computed"

    def values_text(self, candidate_label: str, baseline_label: str) -> str:
        """The two values in words, e.g. ``"trial 16 1.409 against the baseline's 2.131"``."""
        scale = 1e6 if self.unit == "cm^3" else 1.0
        unit = f" {self.unit}" if self.unit else ""

        def show(value: float, se: float) -> str:
            if not math.isfinite(value):
                return "n/a"
            return f"{value * scale:.4g}" + (f" ± {se * scale:.2g}" if math.isfinite(se) else "") + unit

        return (f"{candidate_label} {show(self.candidate, self.candidate_se)} against {baseline_label} "
                f"{show(self.baseline, self.baseline_se)}")


def value_check(name: str, how: str, candidate: float, baseline: float) -> Check:
    """A check of two objectives: the candidate if it scores more, else the baseline; undecided where one is NaN."""
    if not (math.isfinite(candidate) and math.isfinite(baseline)):
        says = "undecided"
    else:
        says = "candidate" if candidate > baseline else "baseline"
    return Check(name, how, candidate, baseline, says)


def direct_check(how: str, candidate: float, baseline: float, candidate_se: float = math.nan,
                 baseline_se: float = math.nan) -> Check:
    """The direct test's check of two acquired volumes (m^3) with their standard errors (NaN: exact counts).

    Undecided where both are zero (neither acquires on these starts) or the difference is within
    :data:`DIRECT_SEPARATION` standard errors of the difference.
    """
    if not (math.isfinite(candidate) and math.isfinite(baseline)) or candidate == baseline == 0.0:
        says = "undecided"
    else:
        se = math.hypot(*(s if math.isfinite(s) else 0.0 for s in (candidate_se, baseline_se)))
        if abs(candidate - baseline) <= DIRECT_SEPARATION * se:
            says = "undecided"
        else:
            says = "candidate" if candidate > baseline else "baseline"
    return Check("direct test", how, candidate, baseline, says, candidate_se, baseline_se, unit="cm^3")


def decide(checks: Sequence[Check], has_candidate: bool = True) -> str:
    """The verdict of ``checks`` (see the module docstring)."""
    if not has_candidate:
        return NO_GAIN
    votes = {c.says for c in checks if c.says != "undecided"}
    if votes == {"candidate"}:
        return CONFIRMED
    if votes == {"baseline"}:
        return NO_GAIN
    return INCONCLUSIVE


@dataclasses.dataclass(frozen=True)
class Verdict:
    """The confirmation's verdict on the top candidate (None without one) against the baseline."""

    status: str
    candidate: str | None
    baseline: str
    checks: tuple[Check, ...]

    @classmethod
    def of(cls, candidate: str | None, baseline: str, checks: Sequence[Check]) -> "Verdict":
        return cls(decide(checks, candidate is not None), candidate, baseline, tuple(checks))

    def check_lines(self) -> list[str]:
        """One phrase per check: its name, how, what it says and the two values."""
        out = []
        for c in self.checks:
            said = {"candidate": f"says {self.candidate}", "baseline": f"says {self.baseline}"}.get(c.outcome, c.outcome)
            out.append(f"{c.name} ({c.how}) {said}: {c.values_text(self.candidate or 'no candidate', self.baseline)}")
        return out

    def text(self) -> str:
        """The verdict in one line, e.g. ``inconclusive: superposition (...) says the baseline: ...; ...``."""
        if self.candidate is None:
            return f"{self.status}: no feasible candidate to confirm"
        return f"{self.status} for {self.candidate}: " + "; ".join(self.check_lines())

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (``verdict.json``); volumes in m^3."""
        return {"verdict": self.status, "candidate": self.candidate, "baseline": self.baseline,
                "checks": [{"check": c.name, "how": c.how, "says": c.says,
                            "candidate": _json(c.candidate), "baseline": _json(c.baseline),
                            "candidate_se": _json(c.candidate_se), "baseline_se": _json(c.baseline_se),
                            "unit": "m^3" if c.unit == "cm^3" else "objective"} for c in self.checks]}


def _json(value: float) -> float | None:
    return value if math.isfinite(value) else None
