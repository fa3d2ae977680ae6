"""The batch scheduler of the settling engine: first runs, release checks and reruns in one batch of slots."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from handeval.field.call_checks import CallChecks
from handeval.field.cycles import CycleWatch
from handeval.field.extrapolation import extrapolate
from handeval.field.free_closing import FAR_AWAY, REJOIN_TOLERANCE, TracedCall, divergent_calls
from handeval.field.link_chains import LinkChains
from handeval.field.sensors import OBJECT_GEOM, FieldSensors
from handeval.field.settle_result import CONVERGED, NO_CONTACT, PENETRATED, STEP_CAPPED, SettleResult
from handeval.field.settle_settings import SettleSettings


@dataclass
class Entry:
    """Where each point's first run starts: from the free closing's state before call ``call``.

    Indexed by point: ``level`` (n,) int, the level of that call (n_levels:
    never simulated); ``steps`` (n,) int32, the steps the level had taken;
    ``depth`` (n,) float, its deepest palm contact so far, m; ``call`` (n,)
    int, the call, whose mjSTATE_INTEGRATION row is ``states[call]`` (one row
    per call, not per point: memory stays flat); ``near_level`` (n,) int, the
    last level in which the free closing comes near the point (-1: never).
    ``free`` is the free closing's result (one row) and ``clean_after``
    (n_levels,) bool whether it settled every level after that one cleanly
    (no cap, no penetration: only such levels are rejoined; a capped or
    penetrated free level is a fragile state that a trajectory close to it
    need not share).
    """

    level: np.ndarray
    steps: np.ndarray
    depth: np.ndarray
    call: np.ndarray
    states: np.ndarray
    near_level: np.ndarray
    free: SettleResult
    clean_after: np.ndarray


# A level is not settled while a joint stands farther than this beyond its range, rad (docs/field-format.md,
# "Penetration"). A joint limit holds its joint within ~1e-3 rad under the tendons' torques (measured: at most
# 7e-4 rad at the converged levels of bench/hand_field.py); a finger that an impact threw through the object and
# that the object now presses into its limits with kilonewtons settles 2e-2 rad beyond them.
LIMIT_EXCESS_TOLERANCE = 5e-3
# Two geoms that are not the object or the palm (two fingers) count as locked inside each other when their contact is
# deeper than this many penetration limits: a full half-thickness of the thinnest finger geom (the limit is half of
# it). The locked boxes of the box hand at 100 deg / 70 mm, r 20 mm went 11.3-11.8 mm deep (a box is 10 mm thick);
# a frictional hand chattering at the step cap reaches 2.6 mm between fingers whose object forces are sound (the
# compare test's paper hand at s 60 mm, r 30 mm), so the object's own limit would discard those. It is read at the
# window's last step: a jam chattering at the step cap passes through deeper finger contacts (more than 5 mm on the
# study test's cylinder hand at 140 deg / 60 mm, r 40 mm, whose forces are sound), a lock stays there.
INTERLOCK_LIMITS = 2.0


def joint_ranges(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """(nq,) lower and upper bounds of each qpos entry, rad (or m): the range of a limited hinge or slide joint, unbounded otherwise."""
    low, high = np.full(model.nq, -np.inf), np.full(model.nq, np.inf)
    kinds = (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)
    limited = model.jnt_limited.astype(bool) & np.isin(model.jnt_type, kinds)
    adr = model.jnt_qposadr[limited]
    low[adr], high[adr] = model.jnt_range[limited, 0], model.jnt_range[limited, 1]
    return low, high


_MAIN, _CHECK, _RERUN = 0, 1, 2  # what a slot's simulation is for (its results go to a different place)


@dataclass
class Task:
    """One simulation the scheduler runs: ``point`` from ``level`` up to (not including) ``stop``."""

    kind: int
    point: int
    level: int
    stop: int
    timestep: float
    max_steps: int
    iteration: int = 0  # the retry this simulation is part of (reruns and checks)
    qpos: np.ndarray | None = None  # start pose (a reset state), or the entry's state is used
    out: SettleResult | None = None  # a follow-up's own results (one row), merged when it ends


class Scheduler:
    """Runs every simulation of :func:`settle_levels` in one batch of slots.

    A point's first run (kind MAIN) settles every level; when it is finished,
    its troubles decide what follows (:meth:`_plan`): a release is checked by
    rerunning that level alone at a smaller step (CHECK), and a trouble the
    check does not explain reruns the point from that level at a smaller step
    (RERUN), up to :attr:`SettleSettings.retries` times. Every slot whose
    simulation is finished takes the next waiting one (follow-ups first), so
    each batch call steps every slot in use, whatever its kind and time step
    (the time step is a per-simulation model field). Each simulation goes
    through its levels at its own pace (the next level starts on the call
    after it settles). A simulation's trajectory depends on its own inputs
    only, so the results do not depend on the slot count, the order, or the
    thread count.
    """

    def __init__(self, model, positions, tensions, qpos0, settings, limit, result, progress, trace=None, start_level=None):
        self.model, self.positions, self.tensions, self.qpos0 = model, positions, tensions, qpos0
        self.settings, self.limit, self.result, self.progress, self.trace = settings, limit, result, progress, trace
        n, n_levels = tensions.shape[:2]
        self.n_levels = n_levels
        # each point's first level (settle_levels' start_level): it starts there from qpos0, and only the
        # points that start at level 0 take the free closing's entry
        self.start_level = np.zeros(n, dtype=int) if start_level is None else start_level
        # releases a rerun of that level alone at the smaller step confirmed (the exact
        # statics lets go there too in ~95 % of the cases measured): kept, not rerun again
        self.confirmed = np.zeros((n, n_levels), dtype=bool)
        self.follow_ups: list[Task] = []

    # -- what follows a finished simulation -------------------------------------------------
    def _plan(self, p: int, iteration: int) -> None:
        settings, result = self.settings, self.result
        if self.trace is not None or iteration >= settings.retries:  # the free closing has no follow-ups
            return
        status, count, confirmed = result.status[p].tolist(), result.contact_count[p].tolist(), self.confirmed[p].tolist()
        hard = [
            st == PENETRATED or (st == STEP_CAPPED and (settings.rerun_contactless_caps or c > 0))
            for st, c in zip(status, count)
        ]
        released = [False] + [a > 0 and b == 0 for a, b in zip(count[:-1], count[1:])]
        bad = [h or (settings.rerun_released and r and not c) for h, r, c in zip(hard, released, confirmed)]
        if not any(bad):
            return
        level = bad.index(True)
        dt = self.model.opt.timestep
        if not hard[level] and settings.check_released:  # a release (level >= 1: it follows a contact)
            check_dt = dt * (settings.release_check_timestep_factor or settings.retry_timestep_factor ** (iteration + 1))
            steps = int(np.ceil(settings.max_steps * dt / check_dt))
            start = result.qpos[p, level - 1]
            self.follow_ups.append(Task(_CHECK, p, level, level + 1, check_dt, steps, iteration, start, self._row()))
        else:
            self._rerun(p, level, iteration)

    def _rerun(self, p: int, level: int, iteration: int, factor: float | None = None) -> None:
        """Rerun point p from ``level`` at the model's step times ``factor`` (default: the retry's)."""
        if factor is None:
            factor = self.settings.retry_timestep_factor ** (iteration + 1)
        start = self.qpos0[p] if level <= self.start_level[p] else self.result.qpos[p, level - 1]
        dt = self.model.opt.timestep * factor
        steps = int(np.ceil(self.settings.max_steps / factor))
        self.follow_ups.append(Task(_RERUN, p, level, self.n_levels, dt, steps, iteration, start, self._row()))

    def _row(self) -> SettleResult:
        return SettleResult.empty(1, self.n_levels, self.model.nq)

    def _finished(self, task: Task) -> None:
        p, result = task.point, self.result
        if task.kind == _MAIN:
            if self.progress is not None:
                self.progress(1)
            self._plan(p, 0)
        elif task.kind == _CHECK:
            assert task.out is not None  # a follow-up has its own results
            lv = task.level
            result.steps[p, lv] += task.out.steps[0, lv]
            if task.out.status[0, lv] == NO_CONTACT:
                self.confirmed[p, lv] = True
                self._plan(p, task.iteration + 1)
            elif self.settings.continue_checks:
                # the smaller step holds the object: that is the level's answer, and the
                # later levels are rerun at the same step from it
                for name in ("force", "moment", "contact_count", "status", "qpos", "max_depth"):
                    getattr(result, name)[p, lv] = getattr(task.out, name)[0, lv]
                result.timestep[p] = task.timestep
                if lv + 1 < self.n_levels and task.out.status[0, lv] != PENETRATED:
                    self._rerun(p, lv + 1, task.iteration, task.timestep / self.model.opt.timestep)
                else:
                    self._plan(p, task.iteration + 1)
            else:
                self._rerun(p, lv, task.iteration)
        else:
            lv, redo = task.level, task.out
            assert redo is not None
            for name in ("force", "moment", "contact_count", "status", "qpos", "max_depth"):
                getattr(result, name)[p, lv:] = getattr(redo, name)[0, lv:]
            result.steps[p, lv:] += redo.steps[0, lv:]
            result.timestep[p] = task.timestep
            self._plan(p, task.iteration + 1)

    def _rejoin(self, entry, slots, p, lv, qpos, level, stop, tasks) -> None:
        """Runs that settled level ``lv`` without contact where the free closing did take its later levels.

        The free finger's equilibrium at a tension is one pose; a simulation
        that let go of its object and settled within :data:`REJOIN_TOLERANCE`
        of the free closing's pose, at a level after the free closing last came
        near the object, follows the free closing from there on (no contact,
        zero force); its later levels are the free closing's. A rerun at a
        smaller step rejoins it too: the equilibrium does not depend on the step.
        """
        if not len(slots):
            return
        free = entry.free
        close = np.abs(qpos[slots] - free.qpos[0, lv]).max(axis=1) <= REJOIN_TOLERANCE
        ok = close & (lv >= entry.near_level[p]) & (lv + 1 < self.n_levels) & entry.clean_after[lv]
        ok &= self.start_level[p] == 0  # a point that starts later never took the free closing
        for s, row, at in zip(slots[ok], p[ok], lv[ok]):
            target, row = (self.result, row) if tasks[s].kind == _MAIN else (tasks[s].out, 0)
            for name in ("force", "moment", "contact_count", "status", "qpos", "steps", "max_depth"):
                getattr(target, name)[row, at + 1 :] = getattr(free, name)[0, at + 1 :]
            level[s] = stop[s] - 1  # finished once the level counter moves on

    # -- limit cycles ----------------------------------------------------------------------
    def _skip_cycles(self, watch, batch, ids, kind, qpos, qvel, steps, cap, quiet_calls, skipped) -> None:
        """Skip each slot of ``ids`` whose level repeats an earlier call's state to its last call (:mod:`~handeval.field.cycles`).

        Release checks are left alone (they end after a few calls without the object).
        Records every slot's state at the start of this call.
        """
        settings = self.settings
        watched = ids[kind[ids] != _CHECK]
        if not len(watched):
            return
        key = np.concatenate([qpos[watched], qvel[watched]], axis=1)
        rows, period = watch.repeats(watched, key, self.model.nq)
        k = settings.steps_per_call
        for row, lag in zip(rows.tolist(), period.tolist()):
            s = int(watched[row])
            r, before, quiet = watch.skip(s, lag, int(steps[s]), int(quiet_calls[s]), k, int(cap[s]), settings.contactless_cap_calls)
            if r == 0:
                continue
            batch.state[s] = watch.state_ahead(s, lag, r)
            skipped[s] += before - steps[s]
            steps[s], quiet_calls[s] = before, quiet
            watch.reset(np.array([s]))
        if len(rows):  # a skipped slot starts its call from the restored state: record that one
            again = np.isin(watched, watched[rows]) & (watch.recorded[watched] == 0)
            key[again] = np.concatenate([qpos[watched[again]], qvel[watched[again]]], axis=1)
        watch.record(watched, key, batch.state[watched])

    # -- the batch loop ----------------------------------------------------------------------
    def run(self, main_points: np.ndarray, entry: "Entry | None") -> int:
        """Run the first runs of ``main_points`` and everything that follows; return the steps simulated."""
        model, settings = self.model, self.settings
        sensors, chains = FieldSensors(model), LinkChains(model)
        mocap = int(model.body_mocapid[model.body("object").id])
        k, w = settings.steps_per_call, settings.window
        checks = CallChecks(sensors, chains, *joint_ranges(model), w)
        nslot = max(1, min(settings.batch_size, len(main_points) + len(self.follow_ups)))
        # one simulation (a free closing, a free group's) gains nothing from threads but their hand-offs
        batch = mjbatch.Batch(model, nsim=nslot, nthread=1 if nslot == 1 else settings.nthread)
        batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
        # bound before any call: a derived field bound later reads zero until the next call
        # (the extrapolation guard reads sensordata after a forward)
        sensordata = batch.bind("sensordata")
        qpos, qvel, ctrl, mocap_pos = (batch.bind(name) for name in ("qpos", "qvel", "ctrl", "mocap_pos"))
        timestep = batch.expand("opt.timestep")
        fresh = batch.state[0].copy()  # a reset simulation's state row
        warnings = np.zeros(nslot, dtype=np.int64)  # MuJoCo warnings a slot had when its simulation started
        tasks: list[Task | None] = [None] * nslot
        point = np.full(nslot, -1)
        kind = np.zeros(nslot, dtype=int)
        level = np.zeros(nslot, dtype=int)
        stop = np.zeros(nslot, dtype=int)
        cap = np.zeros(nslot, dtype=int)
        steps = np.zeros(nslot, dtype=np.int32)
        depth = np.zeros(nslot)
        free_calls = np.zeros(nslot, dtype=int)
        quiet_calls = np.zeros(nslot, dtype=int)  # whole calls of the level so far in which nothing touched the object
        skipped = np.zeros(nslot, dtype=np.int32)  # steps of the level's limit cycle skipped (not simulated, not counted)
        # limit cycles (SettleSettings.cycle_calls): not in the free closing's trace, whose every call is a rejoin point
        watch = CycleWatch(nslot, model.nq + model.nv, batch.state.shape[1], settings.cycle_calls) if settings.cycle_calls and self.trace is None else None
        pending = list(main_points[::-1])
        simulated = 0

        def next_task() -> Task:
            if self.follow_ups:
                return self.follow_ups.pop(0)
            p = int(pending.pop())  # fill asks for no more tasks than there are
            lv = int(entry.level[p]) if entry is not None and self.start_level[p] == 0 else int(self.start_level[p])
            return Task(_MAIN, p, lv, self.n_levels, model.opt.timestep, settings.max_steps)

        def fill(slots) -> None:
            slots = np.asarray(slots, dtype=int)[: len(self.follow_ups) + len(pending)]  # as many as there are tasks
            if not len(slots):
                return
            new = [next_task() for _ in slots]  # there are as many tasks as slots
            for s, task in zip(slots, new):
                tasks[s] = task
            p = np.array([t.point for t in new])
            point[slots], kind[slots] = p, [t.kind for t in new]
            level[slots], stop[slots], cap[slots] = [t.level for t in new], [t.stop for t in new], [t.max_steps for t in new]
            entered = np.array([t.kind == _MAIN and entry is not None and self.start_level[t.point] == 0 for t in new])
            if entered.any():
                assert entry is not None
                batch.state[slots[entered]] = entry.states[entry.call[p[entered]]]
                steps[slots[entered]], depth[slots[entered]] = entry.steps[p[entered]], entry.depth[p[entered]]
            fresh_slots = slots[~entered]
            if len(fresh_slots):
                batch.state[fresh_slots] = fresh
                starts = [self.qpos0[t.point] if t.qpos is None else t.qpos for t, e in zip(new, entered) if not e]
                qpos[fresh_slots] = starts
                steps[fresh_slots], depth[fresh_slots] = 0, 0.0
            mocap_pos[slots, mocap] = self.positions[p]
            ctrl[slots] = self.tensions[p, level[slots]]
            timestep[slots] = [t.timestep for t in new]
            free_calls[slots] = 0
            quiet_calls[slots] = 0
            skipped[slots] = 0
            if watch is not None:
                watch.reset(slots)
            warnings[slots] = batch.warning[slots, :, 1].sum(axis=1)

        fill(range(nslot))
        trace = self.trace
        while (point >= 0).any():
            ids = np.flatnonzero(point >= 0).astype(np.int32)
            p = point[ids]
            if watch is not None:
                self._skip_cycles(watch, batch, ids, kind, qpos, qvel, steps, cap, quiet_calls, skipped)
            before = qpos[ids].copy()
            if trace is not None:
                call = TracedCall(int(level[0]), int(steps[0]), float(depth[0]), batch.state[0].copy(), before[0], before[:0])  # poses: after the call
                trace.append(call)
            out = batch.rollout(k, record=("sensordata", "qvel", "qpos"), ids=ids)
            simulated += k * len(ids)
            sens, poses = out["sensordata"], out["qpos"]
            if trace is not None:
                call.poses = poses[0].copy()
            steps[ids] += k
            # nothing touched the object during the call; the deepest object or palm contact over the call and
            # over the window; the last step's deepest contact of any two geoms (finger-finger ones too: two
            # fingers locked inside each other can press the object with kilonewtons; INTERLOCK_LIMITS); the
            # window's fastest joint and farthest joint beyond its range; the net force's drift over the window
            # and its size (one compiled pass: handeval.field.call_checks)
            untouched_call, call_depth, settled_depth, interlock, speed, beyond, drift, size, sweeping = checks.summary(
                sens, out["qvel"], poses, before
            )
            if watch is not None:
                watch.mark(ids, untouched_call)
            depth[ids] = np.maximum(depth[ids], call_depth)
            held = ((settled_depth <= self.limit) & (interlock <= INTERLOCK_LIMITS * self.limit)
                    & (beyond <= LIMIT_EXCESS_TOLERANCE))
            # a MuJoCo warning (bad qacc, a full contact buffer, ...): the simulation went unstable and
            # stopped stepping (MuJoCo resets it); it is a failed simulation, like a penetration
            unstable = batch.warning[ids, :, 1].sum(axis=1) > warnings[ids]
            crossed = np.zeros(len(ids), dtype=bool)
            if sweeping.any():
                crossed[sweeping] = chains.crossed(self.positions[p[sweeping]], before[sweeping], poses[sweeping])
            crossed |= unstable
            steady = drift <= settings.force_tolerance * size + 1e-9
            settled = (speed < settings.velocity_tolerance) & steady & held & ~crossed
            at_cap = steps[ids] >= cap[ids]
            if settings.contactless_cap_calls is not None:
                # a level still moving after that many calls with nothing touching the object: capped now
                quiet_calls[ids] = np.where(untouched_call, quiet_calls[ids] + 1, 0)
                at_cap |= quiet_calls[ids] >= settings.contactless_cap_calls
            at_cap &= ~settled
            penetrated = crossed | (at_cap & ~held)
            capped = at_cap & ~penetrated
            done = settled | capped | penetrated
            checking = kind[ids] == _CHECK
            if settings.release_check_calls is not None and checking.any():
                # a release check needs only to know that the finger lets go
                free_calls[ids] = np.where(untouched_call & checking, free_calls[ids] + 1, 0)
                let_go = (free_calls[ids] >= settings.release_check_calls) & ~done
                settled |= let_go
                done |= let_go
            if done.any():
                slots, rows, lv = ids[done], p[done], level[ids[done]]
                win = sens[done, -w:]
                # The sensor's wrench acts on the finger (its normal points from the
                # object to the finger); the object gets the opposite.
                force = -win[:, :, sensors.force].mean(axis=1)
                arm = win[:, :, sensors.pos] - self.positions[rows][:, None, :]
                moment = -(win[:, :, sensors.torque] + _cross(arm, win[:, :, sensors.force])).mean(axis=1)
                count = win[:, -1, sensors.count].astype(np.int32)
                status = np.where(capped[done], STEP_CAPPED, CONVERGED).astype(np.int8)
                empty = (count == 0) & settled[done]
                status[empty] = NO_CONTACT
                force[empty] = 0.0
                moment[empty] = 0.0
                pen = penetrated[done]
                status[pen] = PENETRATED
                force[pen] = 0.0
                moment[pen] = 0.0
                main = kind[slots] == _MAIN
                at, sl, r = lv[main], slots[main], rows[main]  # first runs write the result
                target = self.result
                target.force[r, at] = force[main]
                target.moment[r, at] = moment[main]
                target.contact_count[r, at] = count[main]
                target.status[r, at] = status[main]
                target.qpos[r, at] = qpos[sl]
                target.steps[r, at] = steps[sl] - skipped[sl]
                target.max_depth[r, at] = depth[sl]
                for row, a, s in zip(r[pen[main]], at[pen[main]], sl[pen[main]]):
                    # a penetrated simulation stops: its later levels are flagged
                    target.status[row, a + 1 : stop[s]] = PENETRATED
                    target.qpos[row, a + 1 : stop[s]] = target.qpos[row, a]
                for i in np.flatnonzero(~main).tolist():  # follow-ups write their own row
                    s, a = slots[i], lv[i]
                    target = tasks[s].out
                    target.force[0, a] = force[i]
                    target.moment[0, a] = moment[i]
                    target.contact_count[0, a] = count[i]
                    target.status[0, a] = status[i]
                    target.qpos[0, a] = qpos[s]
                    target.steps[0, a] = steps[s] - skipped[s]
                    target.max_depth[0, a] = depth[s]
                    if pen[i]:
                        target.status[0, a + 1 : stop[s]] = PENETRATED
                        target.qpos[0, a + 1 : stop[s]] = target.qpos[0, a]
                if entry is not None:
                    back = empty & (kind[slots] != _CHECK)
                    self._rejoin(entry, slots[back], rows[back], lv[back], qpos, level, stop, tasks)
                level[slots] += 1
                finished = pen | (level[slots] >= stop[slots])
                if settings.retries > 0 and self.trace is None:
                    # a first run that hits the cap is rerun from that level: its later levels would be discarded
                    capped_main = capped[done] & (kind[slots] == _MAIN) & ~finished
                    if not settings.rerun_contactless_caps:  # a cap without object contact is kept: go on
                        capped_main &= count > 0
                    capped_main = np.flatnonzero(capped_main)
                    for i in capped_main.tolist():
                        earlier = self.result.contact_count[rows[i], : lv[i]]
                        if not ((earlier[:-1] > 0) & (earlier[1:] == 0)).any():  # no release before: this is its first trouble
                            finished[i] = True
                going = slots[~finished]
                ctrl[going] = self.tensions[point[going], level[going]]
                steps[going], depth[going], free_calls[going], quiet_calls[going], skipped[going] = 0, 0.0, 0, 0, 0
                if watch is not None:
                    watch.reset(going)
                for s in slots[finished]:
                    self._finished(tasks[s])
                    tasks[s] = None
                point[slots[finished]] = -1
            if settings.extrapolate and not done.all():
                rest = ~done
                tried = call.jumps if trace is not None else None
                extrapolate(
                    batch, sensors, chains, ids[rest], poses[rest, -4:], sens[rest, -1:], self.positions[p[rest]], tried,
                    (qpos, qvel, sensordata),
                )
            idle = np.flatnonzero(point < 0)
            if len(idle) and (self.follow_ups or pending):
                fill(idle)
        return simulated


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The cross product along the last axis (..., 3), as np.cross computes it, without its setup cost."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def shares_free_closing(tensions: np.ndarray, qpos0: np.ndarray) -> bool:
    """Whether every simulation has the same start pose and tension ramp (then they share one free closing)."""
    return len(tensions) > 1 and bool((tensions == tensions[:1]).all()) and bool((qpos0 == qpos0[:1]).all())


def free_closing_entry(
    model: mujoco.MjModel,
    positions: np.ndarray,
    tensions: np.ndarray,
    qpos0: np.ndarray,
    settings: SettleSettings,
    limit: float,
    result: SettleResult,
    todo: np.ndarray,
) -> tuple[Entry, int]:
    """Run the free closing once; give each point of ``todo`` its levels before its own simulation starts.

    Writes the free trajectory's results into the rows of ``result`` for every
    level before each point's entry level; returns the entries (indexed by
    point, over every row of ``positions``) and the steps simulated.
    """
    n, n_levels, _ = tensions.shape
    free = SettleResult.empty(1, n_levels, model.nq)
    trace: list[TracedCall] = []
    first = todo[:1]
    runner = Scheduler(model, FAR_AWAY[None], tensions[first], qpos0[first], settings, limit, free, None, trace)
    simulated = runner.run(np.zeros(1, dtype=int), None)
    obj = model.geom(OBJECT_GEOM).id
    call, last = np.full(n, len(trace)), np.full(n, -1)
    call[todo], last[todo] = divergent_calls(
        model, positions[todo], float(model.geom_size[obj][0]), trace, LinkChains(model), obj
    )
    calls = trace + [TracedCall(n_levels, 0, 0.0, trace[-1].state, qpos0[first[0]], qpos0[first])]
    level = np.array([c.level for c in calls])[call]
    hard = (free.status[0] == STEP_CAPPED) | (free.status[0] == PENETRATED)
    if not settings.rerun_contactless_caps:  # the free closing touches nothing: its caps are kept, as a point's would be
        hard = free.status[0] == PENETRATED
    clean_after = np.append(~np.flip(np.cumsum(np.flip(hard))).astype(bool)[1:], True)  # [L]: no hard level after L
    entry = Entry(
        level=level,
        steps=np.array([c.steps for c in calls], dtype=np.int32)[call],
        depth=np.array([c.depth for c in calls])[call],
        call=call,
        states=np.stack([c.state for c in calls]),
        near_level=np.where(last >= 0, np.array([c.level for c in trace])[np.maximum(last, 0)], -1),
        free=free,
        clean_after=clean_after,
    )
    for lv in range(n_levels):
        before = todo[level[todo] > lv]
        for name in ("force", "moment", "contact_count", "status", "qpos", "steps", "max_depth"):
            getattr(result, name)[before, lv] = getattr(free, name)[0, lv]
    return entry, simulated
