"""The design file: loading, defaults, broadcasting, and exact round trips."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from handeval.design import DesignError, HandDesign, design_from_toml, load_design
from handeval.design.types import Contact, Joint, Palm

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_paper_hand_is_table_iii(paper_design):
    d = paper_design
    f = d.finger
    assert [p.length for p in f.phalanges] == pytest.approx([0.057, 0.040, 0.028], rel=1e-15)
    assert f.length == pytest.approx(0.125, rel=1e-15)
    assert all(p.shape == "cylinder" and p.diameter == pytest.approx(0.010) for p in f.phalanges)
    assert list(f.pulley_radii) == pytest.approx([0.0125, 0.00875, 0.0035], rel=1e-15)
    assert all(j.stiffness == pytest.approx(0.1) and j.preload == 0.0 for j in f.joints)
    assert list(f.upper_limits) == pytest.approx([math.radians(a) for a in (120, 95, 95)], rel=1e-15)
    assert list(f.lower_limits) == pytest.approx([math.radians(a) for a in (0, -20, 0)], abs=1e-15)
    assert d.actuator.force == 40.0 and d.actuator.transmission == "independent"
    assert d.object_radii == pytest.approx((0.02, 0.03, 0.04, 0.05), rel=1e-15)
    assert [p.angle for p in d.fingers] == pytest.approx([0.0, 2 * math.pi / 3, -2 * math.pi / 3], rel=1e-15)
    assert all(p.spacing == pytest.approx(0.03) for p in d.fingers)
    assert list(f.rest_pose) == [0.0, 0.0, 0.0]  # the default rest pose: q = 0 clamped into the limits


def test_box_example_is_fig_8e():
    d = load_design(EXAMPLES / "paper_hand_box.toml")
    assert all(p.shape == "box" and p.width == pytest.approx(0.06) and p.depth == pytest.approx(0.01) for p in d.finger.phalanges)
    assert all(p.diameter is None for p in d.finger.phalanges)


def _design_examples() -> list[Path]:
    """Example files that are hand designs (they have a [finger] table); tests/model/test_examples.py loads all."""
    import tomllib

    return [p for p in sorted(EXAMPLES.glob("*.toml")) if "finger" in tomllib.loads(p.read_text())]


@pytest.mark.parametrize("path", _design_examples(), ids=lambda p: p.name)
def test_round_trip_is_exact(path):
    design = load_design(path)
    again = design_from_toml(design.to_toml(), default_name="other")
    assert again == design


def test_defaults_and_overrides():
    text = """
name = "mixed"
[finger]
link_lengths = "50, 30 mm"
shape = ["box", "capsule"]
width = "40 mm"
depth = "8 mm"
diameter = "12 mm"
pulley_radii = "10, 5 mm"
stiffness = ["0.2 N*m/rad", "100 N*mm/rad"]
preload = "0.01 N*m"
lower_limits = "-10 deg"
upper_limits = "90 deg"
rest_angles = "5, -5 deg"
damping = "0.05 N*m*s/rad"
armature = "2e-5 kg*m^2"
[[fingers]]
angle = "90 deg"
spacing = "2 cm"
[contact]
friction = 0.4
timeconst = "3 ms"
"""
    d = HandDesign.from_toml(text)
    f = d.finger
    assert [p.shape for p in f.phalanges] == ["box", "capsule"]
    assert f.phalanges[0].diameter is None and f.phalanges[1].width is None
    assert f.phalanges[1].diameter == pytest.approx(0.012)
    assert [j.stiffness for j in f.joints] == pytest.approx([0.2, 0.1])
    assert [j.rest for j in f.joints] == pytest.approx([math.radians(5), math.radians(-5)])
    assert all(j.preload == pytest.approx(0.01) and j.damping == pytest.approx(0.05) for j in f.joints)
    assert d.palm == Palm()
    assert d.contact.friction == 0.4 and d.contact.solref == pytest.approx((0.003, Contact().solref[1]))
    assert d.fingers[0].angle == pytest.approx(math.pi / 2) and d.fingers[0].spacing == pytest.approx(0.02)
    assert design_from_toml(d.to_toml()) == d


def test_default_rest_is_zero_clamped_into_the_limits():
    d = HandDesign.from_toml(
        '[finger]\nlink_lengths = "50 mm"\ndiameter = "10 mm"\npulley_radii = "10 mm"\nstiffness = "0.1 N*m/rad"\n'
        'lower_limits = "10 deg"\nupper_limits = "90 deg"\n[[fingers]]\nangle = "0 deg"\nspacing = "0 mm"\n'
    )
    assert d.finger.joints[0].rest == pytest.approx(math.radians(10))


def test_preload_sets_springref():
    """springref = rest - preload / k, so the spring torque at rest is -preload (opening)."""
    joint = Joint(pulley_radius=0.01, stiffness=0.1, lower=0.0, upper=2.0, preload=0.02, rest=0.0)
    assert joint.springref == pytest.approx(-0.2)
    assert joint.spring_torque(joint.rest) == pytest.approx(-0.02)


def test_single_finger_and_replace(paper_design):
    one = paper_design.single_finger(2)
    assert one.fingers == (paper_design.fingers[2],)
    with pytest.raises(DesignError) as caught:
        paper_design.single_finger(3)
    assert caught.value.field == "finger"
    with pytest.raises(DesignError):
        paper_design.replace(density=-1.0)


def test_missing_file():
    with pytest.raises(DesignError) as caught:
        load_design("/nonexistent/design.toml")
    assert caught.value.field == "design file"
