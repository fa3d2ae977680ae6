"""Units: explicit in files, converted to SI in one place."""

from __future__ import annotations

import math

import pytest

from handeval.design import DesignError
from handeval.design.units import dimensions, format_quantity, parse_list, parse_quantity, parse_scalar


@pytest.mark.parametrize(
    "text, dimension, si",
    [
        ("57 mm", "length", 0.057),
        ("57mm", "length", 0.057),
        ("1.5 cm", "length", 0.015),
        ("120 deg", "angle", 2 * math.pi / 3),
        ("0.5 rad", "angle", 0.5),
        ("40 N", "force", 40.0),
        ("0.1 N*m/rad", "stiffness", 0.1),
        ("100 N*mm/rad", "stiffness", 0.1),
        ("1 N*m/deg", "stiffness", 180 / math.pi),
        ("5 N*mm", "torque", 0.005),
        ("2 ms", "time", 0.002),
        ("1 g/cm^3", "density", 1000.0),
        ("1e-5 kg*m^2", "inertia", 1e-5),
        (0.3, "dimensionless", 0.3),
    ],
)
def test_conversion_to_si(text, dimension, si):
    assert parse_scalar(text, dimension, "x") == pytest.approx(si, rel=1e-15)


def test_lists_share_one_unit():
    assert parse_quantity("57, 40, 28 mm", "length", "x") == pytest.approx((0.057, 0.040, 0.028), rel=1e-15)
    assert parse_list(["57 mm", "4 cm"], "length", "x") == pytest.approx((0.057, 0.04), rel=1e-15)
    assert parse_list("3 mm", "length", "x") == (0.003,)


@pytest.mark.parametrize(
    "value, dimension, phrase",
    [
        ("40", "length", "unit is missing"),
        (40, "force", "bare number has no unit"),
        ("40 mm", "force", "'mm' is a unit of length"),
        ("40 N", "length", "'N' is a unit of force"),
        ("40 parsecs", "length", "not a known unit"),
        ("forty N", "force", "a force with a unit"),
        (True, "length", "a length with a unit"),
        ("1, 2 mm", "length", None),  # parse_scalar: a list where one value is needed
    ],
)
def test_bad_quantities(value, dimension, phrase):
    with pytest.raises(DesignError) as caught:
        parse_scalar(value, dimension, "finger.thing")
    assert caught.value.field == "finger.thing"
    assert repr(value) in str(caught.value)
    if phrase:
        assert phrase in str(caught.value)


def test_format_round_trips():
    for dimension in dimensions():
        if dimension == "dimensionless":
            continue
        from handeval.design.units import _UNITS

        for unit in _UNITS[dimension]:
            text = format_quantity(0.123456789, dimension, unit)
            assert parse_scalar(text, dimension, "x") == pytest.approx(0.123456789, rel=1e-11)
