"""The MuJoCo model of a design: kinematics, transmission, springs, limits, rest-pose checks."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from tolerances import (
    AT_LIMIT_RAD,
    HAND_FRAME_ATOL_M,
    KINEMATICS_ATOL_M,
    LIMIT_VIOLATION_RAD,
    TORQUE_RTOL,
)

from handeval.design import DesignError, Joint, finger_transforms, with_layout
from handeval.model import EngineSettings, ObjectSpec, build_model, build_spec, fingers_touch_at_rest


def planar_tip(lengths, q) -> np.ndarray:
    """Fingertip (x, 0, z) in the finger frame by hand: x = sum l_j sin(phi_j), z = sum l_j cos(phi_j)."""
    phi = np.cumsum(q)
    return np.array([np.sum(np.asarray(lengths) * np.sin(phi)), 0.0, np.sum(np.asarray(lengths) * np.cos(phi))])


def _data_at(model, q):
    data = mujoco.MjData(model)
    data.qpos[: len(q)] = q
    mujoco.mj_forward(model, data)
    return data


@pytest.mark.parametrize("pose", ["rest", "closed"])
def test_fingertips_at_rest_and_upper_limits(paper_design, pose):
    d = paper_design
    lengths = [p.length for p in d.finger.phalanges]
    q = d.finger.rest_pose if pose == "rest" else d.finger.upper_limits
    expected_finger = planar_tip(lengths, q)
    if pose == "rest":
        np.testing.assert_allclose(expected_finger, [0.0, 0.0, 0.125], atol=1e-15)
    else:  # 120, 215, 310 deg from vertical: the finger curls back under its base
        by_hand = [
            0.057 * math.sin(math.radians(120)) + 0.040 * math.sin(math.radians(215)) + 0.028 * math.sin(math.radians(310)),
            0.0,
            0.057 * math.cos(math.radians(120)) + 0.040 * math.cos(math.radians(215)) + 0.028 * math.cos(math.radians(310)),
        ]
        np.testing.assert_allclose(expected_finger, by_hand, atol=1e-15)

    single = build_model(d, finger=0)
    data = mujoco.MjData(single)
    mujoco.mj_resetDataKeyframe(single, data, single.key(pose).id)
    mujoco.mj_forward(single, data)
    np.testing.assert_allclose(data.site("f0_tip").xpos, expected_finger, atol=KINEMATICS_ATOL_M)

    hand = build_model(d)
    data = mujoco.MjData(hand)
    mujoco.mj_resetDataKeyframe(hand, data, hand.key(pose).id)
    mujoco.mj_forward(hand, data)
    for i, transform in enumerate(finger_transforms(d)):
        expected_hand = transform.apply(expected_finger[None, :])[0]
        np.testing.assert_allclose(data.site(f"f{i}_tip").xpos, expected_hand, atol=HAND_FRAME_ATOL_M)
        np.testing.assert_allclose(data.body(f"f{i}_base").xpos, transform.translation, atol=HAND_FRAME_ATOL_M)
        np.testing.assert_allclose(data.body(f"f{i}_base").xmat.reshape(3, 3), transform.rotation, atol=1e-12)


def test_fingertips_at_random_poses(paper_design):
    rng = np.random.default_rng(7)
    model = build_model(paper_design, finger=0)
    lengths = [p.length for p in paper_design.finger.phalanges]
    for _ in range(50):
        q = rng.uniform(paper_design.finger.lower_limits, paper_design.finger.upper_limits)
        data = _data_at(model, q)
        np.testing.assert_allclose(data.site("f0_tip").xpos, planar_tip(lengths, q), atol=KINEMATICS_ATOL_M)


def test_moment_arms_at_random_poses(paper_design):
    """qfrc_actuator = r_j * T in every pose, each finger driven by its own tendon."""
    model = build_model(paper_design)
    rng = np.random.default_rng(11)
    radii = paper_design.finger.pulley_radii
    for _ in range(30):
        q = rng.uniform(np.tile(paper_design.finger.lower_limits, 3), np.tile(paper_design.finger.upper_limits, 3))
        tensions = rng.uniform(0.0, 40.0, 3)
        data = mujoco.MjData(model)
        data.qpos[:] = q
        data.ctrl[:] = tensions
        mujoco.mj_forward(model, data)
        expected = np.concatenate([radii * t for t in tensions])
        np.testing.assert_allclose(data.qfrc_actuator, expected, rtol=TORQUE_RTOL, atol=0.0)
        assert data.actuator_force == pytest.approx(tensions, rel=TORQUE_RTOL)


@pytest.mark.parametrize("preload", [0.0, 0.02])
def test_spring_torque_with_preload(paper_design, preload):
    """qfrc_spring = -k (q - q_ref), q_ref = rest - preload/k: at rest the spring opens with the preload."""
    joints = tuple(
        Joint(j.pulley_radius, stiffness=0.05 * (n + 1), lower=j.lower, upper=j.upper, preload=preload, rest=j.lower)
        for n, j in enumerate(paper_design.finger.joints)
    )
    import dataclasses

    design = paper_design.replace(finger=dataclasses.replace(paper_design.finger, joints=joints))
    model = build_model(design, finger=0)
    k = np.array([j.stiffness for j in joints])
    q_ref = np.array([j.rest for j in joints]) - preload / k
    np.testing.assert_allclose(model.qpos_spring, q_ref, rtol=1e-15, atol=1e-15)
    rest = _data_at(model, design.finger.rest_pose)
    np.testing.assert_allclose(rest.qfrc_spring, -preload * np.ones(3), rtol=TORQUE_RTOL, atol=1e-15)
    rng = np.random.default_rng(5)
    for _ in range(30):
        q = rng.uniform(design.finger.lower_limits, design.finger.upper_limits)
        data = _data_at(model, q)
        expected = -k * (q - q_ref)
        np.testing.assert_allclose(data.qfrc_spring, expected, rtol=TORQUE_RTOL, atol=1e-15)
        np.testing.assert_allclose(data.qfrc_passive, expected, rtol=TORQUE_RTOL, atol=1e-15)  # at rest: no damping
        np.testing.assert_allclose([j.spring_torque(x) for j, x in zip(joints, q)], expected, rtol=TORQUE_RTOL)


def _worst_limit_excess(model, design, seconds):
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("rest").id)
    data.ctrl[:] = design.actuator.force
    n = int(round(seconds / model.opt.timestep))
    over = []
    for step in range(n):
        mujoco.mj_step(model, data)
        if step >= 0.8 * n:
            over.append((data.qpos.reshape(-1, design.finger.n_joints) - design.finger.upper_limits).max(axis=0))
    return np.max(over, axis=0)


@pytest.mark.parametrize(
    "finger, engine",
    [
        (0, EngineSettings(integrator="discrete")),  # the settling engine of the force fields
        (None, EngineSettings(integrator="discrete")),
        # implicitfast is stable with contact/limit time constants >= 2 timesteps
        (0, EngineSettings(integrator="implicitfast", timestep=0.001)),
    ],
    ids=["finger-discrete", "hand-discrete", "finger-implicitfast-1ms"],
)
def test_settled_pose_respects_limits(paper_design, finger, engine):
    """Full tension, no object: over the last 20% of 2 s, every joint stays below upper + 1e-3 rad."""
    model = build_model(paper_design, finger=finger, engine=engine)
    worst = _worst_limit_excess(model, paper_design, 2.0)
    assert np.all(worst <= LIMIT_VIOLATION_RAD), worst
    assert np.any(worst >= -AT_LIMIT_RAD), f"no joint reached its upper limit, the test shows nothing: {worst}"


def test_fingers_intersecting_at_rest(paper_design):
    crowded = with_layout(paper_design, math.radians(120), 0.0)
    with pytest.raises(DesignError) as caught:
        build_model(crowded)
    assert caught.value.field == "fingers"
    assert "do not intersect at rest" in str(caught.value)
    accepted = build_model(crowded, allow_finger_contact=True)  # the study path: accept and flag
    assert fingers_touch_at_rest(accepted, crowded)
    assert not fingers_touch_at_rest(build_model(paper_design), paper_design)
    build_model(crowded, finger=1)  # one finger alone meets no other


def test_names_tendons_and_keyframes(paper_design):
    model = build_model(paper_design, obj=ObjectSpec(radius=0.04, position=(0.0, 0.0, 0.2)))
    for i in range(3):
        for j in range(3):
            assert model.joint(f"f{i}_j{j}").type == mujoco.mjtJoint.mjJNT_HINGE
            assert model.geom(f"f{i}_g{j}").type == mujoco.mjtGeom.mjGEOM_CYLINDER
        tendon = model.tendon(f"f{i}_tendon")
        adr, num = model.tendon_adr[tendon.id], model.tendon_num[tendon.id]
        assert num == 3
        np.testing.assert_array_equal(model.wrap_prm[adr : adr + num], paper_design.finger.pulley_radii)
        assert model.actuator(f"f{i}_motor").trnid[0] == tendon.id
    assert model.body("object").mocapid[0] == 0
    assert model.geom("object_geom").size[0] == 0.04
    np.testing.assert_array_equal(model.key("closed").qpos, np.tile(paper_design.finger.upper_limits, 3))
    np.testing.assert_array_equal(model.key("rest").qpos, np.zeros(9))
    free = build_model(paper_design, finger=0, obj=ObjectSpec(radius=0.03, position=(0.05, 0.0, 0.06), free=True))
    assert free.nq == 3 + 7 and free.joint("object_free").type == mujoco.mjtJoint.mjJNT_FREE
    np.testing.assert_array_equal(free.key("rest").qpos[3:6], [0.05, 0.0, 0.06])


def test_single_finger_palm_is_plane_below_the_base(paper_design):
    model = build_model(paper_design, finger=0)
    data = _data_at(model, paper_design.finger.rest_pose)
    palm = model.geom("palm")
    top = data.geom("palm").xpos[2] + palm.size[2]
    assert top == pytest.approx(-paper_design.palm.base_height, abs=1e-15)
    assert palm.size[0] >= 2 * paper_design.finger.length


def test_build_spec_is_editable(paper_design):
    """Others add to the spec before compiling: it must compile to the same model as build_model."""
    spec = build_spec(paper_design, finger=0)
    spec.worldbody.add_site(name="extra", pos=[0, 0, 0])
    model = spec.compile()
    assert model.nsite == build_model(paper_design, finger=0).nsite + 1
