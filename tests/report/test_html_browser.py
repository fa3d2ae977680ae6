"""``write_html_report`` pages in headless Chromium, and the page check itself: it catches what it must."""

from __future__ import annotations

import numpy as np

from browser_pages import chromium_path
from handeval.report.html import write_html_report


def _figures():
    import plotly.graph_objects as go

    mesh = go.Figure(go.Mesh3d(x=[0, 1, 0, 0], y=[0, 0, 1, 0], z=[0, 0, 0, 1], i=[0, 0, 0, 1], j=[1, 1, 2, 2],
                               k=[2, 3, 3, 3], color="royalblue"))  # fmt: skip
    line = go.Figure(go.Scatter(x=np.arange(5), y=np.arange(5) ** 2))
    return mesh, line


def _png(path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(2, 2))
    ax.plot([0, 1], [1, 0])
    fig.savefig(path)
    plt.close(fig)


def test_a_report_loads_offline_and_its_figures_render(tmp_path, browser):
    import plotly.graph_objects as go

    mesh, line = _figures()
    hidden = go.Figure(go.Mesh3d(mesh.data[0], visible=False))  # a 3-D scene with nothing drawn: blank
    hidden.update_scenes(xaxis_visible=False, yaxis_visible=False, zaxis_visible=False)
    _png(tmp_path / "curve.png")
    write_html_report(tmp_path, title="Demo", markdown="# Demo\n\n| a | b |\n| --- | --- |\n| 1 | 2 |\n\n![curve](curve.png)\n",
                      figures=[mesh, line, tmp_path / "curve.png", hidden])  # fmt: skip
    result = browser.check(tmp_path / "report.html")
    # the one problem: the hidden figure, as a whole and its scene; the others render, nothing left the folder
    assert result.problems() == [
        f"figure figure-4 {part['name']} is blank: {part['colours']} colours, {100 * part['ink']:.2f}% ink"
        for part in result.figures[2]["parts"]
    ] and len(result.figures[2]["parts"]) == 2, result.problems()
    assert [f["id"] for f in result.figures] == ["figure-1", "figure-2", "figure-4"]
    assert len([p for p in result.figures[0]["parts"] if p["name"].startswith("scene")]) == 1
    assert result.requests == [(tmp_path / n).resolve().as_uri() for n in ("report.html", "plotly.min.js", "curve.png")]


def test_the_check_catches_remote_requests_and_errors(tmp_path, browser):
    mesh, _ = _figures()
    cdn = tmp_path / "cdn.html"
    mesh.write_html(cdn, include_plotlyjs="cdn")  # what fig7/fig8 did: blank offline, and a request out
    remote = tmp_path / "remote.html"
    remote.write_text('<html><body><img src="http://127.0.0.1:9/x.png"><script>console.error("boom")</script></body></html>')

    found = browser.check(cdn).problems()
    assert any("request outside the folder: https://cdn.plot.ly" in p for p in found), found
    assert "console error: plotly.js did not load" in found
    found = browser.check(remote).problems()
    assert any("http://127.0.0.1:9/x.png" in p for p in found) and any("boom" in p for p in found), found
    assert any("image not shown" in p for p in found), found


def test_the_browser_is_the_system_chromium():
    assert chromium_path().endswith("chromium")


def test_without_chromium_the_page_checks_fail(monkeypatch, tmp_path):
    import pytest

    from browser_pages import Browser

    monkeypatch.setenv("PATH", str(tmp_path))  # no chromium on it
    with pytest.raises(RuntimeError, match="no `chromium` on PATH"):
        Browser().__enter__()
