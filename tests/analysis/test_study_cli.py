"""``handeval study`` on the shipped example (coarse overrides): outputs, and a rerun taken from the store."""

from __future__ import annotations

from handeval.cli import run_app
from handeval.report.table import read_csv

# The paper's test grid (handeval.analysis.paper.RESOLUTIONS["test"]): its fields are in the shared store.
ARGS = ["--finger-spacing", "25mm", "--hand-spacing", "20mm", "--radii", "40mm", "--tendon-levels", "2", "--workers", "1", "--quiet"]


def test_the_example_study_runs_and_a_rerun_computes_nothing(tmp_path, examples_dir, shared_store):
    out = tmp_path / "study"
    args = [*ARGS, "--store-dir", str(shared_store)]
    assert run_app(["study", str(examples_dir / "paper_analysis2.toml"), "-o", str(out), *args]) == 0
    rows = read_csv(out / "results.csv")
    assert len(rows) == 2 * 4 * 8  # two shapes x 4 orientations x 8 spacings, one radius
    assert {r["series"] for r in rows} == {"cylinder", "box"}
    assert (out / "volume_by_parameter.png").read_bytes().startswith(b"\x89PNG")
    report = (out / "report.md").read_text()
    assert "2 finger fields" in report  # 64 layouts, one field per phalanx shape
    first = (out / "results.csv").read_text()

    assert run_app(["study", str(examples_dir / "paper_analysis2.toml"), "-o", str(out), *args]) == 0
    assert (out / "results.csv").read_text() == first  # the same numbers, from the stored fields
    report = (out / "report.md").read_text()
    assert "0 points simulated" in report and " 0 layouts computed, 64 taken from the store" in report


def test_a_bad_study_file_is_one_line_and_exit_2(tmp_path, capsys, examples_dir):
    bad = tmp_path / "bad.toml"
    bad.write_text(f'[[series]]\ndesign = "{examples_dir / "paper_hand.toml"}"\n[series.vary]\n"finger.joints[0].stiffnes" = "0.1 N*m/rad"\n')
    assert run_app(["study", str(bad), "-o", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "stiffnes" in err[0]


def test_the_study_report_page_loads_offline_in_a_browser(tmp_path, examples_dir, shared_store, browser):
    from browser_pages import check_pages

    out = tmp_path / "study"
    assert run_app(["study", str(examples_dir / "paper_analysis2.toml"), "-o", str(out), *ARGS, "--store-dir", str(shared_store)]) == 0
    check_pages(browser, out, {"report.html": 0})
    text = (out / "report.html").read_text()
    assert 'src="volume_by_parameter.png"' in text and "<h2" in text and "<table>" in text
    assert f"<td>{read_csv(out / 'results.csv')[0]['series']}</td>" in text
