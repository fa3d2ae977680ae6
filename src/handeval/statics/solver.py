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
object to a lower-energy pose on its far side, and it follows the branch of
equilibria that the ramp traces (as the overdamped MuJoCo settle does).

All points are solved together, in lock-step: the geometry is evaluated for
every unconverged point at once and the QPs are solved in one batched linear
solve on each point's guessed active set, with the dual active-set method of
:func:`handeval.statics.qp.solve_qp` for the few whose guess is wrong.

Not modelled: contact between the finger's own phalanges (MuJoCo collides
non-adjacent phalanges; the paper finger's solved poses keep them >= 25 mm
apart), friction, and gravity.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from handeval.design.errors import DesignError
from handeval.design.types import HandDesign
from handeval.model.build import REST_INTERSECTION_DEPTH
from handeval.statics.geometry import (
    FingerGeometry,
    PalmPoints,
    SphereGaps,
    kinematics,
    palm_gaps,
    sphere_gaps,
)
from handeval.statics.qp import solve_qp_batch

# A phalanx counts as touching the sphere when its normal force exceeds this, N.
CONTACT_FORCE_THRESHOLD = 1e-9
# Continuation step: no point of the finger moves more than this fraction of
# (sphere radius + thinnest phalanx half-depth) in one step, unless the gap to
# the sphere is larger. Small steps keep the iterates on the branch of
# equilibria that the ramp follows: at 0.25 a fingertip holding the sphere
# could slide off it between two levels where the settled MuJoCo finger holds
# on (3 of 1958 point-levels of the paper finger); at 0.1 and below none did.
STEP_FRACTION = 0.05
# Converged when the SQP step is below this, rad.
STEP_TOLERANCE = 1e-12
# A step below this (rad) that no longer shrinks quadratically is at the round-off floor: converged.
NOISE_STEP = 1e-9
# A converged pose must balance to this relative joint-torque residual (the result reports the actual one).
ACCEPT_RESIDUAL = 1e-8
# Below this step (rad) the full Newton step is taken without the merit test (local quadratic convergence).
NEWTON_ZONE = 1e-7
# Iteration cap per level.
MAX_ITERATIONS = 400
# Halvings of the step in the merit line search.
LINE_SEARCH_HALVINGS = 30
# A guessed active row is penalised in the Lagrangian Hessian only if the pose is within this of it, rad.
AUGMENT_WITHIN_RAD = 1e-4
# Multiples of max|W| / |a|^2 tried for the augmentation of the Lagrangian Hessian.
AUGMENTATION_FACTORS = (100.0, 1e4, 1e6)
# A sphere contact whose gap changes by less than this per radian of every joint (m/rad), and is not negative
# (beyond GRAZING_ROUNDOFF), is grazing: the sphere touches the phalanx's side, its normal out of the finger's
# plane, so the joints can neither press on it nor be held by it (a binding row would need a force of torque / gradient, 1e9-1e10 N at an exact
# tangency). Such a row never binds: it gets no multiplier. (A legitimate contact's gradient is of the order of
# its lever arm, 1e-3-1e-1 m/rad; one that binds at 1e-6 m/rad would hold the tendon's 0.4 N m with 4e5 N.)
GRAZING_GRADIENT = 1e-6
# A gap down to this far below 0 counts as not negative for the grazing rule, m. At an exact tangency the gap is a
# difference of lengths of 0.01-0.2 m that should cancel, and rounds to +-1e-17: the sphere on a straight finger's
# tip (z = tip + r) came out at -2.8e-17 m, bound with a vanishing gradient and gave 1.4e20 N. A real overlap that
# a contact must resolve is of the order of microns (MuJoCo's penetrations, a grid's nodes), never 1e-12 m.
GRAZING_ROUNDOFF = 1e-12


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
    """Everything at the current poses of P points (rows: sphere per phalanx, then palm points)."""

    q: np.ndarray  # (P, n)
    sphere: SphereGaps
    gap: np.ndarray  # (P, m)
    grad: np.ndarray  # (P, m, n)
    hess: np.ndarray  # (P, m, n, n)

    def take(self, index: np.ndarray) -> "_Evaluation":
        sphere = SphereGaps(*(getattr(self.sphere, f.name)[index] for f in dataclasses.fields(SphereGaps)))
        return _Evaluation(self.q[index], sphere, self.gap[index], self.grad[index], self.hess[index])

    def put(self, index: np.ndarray, other: "_Evaluation") -> None:
        for f in dataclasses.fields(SphereGaps):
            getattr(self.sphere, f.name)[index] = getattr(other.sphere, f.name)
        for name in ("q", "gap", "grad", "hess"):
            getattr(self, name)[index] = getattr(other, name)


class FingerStatics:
    """The statics problem of one finger design against a sphere of one radius.

    Build it once and call :meth:`solve` or :meth:`solve_many` for many centres.

    Parameters
    ----------
    design : HandDesign
    object_radius : float, m
    step_fraction : float
        Continuation step cap, a fraction of (object radius + thinnest
        phalanx half-depth); see :data:`STEP_FRACTION`.
    """

    def __init__(self, design: HandDesign, object_radius: float, *, step_fraction: float = STEP_FRACTION) -> None:
        if not (np.isfinite(object_radius) and object_radius > 0):
            raise DesignError("object_radius", object_radius, "a positive radius in m")
        if not (np.isfinite(step_fraction) and 0 < step_fraction <= 1):
            raise DesignError("step_fraction", step_fraction, "a fraction in (0, 1]")
        if design.gravity:
            raise DesignError("gravity", True, "gravity off: the exact statics has no gravity term")
        if design.contact.friction != 0:
            raise DesignError("contact.friction", design.contact.friction, "0: the exact statics is frictionless")
        self.geometry = FingerGeometry.from_design(design)
        self.palm_points = PalmPoints.from_geometry(self.geometry)
        self.radius = float(object_radius)
        g = self.geometry
        self.max_step = step_fraction * (self.radius + float(g.half_depth.min()))
        n = g.n
        self._bound_rows = np.vstack([np.eye(n), -np.eye(n)])

    @property
    def n_rows(self) -> int:
        """Constraint rows: one per phalanx (sphere), one per palm point, two per joint (limits)."""
        return self.geometry.n + len(self.palm_points.offset) + 2 * self.geometry.n

    # -- pieces ----------------------------------------------------------
    def potential(self, q: np.ndarray, tension: float | np.ndarray) -> np.ndarray:
        """U(q) = sum 1/2 k (q - springref)^2 - T sum r q, J, for q (..., n)."""
        g = self.geometry
        return 0.5 * np.sum(g.stiffness * (q - g.springref) ** 2, axis=-1) - np.asarray(tension) * (q @ g.pulley_radii)

    def _evaluate(self, q: np.ndarray, centers: np.ndarray) -> _Evaluation:
        kin = kinematics(self.geometry, q)
        sphere = sphere_gaps(self.geometry, kin, centers, self.radius)
        pg, pgrad, phess = palm_gaps(self.geometry, self.palm_points, kin)
        return _Evaluation(
            q,
            sphere,
            np.concatenate([sphere.gap, pg], axis=1),
            np.concatenate([sphere.grad, pgrad], axis=1),
            np.concatenate([sphere.hess, phess], axis=1),
        )

    def _merit(self, ev: _Evaluation, tension: float, weight: np.ndarray) -> np.ndarray:
        return self.potential(ev.q, tension) + weight * np.sum(np.maximum(-ev.gap, 0.0), axis=1)

    def rest_overlap(self, centers: np.ndarray) -> np.ndarray:
        """(P,) bool: the sphere at ``centers`` (P, 3) overlaps the finger at rest or the palm plane."""
        g = self.geometry
        centers = np.atleast_2d(centers)
        below = centers[:, 2] - self.radius < -g.palm_height - REST_INTERSECTION_DEPTH
        rest = np.tile(g.rest, (len(centers), 1))
        sphere = sphere_gaps(g, kinematics(g, rest), centers, self.radius, hessian=False)
        return below | np.any(sphere.gap < -REST_INTERSECTION_DEPTH, axis=1)

    # -- one level -------------------------------------------------------
    def _newton_step(self, ev: _Evaluation, tension: float, multipliers: np.ndarray, active: np.ndarray):
        """The SQP step of each point.

        Returns (step (P, n), multipliers (P, m), active (P, m), feasible (P,),
        relative stationarity residual of the current pose (P,)).
        """
        g = self.geometry
        n = g.n
        P = len(ev.q)
        n_general = ev.gap.shape[1]
        n_sphere = ev.sphere.gap.shape[1]
        grazing = ((np.sum(ev.grad[:, :n_sphere] ** 2, axis=2) <= GRAZING_GRADIENT**2)
                   & (ev.gap[:, :n_sphere] >= -GRAZING_ROUNDOFF))
        if grazing.any():
            multipliers, active = multipliers.copy(), active.copy()
            multipliers[:, :n_sphere][grazing] = 0.0
            active[:, :n_sphere][grazing] = False
        grad_u = g.stiffness * (ev.q - g.springref) - tension * g.pulley_radii
        W = np.einsum("pm,pmkl->pkl", -multipliers[:, :n_general], ev.hess)
        W[:, np.arange(n), np.arange(n)] += g.stiffness
        A = np.concatenate([ev.grad, np.broadcast_to(self._bound_rows, (P, 2 * n, n))], axis=1)
        b = np.concatenate([-ev.gap, g.lower - ev.q, ev.q - g.upper], axis=1)
        if grazing.any():  # a grazing row reads 0 >= -1: always satisfied, never active
            A[:, :n_sphere][grazing] = 0.0
            b[:, :n_sphere][grazing] = -1.0
        # Penalise only the guessed rows that hold at the current pose already (a wrong guess then
        # costs one step that keeps such a contact, never a pull towards a distant one).
        reach = np.abs(b) / np.maximum(np.linalg.norm(A, axis=2), 1e-300)
        W, sigma = _convexify(W, A, active & (reach <= AUGMENT_WITHIN_RAD), 1e-6 * float(g.stiffness.min()))
        # The augmentation is the penalty sum 1/2 sigma_i (a_i . step - b_i)^2 of the guessed active
        # rows: zero, with zero gradient, wherever those rows hold with equality.
        grad_aug = grad_u - np.einsum("pm,pm,pmn->pn", sigma, b, A)
        step, qp_multipliers, qp_active, feasible = solve_qp_batch(W, grad_aug, A, b, active)
        # The multipliers of the unaugmented model: undo the penalty's share.
        shift = sigma * (np.einsum("pmn,pn->pm", A, step) - b)
        corrected = np.where(qp_active, np.maximum(qp_multipliers - shift, 0.0), 0.0)
        # Stationarity of the current pose with these multipliers, relative to the largest torque.
        residual = grad_u - np.einsum("pmn,pm->pn", A, corrected)
        scale = np.maximum(np.max(np.abs(tension * g.pulley_radii)), np.max(np.abs(grad_u + tension * g.pulley_radii), axis=1))
        relative = np.max(np.abs(residual), axis=1) / np.maximum(scale, 1e-300)
        return step, corrected, qp_active, feasible, relative

    def _solve_level(self, ev: _Evaluation, centers: np.ndarray, tension: float, multipliers, active):
        """Iterate the points of ``ev`` to equilibrium at ``tension``; updates the arrays in place.

        Returns (converged (P,) bool, iterations (P,) int).
        """
        g = self.geometry
        P = len(ev.q)
        n_general = ev.gap.shape[1]
        converged = np.zeros(P, dtype=bool)
        running = np.ones(P, dtype=bool)
        iterations = np.zeros(P, dtype=int)
        weight = np.ones(P)
        previous = np.full(P, np.inf)
        for _ in range(MAX_ITERATIONS):
            idx = np.flatnonzero(running)
            if len(idx) == 0:
                break
            iterations[idx] += 1
            sub = ev.take(idx)
            step, lam, act, feasible, residual = self._newton_step(sub, tension, multipliers[idx], active[idx])
            size = np.max(np.abs(step), axis=1)
            # Converged: a negligible step, or a small one that no longer shrinks (round-off floor),
            # at a pose that balances.
            small = (size <= STEP_TOLERANCE) | ((size <= NOISE_STEP) & (size > 0.1 * previous[idx]))
            done = feasible & small & (residual <= ACCEPT_RESIDUAL)
            # A tiny step that does not balance means a spoiled Hessian: restart it from the springs alone.
            spoiled = feasible & small & ~done
            lam[spoiled] = 0.0
            act[spoiled] = False
            multipliers[idx] = lam
            active[idx] = act
            previous[idx] = size
            converged[idx[done]] = True
            running[idx[~feasible | done]] = False
            moving = feasible & ~done
            idx, step, sub = idx[moving], step[moving], sub.take(np.flatnonzero(moving))
            if len(idx) == 0:
                continue
            # Continuation: cap the largest displacement of any point of the finger.
            displacement = np.abs(step) @ g.reach
            allowed = np.maximum(self.max_step, 0.9 * np.min(sub.sphere.gap, axis=1))
            alpha = np.minimum(1.0, allowed / displacement)
            weight[idx] = np.maximum(weight[idx], 2.0 * np.max(lam[moving][:, :n_general], axis=1) + 1.0)
            merit0 = self._merit(sub, tension, weight[idx])
            pending = np.arange(len(idx))
            for attempt in range(LINE_SEARCH_HALVINGS + 1):
                trial_q = np.clip(sub.q[pending] + alpha[pending, None] * step[pending], g.lower, g.upper)
                trial = self._evaluate(trial_q, centers[idx[pending]])
                small = alpha[pending] * np.max(np.abs(step[pending]), axis=1) < NEWTON_ZONE
                accept = small | (self._merit(trial, tension, weight[idx[pending]]) <= merit0[pending])
                if attempt == LINE_SEARCH_HALVINGS:
                    accept[:] = True
                ok = np.flatnonzero(accept)
                ev.put(idx[pending[ok]], trial.take(ok))
                pending = pending[~accept]
                if len(pending) == 0:
                    break
                alpha[pending] *= 0.5
        return converged, iterations

    # -- the ramp --------------------------------------------------------
    def solve_many(self, centers: np.ndarray, tensions: np.ndarray) -> StaticsResult:
        """Equilibria at each tension of the ramp for many centres, by continuation from rest.

        Parameters
        ----------
        centers : (P, 3) sphere centres in the finger frame, m
        tensions : (n_levels,) tendon tensions, N

        Returns
        -------
        StaticsResult whose arrays carry a leading (P,) axis.
        """
        centers = np.asarray(centers, dtype=float)
        tensions = np.asarray(tensions, dtype=float).reshape(-1)
        if centers.ndim != 2 or centers.shape[1] != 3 or not np.all(np.isfinite(centers)):
            raise DesignError("object_center", list(centers.shape), "finite (n, 3) centres in m")
        if tensions.size == 0 or not np.all(np.isfinite(tensions)) or np.any(tensions < 0):
            raise DesignError("tensions", tensions.tolist(), "one or more non-negative tensions in N")
        g = self.geometry
        n, levels, P = g.n, len(tensions), len(centers)
        out = dict(
            tension=np.tile(tensions, (P, 1)),
            q=np.tile(g.rest, (P, levels, 1)),
            force=np.zeros((P, levels, 3)),
            contact_normal_forces=np.zeros((P, levels, n)),
            contact_normals=np.zeros((P, levels, n, 3)),
            contact_points=np.zeros((P, levels, n, 3)),
            gaps=np.zeros((P, levels, n)),
            palm_forces=np.zeros((P, levels, n)),
            limit_torques=np.zeros((P, levels, n)),
            in_contact=np.zeros((P, levels), dtype=bool),
            converged=np.zeros((P, levels), dtype=bool),
            kkt_residual=np.zeros((P, levels)),
            iterations=np.zeros((P, levels), dtype=int),
        )
        infeasible = self.rest_overlap(centers) if P else np.zeros(0, dtype=bool)
        ok = np.flatnonzero(~infeasible)
        if len(ok):
            c = centers[ok]
            ev = self._evaluate(np.tile(g.rest, (len(ok), 1)), c)
            n_general = ev.gap.shape[1]
            multipliers = np.zeros((len(ok), self.n_rows))
            active = np.zeros((len(ok), self.n_rows), dtype=bool)
            for level, tension in enumerate(tensions):
                converged, iterations = self._solve_level(ev, c, float(tension), multipliers, active)
                contact = multipliers[:, :n]
                palm = multipliers[:, n:n_general]
                limit = multipliers[:, n_general : n_general + n] - multipliers[:, n_general + n :]
                grad_u = g.stiffness * (ev.q - g.springref) - tension * g.pulley_radii
                residual = grad_u - np.einsum("pmn,pm->pn", ev.grad, multipliers[:, :n_general]) - limit
                scale = np.maximum(
                    np.max(np.abs(tension * g.pulley_radii)), np.max(np.abs(g.stiffness * (ev.q - g.springref)), axis=1)
                )
                out["q"][ok, level] = ev.q
                out["contact_normal_forces"][ok, level] = contact
                out["force"][ok, level] = np.einsum("pj,pja->pa", contact, ev.sphere.normal)
                out["contact_normals"][ok, level] = ev.sphere.normal
                out["contact_points"][ok, level] = ev.sphere.point
                out["gaps"][ok, level] = ev.sphere.gap
                for i, j in enumerate(self.palm_points.phalanx):
                    out["palm_forces"][ok, level, j] += palm[:, i]
                out["limit_torques"][ok, level] = limit
                out["in_contact"][ok, level] = np.any(contact > CONTACT_FORCE_THRESHOLD, axis=1)
                out["converged"][ok, level] = converged
                out["kkt_residual"][ok, level] = np.max(np.abs(residual), axis=1) / np.maximum(scale, 1e-300)
                out["iterations"][ok, level] = iterations
        return StaticsResult(infeasible=infeasible, **out)

    def solve(self, center: np.ndarray, tensions: np.ndarray) -> StaticsResult:
        """Equilibria at each tension of the ramp, by continuation from the rest pose.

        Parameters
        ----------
        center : (3,) sphere centre in the finger frame, m
        tensions : (n_levels,) tendon tensions, N
        """
        center = np.asarray(center, dtype=float)
        if center.shape != (3,):
            raise DesignError("object_center", center.tolist(), "three coordinates in m")
        many = self.solve_many(center[None], tensions)
        fields = {f.name: getattr(many, f.name)[0] for f in dataclasses.fields(StaticsResult)}
        fields["infeasible"] = bool(fields["infeasible"])
        return StaticsResult(**fields)


def _convexify(W: np.ndarray, A: np.ndarray, active: np.ndarray, floor: float) -> tuple[np.ndarray, np.ndarray]:
    """Positive definite matrices that act like W (P, n, n) on the null space of the active rows.

    Adds ``sigma_i a_i a_i^T`` for each active row ``a_i`` of A (P, m, n)
    (which leaves an SQP step whose active set does not change untouched,
    and shifts its multipliers by ``sigma_i a_i . step``, undone by the
    caller). Such a sum is positive definite whenever W is positive definite
    on that null space and sigma is large enough (Finsler's lemma); sigma is
    raised for the points that need it. Where even that fails (a saddle),
    the eigenvalues are raised to ``floor``.

    Returns (W_aug (P, n, n), sigma (P, m)).
    """
    W = 0.5 * (W + np.swapaxes(W, 1, 2))
    scale = np.max(np.abs(W), axis=(1, 2))
    norms = np.sum(A * A, axis=2)
    # rows with (nearly) no gradient cannot be penalised: they are left out
    base = np.where(active & (norms > 1e-18), scale[:, None] / np.maximum(norms, 1e-18), 0.0)
    sigma = AUGMENTATION_FACTORS[0] * base
    out = W + np.einsum("pm,pmk,pml->pkl", sigma, A, A)
    values = np.linalg.eigvalsh(out)
    bad = values[:, 0] < floor
    for factor in AUGMENTATION_FACTORS[1:]:
        if not np.any(bad):
            break
        idx = np.flatnonzero(bad)
        sigma[idx] = factor * base[idx]
        out[idx] = W[idx] + np.einsum("pm,pmk,pml->pkl", sigma[idx], A[idx], A[idx])
        values[idx] = np.linalg.eigvalsh(out[idx])
        bad = values[:, 0] < floor
    if np.any(bad):
        idx = np.flatnonzero(bad)
        vals, vecs = np.linalg.eigh(out[idx])
        lifted = np.maximum(vals, np.maximum(floor, 1e-8 * np.abs(vals).max(axis=1, keepdims=True)))
        out[idx] = np.einsum("pkj,pj,plj->pkl", vecs, lifted, vecs)
    return out, sigma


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
    return FingerStatics(design, object_radius).solve_many(centers, tensions)
