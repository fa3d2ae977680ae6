"""Full hand versus superposition, and whether a design's fingers can touch each other.

Method 3 with a *fixed* object: the fingers interact only through finger-finger
contact (the object does not move, the palm is static), so the whole-hand
field equals the sum of the single-finger fields wherever no two fingers touch,
up to the interpolation error of re-sampling the finger field onto the hand
points and the settling tolerance. Where fingers touch each other (jamming at
the palm centre when they close, or overlapping at rest) superposition is wrong,
and :func:`superposition_error` measures by how much.
"""

from __future__ import annotations

import math

from dataclasses import dataclass

import mujoco
import numpy as np

from handeval.design.types import HandDesign
from handeval.model.build import build_model, fingers_touch_at_rest


def fingers_interfere(design: HandDesign, *, samples: int = 21) -> bool:
    """True if two fingers touch each other at rest or anywhere while all close together.

    Every finger follows the same free closing path (no object): joint angles
    ``rest + lam * (upper - rest)`` for ``lam`` in ``[0, 1]`` (``samples``
    values), the path of identical fingers under equal tendon tension up to
    their limits. :func:`handeval.model.fingers_touch_at_rest` is the
    ``lam = 0`` case; a study flags designs for which this returns True, where
    superposition does not hold.
    """
    model = build_model(design, allow_finger_contact=True)
    if fingers_touch_at_rest(model, design):
        return True
    data = mujoco.MjData(model)
    rest = np.tile(design.finger.rest_pose, design.n_fingers)
    upper = np.tile(design.finger.upper_limits, design.n_fingers)
    names = [model.geom(g).name for g in range(model.ngeom)]
    owner = [name.split("_")[0] if name.startswith("f") and "_g" in name else None for name in names]
    for lam in np.linspace(0.0, 1.0, samples):
        data.qpos[: len(rest)] = rest + lam * (upper - rest)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        for contact in data.contact[: data.ncon]:
            a, b = owner[contact.geom[0]], owner[contact.geom[1]]
            if a is not None and b is not None and a != b and contact.dist < 0:
                return True
    return False


@dataclass
class SuperpositionError:
    """Whole-hand field against the superposed single-finger field at the same hand points.

    Attributes
    ----------
    points : (n, 3) float, m, hand frame
    full_force, superposed_force : (n, 3) float, N
    valid : (n,) bool: both fields usable at the point
    relative_difference : (n,) float: |F_full - F_sup| / max(|F_full|, |F_sup|), NaN where
        both are below ``force_floor`` or the point is not valid
    force_floor : float, N: 1e-3 of the largest force (forces below it count as zero)
    median, p95 : float: of ``relative_difference`` over its finite entries
    full_volume, superposed_volume : float, m^3: acquisition-region volumes
    volume_jaccard : float: overlap of the two regions (element volume)
    fingers_interfere : bool: see :func:`fingers_interfere`
    """

    points: np.ndarray
    full_force: np.ndarray
    superposed_force: np.ndarray
    valid: np.ndarray
    relative_difference: np.ndarray
    force_floor: float
    median: float
    p95: float
    max_abs_difference: float
    full_volume: float
    superposed_volume: float
    volume_jaccard: float
    fingers_interfere: bool

    @property
    def volume_difference(self) -> float:
        """(superposed - full) / full, or NaN when the full region is empty."""
        return (self.superposed_volume - self.full_volume) / self.full_volume if self.full_volume > 0 else float("nan")

    def summary(self) -> dict[str, float | int | bool]:
        return {
            "points": int(len(self.points)),
            "valid_points": int(self.valid.sum()),
            "compared_points": int(np.isfinite(self.relative_difference).sum()),
            "median_relative_difference": self.median,
            "p95_relative_difference": self.p95,
            "max_abs_difference_N": self.max_abs_difference,
            "full_volume_m3": self.full_volume,
            "superposed_volume_m3": self.superposed_volume,
            "volume_difference": self.volume_difference,
            "volume_jaccard": self.volume_jaccard,
            "fingers_interfere": self.fingers_interfere,
        }


def region_jaccard(a: np.ndarray, b: np.ndarray, volumes: np.ndarray) -> float:
    """Volume-weighted Jaccard index of two element masks on one mesh.

    NaN when both are empty: two empty regions agree on nothing, so there is
    nothing to compare (reports say so; it is never counted as agreement).
    """
    union = float(volumes[a | b].sum())
    return float(volumes[a & b].sum()) / union if union > 0 else math.nan


def finger_points_covering(design: HandDesign, hand_points: np.ndarray, object_radius: float, spacing: float) -> np.ndarray:
    """A finger-frame grid on which a single-finger field superposes onto ``hand_points`` with no gaps.

    Every hand point is mapped into every finger's frame; the grid (nodes at
    ``spacing`` multiples from the finger origin in x and y, and from the
    object resting on the palm in z) covers the bounding box of
    the mapped points that lie inside the finger's workspace
    (:func:`handeval.region.superpose.finger_workspace_bounds`), so no hand
    point is ``outside`` a finger's data. Mapped points beyond the workspace
    contribute zero and need no nodes.

    Parameters
    ----------
    design : HandDesign
    hand_points : (n, 3) float, m, hand frame
    object_radius : float, m
    spacing : float, m

    Returns
    -------
    (m, 3) float, m, finger frame
    """
    from handeval.design.layout import finger_transforms
    from handeval.region.superpose import finger_workspace_bounds, grid_axis, grid_points_from_axes

    lo, hi = finger_workspace_bounds(design, object_radius)
    mapped = np.concatenate([t.inverse().apply(hand_points) for t in finger_transforms(design)])
    inside = np.all((mapped >= lo) & (mapped <= hi), axis=1)
    if not inside.any():
        mapped, inside = np.array([lo, lo + spacing]), np.ones(2, dtype=bool)
    box_lo = np.maximum(mapped[inside].min(axis=0), lo)
    box_hi = np.minimum(mapped[inside].max(axis=0), hi)
    # z nodes start at the object resting on the palm, so hand layers (rotation keeps z) fall on nodes.
    anchors = (0.0, 0.0, object_radius - design.palm.base_height)
    axes = [grid_axis(box_lo[k], max(box_hi[k], box_lo[k] + spacing), spacing, anchors[k]) for k in range(3)]
    return grid_points_from_axes(tuple(np.round(a, 12) for a in axes))


def superposition_error(
    design: HandDesign,
    *,
    object_radius: float,
    hand_points: np.ndarray,
    finger_points: np.ndarray,
    tendon_levels=None,
    engine=None,
    settle=None,
) -> SuperpositionError:
    """Compute ``force_field(design, finger=None)`` and the superposed ``force_field(design, finger=0)``.

    Parameters
    ----------
    design : HandDesign
    object_radius : float, m
    hand_points : (n, 3) float, m, hand frame: where both fields are compared
        (a full rectilinear grid gives the region its Kuhn triangulation)
    finger_points : (m, 3) float, m, finger frame: the single-finger field's points
        (cover :func:`handeval.region.superpose.finger_workspace_bounds`, or use
        :func:`finger_points_covering`)
    tendon_levels, engine, settle
        Passed to :func:`handeval.force_field`.
    """
    from handeval.field import force_field

    hand_points = np.asarray(hand_points, dtype=float)
    kwargs = dict(object_radius=object_radius, tendon_levels=tendon_levels, engine=engine, settle=settle)
    full = force_field(design, points=hand_points, finger=None, **kwargs)
    finger = force_field(design, points=np.asarray(finger_points, dtype=float), finger=0, **kwargs)
    return compare_fields(design, full, finger)


def compare_fields(design: HandDesign, full_field, finger_field, *, triangulation=None, goal: str = "stable") -> SuperpositionError:
    """The superposition error of two computed fields: whole hand against one finger's field superposed.

    Parameters
    ----------
    design : HandDesign
        The hand of ``full_field`` (its layout places the finger field's copies).
    full_field : ForceField
        ``force_field(design, finger=None)`` at the hand points (hand frame).
    finger_field : ForceField
        ``force_field(design, finger=0)``, covering the hand points mapped into
        each finger frame (see :func:`finger_points_covering`).
    triangulation : Triangulation or None
        A mesh of ``full_field``'s points to reuse for the regions.
    goal : str
        The regions' goal (:func:`handeval.region.goal_for`).
    """
    from handeval.region import Triangulation, acquisition_region, goal_for
    from handeval.region.superpose import superpose

    object_radius = float(full_field.dataset.attrs["object_radius"])
    hand_points = full_field.dataset["points"].values
    sup = superpose(finger_field, design, hand_points)
    full_force = full_field.dataset["force"].values[:, -1]
    full_valid = full_field.valid[:, -1]
    valid = full_valid & sup.valid
    scale = max(float(np.linalg.norm(full_force[valid], axis=1).max(initial=0.0)),
                float(np.linalg.norm(sup.force[valid], axis=1).max(initial=0.0)))  # fmt: skip
    floor = 1e-3 * scale
    diff = np.linalg.norm(full_force - sup.force, axis=1)
    size = np.maximum(np.linalg.norm(full_force, axis=1), np.linalg.norm(sup.force, axis=1))
    compared = valid & (size > floor)
    relative = np.full(len(hand_points), np.nan)
    relative[compared] = diff[compared] / size[compared]
    tri = triangulation or Triangulation(hand_points)
    region_goal = goal_for(goal, object_radius)
    region_full = acquisition_region(None, np.where(full_valid[:, None], full_force, 0.0), region_goal, valid=full_valid, triangulation=tri)
    region_sup = acquisition_region(None, sup.force, region_goal, valid=sup.valid, triangulation=tri)
    finite = relative[np.isfinite(relative)]
    return SuperpositionError(
        points=hand_points,
        full_force=full_force,
        superposed_force=sup.force,
        valid=valid,
        relative_difference=relative,
        force_floor=floor,
        median=float(np.median(finite)) if finite.size else float("nan"),
        p95=float(np.percentile(finite, 95)) if finite.size else float("nan"),
        max_abs_difference=float(diff[valid].max(initial=0.0)),
        full_volume=float(region_full.volume),
        superposed_volume=float(region_sup.volume),
        volume_jaccard=region_jaccard(region_full.reaches_goal, region_sup.reaches_goal, tri.volumes),
        fingers_interfere=fingers_interfere(design),
    )
