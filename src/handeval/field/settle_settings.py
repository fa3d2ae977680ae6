"""How the settling engine decides that a level has settled, and what it does when it does not."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from handeval.design.errors import DesignError


@dataclass(frozen=True)
class SettleSettings:
    """How the engine decides that a level has settled, and what it does when it does not.

    Attributes
    ----------
    velocity_tolerance : float
        A level is settled when every joint speed stays below this for a
        whole window, rad/s.
    force_tolerance : float
        ... and the net contact force changes by at most this fraction of itself
        across the window (a deep contact that creeps back out has slow joints
        but a changing force).
    window : int
        Steps over which the settled contact force is averaged (and the speeds checked).
    steps_per_call : int
        Steps per batch call; a level always takes a multiple of it. At least ``window``.
    max_steps : int
        Step cap per level, at the model's time step (scaled up for reruns at a smaller step).
    retry_timestep_factor : float
        Points that hit the cap or penetrate are rerun from the start with the time step times this.
    retries : int
        How many reruns, each at a further reduced step, before a level is flagged.
    rerun_released : bool
        Also rerun (at the smaller step) points that lose contact with the
        object as the tension rises: such a snap-through is where the
        dynamic settle's momentum can carry the finger past an equilibrium
        that the quasi-static path (and the exact statics) holds; the smaller
        step's answer is kept.
    rerun_contactless_caps : bool
        Also rerun a level that hits the step cap while nothing touches the
        object (at the end of its window). False keeps such a level step-capped
        with zero force and goes on to the next level from its last pose: where
        fingers jam against each other (a whole hand's free fingers closing on
        the palm centre) the cap is a limit cycle of finger-finger contacts that
        the smaller step does not settle either (docs/field-format.md, "Whole hand").
        The shared free closing's caps (it touches nothing) then count as clean
        levels too: a point that lets go and settles where the free closing
        settled before them takes them, as it takes its settled levels.
    contactless_cap_calls : int or None
        End a level as step-capped once nothing has touched the object for
        this many whole calls in a row and the level has not settled (None:
        only the step cap ends it). Free fingers that settle do so in far fewer
        steps; fingers still moving that long without the object are jammed
        against each other in a limit cycle (docs/field-format.md, "Whole hand").
    cycle_calls : int or None
        Detect a level's limit cycle: when a simulation starts a call in the
        state (joint angles and speeds, :data:`~handeval.field.cycles.CYCLE_QPOS_TOL`)
        in which it started one of the level's last this many calls, it repeats
        those calls forever, so it skips to the last call of the level (the step
        cap's, or ``contactless_cap_calls``') at the same phase of the cycle and
        runs only that one (:mod:`~handeval.field.cycles`); ``steps`` counts the
        steps simulated. None: every call is simulated.
    check_released : bool
        Rerun a release first at that level alone (at the smaller step); if the
        finger lets go there again the release is genuine (measured: 406 of 443
        releases on the benchmark grid, where the exact statics lets go too) and
        the first run's levels are kept; only a release the smaller step does not
        reproduce reruns every later level. False reruns every release from its
        level on.
    release_check_calls : int or None
        A release check ends as soon as the object contact has been gone for
        this many whole calls (the finger let go; settling the free finger
        would not change the verdict). None settles the check's level fully.
        Measured on the benchmark grid: forces identical to None, 2 of 17,640
        point-levels no-contact instead of step-capped.
    release_check_timestep_factor : float or None
        The release check's time step, as a factor of the model's; None uses
        the rerun's (``retry_timestep_factor``). 0.5 gives the same verdicts as
        0.25 on the benchmark and accuracy grids, at half the steps; 1.0 (no
        smaller step) misjudged 9 of 1,271 point-levels of the accuracy grid.
    penetration_limit : float or None
        Deepest allowed contact between the finger and the object or palm (and, at
        a settled level, ``INTERLOCK_LIMITS`` times it between fingers), m; deeper is "penetrated". None: half the thinnest phalanx half-thickness
        found in the model (see :func:`default_penetration_limit`).
    joint_damping : float or None
        Viscous damping of every finger joint during settling, N*m*s/rad,
        replacing the design's; None keeps the design's. Damping does not
        change a frictionless equilibrium, only how fast (and how smoothly)
        the mechanism gets there. The default, 0.01, was tuned on the paper
        finger with the discrete integrator at 10 ms (docs/field-format.md).
    extrapolate : bool
        Accelerate the damped creep toward each level's equilibrium: a
        simulation whose pose increments decay geometrically jumps to the
        extrapolated rest pose (guarded, see :func:`extrapolate`); the level
        still settles by the criterion above on the steps after the last jump.
        Cut the benchmark's steps by 38 % (855 -> 531 per feasible point) at unchanged
        accuracy (docs/field-format.md, Speed).
    share_free_closing : bool
        Simulate the finger's free closing once and start each point's
        simulation where the finger first comes near its object
        (:mod:`handeval.field.free_closing`); a finger that lets go of its
        object and settles where the free closing settled takes the free
        closing's later levels (a rerun at a smaller step too: the free
        equilibrium does not depend on the step). Forces, moments, contacts
        and statuses are bit-identical to False, which simulates every point
        from rest; the poses of those free levels agree within
        ``REJOIN_TOLERANCE``, and their ``max_depth`` is the free closing's
        (the deepest transient palm contact of the finger swinging freely).
    batch_size : int
        Slots of the ``mujoco.batch.Batch`` every simulation runs in (a slot
        whose simulation ends takes the next one); bounds the memory.
    nthread : int
        Threads of the batch; 0 uses every CPU.
    """

    velocity_tolerance: float = 3e-3
    force_tolerance: float = 1e-4
    window: int = 5
    steps_per_call: int = 10
    max_steps: int = 500
    retry_timestep_factor: float = 0.25
    retries: int = 1
    rerun_released: bool = True
    rerun_contactless_caps: bool = True
    contactless_cap_calls: int | None = None
    cycle_calls: int | None = None
    check_released: bool = True
    release_check_calls: int | None = 2
    release_check_timestep_factor: float | None = 0.5
    continue_checks: bool = True
    penetration_limit: float | None = None
    joint_damping: float | None = 0.01
    extrapolate: bool = True
    share_free_closing: bool = True
    batch_size: int = 1024
    nthread: int = 0

    def __post_init__(self) -> None:
        if not self.velocity_tolerance > 0:
            raise DesignError("settle.velocity_tolerance", self.velocity_tolerance, "a positive speed in rad/s")
        if not self.force_tolerance > 0:
            raise DesignError("settle.force_tolerance", self.force_tolerance, "a positive relative change")
        if self.window < 1:
            raise DesignError("settle.window", self.window, "at least one step")
        if self.steps_per_call < self.window:
            raise DesignError("settle.steps_per_call", self.steps_per_call, f"at least the window ({self.window})")
        if self.max_steps < self.steps_per_call:
            raise DesignError("settle.max_steps", self.max_steps, f"at least steps_per_call ({self.steps_per_call})")
        if not 0 < self.retry_timestep_factor < 1:
            raise DesignError("settle.retry_timestep_factor", self.retry_timestep_factor, "a factor in (0, 1)")
        if self.contactless_cap_calls is not None and self.contactless_cap_calls < 1:
            raise DesignError("settle.contactless_cap_calls", self.contactless_cap_calls, "a positive number of calls, or None")
        if self.cycle_calls is not None and self.cycle_calls < 2:
            raise DesignError("settle.cycle_calls", self.cycle_calls, "at least 2 calls, or None")
        if self.release_check_calls is not None and self.release_check_calls < 1:
            raise DesignError("settle.release_check_calls", self.release_check_calls, "a positive number of calls, or None")
        if self.release_check_timestep_factor is not None and not 0 < self.release_check_timestep_factor <= 1:
            raise DesignError(
                "settle.release_check_timestep_factor", self.release_check_timestep_factor, "a factor in (0, 1], or None"
            )
        if self.retries < 0:
            raise DesignError("settle.retries", self.retries, "zero or more")
        if self.penetration_limit is not None and not self.penetration_limit > 0:
            raise DesignError("settle.penetration_limit", self.penetration_limit, "a positive depth in m, or None")
        if self.joint_damping is not None and not self.joint_damping >= 0:
            raise DesignError("settle.joint_damping", self.joint_damping, "a non-negative damping in N*m*s/rad, or None")
        if self.batch_size < 1:
            raise DesignError("settle.batch_size", self.batch_size, "a positive number of simulations")
        if self.nthread < 0:
            raise DesignError("settle.nthread", self.nthread, "0 (all CPUs) or a positive thread count")

    def replace(self, **changes: object) -> "SettleSettings":
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]
