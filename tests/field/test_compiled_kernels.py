"""The settle engine's compiled kernels give NumPy's numbers: the per-call checks, the extrapolation's pre-test,
the limit-cycle test, the pass-through test and the whole hand's capsule test.

Each kernel replaced NumPy array expressions (handeval.field.kernels). The references here are those
expressions, written out again, run on what the engine feeds the kernels: MuJoCo rollouts of the paper hand's
model closing on the object (and, for the tests that need them, geometric creeps, repeating states, random
segments and sweeping links). Maxima, comparisons and sums taken in NumPy's order must agree bit for bit; the two
tests whose NumPy reference goes through BLAS or NumPy's own sine (the pass-through test and its motion bound)
must give the same decisions.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from mujoco import batch as mjbatch

from handeval import load_design, with_layout
from handeval.field import FIELD_ENGINE, build_field_model
from handeval.field.call_checks import CallChecks
from handeval.field.capsule_distance import capsules_within
from handeval.field.cycles import CYCLE_QPOS_TOL, CYCLE_QVEL_TOL, MIN_CALLS, CycleWatch
from handeval.field.extrapolation import _DIRECTION_COS, _MAX_JUMP, _RHO_RANGE, _RHO_SPREAD, _prescreen
from handeval.field.link_chains import LinkChains
from handeval.field.scheduler import joint_ranges
from handeval.field.sensors import FieldSensors

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
STEPS, WINDOW = 10, 5


@pytest.fixture(scope="module")
def hand():
    """The paper hand's field model (theta 120 deg, s 70 mm, 40 mm sphere) and three calls of 10 steps from rest.

    Objects on the palm, between the fingers and far out, the fingers pulled with the full tension: each call's
    recorded (sensordata, qvel, qpos) and the poses before it.
    """
    design = with_layout(load_design(EXAMPLES / "paper_hand.toml"), math.radians(120), 0.07)
    model = build_field_model(design, object_radius=0.04, engine=FIELD_ENGINE)
    rng = np.random.default_rng(3)
    centres = np.column_stack([rng.uniform(-0.09, 0.09, 48), rng.uniform(-0.09, 0.09, 48), rng.uniform(0.045, 0.15, 48)])
    batch = mjbatch.Batch(model, nsim=len(centres), nthread=1)
    batch.bind("mocap_pos")[:, int(model.body_mocapid[model.body("object").id])] = centres
    batch.bind("ctrl")[:] = design.actuator.force
    qpos = batch.bind("qpos")
    calls = []
    for _ in range(3):
        before = qpos.copy()
        out = batch.rollout(STEPS, record=("sensordata", "qvel", "qpos"))
        calls.append((out["sensordata"].copy(), out["qvel"].copy(), out["qpos"].copy(), before))
    return model, centres, calls


def _numpy_summary(sens, qvel, poses, before, sensors, chains, low, high, w):
    """The scheduler's per-call quantities as NumPy computed them before the kernel."""
    def deepest(rows):
        obj = np.where(rows[..., sensors.obj_found] > 0, -rows[..., sensors.obj_dist], 0.0)
        palm = np.where(rows[..., sensors.palm_found] > 0, -rows[..., sensors.palm_dist], 0.0)
        return np.maximum(obj, palm)

    untouched = (sens[:, :, sensors.count] == 0).all(axis=1)
    depth = deepest(sens)
    speed = np.abs(qvel[:, -w:]).max(axis=(1, 2))
    window_poses = poses[:, -w:]
    beyond = np.maximum(low - window_poses, window_poses - high).max(axis=(1, 2))
    interlock = np.where(sens[:, -1, sensors.any_found] > 0, -sens[:, -1, sensors.any_dist], 0.0)
    window_force = sens[:, -w:, sensors.force]
    change, last = window_force[:, -1] - window_force[:, 0], window_force[:, -1]
    drift = np.sqrt(change[:, 0] ** 2 + change[:, 1] ** 2 + change[:, 2] ** 2)
    size = np.sqrt(last[:, 0] ** 2 + last[:, 1] ** 2 + last[:, 2] ** 2)
    travel = np.abs(poses[:, 0] - before) + np.abs(poses[:, 1:] - poses[:, :-1]).sum(axis=1)
    moves = np.zeros(len(travel))
    for (_, _, adr, _, _), tails in zip(chains.fingers, chains.tails):
        moves = np.maximum(moves, travel[:, adr] @ tails)
    sweeping = moves >= 0.5 * chains.radius
    return untouched, depth.max(axis=1), depth[:, -w:].max(axis=1), interlock, speed, beyond, drift, size, sweeping


def test_per_call_checks_are_numpys_bit_for_bit(hand):
    model, _, calls = hand
    sensors, chains = FieldSensors(model), LinkChains(model)
    low, high = joint_ranges(model)
    checks = CallChecks(sensors, chains, low, high, WINDOW)
    touched = 0
    for sens, qvel, poses, before in calls:
        sens, qvel, poses = sens.copy(), qvel.copy(), poses.copy()
        sens[0, 3, sensors.obj_dist] = np.nan  # an unstable simulation's row: NaN stays NaN, as in NumPy
        sens[0, 3, sensors.obj_found] = 1.0
        qvel[1, -1, 0], poses[2, -2, 1] = np.nan, np.nan
        got = checks.summary(sens, qvel, poses, before)
        want = _numpy_summary(sens, qvel, poses, before, sensors, chains, low, high, WINDOW)
        for name, a, b in zip(("untouched", "call depth", "window depth", "interlock", "speed", "beyond", "drift",
                               "size", "sweeping"), got, want):
            assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True), name
        touched += int((~got[0]).sum())
    assert touched > 0  # some objects were touched: the contact columns were read with contacts in them
    assert np.isnan(got[1][0]) and np.isnan(got[4][1]) and np.isnan(got[5][2])


def _numpy_prescreen(tail):
    """The extrapolation's pre-test as NumPy computed it: (m,) accepted and the accepted rows' capped jumps."""
    d = tail[:, 1:] - tail[:, :-1]
    low, high = _RHO_RANGE
    tiny = 1e-30
    norms = (d * d).sum(axis=2)
    dots = (d[:, 1:] * d[:, :-1]).sum(axis=2)
    n0, n1, n2 = norms[:, 0], norms[:, 1], norms[:, 2]
    rho1 = dots[:, 0] / np.maximum(n0, tiny)
    rho2 = dots[:, 1] / np.maximum(n1, tiny)
    cos = dots[:, 1] / np.sqrt(np.maximum(n1 * n2, tiny))
    ok = ((n1 > tiny) & (rho1 > low) & (rho1 < high) & (rho2 > low) & (rho2 < high)
          & (np.abs(rho1 - rho2) < _RHO_SPREAD) & (cos > _DIRECTION_COS))
    rho = rho2[ok]
    jump = d[ok, 2] * (rho / (1.0 - rho))[:, None]
    jump *= np.minimum(1.0, _MAX_JUMP / np.maximum(np.abs(jump).max(axis=1), tiny))[:, None]
    return ok, jump


@pytest.mark.parametrize("nq", [3, 9, 17, 150])  # NumPy's pairwise sum: one run (< 8), blocks of 8, halves (> 128)
def test_extrapolation_pretest_is_numpys_bit_for_bit(hand, nq):
    rng = np.random.default_rng(nq)
    m = 400
    rho = rng.uniform(0.3, 1.0, m)  # decay ratios inside and outside the accepted range
    direction = rng.normal(size=(m, nq)) * 10.0 ** rng.integers(-6, 0, (m, 1))
    steps = np.arange(4)[None, :, None]
    noise = rng.normal(size=(m, 4, nq)) * np.where(rng.random((m, 1, 1)) < 0.2, 1e-4, 1e-12)
    tail = rng.normal(size=(m, 1, nq)) + direction[:, None, :] * (rho[:, None, None] ** steps) + noise
    tail[5, 2, 0] = np.nan
    ok, jump = _prescreen(np.ascontiguousarray(tail))
    want_ok, want_jump = _numpy_prescreen(tail)
    assert np.array_equal(ok, want_ok)
    assert np.array_equal(jump, want_jump)
    assert 50 < ok.sum() < m - 50  # both outcomes are exercised
    if nq == 9:  # and the hand's own poses (nq 9), whatever the pre-test makes of them
        _, _, calls = hand
        poses = np.ascontiguousarray(calls[-1][2][:, -4:])
        got, want = _prescreen(poses), _numpy_prescreen(poses)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])


def _numpy_repeats(watch, ids, key, nq):
    """CycleWatch.repeats as NumPy computed it."""
    long = np.flatnonzero(watch.recorded[ids] >= MIN_CALLS)
    slots = ids[long]
    diff = np.abs(watch.key[slots] - key[long, None, :])
    close = (diff[:, :, :nq] <= CYCLE_QPOS_TOL).all(axis=2) & (diff[:, :, nq:] <= CYCLE_QVEL_TOL).all(axis=2)
    now = watch.recorded[slots]
    lag = (now[:, None] - np.arange(watch.calls)[None, :]) % watch.calls
    lag = np.where(lag == 0, watch.calls, lag)
    close &= lag <= np.minimum(now, watch.calls)[:, None]
    found = np.flatnonzero(close.any(axis=1))
    return long[found], np.where(close[found], lag[found], watch.calls + 1).min(axis=1)


def test_limit_cycle_test_is_numpys():
    rng = np.random.default_rng(11)
    nslot, nq, nv, calls = 64, 9, 9, 32
    watch = CycleWatch(nslot, nq + nv, 4, calls)
    period = rng.integers(1, 13, nslot)
    orbit = rng.normal(size=(nslot, 12, nq + nv))
    ids = np.arange(nslot)
    for call in range(45):  # states on a cycle of each slot's period, some slots a little off it
        key = orbit[ids, call % period]
        key = key + np.where(ids[:, None] % 5 == 0, 1e-8, 0.0) * rng.normal(size=key.shape)
        if call > 2:
            rows, lags = watch.repeats(ids, key, nq)
            want_rows, want_lags = _numpy_repeats(watch, ids, key, nq)
            assert np.array_equal(rows, want_rows) and np.array_equal(lags, want_lags), call
        watch.record(ids, key, np.zeros((nslot, 4)))
        watch.reset(ids[(ids % 7 == 0) & (call == 20)])  # some slots' levels begin again
    rows, lags = watch.repeats(ids, orbit[ids, 45 % period], nq)
    exact = ids % 5 != 0
    assert set(rows.tolist()) == set(ids[exact & (watch.recorded[ids] >= MIN_CALLS)].tolist())
    assert np.array_equal(lags, period[rows])  # the most recent repeat is one period back


def _numpy_segment_distance(p0, d1, q0, d2):
    r = p0 - q0
    a = np.maximum((d1 * d1).sum(-1), 1e-300)
    e = np.maximum((d2 * d2).sum(-1), 1e-300)
    b = (d1 * d2).sum(-1)
    c = (d1 * r).sum(-1)
    f = (d2 * r).sum(-1)
    denom = a * e - b * b
    parallel = denom <= 1e-12 * a * e
    s = np.where(parallel, 0.0, np.clip((b * f - c * e) / np.where(parallel, 1.0, denom), 0.0, 1.0))
    t = (b * s + f) / e
    low, high = t < 0.0, t > 1.0
    t = np.clip(t, 0.0, 1.0)
    s = np.where(low, np.clip(-c / a, 0.0, 1.0), np.where(high, np.clip((b - c) / a, 0.0, 1.0), s))
    gap = r + s[..., None] * d1 - t[..., None] * d2
    return np.sqrt((gap * gap).sum(-1))


def test_capsule_test_is_numpys():
    rng = np.random.default_rng(5)
    poses, g = 300, 3
    start_a, start_b = rng.uniform(-0.1, 0.1, (poses, g, 3)), rng.uniform(-0.1, 0.1, (poses, g, 3))
    direction_a, direction_b = rng.normal(scale=0.03, size=(poses, g, 3)), rng.normal(scale=0.03, size=(poses, g, 3))
    direction_b[::7, 1] = direction_a[::7, 1] * 2.0  # parallel segments
    direction_a[::11, 2] = 0.0  # a point
    rows_a, rows_b = rng.integers(0, poses, 4000), rng.integers(0, poses, 4000)
    dist = _numpy_segment_distance(start_a[rows_a][:, :, None], direction_a[rows_a][:, :, None],
                                   start_b[rows_b][:, None, :], direction_b[rows_b][:, None, :])
    for reach in (0.005, 0.02, 0.06):
        radii = np.array([0.5, 1.0, 1.5]) * reach
        within = radii[:, None] + radii[None, :]
        got = capsules_within(start_a, direction_a, start_b, direction_b, rows_a, rows_b, within)
        assert np.array_equal(got, (dist < within[None]).any(axis=(1, 2)))
        assert 0 < got.sum() < len(got)
    # a reach just above and just below the distances found decides each pair as the distance does, bit for bit
    nearest = dist.min(axis=(1, 2))
    row = int(np.argmin(np.abs(nearest - 0.03)))
    pair = np.unravel_index(np.argmin(dist[row]), dist[row].shape)
    for scale, expected in ((1.0, False), (np.nextafter(1.0, 2.0), True)):
        within = np.full((g, g), -1.0)
        within[pair] = dist[row][pair] * scale
        got = capsules_within(start_a, direction_a, start_b, direction_b, rows_a[row : row + 1], rows_b[row : row + 1], within)
        assert got[0] == expected


def _numpy_crossed(chains, centres, before, poses):
    """LinkChains.crossed as NumPy computed it."""
    out = np.zeros(len(centres), dtype=bool)
    for rotation, origin, adr, lengths, near in chains.fingers:
        local = (centres - origin) @ rotation
        reach = lengths.sum() * (1 + 1e-9)
        close = (np.abs(local[:, 1]) < near) & (local[:, 0] ** 2 + local[:, 2] ** 2 <= reach * reach)
        if not close.any():
            continue
        rows = np.flatnonzero(close)
        q = np.concatenate([before[rows][:, None, adr], poses[rows][:, :, adr]], axis=1)
        theta = np.cumsum(q, axis=2)
        dx, dz = np.sin(theta), np.cos(theta)
        sx, sz = dx * lengths, dz * lengths
        rx = local[rows, 0, None, None] - (np.cumsum(sx, axis=2) - sx)
        rz = local[rows, 2, None, None] - (np.cumsum(sz, axis=2) - sz)
        side = dx * rz - dz * rx
        along = (dx * rx + dz * rz) / lengths
        inside = (along >= 0.0) & (along <= 1.0)
        flip = (np.sign(side[:, 1:]) * np.sign(side[:, :-1]) < 0) & inside[:, 1:] & inside[:, :-1]
        out[rows] |= flip.any(axis=(1, 2))
    return out


def test_pass_through_test_decides_as_numpy(hand):
    model, centres, calls = hand
    chains = LinkChains(model)
    low, high = joint_ranges(model)
    rng = np.random.default_rng(9)
    n = 3000
    finite = np.isfinite(low)
    start = rng.uniform(np.where(finite, low, -1.0), np.where(finite, high, 1.0), (n, model.nq))
    poses = start[:, None, :] + np.cumsum(rng.normal(scale=0.15, size=(n, 4, model.nq)), axis=1)  # large swings
    points = np.column_stack([rng.uniform(-0.12, 0.12, n), rng.uniform(-0.12, 0.12, n), rng.uniform(0.0, 0.15, n)])
    got = chains.crossed(points, start, poses)
    assert np.array_equal(got, _numpy_crossed(chains, points, start, poses))
    assert 0 < got.sum() < n  # links swept across some centres and not others
    for _, _, poses_called, before in calls:  # the engine's own calls: no finger sweeps across its object
        assert np.array_equal(chains.crossed(centres, before, poses_called), _numpy_crossed(chains, centres, before, poses_called))
    turns = np.abs(rng.normal(scale=0.1, size=(n, model.nq)))
    bound = np.max([turns[:, adr] @ tails for (_, _, adr, _, _), tails in zip(chains.fingers, chains.tails)], axis=0)
    assert np.array_equal(chains.may_cross(turns), bound >= chains.radius)
    np.testing.assert_allclose(chains._moves(turns), bound, rtol=1e-14)


def test_no_engine_kernel_compiles_again_after_prepare():
    from handeval.field import call_checks, capsule_distance, cycles, extrapolation, link_chains
    from handeval.field.kernels import prepare_engine_kernels

    prepare_engine_kernels()
    kernels = (call_checks._call_summary, capsule_distance._within, cycles._repeats, extrapolation._prescreen,
               link_chains._crossed, link_chains._moves)
    before = [len(k.signatures) for k in kernels]
    # a whole-hand field of a few points runs every kernel with the engine's own argument types
    import handeval

    design = with_layout(load_design(EXAMPLES / "paper_hand.toml"), math.radians(120), 0.07)
    handeval.force_field(design, object_radius=0.04, points=np.array([[0.0, 0.0, 0.05], [0.03, 0.0, 0.09]]), tendon_levels=4)
    assert [len(k.signatures) for k in kernels] == before
