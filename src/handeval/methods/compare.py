"""Cross-validation of method 3 (force field) against methods 1 (direct test) and 2 (pull-out).

:func:`compare_methods` runs, on one design and sphere:

1. method 1 and method 3 (whole hand, no superposition) on the same hand grid,
   frictionless and then with friction, and compares their acquisition regions
   on one triangulation (:func:`region_comparison`);
2. method 2 along hemisphere directions, beside the largest method 3
   restoring force met along each pull direction from the grasp
   (:func:`restoring_forces`);
3. the superposition error: the frictionless whole-hand field against one
   finger's field superposed (:func:`handeval.methods.superposition.compare_fields`);
4. per friction, the rests checked by the other method
   (:mod:`handeval.methods.rest_checks`): method 3's force at method 1's
   rests, and method 1 released at method 3's stable seats.

Everything here works on arrays that the comparison saves (see
:meth:`Comparison.save`), so its numbers can be recomputed from its data files.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from handeval.design.errors import DesignError
from handeval.design.types import HandDesign
from handeval.methods.direct import ACQUIRED, FAILED, OUTCOME_NAMES, DirectTestResult, RunSettings
from handeval.methods.pullout import PullOutResult, PullSettings

if TYPE_CHECKING:
    from handeval.field.dataset import ForceField
    from handeval.methods.rest_checks import RestChecks
    from handeval.methods.superposition import SuperpositionError

#: Height bands for "where": the lower half of the grid (near the palm) and the upper half.
HEIGHT_BANDS = ("near the palm", "upper half")
#: Method 1's starts are released this far off the grid, m, in a seeded direction each
#: (:func:`handeval.methods.direct.direct_test`'s ``symmetry_break``): a start on the palm axis of a
#: symmetric hand must not stay at a seat the field shows is unstable only because nothing breaks
#: the symmetry. A fraction of a millimetre, 1/50 of the finest comparison grid (10 mm).
SYMMETRY_BREAK = 0.2e-3


@dataclass(frozen=True)
class Resolution:
    """Grid sizes and schedules of a comparison.

    Attributes
    ----------
    name : str
    spacing : float
        Hand-grid spacing, m (also the single-finger grid's).
    half_width : float
        The hand grid spans ``|x|, |y| <= half_width``, m (nodes at multiples of ``spacing``).
    height : float
        The hand grid spans ``z`` from the object resting on the palm to that plus ``height``, m.
    tendon_levels : int
        Method 3 levels up to the actuator force.
    n_directions : int
        Method 2 pull directions over the hemisphere.
    run : RunSettings
        Method 1 timing.
    pull : PullSettings
        Method 2 schedule.
    """

    name: str
    spacing: float
    half_width: float
    height: float
    tendon_levels: int
    n_directions: int
    run: RunSettings = field(default_factory=RunSettings)
    pull: PullSettings = field(default_factory=PullSettings)


RESOLUTIONS: dict[str, Resolution] = {
    # 27 points, 2 directions: for CI (seconds), not for conclusions.
    "test": Resolution(
        "test", 0.02, 0.02, 0.04, 2, 2,
        RunSettings(ramp_time=0.5, max_time=3.0),
        PullSettings(growth=2.0, bisections=1, level_time=0.5),
    ),  # fmt: skip
    # 7 x 7 x 6 points at 20 mm, 6 directions: minutes on two cores.
    "quick": Resolution("quick", 0.02, 0.06, 0.1, 4, 6),
    # 17 x 17 x 15 points at 10 mm, 24 directions.
    "full": Resolution("full", 0.01, 0.08, 0.14, 8, 24),
}


def resolve_resolution(resolution: "str | Resolution") -> Resolution:
    if isinstance(resolution, Resolution):
        return resolution
    if resolution not in RESOLUTIONS:
        raise DesignError("resolution", resolution, f"one of {', '.join(RESOLUTIONS)}")
    return RESOLUTIONS[resolution]


def hand_grid(object_radius: float, resolution: Resolution) -> np.ndarray:
    """(n, 3) hand-frame grid, m: ``|x|, |y| <= half_width`` and ``z`` from ``object_radius`` up by ``height``.

    The seat on the palm centre, ``(0, 0, object_radius)``, is a node.
    """
    h = resolution.spacing
    k = int(round(resolution.half_width / h))
    xy = h * np.arange(-k, k + 1)
    z = object_radius + h * np.arange(int(round(resolution.height / h)) + 1)
    mesh = np.meshgrid(xy, xy, z, indexing="ij")
    return np.round(np.column_stack([m.ravel() for m in mesh]), 12)


# --- method 1 against method 3 ---------------------------------------------------------------


@dataclass
class RegionComparison:
    """Method 1 region against method 3 region on one triangulation of the shared points.

    Attributes
    ----------
    method1 : (m,) bool
        Elements all of whose vertices method 1 acquired.
    method3 : (m,) bool
        Elements in method 3's acquisition region.
    compared : (m,) bool
        Elements with no failed method 1 vertex and no invalid method 3 vertex.
    element_volume : (m,) float, m^3
    centroids : (m, 3) float, m
    goal : str
        Method 3's goal (:func:`handeval.region.goal_for`).
    jaccard : float
        Volume-weighted overlap of ``method1`` and ``method3`` over ``compared``;
        NaN when both are empty (nothing to compare).
    precision, recall : float
        Volume of ``method1 & method3`` over method 3's volume (how much of
        what method 3 predicts method 1 confirms) and over method 1's (how much
        of what method 1 acquires method 3 predicts); NaN when the divisor is 0.
    method1_volume, method3_volume, both_volume : float, m^3 (over ``compared``)
    method3_only_volume, method1_only_volume : float, m^3
    excluded_method1, excluded_method3 : int
        Elements left out for a failed method 1 vertex / an invalid method 3 vertex.
    where : dict
        For ``method3_only`` and ``method1_only``: volume per side (the finger
        each centroid faces), per height band and in method 3's goal elements,
        cm^3, and the volume-weighted mean centroid, mm.
    outcomes : dict
        Method 1 outcomes (counts) of the non-acquired vertices of ``method3_only`` elements.
    region : Region or None
        Method 3's region (its rests under the stable goal).
    """

    method1: np.ndarray
    method3: np.ndarray
    compared: np.ndarray
    element_volume: np.ndarray
    centroids: np.ndarray
    goal: str
    jaccard: float
    precision: float
    recall: float
    method1_volume: float
    method3_volume: float
    both_volume: float
    method3_only_volume: float
    method1_only_volume: float
    excluded_method1: int
    excluded_method3: int
    where: dict
    outcomes: dict
    region: Any = None

    def summary(self) -> dict:
        return {
            "goal": self.goal,
            "jaccard": self.jaccard,
            "precision": self.precision,
            "recall": self.recall,
            "nothing_to_compare": bool(self.method1_volume == 0 and self.method3_volume == 0),
            "method1_volume_cm3": self.method1_volume * 1e6,
            "method3_volume_cm3": self.method3_volume * 1e6,
            "both_volume_cm3": self.both_volume * 1e6,
            "method3_only_volume_cm3": self.method3_only_volume * 1e6,
            "method1_only_volume_cm3": self.method1_only_volume * 1e6,
            "compared_elements": int(self.compared.sum()),
            "excluded_method1_elements": self.excluded_method1,
            "excluded_method3_elements": self.excluded_method3,
            "where": self.where,
            "method3_only_vertex_outcomes": self.outcomes,
        }


def _finger_angles(design: HandDesign) -> np.ndarray:
    return np.array([p.angle for p in design.fingers])


def _where(mask: np.ndarray, centroids: np.ndarray, volume: np.ndarray, design: HandDesign, z_mid: float, goal: np.ndarray) -> dict:
    """Volume of ``mask`` per side (nearest finger angle about the palm axis), height band and in the goal, cm^3."""
    angles = _finger_angles(design)
    phi = np.arctan2(centroids[:, 1], centroids[:, 0])
    gap = np.abs(np.angle(np.exp(1j * (phi[:, None] - angles[None, :]))))
    nearest = np.argmin(gap, axis=1)
    upper = centroids[:, 2] > z_mid
    total = float(volume[mask].sum())
    side = {f"finger {i}": float(volume[mask & (nearest == i)].sum()) * 1e6 for i in range(len(angles))}
    band = {HEIGHT_BANDS[0]: float(volume[mask & ~upper].sum()) * 1e6, HEIGHT_BANDS[1]: float(volume[mask & upper].sum()) * 1e6}
    mean = (volume[mask] @ centroids[mask]) / total if total > 0 else np.full(3, np.nan)
    return {
        "volume_cm3": total * 1e6,
        "side_cm3": side,
        "height_cm3": band,
        "goal_cm3": float(volume[mask & goal].sum()) * 1e6,
        "mean_centroid_mm": [float(v) for v in mean * 1e3],
    }


def region_overlap(method1: np.ndarray, method3: np.ndarray, volume: np.ndarray) -> dict[str, float]:
    """Volumes (m^3) of two element masks (m,) and of their overlap; Jaccard, precision and recall of method 3.

    Precision: the share of method 3's volume that method 1 acquires; recall: the share of method 1's
    volume that method 3 predicts (NaN when the divisor is 0); Jaccard NaN when both are empty.
    """
    from handeval.methods.superposition import region_jaccard

    both = float(volume[method1 & method3].sum())
    v1, v3 = float(volume[method1].sum()), float(volume[method3].sum())
    return {
        "method1_volume": v1,
        "method3_volume": v3,
        "both_volume": both,
        "jaccard": region_jaccard(method1, method3, volume),
        "precision": both / v3 if v3 > 0 else math.nan,
        "recall": both / v1 if v1 > 0 else math.nan,
    }


def region_comparison(
    design: HandDesign,
    object_radius: float,
    points: np.ndarray,
    outcome: np.ndarray,
    force: np.ndarray,
    valid: np.ndarray,
    *,
    triangulation=None,
    goal: str = "stable",
    friction: float = 0.0,
    held_on_palm: np.ndarray | None = None,
) -> RegionComparison:
    """Compare method 1 outcomes and a method 3 field given at the same points.

    Parameters
    ----------
    design : HandDesign
    object_radius : float, m
    points : (n, 3) float, m, hand frame
    outcome : (n,) int, method 1 codes (:data:`handeval.methods.direct.OUTCOME_NAMES`)
    force : (n, 3) float, N, method 3 force at full actuation
    valid : (n,) bool, method 3 usable points
    triangulation : Triangulation or None
    goal : str
        Method 3's goal (:func:`handeval.region.goal_for`): "stable" or "paper".
    friction : float
        The Coulomb coefficient of the case: under the stable goal the object
        sticks on the palm inside the friction cone.
    held_on_palm : (n,) bool or None
        Method 1's starts at rest on the palm, anywhere on it
        (:attr:`DirectTestResult.held_on_palm`). Under the stable goal these are
        method 1's acquired starts, as the stable goal counts a rest anywhere
        on the palm; the paper's goal keeps ``outcome``'s (its disc). None: the
        outcome's acquired starts under both goals.
    """
    from handeval.region import Triangulation, acquisition_region, goal_for

    tri = triangulation or Triangulation(points)
    region = acquisition_region(
        None, np.where(valid[:, None], force, 0.0), goal_for(goal, object_radius, friction), valid=valid, triangulation=tri
    )
    simplices = tri.simplices
    acquired = outcome == ACQUIRED
    if goal == "stable" and held_on_palm is not None:
        # The stable goal counts a rest anywhere on the palm; so does method 1 then (not only the disc).
        acquired = np.asarray(held_on_palm, dtype=bool)
    # An element is method 1's when at least half its vertices are acquired: each start stands for
    # the volume around it. (Requiring every vertex shrinks the region by a whole element layer:
    # 2.5 against about 57 cm^3 of acquired starts on a 10 mm grid, see docs/methods.md.)
    m1_all = 2 * acquired[simplices].sum(axis=1) >= simplices.shape[1]
    failed = (outcome == FAILED)[simplices].any(axis=1)
    compared = ~failed & ~region.excluded
    m1 = m1_all & compared
    m3 = region.reaches_goal & compared
    vol = tri.volumes
    centroids = tri.centroids
    z_mid = 0.5 * (points[:, 2].min() + points[:, 2].max())
    only3, only1 = m3 & ~m1, m1 & ~m3
    # what method 1 did at the vertices of elements that only method 3 acquires
    vertices = np.unique(simplices[only3])
    vertices = vertices[~acquired[vertices]]
    outcomes = {name: int(np.sum(outcome[vertices] == code)) for code, name in OUTCOME_NAMES.items()}
    overlap = region_overlap(m1, m3, vol)
    return RegionComparison(
        method1=m1,
        method3=m3,
        compared=compared,
        element_volume=vol,
        centroids=centroids,
        goal=goal,
        jaccard=overlap["jaccard"],
        precision=overlap["precision"],
        recall=overlap["recall"],
        method1_volume=overlap["method1_volume"],
        method3_volume=overlap["method3_volume"],
        both_volume=overlap["both_volume"],
        method3_only_volume=float(vol[only3].sum()),
        method1_only_volume=float(vol[only1].sum()),
        excluded_method1=int((failed & ~region.excluded).sum()),
        excluded_method3=int(region.excluded.sum()),
        where={
            "method3_only": _where(only3, centroids, vol, design, z_mid, region.goal),
            "method1_only": _where(only1, centroids, vol, design, z_mid, region.goal),
        },
        outcomes=outcomes,
        region=region,
    )


# --- method 2 against method 3 ---------------------------------------------------------------


@dataclass
class RestoringForces:
    """The largest method 3 restoring force along each pull direction from the grasp.

    Attributes
    ----------
    directions : (m, 3) float
    max_restoring : (m,) float, N: max over the ray of ``-F3(g + t d) . d`` (NaN: no usable sample)
    at_distance : (m,) float, m: the ``t`` of that maximum
    samples : (m, k) float, N: ``-F3 . d`` along the ray (NaN: outside the grid or near invalid points)
    distances : (k,) float, m
    """

    directions: np.ndarray
    max_restoring: np.ndarray
    at_distance: np.ndarray
    samples: np.ndarray
    distances: np.ndarray


def restoring_forces(
    points: np.ndarray, force: np.ndarray, valid: np.ndarray, grasp: np.ndarray, directions: np.ndarray, step: float
) -> RestoringForces:
    """Sample the method 3 field (trilinear, on its grid) along ``grasp + t d`` for each direction.

    Parameters
    ----------
    points : (n, 3) float, m: a full rectilinear grid (hand frame)
    force : (n, 3) float, N
    valid : (n,) bool: a sample that interpolates from an invalid point is NaN
    grasp : (3,) float, m: where method 2's grasp settled
    directions : (m, 3) float, unit
    step : float, m: spacing of the samples along the ray
    """
    from scipy.interpolate import RegularGridInterpolator

    from handeval.region.triangulation import grid_axes

    axes = grid_axes(points)
    if axes is None:
        raise DesignError("points", "scattered points", "a full rectilinear grid")
    index = tuple(np.searchsorted(a, points[:, k]) for k, a in enumerate(axes))
    cube = np.full(tuple(len(a) for a in axes) + (3,), np.nan)
    cube[index] = np.where(valid[:, None], force, np.nan)
    interp = RegularGridInterpolator(axes, cube, bounds_error=False, fill_value=np.nan)
    diagonal = float(np.linalg.norm([a[-1] - a[0] for a in axes]))
    distances = step * np.arange(1, int(diagonal / step) + 1)
    m = len(directions)
    samples = np.full((m, len(distances)), np.nan)
    if np.all(np.isfinite(grasp)):
        for i, d in enumerate(directions):
            f = interp(grasp[None, :] + distances[:, None] * d[None, :])
            samples[i] = -(f @ d)
    best = np.full(m, np.nan)
    at = np.full(m, np.nan)
    for i in range(m):
        finite = np.isfinite(samples[i])
        if finite.any():
            j = int(np.nanargmax(samples[i]))
            best[i], at[i] = samples[i, j], distances[j]
    return RestoringForces(directions, best, at, samples, distances)


# --- the whole comparison ----------------------------------------------------------------------


@dataclass
class FrictionCase:
    """Method 1 and method 3 at one Coulomb coefficient, and method 2 beside them."""

    friction: float
    direct: DirectTestResult
    field: ForceField  # whole hand
    regions: RegionComparison  # under the comparison's goal
    regions_by_goal: dict[str, RegionComparison]  # goal name -> RegionComparison, every goal of handeval.region.GOAL_NAMES
    pullout: PullOutResult
    restoring: RestoringForces
    rests: RestChecks | None = None  # method 3 at method 1's rests, method 1 at method 3's seats (stable goal)


@dataclass
class Comparison:
    """Everything :func:`compare_methods` computed."""

    design: HandDesign
    object_radius: float
    resolution: Resolution
    medium: str
    points: np.ndarray
    cases: list[FrictionCase]
    finger_field: ForceField  # finger 0
    superposition: SuperpositionError
    fingers_touch_at_rest: bool
    seconds: dict
    method1_mode: str = "water"  # handeval.methods.crossval.METHOD1_MODES: the direct test's loading path

    def summary(self) -> dict:
        """All the numbers of the report, JSON-ready (volumes cm^3, forces N, lengths mm)."""
        out: dict = {
            "design": self.design.name,
            "object_radius_mm": self.object_radius * 1e3,
            "resolution": self.resolution.name,
            "medium": self.medium,
            "method1_mode": self.method1_mode,
            "goal": self.cases[0].regions.goal if self.cases else "stable",
            "points": int(len(self.points)),
            "spacing_mm": self.resolution.spacing * 1e3,
            "fingers_touch_at_rest": bool(self.fingers_touch_at_rest),
            "seconds": self.seconds,
            "cases": [],
        }
        for case in self.cases:
            ds = case.field.dataset
            status = ds["status"].values[:, -1]
            out["cases"].append(
                {
                    "friction": case.friction,
                    "method1_outcomes": case.direct.counts(),
                    "method1_flags": case.direct.flag_counts(),
                    "method3_status": {int(k): int(np.sum(status == k)) for k in np.unique(status)},
                    "regions": case.regions.summary(),
                    "regions_by_goal": {g: r.summary() for g, r in case.regions_by_goal.items()},
                    "pullout": [
                        {
                            "direction": [float(v) for v in d],
                            "pullout_force_N": float(case.pullout.pullout_force[i]),
                            "status": int(case.pullout.status[i]),
                            "flags": int(case.pullout.flags[i]),
                            "method3_max_restoring_N": float(case.restoring.max_restoring[i]),
                            "method3_at_mm": float(case.restoring.at_distance[i] * 1e3),
                        }
                        for i, d in enumerate(case.pullout.directions)
                    ],
                    "grasp_position_mm": [float(v) for v in case.pullout.grasp_position * 1e3],
                    "rest_checks": case.rests.summary() if case.rests is not None else None,
                }
            )
        out["superposition"] = _json_ready(self.superposition.summary())
        out["superposition"]["finger_points"] = int(self.finger_field.n_points)
        return _json_ready(out)

    def save(self, folder: "str | Path") -> Path:
        """Write the data files under ``folder/data`` and ``folder/summary.json``; returns ``folder``."""
        folder = Path(folder)
        data = folder / "data"
        data.mkdir(parents=True, exist_ok=True)
        for case in self.cases:
            tag = case_tag(case.friction)
            case.direct.to_dataset().to_netcdf(data / f"method1_{tag}.nc", engine="h5netcdf")
            save_field(case.field, data / f"method3_{tag}.nc")
            case.pullout.to_dataset().to_netcdf(data / f"method2_{tag}.nc", engine="h5netcdf")
        save_field(self.finger_field, data / "method3_finger0_mu0.nc")
        (folder / "summary.json").write_text(json.dumps(self.summary(), indent=2, allow_nan=True) + "\n")
        return folder


def save_field(force_field, path: Path) -> None:
    """Write a ForceField as netCDF, with attributes netCDF can hold.

    netCDF has no null and no boolean: a None attribute (a settings default) is
    left out and a bool is written as 0/1. ``handeval.load_field`` reads it back.
    """
    ds = force_field.dataset.copy()
    ds.attrs = {k: (int(v) if isinstance(v, bool) else v) for k, v in ds.attrs.items() if v is not None}
    ds.to_netcdf(path, engine="h5netcdf", mode="w")


def case_tag(friction: float) -> str:
    """File tag of a friction case: ``mu0``, ``mu0.5``."""
    return f"mu{friction:g}"


def _json_ready(value):
    if isinstance(value, dict):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        return float(value)
    return value


def compare_methods(
    design: HandDesign,
    *,
    object_radius: float,
    resolution: "str | Resolution" = "quick",
    friction: float = 0.5,
    medium: str = "water",
    goal: str = "stable",
    method1_mode: str = "water",
    progress: Callable[[str], None] | None = None,
) -> Comparison:
    """Run methods 1, 2 and 3 on ``design`` and compare them (see the module docstring).

    Parameters
    ----------
    design : HandDesign
        Independent transmission (whole-hand method 3 needs it).
    object_radius : float, m
    resolution : str or Resolution
        A key of :data:`RESOLUTIONS` ("test", "quick", "full") or a Resolution.
    friction : float
        The Coulomb coefficient of the second case (the first is frictionless).
    medium : str
        Method 1 and 2 environment (:data:`handeval.methods.medium.MEDIA`).
    goal : str
        Method 3's goal ("stable" or "paper", :func:`handeval.region.goal_for`); the
        comparison under every goal is computed as well (``regions_by_goal``).
    method1_mode : str
        Method 1's loading path, the reference: ``"water"`` (the resolution's ramp in
        ``medium``) or ``"quasi-static"`` (``direct_test(..., quasi_static=True)``: a
        viscous medium and a 4 s ramp, the limit method 3 describes; also for the
        rest checks' releases at method 3's seats). Method 2 keeps ``medium``.
    progress : callable or None
        Called with a line of text as each stage starts.
    """
    import time

    from handeval.field import force_field
    from handeval.field.engine import SettleSettings
    from handeval.methods.direct import direct_test
    from handeval.methods.freebody import with_friction
    from handeval.methods.pullout import pullout_test
    from handeval.methods.rest_checks import rest_checks
    from handeval.methods.superposition import compare_fields, finger_points_covering
    from handeval.model.build import build_model, fingers_touch_at_rest
    from handeval.region import GOAL_NAMES, Triangulation

    if goal not in GOAL_NAMES:
        raise DesignError("goal", goal, f"one of {', '.join(GOAL_NAMES)}")
    from handeval.methods.crossval import METHOD1_MODES

    if method1_mode not in METHOD1_MODES:
        raise DesignError("method1_mode", method1_mode, f"one of {', '.join(METHOD1_MODES)}")
    quasi_static = method1_mode == "quasi-static"
    if not (isinstance(object_radius, (int, float)) and math.isfinite(object_radius) and object_radius > 0):
        raise DesignError("object_radius", object_radius, "a positive radius in m")
    if not (math.isfinite(friction) and friction > 0):
        raise DesignError("friction", friction, "a positive Coulomb coefficient (the frictionless case always runs)")
    res = resolve_resolution(resolution)
    say = progress or (lambda text: None)
    points = hand_grid(object_radius, res)
    tri = Triangulation(points)
    settle = SettleSettings()
    seconds: dict = {}

    def timed(key: str, fn):
        t0 = time.perf_counter()
        value = fn()
        seconds[key] = round(time.perf_counter() - t0, 3)
        return value

    cases = []
    for mu in (0.0, float(friction)):
        tag = case_tag(mu)
        hand = with_friction(design, mu)
        say(f"method 1, mu = {mu:g}: {len(points)} starts")
        # the quasi-static mode takes its own slow ramp (QUASI_STATIC_RUN), not the resolution's
        direct = timed(f"method1_{tag}", lambda: direct_test(hand, object_radius=object_radius, starts=points, friction=mu, medium=medium,
                                                                   run=None if quasi_static else res.run, symmetry_break=SYMMETRY_BREAK,
                                                                   quasi_static=quasi_static))
        say(f"method 3 (whole hand), mu = {mu:g}: {len(points)} points")
        field3 = timed(f"method3_{tag}", lambda: force_field(hand, object_radius=object_radius, points=points, tendon_levels=res.tendon_levels, settle=settle))
        force, valid = field3.dataset["force"].values[:, -1], field3.valid[:, -1]
        by_goal = {g: region_comparison(design, object_radius, points, direct.outcome, force, valid, triangulation=tri,
                                        goal=g, friction=mu, held_on_palm=direct.held_on_palm)
                   for g in GOAL_NAMES}
        say(f"method 2, mu = {mu:g}: {res.n_directions} directions")
        pull = timed(f"method2_{tag}", lambda: pullout_test(hand, object_radius=object_radius, directions=res.n_directions, friction=mu, medium=medium, pull=res.pull))
        restoring = restoring_forces(points, force, valid, pull.grasp_position, pull.directions, res.spacing / 4)
        say(f"rests checked by the other method, mu = {mu:g}")
        rests = timed(f"rest_checks_{tag}", lambda: rest_checks(
            hand, object_radius, direct.final_position, direct.held_on_palm, by_goal["stable"].region, friction=mu,
            medium=medium, tendon_levels=res.tendon_levels, symmetry_break=SYMMETRY_BREAK, quasi_static=quasi_static))
        cases.append(FrictionCase(mu, direct, field3, by_goal[goal], by_goal, pull, restoring, rests))

    finger_points = finger_points_covering(design, points, object_radius, res.spacing)
    say(f"method 3 (finger 0), mu = 0: {len(finger_points)} points, for superposition")
    finger = timed("method3_finger0_mu0", lambda: force_field(with_friction(design, 0.0), object_radius=object_radius, points=finger_points, finger=0, tendon_levels=res.tendon_levels, settle=settle))
    sup = compare_fields(with_friction(design, 0.0), cases[0].field, finger, triangulation=tri, goal=goal)
    touch = fingers_touch_at_rest(build_model(design, allow_finger_contact=True), design)
    return Comparison(design, float(object_radius), res, medium, points, cases, finger, sup, bool(touch), seconds, method1_mode)
