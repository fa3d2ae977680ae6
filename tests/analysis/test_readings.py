"""Each named reading changes exactly what it names: its study compared with the as-written one, field by field."""

import math

import pytest

from handeval.analysis.readings import READING_NAMES, READINGS, SPLAYED_TILT_DEG, reading, reading_study, readings_base_study
from handeval.design import DesignError
from handeval.design.toml_format import design_to_dict


def flat(value, prefix=""):
    """A nested dict/list as {dotted.path: leaf}."""
    if isinstance(value, dict):
        out = {}
        for key, item in value.items():
            out.update(flat(item, f"{prefix}.{key}" if prefix else key))
        return out
    if isinstance(value, list) and value and isinstance(value[0], dict):
        out = {}
        for i, item in enumerate(value):
            out.update(flat(item, f"{prefix}[{i}]"))
        return out
    return {prefix: value}


def study_fields(study):
    """Every field of a study that a reading could change, flattened: per series its design, radii and sweep."""
    out = {"grid": study.grid}
    for s in study.series:
        for key, value in flat(design_to_dict(s.design)).items():
            out[f"{s.name}/design.{key}"] = value
        out[f"{s.name}/object_radii"] = s.object_radii
        out[f"{s.name}/parameters"] = s.parameters
    return out


def changed(name):
    base, _ = readings_base_study("quick")
    study, _ = reading_study(name, "quick")
    a, b = study_fields(base), study_fields(study)
    assert a.keys() - b.keys() == set()
    return {key: (a.get(key), b[key]) for key in b if a.get(key) != b[key]}, study


def test_as_written_changes_nothing():
    diff, _ = changed("as-written")
    assert diff == {}


def test_finger_20mm_changes_the_cylinder_diameter_only():
    diff, study = changed("finger-20mm")
    assert set(diff) == {"cylinder/design.finger.diameter"}
    assert diff["cylinder/design.finger.diameter"] == (["10 mm"] * 3, ["20 mm"] * 3)


def test_sizes_are_diameters_halves_every_object_size_only():
    diff, study = changed("sizes-are-diameters")
    assert set(diff) == {"cylinder/object_radii", "box/object_radii", "cylinder/design.object_radii",
                         "box/design.object_radii"}
    assert study.radii == pytest.approx((0.01, 0.015, 0.02, 0.025))
    assert diff["box/object_radii"][1] == pytest.approx((0.02,))


def test_splayed_rest_tilts_the_bases_only():
    diff, study = changed("splayed-rest")
    assert set(diff) == {"cylinder/design.palm.base_tilt", "box/design.palm.base_tilt"}
    assert diff["box/design.palm.base_tilt"] == (None, f"{SPLAYED_TILT_DEG:g} deg")
    assert study.series[0].design.palm.base_tilt == pytest.approx(math.radians(SPLAYED_TILT_DEG))


@pytest.mark.parametrize("height", ["0", "20"])
def test_base_height_moves_the_base_joints_only(height):
    diff, _ = changed(f"base-height-{height}mm")
    assert diff == {f"{s}/design.palm.base_height": ("10 mm", f"{height} mm") for s in ("cylinder", "box")}


def test_readings_sweep_the_spacing_past_the_paper_range():
    base, res = readings_base_study("quick")
    spacings = [v * 1e3 for v in base.series[0].parameters[1].values]
    assert spacings == pytest.approx([10.0 * k for k in range(11)])
    assert len({r.name for r in READINGS}) == len(READINGS)


def test_unknown_reading_is_a_design_error():
    with pytest.raises(DesignError) as error:
        reading("sizes-are-radii")
    assert error.value.field == "reading" and "as-written" in str(error.value)


def test_readings_to_confirm_are_those_that_agree_with_a_finding():
    from handeval.analysis.readings_run import readings_to_confirm

    def verdict(name, goal, spacing, orientation, box):
        flags = {"spacing": spacing, "orientation": orientation, "box": box}
        return {"reading": name, "goal": goal, "findings": {f: {"agrees": a} for f, a in flags.items()}}

    verdicts = [
        verdict("as-written", "stable", False, False, False),
        verdict("as-written", "paper", False, False, True),  # agrees under one goal only
        verdict("finger-20mm", "stable", False, False, False),  # agrees with nothing under either goal
        verdict("finger-20mm", "paper", False, False, False),
        verdict("splayed-rest", "stable", False, True, False),
        verdict("splayed-rest", "paper", False, True, True),
        verdict("sizes-are-diameters", "stable", False, False, False),
        verdict("sizes-are-diameters", "paper", True, False, False),
    ]
    assert readings_to_confirm(verdicts) == ["as-written", "splayed-rest", "sizes-are-diameters"]
    assert readings_to_confirm(verdicts[2:4]) == []


@pytest.mark.parametrize("name", READING_NAMES)
def test_fine_differs_from_quick_in_the_grids_only(name):
    """The confirmation compares resolutions: the same series, radii and sweep, finer grids, no whole-hand step."""
    quick, _ = reading_study(name, "quick")
    fine, res = reading_study(name, "fine")
    assert [(s.name, s.object_radii, s.parameters, s.design) for s in fine.series] == [
        (s.name, s.object_radii, s.parameters, s.design) for s in quick.series]
    assert fine.grid.finger_spacing < quick.grid.finger_spacing and fine.grid.hand_spacing < quick.grid.hand_spacing
    assert fine.grid.replace(finger_spacing=1.0, hand_spacing=1.0) == quick.grid.replace(finger_spacing=1.0,
                                                                                         hand_spacing=1.0)
    assert fine.grid.whole_hand == "off"
