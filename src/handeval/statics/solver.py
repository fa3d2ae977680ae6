"""Exact quasi-static equilibrium of one finger against a fixed, frictionless sphere.

The equilibrium at tendon tension ``T`` is a local minimum of the potential

    U(q) = sum_j 1/2 k_j (q_j - springref_j)^2 - T sum_j r_j q_j

subject to non-penetration of every phalanx with the sphere and with the palm
plane, and to the joint limits. The KKT multipliers of the sphere constraints
are the normal contact forces; the force on the object is ``sum_i lambda_i n_i``
with ``n_i`` the unit vector from phalanx ``i``'s nearest point to the sphere
centre.

Method: a sequential quadratic programme with the exact Hessian of the
Lagrangian (closed-form gap Hessians, :mod:`handeval.statics.geometry`) and an
exact dense QP solver (:mod:`handeval.statics.qp`), so the final iterations
converge quadratically to round-off. Continuation: the levels are solved in
order, each from the previous level's equilibrium (the first from the rest
pose), and every step is capped so that no point of the finger moves further
than a fraction of the sphere-plus-phalanx size, or than the current gap to
the sphere when that is larger; the finger therefore cannot jump through the
object to a lower-energy pose on its far side.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from handeval.design.errors import DesignError
from handeval.design.types import HandDesign
from handeval.model.build import REST_INTERSECTION_DEPTH
from handeval.statics.geometry import (
    FingerGeometry,
    Kinematics,
    PalmPoints,
    SphereGaps,
    kinematics,
    palm_gaps,
    sphere_gaps,
)
from handeval.statics.qp import solve_qp

# A phalanx counts as touching the sphere when its normal force exceeds this, N.
CONTACT_FORCE_THRESHOLD = 1e-9
# Continuation step: no point of the finger moves more than this fraction of
# (sphere radius + thinnest phalanx half-depth) in one step (unless the gap is larger).
STEP_FRACTION = 0.25
# Converged when the SQP step is below this, rad.
STEP_TOLERANCE = 1e-12
# Iteration cap per level.
MAX_ITERATIONS = 400


@dataclasses.dataclass(frozen=True)
class StaticsResult:
    """Equilibria of one finger against a fixed sphere, one per tendon level.

    From :func:`solve_points` every array gains a leading (n_points,) axis and
    ``infeasible`` becomes an (n_points,) bool array.

    Attributes
    ----------
    tension : (n_levels,) float, N
    q : (n_levels, n_joints) float, rad
    force : (n_levels, 3) float, N
        Resultant contact force on the object, finger frame.
    contact_normal_forces : (n_levels, n_phalanges) float, N
        Normal force between each phalanx and the object (>= 0).
    contact_normals : (n_levels, n_phalanges, 3) float
        Unit vector from each phalanx's nearest point to the sphere centre.
    contact_points : (n_levels, n_phalanges, 3) float, m
        The nearest point of each phalanx to the sphere centre.
    gaps : (n_levels, n_phalanges) float, m
        Distance between each phalanx and the sphere surface.
    palm_forces : (n_levels, n_phalanges) float, N
        Normal force of the palm plane on each phalanx.
    limit_torques : (n_levels, n_joints) float, N*m
        Torque of the joint limits on each joint (positive at a lower limit).
    in_contact : (n_levels,) bool
        Some phalanx pushes on the object (normal force above
        :data:`CONTACT_FORCE_THRESHOLD`).
    infeasible : bool
        The object overlaps the finger or the palm at the rest pose; then
        ``q`` is the rest pose, every force is 0 and nothing was solved.
    converged : (n_levels,) bool
    kkt_residual : (n_levels,) float
        Largest joint-torque imbalance of the solution, relative to the
        largest tendon or spring torque.
    iterations : (n_levels,) int
    """

    tension: np.ndarray
    q: np.ndarray
    force: np.ndarray
    contact_normal_forces: np.ndarray
    contact_normals: np.ndarray
    contact_points: np.ndarray
    gaps: np.ndarray
    palm_forces: np.ndarray
    limit_torques: np.ndarray
    in_contact: np.ndarray
    infeasible: bool | np.ndarray
    converged: np.ndarray
    kkt_residual: np.ndarray
    iterations: np.ndarray

    @classmethod
    def stack(cls, results: "list[StaticsResult]") -> "StaticsResult":
        """Stack per-point results along a new leading axis."""
        fields = {f.name: np.stack([np.asarray(getattr(r, f.name)) for r in results]) for f in dataclasses.fields(cls)}
        return cls(**fields)


@dataclasses.dataclass
class _Evaluation:
    q: np.ndarray
    kin: Kinematics
    sphere: SphereGaps
    gap: np.ndarray  # (m,) sphere rows then palm rows
    grad: np.ndarray  # (m, n)
    hess: np.ndarray  # (m, n, n)


class FingerStatics:
    """The statics problem of one finger design against a sphere of one radius.

    Build it once and call :meth:`solve` for many centres.

    Parameters
    ----------
    design : HandDesign
    object_radius : float, m
    """

    def __init__(self, design: HandDesign, object_radius: float) -> None:
        if not (np.isfinite(object_radius) and object_radius > 0):
            raise DesignError("object_radius", object_radius, "a positive radius in m")
        self.geometry = FingerGeometry.from_design(design)
        self.palm_points = PalmPoints.from_geometry(self.geometry)
        self.radius = float(object_radius)
        g = self.geometry
        self.max_step = STEP_FRACTION * (self.radius + float(g.half_depth.min()))
        n = g.n
        self._bound_rows = np.vstack([np.eye(n), -np.eye(n)])

    # -- pieces ----------------------------------------------------------
    def potential(self, q: np.ndarray, tension: float) -> float:
        """U(q) = sum 1/2 k (q - springref)^2 - T sum r q, J."""
        g = self.geometry
        return float(0.5 * np.sum(g.stiffness * (q - g.springref) ** 2) - tension * np.dot(g.pulley_radii, q))

    def _evaluate(self, q: np.ndarray, center: np.ndarray) -> _Evaluation:
        kin = kinematics(self.geometry, q)
        sphere = sphere_gaps(self.geometry, kin, center, self.radius)
        pg, pgrad, phess = palm_gaps(self.geometry, self.palm_points, kin)
        return _Evaluation(
            q,
            kin,
            sphere,
            np.concatenate([sphere.gap, pg]),
            np.vstack([sphere.grad, pgrad]),
            np.concatenate([sphere.hess, phess]),
        )

    def _merit(self, ev: _Evaluation, tension: float, weight: float) -> float:
        return self.potential(ev.q, tension) + weight * float(np.sum(np.maximum(-ev.gap, 0.0)))

    def rest_overlap(self, center: np.ndarray) -> bool:
        """True if the sphere overlaps the finger (at rest) or the palm plane."""
        g = self.geometry
        if center[2] - self.radius < -g.palm_height - REST_INTERSECTION_DEPTH:
            return True
        sphere = sphere_gaps(g, kinematics(g, g.rest), center, self.radius, hessian=False)
        return bool(np.any(sphere.gap < -REST_INTERSECTION_DEPTH))

    # -- one level -------------------------------------------------------
    def _solve_level(self, ev: _Evaluation, center: np.ndarray, tension: float, multipliers: np.ndarray):
        g = self.geometry
        n = g.n
        n_general = len(ev.gap)
        weight = 1.0
        converged = False
        iteration = 0
        qp_multipliers = np.zeros(n_general + 2 * n)
        for iteration in range(1, MAX_ITERATIONS + 1):
            q = ev.q
            grad_u = g.stiffness * (q - g.springref) - tension * g.pulley_radii
            lam = multipliers[:n_general]
            W = np.diag(g.stiffness) - np.tensordot(lam, ev.hess, axes=1)
            A = np.vstack([ev.grad, self._bound_rows])
            W = _convexify(W, A[multipliers > 0], 1e-6 * float(g.stiffness.min()))
            b = np.concatenate([-ev.gap, g.lower - q, q - g.upper])
            qp = solve_qp(W, grad_u, A, b)
            if not qp.feasible:
                break
            step = qp.x
            multipliers = qp.multipliers
            qp_multipliers = multipliers
            if np.max(np.abs(step)) <= STEP_TOLERANCE:
                converged = True
                break
            # continuation cap on the largest displacement of any point of the finger
            displacement = float(np.dot(np.abs(step), g.reach))
            allowed = max(self.max_step, 0.9 * float(ev.sphere.gap.min()))
            alpha = min(1.0, allowed / displacement)
            weight = max(weight, 2.0 * float(multipliers[:n_general].max(initial=0.0)) + 1.0)
            merit0 = self._merit(ev, tension, weight)
            new = None
            for _ in range(30):
                trial_q = np.clip(q + alpha * step, g.lower, g.upper)
                new = self._evaluate(trial_q, center)
                if alpha * np.max(np.abs(step)) < 1e-7 or self._merit(new, tension, weight) <= merit0:
                    break
                alpha *= 0.5
            ev = new  # type: ignore[assignment]
        return ev, qp_multipliers, converged, iteration

    # -- the ramp --------------------------------------------------------
    def solve(self, center: np.ndarray, tensions: np.ndarray) -> StaticsResult:
        """Equilibria at each tension of the ramp, by continuation from the rest pose.

        Parameters
        ----------
        center : (3,) sphere centre in the finger frame, m
        tensions : (n_levels,) tendon tensions, N
        """
        center = np.asarray(center, dtype=float)
        tensions = np.asarray(tensions, dtype=float).reshape(-1)
        if center.shape != (3,) or not np.all(np.isfinite(center)):
            raise DesignError("object_center", center.tolist(), "three finite coordinates in m")
        if tensions.size == 0 or not np.all(np.isfinite(tensions)) or np.any(tensions < 0):
            raise DesignError("tensions", tensions.tolist(), "one or more non-negative tensions in N")
        g = self.geometry
        n, levels = g.n, len(tensions)
        out = dict(
            tension=tensions.copy(),
            q=np.tile(g.rest, (levels, 1)),
            force=np.zeros((levels, 3)),
            contact_normal_forces=np.zeros((levels, n)),
            contact_normals=np.zeros((levels, n, 3)),
            contact_points=np.zeros((levels, n, 3)),
            gaps=np.zeros((levels, n)),
            palm_forces=np.zeros((levels, n)),
            limit_torques=np.zeros((levels, n)),
            in_contact=np.zeros(levels, dtype=bool),
            converged=np.zeros(levels, dtype=bool),
            kkt_residual=np.zeros(levels),
            iterations=np.zeros(levels, dtype=int),
        )
        if self.rest_overlap(center):
            return StaticsResult(infeasible=True, **out)
        ev = self._evaluate(g.rest.copy(), center)
        n_general = len(ev.gap)
        multipliers = np.zeros(n_general + 2 * n)
        phalanx_of_palm_row = self.palm_points.phalanx
        for level, tension in enumerate(tensions):
            ev, multipliers, converged, iterations = self._solve_level(ev, center, float(tension), multipliers)
            contact = multipliers[:n]
            palm = multipliers[n:n_general]
            limit = multipliers[n_general : n_general + n] - multipliers[n_general + n :]
            grad_u = g.stiffness * (ev.q - g.springref) - tension * g.pulley_radii
            residual = grad_u - ev.grad.T @ multipliers[:n_general] - limit
            scale = max(float(np.max(np.abs(tension * g.pulley_radii))), float(np.max(np.abs(grad_u + tension * g.pulley_radii))), 1e-12)
            out["q"][level] = ev.q
            out["contact_normal_forces"][level] = contact
            out["force"][level] = contact @ ev.sphere.normal
            out["contact_normals"][level] = ev.sphere.normal
            out["contact_points"][level] = ev.sphere.point
            out["gaps"][level] = ev.sphere.gap
            out["palm_forces"][level] = np.bincount(phalanx_of_palm_row, weights=palm, minlength=n)
            out["limit_torques"][level] = limit
            out["in_contact"][level] = bool(np.any(contact > CONTACT_FORCE_THRESHOLD))
            out["converged"][level] = converged
            out["kkt_residual"][level] = float(np.max(np.abs(residual))) / scale
            out["iterations"][level] = iterations
        return StaticsResult(infeasible=False, **out)


def _is_positive_definite(W: np.ndarray) -> bool:
    try:
        np.linalg.cholesky(W)
        return True
    except np.linalg.LinAlgError:
        return False


def _convexify(W: np.ndarray, active_rows: np.ndarray, floor: float) -> np.ndarray:
    """A positive definite matrix that acts like W on the null space of ``active_rows``.

    Adds ``sigma * a a^T`` for each active constraint row ``a`` (which leaves the
    solution of an SQP step whose active set does not change untouched), raising
    sigma until W is positive definite, which it becomes whenever W is positive
    definite on that null space (Finsler's lemma). Failing that (a saddle), the
    eigenvalues are raised to ``floor``.
    """
    W = 0.5 * (W + W.T)
    if _is_positive_definite(W):
        return W
    if len(active_rows):
        scale = float(np.abs(W).max())
        norms = np.maximum(np.sum(active_rows**2, axis=1), 1e-30)
        augmentation = (active_rows.T * (scale / norms)) @ active_rows
        for factor in (1.0, 10.0, 100.0, 1e3, 1e4):
            trial = W + factor * augmentation
            if _is_positive_definite(trial):
                return trial
        W = W + augmentation
    values, vectors = np.linalg.eigh(W)
    floor = max(floor, 1e-8 * float(np.abs(values).max()))
    return (vectors * np.maximum(values, floor)) @ vectors.T


def solve_finger(
    design: HandDesign, *, object_center: np.ndarray, object_radius: float, tensions: np.ndarray
) -> StaticsResult:
    """Exact statics of ``design.finger`` against a fixed frictionless sphere.

    Parameters
    ----------
    design : HandDesign
        Its finger, palm height and joints are used; the frame is the finger
        frame (the world frame of ``build_model(design, finger=0)``).
    object_center : (3,) float, m
    object_radius : float, m
    tensions : (n_levels,) float, N
        The tendon ramp, solved in order from the rest pose.
    """
    return FingerStatics(design, object_radius).solve(object_center, tensions)


def solve_points(
    design: HandDesign, centers: np.ndarray, object_radius: float, tensions: np.ndarray
) -> StaticsResult:
    """:func:`solve_finger` at many centres; the result's arrays gain a leading (n_points,) axis.

    Parameters
    ----------
    centers : (n_points, 3) float, m
    object_radius : float, m
    tensions : (n_levels,) float, N
    """
    centers = np.asarray(centers, dtype=float)
    if centers.ndim != 2 or centers.shape[1] != 3:
        raise DesignError("centers", list(centers.shape), "an (n, 3) array of centres in m")
    problem = FingerStatics(design, object_radius)
    return StaticsResult.stack([problem.solve(c, tensions) for c in centers])
