"""The exact statics solver against closed forms, energy, an independent MuJoCo torque balance, limits and tunnelling."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest
from statics_designs import ONE_LENGTH, ONE_PULLEY, ONE_STIFFNESS, ONE_UPPER, one_phalanx_design, with_shape
from tolerances import (
    STATICS_CLOSED_FORM_RTOL,
    STATICS_ENERGY_SLACK_J,
    STATICS_GAP_ATOL_M,
    STATICS_KKT_RTOL,
    STATICS_MUJOCO_BALANCE_RTOL,
    STATICS_PENETRATION_M,
)

import handeval.statics as statics
from handeval.design import DesignError, Palm
from handeval.model import ObjectSpec, build_model
from handeval.statics import FingerStatics, StaticsResult, solve_finger, solve_points
from handeval.statics.geometry import kinematics, palm_gaps, sphere_gaps

SHAPES = ["capsule", "cylinder", "box"]
RAMP = np.linspace(5.0, 40.0, 8)  # the paper's actuator force in 8 levels, N


def _half_depth(design):
    return design.finger.phalanges[0].half_depth


# --- closed form ----------------------------------------------------------------------------------


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("y", [0.0, 0.004])
def test_one_phalanx_closed_form(shape, y):
    """One phalanx pressing on a sphere by its side: angle, force magnitude and direction by hand.

    The sphere centre (x_c, y, z_c) touches the side when its distance to the
    phalanx axis is d = R + half depth (capsule, cylinder) or its offset from the
    face is (box): with u = x_c cos q - z_c sin q the in-plane offset and w =
    x_c sin q + z_c cos q the distance along the axis, contact is at
    u = sqrt(d^2 - y^2) (u = d for a box face). The normal force F balances the
    joint: T r - k q = F w u / d (lever w for a box face).
    """
    design = one_phalanx_design(shape)
    radius = 0.02
    x_c, z_c = 0.045, 0.05
    d = radius + _half_depth(design)
    u = d if shape == "box" else math.sqrt(d * d - y * y)
    rho = math.hypot(x_c, z_c)
    q_contact = math.acos(u / rho) - math.atan2(z_c, x_c)
    w = x_c * math.sin(q_contact) + z_c * math.cos(q_contact)
    lever = w if shape == "box" else w * u / d
    assert 0 < q_contact < ONE_UPPER and 0 < w < ONE_LENGTH  # a side contact, within the travel

    tensions = np.array([1.0, 3.0, 10.0, 20.0, 40.0])
    result = solve_finger(design, object_center=np.array([x_c, y, z_c]), object_radius=radius, tensions=tensions)
    assert not result.infeasible and result.converged.all()
    for level, tension in enumerate(tensions):
        free = ONE_PULLEY * tension / ONE_STIFFNESS  # the spring-tendon balance, rad
        if free < q_contact:
            assert not result.in_contact[level]
            assert result.q[level, 0] == pytest.approx(free, rel=STATICS_CLOSED_FORM_RTOL)
            assert np.all(result.force[level] == 0.0)
            continue
        assert result.in_contact[level]
        assert result.q[level, 0] == pytest.approx(q_contact, rel=STATICS_CLOSED_FORM_RTOL)
        magnitude = (tension * ONE_PULLEY - ONE_STIFFNESS * q_contact) / lever
        assert np.linalg.norm(result.force[level]) == pytest.approx(magnitude, rel=STATICS_CLOSED_FORM_RTOL)
        # along the normal from the phalanx to the sphere centre: in-plane part along the local x axis
        in_plane = np.array([math.cos(q_contact), 0.0, -math.sin(q_contact)]) * u
        normal = (in_plane + np.array([0.0, 0.0 if shape == "box" else y, 0.0])) / (u if shape == "box" else d)
        np.testing.assert_allclose(result.force[level], magnitude * normal, rtol=0, atol=1e-9 * magnitude)
    assert np.isclose(result.tension, tensions).all()


def test_preload_and_springref_enter_the_balance():
    """With a preload the spring is relaxed at springref = rest - preload / k, below the lower limit here."""
    design = one_phalanx_design("capsule", preload=0.05)
    springref = design.finger.joints[0].springref
    assert springref == pytest.approx(-0.5)
    tensions = np.array([2.0, 10.0, 18.0])  # at 2.0 rad the 80 mm phalanx would touch the palm: stay below
    result = solve_finger(design, object_center=np.array([1.0, 0.0, 1.0]), object_radius=0.02, tensions=tensions)
    expected = np.clip(springref + ONE_PULLEY * tensions / ONE_STIFFNESS, 0.0, ONE_UPPER)
    np.testing.assert_allclose(result.q[:, 0], expected, rtol=STATICS_CLOSED_FORM_RTOL)
    # at the lower limit the stop holds the joint against the spring: torque = -(T r - k (q - springref))
    assert result.limit_torques[0, 0] == pytest.approx(-(2.0 * ONE_PULLEY - ONE_STIFFNESS * (0.0 - springref)))
    assert result.limit_torques[1, 0] == 0.0 and np.all(result.palm_forces == 0.0)


def test_palm_stops_a_finger_that_swings_down():
    """The 80 mm phalanx at 2 rad would dip below the palm plane: the palm holds it where its tip ball touches.

    Tip ball centre at height L cos q, radius rho, palm at -h: contact at cos q = (rho - h) / L, and the palm
    force F (vertical) balances T r - k q = F L sin q.
    """
    design = one_phalanx_design("capsule")
    rho, h = _half_depth(design), design.palm.base_height
    q_palm = math.acos((rho - h) / ONE_LENGTH)
    tension = 40.0
    result = solve_finger(design, object_center=np.array([-1.0, 0.0, 1.0]), object_radius=0.02, tensions=[tension])
    assert result.q[0, 0] == pytest.approx(q_palm, rel=STATICS_CLOSED_FORM_RTOL)
    expected = (tension * ONE_PULLEY - ONE_STIFFNESS * q_palm) / (ONE_LENGTH * math.sin(q_palm))
    assert result.palm_forces[0, 0] == pytest.approx(expected, rel=STATICS_CLOSED_FORM_RTOL)
    assert not result.in_contact[0] and result.limit_torques[0, 0] == 0.0


# --- limits -------------------------------------------------------------------------------------


def test_far_object_gives_the_clipped_spring_tendon_balance(paper_finger):
    """Free of the object, each joint sits at springref + T r / k clipped to its limits.

    The paper finger folded past about 90 deg would reach below its palm
    (10 mm under the base joint), so the palm is lowered out of reach here.
    """
    design = paper_finger.replace(palm=Palm(base_height=0.3))
    finger = design.finger
    tensions = np.array([2.0, 5.0, 10.0, 20.0, 40.0])
    result = solve_finger(design, object_center=np.array([0.6, 0.0, 0.6]), object_radius=0.04, tensions=tensions)
    k, r = finger.joints[0].stiffness, finger.pulley_radii
    springref = np.array([j.springref for j in finger.joints])
    balance = springref + np.outer(tensions, r) / k
    expected = np.clip(balance, finger.lower_limits, finger.upper_limits)
    np.testing.assert_allclose(result.q, expected, rtol=STATICS_CLOSED_FORM_RTOL, atol=1e-15)
    assert (balance > finger.upper_limits).any() and (balance < finger.upper_limits).any()  # both cases occur
    excess = np.outer(tensions, r) - k * (expected - springref)  # the torque the stops must absorb
    np.testing.assert_allclose(result.limit_torques, -excess, atol=1e-12)
    assert not result.in_contact.any() and np.all(result.force == 0.0)
    assert np.all(result.contact_normal_forces == 0.0) and result.converged.all()
    # with the paper's palm 10 mm under the base joint, the folding finger lands on the palm instead
    on_palm = solve_finger(paper_finger, object_center=np.array([0.6, 0.0, 0.6]), object_radius=0.04, tensions=tensions)
    assert on_palm.palm_forces[-1].sum() > 0 and on_palm.kkt_residual.max() < STATICS_KKT_RTOL


# --- infeasible starts ---------------------------------------------------------------------------


def test_overlap_at_rest_is_infeasible(paper_finger):
    radius = 0.04
    overlapping_finger = np.array([0.03, 0.0, 0.08])  # 30 mm from the straight finger's axis
    below_palm = np.array([0.2, 0.0, 0.02])  # far from the finger but 10 mm into the palm plane
    clear = np.array([radius + 0.005 + 1e-4, 0.0, 0.08])  # 0.1 mm clear of the finger's side
    for center, infeasible in ((overlapping_finger, True), (below_palm, True), (clear, False)):
        result = solve_finger(paper_finger, object_center=center, object_radius=radius, tensions=RAMP)
        assert result.infeasible is infeasible
        if infeasible:
            assert np.all(result.force == 0.0) and not result.in_contact.any() and not result.converged.any()
            np.testing.assert_array_equal(result.q, np.tile(paper_finger.finger.rest_pose, (len(RAMP), 1)))


# --- tunnelling ------------------------------------------------------------------------------------


def test_continuation_stops_at_the_object_instead_of_tunnelling():
    """A small sphere in the sweep of a one-phalanx finger, the upper limit beyond it.

    The joint limit pose is feasible and has a lower potential than any pose in
    contact, so a direct minimisation at full tension finds it by jumping through
    the sphere. Continuation from rest must stop at the first contact instead.
    """
    design = one_phalanx_design("capsule")
    radius, distance, bearing = 0.01, 0.05, 0.8
    center = distance * np.array([math.sin(bearing), 0.0, math.cos(bearing)])
    d = radius + _half_depth(design)
    q_contact = bearing - math.asin(d / distance)
    problem = FingerStatics(design, radius)
    limit_pose = np.array([[ONE_UPPER]])
    geometry = problem.geometry
    gap_at_limit = sphere_gaps(geometry, kinematics(geometry, limit_pose), center[None], radius).gap[0, 0]
    assert gap_at_limit > 0.01  # the far-side pose is clear of the sphere

    result = problem.solve(center, np.array([40.0]))
    assert result.in_contact[0] and result.converged[0]
    assert result.q[0, 0] == pytest.approx(q_contact, rel=STATICS_CLOSED_FORM_RTOL)
    assert problem.potential(limit_pose[0], 40.0) < problem.potential(result.q[0], 40.0) - 0.01


def test_paper_finger_closes_onto_a_small_sphere_in_its_sweep(paper_finger):
    """The same on the paper finger: its fully closed pose is clear of a 10 mm sphere it sweeps through."""
    radius = 0.01
    center = np.array([0.06, 0.0, 0.09])
    problem = FingerStatics(paper_finger, radius)
    geometry = problem.geometry
    closed = paper_finger.finger.upper_limits[None]
    gaps = sphere_gaps(geometry, kinematics(geometry, closed), center[None], radius).gap
    assert gaps.min() > 0.0  # the closed pose is feasible...
    result = problem.solve(center, RAMP)
    assert result.in_contact[-1]  # ...but the finger holds the sphere
    assert problem.potential(closed[0], RAMP[-1]) < problem.potential(result.q[-1], RAMP[-1])
    assert result.gaps.min() > -STATICS_PENETRATION_M


def test_continuation_follows_the_branch_of_equilibria(paper_finger):
    """The default continuation step gives the same equilibria as one five times finer.

    At these centres the fingertip holds the sphere near its rim, or the
    finger is about to slide past it: with steps of a quarter of (R + half
    depth) the tip slid off between two levels where the settled MuJoCo finger
    (and the finer continuation) holds on.
    """
    centers = np.array([[0.067, 0.002, 0.126], [0.06, 0.0, 0.132], [0.116, -0.001, 0.058]])
    default = FingerStatics(paper_finger, 0.04).solve_many(centers, RAMP)
    fine = FingerStatics(paper_finger, 0.04, step_fraction=0.01).solve_many(centers, RAMP)
    np.testing.assert_array_equal(default.in_contact, fine.in_contact)
    np.testing.assert_allclose(default.force, fine.force, rtol=0, atol=1e-9)
    assert default.in_contact[:2, -1].all()  # the tip still holds at full tension


# --- KKT, energy and an independent balance through MuJoCo ---------------------------------------------


def _mujoco_balance(design, radius, center, result, level):
    """Joint torques at a solved pose rebuilt from MuJoCo: spring + tendon + limits + contact Jacobians.

    Returns (imbalance relative to the largest torque, largest |MuJoCo distance| of the touching phalanges).
    """
    n = design.finger.n_joints
    model = build_model(design, finger=0, obj=ObjectSpec(radius, position=tuple(center)))
    data = mujoco.MjData(model)
    data.qpos[:n] = result.q[level]
    data.ctrl[0] = result.tension[level]
    mujoco.mj_forward(model, data)
    torque = data.qfrc_spring[:n] + data.qfrc_actuator[:n] + result.limit_torques[level]
    scale = max(np.abs(data.qfrc_spring[:n]).max(), np.abs(data.qfrc_actuator[:n]).max())
    worst_distance = 0.0
    jacp = np.zeros((3, model.nv))
    for j in range(n):
        force = result.contact_normal_forces[level, j]
        if force == 0.0:
            continue
        body = model.body(f"f0_p{j}").id
        mujoco.mj_jac(model, data, jacp, None, result.contact_points[level, j], body)
        torque += jacp[:, :n].T @ (-force * result.contact_normals[level, j])  # the sphere pushes the phalanx
        distance = mujoco.mj_geomDistance(
            model, data, model.geom(f"f0_g{j}").id, model.geom("object_geom").id, 1.0, None
        )
        worst_distance = max(worst_distance, abs(distance))
    return float(np.abs(torque).max() / scale), worst_distance


@pytest.mark.parametrize("shape", SHAPES)
def test_two_contacts_balance_in_mujoco(paper_finger, shape):
    """The sphere sits against the middle and distal phalanges: both push, the joints balance."""
    design = with_shape(paper_finger, shape)
    radius = 0.04
    for center in (np.array([0.05, 0.0, 0.05]), np.array([0.05, 0.012, 0.05])):
        result = solve_finger(design, object_center=center, object_radius=radius, tensions=RAMP)
        assert result.converged.all() and (result.kkt_residual < STATICS_KKT_RTOL).all()
        assert (result.contact_normal_forces[-1] > 1.0).sum() == 2
        assert np.all(result.palm_forces == 0.0)
        np.testing.assert_allclose(
            result.force[-1], result.contact_normal_forces[-1] @ result.contact_normals[-1], rtol=1e-14
        )
        for level in range(len(RAMP)):
            imbalance, distance = _mujoco_balance(design, radius, center, result, level)
            assert imbalance < STATICS_MUJOCO_BALANCE_RTOL
            assert distance < STATICS_GAP_ATOL_M


@pytest.mark.parametrize("shape", SHAPES)
def test_grid_points_converge_with_small_kkt_residual(paper_finger, shape):
    """A coarse grid over the paper finger's workspace, each shape: every feasible point converges."""
    design = with_shape(paper_finger, shape)
    radius = 0.03
    xs, ys, zs = np.linspace(-0.02, 0.14, 6), np.array([-0.03, 0.012]), np.linspace(0.0, 0.14, 6)
    centers = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1).reshape(-1, 3)
    result = solve_points(design, centers, radius, RAMP)
    feasible = ~result.infeasible
    assert 20 < feasible.sum() < len(centers)
    assert result.converged[feasible].all()
    assert result.kkt_residual[feasible].max() < STATICS_KKT_RTOL
    assert result.gaps[feasible].min() > -STATICS_PENETRATION_M
    assert result.in_contact[feasible].mean() > 0.2
    # every reported force is the sum of normal forces along the contact normals, and normals are unit vectors
    np.testing.assert_allclose(
        result.force, np.einsum("plj,plja->pla", result.contact_normal_forces, result.contact_normals), atol=1e-12
    )
    touching = result.contact_normal_forces > 0
    np.testing.assert_allclose(np.linalg.norm(result.contact_normals[touching], axis=-1), 1.0, rtol=1e-12)
    # the MuJoCo balance on a sample of in-contact points without palm contact
    sample = np.flatnonzero(feasible & result.in_contact[:, -1] & (result.palm_forces[:, -1].sum(1) == 0))[::5]
    assert len(sample) >= 3
    for p in sample:
        single = solve_finger(design, object_center=centers[p], object_radius=radius, tensions=RAMP)
        imbalance, distance = _mujoco_balance(design, radius, centers[p], single, len(RAMP) - 1)
        assert imbalance < STATICS_MUJOCO_BALANCE_RTOL and distance < STATICS_GAP_ATOL_M


@pytest.mark.parametrize("shape", SHAPES)
def test_contact_next_to_the_base_joint_converges(paper_finger, shape):
    """A small sphere against the base phalanx, next to its joint, with a second contact closing in.

    The base contact's gradient is tiny (a lever of a few mm) and the
    contact, the joint's lower limit and the middle phalanx's approaching
    contact compete for the active set; once this stalled at a pose that did
    not balance (a residual of 0.98) while reporting convergence.
    """
    center = np.array([0.02673785, -0.02996376, 0.03073736])
    result = solve_finger(with_shape(paper_finger, shape), object_center=center, object_radius=0.02, tensions=RAMP)
    assert result.converged.all() and result.kkt_residual.max() < STATICS_KKT_RTOL
    assert result.gaps.min() > -STATICS_PENETRATION_M
    if shape == "box":  # the 60 mm wide box reaches the sphere 30 mm off the finger's plane
        assert result.in_contact.all() and (result.contact_normal_forces[-1] > 0).sum() >= 2


def _feasible(problem, q, center):
    """(N,) bool: poses q (N, n) within the limits and clear of the sphere and the palm."""
    g = problem.geometry
    kin = kinematics(g, q)
    centers = np.broadcast_to(center, (len(q), 3))
    clear = sphere_gaps(g, kin, centers, problem.radius, hessian=False).gap.min(axis=1) >= 0
    above = palm_gaps(g, problem.palm_points, kin, hessian=False)[0].min(axis=1) >= 0
    return np.all((q >= g.lower) & (q <= g.upper), axis=1) & clear & above


def test_solution_has_the_lowest_potential_among_nearby_feasible_poses(paper_finger):
    """Random perturbations, and slides along the sphere that keep the contacts, never lower the potential."""
    rng = np.random.default_rng(5)
    radius = 0.04
    problem = FingerStatics(paper_finger, radius)
    g = problem.geometry
    checked = 0
    for center in (np.array([0.05, 0.0, 0.05]), np.array([0.06, 0.01, 0.1]), np.array([0.09, 0.0, 0.07])):
        result = problem.solve(center, RAMP)
        assert result.in_contact[-1]
        q_star, tension = result.q[-1], RAMP[-1]
        u_star = problem.potential(q_star, tension)
        touching = np.flatnonzero(result.contact_normal_forces[-1] > 0)
        scales = np.repeat([1e-4, 1e-3, 1e-2], 300)[:, None]
        q = q_star + rng.uniform(-1.0, 1.0, size=(len(scales), g.n)) * scales
        # half of them slide: Newton steps (least norm) bring every touching gap back to zero
        slide = np.arange(len(q)) % 2 == 0
        centers = np.broadcast_to(center, (int(slide.sum()), 3))
        for _ in range(20):
            sg = sphere_gaps(g, kinematics(g, q[slide]), centers, radius, hessian=False)
            gap, grad = sg.gap[:, touching], sg.grad[:, touching]
            correction = np.linalg.solve(grad @ np.swapaxes(grad, 1, 2), gap[..., None])
            q[slide] -= (np.swapaxes(grad, 1, 2) @ correction)[..., 0]
        keep = _feasible(problem, q, center)
        checked += int(keep.sum())
        assert np.all(problem.potential(q[keep], tension) >= u_star - STATICS_ENERGY_SLACK_J)
        assert keep[slide].sum() > 50  # the slides that stay feasible are the stringent cases
    assert checked > 300


# --- the API ----------------------------------------------------------------------------------------


def test_points_batch_equals_single_solves_and_is_deterministic(paper_finger):
    rng = np.random.default_rng(6)
    centers = rng.uniform([-0.02, -0.03, 0.0], [0.14, 0.03, 0.14], size=(16, 3))
    batch = solve_points(paper_finger, centers, 0.04, RAMP)
    again = solve_points(paper_finger, centers, 0.04, RAMP)
    assert isinstance(batch, StaticsResult)
    for name in ("q", "force", "contact_normal_forces", "infeasible", "in_contact", "iterations"):
        np.testing.assert_array_equal(getattr(batch, name), getattr(again, name))
    assert batch.q.shape == (16, 8, 3) and batch.force.shape == (16, 8, 3) and batch.infeasible.shape == (16,)
    for p in range(0, 16, 6):
        single = solve_finger(paper_finger, object_center=centers[p], object_radius=0.04, tensions=RAMP)
        assert single.infeasible == batch.infeasible[p]
        np.testing.assert_allclose(single.force, batch.force[p], rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(single.in_contact, batch.in_contact[p])


def test_result_shapes_and_exports(paper_finger):
    assert statics.solve_finger is solve_finger and statics.StaticsResult is StaticsResult
    result = solve_finger(paper_finger, object_center=np.array([0.05, 0.0, 0.05]), object_radius=0.04, tensions=RAMP)
    levels, n = len(RAMP), paper_finger.finger.n_joints
    assert result.q.shape == (levels, n) and result.force.shape == (levels, 3)
    assert result.contact_normal_forces.shape == (levels, n) and result.in_contact.shape == (levels,)
    assert isinstance(result.infeasible, bool)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(object_center=np.array([0.0, 0.0]), object_radius=0.04, tensions=RAMP), "object_center"),
        (dict(object_center=np.array([0.1, 0.0, 0.1]), object_radius=-0.04, tensions=RAMP), "object_radius"),
        (dict(object_center=np.array([0.1, 0.0, 0.1]), object_radius=0.04, tensions=np.array([5.0, np.nan])), "tensions"),
        (dict(object_center=np.array([0.1, 0.0, 0.1]), object_radius=0.04, tensions=np.array([])), "tensions"),
    ],
)
def test_bad_input_names_the_field(paper_finger, kwargs, field):
    with pytest.raises(DesignError) as error:
        solve_finger(paper_finger, **kwargs)
    assert error.value.field == field


def test_designs_outside_the_model_are_refused(paper_finger):
    """The reference is frictionless and weightless: a design with friction or gravity gets an error, not a wrong answer."""
    call = dict(object_center=np.array([0.05, 0.0, 0.05]), object_radius=0.04, tensions=RAMP)
    with pytest.raises(DesignError) as error:
        solve_finger(paper_finger.replace(gravity=True), **call)
    assert error.value.field == "gravity"
    frictional = paper_finger.replace(contact=dataclasses.replace(paper_finger.contact, friction=0.5))
    with pytest.raises(DesignError) as error:
        solve_finger(frictional, **call)
    assert error.value.field == "contact.friction"
