"""Cross-validation suite: method 3's acquisition region against method 1 (the direct test) on many cases.

A suite file (TOML, e.g. ``examples/crossval_suite.toml``)::

    [grid]                       # the starts of method 1 = the points of method 3
    spacing = "10 mm"
    half_width = "60 mm"         # |x|, |y| <= half_width
    height = "80 mm"             # z from the object resting on the palm up by height

    [[case]]
    name = "cylinder 120/70 r40 mu0.5"
    design = "paper_hand.toml"   # relative to the suite file
    theta = "120 deg"            # the paper's layout (optional: keep the design's)
    spacing = "70 mm"
    radius = "40 mm"
    friction = 0.5

Per case, :func:`run_case` runs method 1 and the whole-hand method 3 field
(8 tendon levels, no superposition) on the same grid and compares the regions
on one triangulation (:func:`handeval.methods.compare.region_comparison`) under
both goals, at full tension and along the ramp (:func:`ramp_region`). For a
layout symmetric under y -> -y only the starts with y >= 0 are simulated and
the rest is their mirror image (the finger layout is checked, not assumed).

Where the two disagree is split by the position of each element's centroid
(:func:`where_they_disagree`): *near the palm* (within two grid spacings of the
seat height), *at the edge of reach* (within one spacing of the grid's side or
top), otherwise *between fingers* or *in front of a finger* by the nearest of
the fingers' directions and the gaps' directions about the palm axis.
"""

from __future__ import annotations

import dataclasses
import math
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from handeval.design.errors import DesignError
from handeval.design.types import HandDesign
from handeval.design.units import parse_scalar

#: Parts of the compared volume where method 1 and method 3 disagree (see the module docstring).
DISAGREEMENT_PLACES = ("near the palm", "at the edge of reach", "between fingers", "in front of a finger")
#: Coordinates are compared after rounding to this, m (mirror images of grid nodes).
COORDINATE_QUANTUM_M = 1e-9
#: Tendon levels of method 3's ramp (the field layer's default).
TENDON_LEVELS = 8


@dataclasses.dataclass(frozen=True)
class SuiteGrid:
    """The hand grid of a suite: spacing, half width and height, m."""

    spacing: float = 0.01
    half_width: float = 0.06
    height: float = 0.08

    def __post_init__(self) -> None:
        for name in ("spacing", "half_width", "height"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise DesignError(f"grid.{name}", getattr(self, name), "a positive length")


@dataclasses.dataclass(frozen=True)
class CrossvalCase:
    """One design, sphere and friction of a suite."""

    name: str
    design: HandDesign
    radius: float
    friction: float


def load_suite(path: "str | Path") -> tuple[SuiteGrid, list[CrossvalCase]]:
    """The grid and cases of a suite file (see the module docstring)."""
    from handeval.design.layout import with_layout
    from handeval.design.toml_format import load_design

    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as error:
        raise DesignError("suite", str(path), f"a readable TOML suite file ({error})") from error
    grid_table = dict(data.pop("grid", {}))
    grid = SuiteGrid(**{k: parse_scalar(grid_table.pop(k), "length", f"grid.{k}") for k in list(grid_table)
                        if k in ("spacing", "half_width", "height")})
    if grid_table:
        key = sorted(grid_table)[0]
        raise DesignError(f"grid.{key}", grid_table[key], "spacing, half_width or height")
    entries = data.pop("case", None)
    if data:
        key = sorted(data)[0]
        raise DesignError(key, data[key], "only [grid] and [[case]] tables")
    if not isinstance(entries, list) or not entries:
        raise DesignError("case", entries, "a non-empty [[case]] array of tables")
    cases = []
    for i, entry in enumerate(entries):
        entry = dict(entry)
        where = f"case[{i}]"
        if "design" not in entry or "radius" not in entry:
            raise DesignError(where, sorted(entry), "a table with design and radius")
        design = load_design(path.parent / entry.pop("design"))
        if "theta" in entry or "spacing" in entry:
            if "theta" not in entry or "spacing" not in entry:
                raise DesignError(where, sorted(entry), "both theta and spacing, or neither")
            design = with_layout(design, parse_scalar(entry.pop("theta"), "angle", f"{where}.theta"),
                                 parse_scalar(entry.pop("spacing"), "length", f"{where}.spacing"))
        radius = parse_scalar(entry.pop("radius"), "length", f"{where}.radius")
        friction = entry.pop("friction", 0.0)
        if not (isinstance(friction, (int, float)) and not isinstance(friction, bool) and friction >= 0):
            raise DesignError(f"{where}.friction", friction, "a non-negative Coulomb coefficient")
        name = entry.pop("name", f"case {i}")
        if entry:
            key = sorted(entry)[0]
            raise DesignError(f"{where}.{key}", entry[key], "no such key (name, design, theta, spacing, radius, friction)")
        cases.append(CrossvalCase(str(name), design, float(radius), float(friction)))
    return grid, cases


def suite_points(radius: float, grid: SuiteGrid) -> np.ndarray:
    """(n, 3) hand-frame grid, m: ``|x|, |y| <= half_width``, ``z`` from ``radius`` up by ``height``."""
    from handeval.methods.compare import Resolution, hand_grid

    return hand_grid(radius, Resolution("suite", grid.spacing, grid.half_width, grid.height, TENDON_LEVELS, 1))


def mirror_symmetric(design: HandDesign) -> bool:
    """Whether the finger layout is its own mirror image under y -> -y (angle -> -angle)."""
    def placements(sign: float) -> list[tuple[float, float]]:
        full = 2 * math.pi
        return sorted((round((sign * p.angle) % full, 9) % round(full, 9), round(p.spacing, 12)) for p in design.fingers)

    return placements(1.0) == placements(-1.0)


def _simulation_plan(design: HandDesign, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Which of ``points`` (n, 3) m are simulated, and how every point's results come from them.

    Returns ``half`` (k,) the indices simulated, ``index`` (n,) each point's simulation (into ``half``) and
    ``flip`` (n, 3) the factors of its vectors: for a layout symmetric under y -> -y only y >= 0 is simulated
    and a mirrored point's vectors have y negated; otherwise every point is its own simulation, unflipped.
    """
    if not mirror_symmetric(design):
        everything = np.arange(len(points))
        return everything, everything, np.ones((len(points), 3))
    half, index = _mirror_index(points)
    mirrored = points[:, 1] < -COORDINATE_QUANTUM_M
    return half, index, np.where(mirrored[:, None], np.array([1.0, -1.0, 1.0]), 1.0)


def _mirror_index(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the points with y >= 0, and for every point the index (into those) of its mirror image."""
    half = np.flatnonzero(points[:, 1] >= -COORDINATE_QUANTUM_M)
    keys = {tuple(np.round(points[i] / COORDINATE_QUANTUM_M).astype(np.int64)): j for j, i in enumerate(half)}
    mirror = points * np.array([1.0, -1.0, 1.0])
    index = np.array([keys[tuple(np.round((p if p[1] >= -COORDINATE_QUANTUM_M else m) / COORDINATE_QUANTUM_M)
                                 .astype(np.int64))] for p, m in zip(points, mirror)])
    return half, index


def ramp_region(forces: np.ndarray, valid: np.ndarray, radius: float, tri, friction: float = 0.0) -> np.ndarray:
    """Elements acquired along the tension ramp: the path follows each level's field in turn. (m,) bool.

    ``forces`` (n, levels, 3) N and ``valid`` (n, levels). Starting in an
    element, the object follows level 0's paths to where they end, continues
    from that element under level 1, and so on; it is acquired when the last
    level's path from there ends at a stable rest at the palm.
    """
    from handeval.region import StableGoal, acquisition_region

    goal = StableGoal(radius, friction=friction)
    at = np.arange(tri.n_elements)
    region = None
    for level in range(forces.shape[1]):
        ok = valid[:, level]
        region = acquisition_region(None, np.where(ok[:, None], forces[:, level], 0.0), goal, valid=ok, triangulation=tri)
        assert region.rests is not None  # a stable goal's region has its rests
        end = region.rests.end_element
        moved = end[at]
        at = np.where(moved >= 0, moved, at)  # an excluded element keeps the object where it was
    assert region is not None and region.rests is not None
    label = region.rests.label[at]
    stable = np.zeros(region.rests.n_rests + 1, dtype=bool)
    stable[:-1] = region.rests.stable
    return stable[label]


def where_they_disagree(mask: np.ndarray, centroids: np.ndarray, volume: np.ndarray, design: HandDesign,
                        radius: float, grid: SuiteGrid) -> dict[str, float]:
    """Volume of ``mask`` (m,) in each of :data:`DISAGREEMENT_PLACES`, cm^3."""
    height = centroids[:, 2] - radius
    near_palm = height <= 2 * grid.spacing
    edge = ((np.abs(centroids[:, :2]).max(axis=1) >= grid.half_width - grid.spacing)
            | (height >= grid.height - grid.spacing)) & ~near_palm
    angles = np.sort(np.array([p.angle for p in design.fingers]) % (2 * math.pi))
    gaps = (angles + np.diff(np.append(angles, angles[0] + 2 * math.pi)) / 2) % (2 * math.pi)
    phi = np.arctan2(centroids[:, 1], centroids[:, 0])

    def nearest(directions: np.ndarray) -> np.ndarray:
        return np.abs(np.angle(np.exp(1j * (phi[:, None] - directions[None, :])))).min(axis=1)

    between = (nearest(gaps) < nearest(angles)) & ~near_palm & ~edge
    front = ~near_palm & ~edge & ~between
    return {name: float(volume[mask & part].sum()) * 1e6
            for name, part in zip(DISAGREEMENT_PLACES, (near_palm, edge, between, front))}


#: Method 1's modes a case can be run in: ``"water"`` (the default direct test) and ``"quasi-static"``
#: (``direct_test(..., quasi_static=True)``: strong drag, a slow ramp; the limit method 3 describes).
METHOD1_MODES = ("water", "quasi-static")
#: Keys of a case's simulated arrays per method 1 mode (the quasi-static mode's carry the prefix ``qs_``).
_METHOD1_KEYS = ("outcome", "held_on_palm", "final_position")


def case_key(case: CrossvalCase, grid: SuiteGrid, release_seed: int = 0) -> str:
    """What a case's simulations depend on (the design, sphere, friction, grid and method 1's release), as one string.

    A dump is reused for a case only when its key is this one.
    """
    from handeval.design.toml_format import design_to_toml

    parts = (design_to_toml(case.design), repr(case.radius), repr(case.friction), repr(dataclasses.astuple(grid)),
             repr(TENDON_LEVELS), repr(_symmetry_break()))
    return "|".join(parts + ((f"release seed {release_seed}",) if release_seed else ()))


def _symmetry_break() -> float:
    from handeval.methods.compare import SYMMETRY_BREAK

    return SYMMETRY_BREAK


def simulate_case(case: CrossvalCase, grid: SuiteGrid, *, run=None, nthread: int = 1, medium: str = "water",
                  modes: tuple[str, ...] = ("water",), reuse: "dict[str, np.ndarray] | None" = None,
                  release_seed: int = 0, method3: bool = True) -> tuple[dict[str, np.ndarray], dict[str, float]]:
    """A case's simulated arrays, and the seconds each simulation took.

    Arrays (n starts): ``points`` (n, 3) m; per method 1 mode in ``modes``
    (:data:`METHOD1_MODES`) ``outcome`` (n,), ``held_on_palm`` (n,) and
    ``final_position`` (n, 3) m, prefixed ``qs_`` for the quasi-static mode;
    method 3's ``force`` (n, levels, 3) N and ``valid`` (n, levels); ``radius``
    m, ``friction`` and ``key`` (:func:`case_key`).

    ``reuse``: arrays of an earlier run (a dump). When its ``key`` is this
    case's, what it holds is kept and only what is missing is simulated; an
    array set of another case is an error, never silently reused.
    ``release_seed``: the seed of the directions in which method 1's starts are
    released off the grid (:data:`~handeval.methods.compare.SYMMETRY_BREAK`
    away; part of the key when not 0): another seed is the same test released
    a fraction of a millimetre elsewhere. ``method3``: False leaves method 3 out.
    """
    from handeval.field import force_field
    from handeval.field.engine import SettleSettings
    from handeval.methods.direct import direct_test
    from handeval.methods.freebody import with_friction

    for mode in modes:
        if mode not in METHOD1_MODES:
            raise DesignError("modes", mode, f"one of {', '.join(METHOD1_MODES)}")
    key = case_key(case, grid, release_seed)
    arrays: dict[str, np.ndarray] = {}
    if reuse is not None:
        if str(reuse.get("key", "")) != key:
            raise DesignError("reuse", case.name, "arrays simulated for this case, grid and method 1 setting (its key differs)")
        arrays = dict(reuse)
    points = suite_points(case.radius, grid)
    half, index, flip = _simulation_plan(case.design, points)
    sim_points = points[half]
    hand = with_friction(case.design, case.friction)
    seconds: dict[str, float] = {}
    arrays.update(points=points, radius=np.asarray(case.radius), friction=np.asarray(case.friction), key=np.asarray(key))
    for mode in modes:
        prefix = "" if mode == "water" else "qs_"
        if prefix + "outcome" in arrays:
            continue
        t0 = time.perf_counter()
        m1 = direct_test(hand, object_radius=case.radius, starts=sim_points, friction=case.friction, medium=medium,
                         run=run, nthread=nthread, symmetry_break=_symmetry_break(), seed=release_seed,
                         quasi_static=mode == "quasi-static")
        seconds["method1" if mode == "water" else "method1_quasi_static"] = time.perf_counter() - t0
        arrays[prefix + "outcome"] = m1.outcome[index]
        arrays[prefix + "held_on_palm"] = m1.held_on_palm[index]
        arrays[prefix + "final_position"] = m1.final_position[index] * flip
    if method3 and "force" not in arrays:
        t0 = time.perf_counter()
        settle = dataclasses.replace(SettleSettings(), nthread=nthread)
        m3 = force_field(hand, object_radius=case.radius, points=sim_points, tendon_levels=TENDON_LEVELS, settle=settle)
        seconds["method3"] = time.perf_counter() - t0
        arrays["force"] = m3.dataset["force"].values[index] * flip[:, None, :]
        arrays["valid"] = m3.valid[index]
    return arrays, seconds


def case_readings(case: CrossvalCase, grid: SuiteGrid, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """The readings of one case from its simulated arrays (:func:`simulate_case`); volumes cm^3.

    ``readings``: per reading of method 3 (``"stable"``, ``"paper"``: the goal at
    full tension; ``"stable-ramp"``: the stable goal along the ramp) against
    method 1 in water. When the arrays hold the quasi-static mode too:
    ``readings_quasi_static``, the same readings against it, and
    ``method1_modes``, method 1 in water against method 1 quasi-static under
    each goal (how far method 1's own answer moves with its loading path: the
    agreement any quasi-static method can be asked for).
    """
    from handeval.methods.compare import region_comparison
    from handeval.region import Triangulation

    points, forces, valid = arrays["points"], arrays["force"], arrays["valid"]
    tri = Triangulation(points)
    out: dict[str, Any] = {
        "name": case.name,
        "design": case.design.name,
        "radius_mm": case.radius * 1e3,
        "friction": case.friction,
        "points": int(len(points)),
        "simulated_starts": int(len(_simulation_plan(case.design, points)[0])),
        "method1_outcomes": _counts(arrays["outcome"]),
    }
    ramp = ramp_region(forces, valid, case.radius, tri, case.friction)
    method1_regions: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]] = {}
    for mode, prefix, label in (("water", "", "readings"), ("quasi-static", "qs_", "readings_quasi_static")):
        if prefix + "outcome" not in arrays:
            continue
        outcome, held = arrays[prefix + "outcome"], arrays[prefix + "held_on_palm"]
        readings: dict[str, Any] = {}
        compared = None
        for goal in ("stable", "paper"):
            cmp = region_comparison(case.design, case.radius, points, outcome, forces[:, -1], valid[:, -1],
                                    triangulation=tri, goal=goal, friction=case.friction, held_on_palm=held)
            readings[goal] = _reading(cmp.method1, cmp.method3, cmp.compared, tri, case, grid)
            method1_regions.setdefault(goal, {})[mode] = (cmp.method1, cmp.compared)
            if goal == "stable":
                method1, compared = cmp.method1, cmp.compared
        assert compared is not None  # set under the stable goal
        readings["stable-ramp"] = _reading(method1, ramp & compared, compared, tri, case, grid)
        out[label] = readings
        if mode == "quasi-static":
            out["method1_quasi_static_outcomes"] = _counts(outcome)
    if all(len(v) == 2 for v in method1_regions.values()) and method1_regions:
        from handeval.methods.compare import region_overlap

        out["method1_modes"] = {}
        for goal, regions in method1_regions.items():
            (water, water_compared), (quasi, quasi_compared) = regions["water"], regions["quasi-static"]
            both = water_compared & quasi_compared  # elements neither mode failed at, nor method 3 excluded
            overlap = region_overlap(water & both, quasi & both, tri.volumes)
            out["method1_modes"][goal] = {
                "water_cm3": overlap["method1_volume"] * 1e6,
                "quasi_static_cm3": overlap["method3_volume"] * 1e6,
                "jaccard": overlap["jaccard"],
                "nothing_to_compare": bool(overlap["method1_volume"] == 0 and overlap["method3_volume"] == 0),
            }
    return out


def read_dump(path: "str | Path") -> "dict[str, np.ndarray] | None":
    """The arrays of a case's dump (``simulate_case``'s, written by ``--dump``), or None where there is no such file."""
    if not Path(path).exists():
        return None
    with np.load(path) as stored:
        return {k: stored[k] for k in stored.files}


def stored_case(case: CrossvalCase, grid: SuiteGrid, folder: "str | Path", index: int, *, nthread: int = 1
                ) -> dict[str, np.ndarray]:
    """The arrays of case ``index`` of an earlier ``bench/crossval.py --dump`` in ``folder`` (``case-<index>.npz``).

    A missing file is an error (``DesignError`` naming ``reuse``), and so is a file of another case
    (:func:`simulate_case`'s key check); what the file lacks of method 1 in water and method 3 is simulated.
    """
    path = Path(folder) / f"case-{index}.npz"
    arrays = read_dump(path)
    if arrays is None:
        raise DesignError("reuse", str(path), "a dump of bench/crossval.py --dump for this case")
    return simulate_case(case, grid, reuse=arrays, nthread=nthread)[0]


def stable_comparison(case: CrossvalCase, arrays: dict[str, np.ndarray], tri, *, outcome: np.ndarray | None = None,
                      held_on_palm: np.ndarray | None = None):
    """Method 1 against method 3 under the stable goal at full tension (:func:`~handeval.methods.compare.region_comparison`).

    ``arrays``: a case's (:func:`simulate_case`), on ``tri`` (its points' triangulation); ``outcome`` and
    ``held_on_palm`` (n,): another method 1 run's at the same starts (default: the arrays' own, in water).
    """
    from handeval.methods.compare import region_comparison

    return region_comparison(case.design, case.radius, arrays["points"],
                             arrays["outcome"] if outcome is None else outcome, arrays["force"][:, -1],
                             arrays["valid"][:, -1], triangulation=tri, goal="stable", friction=case.friction,
                             held_on_palm=arrays["held_on_palm"] if held_on_palm is None else held_on_palm)


def run_case(case: CrossvalCase, grid: SuiteGrid, *, run=None, nthread: int = 1, medium: str = "water",
             dump: "str | Path | None" = None, quasi_static: bool = False, reuse: "str | Path | None" = None
             ) -> dict[str, Any]:
    """Method 1 against method 3 on one case; JSON-ready numbers (volumes cm^3).

    Returns :func:`case_readings` and ``seconds`` (of the simulations run now).

    ``quasi_static``: also run method 1 in its quasi-static mode and compare
    against it. ``dump``: write the simulated arrays (:func:`simulate_case`) to
    this ``.npz`` file, so other readings can be computed without simulating
    again. ``reuse``: an earlier dump of this case (used when it exists; only
    what it lacks is simulated).
    """
    previous = read_dump(reuse) if reuse is not None else None
    modes = ("water", "quasi-static") if quasi_static else ("water",)
    arrays, seconds = simulate_case(case, grid, run=run, nthread=nthread, medium=medium, modes=modes, reuse=previous)
    if dump is not None:
        np.savez_compressed(dump, allow_pickle=False, **arrays)
    out = case_readings(case, grid, arrays)
    out["seconds"] = {k: round(v, 2) for k, v in seconds.items()}
    return out


def _counts(outcome: np.ndarray) -> dict[str, int]:
    from handeval.methods.direct import OUTCOME_NAMES

    return {name: int(np.sum(outcome == code)) for code, name in OUTCOME_NAMES.items()}


def _reading(m1: np.ndarray, m3: np.ndarray, compared: np.ndarray, tri, case: CrossvalCase, grid: SuiteGrid) -> dict:
    from handeval.methods.compare import region_overlap

    vol = tri.volumes
    overlap = region_overlap(m1, m3, vol)
    return {
        "method1_volume_cm3": overlap["method1_volume"] * 1e6,
        "method3_volume_cm3": overlap["method3_volume"] * 1e6,
        "jaccard": overlap["jaccard"],
        "precision": overlap["precision"],
        "recall": overlap["recall"],
        "nothing_to_compare": bool(overlap["method1_volume"] == 0 and overlap["method3_volume"] == 0),
        "compared_elements": int(compared.sum()),
        "method3_only_cm3": where_they_disagree(m3 & ~m1, tri.centroids, vol, case.design, case.radius, grid),
        "method1_only_cm3": where_they_disagree(m1 & ~m3, tri.centroids, vol, case.design, case.radius, grid),
    }


def suite_summary(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Median Jaccard per reading and friction class (frictionless, with friction), over comparable cases.

    Cases where both regions are empty have no Jaccard (nothing to compare) and are counted apart.
    The readings against method 1 in water are keyed by reading (``"stable"``, ...), those against
    the quasi-static mode by ``"<reading> / quasi-static"``, and method 1's two modes against each
    other by ``"method 1 modes / <goal>"`` (when the results have them).
    """
    rows: dict[str, list[tuple[float, float]]] = {}
    for res in results:
        for label, suffix in (("readings", ""), ("readings_quasi_static", " / quasi-static")):
            for reading, r in res.get(label, {}).items():
                rows.setdefault(reading + suffix, []).append((res["friction"], r["jaccard"]))
        for goal, r in res.get("method1_modes", {}).items():
            rows.setdefault(f"method 1 modes / {goal}", []).append((res["friction"], r["jaccard"]))
    out: dict[str, Any] = {}
    for reading, values_of in rows.items():
        per: dict[str, Any] = {}
        for label, pick in (("frictionless", lambda f: f == 0), ("friction", lambda f: f > 0)):
            values = [j for f, j in values_of if pick(f)]
            finite = [v for v in values if not math.isnan(v)]
            per[label] = {
                "median_jaccard": float(np.median(finite)) if finite else math.nan,
                "cases": len(values),
                "nothing_to_compare": len(values) - len(finite),
            }
        out[reading] = per
    return out
