"""Which elements reach the goal: linear time (fast path) and the paper's Eq. (1) (oracle).

Each element has at most one successor, so the successor graph is a forest of
in-trees (plus cycles); a breadth-first search from the goal over the reversed
edges finds every element whose successor path reaches the goal in O(m).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order


def reaches_goal(successor: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Elements whose successor path reaches a goal element (goal elements included).

    Parameters
    ----------
    successor : (m,) int
        Next element, -1 for none.
    goal : (m,) bool

    Returns
    -------
    (m,) bool
    """
    m = len(successor)
    goal_idx = np.flatnonzero(goal)
    if len(goal_idx) == 0:
        return np.zeros(m, dtype=bool)
    src = np.flatnonzero(successor >= 0)
    # Reversed edges successor[i] -> i, plus a super-source m -> every goal element.
    rows = np.concatenate([successor[src], np.full(len(goal_idx), m)])
    cols = np.concatenate([src, goal_idx])
    graph = sp.csr_matrix(
        (np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(m + 1, m + 1)
    )
    order = breadth_first_order(graph, m, directed=True, return_predecessors=False)
    out = np.zeros(m + 1, dtype=bool)
    out[order] = True
    return out[:m]


def adjacency(successor: np.ndarray) -> sp.csr_matrix:
    """The paper's matrix A: a_ij = 1 when element i points to element j. (m, m) sparse bool."""
    m = len(successor)
    src = np.flatnonzero(successor >= 0)
    return sp.csr_matrix((np.ones(len(src), dtype=bool), (src, successor[src])), shape=(m, m))


def closure_eq1(a: sp.spmatrix | np.ndarray, *, max_iter: int | None = None) -> tuple[sp.csr_matrix, int]:
    """The paper's literal transitive closure: B0 = A, B(k+1) = A B(k) + A, until no new entries.

    Parameters
    ----------
    a : (m, m) bool, sparse or dense
    max_iter : int, optional
        Safety cap (default m + 1, more than any path needs).

    Returns
    -------
    b : (m, m) sparse bool
        b_ij true when a path of length >= 1 leads from i to j.
    iterations : int
    """
    if isinstance(a, np.ndarray):
        dense = True
        a_mat = a.astype(bool)
    else:
        dense = False
        a_mat = sp.csr_matrix(a, dtype=bool)
    m = a_mat.shape[0]
    cap = m + 1 if max_iter is None else max_iter
    b = a_mat.copy()
    for it in range(1, cap + 1):
        if dense:
            nxt = (a_mat.astype(np.int64) @ b.astype(np.int64) + a_mat) > 0
            done = np.array_equal(nxt, b)
        else:
            nxt = ((a_mat @ b) + a_mat).astype(bool)
            done = (nxt != b).nnz == 0
        b = nxt
        if done:
            return (sp.csr_matrix(b) if dense else b), it
    raise RuntimeError(f"Eq. (1) closure did not converge in {cap} iterations")


def reaches_goal_eq1(successor: np.ndarray, goal: np.ndarray, *, dense: bool = False) -> np.ndarray:
    """Test oracle: reachability from the literal Eq. (1) closure.

    An element reaches the goal when it is a goal element or ``B[i, j]`` is
    true for some goal element j. O(m^2) or worse: small meshes only.
    """
    a = adjacency(successor)
    b, _ = closure_eq1(a.toarray() if dense else a)
    goal = np.asarray(goal, dtype=bool)
    via = np.asarray(b[:, np.flatnonzero(goal)].sum(axis=1)).ravel() > 0
    return goal | via
