"""The error every bad design input raises."""

from __future__ import annotations

from typing import Any


class DesignError(ValueError):
    """A design value is invalid.

    The message names the field (a dotted path such as
    ``finger.pulley_radii[1]``), the value it got and what was expected.
    """

    def __init__(self, field: str, value: Any, expected: str):
        self.field = field
        self.value = value
        self.expected = expected
        super().__init__(f"{field}: got {value!r}, expected {expected}")
