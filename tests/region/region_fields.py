"""Synthetic force fields with known acquisition regions, for the region tests and bench."""

from __future__ import annotations

import numpy as np

from handeval.region import lattice_points

OBJECT_RADIUS = 0.04  # m: the seat sits 40 mm above the palm centre
SINK_RADIUS = 0.03  # m: R_c, the radius of the sink's support
GOAL_RADIUS = 0.01  # m: PalmGoal radius and clearance used with the sink


def seat(d: int) -> np.ndarray:
    """The object resting on the palm centre: (d,) m, palm normal = last axis."""
    out = np.zeros(d)
    out[-1] = OBJECT_RADIUS
    return out


def sink_field(points: np.ndarray, radius: float = SINK_RADIUS, center: np.ndarray | None = None) -> np.ndarray:
    """Unit force towards ``center`` (default the seat) strictly inside ``radius``, zero outside. (n, d) N."""
    c = seat(points.shape[1]) if center is None else center
    rel = points - c
    dist = np.linalg.norm(rel, axis=1)
    inside = dist < radius
    out = np.zeros_like(points)
    out[inside] = -rel[inside] / np.maximum(dist[inside], 1e-300)[:, None]
    return out


def sink_grid(d: int, per_radius: int, margin: int = 2) -> np.ndarray:
    """A cubic grid around the sink ball with spacing R_c / per_radius. (n, d) m."""
    h = SINK_RADIUS / per_radius
    k = per_radius + margin
    ax = h * np.arange(-k, k + 1)
    axes = [ax] * (d - 1) + [ax + OBJECT_RADIUS]
    return lattice_points(*axes)


def ball_measure(d: int, radius: float = SINK_RADIUS) -> float:
    """Volume of the ball (area of the disc in 2-D), m^d."""
    return np.pi * radius**2 if d == 2 else 4.0 / 3.0 * np.pi * radius**3


def random_rotation(d: int, rng: np.random.Generator) -> np.ndarray:
    """A proper rotation matrix (d, d)."""
    q, r = np.linalg.qr(rng.standard_normal((d, d)))
    q = q @ np.diag(np.sign(np.diag(r)))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def scatter_box(d: int, n: int, seed: int, margin: float = 0.005) -> np.ndarray:
    """Sobol points in the box around the sink ball. (n, d) m."""
    from handeval.region import scattered_points

    half = SINK_RADIUS + margin
    bounds = [[-half, half]] * (d - 1) + [[OBJECT_RADIUS - half, OBJECT_RADIUS + half]]
    return scattered_points(bounds, n, seed=seed, method="sobol")
