"""The exact-statics field engine: a single finger's field against a frictionless sphere, compiled.

Where it applies (one finger, a frictionless contact, gravity off: exactly what
:mod:`handeval.statics` models), a finger field is the exact quasi-static
equilibrium of the ramp at each point instead of a settled MuJoCo simulation.
It is the same SQP as :func:`handeval.statics.solve_points` (continuation from
the rest pose, level by level), compiled with numba point by point
(:mod:`handeval.field.statics_kernel`) and run on ``nthread`` threads, each
solving its own points; a point's numbers depend on its inputs only, so the
field is bit-identical at any thread count and in any chunking.

``force_field(..., field_engine=...)`` picks the engine (:data:`FIELD_ENGINES`):
``"auto"`` (the default) takes this one where it applies and MuJoCo's
settling engine (:func:`handeval.field.engine.settle_levels`) elsewhere
(friction, gravity, a whole hand). The field's ``field_engine`` attribute says
which one made it. See docs/field-format.md, "Engines".

Not modelled here, as in the reference: contact between the finger's own
phalanges (MuJoCo collides non-adjacent phalanges; the paper finger's
equilibria keep them >= 25 mm apart).
"""

from __future__ import annotations

import os
from collections import namedtuple
from concurrent.futures import ThreadPoolExecutor
from typing import Callable

import numpy as np

from handeval.design.errors import DesignError
from handeval.design.types import HandDesign
from handeval.field.settle_result import INFEASIBLE_START, NO_CONTACT, SettleResult

# The engines a finger field can be computed with; "auto" resolves to one of the other two.
FIELD_ENGINES = ("auto", "statics", "mujoco")
STATICS, MUJOCO = "statics", "mujoco"

# Points one thread solves before it reports progress and takes the next block (the
# blocks never change a number: each point is solved on its own).
BLOCK_POINTS = 64
# Points whose rest overlap (infeasible start) is tested at once.
OVERLAP_POINTS = 1024

_Geometry = namedtuple(
    "_Geometry",
    "lengths shapes half_depth half_width stiffness springref pulley_radii lower upper rest reach palm_height base_tilt",
)
_Palm = namedtuple("_Palm", "phalanx local offset")


def statics_unsupported(design: HandDesign, finger: int | None) -> str | None:
    """Why the exact-statics engine cannot compute this field (None: it can)."""
    if finger is None:
        return "a whole-hand field (the exact statics solves one finger)"
    if design.contact.friction != 0:
        return f"friction {design.contact.friction:g} (the exact statics is frictionless)"
    if design.gravity:
        return "gravity on (the exact statics has no gravity term)"
    return None


def resolve_field_engine(field_engine: str, design: HandDesign, finger: int | None) -> str:
    """The engine a field is computed with: ``"statics"`` or ``"mujoco"``.

    ``"auto"`` is the exact statics wherever it applies (:func:`statics_unsupported`),
    MuJoCo elsewhere; ``"statics"`` where it does not apply is a DesignError.
    """
    if field_engine not in FIELD_ENGINES:
        raise DesignError("field_engine", field_engine, f"one of {', '.join(FIELD_ENGINES)}")
    reason = statics_unsupported(design, finger)
    if field_engine == "auto":
        return MUJOCO if reason else STATICS
    if field_engine == STATICS and reason:
        raise DesignError("field_engine", field_engine, f"'mujoco' or 'auto' for {reason}")
    return field_engine


def _thread_count(nthread: int) -> int:
    if nthread > 0:
        return nthread
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


_KERNEL_READY = False


def prepare_statics_kernel(design: HandDesign) -> None:
    """Compile the exact-statics kernel, or load it from numba's cache, in this process (once).

    A study calls it in the parent before its workers start
    (:attr:`handeval.study.Task.prepare`): the parent writes the cache, and
    every local worker (and every Dask or SLURM worker that shares the
    installation's file system and CPU model) then loads it instead of compiling
    it again (~35-45 s CPU each, bench/force_field.py --compile-cost). It solves one point of ``design`` (frictionless,
    gravity off): the kernel's argument types do not depend on the design.
    """
    global _KERNEL_READY
    if not _KERNEL_READY:
        settle_statics(design, 0.04, np.array([[1e3, 0.0, 1e3]]), np.array([1.0]), nthread=1)
        _KERNEL_READY = True


def settle_statics(
    design: HandDesign,
    object_radius: float,
    positions: np.ndarray,
    tensions: np.ndarray,
    *,
    nthread: int = 0,
    progress: Callable[[int], None] | None = None,
) -> SettleResult:
    """The exact quasi-static equilibrium of ``design.finger`` at each point and level, as a :class:`SettleResult`.

    Parameters
    ----------
    design : HandDesign
        Frictionless, gravity off (:func:`statics_unsupported`).
    object_radius : float
        Sphere radius, m.
    positions : (n, 3) float
        Sphere centres in the finger frame, m.
    tensions : (n_levels,) float
        Tendon tension of each level, N.
    nthread : int
        Threads (0: every CPU the process may use); never changes a number.
    progress : callable or None
        Called with the number of points finished, as they finish.

    Returns
    -------
    SettleResult
        ``force`` is the resultant normal force on the object, ``moment`` its
        moment about the centre (zero to round-off: every normal passes through
        the centre), both zero where no phalanx pushes, ``contact_count`` the phalanges pushing on the object
        (normal force above ``handeval.statics.solver.CONTACT_FORCE_THRESHOLD``),
        ``status`` converged, no-contact (converged, no phalanx pushing),
        step-capped (the SQP did not converge within its iteration cap) or
        infeasible-start (the sphere overlaps the finger at rest or the palm
        plane), ``steps`` the SQP iterations of each level, ``max_depth`` the
        deepest penetration of the solved pose into the sphere or the palm
        plane (0 to round-off), ``timestep`` 0 (no time step) and
        ``simulated_steps`` 0.
    """
    from handeval.field import statics_kernel as kernel  # numba: loaded only when this engine runs
    from handeval.statics import FingerStatics

    statics = FingerStatics(design, object_radius)
    g, palm = statics.geometry, statics.palm_points
    def floats(name: str) -> np.ndarray:
        return np.ascontiguousarray(getattr(g, name), dtype=float)

    geometry = _Geometry(
        lengths=floats("lengths"),
        shapes=np.array([kernel.SHAPE_CODES[s] for s in g.shapes], dtype=np.int64),
        half_depth=floats("half_depth"),
        half_width=floats("half_width"),
        stiffness=floats("stiffness"),
        springref=floats("springref"),
        pulley_radii=floats("pulley_radii"),
        lower=floats("lower"),
        upper=floats("upper"),
        rest=floats("rest"),
        reach=floats("reach"),
        palm_height=float(g.palm_height),
        base_tilt=float(g.base_tilt),
    )
    palm_rows = _Palm(
        np.ascontiguousarray(palm.phalanx, dtype=np.int64),
        np.ascontiguousarray(palm.local, dtype=float).reshape(-1, 2),
        np.ascontiguousarray(palm.offset, dtype=float),
    )
    positions = np.ascontiguousarray(positions, dtype=float)
    if positions.ndim != 2 or positions.shape[1] != 3:
        raise DesignError("points", positions.shape, "an (n, 3) array of object centres in m")
    if not np.all(np.isfinite(positions)):
        raise DesignError("points", "non-finite values", "finite object centres in m")
    tensions = np.ascontiguousarray(tensions, dtype=float).reshape(-1)
    if len(tensions) < 1 or not np.all(np.isfinite(tensions)):
        raise DesignError("tensions", "empty or non-finite", "at least one level of finite tensions in N")
    n, n_levels, nq = len(positions), len(tensions), g.n
    result = SettleResult.empty(n, n_levels, nq)
    result.qpos[:] = g.rest
    infeasible = np.zeros(n, dtype=bool)
    for start in range(0, n, OVERLAP_POINTS):  # in slices: the NumPy test's temporaries stay bounded
        infeasible[start : start + OVERLAP_POINTS] = statics.rest_overlap(positions[start : start + OVERLAP_POINTS])
    result.status[infeasible] = INFEASIBLE_START
    if progress is not None and infeasible.any():
        progress(int(infeasible.sum()))
    todo = np.flatnonzero(~infeasible).astype(np.int64)
    depth = result.max_depth
    blocks = [todo[i : i + BLOCK_POINTS] for i in range(0, len(todo), BLOCK_POINTS)]

    def solve(block: np.ndarray) -> int:
        kernel.solve_block(
            geometry, palm_rows, positions, block, float(object_radius), float(statics.max_step), tensions,
            result.qpos, result.force, result.moment, result.contact_count, result.status, result.steps, depth,
        )  # fmt: skip
        return len(block)

    threads = min(_thread_count(nthread), max(1, len(blocks)))
    if threads == 1:
        for block in blocks:
            done = solve(block)
            if progress is not None:
                progress(done)
    else:
        # each thread writes only the rows of its own points (the kernel releases the GIL)
        with ThreadPoolExecutor(max_workers=threads) as pool:
            for done in pool.map(solve, blocks):
                if progress is not None:
                    progress(done)
    return result


# A point takes the free finger's solution (settle_statics_free_shared) where the sphere keeps at least this
# from the free finger's path, beyond the chord bound between two samples of it, m.
FREE_PATH_CLEARANCE = 1e-3
# Samples of the free finger's path between two levels' equilibria (and from rest to the first).
FREE_PATH_SAMPLES = 16
# free_path_clear measures only the points within this of its reach from the path's bounding box, m.
_BOX_MARGIN = 1e-6
# A far-away sphere centre, m: the free finger's own solve.
_FAR = np.array([[1e3, 0.0, 1e3]])


def free_path_clear(design: HandDesign, object_radius: float, positions: np.ndarray, free_qpos: np.ndarray) -> np.ndarray:
    """(n,) bool: the sphere at ``positions`` (n, 3) m keeps clear of the free finger's path, and of the palm plane.

    ``free_qpos`` (n_levels, nq) rad: the free finger's equilibria. The path is
    the straight joint-space segment from rest to the first equilibrium and
    between consecutive ones, sampled :data:`FREE_PATH_SAMPLES` times each; a
    point is clear when, at every sample, the sphere keeps more than
    :data:`FREE_PATH_CLEARANCE` plus the most any finger point moves between
    two samples (``sum_k |dq_k| reach_k``) from every phalanx's bounding
    capsule (its axis, and the radius that holds its cross-section: a box's
    half-diagonal), which holds the phalanx.
    """
    from handeval.statics import FingerStatics
    from handeval.statics.geometry import kinematics

    statics = FingerStatics(design, object_radius)
    g = statics.geometry
    path = np.vstack([g.rest[None], free_qpos])
    t = np.arange(FREE_PATH_SAMPLES)[:, None] / FREE_PATH_SAMPLES
    samples = np.vstack([(a + t * (b - a)) for a, b in zip(path[:-1], path[1:])] + [path[-1:]])  # (S, nq)
    chord = float((np.abs(np.diff(samples, axis=0)) @ g.reach).max())
    kin = kinematics(g, samples)
    start = kin.origin[:, : g.n].reshape(-1, 2)  # (S * n, 2): (x, z) of each phalanx's axis
    axis = (g.lengths[None, :, None] * kin.ez).reshape(-1, 2)
    bound = np.tile(np.where(np.array(g.shapes) == "box", np.hypot(g.half_depth, g.half_width), np.maximum(g.half_depth, g.half_width)), len(samples))
    length2 = np.maximum((axis * axis).sum(axis=1), 1e-300)
    reach = bound + statics.radius + FREE_PATH_CLEARANCE + chord  # (S * n,)
    # a point farther than every reach from the box that holds every segment (x, z) is clear of each: only
    # the others are measured (a margin far above the round-off of the exact test keeps its decisions)
    ends = np.vstack([start, start + axis])
    box_lo, box_hi = ends.min(axis=0), ends.max(axis=0)
    outside = np.maximum(np.maximum(box_lo - positions[:, [0, 2]], positions[:, [0, 2]] - box_hi), 0.0)
    far = (outside * outside).sum(axis=1) + positions[:, 1] ** 2 > (reach.max() + _BOX_MARGIN) ** 2
    clear = np.ones(len(positions), dtype=bool)
    near = np.flatnonzero(~far)
    for lo in range(0, len(near), OVERLAP_POINTS):  # bounded temporaries: (block, S * n)
        rows = near[lo : lo + OVERLAP_POINTS]
        c = positions[rows]
        rel = c[:, None, [0, 2]] - start[None]
        s = np.clip((rel * axis[None]).sum(axis=2) / length2[None], 0.0, 1.0)
        off = rel - s[..., None] * axis[None]
        dist2 = (off * off).sum(axis=2) + c[:, None, 1] ** 2
        clear[rows] = (dist2 > reach[None] ** 2).all(axis=1)
    if clear.any():
        clear[clear] = ~statics.rest_overlap(positions[clear])
    return clear


def settle_statics_free_shared(
    design: HandDesign,
    object_radius: float,
    positions: np.ndarray,
    tensions: np.ndarray,
    *,
    nthread: int = 0,
) -> SettleResult:
    """:func:`settle_statics`, the free finger solved once for every point whose sphere it never nears.

    With no contact, the finger's equilibrium at each tension is the one
    minimum of its spring and tendon energy (convex; the palm and the joint
    limits are the same for every point), and the SQP's steps head straight
    for it. A point clear of that path (:func:`free_path_clear`) therefore
    takes the free finger's solution, solved once with the sphere far away:
    no contact, zero force, ``status`` no-contact, the same poses to round-off
    (measured within 1e-12 rad of solving each point: the SQP's step length
    depends on the sphere's distance, so the iterations and the last bits
    differ). The others are solved as :func:`settle_statics` solves them.
    A whole-hand field's fingers alone (:mod:`handeval.field.hand`) are mostly
    such points (the fingers that do not hold the object).
    """
    positions = np.ascontiguousarray(positions, dtype=float)
    tensions = np.ascontiguousarray(tensions, dtype=float).reshape(-1)
    free = settle_statics(design, object_radius, _FAR, tensions, nthread=1)
    settled = bool((free.status[0] == NO_CONTACT).all())  # else (a cap) every point is solved
    clear = free_path_clear(design, object_radius, positions, free.qpos[0]) if settled else np.zeros(len(positions), dtype=bool)
    rest = np.flatnonzero(~clear)
    solved = settle_statics(design, object_radius, positions[rest], tensions, nthread=nthread)
    out = SettleResult.empty(len(positions), len(tensions), free.qpos.shape[2])
    for name in ("force", "moment", "contact_count", "status", "qpos", "steps", "max_depth", "timestep"):
        getattr(out, name)[rest] = getattr(solved, name)
        getattr(out, name)[clear] = getattr(free, name)[0]
    return out
