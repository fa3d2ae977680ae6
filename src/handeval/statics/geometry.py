"""Exact planar kinematics of a finger and exact sphere/palm gaps with their derivatives.

Every joint axis of a finger is the finger frame's +y, so the chain moves in
the x-z plane. Phalanx ``j`` has the absolute angle ``theta_j = q_0 + ... + q_j``
about +y; its local z axis is ``ez = (sin theta, 0, cos theta)`` and its local
x axis ``ex = (cos theta, 0, -sin theta)`` (x, y, z components), so a positive
angle curls the finger towards +x. Its joint sits at
``o_j = sum_{m<j} L_m ez_m`` and its geom spans local z from 0 to ``L_j``, as in
:func:`handeval.model.build._add_phalanx_geom`.

A gap is a function of the joint angles ``q`` (n,) rad. Each evaluation
returns the gap (m), its gradient (n,) m/rad and its Hessian (n, n) m/rad^2,
all exact (closed form, no finite differences). The sphere gap is the exact
distance from the sphere centre to the phalanx's solid minus the sphere
radius (capsule = segment swept sphere, cylinder = finite cylinder with flat
ends, box = oriented box); it is computed in the phalanx frame, where the
centre has coordinates ``(u, y, w)``, and the chain rule carries it to ``q``.
"""

from __future__ import annotations

import dataclasses
import math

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
        )


@dataclasses.dataclass
class Kinematics:
    """Planar kinematics at one pose; vectors are (x, z) pairs.

    Attributes
    ----------
    theta : (n,) absolute phalanx angles, rad
    ez, ex : (n, 2) local z and x axes of each phalanx
    origin : (n + 1, 2) joint positions (the last one is the fingertip), m
    sum_ex : (n + 1, 2) ``sum_{m<j} L_m ex_m``, m
    """

    theta: np.ndarray
    ez: np.ndarray
    ex: np.ndarray
    origin: np.ndarray
    sum_ex: np.ndarray


def kinematics(geometry: FingerGeometry, q: np.ndarray) -> Kinematics:
    """Forward kinematics of the planar chain at joint angles ``q`` (n,) rad."""
    theta = np.cumsum(q)
    s, c = np.sin(theta), np.cos(theta)
    ez = np.stack([s, c], axis=1)
    ex = np.stack([c, -s], axis=1)
    origin = np.zeros((geometry.n + 1, 2))
    np.cumsum(geometry.lengths[:, None] * ez, axis=0, out=origin[1:])
    sum_ex = np.zeros((geometry.n + 1, 2))
    np.cumsum(geometry.lengths[:, None] * ex, axis=0, out=sum_ex[1:])
    return Kinematics(theta, ez, ex, origin, sum_ex)


def _local_distance(shape: str, length: float, half_depth: float, half_width: float, u: float, y: float, w: float):
    """Distance from the point (u, y, w) of a phalanx frame to the phalanx solid.

    Returns ``(D, Du, Dy, Dw, Duu, Duw, Dww)``: the distance (m, negative
    inside), its gradient and the (u, w) block of its Hessian (1/m).
    """
    if shape == "capsule":
        t = min(max(w, 0.0), length)
        dw = w - t
        s = math.sqrt(u * u + y * y + dw * dw)
        if s < _SINGULAR_DISTANCE:
            return s - half_depth, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0
        nu, ny, nw = u / s, y / s, dw / s
        if 0.0 < w < length:
            return s - half_depth, nu, ny, 0.0, (1.0 - nu * nu) / s, 0.0, 0.0
        return s - half_depth, nu, ny, nw, (1.0 - nu * nu) / s, -nu * nw / s, (1.0 - nw * nw) / s
    if shape == "cylinder":
        rho = half_depth
        r = math.sqrt(u * u + y * y)
        if 0.0 <= w <= length:
            if r >= rho:  # side
                if r < _SINGULAR_DISTANCE:
                    return r - rho, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0
                return r - rho, u / r, y / r, 0.0, y * y / (r * r * r), 0.0, 0.0
            # inside: the nearest of the side and the two flat ends
            depth_side, depth_low, depth_high = rho - r, w, length - w
            if depth_side <= min(depth_low, depth_high):
                nu, ny = (u / r, y / r) if r > _SINGULAR_DISTANCE else (1.0, 0.0)
                return -depth_side, nu, ny, 0.0, 0.0, 0.0, 0.0
            if depth_low <= depth_high:
                return -depth_low, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0
            return -depth_high, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0
        e = w if w < 0.0 else w - length
        if r <= rho:  # flat end
            return abs(e), 0.0, 0.0, math.copysign(1.0, e), 0.0, 0.0, 0.0
        a = r - rho  # rim
        d = math.sqrt(a * a + e * e)
        d_r, d_e = a / d, e / d
        d3 = d * d * d
        r_u, r_y, r_uu = u / r, y / r, y * y / (r * r * r)
        duu = (e * e / d3) * r_u * r_u + d_r * r_uu
        return d, d_r * r_u, d_r * r_y, d_e, duu, (-a * e / d3) * r_u, a * a / d3
    # box, centred at w = length / 2
    half = (half_depth, half_width, 0.5 * length)
    rel = (u, y, w - 0.5 * length)
    diff = [0.0, 0.0, 0.0]
    outside = False
    for i in range(3):
        if rel[i] > half[i]:
            diff[i] = rel[i] - half[i]
            outside = True
        elif rel[i] < -half[i]:
            diff[i] = rel[i] + half[i]
            outside = True
    if not outside:
        excess = [abs(rel[i]) - half[i] for i in range(3)]
        i = int(np.argmax(excess))
        grad = [0.0, 0.0, 0.0]
        grad[i] = math.copysign(1.0, rel[i])
        return excess[i], grad[0], grad[1], grad[2], 0.0, 0.0, 0.0
    d = math.sqrt(diff[0] ** 2 + diff[1] ** 2 + diff[2] ** 2)
    nu, ny, nw = diff[0] / d, diff[1] / d, diff[2] / d
    free_u = 1.0 if diff[0] != 0.0 else 0.0
    free_w = 1.0 if diff[2] != 0.0 else 0.0
    return d, nu, ny, nw, (free_u - nu * nu) / d, -nu * nw / d, (free_w - nw * nw) / d


@dataclasses.dataclass
class SphereGaps:
    """Gaps between each phalanx and the sphere at one pose.

    Attributes
    ----------
    gap : (n,) m
    grad : (n, n) m/rad, row j = d gap_j / dq
    hess : (n, n, n) m/rad^2
    normal : (n, 3) unit vectors from the phalanx's nearest point to the sphere centre
    point : (n, 3) the nearest point of each phalanx, m
    """

    gap: np.ndarray
    grad: np.ndarray
    hess: np.ndarray
    normal: np.ndarray
    point: np.ndarray


def sphere_gaps(
    geometry: FingerGeometry, kin: Kinematics, center: np.ndarray, radius: float, *, hessian: bool = True
) -> SphereGaps:
    """Exact gaps (m) between every phalanx and a sphere, with derivatives in q.

    Parameters
    ----------
    center : (3,) sphere centre in the finger frame, m
    radius : sphere radius, m
    hessian : compute the Hessians (otherwise they are zero)
    """
    n = geometry.n
    gap = np.empty(n)
    grad = np.zeros((n, n))
    hess = np.zeros((n, n, n))
    normal = np.empty((n, 3))
    point = np.empty((n, 3))
    cxz = np.array([center[0], center[2]])
    y = float(center[1])
    for j in range(n):
        ex, ez = kin.ex[j], kin.ez[j]
        v = cxz - kin.origin[j]
        u = float(v @ ex)
        w = float(v @ ez)
        D, Du, Dy, Dw, Duu, Duw, Dww = _local_distance(
            geometry.shapes[j], float(geometry.lengths[j]), float(geometry.half_depth[j]),
            float(geometry.half_width[j]), u, y, w,
        )
        gap[j] = D - radius
        nx = Du * ex[0] + Dw * ez[0]
        nz = Du * ex[1] + Dw * ez[1]
        normal[j] = (nx, Dy, nz)
        point[j] = center - D * normal[j]
        # d(u, w)/dq_k for k <= j; E_k = sum_{m=k}^{j-1} L_m ex_m
        E = kin.sum_ex[j] - kin.sum_ex[: j + 1]
        e_ex = E @ ex
        e_ez = E @ ez
        gu = -e_ex - w
        gw = -e_ez + u
        grad[j, : j + 1] = Du * gu + Dw * gw
        if hessian:
            F = kin.origin[j] - kin.origin[: j + 1]  # F_p = sum_{m=p}^{j-1} L_m ez_m
            f_ex = F @ ex
            f_ez = F @ ez
            k = np.arange(j + 1)
            top = np.maximum.outer(k, k)
            huu = f_ex[top] + (e_ez[:, None] + e_ez[None, :]) - u
            hww = f_ez[top] - (e_ex[:, None] + e_ex[None, :]) - w
            block = (
                Duu * np.outer(gu, gu)
                + Duw * (np.outer(gu, gw) + np.outer(gw, gu))
                + Dww * np.outer(gw, gw)
                + Du * huu
                + Dw * hww
            )
            hess[j, : j + 1, : j + 1] = block
    return SphereGaps(gap, grad, hess, normal, point)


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

    Returns ``(gap (m,), grad (m, n) m/rad, hess (m, n, n) m/rad^2)``.
    """
    n = geometry.n
    j = points.phalanx
    up, wp = points.local[:, 0], points.local[:, 1]
    ex_z, ez_z = kin.ex[j, 1], kin.ez[j, 1]
    gap = kin.origin[j, 1] + up * ex_z + wp * ez_z + geometry.palm_height - points.offset
    k = np.arange(n)
    moves = k[None, :] <= j[:, None]  # (m, n): joint k moves point i
    grad = (kin.sum_ex[j, 1][:, None] - kin.sum_ex[k, 1][None, :]) - (up * ez_z)[:, None] + (wp * ex_z)[:, None]
    grad = np.where(moves, grad, 0.0)
    if not hessian:
        return gap, grad, np.zeros((len(j), n, n))
    top = np.maximum.outer(k, k)
    hess = -(kin.origin[j, 1][:, None, None] - kin.origin[top, 1][None]) - (up * ex_z + wp * ez_z)[:, None, None]
    hess = np.where(moves[:, :, None] & moves[:, None, :], hess, 0.0)
    return gap, grad, hess
