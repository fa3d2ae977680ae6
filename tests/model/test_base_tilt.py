"""The base tilt (palm.base_tilt, the splayed-rest reading): kinematics by hand, the palm check, the file format.

The finger frame is not tilted; the tilt turns the base body by -tau about the
joint axis, so phalanx j's angle from the palm axis is -tau + q_0 + ... + q_j
(docs/design-format.md, "Base tilt").
"""

import math

import mujoco
import numpy as np
import pytest

from handeval.analysis.paper import paper_hand
from handeval.design import DesignError
from handeval.design.layout import paper_layout
from handeval.design.toml_format import design_from_toml, design_to_toml
from handeval.design.types import Palm
from handeval.model import build_model
from handeval.model.build import check_rest_pose
from handeval.region.superpose import finger_reach_box
from handeval.statics.geometry import FingerGeometry, kinematics
from tolerances import HAND_FRAME_ATOL_M, KINEMATICS_ATOL_M

TILT = math.radians(20.0)
LENGTHS = (0.057, 0.040, 0.028)


def tilted(tilt=TILT, base_height=0.01, theta_deg=120.0, spacing=0.05):
    design = paper_hand("cylinder")
    return design.replace(
        palm=Palm(radius=design.palm.radius, thickness=design.palm.thickness, base_height=base_height, base_tilt=tilt),
        fingers=paper_layout(math.radians(theta_deg), spacing),
    )


def chain_by_hand(q, tilt):
    """Joint positions and the tip, (n + 1, 2) (x, z) in the finger frame, from the angles -tau + sum q."""
    points = [np.zeros(2)]
    angle = -tilt
    for length, q_j in zip(LENGTHS, q):
        angle += q_j
        points.append(points[-1] + length * np.array([math.sin(angle), math.cos(angle)]))
    return np.array(points)


def model_chain(model, data, finger):
    """Joint positions and the tip from MuJoCo, (n + 1, 3) in the model's world frame."""
    joints = [data.xpos[model.body(f"{finger}_p{j}").id] for j in range(3)]
    return np.array([*joints, data.site_xpos[model.site(f"{finger}_tip").id]])


@pytest.mark.parametrize("pose", ["rest", "upper", "lower"])
def test_single_finger_kinematics_by_hand(pose):
    design = tilted()
    model = build_model(design, finger=0)
    data = mujoco.MjData(model)
    q = {"rest": design.finger.rest_pose, "upper": design.finger.upper_limits, "lower": design.finger.lower_limits}[pose]
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    expected = chain_by_hand(q, TILT)
    got = model_chain(model, data, "f0")
    np.testing.assert_allclose(got[:, [0, 2]], expected, atol=KINEMATICS_ATOL_M)
    np.testing.assert_allclose(got[:, 1], 0.0, atol=KINEMATICS_ATOL_M)
    # the exact statics' kinematics model the same finger
    kin = kinematics(FingerGeometry.from_design(design), np.asarray(q, dtype=float)[None, :])
    np.testing.assert_allclose(kin.origin[0], expected, atol=KINEMATICS_ATOL_M)


def test_rest_tip_leans_outward_by_hand():
    """At rest the straight finger leans away from the palm centre: its tip is s + L sin(tau) out, h + L cos(tau) up."""
    spacing, h = 0.05, 0.01
    design = tilted(spacing=spacing, base_height=h)
    model = build_model(design)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("rest").id)
    mujoco.mj_kinematics(model, data)
    length = sum(LENGTHS)
    for i, placement in enumerate(design.fingers):
        radial = spacing + length * math.sin(TILT)
        expected = [radial * math.cos(placement.angle), radial * math.sin(placement.angle), h + length * math.cos(TILT)]
        np.testing.assert_allclose(data.site_xpos[model.site(f"f{i}_tip").id], expected, atol=HAND_FRAME_ATOL_M)


def test_hand_closed_pose_by_hand():
    """All joints at their upper limits: the base joint turns the first link 120 - 20 deg from the palm axis."""
    spacing, h = 0.07, 0.01
    design = tilted(spacing=spacing, base_height=h)
    model = build_model(design)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("closed").id)
    mujoco.mj_kinematics(model, data)
    local = chain_by_hand(design.finger.upper_limits, TILT)
    for i, placement in enumerate(design.fingers):
        c, s = math.cos(placement.angle), math.sin(placement.angle)
        # finger-frame x points to the palm centre: hand = base + x_f * (-c, -s, 0) + z_f * (0, 0, 1)
        expected = np.column_stack([spacing * c - local[:, 0] * c, spacing * s - local[:, 0] * s, h + local[:, 1]])
        np.testing.assert_allclose(model_chain(model, data, f"f{i}"), expected, atol=HAND_FRAME_ATOL_M)


def test_zero_tilt_is_the_untilted_model():
    design = paper_hand("cylinder")
    assert design.palm.base_tilt == 0.0
    assert "base_tilt" not in design_to_toml(design)  # the untilted text (and its field keys) unchanged
    quat = build_model(design, finger=0).body("f0_base").quat
    np.testing.assert_array_equal(quat, [1.0, 0.0, 0.0, 0.0])


def test_reach_box_covers_the_tilted_chain():
    design = tilted(tilt=math.radians(30.0))
    lo, hi = finger_reach_box(design.finger, 0.02, base_tilt=design.palm.base_tilt)
    rng = np.random.default_rng(3)
    q = rng.uniform(design.finger.lower_limits, design.finger.upper_limits, (500, 3))
    points = np.concatenate([chain_by_hand(row, design.palm.base_tilt) for row in q])
    assert (points[:, 0] >= lo[0]).all() and (points[:, 0] <= hi[0]).all()
    assert (points[:, 1] >= lo[2]).all() and (points[:, 1] <= hi[2]).all()
    # the untilted box misses the tilted finger's lower-limit pose (it leans out past the box)
    lo0, _ = finger_reach_box(design.finger, 0.02)
    lean = chain_by_hand(design.finger.lower_limits, design.palm.base_tilt)
    assert lean[:, 0].min() - 0.005 - 0.02 < lo0[0]


def test_palm_check_rejects_a_tilted_finger_reaching_into_the_palm():
    """A cylinder standing on the palm (base height 0) is fine untilted; tilted, its rim dips r sin(tau) into it."""
    tilted(tilt=0.0, base_height=0.0)  # touching is allowed
    with pytest.raises(DesignError) as error:
        tilted(base_height=0.0)
    assert error.value.field == "palm.base_height"
    needed = 0.005 * math.sin(TILT)
    assert f"{needed * 1e3:.4g} mm" in str(error.value)
    tilted(base_height=needed * (1 + 1e-6))  # the smallest height the message names clears
    with pytest.raises(DesignError):
        tilted(base_height=needed * (1 - 1e-3))


def test_mujoco_rest_check_rejects_it_too():
    """The model's own rest check (MuJoCo contacts) finds the same intersection, independently of the design's."""
    design = tilted(base_height=0.01)
    model = build_model(design)
    check_rest_pose(model, design)
    # a design past its own validation (frozen dataclass: set the field directly) to reach the second check
    object.__setattr__(design, "palm", Palm(radius=design.palm.radius, base_height=0.0, base_tilt=TILT))
    with pytest.raises(DesignError) as error:
        check_rest_pose(_compile(design), design)
    assert error.value.field == "palm.base_height"


def _compile(design):
    from handeval.model.build import build_spec

    return build_spec(design).compile()


@pytest.mark.parametrize("text, shown", [("35 deg", "35 deg"), ("-5 deg", "-5 deg")])
def test_tilt_out_of_range_is_a_design_error(text, shown):
    base = design_to_toml(paper_hand("cylinder"))
    with pytest.raises(DesignError) as error:
        design_from_toml(base.replace('[palm]\n', f'[palm]\nbase_tilt = "{text}"\n'))
    assert error.value.field == "palm.base_tilt"
    assert shown in str(error.value) and "0 to 30 deg" in str(error.value)


def test_tilt_toml_round_trip():
    design = tilted()
    text = design_to_toml(design)
    assert 'base_tilt = "20 deg"' in text
    back = design_from_toml(text)
    assert back.palm.base_tilt == pytest.approx(TILT, rel=1e-12)
    with pytest.raises(DesignError) as error:
        design_from_toml(text.replace('base_tilt = "20 deg"', 'base_tilt = "20 mm"'))
    assert error.value.field == "palm.base_tilt"
