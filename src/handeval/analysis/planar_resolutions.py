"""The named resolutions of Analysis I (``handeval planar --resolution``), apart so the CLI checks them quickly."""

from __future__ import annotations

# Grid spacing (m) and actuator-force levels of each named resolution.
RESOLUTIONS: dict[str, tuple[float, int]] = {
    "test": (0.02, 2),  # a few dozen points: CI
    "coarse": (0.01, 3),
    "paper": (0.005, 4),
}
