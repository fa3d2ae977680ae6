"""The coupled hand in MuJoCo: differential behaviour, exact statics, the travel limit.

One configuration serves the first two tests: a 15 mm disc just inside finger
0 (at x = +60 mm) at mid height. Finger 0 closes onto it and is blocked;
finger 1 (at x = -60 mm) touches nothing and keeps closing until its own
equilibrium under the shared tension.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from handeval import load_design
from handeval.analysis.planar_model import PLANAR_ENGINE, build_planar_model, check_planar_design
from handeval.analysis.planar_settle import CoupledSettings, PlanarChains, penetration_limit, settle_coupled
from handeval.design import DesignError, FingerPlacement, finger_transform
from handeval.design.layout import finger_transforms
from handeval.field.engine import CONVERGED, NO_CONTACT, PENETRATED
from handeval.statics import solve_finger
from tolerances import (
    PLANAR_FREE_FINGER_RAD,
    PLANAR_JOINT_TENSION_RTOL,
    PLANAR_STATICS_FORCE_RTOL,
    PLANAR_STATICS_Q_RAD,
    PLANAR_TRAVEL_LIMIT_M,
    TRANSMISSION_RTOL,
)

RADIUS = 0.015
BLOCKED = np.array([[0.038, 0.0, 0.11]])  # near finger 0
F_ACT = 3.0  # low enough that the free finger stays clear of everything


@pytest.fixture(scope="module")
def design(examples_dir):
    return load_design(examples_dir / "planar_coupled.toml")


@pytest.fixture(scope="module")
def model(design):
    return build_planar_model(design, object_radius=RADIUS)


@pytest.fixture(scope="module")
def blocked(model):
    return settle_coupled(model, BLOCKED, CoupledSettings(levels=2), actuator_force=F_ACT)


def _joint_tensions(model, position, qpos, control) -> np.ndarray:
    """Each joint's tendon tension from its equilibrium: r_j T = -(spring + constraint) torque."""
    m = model.model
    data = mujoco.MjData(m)
    data.qpos[:] = qpos
    data.mocap_pos[0] = position
    data.ctrl[model.motor] = control
    mujoco.mj_forward(m, data)
    dofs = model.joint_dof.ravel()
    return -(data.qfrc_spring + data.qfrc_constraint)[dofs] / model.tendon.coefficients


def test_differential(design, model, blocked):
    assert list(blocked.status[0]) == [CONVERGED, CONVERGED]
    assert not blocked.travel_limit[0].any()
    f0, f1 = blocked.finger_force[0, -1]
    assert np.linalg.norm(f0) > 0.1  # finger 0 pushes on the object
    assert np.all(f1 == 0.0)  # finger 1 touches nothing
    q = blocked.qpos[0, -1, model.joint_qpos]  # (2, 3)
    tension = blocked.tension[0, -1]
    # the tension is eq. (3) at the settled pose ...
    expected = model.tendon.state(q, F_ACT).tension
    assert tension == pytest.approx(float(expected), rel=TRANSMISSION_RTOL)
    # ... and it is what every joint of BOTH fingers balances at equilibrium
    per_joint = _joint_tensions(model, BLOCKED[0], blocked.qpos[0, -1], blocked.applied_tension[0, -1])
    np.testing.assert_allclose(per_joint, tension, rtol=PLANAR_JOINT_TENSION_RTOL)
    # the free finger closed to its own equilibrium k (q - q_ref) = r T (interior: no limit)
    springref = np.array([j.springref for j in design.finger.joints])
    stiffness = np.array([j.stiffness for j in design.finger.joints])
    free = springref + design.finger.pulley_radii * tension / stiffness
    assert np.all(free < design.finger.upper_limits)
    np.testing.assert_allclose(q[1], free, atol=PLANAR_FREE_FINGER_RAD)
    # the blocked finger did not: it took up far less tendon than the free one
    take_up = (q - design.finger.lower_limits) @ design.finger.pulley_radii
    assert take_up[0] < 0.5 * take_up[1]
    # and the free finger kept closing after the first level, the blocked one hardly
    q_first = blocked.qpos[0, 0, model.joint_qpos]
    assert np.all(q[1] - q_first[1] > 0.05)


def test_exact_statics(design, model, blocked):
    """The settled finger in contact agrees with handeval.statics given the same T."""
    frame = finger_transform(design.fingers[0], design.palm)
    center = frame.inverse().apply(BLOCKED)[0]
    tension = blocked.tension[0, -1]
    exact = solve_finger(design, object_center=center, object_radius=RADIUS, tensions=np.array([tension]))
    assert exact.converged[0] and exact.in_contact[0]
    q0 = blocked.qpos[0, -1, model.joint_qpos[0]]
    np.testing.assert_allclose(q0, exact.q[0], atol=PLANAR_STATICS_Q_RAD)
    force = frame.apply_vector(exact.force)[0]  # finger frame -> hand frame
    simulated = blocked.finger_force[0, -1, 0]
    assert np.linalg.norm(simulated - force) <= PLANAR_STATICS_FORCE_RTOL * np.linalg.norm(force)
    # frictionless sphere: no moment about its centre
    assert np.linalg.norm(blocked.moment[0, -1]) <= 1e-9 * np.linalg.norm(force) * RADIUS


def test_travel_limit(design, model):
    """Free fingers with the full actuator force run out of travel: locked, reported, finite."""
    far = np.array([[0.0, 0.0, 0.5]])  # far above the hand: no contact
    with np.errstate(all="raise"):
        result = settle_coupled(model, far, CoupledSettings(levels=2))
    assert list(result.status[0]) == [NO_CONTACT, NO_CONTACT]
    assert result.travel_limit[0, -1]
    cap = CoupledSettings().max_tension_factor * design.actuator.force
    assert result.applied_tension[0, -1] == pytest.approx(cap)
    tension = result.tension[0, -1]
    assert math.isfinite(tension) and 0 < tension < cap
    # the tendon is held at the limit (a soft constraint: it gives a little under the clipped push)
    overshoot = model.tendon.x_gap - result.gap_length[0, -1]
    assert 0 <= overshoot <= PLANAR_TRAVEL_LIMIT_M
    # the locked tension is what the joints balance (the fingers touch only each other)
    per_joint = _joint_tensions(model, far[0], result.qpos[0, -1], result.applied_tension[0, -1])
    np.testing.assert_allclose(per_joint, result.applied_tension[0, -1], rtol=PLANAR_JOINT_TENSION_RTOL)


def test_planar_design_checks(design):
    check_planar_design(design)
    with pytest.raises(DesignError, match=r"fingers\[1\].angle"):
        check_planar_design(design.replace(fingers=(design.fingers[0], FingerPlacement(math.radians(170), 0.06))))
    with pytest.raises(DesignError, match=r"fingers\[1\].spacing"):
        check_planar_design(design.replace(fingers=(design.fingers[0], FingerPlacement(math.pi, 0.05))))


def test_chains_follow_mujoco(design, model):
    """The pass-through checks' planar kinematics are MuJoCo's: joints and tips at random poses."""
    m = model.model
    data = mujoco.MjData(m)
    rng = np.random.default_rng(5)
    q = rng.uniform(design.finger.lower_limits, design.finger.upper_limits, (4, 2, design.finger.n_joints))
    chains = PlanarChains(design, np.zeros((4, 3)))
    direction, start, _ = chains.links(q)
    frames = finger_transforms(design)
    for k in range(4):
        data.qpos[model.joint_qpos.ravel()] = q[k].ravel()
        mujoco.mj_kinematics(m, data)
        for i, frame in enumerate(frames):
            ends = np.vstack([start[k, i], start[k, i, -1] + direction[k, i, -1] * chains.lengths[-1]])
            hand = frame.apply(np.column_stack([ends[:, 0], np.zeros(len(ends)), ends[:, 1]]))
            names = [f"f{i}_p{j}" for j in range(design.finger.n_joints)]
            expected = np.vstack([data.body(n).xpos for n in names] + [data.site(f"f{i}_tip").xpos])
            np.testing.assert_allclose(hand, expected, atol=1e-12)


def test_chains_detect_a_link_sweeping_through_the_centre(design, model):
    """A link of finger 1 moving across the object's centre in one step is a pass-through; beside it, not."""
    m = model.model
    data = mujoco.MjData(m)
    q = np.array([[0.3, 0.4, 0.2], [0.3, 0.4, 0.2]])
    data.qpos[model.joint_qpos.ravel()] = q.ravel()
    mujoco.mj_kinematics(m, data)
    on_link = 0.5 * (data.body("f1_p1").xpos + data.body("f1_p2").xpos)  # middle of link 1's axis
    beside = on_link + np.array([0.0, 0.0, 0.03])  # 30 mm above it: out of reach of a 0.02 rad step
    before, after = q.copy(), q.copy()
    before[1, 1] -= 0.01
    after[1, 1] += 0.01
    chains = PlanarChains(design, np.vstack([on_link, beside]))
    rows = np.array([0, 1])
    crossed = chains.crossed(np.stack([before, before]), np.stack([after, after]), rows)
    assert list(crossed) == [True, False]
    assert not chains.crossed(np.stack([before, before]), np.stack([before, before]), rows).any()


def test_tunnelling_into_the_palm_is_flagged(design):
    """At a 10 ms step the free finger curls into the palm plate (past its mid-plane) with no deep
    contact recorded: only the geometric check can flag it. At the planar engine's 2 ms it converges."""
    points = np.array([[-0.04, 0.0, 0.11], [0.04, 0.0, 0.11]])
    coarse = build_planar_model(design, object_radius=RADIUS, engine=PLANAR_ENGINE.replace(timestep=0.01))
    result = settle_coupled(coarse, points, CoupledSettings(levels=2))
    assert np.all(result.status[:, 1] == PENETRATED)
    assert np.all(result.max_depth[:, 1] <= penetration_limit(design))  # the depth sensors saw nothing deep
    q = result.qpos[:, 1, coarse.joint_qpos]  # (2, 2, n_joints)
    assert PlanarChains(design, points).through_palm(q).all()
    fine = settle_coupled(build_planar_model(design, object_radius=RADIUS), points, CoupledSettings(levels=2))
    assert np.all(fine.status == CONVERGED)
