"""Superposition: one finger's force field, placed at every finger of a hand and summed.

The paper (IV-D) simulates one finger and builds the hand's field from copies
of it: each finger's field is transformed into the hand frame with the layout
transform, re-interpolated onto common hand points, and the forces are added.
This is exact when the fingers do not interact (no finger-finger contact) and
the object is a sphere (orientation does not matter).

Rules at the edges of a finger's data
-------------------------------------
For every hand point ``p`` and finger ``i`` the point is mapped into finger
``i``'s frame, ``q = T_i^-1 p``, and one of these holds:

* ``q`` lies inside the finger field's points (the bounding box of a grid, or
  the convex hull of scattered points): the field is linearly interpolated
  there (:class:`scipy.interpolate.RegularGridInterpolator` on a grid,
  :class:`scipy.interpolate.LinearNDInterpolator` otherwise) and the force is
  rotated into the hand frame.
* ``q`` lies outside the field's points AND outside the finger's reach box
  (:func:`finger_reach_box`, the box in which a sphere of the field's radius
  can touch the finger in any pose): the finger contributes exactly zero.
* ``q`` lies outside the field's points but inside the reach box: the force is
  unknown. The hand point is flagged ``outside`` for that finger and is not
  valid. A field computed on :func:`finger_workspace_bounds` has none.

Where the object cannot be
-------------------------
A hand point is ``infeasible`` where the object would overlap a finger at
rest (checked exactly, on the rest pose's shapes: :func:`rest_overlap`) or
reach below the palm plane (``z < radius``; the single-finger model's palm is
a plate larger than any reach, and the hand's palm is treated the same way).
Infeasible points are excluded from the region.

Nodes without data
------------------
Field nodes with status ``infeasible-start`` or ``penetrated`` carry no
usable force. The force at a hand point is interpolated over the usable nodes
only (the linear weights renormalised to the usable ones), so the zero forces
stored at such nodes never leak into their neighbours. A point whose usable
weight is at most one half lacks data: it is ``failed`` when a penetrated
node took part (a failed simulation; counted and excluded, the study goes on)
and ``infeasible`` otherwise (a sliver next to a finger that the grid cannot
resolve). Points that used a penetrated node but kept most of their weight are
valid and counted in ``patched``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from handeval.design.errors import DesignError
from handeval.design.layout import finger_transforms
from handeval.design.types import FingerDesign, HandDesign

# Status codes of the ForceField schema (docs/interfaces.md).
STATUS_STEP_CAPPED = 1
STATUS_INFEASIBLE_START = 3
STATUS_PENETRATED = 4

# Interpolation weight below which a node is taken as not used, dimensionless:
# a hand point that lies on a node layer up to round-off (1e-16 relative)
# gives its neighbour layer a weight of that order, far below this.
NODE_WEIGHT_EPS = 1e-6

# A hand point needs more than this share of its interpolation weight on usable nodes.
MIN_USABLE_WEIGHT = 0.5

# Overlap deeper than this between the object and a rest finger makes a position infeasible, m
# (the field engine's start-overlap depth, handeval.field.engine.START_OVERLAP_DEPTH).
REST_OVERLAP_DEPTH_M = 1e-6

# Round-off allowance when a point is tested against a box or the palm, m.
GEOMETRY_TOLERANCE_M = 1e-9


@dataclasses.dataclass(frozen=True)
class SuperposedField:
    """The hand's force field at ``points``, built from one finger's field.

    Attributes
    ----------
    points : (n, 3) float
        Hand points (object centres), m, hand frame.
    force : (n, 3) float
        Summed force on the object, N, hand frame. Zero where not ``valid``.
    finger_forces : (n_fingers, n, 3) float
        Each finger's contribution, N, hand frame.
    valid : (n,) bool
        Usable points: not infeasible, not failed, outside no finger's data.
    infeasible : (n,) bool
        The object overlaps a finger or the palm at rest (or a sliver the grid cannot resolve).
    failed : (n,) bool
        Not enough data here because of failed (penetrated) simulations.
    patched : (n,) bool
        Valid, but a failed node's share of the interpolation was dropped.
    outside : (n, n_fingers) bool
        The point is within finger ``i``'s reach but outside its field's points.
    object_radius : float
        m.
    """

    points: np.ndarray
    force: np.ndarray
    finger_forces: np.ndarray
    valid: np.ndarray
    infeasible: np.ndarray
    failed: np.ndarray
    patched: np.ndarray
    outside: np.ndarray
    object_radius: float

    @property
    def outside_count(self) -> np.ndarray:
        """(n_fingers,) int: hand points outside each finger's data but within its reach."""
        return self.outside.sum(axis=0)

    @property
    def infeasible_count(self) -> int:
        return int(self.infeasible.sum())

    @property
    def failed_count(self) -> int:
        return int(self.failed.sum())


def field_dataset(finger_field: Any) -> Any:
    """The ``xarray.Dataset`` behind a ForceField (a Dataset, or an object wrapping one)."""
    import xarray as xr

    if isinstance(finger_field, xr.Dataset):
        return finger_field
    for name in ("dataset", "ds", "data"):
        candidate = getattr(finger_field, name, None)
        if isinstance(candidate, xr.Dataset):
            return candidate
    raise DesignError("finger_field", type(finger_field).__name__, "a ForceField or an xarray.Dataset")


def finger_reach_box(
    finger: FingerDesign, object_radius: float, samples: int | None = None, *, base_tilt: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """A box, in the finger frame, outside which a sphere cannot touch the finger in any pose.

    The joints (axes +y) are sampled over their limits; the box bounds every
    phalanx axis, widened by the phalanx's largest half-extent in the x-z
    plane, the sampling error, and the object radius. Palm and self-collisions
    are ignored, so the box is conservative.

    Parameters
    ----------
    finger : FingerDesign
    object_radius : float
        m.
    base_tilt : float
        The base's tilt away from the palm axis, rad (:attr:`handeval.design.types.Palm.base_tilt`):
        every phalanx angle starts at ``-base_tilt``.
    samples : int or None
        Angles per joint; default keeps the pose count near 16,000.

    Returns
    -------
    lo, hi : (3,) float
        Box corners, m, finger frame.
    """
    n = finger.n_joints
    samples = samples or max(5, int(round(16000 ** (1.0 / n))))
    grids = [np.linspace(j.lower, j.upper, samples) for j in finger.joints]
    step = max(float(g[1] - g[0]) if samples > 1 else 0.0 for g in grids)
    xs, zs = [np.zeros(1)], [np.zeros(1)]
    angle = np.full(1, -float(base_tilt))
    x = np.zeros(1)
    z = np.zeros(1)
    for j, phalanx in enumerate(finger.phalanges):
        shape = [samples] * (j + 1)
        angle = (angle.reshape(shape[:-1] + [1]) + grids[j].reshape([1] * j + [samples])).reshape(-1)
        x = np.repeat(x, samples) + phalanx.length * np.sin(angle)
        z = np.repeat(z, samples) + phalanx.length * np.cos(angle)
        xs.append(x)
        zs.append(z)
    all_x = np.concatenate(xs)
    all_z = np.concatenate(zs)
    # A sampled extremum of a chain of total length L misses the true one by at most L * step^2 / 8.
    sampling = finger.length * step**2 / 8.0
    # Cylinders, capsules (their caps included) and boxes all lie within half_depth of their axis in x-z.
    in_plane = max(p.half_depth for p in finger.phalanges)
    half_width = max(p.half_width for p in finger.phalanges)
    pad = in_plane + sampling + object_radius
    lo = np.array([all_x.min() - pad, -(half_width + object_radius), all_z.min() - pad])
    hi = np.array([all_x.max() + pad, half_width + object_radius, all_z.max() + pad])
    return lo, hi


def finger_workspace_bounds(design: HandDesign, object_radius: float) -> tuple[np.ndarray, np.ndarray]:
    """The part of :func:`finger_reach_box` where the object clears the palm, finger frame, m.

    The lower z bound is the centre of a sphere resting on the palm,
    ``object_radius - palm.base_height``. A finger field computed over this box
    leaves no hand point ``outside`` (see the module docstring).
    """
    lo, hi = finger_reach_box(design.finger, object_radius, base_tilt=design.palm.base_tilt)
    lo = lo.copy()
    lo[2] = max(lo[2], object_radius - design.palm.base_height)
    return lo, hi


class FingerFieldInterpolator:
    """Linear interpolation of one finger's field over its usable nodes.

    Parameters
    ----------
    points : (m, 3) float
        Field points, m, finger frame.
    force : (m, 3) float
        N, finger frame.
    infeasible, failed : (m,) bool
        Nodes with status infeasible-start, and penetrated: not usable.
    """

    def __init__(self, points: np.ndarray, force: np.ndarray, infeasible: np.ndarray, failed: np.ndarray):
        points = np.asarray(points, dtype=float)
        usable = ~(infeasible | failed)
        # interpolated: force * usable, usable, failed; the force is the first over the second
        values = np.column_stack([np.asarray(force, dtype=float) * usable[:, None], usable.astype(float), failed.astype(float)])
        axes = _grid_axes(points)
        if axes is not None:
            from scipy.interpolate import RegularGridInterpolator

            index = tuple(np.searchsorted(axis, points[:, k]) for k, axis in enumerate(axes))
            cube = np.zeros(tuple(len(a) for a in axes) + (values.shape[1],))
            cube[index] = values
            self._interp = RegularGridInterpolator(axes, cube, method="linear", bounds_error=False, fill_value=np.nan)
            self.lo = np.array([a[0] for a in axes])
            self.hi = np.array([a[-1] for a in axes])
            self.is_grid = True
        else:
            from scipy.interpolate import LinearNDInterpolator

            self._interp = LinearNDInterpolator(points, values, fill_value=np.nan)
            self.lo, self.hi = points.min(axis=0), points.max(axis=0)
            self.is_grid = False

    def __call__(self, query: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Interpolate at (k, 3) finger-frame points.

        Returns
        -------
        force : (k, 3) float
            N; 0 where not inside or without usable data.
        inside : (k,) bool
            Within the field's points.
        usable : (k,) float
            Share of the interpolation weight on usable nodes (0 outside).
        failed : (k,) float
            Share on penetrated nodes (0 outside).
        """
        query = np.asarray(query, dtype=float)
        out = np.full((len(query), 5), np.nan)
        boxed = np.all((query >= self.lo - GEOMETRY_TOLERANCE_M) & (query <= self.hi + GEOMETRY_TOLERANCE_M), axis=1)
        if boxed.any():
            clipped = np.clip(query[boxed], self.lo, self.hi)
            out[boxed] = self._interp(clipped)
        inside = ~np.isnan(out[:, 0])
        out[~inside] = 0.0
        usable = out[:, 3]
        with np.errstate(invalid="ignore", divide="ignore"):
            force = np.where(usable[:, None] > NODE_WEIGHT_EPS, out[:, :3] / usable[:, None], 0.0)
        return force, inside, usable, out[:, 4]


def rest_overlap(finger: FingerDesign, local_points: np.ndarray, object_radius: float) -> np.ndarray:
    """(n,) bool: a sphere at these finger-frame points overlaps the finger in its rest pose.

    Exact distances to each phalanx's shape (cylinder, capsule with its caps,
    box) in the rest pose (joint angles ``rest``); overlap deeper than
    :data:`REST_OVERLAP_DEPTH_M` counts, as in the field engine's start check.
    """
    q = np.asarray(local_points, dtype=float)
    hit = np.zeros(len(q), dtype=bool)
    angle, origin = 0.0, np.zeros(3)
    for phalanx, joint in zip(finger.phalanges, finger.joints):
        angle += joint.rest
        c, s = np.cos(angle), np.sin(angle)
        axis_z = np.array([s, 0.0, c])  # the phalanx axis (rotation about +y)
        axis_x = np.array([c, 0.0, -s])
        rel = q - origin
        along = rel @ axis_z
        across_x = rel @ axis_x
        across_y = rel[:, 1]
        length = phalanx.length
        if phalanx.shape == "box":
            assert phalanx.depth is not None and phalanx.width is not None  # Phalanx validates its sizes
            dx = np.maximum(np.abs(across_x) - 0.5 * phalanx.depth, 0.0)
            dy = np.maximum(np.abs(across_y) - 0.5 * phalanx.width, 0.0)
            dz = np.maximum(np.abs(along - 0.5 * length) - 0.5 * length, 0.0)
            distance = np.sqrt(dx**2 + dy**2 + dz**2)
        elif phalanx.shape == "capsule":
            assert phalanx.diameter is not None
            t = np.clip(along, 0.0, length)
            distance = np.maximum(np.linalg.norm(rel - t[:, None] * axis_z, axis=1) - 0.5 * phalanx.diameter, 0.0)
        else:
            assert phalanx.diameter is not None
            radial = np.maximum(np.hypot(across_x, across_y) - 0.5 * phalanx.diameter, 0.0)
            axial = np.maximum(np.abs(along - 0.5 * length) - 0.5 * length, 0.0)
            distance = np.hypot(radial, axial)
        hit |= distance < object_radius - REST_OVERLAP_DEPTH_M
        origin = origin + length * axis_z
    return hit


def _grid_axes(points: np.ndarray) -> tuple[np.ndarray, ...] | None:
    """The axes of a full rectilinear grid through ``points``, or None if they are not one."""
    axes = tuple(np.unique(points[:, k]) for k in range(points.shape[1]))
    if any(len(a) < 2 for a in axes) or np.prod([len(a) for a in axes]) != len(points):
        return None
    seen = np.zeros(tuple(len(a) for a in axes), dtype=bool)
    seen[tuple(np.searchsorted(a, points[:, k]) for k, a in enumerate(axes))] = True
    return axes if seen.all() else None


def field_arrays(finger_field: Any, level: int = -1) -> dict[str, Any]:
    """Points, force at one level, status masks and radius of a finger-frame ForceField.

    Raises
    ------
    DesignError
        If the field is not a single-finger field (``frame`` must be "finger").
    """
    ds = field_dataset(finger_field)
    frame = ds.attrs.get("frame", "finger")
    if frame != "finger":
        raise DesignError("finger_field.frame", frame, 'a single-finger field (frame "finger")')
    n_levels = ds.sizes["level"]
    if not -n_levels <= level < n_levels:
        raise DesignError("level", level, f"a level index in -{n_levels}..{n_levels - 1}")
    status = ds["status"].isel(level=level).values
    failed = status >= STATUS_PENETRATED
    if ds.attrs.get("field_engine") == "statics":
        # The exact statics' step cap is no equilibrium (a rigid contact at a joint's pivot, or at a tangency whose
        # gap has a kink: the force it holds is unbounded, 1e7-1e20 N, or the iterate cycles). MuJoCo's engine caps
        # a settling that still moves a little (its forces are bounded and kept).
        failed |= status == STATUS_STEP_CAPPED
    return {
        "points": ds["points"].transpose("point", "axis").values.astype(float),
        "force": ds["force"].isel(level=level).transpose("point", "axis").values.astype(float),
        "infeasible": status == STATUS_INFEASIBLE_START,
        # penetrated, any code beyond the schema's (a study's engine-error), the exact statics' step cap: no usable data
        "failed": failed,
        "object_radius": float(ds.attrs["object_radius"]),
    }


def superpose(
    finger_field: Any,
    design: HandDesign,
    hand_points: np.ndarray,
    *,
    level: int = -1,
    interpolator: FingerFieldInterpolator | None = None,
) -> SuperposedField:
    """Place one finger's field at each finger of ``design`` and sum it at ``hand_points``.

    Parameters
    ----------
    finger_field : ForceField or xarray.Dataset
        A single-finger field (``frame="finger"``): the world frame of
        ``build_model(design, finger=0)``. Its finger must be ``design.finger``.
    design : HandDesign
        The hand: its layout (``design.fingers``) and palm place the copies.
    hand_points : (n, 3) float
        Object centres, m, hand frame.
    level : int
        Tendon level of the field to use (default the last, full actuation).
    interpolator : FingerFieldInterpolator or None
        A prepared interpolator of this field and level, to reuse across layouts.

    Returns
    -------
    SuperposedField
        See the module docstring for the rules at the edges of the data.
    """
    hand_points = np.asarray(hand_points, dtype=float)
    if hand_points.ndim != 2 or hand_points.shape[1] != 3:
        raise DesignError("hand_points", hand_points.shape, "an (n, 3) array of points in m")
    if not np.all(np.isfinite(hand_points)):
        raise DesignError("hand_points", "non-finite values", "finite coordinates in m")
    arrays = field_arrays(finger_field, level)
    radius = arrays["object_radius"]
    if interpolator is None:
        interpolator = FingerFieldInterpolator(arrays["points"], arrays["force"], arrays["infeasible"], arrays["failed"])
    reach_lo, reach_hi = finger_reach_box(design.finger, radius, base_tilt=design.palm.base_tilt)
    transforms = finger_transforms(design)
    n = len(hand_points)
    finger_forces = np.zeros((len(transforms), n, 3))
    outside = np.zeros((n, len(transforms)), dtype=bool)
    infeasible = _cuts_palm(hand_points, design, radius)
    failed = np.zeros(n, dtype=bool)
    patched = np.zeros(n, dtype=bool)
    for i, transform in enumerate(transforms):
        local = transform.inverse().apply(hand_points)
        force, inside, usable, broken = interpolator(local)
        infeasible |= rest_overlap(design.finger, local, radius)
        in_reach = np.all((local >= reach_lo) & (local <= reach_hi), axis=1)
        outside[:, i] = in_reach & ~inside
        lacking = inside & (usable <= MIN_USABLE_WEIGHT)
        failed |= lacking & (broken > NODE_WEIGHT_EPS)
        infeasible |= lacking & ~(broken > NODE_WEIGHT_EPS)
        patched |= inside & ~lacking & (broken > NODE_WEIGHT_EPS)
        finger_forces[i] = transform.apply_vector(force)
    outside &= ~infeasible[:, None]
    failed &= ~infeasible
    valid = ~infeasible & ~failed & ~outside.any(axis=1)
    finger_forces[:, ~valid] = 0.0
    return SuperposedField(
        points=hand_points,
        force=finger_forces.sum(axis=0),
        finger_forces=finger_forces,
        valid=valid,
        infeasible=infeasible,
        failed=failed,
        patched=patched & valid,
        outside=outside,
        object_radius=radius,
    )


def _cuts_palm(hand_points: np.ndarray, design: HandDesign, radius: float) -> np.ndarray:
    """(n,) bool: a sphere at these hand points reaches below the palm's top surface.

    The single-finger model's palm is a plate larger than any finger's reach,
    so the superposed field treats the hand's palm plane the same way, beyond
    the palm disc as well.
    """
    del design  # the plane z = 0 of the hand frame is the palm's top surface for every design
    return hand_points[:, 2] < radius - GEOMETRY_TOLERANCE_M


def grid_axis(lo: float, hi: float, spacing: float, anchor: float) -> np.ndarray:
    """Nodes ``anchor + k * spacing`` covering ``[lo, hi]``, m (one node at or beyond each end)."""
    k0 = int(np.floor((lo - anchor) / spacing + 1e-9))
    k1 = int(np.ceil((hi - anchor) / spacing - 1e-9))
    return anchor + spacing * np.arange(k0, k1 + 1)


def grid_points_from_axes(axes: tuple[np.ndarray, ...]) -> np.ndarray:
    """(prod(len(a)), d) points of the grid with the given axes (first axis slowest)."""
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([m.ravel() for m in mesh])


__all__ = [
    "SuperposedField",
    "FingerFieldInterpolator",
    "superpose",
    "finger_reach_box",
    "rest_overlap",
    "finger_workspace_bounds",
    "field_arrays",
    "field_dataset",
    "grid_axis",
    "grid_points_from_axes",
]
