"""The planar field on a tiny grid: mirror symmetry, the Fig. 5 plot, the data and the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from handeval import load_design
from handeval.analysis.planar import RESOLUTIONS, PlanarAnalysis, planar_field, planar_grid, planar_region, default_goal
from handeval.analysis.planar_plot import GOAL_COLOUR, REGION_COLOUR, fig5_html, fig5_png
from handeval.analysis.planar_settle import CoupledSettings
from handeval.cli import run_app
from tolerances import PLANAR_MIRROR_ATOL_N, PLANAR_MIRROR_REGION_RTOL

SPACING, LEVELS = RESOLUTIONS["test"]


@pytest.fixture(scope="module")
def design(examples_dir):
    return load_design(examples_dir / "planar_coupled.toml")


@pytest.fixture(scope="module")
def analysis(design) -> PlanarAnalysis:
    field = planar_field(design, spacing=SPACING, settings=CoupledSettings(levels=LEVELS))
    goal = default_goal(float(field.attrs["object_radius"]), SPACING)
    return PlanarAnalysis(field=field, region=planar_region(field, goal=goal), goal=goal)


def _mirror_index(points: np.ndarray) -> np.ndarray:
    key = {(round(x, 9), round(z, 9)): i for i, (x, _, z) in enumerate(points)}
    return np.array([key[(round(-x, 9), round(z, 9))] for x, _, z in points])


def test_grid(design):
    points = planar_grid(design, 0.03, SPACING)
    assert np.all(points[:, 1] == 0.0)
    assert points[:, 2].min() == pytest.approx(0.03)  # the seat row: the object on the palm
    mirror = _mirror_index(points)  # raises if the grid is not symmetric about x = 0
    np.testing.assert_array_equal(points[mirror, 0], -points[:, 0])


def test_mirror_symmetry(analysis):
    """The symmetric hand's field is mirror-symmetric about x = 0; the region within the grid artefact."""
    ds = analysis.field
    points = ds["points"].values
    mirror = _mirror_index(points)
    status = ds["status"].values
    np.testing.assert_array_equal(status, status[mirror])
    valid = status[:, -1] <= 2
    assert valid.sum() >= 20 and (np.abs(ds["force"].values[valid, -1]).max() > 0.1)
    flip = np.array([-1.0, 1.0, 1.0])
    force = ds["force"].values
    # Off the midline a point and its mirror image are mirrored simulations.
    off = valid & (points[:, 0] != 0.0)
    np.testing.assert_allclose(force[off], (force[mirror] * flip)[off], atol=PLANAR_MIRROR_ATOL_N)
    # On the midline the symmetric state is unstable where the fingers, in one plane, meet each
    # other off their tips: one slides over the other (a pitchfork) and the settled state is one
    # of two mirror branches. Where the settled pose is symmetric, the force is too.
    qpos = ds["qpos"].values[:, -1]
    n = qpos.shape[1] // 2
    symmetric_pose = np.abs(qpos[:, :n] - qpos[:, n:]).max(axis=1) < 1e-6
    on = valid & (points[:, 0] == 0.0) & symmetric_pose
    assert on.any()
    np.testing.assert_allclose(force[on, -1, 0], 0.0, atol=PLANAR_MIRROR_ATOL_N)
    tension = ds["tension"].values
    np.testing.assert_allclose(tension[valid], tension[mirror][valid], rtol=1e-6)
    # The region: a grid's triangulation has one diagonal direction, so it is not
    # mirror-symmetric element by element; its halves agree within the artefact.
    region = analysis.region
    x = region.centroids[:, 0]
    area = region.element_volume * region.reaches_goal
    left, right = area[x < 0].sum(), area[x > 0].sum()
    assert left > 0 and right > 0
    assert abs(left - right) <= PLANAR_MIRROR_REGION_RTOL * (left + right)


def test_region_reaches_the_palm(analysis):
    region = analysis.region
    assert region.goal_count > 0
    assert region.count > region.goal_count  # some triangles lead into the goal from outside it
    assert analysis.area == pytest.approx(float(region.element_volume[region.reaches_goal].sum()))
    # away from the travel limit the tension is at least F_act / (2 cos theta0) (eq. 3 at rest);
    # at the limit the actuator rests on its stop and the fingers set the locked tension
    ds = analysis.field
    valid = (ds["status"].values[:, -1] <= 2) & (ds["travel_limit"].values[:, -1] == 0)
    assert valid.any() and (ds["travel_limit"].values[:, -1] == 1).any()
    coupling = analysis.field.attrs
    cos0 = np.sqrt(1 - (coupling["x_gap"] / coupling["initial_gap"]) ** 2)
    assert np.all(ds["tension"].values[valid, -1] >= ds["actuator_force"].values[-1] / (2 * cos0) * (1 - 1e-9))


def test_fig5_png(analysis, tmp_path):
    import matplotlib.image

    path = fig5_png(analysis, tmp_path / "fig5.png")
    image = matplotlib.image.imread(path)[:, :, :3]
    assert image.shape[0] > 300 and image.shape[1] > 300

    def share(colour: str) -> float:
        rgb = np.array([int(colour[i : i + 2], 16) for i in (1, 3, 5)]) / 255.0
        # fills are drawn at alpha 0.85 on white
        blended = 0.85 * rgb + 0.15
        return float((np.abs(image - blended).max(axis=2) < 0.03).mean())

    assert share(REGION_COLOUR) > 0.01  # the triangles that lead to the palm
    assert share(GOAL_COLOUR) > 0.002  # the goal at the palm
    html = fig5_html(analysis, tmp_path / "fig5.html").read_text()
    assert "plotly" in html and "leads to the palm" in html and "goal at the palm" in html


def test_cli(examples_dir, tmp_path, capsys, browser):
    from browser_pages import check_pages

    out = tmp_path / "planar"
    code = run_app(["planar", str(examples_dir / "planar_coupled.toml"), "-o", str(out), "--resolution", "test"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "acquisition region" in printed
    for name in ("planar_fig5.png", "planar_fig5.html", "planar_field.nc", "planar_field.csv", "planar_region.csv"):
        assert (out / name).stat().st_size > 0
    summary = json.loads((out / "planar_summary.json").read_text())
    ds = xr.load_dataset(out / "planar_field.nc", engine="h5netcdf")
    assert summary["n_points"] == ds.sizes["point"]
    assert summary["area_m2"] > 0
    csv = np.genfromtxt(out / "planar_field.csv", delimiter=",", names=True)
    np.testing.assert_array_equal(csv["force_x_N"], ds["force"].values[:, -1, 0])
    region_csv = np.genfromtxt(out / "planar_region.csv", delimiter=",", names=True)
    assert region_csv["area_m2"][region_csv["reaches_goal"] == 1].sum() == pytest.approx(summary["area_m2"])
    # the report: its numbers are the summary's; both pages load offline and draw Fig. 5
    report = (out / "report.md").read_text()
    assert f"| triangles leading to the palm | {summary['count']} of {summary['n_elements']} |" in report
    assert f"| area [cm^2] | {summary['area_m2'] * 1e4:.4g} |" in report
    checks = check_pages(browser, out, {"report.html": 1, "planar_fig5.html": 1})
    assert all(len(c.figures[0]["parts"]) == 1 for c in checks.values())  # a 2-D figure: no 3-D scene
    assert (out / "planar_fig5.html").stat().st_size < 200_000  # plotly.js is not inlined, it is plotly.min.js
    text = (out / "report.html").read_text()
    assert 'src="planar_fig5.png"' in text and "Acquisition region" in text


def test_cli_bad_input(examples_dir, tmp_path, capsys):
    assert run_app(["planar", str(examples_dir / "paper_hand.toml"), "-o", str(tmp_path), "--resolution", "test"]) == 2
    assert "actuator.transmission" in capsys.readouterr().err
    assert run_app(["planar", str(examples_dir / "planar_coupled.toml"), "--resolution", "huge"]) == 2
    assert run_app(["planar", str(examples_dir / "planar_coupled.toml"), "--radius=-3mm"]) == 2
    assert not any(tmp_path.iterdir())
