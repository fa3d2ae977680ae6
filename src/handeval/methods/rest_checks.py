"""Where the two methods say the object rests: method 3 at method 1's rests, method 1 at method 3's seats.

A region comparison (:mod:`handeval.methods.crossval`) says *whether* the two
methods acquire the same starts. These two checks say *why not*, one rest at a
time:

- :func:`method3_at_method1_rests`: method 3's field computed exactly where
  method 1's free sphere came to rest on the palm. A rest is an equilibrium, so
  a single-valued field must have a negligible force along the palm there. A
  large one means the force on the object depends on how the fingers got there
  (fingers that meet while closing, one fingertip sliding over another), which
  no field of positions can carry.
- :func:`method1_at_method3_seats`: method 1 released at rest at each stable
  rest at the palm of method 3's region (largest basins first). A seat that does
  not hold the free sphere is a seat the region should not count.
"""

from __future__ import annotations

import dataclasses

import numpy as np

#: Method 1's rests are grouped into bins of this size (m) on the palm, and one rest per bin is checked: the free
#: sphere comes to rest at a few places, each reached from many starts.
REST_BIN_M = 0.005
#: A rest on the palm touches it; method 1's sphere sinks into the soft palm by a fraction of a millimetre, so the
#: point is raised to this height above the seat before method 3 is computed there (else it counts as overlapping the
#: palm, an infeasible start), m.
SEAT_LIFT_M = 1e-5


@dataclasses.dataclass(frozen=True)
class RestCheck:
    """One rest checked by the other method.

    Attributes
    ----------
    position : (3,) float, m
        Where the rest is (hand frame).
    weight : float
        Method 1's rests: how many starts ended in its bin; method 3's seats: its basin volume, m^3.
    force : (3,) float, N
        Method 3's force at full tension at ``position`` (NaN when not computed).
    status : int
        Method 3's settle status there (-1 when not computed).
    outcome : str
        Method 1's outcome when released at rest at ``position`` ("" when not run).
    held_on_palm : bool
        Method 1 ends at rest on the palm.
    """

    position: np.ndarray
    weight: float
    force: np.ndarray
    status: int
    outcome: str
    held_on_palm: bool

    @property
    def along_palm(self) -> float:
        """Method 3's force along the palm (the palm normal is +z), N."""
        return float(np.hypot(self.force[0], self.force[1]))

    @property
    def into_palm(self) -> float:
        """Method 3's force pressing onto the palm, N."""
        return float(-self.force[2])

    def summary(self) -> dict:
        """JSON-ready: position mm, weight, force N (None where not computed), status, outcome, held_on_palm."""
        computed = bool(np.isfinite(self.force).all())
        return {
            "position_mm": [float(v) * 1e3 for v in self.position],
            "weight": float(self.weight),
            "force_N": [float(v) for v in self.force] if computed else None,
            "along_palm_N": self.along_palm if computed else None,
            "into_palm_N": self.into_palm if computed else None,
            "status": int(self.status),
            "outcome": self.outcome,
            "held_on_palm": bool(self.held_on_palm),
        }


@dataclasses.dataclass(frozen=True)
class RestChecks:
    """Both checks of one case: method 3 at method 1's rests, method 1 at method 3's seats."""

    method1_rests: list[RestCheck]
    method3_seats: list[RestCheck]

    @property
    def seats_held(self) -> int:
        """How many of method 3's seats method 1 holds."""
        return int(sum(c.held_on_palm for c in self.method3_seats))

    def summary(self) -> dict:
        """JSON-ready, with :attr:`seats_held`."""
        return {
            "method1_rests": [c.summary() for c in self.method1_rests],
            "method3_seats": [c.summary() for c in self.method3_seats],
            "seats_held": self.seats_held,
        }


def method1_rests(final_position: np.ndarray, held_on_palm: np.ndarray, radius: float, count: int) -> list[tuple[np.ndarray, int]]:
    """The ``count`` most common places where method 1's sphere rests on the palm: (position (3,) m, starts) each.

    Starts are binned by :data:`REST_BIN_M`; each bin is represented by its first start's final position, raised to
    touch the palm (:data:`SEAT_LIFT_M`). Ties in count go to the bin met first.
    """
    ends = np.asarray(final_position)[np.asarray(held_on_palm, dtype=bool)]
    if len(ends) == 0:
        return []
    key = np.round(ends / REST_BIN_M).astype(np.int64)
    _, first, counts = np.unique(key, axis=0, return_index=True, return_counts=True)
    order = np.lexsort((first, -counts))[:count]
    out = []
    for b in order:
        p = ends[first[b]].copy()
        p[2] = max(p[2], radius + SEAT_LIFT_M)
        out.append((p, int(counts[b])))
    return out


def method3_at_method1_rests(design, radius: float, final_position: np.ndarray, held_on_palm: np.ndarray, *,
                             count: int = 6, tendon_levels: int = 8, nthread: int = 1) -> list[RestCheck]:
    """Method 3's whole-hand force at full tension at method 1's ``count`` most common rests (module docstring).

    ``final_position`` (n, 3) m and ``held_on_palm`` (n,) bool: method 1's
    results (:class:`~handeval.methods.direct.DirectTestResult`). ``design``
    carries the case's friction (:func:`~handeval.methods.freebody.with_friction`).
    """
    from handeval.field import force_field
    from handeval.field.engine import SettleSettings

    rests = method1_rests(final_position, held_on_palm, radius, count)
    if not rests:
        return []
    points = np.array([p for p, _ in rests])
    field = force_field(design, object_radius=radius, points=points, tendon_levels=tendon_levels,
                        settle=SettleSettings(nthread=nthread))
    force = field.dataset["force"].values[:, -1]
    status = field.dataset["status"].values[:, -1]
    return [RestCheck(p, float(n), force[i], int(status[i]), "", True) for i, (p, n) in enumerate(rests)]


def method1_at_method3_seats(design, radius: float, region, *, count: int = 5, friction: float = 0.0,
                             medium: str = "water", nthread: int = 1, symmetry_break: float = 0.0,
                             quasi_static: bool = False) -> list[RestCheck]:
    """Method 1 released at rest at the ``count`` largest stable rests at the palm of ``region`` (module docstring).

    ``region``: a :class:`~handeval.region.Region` under the stable goal on
    the hand frame (palm normal +z). Each rest's position is its mean end
    point, lowered or raised to touch the palm.
    """
    from handeval.methods.direct import OUTCOME_NAMES, direct_test

    rests = region.rests
    stable = [k for k in np.argsort(-rests.basin_volume, kind="stable") if rests.stable[k]][:count]  # stable: at the palm
    if not stable:
        return []
    starts = np.array([[rests.position[k][0], rests.position[k][1], radius + SEAT_LIFT_M] for k in stable])
    m1 = direct_test(design, object_radius=radius, starts=starts, friction=friction, medium=medium, nthread=nthread,
                     symmetry_break=symmetry_break, quasi_static=quasi_static)
    nan = np.full(3, np.nan)
    return [RestCheck(starts[i], float(rests.basin_volume[k]), nan, -1, OUTCOME_NAMES[int(m1.outcome[i])],
                      bool(m1.held_on_palm[i])) for i, k in enumerate(stable)]


def rest_checks(design, radius: float, final_position: np.ndarray, held_on_palm: np.ndarray, region, *,
                friction: float = 0.0, medium: str = "water", tendon_levels: int = 8, nthread: int = 1,
                symmetry_break: float = 0.0, rests: int = 6, seats: int = 5, quasi_static: bool = False) -> RestChecks:
    """Both checks of one case (module docstring): ``rests`` of method 1's, ``seats`` of ``region``'s (stable goal).

    ``quasi_static``: method 1's releases at the seats in its quasi-static mode (``direct_test``'s).
    """
    return RestChecks(
        method3_at_method1_rests(design, radius, final_position, held_on_palm, count=rests, tendon_levels=tendon_levels,
                                 nthread=nthread),
        method1_at_method3_seats(design, radius, region, count=seats, friction=friction, medium=medium, nthread=nthread,
                                 symmetry_break=symmetry_break, quasi_static=quasi_static),
    )
