"""Bad design input: every case raises a DesignError naming the field, the value and the expectation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bad_cases import CASES

from handeval.design import (
    DesignError,
    FingerDesign,
    FingerPlacement,
    HandDesign,
    Joint,
    Palm,
    Phalanx,
    load_design,
)
from handeval.model import build_model


@pytest.mark.parametrize("case_id, text, field, phrase, stage", CASES, ids=[c[0] for c in CASES])
def test_bad_design_file(tmp_path, case_id, text, field, phrase, stage):
    path = tmp_path / "design.toml"
    path.write_text(text)
    with pytest.raises(DesignError) as caught:
        design = load_design(path)
        assert stage == "build", f"{case_id}: loading should have failed"
        build_model(design)
    error = caught.value
    assert error.field == field
    message = str(error)
    assert message.startswith(f"{field}: got ")
    assert phrase in message
    assert error.expected and error.expected in message
    assert repr(error.value) in message


def test_build_stage_cases_load_fine(tmp_path):
    """The finger-finger cases are only errors when a full hand is built (a study may accept them)."""
    for case_id, text, _field, _phrase, stage in CASES:
        if stage == "build":
            path = tmp_path / "design.toml"
            path.write_text(text)
            design = load_design(path)
            model = build_model(design, allow_finger_contact=True)
            assert model.nq == 9, case_id
            build_model(design, finger=0)  # a single finger meets no other finger


def _finger(**joint_changes) -> FingerDesign:
    joint = dict(pulley_radius=0.0125, stiffness=0.1, lower=0.0, upper=math.radians(90))
    joint.update(joint_changes)
    return FingerDesign(phalanges=(Phalanx(0.05, diameter=0.01),) * 2, joints=(Joint(**joint),) * 2)


def _hand(**changes) -> HandDesign:
    fields = dict(name="t", finger=_finger(), fingers=(FingerPlacement(0.0, 0.03),))
    fields.update(changes)
    return HandDesign(**fields)


@pytest.mark.parametrize(
    "changes, field, phrase",
    [
        (dict(finger=FingerDesign((Phalanx(-0.05, diameter=0.01),), (Joint(0.01, 0.1, 0.0, 1.0),))), "finger.link_lengths[0]", "-0.05 m"),
        (dict(finger=FingerDesign((Phalanx(0.05, diameter=0.0),), (Joint(0.01, 0.1, 0.0, 1.0),))), "finger.diameter[0]", "0 m"),
        (dict(finger=FingerDesign((Phalanx(0.05, "box", width=0.06, depth=-0.01),), (Joint(0.01, 0.1, 0.0, 1.0),))), "finger.depth[0]", "positive"),
        (dict(finger=_finger(pulley_radius=-0.01)), "finger.pulley_radii[0]", "-0.01 m"),
        (dict(finger=_finger(stiffness=0.0)), "finger.stiffness[0]", "0 N*m/rad"),
        (dict(finger=_finger(lower=1.0, upper=1.0)), "finger.lower_limits[0]", "below the upper limit"),
        (dict(finger=_finger(rest=2.0)), "finger.rest_angles[0]", "within the limits"),
        (dict(finger=_finger(upper=float("nan"))), "finger.upper_limits[0]", "finite"),
        (
            dict(finger=FingerDesign((Phalanx(0.05, diameter=0.01),) * 3, (Joint(0.01, 0.1, 0.0, 1.0),) * 2)),
            "finger.pulley_radii",
            "one joint (pulley radius) per phalanx (3",
        ),
        (dict(palm=Palm(radius=-0.1)), "palm.radius", "-0.1 m"),
        (dict(object_radii=(0.02, 0.0)), "object_radii[1]", "positive"),
        (dict(fingers=()), "fingers", "at least one"),
        (dict(fingers=(FingerPlacement(0.0, -0.01),)), "fingers[0].spacing", "non-negative"),
        (
            dict(finger=FingerDesign((Phalanx(0.05, "capsule", diameter=0.01),), (Joint(0.01, 0.1, 0.0, 1.0),)), palm=Palm(base_height=0.0)),
            "palm.base_height",
            "at least 5 mm",
        ),
    ],
)
def test_bad_design_objects(changes, field, phrase):
    with pytest.raises(DesignError) as caught:
        _hand(**changes)
    assert caught.value.field == field
    assert phrase in str(caught.value)


def test_cylinder_may_stand_on_the_palm():
    """A straight cylinder with base_height 0 touches the palm but does not enter it."""
    design = _hand(palm=Palm(base_height=0.0))
    assert design.finger.lowest_z() == 0.0
    build_model(design)


def test_lowest_point_matches_mujoco():
    """FingerDesign.lowest_z (used for the palm check) against MuJoCo's geom poses at random angles."""
    import mujoco

    rng = np.random.default_rng(3)
    for shape, size in (("cylinder", dict(diameter=0.01)), ("capsule", dict(diameter=0.012)), ("box", dict(width=0.06, depth=0.01))):
        phalanges = tuple(Phalanx(length, shape, **size) for length in (0.057, 0.04, 0.028))
        joint = Joint(0.01, 0.1, -math.pi, math.pi)
        design = _hand(finger=FingerDesign(phalanges, (joint,) * 3), palm=Palm(base_height=0.2))
        model = build_model(design, finger=0)
        data = mujoco.MjData(model)
        for _ in range(20):
            q = rng.uniform(-2.0, 2.0, 3)
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            lowest = math.inf
            for g in range(1, 4):
                half = model.geom_size[g]
                rotation = data.geom_xmat[g].reshape(3, 3)
                if shape == "capsule":
                    ends = [data.geom_xpos[g] + sign * half[1] * rotation[:, 2] for sign in (-1, 1)]
                    lowest = min(lowest, min(e[2] for e in ends) - half[0])
                elif shape == "cylinder":
                    for sign in (-1, 1):
                        centre = data.geom_xpos[g] + sign * half[1] * rotation[:, 2]
                        rim_drop = half[0] * math.hypot(rotation[2, 0], rotation[2, 1])
                        lowest = min(lowest, centre[2] - rim_drop)
                else:
                    corners = [data.geom_xpos[g] + rotation @ (np.array([a, b, c]) * half) for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)]
                    lowest = min(lowest, min(c[2] for c in corners))
            assert design.finger.lowest_z(q) == pytest.approx(lowest, abs=1e-12)
