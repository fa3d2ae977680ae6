"""A small dense strictly convex QP solver (the dual active-set method of Goldfarb and Idnani).

Solves ``min 1/2 x^T H x + g^T x  subject to  A x >= b`` for a handful of
variables, exactly (to round-off) and in a finite number of active-set
changes, starting from the unconstrained minimum, so it needs no feasible
starting point. The working matrices are rebuilt at every change of the
active set, which is cheap at the sizes the statics solver uses (n <= ~6).
"""

from __future__ import annotations

import dataclasses

import numpy as np

# A constraint violated by less than this (in the units of its row, m or rad) counts as satisfied.
FEASIBILITY_TOL = 1e-14
# A direction whose squared H^-1-norm along a new constraint falls below this
# fraction of the constraint's own is treated as zero (the constraint depends on the active ones).
DEPENDENCE_TOL = 1e-12


@dataclasses.dataclass
class QPResult:
    """Solution of a small QP.

    Attributes
    ----------
    x : (n,) the minimiser
    multipliers : (m,) the Lagrange multipliers, >= 0, zero for inactive rows
    active : list of int, the rows in the final active set
    feasible : bool, False if the constraints are inconsistent
    """

    x: np.ndarray
    multipliers: np.ndarray
    active: list[int]
    feasible: bool


def solve_qp(
    H: np.ndarray,
    g: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    *,
    guess: "list[int] | None" = None,
    max_changes: int = 100,
) -> QPResult:
    """Minimise ``1/2 x^T H x + g^T x`` subject to ``A x >= b``.

    Parameters
    ----------
    H : (n, n) symmetric positive definite
    g : (n,)
    A : (m, n)
    b : (m,)
    guess : a guess of the active set (linearly independent rows), such as
        the previous solve's; if the equality-constrained QP on it satisfies
        every constraint with non-negative multipliers, that is the answer
        (one linear solve), otherwise the dual method starts from scratch.
    max_changes : cap on active-set changes; on reaching it the current
        (nearly optimal) point is returned.
    """
    m = len(b)
    if guess:
        solved = _solve_on_active_set(H, g, A, b, guess)
        if solved is not None:
            return solved
    L = np.linalg.cholesky(H)
    L_inv = np.linalg.inv(L)
    H_inv = L_inv.T @ L_inv
    x = -H_inv @ g
    active: list[int] = []
    u = np.zeros(0)
    multipliers = np.zeros(m)
    is_active = np.zeros(m, dtype=bool)
    changes = 0
    while changes < max_changes:
        slack = A @ x - b
        slack[is_active] = np.inf
        p = int(np.argmin(slack)) if m else -1
        if m == 0 or slack[p] >= -FEASIBILITY_TOL:
            break
        normal = A[p]
        u_plus = np.append(u, 0.0)
        added = False
        while changes < max_changes:
            changes += 1
            H_inv_n = H_inv @ normal
            if active:
                N = A[active]
                N_H_inv = N @ H_inv
                r = np.linalg.solve(N_H_inv @ N.T, N_H_inv @ normal)
                z = H_inv_n - N_H_inv.T @ r
            else:
                r = np.zeros(0)
                z = H_inv_n
            # partial step: the first active multiplier to reach zero
            t1, k = np.inf, -1
            for i in range(len(active)):
                if r[i] > 0.0:
                    ratio = u_plus[i] / r[i]
                    if ratio < t1:
                        t1, k = ratio, i
            zn = float(z @ normal)
            if zn > DEPENDENCE_TOL * float(normal @ H_inv_n):
                t2 = -(float(normal @ x) - b[p]) / zn
            else:
                t2 = np.inf
            t = min(t1, t2)
            if not np.isfinite(t):
                return QPResult(x, multipliers, active, False)
            if np.isfinite(t2):
                x = x + t * z
            u_plus[:-1] -= t * r
            u_plus[-1] += t
            if t == t2:
                active.append(p)
                is_active[p] = True
                u = u_plus
                added = True
                break
            is_active[active[k]] = False
            del active[k]
            u_plus = np.delete(u_plus, k)
        if not added:
            u = u_plus[:-1]
    multipliers[:] = 0.0
    if active:
        multipliers[active] = np.maximum(u, 0.0)
    return QPResult(x, multipliers, active, True)


def _solve_on_active_set(H: np.ndarray, g: np.ndarray, A: np.ndarray, b: np.ndarray, active: "list[int]"):
    """The QP's solution if ``active`` is its optimal active set, else None."""
    n, k = len(g), len(active)
    N = A[active]
    kkt = np.zeros((n + k, n + k))
    kkt[:n, :n] = H
    kkt[:n, n:] = -N.T
    kkt[n:, :n] = N
    try:
        solution = np.linalg.solve(kkt, np.concatenate([-g, b[active]]))
    except np.linalg.LinAlgError:
        return None
    x, u = solution[:n], solution[n:]
    if np.any(u < 0.0) or np.any(A @ x - b < -FEASIBILITY_TOL):
        return None
    multipliers = np.zeros(len(b))
    multipliers[active] = u
    return QPResult(x, multipliers, list(active), True)


def solve_qp_batch(
    H: np.ndarray, g: np.ndarray, A: np.ndarray, b: np.ndarray, guess: np.ndarray, *, updates: int = 6
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`solve_qp` for P problems of the same size at once.

    Each problem is first solved on its guessed active set, all together in
    one batched linear solve (inactive rows get the equation ``u_i = 0``).
    A wrong guess is corrected a few times (the most violated row joins,
    rows with negative multipliers leave); the
    problems still unsolved are then solved one by one with the dual method.

    Parameters
    ----------
    H : (P, n, n) symmetric positive definite
    g : (P, n)
    A : (P, m, n)
    b : (P, m)
    guess : (P, m) bool, guessed active rows
    updates : number of active-set corrections tried in the batch

    Returns
    -------
    x : (P, n)
    multipliers : (P, m), >= 0
    active : (P, m) bool
    feasible : (P,) bool
    """
    P, n = g.shape
    m = b.shape[1]
    x = np.zeros((P, n))
    u = np.zeros((P, m))
    active = guess.copy()
    good = np.zeros(P, dtype=bool)
    todo = np.arange(P)
    for _ in range(updates + 1):
        if len(todo) == 0:
            break
        sx, su, ok, new_active = _solve_on_active_sets(H[todo], g[todo], A[todo], b[todo], active[todo])
        x[todo], u[todo] = sx, su
        good[todo] = ok
        active[todo] = np.where(ok[:, None], active[todo], new_active)
        todo = todo[~ok]
    feasible = np.ones(P, dtype=bool)
    for p in todo:
        result = solve_qp(H[p], g[p], A[p], b[p])
        x[p] = result.x
        u[p] = result.multipliers
        active[p] = False
        active[p, result.active] = True
        feasible[p] = result.feasible
    return x, u, active, feasible


def _solve_on_active_sets(H, g, A, b, active):
    """Batched equality-constrained solves; returns (x, u, solved (P,), corrected active sets)."""
    P, n = g.shape
    m = b.shape[1]
    mask = active.astype(float)
    kkt = np.zeros((P, n + m, n + m))
    kkt[:, :n, :n] = H
    kkt[:, :n, n:] = -np.swapaxes(A, 1, 2) * mask[:, None, :]
    kkt[:, n:, :n] = A * mask[:, :, None]
    kkt[:, n + np.arange(m), n + np.arange(m)] = 1.0 - mask
    rhs = np.concatenate([-g, b * mask], axis=1)
    try:
        solution = np.linalg.solve(kkt, rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        # Some guess holds dependent rows: solve one by one so that only those problems fail.
        solution = np.full((P, n + m), np.nan)
        for p in range(P):
            try:
                solution[p] = np.linalg.solve(kkt[p], rhs[p])
            except np.linalg.LinAlgError:
                pass
    x, u = solution[:, :n], solution[:, n:] * mask
    slack = np.einsum("pmn,pn->pm", A, x) - b
    slack = np.where(active, np.inf, slack)
    worst = np.argmin(slack, axis=1)
    violated = slack[np.arange(P), worst] < -FEASIBILITY_TOL
    negative = active & (u < 0.0)
    finite = np.all(np.isfinite(solution), axis=1)
    solved = finite & ~violated & ~np.any(negative, axis=1)
    corrected = np.where(finite[:, None], active & ~negative, active)
    for p in np.flatnonzero(violated & finite):
        # Join only if independent of the rows that stay (the dual method handles the rest).
        rows = A[p][corrected[p]]
        new = A[p, worst[p]]
        if len(rows):
            coefficients = np.linalg.lstsq(rows.T, new, rcond=None)[0]
            if np.linalg.norm(new - rows.T @ coefficients) <= DEPENDENCE_TOL**0.5 * np.linalg.norm(new):
                continue
        corrected[p, worst[p]] = True
    return x, np.maximum(u, 0.0), solved, corrected
