"""Whether two fingers' bounding capsules come within reach of each other, compiled (numba).

The whole-hand engine (:mod:`handeval.field.hand`) asks, for every hand point and
level, whether two fingers' settled poses bring their bounding capsules within
:data:`~handeval.field.hand.FINGER_CLEARANCE` of each other. In NumPy that measured
every capsule pair of every distinct pose pair in (block, G, G) temporaries; here
each pose pair is one compiled loop over its capsule pairs that stops at the first
pair within reach (about a third of the whole-hand bench's time outside MuJoCo's
stepping, bench/hand_field.py, went to that test).

The distance is the closest-point formula of two segments in the order NumPy
evaluated it (sums of three products taken left to right, as ``np.sum`` over a
length-3 axis does), so each distance is NumPy's bit for bit; tests compare the two
(tests/field/test_capsule_distance.py). Compiled with ``cache=True`` on first use.
"""

from __future__ import annotations

import math

import numpy as np

from handeval.field.kernels import compiled_entry, compiled_helper


@compiled_helper
def _clip(x, low, high):
    """np.clip(x, low, high) for a float (NaN stays NaN)."""
    return low if x < low else (high if x > high else x)


@compiled_helper
def _at_least_tiny(x):
    """np.maximum(x, 1e-300) for a float (NaN stays NaN)."""
    return x if (x >= 1e-300 or x != x) else 1e-300


@compiled_helper
def _distance(p, d1, q, d2):
    """Distance between segments ``p + s d1`` and ``q + t d2`` (s, t in [0, 1]), m; each (3,)."""
    r0, r1, r2 = p[0] - q[0], p[1] - q[1], p[2] - q[2]
    a = _at_least_tiny(d1[0] * d1[0] + d1[1] * d1[1] + d1[2] * d1[2])
    e = _at_least_tiny(d2[0] * d2[0] + d2[1] * d2[1] + d2[2] * d2[2])
    b = d1[0] * d2[0] + d1[1] * d2[1] + d1[2] * d2[2]
    c = d1[0] * r0 + d1[1] * r1 + d1[2] * r2
    f = d2[0] * r0 + d2[1] * r1 + d2[2] * r2
    denom = a * e - b * b
    s = 0.0 if denom <= 1e-12 * a * e else _clip((b * f - c * e) / denom, 0.0, 1.0)
    t = (b * s + f) / e
    if t < 0.0:
        s = _clip(-c / a, 0.0, 1.0)
    elif t > 1.0:
        s = _clip((b - c) / a, 0.0, 1.0)
    t = _clip(t, 0.0, 1.0)
    g0, g1, g2 = r0 + s * d1[0] - t * d2[0], r1 + s * d1[1] - t * d2[1], r2 + s * d1[2] - t * d2[2]
    return math.sqrt(g0 * g0 + g1 * g1 + g2 * g2)


@compiled_entry
def _within(start_a, direction_a, start_b, direction_b, rows_a, rows_b, reach):
    n, ga, gb = len(rows_a), start_a.shape[1], start_b.shape[1]
    out = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        x, y = rows_a[i], rows_b[i]
        for g in range(ga):
            for h in range(gb):
                if _distance(start_a[x, g], direction_a[x, g], start_b[y, h], direction_b[y, h]) < reach[g, h]:
                    out[i] = True
                    break
            if out[i]:
                break
    return out


def capsules_within(
    start_a: np.ndarray, direction_a: np.ndarray, start_b: np.ndarray, direction_b: np.ndarray,
    rows_a: np.ndarray, rows_b: np.ndarray, reach: np.ndarray,
) -> np.ndarray:
    """(n,) bool: finger A at pose ``rows_a[i]`` and finger B at ``rows_b[i]`` have a capsule pair closer than ``reach``.

    ``start_*`` and ``direction_*`` (D, G, 3) m: each pose's capsule segments
    (axis from ``start`` to ``start + direction``); ``rows_*`` (n,) int pose
    indices; ``reach`` (G_a, G_b) m: the distance between two capsules' axes
    below which they count as within reach (their radii plus a clearance).
    """
    return _within(
        np.ascontiguousarray(start_a, dtype=float), np.ascontiguousarray(direction_a, dtype=float),
        np.ascontiguousarray(start_b, dtype=float), np.ascontiguousarray(direction_b, dtype=float),
        np.ascontiguousarray(rows_a, dtype=np.int64), np.ascontiguousarray(rows_b, dtype=np.int64),
        np.ascontiguousarray(reach, dtype=float),
    )
