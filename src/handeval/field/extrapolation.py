"""Aitken extrapolation of the damped creep toward a level's equilibrium (SettleSettings.extrapolate)."""

from __future__ import annotations

import mujoco
import numpy as np
from mujoco import batch as mjbatch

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
    tail = poses[:, -4:]
    d = tail[:, 1:] - tail[:, :-1]  # the last three increments, (m, 3, nq)
    low, high = _RHO_RANGE
    tiny = 1e-30
    norms = (d * d).sum(axis=2)  # (m, 3)
    dots = (d[:, 1:] * d[:, :-1]).sum(axis=2)  # (m, 2): increment 1 with 0, 2 with 1
    n0, n1, n2 = norms[:, 0], norms[:, 1], norms[:, 2]
    rho1 = dots[:, 0] / np.maximum(n0, tiny)
    rho2 = dots[:, 1] / np.maximum(n1, tiny)
    cos = dots[:, 1] / np.sqrt(np.maximum(n1 * n2, tiny))
    ok = (
        (n1 > tiny) & (rho1 > low) & (rho1 < high) & (rho2 > low) & (rho2 < high)
        & (np.abs(rho1 - rho2) < _RHO_SPREAD) & (cos > _DIRECTION_COS)
    )
    if not ok.any():
        return
    rho = rho2[ok]
    jump = d[ok, 2] * (rho / (1.0 - rho))[:, None]
    final = sens[ok, -1]
    count = final[:, sensors.obj_found]  # the object contacts (the position-stage sensor's count)
    palm = final[:, sensors.palm_found] > 0
    jump *= np.minimum(1.0, _MAX_JUMP / np.maximum(np.abs(jump).max(axis=1), tiny))[:, None]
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
