"""Exact planar kinematics of a finger and exact sphere/palm gaps with their derivatives.

Every joint axis of a finger is the finger frame's +y, so the chain moves in
the x-z plane. Phalanx ``j`` has the absolute angle
``theta_j = -base_tilt + q_0 + ... + q_j`` about +y (``base_tilt`` is
:attr:`handeval.design.types.Palm.base_tilt`, the base's tilt away from the
palm axis; it is a constant, so no derivative changes); its local z axis is ``ez = (sin theta, 0, cos theta)`` and its local
x axis ``ex = (cos theta, 0, -sin theta)`` (x, y, z components), so a positive
angle curls the finger towards +x. Its joint sits at
``o_j = sum_{m<j} L_m ez_m`` and its geom spans local z from 0 to ``L_j``, as in
:func:`handeval.model.build._add_phalanx_geom`.

A gap is a function of the joint angles ``q`` (n,) rad. Each evaluation
returns the gap (m), its gradient (n,) m/rad and its Hessian (n, n) m/rad^2,
all exact (closed form, no finite differences). Every function works on a
batch of P poses (and sphere centres) at once: arrays carry a leading (P,) axis. The sphere gap is the exact
distance from the sphere centre to the phalanx's solid minus the sphere
radius (capsule = segment swept sphere, cylinder = finite cylinder with flat
ends, box = oriented box); it is computed in the phalanx frame, where the
centre has coordinates ``(u, y, w)``, and the chain rule carries it to ``q``.
"""

from __future__ import annotations

import dataclasses
import numpy as np

from handeval.design.types import HandDesign

# Below this distance (m) from the phalanx's core the sphere centre sits on a
# singular point of the distance function (deep inside the finger); the normal
# is then chosen arbitrarily and the Hessian term is dropped.
_SINGULAR_DISTANCE = 1e-12


@dataclasses.dataclass(frozen=True)
class FingerGeometry:
    """The numbers of a finger that the statics need, as arrays.

    Attributes
    ----------
    lengths : (n,) float, m
    shapes : tuple of str, one of "capsule", "cylinder", "box" per phalanx
    half_depth : (n,) float, m
        Radius of a capsule or cylinder, half the box depth (local x).
    half_width : (n,) float, m
        Radius of a capsule or cylinder, half the box width (local y).
    stiffness, springref, pulley_radii, lower, upper, rest : (n,) float
        N*m/rad, rad, m, rad, rad, rad.
    palm_height : float, m
        The palm is the plane z = -palm_height of the finger frame.
    base_tilt : float, rad
        The base's tilt away from the palm axis: phalanx angles start at ``-base_tilt``.
    reach : (n,) float, m
        An upper bound on the distance from joint k to any point of the finger
        distal to it: a step dq moves no point of the finger by more than
        ``sum_k |dq_k| reach_k``.
    """

    lengths: np.ndarray
    shapes: tuple[str, ...]
    half_depth: np.ndarray
    half_width: np.ndarray
    stiffness: np.ndarray
    springref: np.ndarray
    pulley_radii: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    rest: np.ndarray
    palm_height: float
    reach: np.ndarray
    base_tilt: float = 0.0

    @property
    def n(self) -> int:
        return len(self.lengths)

    @classmethod
    def from_design(cls, design: HandDesign) -> "FingerGeometry":
        finger = design.finger
        lengths = np.array([p.length for p in finger.phalanges], dtype=float)
        half_depth = np.array([p.half_depth for p in finger.phalanges], dtype=float)
        half_width = np.array([p.half_width for p in finger.phalanges], dtype=float)
        corner = np.sqrt(half_depth**2 + half_width**2)
        tail = np.cumsum(lengths[::-1])[::-1]
        reach = tail + corner.max()
        return cls(
            lengths=lengths,
            shapes=tuple(p.shape for p in finger.phalanges),
            half_depth=half_depth,
            half_width=half_width,
            stiffness=np.array([j.stiffness for j in finger.joints], dtype=float),
            springref=np.array([j.springref for j in finger.joints], dtype=float),
            pulley_radii=finger.pulley_radii.astype(float),
            lower=finger.lower_limits.astype(float),
            upper=finger.upper_limits.astype(float),
            rest=finger.rest_pose.astype(float),
            palm_height=float(design.palm.base_height),
            reach=reach,
            base_tilt=float(design.palm.base_tilt),
        )


@dataclasses.dataclass
class Kinematics:
    """Planar kinematics of P poses; vectors are (x, z) pairs.

    Attributes
    ----------
    theta : (P, n) absolute phalanx angles, rad
    ez, ex : (P, n, 2) local z and x axes of each phalanx
    origin : (P, n + 1, 2) joint positions (the last one is the fingertip), m
    sum_ex : (P, n + 1, 2) ``sum_{m<j} L_m ex_m``, m
    """

    theta: np.ndarray
    ez: np.ndarray
    ex: np.ndarray
    origin: np.ndarray
    sum_ex: np.ndarray


def kinematics(geometry: FingerGeometry, q: np.ndarray) -> Kinematics:
    """Forward kinematics of the planar chain at joint angles ``q`` (P, n) rad."""
    theta = np.cumsum(q, axis=1) - geometry.base_tilt
    s, c = np.sin(theta), np.cos(theta)
    ez = np.stack([s, c], axis=2)
    ex = np.stack([c, -s], axis=2)
    P, n = q.shape
    origin = np.zeros((P, n + 1, 2))
    np.cumsum(geometry.lengths[:, None] * ez, axis=1, out=origin[:, 1:])
    sum_ex = np.zeros((P, n + 1, 2))
    np.cumsum(geometry.lengths[:, None] * ex, axis=1, out=sum_ex[:, 1:])
    return Kinematics(theta, ez, ex, origin, sum_ex)


def _safe(x: np.ndarray) -> np.ndarray:
    """x, with values below the singular distance raised to it (for use as a divisor)."""
    return np.maximum(x, _SINGULAR_DISTANCE)


def _capsule_distance(length: float, radius: float, u, y, w):
    t = np.clip(w, 0.0, length)
    dw = w - t
    s = np.sqrt(u * u + y * y + dw * dw)
    ss = _safe(s)
    singular = s < _SINGULAR_DISTANCE
    nu = np.where(singular, 1.0, u / ss)
    ny, nw = y / ss, dw / ss
    interior = (w > 0.0) & (w < length)
    duu = np.where(singular, 0.0, (1.0 - nu * nu) / ss)
    duw = -nu * nw / ss
    dww = np.where(interior | singular, 0.0, (1.0 - nw * nw) / ss)
    return s - radius, nu, ny, nw, duu, duw, dww


def _cylinder_distance(length: float, radius: float, u, y, w):
    r = np.sqrt(u * u + y * y)
    rs = _safe(r)
    r_u = np.where(r < _SINGULAR_DISTANCE, 1.0, u / rs)
    r_y = y / rs
    r_uu = y * y / (rs * rs * rs)
    within = (w >= 0.0) & (w <= length)
    outside_radius = r >= radius
    zero = np.zeros_like(u)
    # side: D = r - radius
    side = (r - radius, r_u, r_y, zero, r_uu, zero, zero)
    # flat end: D = |e|
    e = np.where(w < 0.0, w, w - length)
    sign_e = np.where(e < 0.0, -1.0, 1.0)
    cap = (np.abs(e), zero, zero, sign_e, zero, zero, zero)
    # rim: D = sqrt((r - radius)^2 + e^2)
    a = r - radius
    d = _safe(np.sqrt(a * a + e * e))
    d3 = d * d * d
    d_r, d_e = a / d, e / d
    rim = (d, d_r * r_u, d_r * r_y, d_e, (e * e / d3) * r_u * r_u + d_r * r_uu, (-a * e / d3) * r_u, a * a / d3)
    # inside (deep penetration): the nearest of the side and the two flat ends
    depth_side, depth_low, depth_high = radius - r, w, length - w
    by_side = depth_side <= np.minimum(depth_low, depth_high)
    by_low = ~by_side & (depth_low <= depth_high)
    inside = (
        -np.where(by_side, depth_side, np.where(by_low, depth_low, depth_high)),
        np.where(by_side, r_u, 0.0),
        np.where(by_side, r_y, 0.0),
        np.where(by_side, 0.0, np.where(by_low, -1.0, 1.0)),
        zero,
        zero,
        zero,
    )
    region = np.where(within, np.where(outside_radius, 0, 3), np.where(outside_radius, 2, 1))
    return tuple(np.choose(region, choices) for choices in zip(side, cap, rim, inside))


def _box_distance(length: float, half_depth: float, half_width: float, u, y, w):
    half = np.array([half_depth, half_width, 0.5 * length])
    rel = np.stack([u, y, w - 0.5 * length], axis=-1)
    diff = rel - np.clip(rel, -half, half)
    d = np.sqrt(np.sum(diff * diff, axis=-1))
    outside = d > 0.0
    ds = _safe(d)
    n = diff / ds[..., None]
    free = diff != 0.0
    nu, ny, nw = n[..., 0], n[..., 1], n[..., 2]
    # inside: the face of least penetration
    excess = np.abs(rel) - half
    face = np.argmax(excess, axis=-1)
    depth = np.take_along_axis(excess, face[..., None], axis=-1)[..., 0]
    sign = np.where(np.take_along_axis(rel, face[..., None], axis=-1)[..., 0] < 0.0, -1.0, 1.0)
    return (
        np.where(outside, d, depth),
        np.where(outside, nu, np.where(face == 0, sign, 0.0)),
        np.where(outside, ny, np.where(face == 1, sign, 0.0)),
        np.where(outside, nw, np.where(face == 2, sign, 0.0)),
        np.where(outside, (free[..., 0] - nu * nu) / ds, 0.0),
        np.where(outside, -nu * nw / ds, 0.0),
        np.where(outside, (free[..., 2] - nw * nw) / ds, 0.0),
    )


def local_distance(geometry: FingerGeometry, j: int, u: np.ndarray, y: np.ndarray, w: np.ndarray):
    """Distance from points (u, y, w) of phalanx j's frame to the phalanx solid.

    Parameters
    ----------
    u, y, w : (P,) coordinates, m

    Returns
    -------
    ``(D, Du, Dy, Dw, Duu, Duw, Dww)``, each (P,): the distance (m, negative
    inside), its gradient and the (u, w) block of its Hessian (1/m).
    """
    shape = geometry.shapes[j]
    length, half_depth = float(geometry.lengths[j]), float(geometry.half_depth[j])
    if shape == "capsule":
        return _capsule_distance(length, half_depth, u, y, w)
    if shape == "cylinder":
        return _cylinder_distance(length, half_depth, u, y, w)
    return _box_distance(length, half_depth, float(geometry.half_width[j]), u, y, w)


@dataclasses.dataclass
class SphereGaps:
    """Gaps between each phalanx and the sphere, for P poses.

    Attributes
    ----------
    gap : (P, n) m
    grad : (P, n, n) m/rad, [p, j] = d gap_j / dq
    hess : (P, n, n, n) m/rad^2
    normal : (P, n, 3) unit vectors from the phalanx's nearest point to the sphere centre
    point : (P, n, 3) the nearest point of each phalanx, m
    """

    gap: np.ndarray
    grad: np.ndarray
    hess: np.ndarray
    normal: np.ndarray
    point: np.ndarray


def sphere_gaps(
    geometry: FingerGeometry, kin: Kinematics, centers: np.ndarray, radius: float, *, hessian: bool = True
) -> SphereGaps:
    """Exact gaps (m) between every phalanx and a sphere, with derivatives in q.

    Parameters
    ----------
    kin : kinematics of P poses
    centers : (P, 3) sphere centres in the finger frame, m
    radius : sphere radius, m
    hessian : compute the Hessians (otherwise they are zero)
    """
    n = geometry.n
    ex, ez = kin.ex, kin.ez
    v = centers[:, None, [0, 2]] - kin.origin[:, :n]
    u = np.einsum("pja,pja->pj", v, ex)
    w = np.einsum("pja,pja->pj", v, ez)
    y = centers[:, 1]
    local = np.stack([np.stack(local_distance(geometry, j, u[:, j], y, w[:, j]), axis=1) for j in range(n)], axis=2)
    D, Du, Dy, Dw, Duu, Duw, Dww = (local[:, i] for i in range(7))  # each (P, n)
    normal = np.empty(D.shape + (3,))
    normal[..., 0] = Du * ex[..., 0] + Dw * ez[..., 0]
    normal[..., 1] = Dy
    normal[..., 2] = Du * ex[..., 1] + Dw * ez[..., 1]
    point = centers[:, None, :] - D[..., None] * normal
    # d(u, w)/dq_k for k <= j, with E[p, j, k] = sum_{m=k}^{j-1} L_m ex_m
    moves = _LOWER[n]
    E = kin.sum_ex[:, :n, None, :] - kin.sum_ex[:, None, :n, :]
    e_ex = np.einsum("pjka,pja->pjk", E, ex)
    e_ez = np.einsum("pjka,pja->pjk", E, ez)
    gu = np.where(moves, -e_ex - w[..., None], 0.0)
    gw = np.where(moves, -e_ez + u[..., None], 0.0)
    grad = Du[..., None] * gu + Dw[..., None] * gw
    if hessian:
        # F[p, j, m] = o_j - o_m = sum_{i=m}^{j-1} L_i ez_i, taken at m = max(k, l)
        F = kin.origin[:, :n, None, :] - kin.origin[:, None, :n, :]
        top = _TOP[n]
        f_ex = np.einsum("pjma,pja->pjm", F, ex)[:, :, top]
        f_ez = np.einsum("pjma,pja->pjm", F, ez)[:, :, top]
        huu = f_ex + e_ez[..., :, None] + e_ez[..., None, :] - u[..., None, None]
        hww = f_ez - e_ex[..., :, None] - e_ex[..., None, :] - w[..., None, None]
        gu_k, gu_l = gu[..., :, None], gu[..., None, :]
        gw_k, gw_l = gw[..., :, None], gw[..., None, :]
        hess = (
            Duu[..., None, None] * gu_k * gu_l
            + Duw[..., None, None] * (gu_k * gw_l + gw_k * gu_l)
            + Dww[..., None, None] * gw_k * gw_l
            + Du[..., None, None] * huu
            + Dw[..., None, None] * hww
        )
        hess = np.where(_PAIR_MASK[n], hess, 0.0)
    else:
        hess = np.zeros(grad.shape + (n,))
    return SphereGaps(D - radius, grad, hess, normal, point)


class _TopIndex(dict):
    """n -> (n, n) array of max(k, l), built on first use."""

    def __missing__(self, n: int) -> np.ndarray:
        k = np.arange(n)
        self[n] = value = np.maximum.outer(k, k)
        return value


class _LowerMask(dict):
    """n -> (n, n) bool, [j, k] true when joint k moves phalanx j (k <= j)."""

    def __missing__(self, n: int) -> np.ndarray:
        self[n] = value = np.tri(n, dtype=bool)
        return value


class _PairMask(dict):
    """n -> (n, n, n) bool, [j, k, l] true when joints k and l both move phalanx j."""

    def __missing__(self, n: int) -> np.ndarray:
        m = _LOWER[n]
        self[n] = value = m[:, :, None] & m[:, None, :]
        return value


_TOP = _TopIndex()
_LOWER = _LowerMask()
_PAIR_MASK = _PairMask()


@dataclasses.dataclass(frozen=True)
class PalmPoints:
    """The material points of the finger that can touch the palm plane.

    A capsule touches the plane with its end spheres (offset = radius); a
    cylinder or box, whose outline in the x-z plane is a rectangle, with the
    rectangle's corners (offset 0).

    Attributes
    ----------
    phalanx : (m,) int
    local : (m, 2) (u, w) in the phalanx frame, m
    offset : (m,) m
    """

    phalanx: np.ndarray
    local: np.ndarray
    offset: np.ndarray

    @classmethod
    def from_geometry(cls, geometry: FingerGeometry) -> "PalmPoints":
        rows: dict[tuple[int, float, float], float] = {}
        for j in range(geometry.n):
            L, hx = float(geometry.lengths[j]), float(geometry.half_depth[j])
            if geometry.shapes[j] == "capsule":
                # The distal end of phalanx j is the proximal end of phalanx j + 1: keep the larger ball.
                for key in ((j, 0.0, 0.0), (j, 0.0, L)):
                    if key[2] == 0.0 and j > 0 and geometry.shapes[j - 1] == "capsule":
                        prev = (j - 1, 0.0, float(geometry.lengths[j - 1]))
                        rows[prev] = max(rows[prev], hx)
                        continue
                    rows[key] = hx
            else:
                for uu in (-hx, hx):
                    for ww in (0.0, L):
                        rows[(j, uu, ww)] = 0.0
        keys = list(rows)
        # Points on the base joint's axis never move: they carry no constraint.
        keep = [i for i, key in enumerate(keys) if not (key[0] == 0 and key[1] == 0.0 and key[2] == 0.0)]
        return cls(
            phalanx=np.array([keys[i][0] for i in keep], dtype=int),
            local=np.array([[keys[i][1], keys[i][2]] for i in keep], dtype=float).reshape(-1, 2),
            offset=np.array([rows[keys[i]] for i in keep], dtype=float),
        )


def palm_gaps(
    geometry: FingerGeometry, points: PalmPoints, kin: Kinematics, *, hessian: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gaps (m) between the palm plane z = -palm_height and the finger's palm points.

    Returns ``(gap (P, m), grad (P, m, n) m/rad, hess (P, m, n, n) m/rad^2)``.
    """
    n = geometry.n
    j = points.phalanx
    up, wp = points.local[:, 0], points.local[:, 1]
    ex_z, ez_z = kin.ex[:, j, 1], kin.ez[:, j, 1]  # (P, m)
    gap = kin.origin[:, j, 1] + up * ex_z + wp * ez_z + geometry.palm_height - points.offset
    moves = np.arange(n)[None, :] <= j[:, None]  # (m, n): joint k moves point i
    grad = kin.sum_ex[:, j, 1][..., None] - kin.sum_ex[:, None, :n, 1] + (wp * ex_z - up * ez_z)[..., None]
    grad = np.where(moves, grad, 0.0)
    if not hessian:
        return gap, grad, np.zeros(grad.shape + (n,))
    top = _TOP[n]
    hess = kin.origin[:, None, :n, 1][:, :, top] - kin.origin[:, j, 1][..., None, None]
    hess = hess - (up * ex_z + wp * ez_z)[..., None, None]
    hess = np.where(moves[:, :, None] & moves[:, None, :], hess, 0.0)
    return gap, grad, hess
