"""Object-centre positions for a force field: regular grids from a spec string, or points from a file."""

from __future__ import annotations

import os
import re

import numpy as np

from handeval.design.errors import DesignError
from handeval.design.units import parse_scalar

_AXES = ("x", "y", "z")
_RANGE = re.compile(r"^\s*(?P<axis>[xyz])\s*=\s*(?P<body>.+?)\s*$")


def _axis_values(axis: str, body: str, spec: str) -> np.ndarray:
    match = re.match(r"^(?P<nums>[-+0-9.eE:\s]+?)\s*(?P<unit>[a-zA-Z]+)\s*$", body)
    if not match:
        raise DesignError("grid", spec, f"'{axis}=start:stop:step' with a length unit, e.g. '{axis}=0:150:5mm'")
    unit = match.group("unit")
    parts = [p.strip() for p in match.group("nums").split(":")]
    if len(parts) == 1:
        return np.array([parse_scalar(f"{parts[0]} {unit}", "length", f"grid.{axis}")])
    if len(parts) != 3 or not all(parts):
        raise DesignError("grid", spec, f"'{axis}=start:stop:step' (or '{axis}=value') with a length unit")
    start, stop, step = (parse_scalar(f"{p} {unit}", "length", f"grid.{axis}") for p in parts)
    if not step > 0:
        raise DesignError(f"grid.{axis}", body, "a positive step")
    if stop < start:
        raise DesignError(f"grid.{axis}", body, "stop >= start")
    count = int(np.floor((stop - start) / step + 1e-9)) + 1
    return start + step * np.arange(count)


def grid_axes(spec: str) -> dict[str, np.ndarray]:
    """The coordinate values of each axis of a grid spec, m (see :func:`grid_points`)."""
    if not isinstance(spec, str) or not spec.strip():
        raise DesignError("grid", spec, "a spec such as 'x=0:150:5mm,y=-60:60:5mm,z=0:150:5mm'")
    values: dict[str, np.ndarray] = {}
    for item in spec.split(","):
        match = _RANGE.match(item)
        if not match:
            raise DesignError("grid", spec, "comma-separated 'x=start:stop:step<unit>' ranges for x, y and z")
        axis = match.group("axis")
        if axis in values:
            raise DesignError("grid", spec, f"each axis once ({axis} twice)")
        values[axis] = _axis_values(axis, match.group("body"), spec)
    missing = [a for a in _AXES if a not in values]
    if missing:
        raise DesignError("grid", spec, f"ranges for x, y and z (missing {', '.join(missing)})")
    return {a: values[a] for a in _AXES}


def grid_points(spec: str) -> np.ndarray:
    """Points of a regular grid, (n, 3) float64, m.

    ``spec`` is ``"x=0:150:5mm,y=-60:60:5mm,z=0:150:5mm"``: for each axis
    ``start:stop:step`` with a length unit, ends inclusive (a single value such
    as ``y=0mm`` is a plane). Points are ordered with x slowest and z fastest.
    """
    axes = grid_axes(spec)
    mesh = np.meshgrid(axes["x"], axes["y"], axes["z"], indexing="ij")
    return np.column_stack([m.ravel() for m in mesh])


def load_points(path: "str | os.PathLike[str]") -> np.ndarray:
    """Points from an ``.npy`` file holding an (n, 3) array in metres."""
    try:
        points = np.load(path, allow_pickle=False)
    except ValueError as error:
        raise DesignError("points", str(path), f"an .npy file of an (n, 3) float array in m ({error})") from None
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise DesignError("points", f"{path}: shape {points.shape}", "an (n, 3) array of object centres in m")
    if not np.all(np.isfinite(points)):
        raise DesignError("points", str(path), "finite coordinates")
    return points
