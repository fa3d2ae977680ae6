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


def solve_qp(H: np.ndarray, g: np.ndarray, A: np.ndarray, b: np.ndarray, *, max_changes: int = 100) -> QPResult:
    """Minimise ``1/2 x^T H x + g^T x`` subject to ``A x >= b``.

    Parameters
    ----------
    H : (n, n) symmetric positive definite
    g : (n,)
    A : (m, n)
    b : (m,)
    max_changes : cap on active-set changes; on reaching it the current
        (nearly optimal) point is returned.
    """
    n = len(g)
    m = len(b)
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
