"""Study definitions: which designs, object radii and points a study evaluates.

A study file (TOML, documented in ``docs/studies.md`` and by the shipped
``examples/paper_analysis2.toml``) has::

    name = "paper_analysis2"

    [grid]                           # all optional
    finger_spacing = "10 mm"         # finger-frame field grid
    hand_spacing = "10 mm"           # hand points
    hand_points = "grid"             # or "scattered"
    hand_radius = "120 mm"           # hand points within |x|, |y| <= this (default: the palm radius)
    hand_top = "200 mm"              # highest hand point (default: finger length + base height + largest radius)
    seed = 0                         # scattered points
    mirror = true                    # compute y >= 0 of the finger field and mirror it (y -> -y)
    goal = "stable"                  # or "paper": the goal of the region (results.csv has both volumes)
    field_engine = "auto"            # finger fields: "statics" (exact, compiled), "mujoco", or "auto" (statics where it applies)

    [[series]]
    name = "cylinder"
    design = "paper_hand.toml"       # relative to the study file
    object_radii = "20, 30, 40, 50 mm"
    [series.vary]                    # Cartesian product of every entry
    "layout.theta" = "100, 120, 140, 160 deg"
    "layout.spacing" = "0:70:10 mm"  # start:stop:step, both ends included
    "finger.joints[0].stiffness" = ["0.1 N*m/rad", "0.2 N*m/rad"]

A *parameter path* names any scalar of a design: ``palm.base_height``, ``palm.base_tilt``,
``finger.joints[0].stiffness``, ``finger.phalanges[*].diameter`` (``[*]`` sets
every element), ``fingers[1].angle``, ``actuator.force``, ``contact.friction``.
``layout.theta`` and ``layout.spacing`` set the paper's three-finger layout
(fingers at 0, +theta and -theta, all at one spacing). Each value carries a
unit, converted by :mod:`handeval.design.units`.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import re
from pathlib import Path
from typing import Any


from handeval.design.errors import DesignError
from handeval.design.layout import paper_layout
from handeval.design.toml_format import load_design
from handeval.design.types import HandDesign
from handeval.design.units import parse_list, parse_scalar
from handeval.region.goal import DEFAULT_GOAL, GOAL_NAMES

# The dimension of every scalar attribute a parameter path may end in.
ATTRIBUTE_DIMENSIONS: dict[str, str] = {
    "length": "length",
    "diameter": "length",
    "width": "length",
    "depth": "length",
    "pulley_radius": "length",
    "radius": "length",
    "thickness": "length",
    "base_height": "length",
    "base_tilt": "angle",
    "spacing": "length",
    "margin": "length",
    "x_gap": "length",
    "y_gap": "length",
    "angle": "angle",
    "theta": "angle",
    "lower": "angle",
    "upper": "angle",
    "rest": "angle",
    "stiffness": "stiffness",
    "preload": "torque",
    "damping": "damping",
    "armature": "inertia",
    "force": "force",
    "density": "density",
    "friction": "dimensionless",
}

# The unit a parameter's values are shown in (CSV headers, figures) per dimension.
DISPLAY_UNITS: dict[str, str] = {
    "length": "mm",
    "angle": "deg",
    "stiffness": "N*m/rad",
    "torque": "N*m",
    "damping": "N*m*s/rad",
    "inertia": "kg*m^2",
    "force": "N",
    "density": "kg/m^3",
    "dimensionless": "",
}

HAND_POINT_KINDS = ("grid", "scattered")

_SEGMENT = re.compile(r"^(?P<name>[a-z_]+)(?:\[(?P<index>\d+|\*)\])?$")
_RANGE = re.compile(r"^\s*(?P<a>[-+0-9.eE]+)\s*:\s*(?P<b>[-+0-9.eE]+)\s*:\s*(?P<step>[-+0-9.eE]+)\s*(?P<unit>\S*)\s*$")


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One varied design parameter.

    Attributes
    ----------
    path : str
        Parameter path (see the module docstring).
    values : tuple of float
        SI values (rad for angles).
    dimension : str
        Its dimension (a :mod:`handeval.design.units` dimension name).
    """

    path: str
    values: tuple[float, ...]
    dimension: str

    @property
    def unit(self) -> str:
        """The display unit of this parameter."""
        return DISPLAY_UNITS[self.dimension]

    def display(self, value: float) -> float:
        """``value`` (SI) in :attr:`unit`."""
        factor = parse_scalar(f"1 {self.unit}".strip(), self.dimension, self.path) if self.unit else 1.0
        return value / factor

    @property
    def column(self) -> str:
        """CSV column name: the path and the unit, e.g. ``finger.joints[0].stiffness [N*m/rad]``."""
        return f"{self.path} [{self.unit}]" if self.unit else self.path


@dataclasses.dataclass(frozen=True)
class Case:
    """One design of a series, with the parameter values that made it.

    Attributes
    ----------
    series : str
    values : tuple of (path, SI value)
    design : HandDesign
    """

    series: str
    values: tuple[tuple[str, float], ...]
    design: HandDesign


@dataclasses.dataclass(frozen=True)
class Series:
    """A base design, the radii it is evaluated with, and the parameters varied over it."""

    name: str
    design: HandDesign
    object_radii: tuple[float, ...]
    parameters: tuple[Parameter, ...] = ()

    def cases(self) -> list[Case]:
        """Every combination of parameter values (the first parameter varies slowest)."""
        grids = [p.values for p in self.parameters]
        out = []
        for combo in itertools.product(*grids):
            values = tuple((p.path, v) for p, v in zip(self.parameters, combo))
            out.append(Case(self.name, values, apply_values(self.design, values)))
        return out


@dataclasses.dataclass(frozen=True)
class GridSpec:
    """Where fields and regions are sampled.

    Attributes
    ----------
    finger_spacing : float
        Finger-frame field grid spacing, m.
    hand_spacing : float
        Hand point spacing, m (for scattered points: the spacing of a grid with as many points).
    hand_points : {"grid", "scattered"}
    hand_radius : float or None
        Hand points lie within ``|x|, |y| <= hand_radius``, m; default the palm radius.
    hand_top : float or None
        Highest hand point, m; default finger length + base height + largest radius.
    seed : int
        Seed of scattered points.
    mirror : bool
        Compute the finger field for y >= 0 only and mirror it (the finger is symmetric in y).
    level : int
        Tendon level of the field used for the region (default: the last, full force).
    goal : {"stable", "paper"}
        Goal of the acquisition region (:func:`handeval.region.goal_for`): the
        object comes to a stable rest against the palm (default), or the
        paper's geometric disc at the palm. Each layout's row holds the
        volumes under both; this one is ``volume_cm3`` and the findings'.
    whole_hand : {"best", "flagged", "off"}
        Superposition checked against the whole-hand field
        (:mod:`handeval.study.whole_hand`): at each (series, radius)'s best
        layout ("best"), also computing every layout flagged
        ``fingers-close-together`` with the whole-hand field instead of
        superposition ("flagged"), or not at all ("off", the default: a
        whole-hand field on a study's hand points costs minutes per layout;
        ``handeval paper --resolution fine`` checks its best layouts).
    field_engine : {"auto", "statics", "mujoco"}
        What computes the finger fields (``force_field``'s ``field_engine``):
        the compiled exact statics where it applies ("auto", the default: a
        frictionless finger without gravity), MuJoCo's settling engine, or
        either by name (docs/field-format.md, "Engines").
    """

    finger_spacing: float = 0.01
    hand_spacing: float = 0.01
    hand_points: str = "grid"
    hand_radius: float | None = None
    hand_top: float | None = None
    seed: int = 0
    mirror: bool = True
    level: int = -1
    goal: str = DEFAULT_GOAL
    whole_hand: str = "off"
    field_engine: str = "auto"

    def __post_init__(self) -> None:
        for name in ("finger_spacing", "hand_spacing"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise DesignError(f"grid.{name}", value, "a positive spacing in m")
        if self.hand_points not in HAND_POINT_KINDS:
            raise DesignError("grid.hand_points", self.hand_points, f"one of {', '.join(HAND_POINT_KINDS)}")
        if self.goal not in GOAL_NAMES:
            raise DesignError("grid.goal", self.goal, f"one of {', '.join(GOAL_NAMES)}")
        from handeval.study.whole_hand import WHOLE_HAND_MODES

        if self.whole_hand not in WHOLE_HAND_MODES:
            raise DesignError("grid.whole_hand", self.whole_hand, f"one of {', '.join(WHOLE_HAND_MODES)}")
        from handeval.field.statics_engine import FIELD_ENGINES

        if self.field_engine not in FIELD_ENGINES:
            raise DesignError("grid.field_engine", self.field_engine, f"one of {', '.join(FIELD_ENGINES)}")

    def replace(self, **changes: Any) -> "GridSpec":
        return dataclasses.replace(self, **changes)


@dataclasses.dataclass(frozen=True)
class Study:
    """A named list of series evaluated on one grid specification."""

    name: str
    series: tuple[Series, ...]
    grid: GridSpec = dataclasses.field(default_factory=GridSpec)

    def __post_init__(self) -> None:
        if not self.series:
            raise DesignError("series", [], "at least one [[series]]")
        names = [s.name for s in self.series]
        if len(set(names)) != len(names):
            raise DesignError("series.name", names, "distinct series names")

    @property
    def radii(self) -> tuple[float, ...]:
        """Every object radius of the study, sorted, m."""
        return tuple(sorted({r for s in self.series for r in s.object_radii}))

    def cases(self) -> list[Case]:
        return [case for s in self.series for case in s.cases()]

    @property
    def parameters(self) -> tuple[Parameter, ...]:
        """The distinct varied parameters over all series (first appearance order)."""
        seen: dict[str, Parameter] = {}
        for s in self.series:
            for p in s.parameters:
                seen.setdefault(p.path, p)
        return tuple(seen.values())


# -- parameter paths -----------------------------------------------------------


def path_dimension(path: str) -> str:
    """The dimension of the scalar ``path`` names (raises DesignError for an unknown leaf)."""
    leaf = path.rsplit(".", 1)[-1]
    match = _SEGMENT.match(leaf)
    name = match.group("name") if match else leaf
    if name not in ATTRIBUTE_DIMENSIONS:
        raise DesignError(path, leaf, f"a path ending in a scalar design field ({', '.join(sorted(ATTRIBUTE_DIMENSIONS))})")
    return ATTRIBUTE_DIMENSIONS[name]


def paper_layout_of(design: HandDesign) -> tuple[float, float] | None:
    """(theta rad, spacing m) if ``design`` has the paper's layout (0, +theta, -theta, one spacing), else None."""
    f = design.fingers
    if len(f) != 3 or f[0].angle != 0.0 or f[1].angle != -f[2].angle:
        return None
    if not f[0].spacing == f[1].spacing == f[2].spacing:
        return None
    return f[1].angle, f[0].spacing


def apply_values(design: HandDesign, values: tuple[tuple[str, float], ...]) -> HandDesign:
    """``design`` with each (path, SI value) set, validated once at the end."""
    for path, value in values:
        design = set_value(design, path, value, validate=False)
    design.validate()
    return design


def set_value(design: HandDesign, path: str, value: float, *, validate: bool = True) -> HandDesign:
    """A copy of ``design`` with the scalar at ``path`` set to ``value`` (SI).

    Raises
    ------
    DesignError
        Naming the path when it does not exist or the new design is invalid.
    """
    if path in ("layout.theta", "layout.spacing"):
        current = paper_layout_of(design)
        if current is None:
            raise DesignError(path, [f"{math.degrees(p.angle):g} deg" for p in design.fingers],
                              "a design with the paper's layout (fingers at 0, +theta, -theta, one spacing)")
        theta, spacing = current
        theta, spacing = (value, spacing) if path == "layout.theta" else (theta, value)
        new = design.replace(fingers=paper_layout(theta, spacing))
    else:
        path_dimension(path)
        segments = path.split(".")
        new = _set(design, segments, float(value), path)
    if validate:
        new.validate()
    return new


def _set(obj: Any, segments: list[str], value: float, path: str) -> Any:
    match = _SEGMENT.match(segments[0])
    if match is None or not dataclasses.is_dataclass(obj) or isinstance(obj, type):
        raise DesignError(path, segments[0], "a parameter path of field names and [index] (see docs/studies.md)")
    name, index = match.group("name"), match.group("index")
    names = {f.name for f in dataclasses.fields(obj)}
    if name not in names:
        raise DesignError(path, name, f"one of {', '.join(sorted(names))} at this level")
    current = getattr(obj, name)
    rest = segments[1:]
    if index is None:
        if not rest:
            if not isinstance(current, (int, float)) or isinstance(current, bool):
                raise DesignError(path, name, "a path that ends in a scalar field")
            new: Any = value
        else:
            new = _set(current, rest, value, path)
    else:
        if not isinstance(current, tuple):
            raise DesignError(path, name, "an index only on a list field (phalanges, joints, fingers)")
        picks = range(len(current)) if index == "*" else [int(index)]
        items = list(current)
        for i in picks:
            if not 0 <= i < len(items):
                raise DesignError(path, i, f"an index in 0..{len(items) - 1}")
            items[i] = _set(items[i], rest, value, path) if rest else value
        new = tuple(items)
    return dataclasses.replace(obj, **{name: new})  # a HandDesign validates itself here


# -- reading study files -------------------------------------------------------


def parse_values(raw: Any, dimension: str, where: str) -> tuple[float, ...]:
    """Parameter values: ``"100, 120 deg"``, ``["0.1 N*m/rad", ...]`` or ``"0:70:10 mm"`` (ends included)."""
    if isinstance(raw, str):
        match = _RANGE.match(raw)
        if match:
            start = parse_scalar(f"{match['a']} {match['unit']}".strip(), dimension, where)
            stop = parse_scalar(f"{match['b']} {match['unit']}".strip(), dimension, where)
            step = parse_scalar(f"{match['step']} {match['unit']}".strip(), dimension, where)
            if not step > 0 or stop < start:
                raise DesignError(where, raw, "start:stop:step with step > 0 and stop >= start")
            count = int(math.floor((stop - start) / step + 1e-9)) + 1
            return tuple(float(start + k * step) for k in range(count))
    values = parse_list(raw, dimension, where)
    if not values:
        raise DesignError(where, raw, "at least one value")
    return values


def _table(data: Any, where: str) -> dict[str, Any]:
    if not isinstance(data, dict):
        raise DesignError(where, data, "a table")
    return dict(data)


def _finish(table: dict[str, Any], where: str) -> None:
    if table:
        key = sorted(table)[0]
        raise DesignError(f"{where}.{key}" if where else key, table[key], "no such key (unknown key; check its spelling)")


def grid_from_dict(data: dict[str, Any], defaults: GridSpec | None = None) -> GridSpec:
    """A :class:`GridSpec` from a ``[grid]`` table (every key optional)."""
    table = _table(data, "grid")
    base = defaults or GridSpec()
    changes: dict[str, Any] = {}
    for key in ("finger_spacing", "hand_spacing", "hand_radius", "hand_top"):
        if key in table:
            changes[key] = parse_scalar(table.pop(key), "length", f"grid.{key}")
    for key in ("hand_points", "goal", "whole_hand", "field_engine"):
        if key in table:
            changes[key] = table.pop(key)
    for key, kind in (("seed", int), ("mirror", bool), ("level", int)):
        if key in table:
            value = table.pop(key)
            if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
                raise DesignError(f"grid.{key}", value, f"a {kind.__name__}")
            changes[key] = value
    _finish(table, "grid")
    return base.replace(**changes)


def study_from_dict(data: dict[str, Any], base_dir: Path, default_name: str = "study") -> Study:
    """A :class:`Study` from parsed TOML; design paths are relative to ``base_dir``."""
    root = _table(data, "")
    name = root.pop("name", default_name)
    if not isinstance(name, str) or not name.strip():
        raise DesignError("name", name, "a non-empty string")
    grid = grid_from_dict(root.pop("grid", {}))
    entries = root.pop("series", None)
    _finish(root, "")
    if not isinstance(entries, list) or not entries:
        raise DesignError("series", entries, "a non-empty [[series]] array of tables")
    series = []
    for i, entry in enumerate(entries):
        where = f"series[{i}]"
        table = _table(entry, where)
        series_name = table.pop("name", f"series{i}")
        design_ref = table.pop("design", None)
        if not isinstance(design_ref, str):
            raise DesignError(f"{where}.design", design_ref, "the path of a design TOML file")
        design = load_design(base_dir / design_ref)
        if "object_radii" in table:
            radii = parse_list(table.pop("object_radii"), "length", f"{where}.object_radii")
        else:
            radii = design.object_radii
        if not radii:
            raise DesignError(f"{where}.object_radii", None, "object radii (here or in the design file)")
        vary = _table(table.pop("vary", {}), f"{where}.vary")
        parameters = []
        for path, raw in vary.items():
            dimension = "angle" if path == "layout.theta" else "length" if path == "layout.spacing" else path_dimension(path)
            values = parse_values(raw, dimension, f"{where}.vary.{path}")
            parameters.append(Parameter(path, values, dimension))
            set_value(design, path, values[0])  # the path exists and the value is valid
        _finish(table, where)
        series.append(Series(series_name, design, tuple(radii), tuple(parameters)))
    return Study(name, tuple(series), grid)


def load_study(path: str | Path) -> Study:
    """Read a study TOML file (see the module docstring)."""
    from handeval.design.toml_format import read_toml_file

    path = Path(path)
    return study_from_dict(read_toml_file(path, "study file"), path.parent, default_name=path.stem)


__all__ = [
    "Parameter",
    "Case",
    "Series",
    "GridSpec",
    "Study",
    "set_value",
    "apply_values",
    "paper_layout_of",
    "load_study",
    "study_from_dict",
    "parse_values",
]
