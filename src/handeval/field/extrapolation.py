"""Aitken extrapolation of the damped creep toward a level's equilibrium (SettleSettings.extrapolate)."""

from __future__ import annotations

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from handeval.field.kernels import compiled_entry, compiled_helper
from handeval.field.link_chains import LinkChains
from handeval.field.sensors import FieldSensors, deepest_contact

# Extrapolation (SettleSettings.extrapolate): measured on the benchmark and accuracy grids
# (docs/field-format.md, Speed). A jump is tried only when the last three increments of a
# simulation's pose decay geometrically with one consistent ratio along one direction.
_RHO_RANGE = (0.5, 0.995)  # accepted decay ratio per step (0.995 lets the reruns at 1/4 of the step jump too)
_RHO_SPREAD = 0.02  # largest difference between the two ratio estimates
_DIRECTION_COS = 0.999  # smallest cosine between the last two increments
_MAX_JUMP = 0.05  # largest jump of any joint, rad (0.3 let 1 % of the levels slide off the statics branch)
_DEPTH_RTOL, _DEPTH_ATOL = 0.2, 1e-7  # the deepest contact may change by this much at a jump (-, m)
_BACKTRACK = (1.0, 0.5, 0.25)  # fractions of the extrapolated jump tried in turn


def extrapolate(
    batch: mjbatch.Batch,
    sensors: "FieldSensors",
    chains: "LinkChains",
    ids: np.ndarray,
    poses: np.ndarray,
    sens: np.ndarray,
    centres: np.ndarray,
    tried: list | None = None,
    bound: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> None:
    """Jump geometric relaxations toward their extrapolated rest pose (Aitken's delta-squared).

    With the settle damping the mechanism creeps toward its equilibrium, the
    pose increments shrinking by a nearly constant ratio rho per step; the rest
    of the way is the last increment times rho / (1 - rho). Each simulation
    whose last three increments show one consistent ratio and direction has its
    pose moved by that amount (capped at :data:`_MAX_JUMP` per joint) and its
    speeds zeroed, provided the jump keeps the same object and palm contacts,
    changes the deepest contact by at most :data:`_DEPTH_RTOL` of itself (plus
    :data:`_DEPTH_ATOL`), and sweeps no link across the object's centre
    (checked where a jump could move a link point by the object's radius);
    otherwise half, then a quarter of the jump is tried, or none. The settle
    criterion is then checked on the steps that follow, so a settled level is
    still a MuJoCo equilibrium. Each simulation's jumps depend on its own
    trajectory only (determinism).

    ``ids`` (m,) the unsettled simulations; ``poses`` (m, k, nq) their poses
    after each of the call's last k >= 4 steps; ``sens`` (m, j, nsensordata) their
    sensors over its last j >= 1 steps (only the last are read);
    ``centres`` (m, 3) the object centres, m. ``tried``: if a list, each
    pose tried for the first simulation is appended to it (the free closing's trace).
    ``bound``: the batch's ``qpos``, ``qvel`` and ``sensordata`` as bound by the caller
    (bound here if None).
    """
    if len(ids) == 0 or poses.shape[1] < 4:
        return
    ok, jump = _prescreen(np.ascontiguousarray(poses[:, -4:]))
    if not ok.any():
        return
    final = sens[ok, -1]
    count = final[:, sensors.obj_found]  # the object contacts (the position-stage sensor's count)
    palm = final[:, sensors.palm_found] > 0
    rows, last, centres = ids[ok], poses[ok, -1], centres[ok]
    depth = deepest_contact(final, sensors)
    allowed = _DEPTH_RTOL * np.abs(depth) + _DEPTH_ATOL  # the deepest contact's largest change, m
    qpos, qvel, sensordata = bound if bound is not None else (batch.bind(n) for n in ("qpos", "qvel", "sensordata"))
    for fraction in _BACKTRACK:
        target = last + fraction * jump
        if tried is not None and len(rows) and rows[0] == 0:
            tried.append(target[0].copy())
        qpos[rows] = target
        batch.forward(ids=rows, stage=mujoco.mjtStage.mjSTAGE_POS)  # the guard reads position-stage sensors only
        after = sensordata[rows]
        good = (after[:, sensors.obj_found] == count) & ((after[:, sensors.palm_found] > 0) == palm)
        good &= np.abs(deepest_contact(after, sensors) - depth) <= allowed
        check = chains.may_cross(target - last)
        if check.any():
            good[check] &= ~chains.crossed(centres[check], last[check], target[check][:, None, :])
        qvel[rows[good]] = 0.0
        bad = ~good
        if not bad.any():
            return
        qpos[rows[bad]] = last[bad]
        rows, last, jump, centres = rows[bad], last[bad], jump[bad], centres[bad]
        count, palm, depth, allowed = count[bad], palm[bad], depth[bad], allowed[bad]


@compiled_helper
def _numpy_sum(values, n):
    """The sum of values[:n] as ``np.sum`` adds a contiguous row: pairwise, in blocks of eight (NumPy's pairwise_sum)."""
    if n < 8:
        total = 0.0
        for i in range(n):
            total += values[i]
        return total
    if n <= 128:
        r0, r1, r2, r3 = values[0], values[1], values[2], values[3]
        r4, r5, r6, r7 = values[4], values[5], values[6], values[7]
        i = 8
        while i < n - n % 8:
            r0 += values[i]
            r1 += values[i + 1]
            r2 += values[i + 2]
            r3 += values[i + 3]
            r4 += values[i + 4]
            r5 += values[i + 5]
            r6 += values[i + 6]
            r7 += values[i + 7]
            i += 8
        total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
        while i < n:
            total += values[i]
            i += 1
        return total
    half = n // 2
    half -= half % 8
    return _numpy_sum(values, half) + _numpy_sum(values[half:], n - half)


@compiled_helper
def _row_dot(d, a, b, product):
    """(d[a] * d[b]).sum() as NumPy takes it: the products, then their pairwise sum; ``product`` is scratch (nq,)."""
    for q in range(d.shape[1]):
        product[q] = d[a, q] * d[b, q]
    return _numpy_sum(product, d.shape[1])


@compiled_entry
def _prescreen(tail):
    """Which simulations creep geometrically, and their capped jumps: ``tail`` (m, 4, nq) the last four poses.

    Returns (m,) bool and (k, nq) the jumps of the k accepted rows, in order
    (each row's last increment times rho / (1 - rho), scaled down to
    :data:`_MAX_JUMP` on its largest joint), the values NumPy's array expressions
    give bit for bit.
    """
    m, nq = tail.shape[0], tail.shape[2]
    low, high = _RHO_RANGE
    tiny = 1e-30
    ok = np.zeros(m, dtype=np.bool_)
    ratio = np.zeros(m)
    d = np.empty((3, nq))
    product = np.empty(nq)
    for i in range(m):
        for a in range(3):
            for q in range(nq):
                d[a, q] = tail[i, a + 1, q] - tail[i, a, q]
        n0, n1, n2 = _row_dot(d, 0, 0, product), _row_dot(d, 1, 1, product), _row_dot(d, 2, 2, product)
        dot0, dot1 = _row_dot(d, 1, 0, product), _row_dot(d, 2, 1, product)
        rho1 = dot0 / (n0 if (n0 >= tiny or n0 != n0) else tiny)
        rho2 = dot1 / (n1 if (n1 >= tiny or n1 != n1) else tiny)
        both = n1 * n2
        cos = dot1 / np.sqrt(both if (both >= tiny or both != both) else tiny)
        ok[i] = (
            n1 > tiny and rho1 > low and rho1 < high and rho2 > low and rho2 < high
            and abs(rho1 - rho2) < _RHO_SPREAD and cos > _DIRECTION_COS
        )
        ratio[i] = rho2
    jumps = np.empty((ok.sum(), nq))
    row = 0
    for i in range(m):
        if not ok[i]:
            continue
        rho = ratio[i]
        factor = rho / (1.0 - rho)
        largest = 0.0
        for q in range(nq):
            jumps[row, q] = (tail[i, 3, q] - tail[i, 2, q]) * factor
            size = abs(jumps[row, q])
            largest = size if (q == 0 or size >= largest or size != size) else largest
        largest = largest if (largest >= tiny or largest != largest) else tiny
        scale = _MAX_JUMP / largest
        scale = scale if (scale <= 1.0 or scale != scale) else 1.0
        for q in range(nq):
            jumps[row, q] *= scale
        row += 1
    return ok, jumps
