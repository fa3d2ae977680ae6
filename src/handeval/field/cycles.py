"""Limit cycles of a level that never settles (SettleSettings.cycle_calls): detected, and skipped to the level's end.

Where fingers meet, a level can settle into a periodic orbit: fingertips that
slide against each other and back, a jam whose contacts switch pairs. Its state
at the start of a call (every ``steps_per_call`` steps) then repeats: measured
on the bench hand (bench/hand_field.py), 20 of the 24 first runs capped while
pressing on the object repeat to 1e-9 rad within 18-31 calls, with periods of
2-12 calls, and run on to the cap (50 calls) for nothing. A simulation's call
is a deterministic map of the state at its start (the steps, the extrapolation
and the settle checks read nothing else), so once the state at a call's start
is the state at the start of an earlier call of the same level, every later
call repeats one of the calls in between: none of them settled, penetrated or
passed through the object, so none ever will, and the level ends where the step
cap (or :attr:`SettleSettings.contactless_cap_calls`, counted on the repeating
calls' contacts) ends it. The scheduler then restores the state that the last
call of the level would start from (the same phase of the cycle) and runs only
that call: the level ends as it would have, with the values of its last
window, in fewer steps.
"""

from __future__ import annotations

import numpy as np

from handeval.field.kernels import compiled_entry

# Two states at the start of a call repeat when every joint angle agrees within CYCLE_QPOS_TOL (rad)
# and every joint speed within CYCLE_QVEL_TOL (rad/s). The orbits measured on the bench hand converge
# geometrically to their cycle (1e-9 rad at the first repeat, 1e-12 to 1e-15 a few cycles later);
# a level that still moves toward an equilibrium changes its pose by far more than this per call
# (its speeds stay above the settle tolerance, 3e-3 rad/s, i.e. 3e-5 rad per step at 10 ms).
CYCLE_QPOS_TOL = 1e-9
CYCLE_QVEL_TOL = 1e-7

# Only levels that have run this many calls are compared (the cycles measured repeat from the 18th call on;
# the levels that settle take 5 calls at the median): the comparison costs nothing where levels settle.
MIN_CALLS = 10

# A level skipped this many calls ahead at most (a safety bound: the caps are far below).
_MAX_SKIP_CALLS = 100_000


class CycleWatch:
    """Per slot, the states at the start of the current level's last ``calls`` calls (a ring).

    ``key`` (nslot, calls, nq + nv): joint angles and speeds; ``state``
    (nslot, calls, nstate): the full mjSTATE_INTEGRATION rows; ``untouched``
    (nslot, calls) bool: nothing touched the object during that call;
    ``recorded`` (nslot,): calls recorded since the slot's level began.
    """

    def __init__(self, nslot: int, nkey: int, nstate: int, calls: int):
        self.calls = calls
        self.key = np.zeros((nslot, calls, nkey))
        self.state = np.zeros((nslot, calls, nstate))
        self.untouched = np.zeros((nslot, calls), dtype=bool)
        self.recorded = np.zeros(nslot, dtype=np.int64)

    def reset(self, slots: np.ndarray) -> None:
        """The slots' levels begin (or their simulations): forget their calls."""
        self.recorded[slots] = 0

    def repeats(self, ids: np.ndarray, key: np.ndarray, nq: int) -> tuple[np.ndarray, np.ndarray]:
        """Which of the slots ``ids`` start this call in the state of an earlier call of their level.

        ``key`` (m, nq + nv): their joint angles and speeds now. Returns the rows
        of ``ids`` that repeat and, for each, the period in calls (the most
        recent earlier call whose state this is).
        """
        return _repeats(self.key, self.recorded, np.ascontiguousarray(ids, dtype=np.int64), np.ascontiguousarray(key, dtype=float), nq)

    def record(self, ids: np.ndarray, key: np.ndarray, state: np.ndarray) -> None:
        """The slots ``ids`` start a call in ``key`` (m, nkey) / ``state`` (m, nstate)."""
        at = self.recorded[ids] % self.calls
        self.key[ids, at] = key
        self.state[ids, at] = state
        self.recorded[ids] += 1

    def mark(self, ids: np.ndarray, untouched: np.ndarray) -> None:
        """The call the slots ``ids`` just made touched the object or not (``untouched`` (m,) bool)."""
        at = (self.recorded[ids] - 1) % self.calls
        self.untouched[ids, at] = untouched

    def _ahead(self, slot: int, period: int, r: int) -> int:
        """Ring position of the call ``r`` calls from now, in a cycle of ``period`` calls."""
        now = int(self.recorded[slot])
        return (now - period + r % period) % self.calls

    def skip(self, slot: int, period: int, steps: int, quiet: int, k: int, cap: int, quiet_cap: int | None) -> tuple[int, int, int]:
        """How far the slot's level can skip: (calls skipped r, steps and quiet calls before its last call).

        ``steps`` and ``quiet`` (calls in a row without the object) now, ``k``
        steps per call, ``cap`` the step cap, ``quiet_cap`` the contactless cap
        in calls (None: none). The last call of the level is the first after
        which the cap is reached; the state it starts from is :meth:`state_ahead` of r.
        """
        for r in range(_MAX_SKIP_CALLS):
            after = steps + k
            untouched = bool(self.untouched[slot, self._ahead(slot, period, r)])
            quiet_after = quiet + 1 if untouched else 0
            if after >= cap or (quiet_cap is not None and quiet_after >= quiet_cap):
                return r, steps, quiet
            steps, quiet = after, quiet_after
        return 0, steps, quiet

    def state_ahead(self, slot: int, period: int, r: int) -> np.ndarray:
        """The state row the call ``r`` calls from now starts from (periodic)."""
        return self.state[slot, self._ahead(slot, period, r)].copy()


@compiled_entry
def _repeats(ring, recorded, ids, key, nq):
    """CycleWatch.repeats on the watch's ring ``ring`` (nslot, calls, nkey) and counts ``recorded`` (nslot,)."""
    calls, nkey = ring.shape[1], ring.shape[2]
    rows = np.empty(len(ids), dtype=np.intp)
    period = np.empty(len(ids), dtype=np.int64)
    found = 0
    for i in range(len(ids)):
        slot = ids[i]
        now = recorded[slot]
        if now < MIN_CALLS:
            continue
        best = calls + 1
        for c in range(calls):
            lag = (now - c) % calls  # the lag of ring position c; 0 means `calls`
            if lag == 0:
                lag = calls
            if lag > min(now, calls) or lag >= best:
                continue
            same = True
            for j in range(nkey):
                if not (abs(ring[slot, c, j] - key[i, j]) <= (CYCLE_QPOS_TOL if j < nq else CYCLE_QVEL_TOL)):
                    same = False
                    break
            if same:
                best = lag
        if best <= calls:
            rows[found], period[found] = i, best
            found += 1
    return rows[:found], period[:found]
