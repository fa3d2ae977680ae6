"""Exact gaps and their derivatives, checked against MuJoCo's distances and finite differences; the QP."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from statics_designs import with_shape
from tolerances import STATICS_DERIVATIVE_ATOL, STATICS_GAP_ATOL_M

from handeval.model import ObjectSpec, build_model
from handeval.statics.geometry import FingerGeometry, PalmPoints, kinematics, palm_gaps, sphere_gaps
from handeval.statics.qp import solve_qp, solve_qp_batch

RADIUS = 0.02
SHAPES = ["capsule", "cylinder", "box"]


def _random_poses(geometry, n, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(geometry.lower, geometry.upper, size=(n, geometry.n))
    centers = rng.uniform([-0.1, -0.06, -0.01], [0.15, 0.06, 0.15], size=(n, 3))
    return q, centers


@pytest.mark.parametrize("shape", SHAPES)
def test_sphere_gaps_match_mujoco_distances(paper_finger, shape):
    design = with_shape(paper_finger, shape)
    geometry = FingerGeometry.from_design(design)
    model = build_model(design, finger=0, obj=ObjectSpec(RADIUS))
    data = mujoco.MjData(model)
    q, centers = _random_poses(geometry, 150, seed=1)
    gaps = sphere_gaps(geometry, kinematics(geometry, q), centers, RADIUS)
    object_geom = model.geom("object_geom").id
    fromto = np.zeros(6)
    for i in range(len(q)):
        data.qpos[: geometry.n] = q[i]
        data.mocap_pos[0] = centers[i]
        mujoco.mj_forward(model, data)
        for j in range(geometry.n):
            dist = mujoco.mj_geomDistance(model, data, model.geom(f"f0_g{j}").id, object_geom, 1.0, fromto)
            assert gaps.gap[i, j] == pytest.approx(dist, abs=STATICS_GAP_ATOL_M)
            if gaps.gap[i, j] > 1e-6:
                # MuJoCo's segment runs from the phalanx's nearest point to the sphere's.
                np.testing.assert_allclose(gaps.point[i, j], fromto[:3], atol=1e-9)
                direction = (fromto[3:] - fromto[:3]) / np.linalg.norm(fromto[3:] - fromto[:3])
                np.testing.assert_allclose(gaps.normal[i, j], direction, atol=1e-9)


@pytest.mark.parametrize("shape", SHAPES)
def test_gap_derivatives_match_finite_differences(paper_finger, shape):
    geometry = FingerGeometry.from_design(with_shape(paper_finger, shape))
    palm_points = PalmPoints.from_geometry(geometry)
    q, centers = _random_poses(geometry, 300, seed=2)
    h = 1e-6

    def evaluate(qq):
        kin = kinematics(geometry, qq)
        s = sphere_gaps(geometry, kin, centers, RADIUS)
        p = palm_gaps(geometry, palm_points, kin)
        return np.concatenate([s.gap, p[0]], 1), np.concatenate([s.grad, p[1]], 1), np.concatenate([s.hess, p[2]], 1)

    gap, grad, hess = evaluate(q)
    fd_grad = np.zeros_like(grad)
    fd_hess = np.zeros_like(hess)
    fd_hess_half = np.zeros_like(hess)
    for k in range(geometry.n):
        dq = np.zeros(geometry.n)
        dq[k] = h
        plus, minus = evaluate(q + dq), evaluate(q - dq)
        fd_grad[..., k] = (plus[0] - minus[0]) / (2 * h)
        fd_hess[..., k] = (plus[1] - minus[1]) / (2 * h)
        plus, minus = evaluate(q + dq / 2), evaluate(q - dq / 2)
        fd_hess_half[..., k] = (plus[1] - minus[1]) / h
    # A difference straddling the boundary between two regions of the distance
    # function (face / edge / vertex) is not a derivative: there the two step
    # sizes disagree. Such rows are rare; everything else must match.
    smooth = np.all(np.abs(fd_hess - fd_hess_half) < STATICS_DERIVATIVE_ATOL, axis=(2, 3))
    assert smooth.mean() > 0.97
    np.testing.assert_allclose(grad, fd_grad, atol=STATICS_DERIVATIVE_ATOL)
    np.testing.assert_allclose(hess[smooth], fd_hess[smooth], atol=STATICS_DERIVATIVE_ATOL)


def test_palm_gaps_are_heights_above_the_palm_plane(paper_finger):
    """At q = 0 the finger stands straight: its lowest palm points sit at the base height."""
    for shape in SHAPES:
        design = with_shape(paper_finger, shape)
        geometry = FingerGeometry.from_design(design)
        points = PalmPoints.from_geometry(geometry)
        gap, _, _ = palm_gaps(geometry, points, kinematics(geometry, np.zeros((1, geometry.n))))
        offset = geometry.half_depth[0] if shape == "capsule" else 0.0
        # The base ball of a capsule finger never moves and is left out; the next lowest is the joint 0-1 ball.
        lowest = geometry.lengths[0] if shape == "capsule" else 0.0
        assert gap.min() == pytest.approx(design.palm.base_height + lowest - offset, abs=1e-15)


def _kkt_violation(H, g, A, b, x, u):
    stationarity = np.abs(H @ x + g - A.T @ u).max()
    slack = A @ x - b
    return max(stationarity, -min(slack.min(), 0.0), np.abs(u * slack).max(), -min(u.min(), 0.0))


def test_qp_solutions_satisfy_kkt_including_dependent_rows():
    rng = np.random.default_rng(3)
    for _ in range(200):
        n, m = int(rng.integers(1, 6)), int(rng.integers(1, 14))
        M = rng.normal(size=(n, n))
        H = M @ M.T + 0.1 * np.eye(n)
        g = rng.normal(size=n)
        A = rng.normal(size=(m, n))
        b = A @ rng.normal(size=n) - np.abs(rng.normal(size=m))
        if m > 3:
            A[1], b[1] = A[0], b[0]  # a duplicated row
        result = solve_qp(H, g, A, b)
        assert result.feasible
        assert _kkt_violation(H, g, A, b, result.x, result.multipliers) < 1e-11


def test_qp_batch_matches_single_solves_from_any_guess():
    rng = np.random.default_rng(4)
    P, n, m = 60, 3, 8
    M = rng.normal(size=(P, n, n))
    H = M @ np.swapaxes(M, 1, 2) + 0.1 * np.eye(n)
    g = rng.normal(size=(P, n))
    A = rng.normal(size=(P, m, n))
    b = np.einsum("pmn,pn->pm", A, rng.normal(size=(P, n))) - np.abs(rng.normal(size=(P, m)))
    guess = rng.random((P, m)) < 0.2
    x, u, active, feasible = solve_qp_batch(H, g, A, b, guess)
    assert feasible.all()
    for p in range(P):
        single = solve_qp(H[p], g[p], A[p], b[p])
        np.testing.assert_allclose(x[p], single.x, atol=1e-10)
        assert _kkt_violation(H[p], g[p], A[p], b[p], x[p], u[p]) < 1e-11


def test_qp_reports_inconsistent_constraints():
    H = np.eye(2)
    A = np.array([[1.0, 0.0], [-1.0, 0.0]])
    b = np.array([1.0, 0.0])  # x0 >= 1 and x0 <= 0
    assert not solve_qp(H, np.zeros(2), A, b).feasible
