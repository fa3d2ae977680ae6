"""The acquisition measure an optimisation maximises: the region layer's goals by name.

With the stable goal on the branch (``handeval.region.goal_for`` and
``GOAL_NAMES``, issue 11), every name it knows is accepted and "stable" is the
default; before that only "paper" (:class:`handeval.region.PalmGoal`, the
geometric disc on the palm) exists and is the default.
"""

from __future__ import annotations

from typing import Any


def goal_names() -> tuple[str, ...]:
    """The goal names the region layer offers."""
    import handeval.region as region

    return tuple(getattr(region, "GOAL_NAMES", ("paper",)))


def default_goal() -> str:
    """"stable" where the region layer has it, else "paper"."""
    return "stable" if "stable" in goal_names() else "paper"


def goal_object(name: str, object_radius: float) -> Any:
    """The goal object of ``name`` for a sphere of ``object_radius`` m (for ``acquisition_region``)."""
    import handeval.region as region

    if hasattr(region, "goal_for"):
        return region.goal_for(name, object_radius)
    from handeval.design.errors import DesignError

    if name != "paper":
        raise DesignError("objective.goal", name, f"one of {', '.join(goal_names())}")
    return region.PalmGoal(object_radius=object_radius)
