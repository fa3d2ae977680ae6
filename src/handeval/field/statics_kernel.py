"""The compiled kernel of the exact-statics field engine (numba; imported only when that engine runs).

A point-by-point transcription of :mod:`handeval.statics` (the SQP of
:class:`handeval.statics.solver.FingerStatics`, the gaps of
:mod:`handeval.statics.geometry` and the QP of :mod:`handeval.statics.qp`):
the same steps, the same constants and the same decisions, one point at a
time in compiled loops instead of all points in lock-step NumPy. Each point's
numbers depend on that point's inputs only, so a point gives the same bits
whichever thread, block or batch it is solved in.

Round-off differs from the NumPy reference (sums and small linear solves in
another order), so the two agree to round-off on a converged answer and may
in rare cases take a different branch at a snap-through; the tests compare
them (tests/field/test_statics_engine.py).

Compiled with ``cache=True``: the first call of a fresh installation compiles
(measured in bench/force_field.py) and writes the machine code to numba's
cache (``__pycache__`` beside this file, or numba's user cache directory when
that is not writable; ``NUMBA_CACHE_DIR`` overrides both); later processes load it.

What the compilation costs, and how it is kept down: numba compiles every
jitted function as a library of its own, links its callees' libraries into it
and optimises and generates machine code for the whole again, so each level
of calls repeats the work below it. Hence one entry point (:func:`solve_block`
holds the per-point continuation and the QP's active-set loop; its callees
call at most three levels deeper), helpers with no Python or C wrappers and no
cache files of their own, and element-wise loops instead of array-to-array
slice assignments (``x[:] = y`` compiles numba's general broadcasting code,
seconds per array type). The hot loop allocates nothing: the line search's
accepted trial arrays swap roles with the current ones.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from handeval.statics.qp import DEPENDENCE_TOL, FEASIBILITY_TOL
from handeval.statics.solver import (
    ACCEPT_RESIDUAL,
    AUGMENT_WITHIN_RAD,
    AUGMENTATION_FACTORS,
    CONTACT_FORCE_THRESHOLD,
    GRAZING_GRADIENT,
    LINE_SEARCH_HALVINGS,
    MAX_ITERATIONS,
    NEWTON_ZONE,
    NOISE_STEP,
    STEP_TOLERANCE,
)

# The shape codes of FingerGeometry.shapes.
SHAPE_CODES = {"capsule": 0, "cylinder": 1, "box": 2}

_SINGULAR = 1e-12  # handeval.statics.geometry._SINGULAR_DISTANCE
_F0, _F1, _F2 = AUGMENTATION_FACTORS
_QP_UPDATES = 6  # solve_qp_batch's default
_QP_MAX_CHANGES = 100  # solve_qp's default

# numpy's error model: a division by zero gives inf or nan as in the NumPy reference, never an exception.
# The helpers are compiled only as parts of solve_block (no Python or C entry points of their own, no cache
# files: solve_block's cached machine code holds them); solve_block is the one entry point, cached.
_HELPER_OPTIONS: dict[str, Any] = {"no_cpython_wrapper": True, "no_cfunc_wrapper": True}  # numba options its stubs omit
_jit = njit(nogil=True, error_model="numpy", **_HELPER_OPTIONS)
_entry = njit(cache=True, nogil=True, error_model="numpy")


# -- element-wise copies (numba compiles an array-to-array slice assignment, x[:] = y, into its general
# broadcasting code: seconds of compilation per array type; these loops compile in a fraction of that)
@_jit
def _copy1(dst, src):
    """dst[:] = src for (n,) arrays."""
    for i in range(dst.shape[0]):
        dst[i] = src[i]


@_jit
def _copy2(dst, src):
    """dst[:] = src for (n, k) arrays."""
    for i in range(dst.shape[0]):
        for j in range(dst.shape[1]):
            dst[i, j] = src[i, j]


# -- geometry (handeval.statics.geometry) ------------------------------------------------------------
@_jit
def _local_distance(shape, length, hd, hw, u, y, w, out):
    """The distance from (u, y, w) in a phalanx frame to the phalanx, its gradient and (u, w) Hessian, into out[7]."""
    if shape == 0:  # capsule
        t = min(max(w, 0.0), length)
        dw = w - t
        s = math.sqrt(u * u + y * y + dw * dw)
        ss = max(s, _SINGULAR)
        singular = s < _SINGULAR
        nu = 1.0 if singular else u / ss
        ny, nw = y / ss, dw / ss
        interior = (w > 0.0) and (w < length)
        out[0] = s - hd
        out[1], out[2], out[3] = nu, ny, nw
        out[4] = 0.0 if singular else (1.0 - nu * nu) / ss
        out[5] = -nu * nw / ss
        out[6] = 0.0 if (interior or singular) else (1.0 - nw * nw) / ss
    elif shape == 1:  # cylinder
        r = math.sqrt(u * u + y * y)
        rs = max(r, _SINGULAR)
        r_u = 1.0 if r < _SINGULAR else u / rs
        r_y = y / rs
        r_uu = y * y / (rs * rs * rs)
        within = (w >= 0.0) and (w <= length)
        outside_radius = r >= hd
        if within and outside_radius:  # side
            out[0], out[1], out[2], out[3] = r - hd, r_u, r_y, 0.0
            out[4], out[5], out[6] = r_uu, 0.0, 0.0
        elif within:  # inside
            depth_side, depth_low, depth_high = hd - r, w, length - w
            if depth_side <= min(depth_low, depth_high):
                out[0], out[1], out[2], out[3] = -depth_side, r_u, r_y, 0.0
            elif depth_low <= depth_high:
                out[0], out[1], out[2], out[3] = -depth_low, 0.0, 0.0, -1.0
            else:
                out[0], out[1], out[2], out[3] = -depth_high, 0.0, 0.0, 1.0
            out[4], out[5], out[6] = 0.0, 0.0, 0.0
        else:
            e = w if w < 0.0 else w - length
            if not outside_radius:  # flat end
                out[0], out[1], out[2], out[3] = abs(e), 0.0, 0.0, (-1.0 if e < 0.0 else 1.0)
                out[4], out[5], out[6] = 0.0, 0.0, 0.0
            else:  # rim
                a = r - hd
                d = max(math.sqrt(a * a + e * e), _SINGULAR)
                d3 = d * d * d
                d_r, d_e = a / d, e / d
                out[0], out[1], out[2], out[3] = d, d_r * r_u, d_r * r_y, d_e
                out[4] = (e * e / d3) * r_u * r_u + d_r * r_uu
                out[5] = (-a * e / d3) * r_u
                out[6] = a * a / d3
    else:  # box
        half0, half1, half2 = hd, hw, 0.5 * length
        rel0, rel1, rel2 = u, y, w - 0.5 * length
        diff0 = rel0 - min(max(rel0, -half0), half0)
        diff1 = rel1 - min(max(rel1, -half1), half1)
        diff2 = rel2 - min(max(rel2, -half2), half2)
        d = math.sqrt(diff0 * diff0 + diff1 * diff1 + diff2 * diff2)
        if d > 0.0:
            ds = max(d, _SINGULAR)
            nu, ny, nw = diff0 / ds, diff1 / ds, diff2 / ds
            out[0], out[1], out[2], out[3] = d, nu, ny, nw
            out[4] = ((1.0 if diff0 != 0.0 else 0.0) - nu * nu) / ds
            out[5] = -nu * nw / ds
            out[6] = ((1.0 if diff2 != 0.0 else 0.0) - nw * nw) / ds
        else:
            x0, x1, x2 = abs(rel0) - half0, abs(rel1) - half1, abs(rel2) - half2
            face, depth, side = 0, x0, rel0
            if x1 > depth:
                face, depth, side = 1, x1, rel1
            if x2 > depth:
                face, depth, side = 2, x2, rel2
            sign = -1.0 if side < 0.0 else 1.0
            out[0] = depth
            out[1] = sign if face == 0 else 0.0
            out[2] = sign if face == 1 else 0.0
            out[3] = sign if face == 2 else 0.0
            out[4], out[5], out[6] = 0.0, 0.0, 0.0


@_jit
def _evaluate(geo, palm, center, radius, q, gap, grad, hess, normal, point, kin, local):
    """Gaps (sphere rows, then palm rows), their gradients and Hessians at pose q (n,) for one centre.

    ``kin`` (6, n + 1, 2) is scratch: ez, ex, origin, sum_ex as (x, z) pairs, then per phalanx E.ex, E.ez and d(u, w)/dq; ``local`` (7,) scratch.
    """
    lengths, shapes, half_depth, half_width = geo.lengths, geo.shapes, geo.half_depth, geo.half_width
    n = len(lengths)
    ox, oz, sx, sz = 0.0, 0.0, 0.0, 0.0
    kin[2, 0, 0] = 0.0
    kin[2, 0, 1] = 0.0
    kin[3, 0, 0] = 0.0
    kin[3, 0, 1] = 0.0
    cum = 0.0
    for j in range(n):
        cum += q[j]
        theta = cum - geo.base_tilt
        s, c = math.sin(theta), math.cos(theta)
        kin[0, j, 0], kin[0, j, 1] = s, c
        kin[1, j, 0], kin[1, j, 1] = c, -s
        ox += lengths[j] * s
        oz += lengths[j] * c
        sx += lengths[j] * c
        sz += lengths[j] * -s
        kin[2, j + 1, 0], kin[2, j + 1, 1] = ox, oz
        kin[3, j + 1, 0], kin[3, j + 1, 1] = sx, sz
    cx, cy, cz = center[0], center[1], center[2]
    for j in range(n):
        ezx, ezz = kin[0, j, 0], kin[0, j, 1]
        exx, exz = kin[1, j, 0], kin[1, j, 1]
        vx, vz = cx - kin[2, j, 0], cz - kin[2, j, 1]
        u = vx * exx + vz * exz
        w = vx * ezx + vz * ezz
        _local_distance(shapes[j], lengths[j], half_depth[j], half_width[j], u, cy, w, local)
        D, Du, Dy, Dw, Duu, Duw, Dww = local[0], local[1], local[2], local[3], local[4], local[5], local[6]
        nx = Du * exx + Dw * ezx
        nz = Du * exz + Dw * ezz
        normal[j, 0], normal[j, 1], normal[j, 2] = nx, Dy, nz
        point[j, 0], point[j, 1], point[j, 2] = cx - D * nx, cy - D * Dy, cz - D * nz
        gap[j] = D - radius
        for k in range(j + 1):
            Ex = kin[3, j, 0] - kin[3, k, 0]
            Ez = kin[3, j, 1] - kin[3, k, 1]
            e_ex = Ex * exx + Ez * exz
            e_ez = Ex * ezx + Ez * ezz
            kin[4, k, 0], kin[4, k, 1] = e_ex, e_ez
            gu, gw = -e_ex - w, -e_ez + u
            kin[5, k, 0], kin[5, k, 1] = gu, gw
            grad[j, k] = Du * gu + Dw * gw
        for k in range(j + 1, n):
            grad[j, k] = 0.0
        for k in range(n):
            for col in range(n):
                if k > j or col > j:
                    hess[j, k, col] = 0.0
                    continue
                m = max(k, col)
                Fx = kin[2, j, 0] - kin[2, m, 0]
                Fz = kin[2, j, 1] - kin[2, m, 1]
                f_ex = Fx * exx + Fz * exz
                f_ez = Fx * ezx + Fz * ezz
                gu_k, gw_k = kin[5, k, 0], kin[5, k, 1]
                gu_l, gw_l = kin[5, col, 0], kin[5, col, 1]
                huu = f_ex + kin[4, k, 1] + kin[4, col, 1] - u
                hww = f_ez - kin[4, k, 0] - kin[4, col, 0] - w
                hess[j, k, col] = (
                    Duu * gu_k * gu_l + Duw * (gu_k * gw_l + gw_k * gu_l) + Dww * gw_k * gw_l + Du * huu + Dw * hww
                )
    # palm rows: the plane z = -palm_height
    for i in range(len(palm.phalanx)):
        j = palm.phalanx[i]
        up, wp = palm.local[i, 0], palm.local[i, 1]
        ex_z, ez_z = kin[1, j, 1], kin[0, j, 1]
        row = n + i
        gap[row] = kin[2, j, 1] + up * ex_z + wp * ez_z + geo.palm_height - palm.offset[i]
        for k in range(n):
            grad[row, k] = (kin[3, j, 1] - kin[3, k, 1] + (wp * ex_z - up * ez_z)) if k <= j else 0.0
        for k in range(n):
            for col in range(n):
                if k <= j and col <= j:
                    hess[row, k, col] = kin[2, max(k, col), 1] - kin[2, j, 1] - (up * ex_z + wp * ez_z)
                else:
                    hess[row, k, col] = 0.0


# -- small dense linear algebra ------------------------------------------------------------------------
@_jit
def _lu_solve(M, rhs, size, x):
    """Solve M[:size, :size] x = rhs[:size] by Gaussian elimination with partial pivoting (M, rhs overwritten).

    Returns False for a singular matrix (an exactly zero pivot, as LAPACK's getrf reports it).
    """
    for c in range(size):
        p, best = c, abs(M[c, c])
        for r in range(c + 1, size):
            if abs(M[r, c]) > best:
                p, best = r, abs(M[r, c])
        if best == 0.0:
            return False
        if p != c:
            for k in range(size):
                M[c, k], M[p, k] = M[p, k], M[c, k]
            rhs[c], rhs[p] = rhs[p], rhs[c]
        for r in range(c + 1, size):
            f = M[r, c] / M[c, c]
            if f != 0.0:
                for k in range(c + 1, size):
                    M[r, k] -= f * M[c, k]
                rhs[r] -= f * rhs[c]
    for r in range(size - 1, -1, -1):
        s = rhs[r]
        for k in range(r + 1, size):
            s -= M[r, k] * x[k]
        x[r] = s / M[r, r]
    return True


@_jit
def _min_eigenvalue_below(M, floor, L):
    """Whether the smallest eigenvalue of the symmetric M (n, n) is below ``floor`` (Cholesky of M - floor I fails).

    ``L`` (n, n) is scratch.
    """
    n = M.shape[0]
    for i in range(n):
        for j in range(i + 1):
            s = M[i, j] - (floor if i == j else 0.0)
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                if not s > 0.0:
                    return True
                L[i, i] = math.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
    return False


@_jit
def _dot(a, b):
    s = 0.0
    for i in range(len(a)):
        s += a[i] * b[i]
    return s


@_jit
def _orthogonalise(v, basis, kept):
    """v minus its projections on the orthonormal rows basis[:kept], twice (round-off)."""
    for _ in range(2):
        for r in range(kept):
            d = _dot(basis[r], v)
            for i in range(len(v)):
                v[i] -= d * basis[r, i]


@_jit
def _independent(A, rows, count, new):
    """Whether row ``new`` of A is independent of rows ``rows[:count]`` (the least-squares residual test of qp)."""
    n = A.shape[1]
    basis = np.zeros((count, n))
    kept = np.int64(0)  # not a literal 0: one specialisation of the callees
    for i in range(count):
        v = A[rows[i]].copy()
        norm0 = math.sqrt(_dot(v, v))
        _orthogonalise(v, basis, kept)
        norm = math.sqrt(_dot(v, v))
        if norm > 1e-13 * norm0 and norm > 0.0:
            for k in range(n):
                basis[kept, k] = v[k] / norm
            kept += 1
    v = A[new].copy()
    norm0 = math.sqrt(_dot(v, v))
    _orthogonalise(v, basis, kept)
    return math.sqrt(_dot(v, v)) > DEPENDENCE_TOL**0.5 * norm0


@_jit
def _inverse_spd(H, out):
    """out = H^-1 for a symmetric positive definite H (n, n), from its Cholesky factor; False if H is not."""
    n = H.shape[0]
    L = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1):
            s = H[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                if not s > 0.0:
                    return False
                L[i, i] = math.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
    Li = np.zeros((n, n))  # L^-1, lower triangular
    for c in range(n):
        Li[c, c] = 1.0 / L[c, c]
        for i in range(c + 1, n):
            s = 0.0
            for k in range(c, i):
                s -= L[i, k] * Li[k, c]
            Li[i, c] = s / L[i, i]
    for i in range(n):
        for j in range(n):
            s = 0.0
            for k in range(max(i, j), n):
                s += Li[k, i] * Li[k, j]
            out[i, j] = s
    return True


@_jit
def _jacobi_eigh(M, vals, vecs):
    """Eigenvalues (vals, n) and eigenvectors (columns of vecs) of the symmetric M (n, n), by cyclic Jacobi rotations."""
    n = M.shape[0]
    a = np.empty((n, n))
    _copy2(a, M)
    for i in range(n):
        for j in range(n):
            vecs[i, j] = 1.0 if i == j else 0.0
    before = np.empty((2, n, n))
    for _ in range(100):
        off = 0.0
        for i in range(n):
            for j in range(i + 1, n):
                off += a[i, j] * a[i, j]
        if off == 0.0:
            break
        _copy2(before[0], a)
        _copy2(before[1], vecs)
        for p in range(n):
            for q in range(p + 1, n):
                if a[p, q] == 0.0:
                    continue
                theta = (a[q, q] - a[p, p]) / (2.0 * a[p, q])
                t = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                sn = t * c
                for k in range(n):
                    akp, akq = a[k, p], a[k, q]
                    a[k, p], a[k, q] = c * akp - sn * akq, sn * akp + c * akq
                for k in range(n):
                    apk, aqk = a[p, k], a[q, k]
                    a[p, k], a[q, k] = c * apk - sn * aqk, sn * apk + c * aqk
                for k in range(n):
                    vkp, vkq = vecs[k, p], vecs[k, q]
                    vecs[k, p], vecs[k, q] = c * vkp - sn * vkq, sn * vkp + c * vkq
        # a sweep that changed no bit is a fixed point: the remaining sweeps would repeat it exactly
        same = True
        for i in range(n):
            for j in range(n):
                if a[i, j] != before[0, i, j] or vecs[i, j] != before[1, i, j]:
                    same = False
        if same:
            break
    for i in range(n):
        vals[i] = a[i, i]


# -- the QP (handeval.statics.qp) -------------------------------------------------------------------------
@_jit
def _most_violated(A, b, x, n, skip):
    """The row of ``A x >= b`` with the smallest slack ``A[i] x - b[i]`` among those not in ``skip``.

    ``A`` (m, n), ``b`` (m,), ``x`` (n,), ``skip`` (m,) bool. Returns (index, slack); (-1, inf) when every row is skipped.
    """
    worst, least = -1, np.inf
    for i in range(len(b)):
        if skip[i]:
            continue
        s = -b[i]
        for j in range(n):
            s += A[i, j] * x[j]
        if s < least:
            worst, least = i, s
    return worst, least


@_jit
def _solve_on_active_set(H, g, A, b, active, x, u, corrected, rows, M, rhs, sol):
    """One equality-constrained solve on ``active``; fills x, u (>= 0) and the corrected set; returns solved.

    ``rows`` (m,) int, ``M`` (n + m, n + m), ``rhs`` and ``sol`` (n + m,) are scratch.
    """
    n, m = len(g), len(b)
    k = 0
    for i in range(m):
        if active[i]:
            rows[k] = i
            k += 1
    size = n + k
    for i in range(size):
        for j in range(size):
            M[i, j] = 0.0
    for i in range(n):
        for j in range(n):
            M[i, j] = H[i, j]
        rhs[i] = -g[i]
    for a in range(k):
        r = rows[a]
        for j in range(n):
            M[j, n + a] = -A[r, j]
            M[n + a, j] = A[r, j]
        rhs[n + a] = b[r]
    finite = _lu_solve(M, rhs, size, sol)
    if finite:
        for i in range(size):
            if not math.isfinite(sol[i]):
                finite = False
    for i in range(m):
        u[i] = 0.0
        corrected[i] = active[i]
    if not finite:
        for i in range(n):
            x[i] = np.nan
        return False
    for i in range(n):
        x[i] = sol[i]
    negative = False
    for a in range(k):
        u[rows[a]] = sol[n + a]
        if sol[n + a] < 0.0:
            negative = True
            corrected[rows[a]] = False
    worst, least = _most_violated(A, b, x, n, active)
    violated = worst >= 0 and least < -FEASIBILITY_TOL
    if violated:
        count = np.int64(0)
        for i in range(m):
            if corrected[i]:
                rows[count] = i
                count += 1
        if count == 0 or _independent(A, rows, count, worst):
            corrected[worst] = True
    for i in range(m):
        u[i] = max(u[i], 0.0)
    return not violated and not negative


@_jit
def _solve_dual(H, g, A, b, x, multipliers, active_out):
    """The dual active-set method of Goldfarb and Idnani from the unconstrained minimum; returns feasible."""
    n, m = len(g), len(b)
    for i in range(m):
        multipliers[i] = 0.0
        active_out[i] = False
    H_inv = np.empty((n, n))
    if not _inverse_spd(H, H_inv):
        return False
    H_inv_n = np.zeros(n)
    for i in range(n):
        s = 0.0
        for j in range(n):
            s -= H_inv[i, j] * g[j]
        x[i] = s
    active = np.empty(m, dtype=np.int64)
    n_active = np.int64(0)  # not a literal 0: one specialisation of _lu_solve
    u = np.zeros(m + 1)
    u_plus = np.zeros(m + 1)
    is_active = np.zeros(m, dtype=np.bool_)
    changes = 0
    z = np.zeros(n)
    r = np.zeros(m + 1)
    while changes < _QP_MAX_CHANGES:
        p, least = _most_violated(A, b, x, n, is_active)
        if m == 0 or p < 0 or least >= -FEASIBILITY_TOL:
            break
        normal = A[p]
        for i in range(n_active):
            u_plus[i] = u[i]
        u_plus[n_active] = 0.0
        added = False
        while changes < _QP_MAX_CHANGES:
            changes += 1
            for i in range(n):
                H_inv_n[i] = _dot(H_inv[i], normal)
            if n_active:
                NH = np.empty((n_active, n))  # N H^-1, N the active rows
                for a in range(n_active):
                    for j in range(n):
                        s = 0.0
                        for k in range(n):
                            s += A[active[a], k] * H_inv[k, j]
                        NH[a, j] = s
                G = np.empty((n_active, n_active))
                rhs = np.empty(n_active)
                for a in range(n_active):
                    for c in range(n_active):
                        G[a, c] = _dot(NH[a], A[active[c]])
                    rhs[a] = _dot(NH[a], normal)
                sol = np.zeros(n_active)
                if not _lu_solve(G, rhs, n_active, sol):
                    return False
                for a in range(n_active):
                    r[a] = sol[a]
                for i in range(n):
                    s = H_inv_n[i]
                    for a in range(n_active):
                        s -= NH[a, i] * sol[a]
                    z[i] = s
            else:
                for i in range(n):
                    z[i] = H_inv_n[i]
            t1, k = np.inf, -1
            for i in range(n_active):
                if r[i] > 0.0:
                    ratio = u_plus[i] / r[i]
                    if ratio < t1:
                        t1, k = ratio, i
            zn = 0.0
            nHn = 0.0
            for i in range(n):
                zn += z[i] * normal[i]
                nHn += normal[i] * H_inv_n[i]
            if zn > DEPENDENCE_TOL * nHn:
                nx = 0.0
                for i in range(n):
                    nx += normal[i] * x[i]
                t2 = -(nx - b[p]) / zn
            else:
                t2 = np.inf
            t = min(t1, t2)
            if not math.isfinite(t):
                for a in range(n_active):
                    active_out[active[a]] = True
                return False
            if math.isfinite(t2):
                for i in range(n):
                    x[i] = x[i] + t * z[i]
            for i in range(n_active):
                u_plus[i] -= t * r[i]
            u_plus[n_active] += t
            if t == t2:
                active[n_active] = p
                is_active[p] = True
                n_active += 1
                for i in range(n_active):
                    u[i] = u_plus[i]
                added = True
                break
            is_active[active[k]] = False
            for i in range(k, n_active - 1):
                active[i] = active[i + 1]
            for i in range(k, n_active):
                u_plus[i] = u_plus[i + 1]
            n_active -= 1
        if not added:
            for i in range(n_active):
                u[i] = u_plus[i]
    for a in range(n_active):
        multipliers[active[a]] = max(u[a], 0.0)
        active_out[active[a]] = True
    return True


# -- the SQP (handeval.statics.solver) ------------------------------------------------------------------
@_jit
def _convexify(W, A, rows_active, floor, out, sigma, Ws, base, L):
    """handeval.statics.solver._convexify for one point: fills out (n, n) and sigma (m,); Ws, L (n, n), base (m,) scratch."""
    n, m = W.shape[0], A.shape[0]
    scale = 0.0
    for i in range(n):
        for j in range(n):
            out[i, j] = 0.5 * (W[i, j] + W[j, i])
    for i in range(n):
        for j in range(n):
            scale = max(scale, abs(out[i, j]))
    _copy2(Ws, out)
    for i in range(m):
        norm = 0.0
        for j in range(n):
            norm += A[i, j] * A[i, j]
        base[i] = scale / max(norm, 1e-18) if (rows_active[i] and norm > 1e-18) else 0.0
    for attempt in range(3):
        factor = _F0 if attempt == 0 else (_F1 if attempt == 1 else _F2)
        for i in range(m):
            sigma[i] = factor * base[i]
        for k in range(n):
            for col in range(n):
                s = Ws[k, col]
                for i in range(m):
                    if sigma[i] != 0.0:
                        s += sigma[i] * A[i, k] * A[i, col]
                out[k, col] = s
        if not _min_eigenvalue_below(out, floor, L):
            return
    vals = np.empty(n)
    vecs = np.empty((n, n))
    _jacobi_eigh(out, vals, vecs)
    top = 0.0
    for i in range(n):
        top = max(top, abs(vals[i]))
    low = max(floor, 1e-8 * top)
    for i in range(n):
        vals[i] = max(vals[i], low)
    for k in range(n):
        for col in range(n):
            s = 0.0
            for j in range(n):
                s += vecs[k, j] * vals[j] * vecs[col, j]
            out[k, col] = s


@_jit
def _merit(stiffness, springref, pulley_radii, q, gap, n_general, tension, weight):
    """The line search's merit at pose q (n,): spring energy - tendon work + weight x the sphere and palm overlap."""
    n = len(q)
    energy = 0.0
    work = 0.0
    for j in range(n):
        d = q[j] - springref[j]
        energy += stiffness[j] * d * d
        work += q[j] * pulley_radii[j]
    violation = 0.0
    for i in range(n_general):
        violation += max(-gap[i], 0.0)
    return 0.5 * energy - tension * work + weight * violation


@_jit
def _linearise(geo, q, gap, grad, hess, tension, multipliers, active, grad_u, W, A, b, grazing, near):
    """The QP of the SQP step at pose q: fills grad_u (n,), W (n, n), A (m, n), b (m,), grazing and near (m,) bool.

    ``multipliers`` and ``active`` (m,): the SQP's last ones (a grazing row's are cleared). Returns the
    eigenvalue floor of the convexified Hessian.
    """
    n = len(q)
    ng = len(gap)
    m = ng + 2 * n
    for j in range(n):
        grad_u[j] = geo.stiffness[j] * (q[j] - geo.springref[j]) - tension * geo.pulley_radii[j]
    # grazing sphere rows (one per phalanx, the first n rows) never bind (GRAZING_GRADIENT)
    for i in range(n):
        norm = 0.0
        for k in range(n):
            norm += grad[i, k] * grad[i, k]
        graze = norm <= GRAZING_GRADIENT * GRAZING_GRADIENT and gap[i] >= 0.0
        grazing[i] = graze
        if graze:
            multipliers[i] = 0.0
            active[i] = False
    W[:] = 0.0
    for i in range(ng):
        c = -multipliers[i]
        if c != 0.0:
            for k in range(n):
                for col in range(n):
                    W[k, col] += c * hess[i, k, col]
    for k in range(n):
        W[k, k] += geo.stiffness[k]
    for i in range(ng):
        for k in range(n):
            A[i, k] = grad[i, k]
        b[i] = -gap[i]
    for i in range(n):
        if grazing[i]:  # a grazing row reads 0 >= -1: always satisfied, never active
            for k in range(n):
                A[i, k] = 0.0
            b[i] = -1.0
    for k in range(n):
        b[ng + k] = geo.lower[k] - q[k]
        b[ng + n + k] = q[k] - geo.upper[k]
    for i in range(m):
        if active[i]:
            norm = 0.0
            for k in range(n):
                norm += A[i, k] * A[i, k]
            near[i] = abs(b[i]) / max(math.sqrt(norm), 1e-300) <= AUGMENT_WITHIN_RAD
        else:
            near[i] = False
    smallest_k = np.inf
    for k in range(n):
        smallest_k = min(smallest_k, geo.stiffness[k])
    return 1e-6 * smallest_k


@_jit
def _augmented_gradient(grad_u, sigma, A, b, g_aug):
    """g_aug (n,) = grad_u - sum_i sigma_i b_i A_i: the gradient that goes with the augmented Hessian."""
    _copy1(g_aug, grad_u)
    for i in range(len(b)):
        if sigma[i] != 0.0:
            for k in range(len(grad_u)):
                g_aug[k] -= sigma[i] * b[i] * A[i, k]


@_jit
def _step_multipliers(geo, tension, grad_u, A, b, sigma, step, qp_u, act, lam):
    """The SQP multipliers lam (m,) of the QP's solution (step (n,), qp_u, act (m,)); returns the relative residual."""
    n, m = len(step), len(b)
    for i in range(m):
        if act[i]:
            ax = 0.0
            for k in range(n):
                ax += A[i, k] * step[k]
            lam[i] = max(qp_u[i] - sigma[i] * (ax - b[i]), 0.0)
        else:
            lam[i] = 0.0
    top_t = 0.0
    top_s = 0.0
    worst = 0.0
    for k in range(n):
        res = grad_u[k]
        for i in range(m):
            if lam[i] != 0.0:
                res -= A[i, k] * lam[i]
        worst = max(worst, abs(res))
        top_t = max(top_t, abs(tension * geo.pulley_radii[k]))
        top_s = max(top_s, abs(grad_u[k] + tension * geo.pulley_radii[k]))
    return worst / max(max(top_t, top_s), 1e-300)


@_entry
def solve_block(geo, palm, centers, todo, radius, max_step, tensions, q_out, force, moment, count, status, iterations, depth):
    """Solve the points ``todo`` (indices into ``centers`` and the outputs), one after the other.

    Each point: every level by continuation from rest, filling row ``[point, level]`` of each
    output. A point's numbers depend on its own inputs only (the scratch arrays are written
    before they are read, the state is reset for each point).
    """
    n = len(geo.lengths)
    ng = n + len(palm.phalanx)
    m = ng + 2 * n
    kin = np.zeros((6, n + 1, 2))
    local = np.zeros(7)
    q = np.empty(n)
    gap = np.empty(ng)
    grad = np.empty((ng, n))
    hess = np.empty((ng, n, n))
    normal = np.empty((n, 3))
    point = np.empty((n, 3))
    t_q = np.empty(n)
    t_gap = np.empty(ng)
    t_grad = np.empty((ng, n))
    t_hess = np.empty((ng, n, n))
    t_normal = np.empty((n, 3))
    t_point = np.empty((n, 3))
    multipliers = np.empty(m)
    active = np.empty(m, dtype=np.bool_)
    step = np.empty(n)
    lam = np.empty(m)
    act = np.empty(m, dtype=np.bool_)
    # the SQP step's arrays: the QP (gradient, Hessian, rows A x >= b) and the solvers' scratch
    grad_u, W, H, Ws, L = np.empty(n), np.empty((n, n)), np.empty((n, n)), np.empty((n, n)), np.empty((n, n))
    A = np.zeros((m, n))
    for k in range(n):  # the joint-limit rows never change
        A[ng + k, k] = 1.0
        A[ng + n + k, k] = -1.0
    b, sigma, qp_u, base = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    g_aug = np.empty(n)
    M, rhs, sol = np.empty((n + m, n + m)), np.empty(n + m), np.empty(n + m)
    near, work, corrected = np.empty(m, dtype=np.bool_), np.empty(m, dtype=np.bool_), np.empty(m, dtype=np.bool_)
    rows = np.empty(m, dtype=np.int64)
    center = np.empty(3)
    for p in todo:
        _copy1(center, centers[p])
        kin[:] = 0.0
        local[:] = 0.0
        _copy1(q, geo.rest)
        _evaluate(geo, palm, center, radius, q, gap, grad, hess, normal, point, kin, local)
        multipliers[:] = 0.0
        active[:] = False
        for level in range(len(tensions)):
            tension = tensions[level]
            converged = False
            n_iter = 0
            weight = 1.0
            previous = np.inf
            for _ in range(MAX_ITERATIONS):
                n_iter += 1
                # the SQP step: the QP at q, convexified, solved on the guessed active set (corrected up to
                # _QP_UPDATES times, as solve_qp_batch), else by the dual method
                floor = _linearise(geo, q, gap, grad, hess, tension, multipliers, active, grad_u, W, A, b, work, near)
                _convexify(W, A, near, floor, H, sigma, Ws, base, L)
                _augmented_gradient(grad_u, sigma, A, b, g_aug)
                _copy1(work, active)
                feasible = False
                for _update in range(_QP_UPDATES + 1):
                    if _solve_on_active_set(H, g_aug, A, b, work, step, qp_u, corrected, rows, M, rhs, sol):
                        _copy1(act, work)
                        feasible = True
                        break
                    _copy1(work, corrected)
                if not feasible:
                    feasible = _solve_dual(H, g_aug, A, b, step, qp_u, act)
                residual = _step_multipliers(geo, tension, grad_u, A, b, sigma, step, qp_u, act, lam)
                size = 0.0
                for k in range(n):
                    size = max(size, abs(step[k]))
                small = (size <= STEP_TOLERANCE) or ((size <= NOISE_STEP) and (size > 0.1 * previous))
                done = feasible and small and residual <= ACCEPT_RESIDUAL
                if feasible and small and not done:  # a spoiled Hessian: restart from the springs alone
                    for i in range(m):
                        lam[i] = 0.0
                        act[i] = False
                for i in range(m):
                    multipliers[i] = lam[i]
                    active[i] = act[i]
                previous = size
                if done:
                    converged = True
                if not feasible or done:
                    break
                displacement = 0.0
                for k in range(n):
                    displacement += abs(step[k]) * geo.reach[k]
                least_gap = np.inf
                for j in range(n):
                    least_gap = min(least_gap, gap[j])
                allowed = max(max_step, 0.9 * least_gap)
                alpha = min(1.0, allowed / displacement)
                top = -np.inf
                for i in range(ng):
                    top = max(top, lam[i])
                weight = max(weight, 2.0 * top + 1.0)
                merit0 = _merit(geo.stiffness, geo.springref, geo.pulley_radii, q, gap, ng, tension, weight)
                for attempt in range(LINE_SEARCH_HALVINGS + 1):
                    for k in range(n):
                        t_q[k] = min(max(q[k] + alpha * step[k], geo.lower[k]), geo.upper[k])
                    _evaluate(geo, palm, center, radius, t_q, t_gap, t_grad, t_hess, t_normal, t_point, kin, local)
                    accept = alpha * size < NEWTON_ZONE
                    if not accept:
                        accept = _merit(geo.stiffness, geo.springref, geo.pulley_radii, t_q, t_gap, ng, tension, weight) <= merit0
                    if accept or attempt == LINE_SEARCH_HALVINGS:  # the trial becomes the pose (the arrays swap roles)
                        q, t_q = t_q, q
                        gap, t_gap = t_gap, gap
                        grad, t_grad = t_grad, grad
                        hess, t_hess = t_hess, hess
                        normal, t_normal = t_normal, normal
                        point, t_point = t_point, point
                        break
                    alpha *= 0.5
            # the level's answer
            fx, fy, fz = 0.0, 0.0, 0.0
            mx, my, mz = 0.0, 0.0, 0.0
            touching = 0
            for j in range(n):
                lj = multipliers[j]
                if lj > CONTACT_FORCE_THRESHOLD:
                    touching += 1
                px, py, pz = lj * normal[j, 0], lj * normal[j, 1], lj * normal[j, 2]
                fx += px
                fy += py
                fz += pz
                ax, ay, az = point[j, 0] - center[0], point[j, 1] - center[1], point[j, 2] - center[2]
                mx += ay * pz - az * py
                my += az * px - ax * pz
                mz += ax * py - ay * px
            if touching == 0:  # no phalanx pushes: no contact, zero force (as the MuJoCo engine reports it)
                fx, fy, fz, mx, my, mz = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
            deepest = 0.0
            for i in range(ng):
                deepest = max(deepest, -gap[i])
            _copy1(q_out[p, level], q)
            force[p, level, 0], force[p, level, 1], force[p, level, 2] = fx, fy, fz
            moment[p, level, 0], moment[p, level, 1], moment[p, level, 2] = mx, my, mz
            count[p, level] = touching
            status[p, level] = 0 if converged and touching > 0 else (2 if converged else 1)
            iterations[p, level] = n_iter
            depth[p, level] = deepest
