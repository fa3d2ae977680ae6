"""Study definitions and the runner's grids, without simulation: parameter paths, sweeps, field sharing, mirroring."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from handeval.analysis.paper import paper_hand, paper_study
from handeval.design import DesignError, load_design
from handeval.study.runner import field_specs, finger_grid_axes, hand_point_set, mirror_field
from handeval.study.field_chunks import finger_design
from handeval.study.sweep import load_study, parse_values, set_value, study_from_dict


def test_paper_hand_in_code_is_the_shipped_example(examples_dir):
    assert paper_hand("cylinder") == load_design(examples_dir / "paper_hand.toml")
    assert paper_hand("box") == load_design(examples_dir / "paper_hand_box.toml")


def test_the_example_study_is_the_fine_paper_study(examples_dir):
    example = load_study(examples_dir / "paper_analysis2.toml")
    fine, _ = paper_study("fine")
    assert example.series == fine.series and example.grid == fine.grid
    assert len(example.cases()) == 2 * 4 * 8


def test_a_whole_sweep_costs_one_field_per_finger_design_and_radius():
    study, _ = paper_study("quick")
    specs, keys, cases = field_specs(study)
    cylinder = [c for c in cases if c.series == "cylinder"]
    assert len(cylinder) == 32  # 4 orientations x 8 spacings, x 4 radii = 128 designs
    radii_per_shape = {s.name: len(s.object_radii) for s in study.series}
    assert len(specs) == radii_per_shape["cylinder"] + radii_per_shape["box"]
    cylinder_keys = {keys[(i, r)] for i, c in enumerate(cases) if c.series == "cylinder" for r in study.series[0].object_radii}
    assert len(cylinder_keys) == 4


def test_parameter_paths_set_any_scalar_with_units(paper_design):
    d = set_value(paper_design, "finger.joints[0].stiffness", 0.3)
    assert d.finger.joints[0].stiffness == 0.3 and d.finger.joints[1].stiffness == 0.1
    d = set_value(paper_design, "finger.phalanges[*].diameter", 0.02)
    assert all(p.diameter == 0.02 for p in d.finger.phalanges)
    d = set_value(paper_design, "palm.base_height", 0.02)
    assert d.palm.base_height == 0.02
    d = set_value(paper_design, "layout.theta", math.radians(100))
    assert [p.angle for p in d.fingers] == [0.0, math.radians(100), -math.radians(100)]
    assert all(p.spacing == 0.03 for p in d.fingers)
    # a spring changes the finger field; the layout and the palm's size do not
    def finger(design):
        return finger_design(design).to_toml()

    assert finger(set_value(paper_design, "finger.joints[0].stiffness", 0.2)) != finger(paper_design)
    assert finger(set_value(paper_design, "layout.spacing", 0.06)) == finger(paper_design)
    assert finger(set_value(paper_design, "palm.radius", 0.2)) == finger(paper_design)
    assert finger(set_value(paper_design, "palm.base_height", 0.02)) != finger(paper_design)


@pytest.mark.parametrize(
    "path, value, field",
    [
        ("finger.joints[0].stifness", 1.0, "finger.joints[0].stifness"),
        ("finger.joints[7].stiffness", 1.0, "finger.joints[7].stiffness"),
        ("finger.joints[0].stiffness", -1.0, "stiffness"),
        ("hand.colour", 1.0, "hand.colour"),
    ],
)
def test_bad_parameter_paths_name_the_path(paper_design, path, value, field):
    with pytest.raises(DesignError, match=field.replace("[", r"\[").replace("]", r"\]")):
        set_value(paper_design, path, value)


def test_values_with_units_lists_and_ranges():
    assert parse_values("0:70:10 mm", "length", "x") == pytest.approx(tuple(np.arange(8) * 0.01))
    assert parse_values("100, 120 deg", "angle", "x") == pytest.approx((math.radians(100), math.radians(120)))
    assert parse_values(["0.1 N*m/rad", "0.2 N*m/rad"], "stiffness", "x") == (0.1, 0.2)
    with pytest.raises(DesignError, match="vary"):
        parse_values("0:70:10 deg", "length", "series[0].vary.layout.spacing")


def test_study_file_errors_name_the_key(tmp_path, examples_dir):
    base = {"series": [{"name": "a", "design": str(examples_dir / "paper_hand.toml"), "vary": {"layout.spacing": "30 mm"}}]}
    study = study_from_dict(base, tmp_path)
    assert len(study.cases()) == 1 and study.radii == (0.02, 0.03, 0.04, 0.05)
    bad = {**base, "grid": {"finger_spacing": "10"}}
    with pytest.raises(DesignError, match="grid.finger_spacing"):
        study_from_dict(bad, tmp_path)
    bad = {**base, "grdi": {}}
    with pytest.raises(DesignError, match="grdi"):
        study_from_dict(bad, tmp_path)
    bad = {"series": [{**base["series"][0], "vary": {"finger.joints[0].stiffness": "0.1 mm"}}]}
    with pytest.raises(DesignError, match=r"stiffness"):
        study_from_dict(bad, tmp_path)


def test_finger_grid_meets_the_hand_points_and_starts_on_the_palm(paper_design):
    radius, spacing, z0 = 0.04, 0.01, 0.02
    x, y, z = finger_grid_axes(paper_design, radius, spacing, z_anchor=z0, mirror=True)
    h = paper_design.palm.base_height
    assert z[0] == pytest.approx(radius - h)  # the object resting on the palm
    assert y[0] == 0.0  # mirrored: y >= 0 only
    # hand layers z0 + k*spacing are finger layers z0 - h + k*spacing: no interpolation across z
    hand_z = z0 + spacing * np.arange(20)
    above = hand_z[(hand_z >= radius) & (hand_z - h <= z[-1])]
    assert np.all(np.min(np.abs((above - h)[:, None] - z[None, :]), axis=1) < 1e-9)


def test_hand_points_are_shared_by_every_radius():
    study, _ = paper_study("quick")
    points = hand_point_set(study)
    z_layers = np.unique(points[:, 2])
    for radius in study.radii:  # each sphere's seat on the palm is a layer of points
        assert np.min(np.abs(z_layers - radius)) < 1e-9
    assert np.min(np.linalg.norm(points[:, :2], axis=1)) == 0.0  # the palm axis is a column of points


def test_mirror_field_reflects_forces_and_moments():
    pts = np.array([[0.05, 0.0, 0.1], [0.05, 0.02, 0.1]])
    force = np.array([[[1.0, 0.0, -2.0]], [[1.0, 0.5, -2.0]]])
    moment = np.array([[[0.0, 0.0, 0.0]], [[0.1, 0.2, 0.3]]])
    ds = xr.Dataset(
        {
            "points": (("point", "axis"), pts),
            "force": (("point", "level", "axis"), force),
            "moment": (("point", "level", "axis"), moment),
            "status": (("point", "level"), np.array([[0], [0]], dtype=np.int8)),
        },
        coords={"axis": ["x", "y", "z"]},
    )
    full = mirror_field(ds)
    assert full.sizes["point"] == 3  # the point on y = 0 is not doubled
    np.testing.assert_array_equal(full["points"].values[2], [0.05, -0.02, 0.1])
    np.testing.assert_array_equal(full["force"].values[2, 0], [1.0, -0.5, -2.0])
    np.testing.assert_array_equal(full["moment"].values[2, 0], [-0.1, 0.2, -0.3])  # a pseudo-vector


def test_the_whole_hand_check_is_the_resolutions_default_unless_named():
    assert paper_study("quick")[0].grid.whole_hand == "best"
    assert paper_study("test")[0].grid.whole_hand == "off"
    assert paper_study("fine", whole_hand="off")[0].grid.whole_hand == "off"
    assert paper_study("test", whole_hand="flagged")[0].grid.whole_hand == "flagged"
    with pytest.raises(DesignError, match="whole_hand"):
        paper_study("quick", whole_hand="all")
