"""Acquisition regions: triangulation, successor graph, reachability, volume, sectors.

Public names load their modules on first use (:mod:`handeval._lazy`).
"""

from typing import TYPE_CHECKING

from handeval._lazy import lazy_exports

if TYPE_CHECKING:
    from handeval.region.acquisition import SINK_RTOL as SINK_RTOL
    from handeval.region.acquisition import Region as Region
    from handeval.region.acquisition import acquisition_region as acquisition_region
    from handeval.region.goal import DEFAULT_GOAL as DEFAULT_GOAL
    from handeval.region.goal import GOAL_NAMES as GOAL_NAMES
    from handeval.region.goal import PalmGoal as PalmGoal
    from handeval.region.goal import StableGoal as StableGoal
    from handeval.region.goal import goal_for as goal_for
    from handeval.region.rests import Rests as Rests
    from handeval.region.rests import seat_summary as seat_summary
    from handeval.region.reach import closure_eq1 as closure_eq1
    from handeval.region.reach import reaches_goal as reaches_goal
    from handeval.region.reach import reaches_goal_eq1 as reaches_goal_eq1
    from handeval.region.triangulation import Triangulation as Triangulation
    from handeval.region.points import lattice_points as lattice_points
    from handeval.region.points import scattered_points as scattered_points
    from handeval.region.sectors import SectorVolumes as SectorVolumes
    from handeval.region.sectors import sector_volumes as sector_volumes
    from handeval.region.resample import covered_elements as covered_elements

_EXPORTS = {
    "SINK_RTOL": "handeval.region.acquisition",
    "Region": "handeval.region.acquisition",
    "acquisition_region": "handeval.region.acquisition",
    "DEFAULT_GOAL": "handeval.region.goal",
    "GOAL_NAMES": "handeval.region.goal",
    "PalmGoal": "handeval.region.goal",
    "StableGoal": "handeval.region.goal",
    "goal_for": "handeval.region.goal",
    "Rests": "handeval.region.rests",
    "seat_summary": "handeval.region.rests",
    "closure_eq1": "handeval.region.reach",
    "reaches_goal": "handeval.region.reach",
    "reaches_goal_eq1": "handeval.region.reach",
    "Triangulation": "handeval.region.triangulation",
    "lattice_points": "handeval.region.points",
    "scattered_points": "handeval.region.points",
    "SectorVolumes": "handeval.region.sectors",
    "sector_volumes": "handeval.region.sectors",
    "covered_elements": "handeval.region.resample",
}
__all__ = list(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
