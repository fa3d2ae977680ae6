"""The optimisation file: what to vary, what to maximise, what is forbidden, how to search.

An optimisation file (TOML; docs/optimize.md, ``examples/optimize_paper_hand.toml``)::

    name = "paper_hand_opt"
    design = "paper_hand.toml"            # the base design, relative to this file

    [parameters]                          # any design scalar by its path (a study's `vary` paths)
    "layout.theta" = "90:180 deg"         # low:high, a unit
    "layout.spacing" = "0:100:2.5 mm"     # low:high:step (a stepped range)
    "finger.joints[0].stiffness" = "0.05:0.2 N*m/rad"
    "finger.shape" = ["cylinder", "box"]  # a categorical choice (the phalanx shape)

    [objective]
    object_radii = "20, 30, 40, 50 mm"
    weights = [1, 1, 1, 1]                # default equal
    combine = "weighted-mean"             # or "worst"
    normalise = "object"                  # volumes / the sphere's volume (or "base": / the base design's)
    goal = "stable"                       # the acquisition measure: "stable" (default) or "paper"

    [constraints]
    finger_contact = "rest"               # forbid finger-finger contact: "rest" (default), "closing" (along the
                                          # whole free closing path), or "allowed"
    total_length_max = "150 mm"
    actuator_force_max = "60 N"

    [search]
    sampler = "tpe"                       # "tpe", "cmaes", "random"
    seed = 0
    trials = 60
    parallel = 4                          # trials asked, evaluated and told per batch
    resolution = "quick"                  # search resolution: "test", "quick", "fine"
    confirm_resolution = "fine"
    confirm_top = 3
    layout_search = "inner"               # "inner" (a layout search per finger design) or "joint"
    inner_trials = 24
    random_baseline = true                # also run random search at the same budget (the convergence plot)
    whole_hand = true                     # check with the whole-hand field (the top candidate and the baseline)
    whole_hand_scope = "region"           # "region": at the superposed region's points and a margin, superposition
    whole_hand_margin = "10 mm"           # elsewhere (default margin: two hand spacings); "all": every hand point
    whole_hand_max_points = 20000         # at the confirmation resolution where it simulates at most this many points
                                          # per design, else at the search resolution
    direct_test = true                    # the direct test on the winner and the baseline
    direct_spacing = "20 mm"              # its starts: a hand grid of this spacing
    direct_starts = "grid"                # or "region": direct_samples starts drawn from method 3's region
    direct_samples = 48
    baseline_thetas = "100, 120, 140, 160 deg"   # the base design's layout grid (the paper's)
    baseline_spacings = "0:70:10 mm"
    baseline_pick = "confirm"             # its best layout picked at the confirmation resolution, or "search": at the search's
    field_engine = "auto"                 # the finger fields' engine, as a study's [grid] field_engine
    confirm_field_engine = "auto"         # the confirmation's (default: field_engine)
    confirm_rotations = 4                 # each confirmed design measured at this many rotations about the palm axis

Everything is parsed here into frozen dataclasses (SI units inside); every
bad value is a :class:`~handeval.design.DesignError` naming its field.
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path
from typing import Any, cast

from handeval.design.errors import DesignError
from handeval.design.toml_format import load_design, read_toml_file
from handeval.design.types import HandDesign
from handeval.design.units import parse_list, parse_scalar
from handeval.region.goal import DEFAULT_GOAL, GOAL_NAMES
from handeval.study.sweep import DISPLAY_UNITS, _finish, _table, paper_layout_of, path_dimension, set_value

SAMPLERS = ("tpe", "cmaes", "random")
COMBINES = ("weighted-mean", "worst")
NORMALISATIONS = ("object", "base")
LAYOUT_SEARCHES = ("inner", "joint")
# Where the confirmation picks the base design's best layout of the baseline grid: at the confirmation resolution,
# or at the search resolution (as the search picks its trials; both then measured at the confirmation resolution).
BASELINE_PICKS = ("confirm", "search")
# The direct test's starts: a hand grid, or samples of method 3's region.
DIRECT_STARTS = ("grid", "region")
WHOLE_HAND_SCOPES = ("region", "all")
FINGER_CONTACT = ("rest", "closing", "allowed")
SHAPE_PATH = "finger.shape"
SHAPES = ("cylinder", "capsule", "box")

# Search and confirmation resolutions: the finger-frame field grid, the hand point grid and the tendon
# levels of handeval paper's resolutions of the same names (tests/optimize checks they agree).
RESOLUTIONS: dict[str, tuple[float, float, int]] = {
    "test": (25e-3, 20e-3, 2),
    "quick": (12.5e-3, 10e-3, 8),
    "fine": (5e-3, 5e-3, 8),
}

_BOUNDS = re.compile(
    r"^\s*(?P<a>[-+0-9.eE]+)\s*:\s*(?P<b>[-+0-9.eE]+)\s*(?::\s*(?P<step>[-+0-9.eE]+)\s*)?(?P<unit>[^\s:]*)\s*$"
)


@dataclasses.dataclass(frozen=True)
class Resolution:
    """Where fields and regions are sampled (the grids of ``handeval paper``'s resolution ``name``).

    Attributes
    ----------
    name : str
    finger_spacing, hand_spacing : float
        m.
    tendon_levels : int
    """

    name: str
    finger_spacing: float
    hand_spacing: float
    tendon_levels: int


def resolution(name: Any, field: str) -> Resolution:
    """The :class:`Resolution` called ``name`` (DesignError naming ``field`` otherwise)."""
    if name not in RESOLUTIONS:
        raise DesignError(field, name, f"one of {', '.join(RESOLUTIONS)}")
    return Resolution(name, *RESOLUTIONS[name])


@dataclasses.dataclass(frozen=True)
class SearchParameter:
    """One searched design parameter.

    Attributes
    ----------
    path : str
        A parameter path (``handeval.study.sweep``) or ``finger.shape``.
    dimension : str
        Its :mod:`handeval.design.units` dimension ("" for a categorical of names).
    low, high : float
        Bounds, SI (NaN for a categorical).
    step : float or None
        Step of a stepped range, SI.
    choices : tuple or None
        A categorical's values (SI floats, or shape names).
    written : tuple of str or None
        A stepped range as written: low, step and unit (``("90", "5", "deg")``), so that its k-th node is the
        value of ``"<low + k step> <unit>"`` (decimal arithmetic), the very float a design file or a study's
        grid with that number gives.
    """

    path: str
    dimension: str
    low: float = math.nan
    high: float = math.nan
    step: float | None = None
    choices: tuple[Any, ...] | None = None
    written: tuple[str, str, str] | None = None

    @property
    def is_layout(self) -> bool:
        """Whether it moves the fingers on the palm only (costs a superposition, not a field)."""
        return self.path.startswith("layout.") or self.path.startswith("fingers[")

    @property
    def unit(self) -> str:
        """Display unit (CSV headers, report)."""
        return DISPLAY_UNITS.get(self.dimension, "")

    @property
    def column(self) -> str:
        """CSV column name, e.g. ``layout.theta [deg]``."""
        return f"{self.path} [{self.unit}]" if self.unit else self.path

    def display(self, value: Any) -> Any:
        """``value`` (SI) in :attr:`unit` (names unchanged)."""
        if isinstance(value, str) or not self.unit:
            return value
        return value / parse_scalar(f"1 {self.unit}", self.dimension, self.path)

    @property
    def steps(self) -> int | None:
        """How many steps a stepped range has (its values are ``low + k step``, k = 0 .. steps); None otherwise."""
        return None if self.step is None else round((self.high - self.low) / self.step)

    def distribution(self) -> Any:
        """The Optuna distribution of this parameter.

        SI values for a continuous range, the choices for a categorical, and for
        a stepped range the step index k (an integer, 0 .. :attr:`steps`;
        :meth:`value` gives its SI value). Not Optuna's stepped float: Optuna
        checks that ``high - low`` is a whole number of steps in decimal
        arithmetic on the floats' shortest reprs, which an angle in radians
        almost never is ("90:180:5 deg" would lose its last node, 180 deg).
        """
        import optuna

        if self.choices is not None:
            return optuna.distributions.CategoricalDistribution(self.choices)
        if self.steps is not None:
            return optuna.distributions.IntDistribution(0, self.steps)
        return optuna.distributions.FloatDistribution(self.low, self.high)

    def value(self, sampled: Any) -> Any:
        """The SI value (or choice) of what Optuna sampled from :meth:`distribution`."""
        if self.step is not None:
            k = int(sampled)
            if self.written is None:
                return self.high if k == self.steps else self.low + k * self.step
            from decimal import Decimal

            low, step, unit = self.written
            return parse_scalar(f"{format(Decimal(low) + k * Decimal(step), 'f')} {unit}".strip(), self.dimension,
                                f"parameters.{self.path}")
        return sampled


@dataclasses.dataclass(frozen=True)
class Objective:
    """What is maximised: per-object region volumes, normalised and combined.

    Attributes
    ----------
    radii : tuple of float
        Sphere radii, m.
    weights : tuple of float
        One per radius, >= 0, not all 0.
    combine : {"weighted-mean", "worst"}
        Weighted mean of the normalised volumes, or the smallest normalised volume (weights unused).
    normalise : {"object", "base"}
        Each volume divided by the sphere's volume (default; defined for every design), or by the base
        design's volume for that object at the same resolution (where that is 0 for any object, every
        object's volume is divided by the sphere's: :func:`handeval.optimize.search.reference_volumes`).
    goal : {"stable", "paper"}
        The acquisition measure (:func:`handeval.region.goal_for`): "stable" (default) counts paths that end
        at a stable rest against the palm; "paper" is the paper's disc (:class:`~handeval.region.PalmGoal`).
    """

    radii: tuple[float, ...]
    weights: tuple[float, ...]
    combine: str = "weighted-mean"
    normalise: str = "object"
    goal: str = DEFAULT_GOAL

    def value(self, normalised: "dict[float, float]") -> float:
        """The objective from the normalised volume of each radius."""
        values = [normalised[r] for r in self.radii]
        if self.combine == "worst":
            return float(min(values))
        total = sum(self.weights)
        return float(sum(w * v for w, v in zip(self.weights, values)) / total)


@dataclasses.dataclass(frozen=True)
class Constraints:
    """What makes a design infeasible (it is never scored and never the best).

    Attributes
    ----------
    finger_contact : {"rest", "closing", "allowed"}
        Where finger-finger contact makes a design infeasible: at the rest pose (default), anywhere along
        the hand's free closing path with no object (the strict condition for superposition; most layouts
        of long fingers fail it, since closed fingers meet at the centre), or nowhere.
    total_length_max : float or None
        Largest finger length (sum of the link lengths), m.
    actuator_force_max : float or None
        Largest actuator (tendon) force, N.
    """

    finger_contact: str = "rest"
    total_length_max: float | None = None
    actuator_force_max: float | None = None


@dataclasses.dataclass(frozen=True)
class SearchSettings:
    """How the search runs (see the module docstring for the keys)."""

    sampler: str = "tpe"
    seed: int = 0
    trials: int = 60
    parallel: int = 4
    resolution: Resolution = dataclasses.field(default_factory=lambda: resolution("quick", "search.resolution"))
    confirm_resolution: Resolution = dataclasses.field(default_factory=lambda: resolution("fine", "search.confirm_resolution"))
    confirm_top: int = 3
    layout_search: str = "inner"
    inner_trials: int = 24
    whole_hand: bool = True
    whole_hand_max_points: int = 20000
    direct_test: bool = True
    random_baseline: bool = True
    direct_spacing: float = 0.02
    direct_radius: float | None = None
    baseline_thetas: tuple[float, ...] = tuple(math.radians(t) for t in (100.0, 120.0, 140.0, 160.0))
    baseline_spacings: tuple[float, ...] = tuple(s * 1e-3 for s in (0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0))
    field_engine: str = "auto"
    confirm_field_engine: str | None = None
    confirm_rotations: int = 4
    baseline_pick: str = "confirm"
    direct_starts: str = "grid"
    direct_samples: int = 48
    # repr=False keeps them out of the journal's fingerprint (search.problem_fingerprint: confirmation only), so a
    # folder searched before they existed resumes
    whole_hand_scope: str = dataclasses.field(default="region", repr=False)
    whole_hand_margin: float | None = dataclasses.field(default=None, repr=False)


@dataclasses.dataclass(frozen=True)
class OptimizationProblem:
    """A parsed optimisation file.

    Attributes
    ----------
    name : str
    design : HandDesign
        The base design (parameters not searched keep its values).
    parameters : tuple of SearchParameter
    objective : Objective
    constraints : Constraints
    search : SearchSettings
    source : str
        The file's text (kept with the outputs).
    """

    name: str
    design: HandDesign
    parameters: tuple[SearchParameter, ...]
    objective: Objective
    constraints: Constraints
    search: SearchSettings
    source: str = ""

    @property
    def layout_parameters(self) -> tuple[SearchParameter, ...]:
        return tuple(p for p in self.parameters if p.is_layout)

    @property
    def finger_parameters(self) -> tuple[SearchParameter, ...]:
        return tuple(p for p in self.parameters if not p.is_layout)

    @property
    def nested(self) -> bool:
        """Whether each finger design gets its own layout search (``layout_search = "inner"`` with both kinds)."""
        return self.search.layout_search == "inner" and bool(self.layout_parameters) and bool(self.finger_parameters)

    def replace(self, **changes: Any) -> "OptimizationProblem":
        return dataclasses.replace(self, **changes)

    def with_search(self, **changes: Any) -> "OptimizationProblem":
        return dataclasses.replace(self, search=dataclasses.replace(self.search, **changes))


# -- applying values ------------------------------------------------------------


def with_shape(design: HandDesign, shape: str) -> HandDesign:
    """``design`` with every phalanx of shape ``shape``.

    Sizes carry over: a cylinder or capsule becoming a box gets width = depth
    = its diameter; a box becoming round gets diameter = its depth. Search
    ``finger.phalanges[*].width`` etc. to set them.
    """
    if shape not in SHAPES:
        raise DesignError(SHAPE_PATH, shape, f"one of {', '.join(SHAPES)}")
    phalanges = []
    for p in design.finger.phalanges:
        if p.shape == shape:
            phalanges.append(p)
        elif shape == "box":
            size = p.diameter if p.diameter is not None else p.depth
            phalanges.append(dataclasses.replace(p, shape="box", width=size, depth=size, diameter=None))
        else:
            size = p.depth if p.depth is not None else p.diameter
            # shape is one of the validated categorical choices (cylinder or capsule here)
            phalanges.append(dataclasses.replace(p, shape=cast(Any, shape), diameter=size, width=None, depth=None))
    return design.replace(finger=dataclasses.replace(design.finger, phalanges=tuple(phalanges)))


def values_of(parameters: "tuple[SearchParameter, ...]", sampled: "dict[str, Any]") -> dict[str, Any]:
    """The SI values (or choices) of an Optuna trial's ``sampled`` parameters, by path (:meth:`SearchParameter.value`)."""
    by_path = {p.path: p for p in parameters}
    return {path: by_path[path].value(x) if path in by_path else x for path, x in sampled.items()}


def design_with(base: HandDesign, values: "dict[str, Any]", name: str | None = None) -> HandDesign:
    """``base`` with each searched value set (the shape first, then the other paths in their order).

    Raises
    ------
    DesignError
        When a value makes an invalid design (naming the path).
    """
    design = base
    if SHAPE_PATH in values:
        design = with_shape(design, values[SHAPE_PATH])
    for path, value in values.items():
        if path != SHAPE_PATH:
            design = set_value(design, path, float(value), validate=False)
    if name is not None:
        design = design.replace(name=name)
    design.validate()
    return design


# -- parsing -------------------------------------------------------------------


def _int(table: dict[str, Any], key: str, where: str, default: int, minimum: int) -> int:
    value = table.pop(key, default)
    if not isinstance(value, int) or isinstance(value, bool) or value < minimum:
        raise DesignError(f"{where}.{key}", value, f"an integer >= {minimum}")
    return value


def _bool(table: dict[str, Any], key: str, where: str, default: bool) -> bool:
    value = table.pop(key, default)
    if not isinstance(value, bool):
        raise DesignError(f"{where}.{key}", value, "true or false")
    return value


def _choice(table: dict[str, Any], key: str, where: str, default: str, options: tuple[str, ...]) -> str:
    value = table.pop(key, default)
    if value not in options:
        raise DesignError(f"{where}.{key}", value, f"one of {', '.join(options)}")
    return value


def parameter_from_toml(path: str, raw: Any, design: HandDesign) -> SearchParameter:
    """A :class:`SearchParameter` from its ``[parameters]`` entry, checked against ``design``."""
    where = f"parameters.{path}"
    if path == SHAPE_PATH:
        if not isinstance(raw, list) or not raw or any(s not in SHAPES for s in raw) or len(set(raw)) != len(raw):
            raise DesignError(where, raw, f"a list of distinct phalanx shapes ({', '.join(SHAPES)})")
        return SearchParameter(path, "", choices=tuple(raw))
    if path == "layout.theta":
        dimension = "angle"
    elif path == "layout.spacing":
        dimension = "length"
    else:
        dimension = path_dimension(path)
    if path.startswith("layout.") and paper_layout_of(design) is None:
        raise DesignError(where, path, "a base design with the paper's layout (fingers at 0, +theta, -theta, one spacing)")
    if isinstance(raw, list):
        values = parse_list(raw, dimension, where)
        if len(set(values)) != len(values) or len(values) < 2:
            raise DesignError(where, raw, "at least two distinct values")
        parameter = SearchParameter(path, dimension, choices=tuple(float(v) for v in values))
        for value in values:
            set_value(design, path, value)  # each choice makes a valid design
        return parameter
    match = _BOUNDS.match(raw) if isinstance(raw, str) else None
    if match is None:
        raise DesignError(where, raw, 'bounds with a unit, "low:high unit" or "low:high:step unit" (e.g. "90:180 deg"), or a list of values')
    unit = match["unit"]
    low = parse_scalar(f"{match['a']} {unit}".strip(), dimension, where)
    high = parse_scalar(f"{match['b']} {unit}".strip(), dimension, where)
    if not high > low:
        raise DesignError(where, raw, "low < high")
    step = None
    if match["step"] is not None:
        step = parse_scalar(f"{match['step']} {unit}".strip(), dimension, where)
        if not 0 < step <= high - low:
            raise DesignError(where, raw, "a step > 0 no larger than high - low")
        count = round((high - low) / step)
        if not math.isclose(low + count * step, high, rel_tol=1e-9, abs_tol=1e-12):
            raise DesignError(where, raw, "high - low a whole number of steps")
        high = low + count * step
    set_value(design, path, low)  # the path exists
    written = (match["a"], match["step"], unit) if step is not None else None
    parameter = SearchParameter(path, dimension, low, high, step, written=written)
    if step is not None:
        parameter = dataclasses.replace(parameter, high=parameter.value(parameter.steps))
    return parameter


def objective_from_toml(data: Any, design: HandDesign) -> Objective:
    table = _table(data, "objective")
    if "object_radii" in table:
        radii = parse_list(table.pop("object_radii"), "length", "objective.object_radii")
    else:
        radii = design.object_radii
    if not radii or not all(r > 0 for r in radii) or len(set(radii)) != len(radii):
        raise DesignError("objective.object_radii", radii, "distinct positive sphere radii (here or in the design file)")
    weights = table.pop("weights", [1.0] * len(radii))
    if (not isinstance(weights, list) or len(weights) != len(radii)
            or not all(isinstance(w, (int, float)) and not isinstance(w, bool) and w >= 0 for w in weights)
            or not sum(weights) > 0):
        raise DesignError("objective.weights", weights, f"{len(radii)} weights >= 0, not all 0 (one per radius)")
    combine = _choice(table, "combine", "objective", "weighted-mean", COMBINES)
    normalise = _choice(table, "normalise", "objective", "object", NORMALISATIONS)
    goal = table.pop("goal", DEFAULT_GOAL)
    if goal not in GOAL_NAMES:
        raise DesignError("objective.goal", goal, f"one of {', '.join(GOAL_NAMES)}")
    _finish(table, "objective")
    return Objective(tuple(radii), tuple(float(w) for w in weights), combine, normalise, goal)


def constraints_from_toml(data: Any) -> Constraints:
    table = _table(data, "constraints")
    contact = _choice(table, "finger_contact", "constraints", "rest", FINGER_CONTACT)
    length = force = None
    if "total_length_max" in table:
        length = parse_scalar(table.pop("total_length_max"), "length", "constraints.total_length_max")
        if not length > 0:
            raise DesignError("constraints.total_length_max", length, "a positive length")
    if "actuator_force_max" in table:
        force = parse_scalar(table.pop("actuator_force_max"), "force", "constraints.actuator_force_max")
        if not force > 0:
            raise DesignError("constraints.actuator_force_max", force, "a positive force")
    _finish(table, "constraints")
    return Constraints(contact, length, force)


def search_from_toml(data: Any) -> SearchSettings:
    table = _table(data, "search")
    where = "search"
    changes: dict[str, Any] = {
        "sampler": _choice(table, "sampler", where, "tpe", SAMPLERS),
        "seed": _int(table, "seed", where, 0, 0),
        "trials": _int(table, "trials", where, 60, 1),
        "parallel": _int(table, "parallel", where, 4, 1),
        "resolution": resolution(table.pop("resolution", "quick"), "search.resolution"),
        "confirm_resolution": resolution(table.pop("confirm_resolution", "fine"), "search.confirm_resolution"),
        "confirm_top": _int(table, "confirm_top", where, 3, 0),
        "layout_search": _choice(table, "layout_search", where, "inner", LAYOUT_SEARCHES),
        "inner_trials": _int(table, "inner_trials", where, 24, 1),
        "whole_hand": _bool(table, "whole_hand", where, True),
        "whole_hand_max_points": _int(table, "whole_hand_max_points", where, 20000, 1),
        "direct_test": _bool(table, "direct_test", where, True),
        "random_baseline": _bool(table, "random_baseline", where, True),
    }
    from handeval.field.statics_engine import FIELD_ENGINES

    changes["field_engine"] = _choice(table, "field_engine", where, "auto", FIELD_ENGINES)
    if "confirm_field_engine" in table:
        changes["confirm_field_engine"] = _choice(table, "confirm_field_engine", where, "auto", FIELD_ENGINES)
    changes["confirm_rotations"] = _int(table, "confirm_rotations", where, 4, 1)
    changes["baseline_pick"] = _choice(table, "baseline_pick", where, "confirm", BASELINE_PICKS)
    changes["direct_starts"] = _choice(table, "direct_starts", where, "grid", DIRECT_STARTS)
    changes["direct_samples"] = _int(table, "direct_samples", where, 48, 1)
    changes["whole_hand_scope"] = _choice(table, "whole_hand_scope", where, "region", WHOLE_HAND_SCOPES)
    if "whole_hand_margin" in table:
        changes["whole_hand_margin"] = parse_scalar(table.pop("whole_hand_margin"), "length", "search.whole_hand_margin")
        if not changes["whole_hand_margin"] >= 0:
            raise DesignError("search.whole_hand_margin", changes["whole_hand_margin"], "a length >= 0")
    if "direct_spacing" in table:
        changes["direct_spacing"] = parse_scalar(table.pop("direct_spacing"), "length", "search.direct_spacing")
        if not changes["direct_spacing"] > 0:
            raise DesignError("search.direct_spacing", changes["direct_spacing"], "a positive length")
    if "direct_radius" in table:
        changes["direct_radius"] = parse_scalar(table.pop("direct_radius"), "length", "search.direct_radius")
    if "baseline_thetas" in table:
        changes["baseline_thetas"] = parse_list(table.pop("baseline_thetas"), "angle", "search.baseline_thetas")
    if "baseline_spacings" in table:
        from handeval.study.sweep import parse_values

        changes["baseline_spacings"] = parse_values(table.pop("baseline_spacings"), "length", "search.baseline_spacings")
    _finish(table, "search")
    return SearchSettings(**changes)


def problem_from_dict(data: dict[str, Any], base_dir: Path, default_name: str = "optimize", source: str = "") -> OptimizationProblem:
    """An :class:`OptimizationProblem` from parsed TOML; the design path is relative to ``base_dir``."""
    root = _table(data, "")
    name = root.pop("name", default_name)
    if not isinstance(name, str) or not name.strip():
        raise DesignError("name", name, "a non-empty string")
    design_ref = root.pop("design", None)
    if not isinstance(design_ref, str):
        raise DesignError("design", design_ref, "the path of the base design TOML file (relative to this file)")
    design = load_design(base_dir / design_ref)
    raw_parameters = _table(root.pop("parameters", None), "parameters")
    if not raw_parameters:
        raise DesignError("parameters", {}, "at least one parameter to search")
    parameters = tuple(parameter_from_toml(path, raw, design) for path, raw in raw_parameters.items())
    objective = objective_from_toml(root.pop("objective", {}), design)
    constraints = constraints_from_toml(root.pop("constraints", {}))
    search = search_from_toml(root.pop("search", {}))
    _finish(root, "")
    if search.direct_radius is not None and search.direct_radius not in objective.radii:
        raise DesignError("search.direct_radius", search.direct_radius, f"one of the objective's radii {objective.radii} m")
    return OptimizationProblem(name, design, parameters, objective, constraints, search, source)


def load_problem(path: str | Path) -> OptimizationProblem:
    """Read an optimisation TOML file (see the module docstring)."""
    path = Path(path)
    data = read_toml_file(path, "optimisation file")
    return problem_from_dict(data, path.parent, default_name=path.stem, source=path.read_text())


__all__ = [
    "OptimizationProblem",
    "SearchParameter",
    "Objective",
    "Constraints",
    "SearchSettings",
    "Resolution",
    "RESOLUTIONS",
    "values_of",
    "load_problem",
    "problem_from_dict",
    "design_with",
    "with_shape",
    "resolution",
]
