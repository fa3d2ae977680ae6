"""What the settling engine returns: the point statuses and :class:`SettleResult`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CONVERGED = 0
STEP_CAPPED = 1
NO_CONTACT = 2
INFEASIBLE_START = 3
PENETRATED = 4
STATUS_NAMES: dict[int, str] = {
    CONVERGED: "converged",
    STEP_CAPPED: "step-capped",
    NO_CONTACT: "no-contact",
    INFEASIBLE_START: "infeasible-start",
    PENETRATED: "penetrated",
}


@dataclass
class SettleResult:
    """What :func:`settle_levels` returns, per point (simulation) and level.

    Attributes
    ----------
    force : (n, n_levels, 3) float64
        Net contact force on the object, N, world frame of the model.
    moment : (n, n_levels, 3) float64
        Net contact moment on the object about its centre, N*m.
    contact_count : (n, n_levels) int32
        Object contacts at the end of the level.
    status : (n, n_levels) int8
        See :data:`STATUS_NAMES`.
    qpos : (n, n_levels, nq) float64
        The settled joint angles, rad.
    steps : (n, n_levels) int32
        Steps taken for each level, summed over the runs (first run and reruns).
    max_depth : (n, n_levels) float64
        Deepest object or palm contact seen during the level (positive = penetration), m.
    timestep : (n,) float64
        The time step of the run that produced the point's values, s.
    simulated_steps : int
        Steps the engine actually simulated, all points, runs and reruns
        together. ``steps`` counts each point's whole trajectory, including the
        free closing it shares with other points (:mod:`handeval.field.free_closing`),
        which is simulated once.
    """

    force: np.ndarray
    moment: np.ndarray
    contact_count: np.ndarray
    status: np.ndarray
    qpos: np.ndarray
    steps: np.ndarray
    max_depth: np.ndarray
    timestep: np.ndarray
    simulated_steps: int = 0

    @classmethod
    def empty(cls, n: int, n_levels: int, nq: int) -> "SettleResult":
        return cls(
            force=np.zeros((n, n_levels, 3)),
            moment=np.zeros((n, n_levels, 3)),
            contact_count=np.zeros((n, n_levels), np.int32),
            status=np.zeros((n, n_levels), np.int8),
            qpos=np.zeros((n, n_levels, nq)),
            steps=np.zeros((n, n_levels), np.int32),
            max_depth=np.zeros((n, n_levels)),
            timestep=np.zeros(n),
        )
