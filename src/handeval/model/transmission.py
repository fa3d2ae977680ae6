"""The coupled tendon of the paper's Analysis I (Aukes & Cutkosky, IV-C, Fig. 4).

One tendon runs over the joint pulleys of both fingers of a planar two-finger
hand. Between the two fingers its middle span, of length ``L_gap``, runs from
one tendon exit point to the actuator's pulley and back to the other exit
point; the exit points are ``x_gap`` apart and the actuator pulley sits
``y_gap`` from the line between them at rest (small pulleys). The paper's
equations, as printed:

- (2) ``L_total = L_gap(t) + c + sum_i sum_j r_j (q_ij(t) - ll_j)``, constant;
- (3) ``F_act = 2 T cos(theta)``;
- (4) ``theta = asin(x_gap / L_gap(t))``;
- the initial ``L_gap = sqrt(x_gap**2 + 4 y_gap**2)``.

So the tension ``T = F_act / (2 cos(theta))`` depends on the pose through
``L_gap``, and the same ``T`` drives every joint of both fingers (joint torque
``r_j T``): the pair is a differential whose ratio rises as the fingers close.

Sign convention
---------------
We take (2) as printed: closing a joint (``q`` up) takes tendon *out of* the
gap, so ``L_gap`` shrinks as the fingers close, ``theta`` rises and so does
``T``. The generalised joint force ``r_j T(L_gap)`` is then the gradient of the
potential ``F_act * y(L_gap)`` with ``y = sqrt(L_gap**2 - x_gap**2) / 2`` the
depth of the V that the span makes: the settled states are the minima of
spring energy plus ``F_act * y`` (``T dL_gap = F_act dy`` is (3)).

Travel limit
------------
When ``L_gap`` reaches ``x_gap`` the span is straight (``theta`` = 90 deg,
``cos(theta)`` = 0): the actuator has run out of travel. Equation (3) then
gives no finite tension; the actuator rests on its end stop and the tendon is
locked at ``sum r_j (q_ij - ll_j) = L_total - c - x_gap``. This module never
divides by zero there: :meth:`CoupledTendon.state` reports
``at_travel_limit``, ``theta = pi/2`` and ``tension = inf``; a simulation
clips the tension (:meth:`CoupledTendon.clipped_tension`) and enforces the lock
as a tendon length limit, so the locked tension comes out of that constraint.

The reference pose of (2) is the design's rest pose: ``L_gap`` equals its
initial value there (which fixes ``L_total - c``).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from handeval.design.errors import DesignError
from handeval.design.types import HandDesign

# A gap within this relative distance of x_gap counts as the travel limit: below
# it cos(theta) has lost most of its significant digits (1e-12 -> cos ~ 1.4e-6).
TRAVEL_LIMIT_RTOL = 1e-12


@dataclasses.dataclass(frozen=True)
class TransmissionState:
    """The coupled tendon at one or many poses (arrays broadcast together).

    Attributes
    ----------
    gap_length : ndarray, m
        ``L_gap``, eq. (2).
    theta : ndarray, rad
        Half-angle of the V at the actuator pulley, eq. (4); ``pi/2`` at the travel limit.
    tension : ndarray, N
        ``T = F_act / (2 cos(theta))``, eq. (3); ``inf`` at the travel limit.
    travel_left : ndarray, m
        ``L_gap - x_gap``: how much more tendon the fingers can take up; <= 0 at the limit.
    at_travel_limit : ndarray of bool
        ``L_gap <= x_gap`` (within :data:`TRAVEL_LIMIT_RTOL`).
    """

    gap_length: np.ndarray
    theta: np.ndarray
    tension: np.ndarray
    travel_left: np.ndarray
    at_travel_limit: np.ndarray


def gap_angle(gap_length: np.ndarray | float, x_gap: float) -> np.ndarray:
    """Eq. (4): ``theta = asin(x_gap / L_gap)``, rad; ``pi/2`` where ``L_gap <= x_gap``.

    Parameters
    ----------
    gap_length : array, m
    x_gap : float, m
    """
    gap = np.asarray(gap_length, dtype=float)
    ratio = np.divide(x_gap, gap, out=np.ones_like(gap), where=gap > x_gap)
    return np.arcsin(np.minimum(ratio, 1.0))


def tension_from_force(actuator_force: np.ndarray | float, gap_length: np.ndarray | float, x_gap: float) -> np.ndarray:
    """Eq. (3) solved for the tension: ``T = F_act / (2 cos(theta))``, N.

    Computed as ``F_act * L_gap / (2 sqrt(L_gap**2 - x_gap**2))`` (the same
    number without the round-off of ``cos(asin(.))``); ``inf`` at and beyond
    the travel limit, without dividing by zero.

    Parameters
    ----------
    actuator_force : array, N
    gap_length : array, m
    x_gap : float, m
    """
    force = np.asarray(actuator_force, dtype=float)
    gap = np.asarray(gap_length, dtype=float)
    force, gap = np.broadcast_arrays(force, gap)
    free = gap > x_gap * (1.0 + TRAVEL_LIMIT_RTOL)
    depth2 = np.where(free, gap * gap - x_gap * x_gap, 1.0)
    out = np.full(gap.shape, np.inf)
    np.divide(force * gap, 2.0 * np.sqrt(depth2), out=out, where=free)
    return out


def actuator_force(tension: np.ndarray | float, gap_length: np.ndarray | float, x_gap: float) -> np.ndarray:
    """Eq. (3): ``F_act = 2 T cos(theta)``, N (0 at the travel limit).

    Parameters
    ----------
    tension : array, N
    gap_length : array, m
    x_gap : float, m
    """
    return 2.0 * np.asarray(tension, dtype=float) * np.cos(gap_angle(gap_length, x_gap))


@dataclasses.dataclass(frozen=True)
class CoupledTendon:
    """Eqs. (2)-(4) for ``n_fingers`` identical fingers on one tendon.

    Attributes
    ----------
    x_gap, y_gap : float, m
        Fig. 4 geometry (see the module docstring).
    pulley_radii : (n_joints,) float, m
        ``r_j``, the same on every finger.
    lower_limits : (n_joints,) float, rad
        ``ll_j``.
    rest_pose : (n_joints,) float, rad
        The pose where ``L_gap`` has its initial value.
    n_fingers : int
    c : float, m
        Eq. (2)'s constant for the other, unchanging tendon spans. It only
        shifts ``L_total``; no result depends on it.
    """

    x_gap: float
    y_gap: float
    pulley_radii: tuple[float, ...]
    lower_limits: tuple[float, ...]
    rest_pose: tuple[float, ...]
    n_fingers: int = 2
    c: float = 0.0

    def __post_init__(self) -> None:
        for name in ("x_gap", "y_gap"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise DesignError(f"actuator.coupling.{name}", value, "a positive length in m")
        if not math.isfinite(self.c):
            raise DesignError("actuator.coupling.c", self.c, "a finite length in m")
        n = len(self.pulley_radii)
        if n == 0 or len(self.lower_limits) != n or len(self.rest_pose) != n:
            raise DesignError("finger.pulley_radii", n, "one radius, lower limit and rest angle per joint")
        if self.n_fingers < 1:
            raise DesignError("fingers", self.n_fingers, "at least one finger on the tendon")

    @classmethod
    def from_design(cls, design: HandDesign, *, c: float | None = None) -> "CoupledTendon":
        """The coupled tendon of a design with ``actuator.transmission = "coupled"``.

        ``c`` (m) defaults to the coupling's ``c`` where the design has one, else 0.
        """
        coupling = design.actuator.coupling
        if design.actuator.transmission != "coupled" or coupling is None:
            raise DesignError("actuator.transmission", design.actuator.transmission, '"coupled" with [actuator.coupling]')
        finger = design.finger
        return cls(
            x_gap=coupling.x_gap,
            y_gap=coupling.y_gap,
            pulley_radii=tuple(float(r) for r in finger.pulley_radii),
            lower_limits=tuple(float(v) for v in finger.lower_limits),
            rest_pose=tuple(float(v) for v in finger.rest_pose),
            n_fingers=design.n_fingers,
            c=float(getattr(coupling, "c", 0.0)) if c is None else float(c),
        )

    @property
    def n_joints(self) -> int:
        return len(self.pulley_radii)

    @functools.cached_property
    def coefficients(self) -> np.ndarray:
        """(n_fingers * n_joints,) the tendon's joint coefficients ``r_j``, finger-major, m."""
        out = np.tile(np.asarray(self.pulley_radii, dtype=float), self.n_fingers)
        out.flags.writeable = False
        return out

    @functools.cached_property
    def _lower_take_up(self) -> float:
        """``sum_i sum_j r_j ll_j``, m."""
        return float(self.coefficients @ np.tile(np.asarray(self.lower_limits, dtype=float), self.n_fingers))

    @property
    def initial_gap(self) -> float:
        """``sqrt(x_gap**2 + 4 y_gap**2)``, m."""
        return math.sqrt(self.x_gap**2 + 4.0 * self.y_gap**2)

    def take_up(self, q: np.ndarray) -> np.ndarray:
        """``sum_i sum_j r_j (q_ij - ll_j)``, m.

        Parameters
        ----------
        q : (..., n_fingers, n_joints) or (..., n_fingers * n_joints) float, rad
            Joint angles, finger-major (the model's qpos order).

        Returns
        -------
        (...) float
        """
        q = np.asarray(q, dtype=float)
        if q.ndim >= 2 and q.shape[-2:] == (self.n_fingers, self.n_joints):
            q = q.reshape(*q.shape[:-2], self.n_fingers * self.n_joints)
        if q.shape[-1] != self.n_fingers * self.n_joints:
            raise DesignError(
                "q", q.shape, f"joint angles of shape (..., {self.n_fingers}, {self.n_joints}) or (..., {self.n_fingers * self.n_joints})"
            )
        return q @ self.coefficients - self._lower_take_up

    @functools.cached_property
    def rest_take_up(self) -> float:
        """:meth:`take_up` at the rest pose, m."""
        return float(self.take_up(np.tile(np.asarray(self.rest_pose, dtype=float), self.n_fingers)))

    @functools.cached_property
    def total_length(self) -> float:
        """``L_total`` of eq. (2), m: initial gap + c + rest take-up."""
        return self.initial_gap + self.c + self.rest_take_up

    @property
    def max_take_up(self) -> float:
        """The take-up at the travel limit (``L_gap = x_gap``), m."""
        return self.total_length - self.c - self.x_gap

    @property
    def travel(self) -> float:
        """Tendon the fingers can take up from the rest pose before the travel limit, m."""
        return self.initial_gap - self.x_gap

    def gap_length(self, q: np.ndarray) -> np.ndarray:
        """Eq. (2) solved for ``L_gap``, m; ``q`` as in :meth:`take_up`."""
        return self.gap_from_take_up(self.take_up(q))

    def gap_from_take_up(self, take_up: np.ndarray | float) -> np.ndarray:
        """``L_gap = L_total - c - take_up``, m."""
        return self.total_length - self.c - np.asarray(take_up, dtype=float)

    def state(self, q: np.ndarray, actuator_force: np.ndarray | float) -> TransmissionState:
        """Eqs. (2)-(4) at pose ``q`` (as in :meth:`take_up`) with actuator force ``actuator_force`` (N)."""
        return self.state_from_gap(self.gap_length(q), actuator_force)

    def state_from_gap(self, gap_length: np.ndarray | float, actuator_force: np.ndarray | float) -> TransmissionState:
        """Eqs. (3)-(4) at a given ``L_gap`` (m)."""
        gap = np.asarray(gap_length, dtype=float)
        tension = tension_from_force(actuator_force, gap, self.x_gap)
        return TransmissionState(
            gap_length=gap,
            theta=gap_angle(gap, self.x_gap),
            tension=tension,
            travel_left=gap - self.x_gap,
            at_travel_limit=~np.isfinite(tension),
        )

    def clipped_tension(
        self, take_up: np.ndarray | float, actuator_force: np.ndarray | float, max_tension: float
    ) -> np.ndarray:
        """``T`` from the take-up (m), clipped at ``max_tension`` (N) near and at the travel limit.

        For a simulation: the clipped tension stays finite while the tendon's
        length limit holds the fingers at the travel limit.
        """
        gap = self.total_length - self.c - np.asarray(take_up, dtype=float)
        depth2 = gap * gap - self.x_gap * self.x_gap
        # T = F L / (2 sqrt(L^2 - x^2)) reaches max_tension where depth2 = (F L / (2 max_tension))^2.
        floor = (np.asarray(actuator_force) * gap / (2.0 * max_tension)) ** 2
        return np.where(
            depth2 > floor, actuator_force * gap / (2.0 * np.sqrt(np.maximum(depth2, floor))), max_tension
        )
