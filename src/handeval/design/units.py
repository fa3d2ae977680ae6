"""Physical quantities with explicit units, converted to SI in one place.

Design files and the CLI write quantities as strings such as ``"57 mm"``,
``"120 deg"`` or ``"0.1 N*m/rad"``. Everything inside handeval is SI (metres,
newtons, seconds, kilograms) and radians. This module is the only place where
that conversion happens.

A quantity string is a number (or a comma-separated list of numbers sharing one
unit) followed by a unit: ``"57, 40, 28 mm"``. A bare number is accepted only
for dimensionless quantities.
"""

from __future__ import annotations

import math
import re
from typing import Any

from handeval.design.errors import DesignError

# Each dimension maps unit spellings to the factor that converts to SI.
_UNITS: dict[str, dict[str, float]] = {
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "in": 0.0254},
    "angle": {"rad": 1.0, "deg": math.pi / 180.0},
    "force": {"N": 1.0, "kN": 1e3, "mN": 1e-3},
    "torque": {"N*m": 1.0, "N*mm": 1e-3, "mN*m": 1e-3},
    "stiffness": {  # torsional spring stiffness
        "N*m/rad": 1.0,
        "N*mm/rad": 1e-3,
        "N*m/deg": 180.0 / math.pi,
        "N*mm/deg": 1e-3 * 180.0 / math.pi,
    },
    "damping": {"N*m*s/rad": 1.0, "N*mm*s/rad": 1e-3},
    "inertia": {"kg*m^2": 1.0, "kg*m2": 1.0, "g*mm^2": 1e-9, "kg*mm^2": 1e-6},
    "density": {"kg/m^3": 1.0, "kg/m3": 1.0, "g/cm^3": 1e3, "g/cm3": 1e3},
    "viscosity": {"Pa*s": 1.0, "mPa*s": 1e-3},
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6},
    "mass": {"kg": 1.0, "g": 1e-3},
    "dimensionless": {"": 1.0, "1": 1.0},
}

_SI_NAME = {
    "length": "m",
    "angle": "rad",
    "force": "N",
    "torque": "N*m",
    "stiffness": "N*m/rad",
    "damping": "N*m*s/rad",
    "inertia": "kg*m^2",
    "density": "kg/m^3",
    "viscosity": "Pa*s",
    "time": "s",
    "mass": "kg",
    "dimensionless": "",
}

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_QUANTITY = re.compile(
    rf"^\s*(?P<numbers>{_NUMBER}(?:\s*,\s*{_NUMBER})*)\s*(?P<unit>[^\d\s,][^\s]*)?\s*$"
)


def dimensions() -> tuple[str, ...]:
    """The dimension names that :func:`parse_quantity` accepts."""
    return tuple(_UNITS)


def si_unit(dimension: str) -> str:
    """The SI unit name used internally for ``dimension``."""
    return _SI_NAME[dimension]


def _expected(dimension: str) -> str:
    units = ", ".join(repr(u) for u in _UNITS[dimension] if u)
    return f"a {dimension} with a unit ({units})"


def _unit_dimension(unit: str) -> str | None:
    for dimension, table in _UNITS.items():
        if unit in table:
            return dimension
    return None


def parse_quantity(value: Any, dimension: str, field: str) -> float | tuple[float, ...]:
    """Convert one quantity (or a unit-sharing list) to SI.

    Parameters
    ----------
    value : str, int or float
        ``"57 mm"``, ``"57, 40, 28 mm"``, or a bare number for dimensionless
        quantities.
    dimension : str
        One of :func:`dimensions`.
    field : str
        The dotted path of the field, used in error messages.

    Returns
    -------
    float or tuple of float
        The value in SI units (radians for angles). A comma-separated string
        gives a tuple.

    Raises
    ------
    DesignError
        If the unit is missing, unknown, or of another dimension.
    """
    if dimension not in _UNITS:
        raise ValueError(f"unknown dimension {dimension!r}")
    if isinstance(value, bool):
        raise DesignError(field, value, _expected(dimension))
    if isinstance(value, (int, float)):
        if dimension == "dimensionless":
            return float(value)
        raise DesignError(field, value, _expected(dimension) + "; a bare number has no unit")
    if not isinstance(value, str):
        raise DesignError(field, value, _expected(dimension))
    match = _QUANTITY.match(value)
    if match is None:
        raise DesignError(field, value, _expected(dimension))
    unit = match.group("unit") or ""
    table = _UNITS[dimension]
    if unit not in table:
        actual = _unit_dimension(unit)
        if unit == "":
            hint = "; the unit is missing"
        elif actual is not None:
            hint = f"; {unit!r} is a unit of {actual}"
        else:
            hint = f"; {unit!r} is not a known unit"
        raise DesignError(field, value, _expected(dimension) + hint)
    factor = table[unit]
    numbers = [float(n) * factor for n in match.group("numbers").split(",")]
    if len(numbers) == 1 and "," not in value:
        return numbers[0]
    return tuple(numbers)


def parse_scalar(value: Any, dimension: str, field: str) -> float:
    """Like :func:`parse_quantity` but requires exactly one value."""
    result = parse_quantity(value, dimension, field)
    if isinstance(result, tuple):
        raise DesignError(field, value, f"a single {dimension}, not a list")
    return result


def parse_list(value: Any, dimension: str, field: str) -> tuple[float, ...]:
    """Parse a list of quantities: a TOML array of strings or one shared-unit string.

    A single scalar quantity gives a one-element tuple.
    """
    if isinstance(value, (list, tuple)):
        return tuple(parse_scalar(v, dimension, f"{field}[{i}]") for i, v in enumerate(value))
    result = parse_quantity(value, dimension, field)
    return result if isinstance(result, tuple) else (result,)


def format_quantity(value_si: float, dimension: str, unit: str) -> str:
    """Format an SI value in ``unit``, e.g. ``format_quantity(0.057, 'length', 'mm')``."""
    factor = _UNITS[dimension][unit]
    number = value_si / factor
    text = f"{number:.12g}"
    return f"{text} {unit}" if unit else text
