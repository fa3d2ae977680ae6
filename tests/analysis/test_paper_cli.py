"""``handeval paper --resolution test`` end to end: outputs exist, and the report's numbers are the CSV's."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from handeval.cli import run_app
from handeval.report.table import read_csv

FIGURES = ("fig7_force_fields.png", "fig8_regions.png", "fig9_volume_curves.png", "report.html")


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory, shared_store):
    out = tmp_path_factory.mktemp("paper")
    code = run_app(["paper", "--resolution", "test", "-o", str(out), "--store-dir", str(shared_store), "--workers", "1", "--quiet"])
    assert code == 0
    return out


def test_every_output_is_written(paper_run):
    for name in ("results.csv", "findings.json", "report.md", *FIGURES):
        assert (paper_run / name).stat().st_size > 0, name
    for name in FIGURES:
        head = (paper_run / name).read_bytes()[:200]
        assert head.startswith(b"\x89PNG") if name.endswith(".png") else b"<html" in head.lower()


def test_the_table_holds_every_layout_with_its_counts(paper_run):
    from handeval.analysis.paper import RESOLUTIONS

    res = RESOLUTIONS["test"]
    rows = read_csv(paper_run / "results.csv")
    expected = len(res.thetas) * len(res.spacings) * (len(res.radii) + len(res.box_radii))
    assert len(rows) == expected
    for row in rows:
        assert 0 <= row["infeasible"] <= row["positions"]
        assert (row["count"] == 0) == (row["volume_cm3"] == 0.0)
        touching = footprints_overlap(row["theta_deg"], row["s_mm"], row["series"])
        assert ("finger-contact" in row["flags"]) == touching, row
        if row["s_mm"] == 0.0:
            assert row["infeasible"] > 0  # the object cannot sit where the fingers stand


def _rectangle(angle_deg, s_mm, depth, width):
    """Corners of a straight finger's footprint on the palm (mm): depth along the radius, width across."""
    a = math.radians(angle_deg)
    radial, tangent = np.array([math.cos(a), math.sin(a)]), np.array([-math.sin(a), math.cos(a)])
    centre = s_mm * radial
    return np.array([centre + i * depth / 2 * radial + j * width / 2 * tangent for i in (-1, 1) for j in (-1, 1)])


def _separated(a, b):
    for poly in (a, b):
        for edge in (poly[1] - poly[0], poly[2] - poly[0]):
            normal = np.array([-edge[1], edge[0]])
            pa, pb = a @ normal, b @ normal
            if pa.max() < pb.min() - 1e-9 or pb.max() < pa.min() - 1e-9:
                return True
    return False


def footprints_overlap(theta_deg, s_mm, series):
    """Independent check of finger contact at rest: the straight fingers' footprints (10 mm round or 60 x 10 mm boxes)."""
    angles = (0.0, theta_deg, -theta_deg)
    if series == "cylinder":  # circles of 5 mm radius
        centres = [s_mm * np.array([math.cos(math.radians(a)), math.sin(math.radians(a))]) for a in angles]
        return any(np.linalg.norm(centres[i] - centres[j]) < 10.0 for i in range(3) for j in range(i + 1, 3))
    rects = [_rectangle(a, s_mm, 10.0, 60.0) for a in angles]
    return any(not _separated(rects[i], rects[j]) for i in range(3) for j in range(i + 1, 3))


def _best_spacing_from_csv(rows, radius):
    by_s = {}
    for row in rows:
        if row["series"] == "cylinder" and row["radius_mm"] == radius:
            by_s.setdefault(row["s_mm"], []).append(row["volume_cm3"])
    means = {s: sum(v) / len(v) for s, v in sorted(by_s.items())}
    best = max(means, key=lambda s: means[s])
    return (best if means[best] > 0 else math.nan), means[best]


def test_the_findings_are_the_csv_numbers(paper_run):
    rows = read_csv(paper_run / "results.csv")
    findings = json.loads((paper_run / "findings.json").read_text())["findings"]
    report = (paper_run / "report.md").read_text()
    radii = sorted({r["radius_mm"] for r in rows if r["series"] == "cylinder"})
    for radius in radii:
        best, volume = _best_spacing_from_csv(rows, radius)
        stored = findings["spacing"]["per_radius"][f"{radius:g}"]
        assert (stored["best_s_mm"] is None) if math.isnan(best) else stored["best_s_mm"] == best
        assert stored["best_mean_volume_cm3"] == pytest.approx(volume, rel=1e-9, abs=1e-12)
        shown = "- (all regions empty)" if math.isnan(best) else f"{best:g}"
        assert f"| {radius:g} | {shown} | {volume:.1f} |" in report
    for radius, info in findings["box"]["per_radius"].items():
        box = max(r["volume_cm3"] for r in rows if r["series"] == "box" and r["radius_mm"] == float(radius) and r["theta_deg"] == 120)
        cyl = max(r["volume_cm3"] for r in rows if r["series"] == "cylinder" and r["radius_mm"] == float(radius) and r["theta_deg"] == 120)
        assert info["box_volume_cm3"] == pytest.approx(box) and info["cylinder_volume_cm3"] == pytest.approx(cyl)
        ratio = box / cyl if cyl > 0 else None
        assert info["ratio_best"] == (pytest.approx(ratio) if ratio is not None else None)
    # the per-layout table of the report repeats the CSV's infeasible counts
    for row in rows:
        line = (f"| {row['series']} | {row['theta_deg']:g} | {row['s_mm']:g} | {row['radius_mm']:g} | {row['positions']} | "
                f"{row['infeasible']} | {row['failed']} | {row['volume_cm3']:.1f} |")
        assert line in report, line


def test_the_report_states_stage_times_and_checks(paper_run):
    document = json.loads((paper_run / "findings.json").read_text())
    for stage in ("fields", "triangulation", "layouts", "checks", "figures", "total"):
        assert document["timings_s"][stage] >= 0
        assert re.search(rf"\| {stage} \| \d+\.\d\d \|", (paper_run / "report.md").read_text())
    checks = document["checks"]
    assert set(checks) >= {"grid", "scattered", "convergence", "layout"}
    assert len(checks["grid"]["volumes_cm3"]) == 3
    sectors = np.array(checks["grid"]["volumes_cm3"])
    assert sum(sectors) == pytest.approx(checks["grid"]["volume_cm3"], rel=1e-9, abs=1e-12)


def test_store_gc_keeps_every_chunk_the_paper_run_uses(paper_run, shared_store):
    from handeval.study.store import ResultStore

    before = sorted(p.name for p in shared_store.rglob("*.nc"))
    assert before, "the paper run stored its finger-field chunks"
    assert run_app(["store", "gc", str(shared_store)]) == 0
    after = sorted(p.name for p in shared_store.rglob("*.nc"))
    assert after == before
    ResultStore(shared_store)  # still opens


def test_the_pages_load_offline_in_a_browser_and_their_figures_render(paper_run, browser):
    from browser_pages import check_pages

    assert (paper_run / "plotly.min.js").stat().st_size > 1_000_000
    checks = check_pages(browser, paper_run, {"report.html": 2})  # Figs. 7 and 8 in the one page
    report = checks["report.html"]
    assert [len(f["parts"]) - 1 for f in report.figures] == [2, 5]  # Fig. 7: 2 scenes; Fig. 8: 4 cylinder + 1 box layouts
    text = (paper_run / "report.html").read_text()
    for heading in ("Finding 1: finger spacing", "Finding 3: box phalanges", "Wall time per stage"):
        assert heading in text
    assert 'src="fig9_volume_curves.png"' in text
