"""The cross-validation suite (issue 11): method 1 against method 3 case by case, on real simulations."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from handeval import load_design, with_layout
from handeval.design.errors import DesignError
from handeval.methods import direct_test, pullout_test
from handeval.methods.crossval import DISAGREEMENT_PLACES, SuiteGrid, load_suite, mirror_symmetric, run_case, suite_summary
from handeval.methods.direct import ACQUIRED
from handeval.methods.pullout import PULLED_OUT, PullSettings

# A tiny grid for CI: 3 x 3 x 2 starts at 20 mm (12 simulated with the mirror).
TINY = SuiteGrid(spacing=0.02, half_width=0.02, height=0.02)
# The suite's cases run at the tiny size in CI: one per phalanx shape and friction (the whole suite is bench/crossval.py).
TINY_CASES = (0, 1, 5, 6)
# The case of the tiny suite that is dumped and also run in method 1's quasi-static mode (index into the suite).
DUMPED = 0


@pytest.fixture(scope="module")
def suite(examples_dir):
    return load_suite(examples_dir / "crossval_suite.toml")


def test_the_shipped_suite_has_what_the_issue_asks(suite):
    grid, cases = suite
    assert len(cases) >= 8 and grid.spacing == pytest.approx(0.01)
    shapes = {p.shape for c in cases for p in c.design.finger.phalanges}
    assert shapes == {"cylinder", "box"}
    assert {c.friction for c in cases} == {0.0, 0.5}
    assert min(c.radius for c in cases) >= 0.02 - 1e-12 and max(c.radius for c in cases) <= 0.05 + 1e-12
    assert len({(round(math.degrees(c.design.fingers[1].angle)), round(c.design.fingers[0].spacing * 1e3)) for c in cases}) >= 3
    assert all(mirror_symmetric(c.design) for c in cases)


@pytest.fixture(scope="module")
def tiny_dump(tmp_path_factory):
    return tmp_path_factory.mktemp("crossval") / f"case-{DUMPED}.npz"


@pytest.fixture(scope="module")
def tiny_results(suite, tiny_dump):
    _, cases = suite
    # case DUMPED (frictionless: its quasi-static mode is the cheapest) also runs method 1's quasi-static mode
    return [run_case(cases[i], TINY, dump=tiny_dump if i == DUMPED else None, quasi_static=i == DUMPED)
            for i in TINY_CASES]


def test_the_tiny_cases_cover_every_shape_and_friction(suite):
    _, cases = suite
    covered = {(cases[i].design.finger.phalanges[0].shape, cases[i].friction) for i in TINY_CASES}
    assert covered == {(shape, mu) for shape in ("cylinder", "box") for mu in (0.0, 0.5)}


def test_the_suite_runs_at_a_tiny_size(suite, tiny_results):
    _, cases = suite
    assert [r["name"] for r in tiny_results] == [cases[i].name for i in TINY_CASES]
    for res in tiny_results:
        assert res["points"] == 18 and res["simulated_starts"] == 12
        assert sum(res["method1_outcomes"].values()) == res["points"]
        for reading in ("stable", "paper", "stable-ramp"):
            r = res["readings"][reading]
            empty = r["method1_volume_cm3"] == 0 and r["method3_volume_cm3"] == 0
            assert r["nothing_to_compare"] == empty
            assert math.isnan(r["jaccard"]) == empty  # two empty regions are never agreement
            if not empty:
                assert 0 <= r["jaccard"] <= 1
            for side in ("method3_only_cm3", "method1_only_cm3"):
                assert set(r[side]) == set(DISAGREEMENT_PLACES)
    summary = suite_summary(tiny_results)
    for reading in ("stable", "paper", "stable-ramp"):  # against method 1 in water: every case
        assert summary[reading]["frictionless"]["cases"] + summary[reading]["friction"]["cases"] == len(TINY_CASES)


def test_a_dumped_case_gives_the_same_readings_without_simulating(suite, tiny_results, tiny_dump):
    """The arrays run_case dumps reproduce its readings (the stable goal on held_on_palm, the paper's on outcome)."""
    from handeval.methods.compare import region_comparison

    _, cases = suite
    case, arrays, result = cases[DUMPED], np.load(tiny_dump), tiny_results[TINY_CASES.index(DUMPED)]
    assert arrays["force"].shape == (18, arrays["valid"].shape[1], 3) and float(arrays["friction"]) == case.friction
    for goal in ("stable", "paper"):
        cmp = region_comparison(case.design, case.radius, arrays["points"], arrays["outcome"], arrays["force"][:, -1],
                                arrays["valid"][:, -1], goal=goal, friction=case.friction,
                                held_on_palm=arrays["held_on_palm"])
        reading = result["readings"][goal]
        assert cmp.method1_volume * 1e6 == pytest.approx(reading["method1_volume_cm3"], abs=1e-9)
        assert cmp.method3_volume * 1e6 == pytest.approx(reading["method3_volume_cm3"], abs=1e-9)


def test_the_quasi_static_mode_is_compared_too(tiny_results):
    """With quasi_static, the readings are computed against method 1's quasi-static mode as well, and method 1's
    two modes are compared with each other under each goal."""
    res = tiny_results[TINY_CASES.index(DUMPED)]
    assert set(res["readings_quasi_static"]) == set(res["readings"]) == {"stable", "paper", "stable-ramp"}
    assert sum(res["method1_quasi_static_outcomes"].values()) == res["points"]
    assert set(res["method1_modes"]) == {"stable", "paper"}
    for goal, modes in res["method1_modes"].items():
        # the modes are compared where neither failed: at most the volumes each reading compared
        assert modes["water_cm3"] <= res["readings"][goal]["method1_volume_cm3"] + 1e-9
        assert modes["quasi_static_cm3"] <= res["readings_quasi_static"][goal]["method1_volume_cm3"] + 1e-9
        assert modes["nothing_to_compare"] == math.isnan(modes["jaccard"])
    assert all("readings_quasi_static" not in r and "method1_modes" not in r
               for i, r in zip(TINY_CASES, tiny_results) if i != DUMPED)
    summary = suite_summary(tiny_results)
    assert summary["stable / quasi-static"]["frictionless"]["cases"] == 1
    assert summary["method 1 modes / stable"]["frictionless"]["cases"] == 1
    assert summary["method 1 modes / stable"]["friction"]["cases"] == 0


def test_a_dump_is_reused_only_for_its_own_case(suite, tiny_results, tiny_dump):
    """A dumped case run again from its dump simulates nothing and gives the same numbers; another case's dump
    (another friction) is refused, never silently reused."""
    _, cases = suite
    again = run_case(cases[DUMPED], TINY, reuse=tiny_dump, quasi_static=True)
    assert again["seconds"] == {}
    for label in ("readings", "readings_quasi_static", "method1_modes"):
        assert json.dumps(again[label], sort_keys=True) == json.dumps(tiny_results[TINY_CASES.index(DUMPED)][label],
                                                                      sort_keys=True)
    other = cases[1]
    assert other.friction != cases[DUMPED].friction
    with pytest.raises(DesignError, match="reuse"):
        run_case(other, TINY, reuse=tiny_dump)


def test_another_release_seed_is_another_simulation(suite, tiny_results, tiny_dump):
    """Method 1 released with another seed (bench/crossval_repeat.py) starts 0.2 mm off its nodes in other directions:
    a key of its own (the seed-0 dump is refused for it), method 3 left out when asked, and other paths."""
    from handeval.methods.crossval import case_key, simulate_case

    _, cases = suite
    case = cases[DUMPED]
    assert case_key(case, TINY, 1) != case_key(case, TINY) == case_key(case, TINY, 0)
    with np.load(tiny_dump) as stored:
        seed0 = {k: stored[k] for k in stored.files}
    with pytest.raises(DesignError, match="reuse"):
        simulate_case(case, TINY, reuse=seed0, release_seed=1)
    seed1, seconds = simulate_case(case, TINY, release_seed=1, method3=False)
    assert "force" not in seed1 and "method3" not in seconds and str(seed1["key"]) == case_key(case, TINY, 1)
    assert seed1["outcome"].shape == seed0["outcome"].shape
    assert not np.array_equal(seed1["final_position"], seed0["final_position"])  # released elsewhere: other paths


def test_a_stored_case_is_read_back_or_refused(suite, tiny_results, tiny_dump, tmp_path):
    """crossval.stored_case (the bench scripts that read a suite's dump): the dump's arrays, nothing simulated; a
    missing file is an error naming reuse."""
    from handeval.methods.crossval import stored_case

    _, cases = suite
    arrays = stored_case(cases[DUMPED], TINY, tiny_dump.parent, DUMPED)
    with np.load(tiny_dump) as stored:
        assert np.array_equal(arrays["force"], stored["force"]) and np.array_equal(arrays["outcome"], stored["outcome"])
    with pytest.raises(DesignError, match="reuse"):
        stored_case(cases[DUMPED], TINY, tmp_path, DUMPED)


def test_the_mirror_maps_every_start_to_a_simulated_image():
    """Only y >= 0 is simulated for a symmetric layout; every other start is the image of a simulated one."""
    from handeval.methods.crossval import _mirror_index, suite_points

    points = suite_points(0.04, TINY)
    half, index = _mirror_index(points)
    assert np.all(points[half, 1] >= 0) and len(half) < len(points)
    images = np.column_stack([points[:, 0], np.abs(points[:, 1]), points[:, 2]])
    np.testing.assert_allclose(points[half][index], images, atol=1e-12)


def test_a_layout_that_is_not_symmetric_is_not_mirrored(paper_design):
    assert mirror_symmetric(with_layout(paper_design, math.radians(120), 0.07))
    turned = paper_design.replace(fingers=tuple(dataclasses.replace(p, angle=p.angle + 0.1) for p in paper_design.fingers))
    assert not mirror_symmetric(turned)


def test_method1_acquires_what_method2_shows_is_held(examples_dir):
    """Box hand, s = 70 mm, r = 40 mm, friction 0.5: the pull-out test finds a grasp that holds
    along the palm normal, and the direct test started at the seat acquires the sphere."""
    box = with_layout(load_design(examples_dir / "paper_hand_box.toml"), math.radians(120), 0.07)
    radius = 0.04
    pull = pullout_test(box, object_radius=radius, directions=np.array([[0.0, 0.0, 1.0]]), friction=0.5,
                        pull=PullSettings(growth=2.0, bisections=1, level_time=0.5))
    assert pull.status[0] == PULLED_OUT and pull.pullout_force[0] > 0  # held until a finite force pulls it out
    direct = direct_test(box, object_radius=radius, starts=np.array([[0.0, 0.0, radius + 1e-4]]), friction=0.5)
    assert direct.outcome[0] == ACQUIRED


def test_only_a_symmetric_layout_has_its_results_mirrored(paper_design):
    """A symmetric layout simulates y >= 0 and negates y of its mirrored points' vectors; a layout that is not
    symmetric simulates every point and flips nothing (its y < 0 results are its own)."""
    from handeval.methods.crossval import _simulation_plan, suite_points

    points = suite_points(0.04, TINY)
    symmetric = with_layout(paper_design, math.radians(120), 0.07)
    half, index, flip = _simulation_plan(symmetric, points)
    assert len(half) < len(points)
    np.testing.assert_array_equal(flip[:, 1], np.where(points[:, 1] < 0, -1.0, 1.0))
    turned = symmetric.replace(fingers=tuple(dataclasses.replace(p, angle=p.angle + 0.1) for p in symmetric.fingers))
    half, index, flip = _simulation_plan(turned, points)
    np.testing.assert_array_equal(half, np.arange(len(points)))
    np.testing.assert_array_equal(index, np.arange(len(points)))
    assert np.all(flip == 1.0)
