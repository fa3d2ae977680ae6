"""The settle quantities of one batch call, compiled (numba): what the scheduler reads after each ``rollout``.

After each call of ``steps_per_call`` steps the scheduler (:mod:`handeval.field.scheduler`)
decides, per simulation, whether its level has settled. That reads a dozen
reductions of the call's recorded sensors, speeds and poses. In NumPy each is
a separate pass with its own temporaries and a few microseconds of dispatch,
about a third of the Python time between two calls of the whole-hand bench
(bench/hand_field.py); here one compiled pass per simulation computes them all.

Every quantity is a maximum, a comparison, or a sum taken in the order NumPy
takes it, so the values are NumPy's bit for bit (tests/field/test_compiled_kernels.py
compares them on recorded calls, NaN rows included). The joint travel it returns
goes to :meth:`LinkChains.travel_may_sweep`, the pass-through pre-test.

Compiled with ``cache=True`` on first use, like :mod:`handeval.field.statics_kernel`
(:func:`handeval.field.kernels.prepare_engine_kernels` compiles or loads it once in a
study's parent process).
"""

from __future__ import annotations

import numpy as np

from handeval.field.kernels import compiled_entry, compiled_helper
from handeval.field.link_chains import LinkChains
from handeval.field.sensors import FieldSensors


@compiled_helper
def _larger(a, b):
    """np.maximum(a, b) for two floats: NaN propagates, a tie keeps ``a``."""
    return a if (a >= b or a != a) else b


@compiled_entry
def _call_summary(sens, qvel, poses, before, low, high, window, columns):
    m, k = sens.shape[0], sens.shape[1]
    count, obj_found, obj_dist, palm_found, palm_dist, any_found, any_dist, force = (
        columns[0], columns[1], columns[2], columns[3], columns[4], columns[5], columns[6], columns[7],
    )
    untouched = np.empty(m, dtype=np.bool_)
    call_depth = np.empty(m)
    settled_depth = np.empty(m)
    interlock = np.empty(m)
    speed = np.empty(m)
    beyond = np.empty(m)
    drift = np.empty(m)
    size = np.empty(m)
    nq, nv = poses.shape[2], qvel.shape[2]
    travel = np.empty((m, nq))
    for i in range(m):
        free = True
        deepest_all = 0.0
        deepest_window = 0.0
        for j in range(k):
            row = sens[i, j]
            if row[count] != 0.0:
                free = False
            obj = -row[obj_dist] if row[obj_found] > 0.0 else 0.0
            palm = -row[palm_dist] if row[palm_found] > 0.0 else 0.0
            deepest = _larger(obj, palm)
            deepest_all = deepest if j == 0 else _larger(deepest_all, deepest)
            if j == k - window:
                deepest_window = deepest
            elif j > k - window:
                deepest_window = _larger(deepest_window, deepest)
        untouched[i] = free
        call_depth[i] = deepest_all
        settled_depth[i] = deepest_window
        last = sens[i, k - 1]
        interlock[i] = -last[any_dist] if last[any_found] > 0.0 else 0.0
        fastest = abs(qvel[i, k - window, 0])
        farthest = _larger(low[0] - poses[i, k - window, 0], poses[i, k - window, 0] - high[0])
        for j in range(k - window, k):
            for d in range(nv):
                fastest = _larger(fastest, abs(qvel[i, j, d]))
            for d in range(nq):
                farthest = _larger(farthest, _larger(low[d] - poses[i, j, d], poses[i, j, d] - high[d]))
        speed[i] = fastest
        beyond[i] = farthest
        first = sens[i, k - window]
        c0, c1, c2 = last[force] - first[force], last[force + 1] - first[force + 1], last[force + 2] - first[force + 2]
        drift[i] = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        f0, f1, f2 = last[force], last[force + 1], last[force + 2]
        size[i] = np.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
        # the joint travel over the call (LinkChains.may_sweep): the first step's, plus the later steps' in sequence
        for d in range(nq):
            later = 0.0
            for j in range(1, k):
                step = abs(poses[i, j, d] - poses[i, j - 1, d])
                later = step if j == 1 else later + step
            travel[i, d] = abs(poses[i, 0, d] - before[i, d]) + later if k > 1 else abs(poses[i, 0, d] - before[i, d])
    return untouched, call_depth, settled_depth, interlock, speed, beyond, drift, size, travel


class CallChecks:
    """The per-call settle quantities of one model's simulations (its sensor columns and link chains, fixed)."""

    def __init__(self, sensors: FieldSensors, chains: LinkChains, low: np.ndarray, high: np.ndarray, window: int):
        self.columns = np.array(
            [sensors.count, sensors.obj_found, sensors.obj_dist, sensors.palm_found, sensors.palm_dist,
             sensors.any_found, sensors.any_dist, sensors.force.start],
            dtype=np.int64,
        )
        self.chains = chains
        self.low, self.high = np.ascontiguousarray(low, dtype=float), np.ascontiguousarray(high, dtype=float)
        self.window = int(window)

    def summary(self, sens: np.ndarray, qvel: np.ndarray, poses: np.ndarray, before: np.ndarray) -> tuple:
        """The call's settle quantities of m simulations, each (m,).

        ``sens`` (m, k, nsensordata), ``qvel`` (m, k, nv) rad/s and ``poses``
        (m, k, nq) rad after each of the call's k steps; ``before`` (m, nq) the
        poses before it. Returns, in order: ``untouched`` bool (no object contact
        at any step), the deepest object or palm contact over the call and over the
        settle window (m, positive inside), the deepest contact of any two geoms at
        the last step (m), the largest joint speed over the window (rad/s), the
        farthest any joint stands beyond its range over the window (rad), the net
        force's change over the window and its size at the last step (N), and
        whether the call could have swept a link across the object's centre
        (:meth:`LinkChains.may_sweep`, bool).
        """
        untouched, call_depth, settled_depth, interlock, speed, beyond, drift, size, travel = _call_summary(
            np.ascontiguousarray(sens), np.ascontiguousarray(qvel), np.ascontiguousarray(poses),
            np.ascontiguousarray(before), self.low, self.high, self.window, self.columns,
        )
        return untouched, call_depth, settled_depth, interlock, speed, beyond, drift, size, self.chains.travel_may_sweep(travel)

