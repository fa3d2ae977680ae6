"""Named readings of the paper: each one a documented change of the Analysis II design or study.

The paper leaves choices open and is inconsistent in places (see
``docs/readings.md`` and ../shared/notes/paper.md). A *reading* names one way
to resolve them, as data: parameter paths set on the designs of the study
(:func:`handeval.study.sweep.set_value`) and a scale of the object sizes. Every
reading runs the same code: :func:`reading_study` applies it to the readings
sweep, which is the paper's Analysis II (:func:`handeval.analysis.paper.paper_study`)
with the spacing swept to :data:`READINGS_MAX_SPACING_MM`, so that the best
spacing is bracketed (the paper's own 0-70 mm stays in ``handeval paper``).

The acquisition goal is the second axis: every reading is evaluated under each
goal of :func:`available_goals` (the stable goal and the paper's geometric goal
at the palm, issue 11) from the same run: every results row carries the volume
under both (``volume_stable_cm3``, ``volume_paper_cm3``).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from handeval.analysis.paper import MM, DEG, RESOLUTIONS, Resolution, paper_study
from handeval.design.errors import DesignError
from handeval.study.sweep import Parameter, Series, Study, apply_values

# The readings sweep the spacing to here, mm, in the paper's 10 mm steps (its Fig. 9 stops at 70 mm).
READINGS_MAX_SPACING_MM = 100.0
READINGS_SPACING_STEP_MM = 10.0
# The CI resolution's spacings, mm, and orientations, deg: few (every reading runs in CI), but the spacing past
# the paper's range too, and two orientations for finding 2's spread.
READINGS_TEST_SPACINGS_MM = (0.0, 45.0, 90.0)
READINGS_TEST_THETAS_DEG = (100.0, 160.0)

# The splayed-rest reading's tilt of the finger bases away from the palm axis, deg.
SPLAYED_TILT_DEG = 20.0
# The base-height reading's heights of the base joints above the palm, mm (10 mm is as-written).
BASE_HEIGHTS_MM = (0.0, 20.0)


@dataclasses.dataclass(frozen=True)
class Reading:
    """One reading of the paper: what it changes in the Analysis II study, and why.

    Attributes
    ----------
    name : str
    changes : str
        What it changes, in words (the report's table).
    why : str
        The paper's text behind it.
    design_values : tuple of (str, float)
        Parameter paths and SI values set on the base designs of ``series``.
    series : tuple of str
        The series (``cylinder``, ``box``) whose design ``design_values`` change.
    size_scale : float
        Every object radius of the study is multiplied by this (0.5: the sizes are diameters).
    """

    name: str
    changes: str
    why: str
    design_values: tuple[tuple[str, float], ...] = ()
    series: tuple[str, ...] = ("cylinder", "box")
    size_scale: float = 1.0


def _base_height_reading(height_mm: float) -> Reading:
    return Reading(
        f"base-height-{height_mm:g}mm",
        f"base joints {height_mm:g} mm above the palm (palm.base_height; as-written: 10 mm)",
        "the paper never draws the rest pose or the palm; where the base joints sit above the palm plate decides "
        "how far a closing finger can sweep towards it",
        (("palm.base_height", height_mm * MM),),
    )


READINGS: tuple[Reading, ...] = (
    Reading("as-written", "nothing: Table III as written (10 mm finger diameter, sphere radii 20-50 mm, "
            "straight rest, base joints 10 mm above the palm)", "the reproduction's own choices"),
    Reading("finger-20mm", "finger diameter 20 mm (finger.phalanges[*].diameter of the cylinder series)",
            "Fig. 8's caption says \"20mm-diameter cylinders\"; Table III says 10 mm",
            (("finger.phalanges[*].diameter", 20 * MM),), series=("cylinder",)),
    Reading("sizes-are-diameters", "object sizes 20-50 mm read as diameters: radii 10-25 mm (box variant at 20 mm)",
            "Table III lists radii 20-50 mm but the captions say \"50mm object\" and \"40mm sphere\"",
            size_scale=0.5),
    Reading("splayed-rest", f"finger bases tilted {SPLAYED_TILT_DEG:g} deg away from the palm axis (palm.base_tilt): "
            "the fingers lean outward at rest", "the rest pose is never drawn; many underactuated hands are built "
            "with splayed fingers", (("palm.base_tilt", SPLAYED_TILT_DEG * DEG),)),
    *(_base_height_reading(h) for h in BASE_HEIGHTS_MM),
)

READING_NAMES: tuple[str, ...] = tuple(r.name for r in READINGS)


def available_goals() -> tuple[str, ...]:
    """The goals every study's rows carry a volume for (``volume_<goal>_cm3``): :data:`handeval.region.GOAL_NAMES`."""
    from handeval.region import GOAL_NAMES

    return tuple(GOAL_NAMES)


def reading(name: str) -> Reading:
    """The reading called ``name`` (raises :class:`DesignError` naming the known ones)."""
    for r in READINGS:
        if r.name == name:
            return r
    raise DesignError("reading", name, f"one of {', '.join(READING_NAMES)}")


def readings_resolution(resolution: str) -> Resolution:
    """The paper's resolution ``resolution`` with the readings' spacings (to :data:`READINGS_MAX_SPACING_MM`) and
    the quick resolution's box radius (see :func:`readings_base_study`)."""
    if resolution not in RESOLUTIONS:
        raise DesignError("--resolution", resolution, f"one of {', '.join(RESOLUTIONS)}")
    if resolution == "test":
        spacings = tuple(s * MM for s in READINGS_TEST_SPACINGS_MM)
        return dataclasses.replace(RESOLUTIONS[resolution], spacings=spacings,
                                   thetas=tuple(t * DEG for t in READINGS_TEST_THETAS_DEG))
    n = int(round(READINGS_MAX_SPACING_MM / READINGS_SPACING_STEP_MM))
    spacings = tuple(k * READINGS_SPACING_STEP_MM * MM for k in range(n + 1))
    return dataclasses.replace(RESOLUTIONS[resolution], spacings=spacings, box_radii=RESOLUTIONS["quick"].box_radii)


def _with_radii(series: Series, radii: tuple[float, ...]) -> Series:
    """``series`` at the object radii ``radii``, m (its design keeps Table III's list, as the paper study's does)."""
    return dataclasses.replace(series, object_radii=radii)


def readings_base_study(resolution: str) -> tuple[Study, Resolution]:
    """The as-written readings study: the paper's sweep at ``resolution``, spacing to 100 mm.

    The box series is at the quick resolution's radius (Fig. 8's 40 mm, also the test resolution's) at every
    resolution (:func:`readings_resolution`), so that a verdict that flips between two resolutions flips for their grids
    alone, and the fine confirmation costs half (the fine paper study's box at every radius is 4 of its 8 fields
    and 176 of its 352 layouts).
    """
    res = readings_resolution(resolution)
    study, _ = paper_study(resolution)
    sweep = (Parameter("layout.theta", res.thetas, "angle"), Parameter("layout.spacing", res.spacings, "length"))
    series = tuple(_with_radii(dataclasses.replace(s, parameters=sweep), res.box_radii) if s.name == "box"
                   else dataclasses.replace(s, parameters=sweep) for s in study.series)
    # No whole-hand check of the best layouts (``handeval paper --resolution fine`` runs it): it replaces no
    # volume, so no verdict, and on the fine hand points it is about 24 min per layout (57 whole-hand points/s,
    # README), 8 layouts per reading.
    grid = study.grid.replace(whole_hand="off")
    return dataclasses.replace(study, name=f"readings_{resolution}", series=series, grid=grid), res


def apply_reading(study: Study, chosen: Reading) -> Study:
    """``study`` changed as ``chosen`` says: its design values on the named series, its object sizes scaled."""
    series = []
    for s in study.series:
        design = s.design
        if s.name in chosen.series and chosen.design_values:
            design = apply_values(design, chosen.design_values)
        radii = tuple(r * chosen.size_scale for r in s.object_radii)
        if chosen.size_scale != 1.0:
            design = design.replace(object_radii=tuple(r * chosen.size_scale for r in design.object_radii))
        series.append(dataclasses.replace(s, design=design, object_radii=radii))
    return dataclasses.replace(study, name=f"{study.name}_{chosen.name}", series=tuple(series))


def reading_study(name: str, resolution: str = "quick") -> tuple[Study, Resolution]:
    """The study of reading ``name`` at ``resolution`` (see :func:`readings_base_study`)."""
    chosen = reading(name)
    study, res = readings_base_study(resolution)
    return apply_reading(study, chosen), res


def goal_rows(rows: list[dict[str, Any]], goal: str) -> list[dict[str, Any]]:
    """The rows with ``volume_cm3`` (and ``goal``) of ``goal`` (:func:`handeval.report.findings.rows_under_goal`)."""
    from handeval.report.findings import rows_under_goal

    if goal not in available_goals():
        raise DesignError("goal", goal, f"one of {', '.join(available_goals())}")
    return [{**row, "goal": goal} if "goal" in row else row for row in rows_under_goal(rows, goal)]


def with_goal(study: Study, goal: str) -> Study:
    """``study`` with its region goal (``[grid] goal``) set to ``goal``."""
    return dataclasses.replace(study, grid=study.grid.replace(goal=goal))


def variant_name(name: str, goal: str) -> str:
    """The table's name of reading ``name`` under ``goal``, e.g. ``as-written, paper goal``."""
    return f"{name}, {goal} goal"


__all__ = [
    "Reading",
    "READINGS",
    "READING_NAMES",
    "reading",
    "reading_study",
    "readings_base_study",
    "readings_resolution",
    "apply_reading",
    "available_goals",
    "goal_rows",
    "with_goal",
    "variant_name",
]
