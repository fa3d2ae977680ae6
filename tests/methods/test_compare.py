"""`handeval compare` on tiny grids: the report is produced, and its numbers are those of its data files."""

import json

import numpy as np
import pytest
import xarray as xr

from handeval import load_field
from handeval.cli import run_app
from handeval.design.toml_format import design_from_toml
from handeval.methods.compare import region_comparison, restoring_forces
from handeval.methods.compare_report import fmt
from handeval.methods.direct import held_on_palm
from handeval.methods.superposition import compare_fields

RADIUS = 0.03


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory, examples_dir):
    # The paper hand with s = 60 mm: a 30 mm sphere fits on the palm between the fingers.
    folder = tmp_path_factory.mktemp("compare")
    text = (examples_dir / "paper_hand.toml").read_text().replace('spacing = "30 mm"', 'spacing = "60 mm"')
    design_file = folder / "wide.toml"
    design_file.write_text(text)
    out = folder / "report"
    assert run_app(["compare", str(design_file), "--radius", "30mm", "--resolution", "test", "-o", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def summary(report_dir):
    return json.loads((report_dir / "summary.json").read_text())


def test_report_and_figures_are_written(report_dir):
    text = (report_dir / "report.md").read_text()
    for heading in ("## 1. Method 1 region against method 3 region", "## 2. Method 2", "## 3. Whole hand against superposition"):
        assert heading in text
    for name in ("regions.png", "pullout.png", "superposition.png", "pullout_curves_mu0.png", "pullout_curves_mu0.5.png"):
        assert (report_dir / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"{name})" in text


def _case_files(report_dir, tag):
    direct = xr.open_dataset(report_dir / "data" / f"method1_{tag}.nc", engine="h5netcdf")
    field = load_field(report_dir / "data" / f"method3_{tag}.nc")
    pull = xr.open_dataset(report_dir / "data" / f"method2_{tag}.nc", engine="h5netcdf")
    return direct, field, pull


@pytest.mark.parametrize("index, tag", [(0, "mu0"), (1, "mu0.5")])
def test_region_numbers_match_data_files(report_dir, summary, index, tag):
    case = summary["cases"][index]
    direct, field, _ = _case_files(report_dir, tag)
    design = design_from_toml(direct.attrs["design_toml"])
    points = direct["starts"].values
    np.testing.assert_array_equal(points, field.dataset["points"].values)  # both methods on the same points
    outcome = direct["outcome"].values
    counts = case["method1_outcomes"]
    assert [counts[k] for k in ("acquired", "held", "ejected", "missed", "failed")] == np.bincount(outcome, minlength=5).tolist()
    on_palm = held_on_palm(outcome, direct["final_position"].values, direct["finger_contact"].values, RADIUS,
                           design.palm.radius)
    again = region_comparison(
        design, RADIUS, points, outcome, field.dataset["force"].values[:, -1], field.valid[:, -1],
        friction=case["friction"], held_on_palm=on_palm,
    ).summary()
    regions = case["regions"]
    for key in ("jaccard", "method1_volume_cm3", "method3_volume_cm3", "both_volume_cm3", "compared_elements"):
        np.testing.assert_equal(regions[key], again[key])  # NaN (nothing to compare) equals NaN
    union = regions["method1_volume_cm3"] + regions["method3_volume_cm3"] - regions["both_volume_cm3"]
    if union > 0:
        assert regions["jaccard"] == pytest.approx(regions["both_volume_cm3"] / union, rel=1e-12)
    side = regions["where"]["method3_only"]["side_cm3"]
    assert sum(side.values()) == pytest.approx(regions["method3_only_volume_cm3"], rel=1e-12, abs=1e-12)
    row = f"| {fmt(case['friction'])} | {fmt(again['method1_volume_cm3'])} | {fmt(again['method3_volume_cm3'])} | "
    assert row + f"{fmt(again['both_volume_cm3'])} | {fmt(again['jaccard'])} |" in (report_dir / "report.md").read_text()


@pytest.mark.parametrize("index, tag", [(0, "mu0"), (1, "mu0.5")])
def test_pullout_numbers_match_data_files(report_dir, summary, index, tag):
    rows = summary["cases"][index]["pullout"]
    _, field, pull = _case_files(report_dir, tag)
    np.testing.assert_array_equal([r["pullout_force_N"] for r in rows], pull["pullout_force"].values)
    ds = field.dataset
    again = restoring_forces(
        ds["points"].values, ds["force"].values[:, -1], field.valid[:, -1], pull["grasp_position"].values,
        pull["directions"].values, summary["spacing_mm"] * 1e-3 / 4,
    )  # fmt: skip
    np.testing.assert_array_equal([r["method3_max_restoring_N"] for r in rows], again.max_restoring)
    text = (report_dir / "report.md").read_text()
    for r in rows:
        assert f"| {fmt(r['pullout_force_N'])} |" in text


def test_frictional_pullout_holds_and_method3_resists(summary):
    # with friction the grasp forms and every direction releases at a positive, finite force;
    # method 3 pushes the object back towards the grasp along every pull direction.
    rows = summary["cases"][1]["pullout"]
    for r in rows:
        assert r["status"] == 0 and 0 < r["pullout_force_N"] < np.inf
        assert r["method3_max_restoring_N"] > 0


def test_superposition_numbers_match_data_files(report_dir, summary):
    full = load_field(report_dir / "data" / "method3_mu0.nc")
    finger = load_field(report_dir / "data" / "method3_finger0_mu0.nc")
    design = design_from_toml(full.dataset.attrs["design_toml"])
    again = compare_fields(design, full, finger).summary()
    sup = summary["superposition"]
    for key in ("median_relative_difference", "p95_relative_difference", "full_volume_m3", "superposed_volume_m3", "compared_points"):
        assert sup[key] == again[key] or (np.isnan(sup[key]) and np.isnan(again[key]))
    assert sup["compared_points"] > 0
    assert f"| {fmt(again['median_relative_difference'])} | {fmt(again['p95_relative_difference'])} |" in (
        report_dir / "report.md"
    ).read_text()


@pytest.mark.parametrize(
    "args, field",
    [(["--resolution", "huge"], "resolution"), (["--radius", "-3mm"], "--radius"), (["--medium", "honey"], "medium"),
     (["--method1", "fast"], "--method1")],
)
def test_compare_bad_input_is_one_line_exit_2(tmp_path, examples_dir, capsys, args, field):
    out = tmp_path / "out"
    argv = ["compare", str(examples_dir / "paper_hand.toml"), "--radius", "30mm", "-o", str(out)]
    for i in range(0, len(args), 2):
        if args[i] in argv:
            argv[argv.index(args[i]) + 1] = args[i + 1]
        else:
            argv += args[i : i + 2]
    assert run_app(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0]
    assert not out.exists()


def test_two_empty_regions_are_nothing_to_compare():
    """Empty against empty is never agreement: the Jaccard is NaN and the report says so."""
    from handeval.methods.compare_report import region_findings, superposition_findings
    from handeval.methods.superposition import region_jaccard

    empty = np.zeros(4, dtype=bool)
    assert np.isnan(region_jaccard(empty, empty, np.ones(4)))
    regions = {"compared_elements": 12, "method1_volume_cm3": 0.0, "method3_volume_cm3": 0.0, "goal": "stable"}
    (text,) = region_findings({"friction": 0.0, "regions": regions})
    assert "nothing to compare" in text and "regions agree (" not in text
    sup = {"compared_points": 5, "median_relative_difference": 0.1, "p95_relative_difference": 0.2,
           "max_abs_difference_N": 1.0, "full_volume_m3": 0.0, "superposed_volume_m3": 0.0,
           "volume_jaccard": float("nan"), "fingers_interfere": False}
    assert "nothing to compare" in superposition_findings(sup)[0]


def test_the_report_names_both_goals(summary, report_dir):
    text = (report_dir / "report.md").read_text()
    for case in summary["cases"]:
        assert set(case["regions_by_goal"]) == {"stable", "paper"}
        assert case["regions"] == case["regions_by_goal"][summary["goal"]]
    assert "| stable |" in text and "| paper |" in text


def test_the_report_page_loads_offline_in_a_browser(report_dir, summary, browser):
    from browser_pages import check_pages

    checks = check_pages(browser, report_dir, {"report.html": 1})  # the regions in 3-D, interactive
    assert len(checks["report.html"].figures[0]["parts"]) == 1 + len(summary["cases"])  # one scene per friction case
    text = (report_dir / "report.html").read_text()
    for name in ("regions.png", "pullout.png", "superposition.png"):
        assert f'src="{name}"' in text
    assert f"<td>{fmt(summary['cases'][0]['friction'])}</td><td>{fmt(summary['cases'][0]['regions']['method1_volume_cm3'])}</td>" in text


@pytest.mark.parametrize("index, tag", [(0, "mu0"), (1, "mu0.5")])
def test_rest_checks_come_from_method1s_data(report_dir, summary, index, tag):
    """The rests checked are method 1's most common end points on the palm (its data file), and the report names
    every check and how many of method 3's seats hold."""
    from handeval.methods.rest_checks import method1_rests

    checks = summary["cases"][index]["rest_checks"]
    direct, _, _ = _case_files(report_dir, tag)
    design = design_from_toml(direct.attrs["design_toml"])
    on_palm = held_on_palm(direct["outcome"].values, direct["final_position"].values, direct["finger_contact"].values,
                           RADIUS, design.palm.radius)
    expected = method1_rests(direct["final_position"].values, on_palm, RADIUS, 6)
    assert [r["weight"] for r in checks["method1_rests"]] == [n for _, n in expected]
    for r, (p, _) in zip(checks["method1_rests"], expected):
        np.testing.assert_allclose(r["position_mm"], p * 1e3)
        if r["status"] <= 2:
            assert r["into_palm_N"] is not None and r["along_palm_N"] >= 0
    assert len(checks["method3_seats"]) <= 5
    assert checks["seats_held"] == sum(r["held_on_palm"] for r in checks["method3_seats"])
    text = (report_dir / "report.md").read_text()
    assert "### Rests checked by the other method" in text
    mu = fmt(summary["cases"][index]["friction"])
    n = len(checks["method3_seats"])
    if n:
        what = "largest stable seat" if n == 1 else f"{n} largest stable seats"
        assert f"mu = {mu}: method 1 released at rest at method 3's {what} holds the sphere at {checks['seats_held']} of {n}." in text
    else:
        assert f"mu = {mu}: method 3's region has no stable seat at the palm to check." in text


def test_method1_in_its_quasi_static_mode_is_the_reference_when_asked(tmp_path, examples_dir, report_dir, summary):
    """`--method1 quasi-static`: method 1's outcomes are direct_test(..., quasi_static=True)'s at the same starts (its
    own slow ramp, not the resolution's), the report and summary name the mode, and method 3's field is unchanged."""
    from handeval.methods.compare import SYMMETRY_BREAK
    from handeval.methods.direct import direct_test
    from handeval.methods.freebody import with_friction

    text = (examples_dir / "paper_hand.toml").read_text().replace('spacing = "30 mm"', 'spacing = "60 mm"')
    design_file = tmp_path / "wide.toml"
    design_file.write_text(text)
    out = tmp_path / "report"
    assert run_app(["compare", str(design_file), "--radius", "30mm", "--resolution", "test", "--method1", "quasi-static",
                    "-o", str(out), "--quiet"]) == 0
    quasi = json.loads((out / "summary.json").read_text())
    assert quasi["method1_mode"] == "quasi-static" and summary["method1_mode"] == "water"
    assert "quasi-static mode" in (out / "report.md").read_text()
    for index, tag in ((0, "mu0"), (1, "mu0.5")):
        mu = float(quasi["cases"][index]["friction"])
        direct, field, _ = _case_files(out, tag)
        design = design_from_toml(direct.attrs["design_toml"])
        again = direct_test(with_friction(design, mu), object_radius=RADIUS, starts=direct["starts"].values, friction=mu,
                            symmetry_break=SYMMETRY_BREAK, quasi_static=True)
        assert np.array_equal(direct["outcome"].values, again.outcome), tag
        water, _, _ = _case_files(report_dir, tag)
        moved = (direct["final_position"].values != water["final_position"].values).any()
        assert moved, tag  # another loading path: the free sphere ends elsewhere
        water_field = load_field(report_dir / "data" / f"method3_{tag}.nc")
        assert np.array_equal(field.dataset["force"].values, water_field.dataset["force"].values), tag
