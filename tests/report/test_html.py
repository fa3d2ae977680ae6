"""``handeval.report.html``: the Markdown subset the reports write, figures, and plotly.js written once, locally."""

from __future__ import annotations

from pathlib import Path
import html.parser
import re

import pytest

from handeval.report.html import PLOTLY_JS, ReportFigure, markdown_to_html, write_html_report, write_plotly_page

MARKDOWN = """# Study `demo`

A paragraph over
two lines, with **bold**, `code | pipe` and a [link](results.csv).

## Results

| radius [mm] | volume [cm^3] | note |
| --- | --- | --- |
| 30 | 1.5 | a < b & c |
|---|---|---|

- first item
  continued
- second `item`

1. one
2. two

```
x = 1 < 2
```

![regions](fig.png)
![remote](https://example.org/x.png)

## Results
"""


class _Tags(html.parser.HTMLParser):
    """The start tags (name, attrs) and the text of a page."""

    def __init__(self):
        super().__init__()
        self.tags: list[tuple[str, dict]] = []
        self.text: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))

    def handle_data(self, data):
        self.text.append(data)


def _parse(text: str) -> _Tags:
    parser = _Tags()
    parser.feed(text)
    return parser


def test_markdown_subset():
    out = markdown_to_html(MARKDOWN)
    assert '<h1 id="study-demo">Study <code>demo</code></h1>' in out
    assert "<p>A paragraph over two lines, with <strong>bold</strong>, <code>code | pipe</code> and a " in out
    assert '<a href="results.csv">link</a>' in out
    assert "<th>radius [mm]</th><th>volume [cm^3]</th><th>note</th>" in out
    assert "<td>30</td><td>1.5</td><td>a &lt; b &amp; c</td>" in out
    assert "<li>first item continued</li><li>second <code>item</code></li>" in out
    assert "<ol><li>one</li><li>two</li></ol>" in out
    assert "<pre><code>x = 1 &lt; 2</code></pre>" in out
    assert '<img src="fig.png" alt="regions">' in out
    # a remote image is a link, never fetched when the page opens
    assert '<a href="https://example.org/x.png">remote</a>' in out and 'src="https' not in out
    assert '<h2 id="results">' in out and '<h2 id="results-2">' in out  # unique anchors


def test_report_with_images_and_plotly_figures(tmp_path):
    import plotly.graph_objects as go

    (tmp_path / "fig.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    figure = go.Figure(go.Scatter3d(x=[0, 1], y=[0, 1], z=[0, 1]))
    page = write_html_report(tmp_path, title="Demo", markdown=MARKDOWN,
                             figures=[tmp_path / "fig.png", ReportFigure(figure, "a 3-D figure"), figure])
    assert page == tmp_path / "report.html"
    text = page.read_text()
    tags = _parse(text).tags
    scripts = [a["src"] for t, a in tags if t == "script" and "src" in a]
    assert scripts == [PLOTLY_JS]  # plotly.js once, from the folder
    assert (tmp_path / PLOTLY_JS).stat().st_size > 1_000_000
    assert sum(1 for t, a in tags if t == "div" and "plotly-graph-div" in a.get("class", "")) == 2
    assert [a["src"] for t, a in tags if t == "img"] == ["fig.png", "fig.png"]
    assert "http://" not in text.replace("http://www.w3.org", "") and "https://" not in text.replace("https://example.org/x.png", "")
    assert "<h1>" not in text  # the Markdown's own level-1 heading is the page's
    assert "a 3-D figure" in text


def test_plotlyjs_is_written_once_per_folder(tmp_path):
    import plotly.graph_objects as go

    figure = go.Figure(go.Scatter(x=[0, 1], y=[1, 0]))
    write_plotly_page(tmp_path / "a.html", figure)
    stamp = (tmp_path / PLOTLY_JS).stat().st_mtime_ns
    write_plotly_page(tmp_path / "b.html", figure)
    write_html_report(tmp_path, title="t", figures=[figure])
    assert (tmp_path / PLOTLY_JS).stat().st_mtime_ns == stamp
    for name in ("a.html", "b.html"):
        text = (tmp_path / name).read_text()
        assert f'src="{PLOTLY_JS}"' in text and "cdn.plot.ly" not in text
        assert len(text) < 100_000  # not inlined


def test_text_only_report_needs_no_plotly(tmp_path):
    page = write_html_report(tmp_path, title="Only <text>", markdown="Some text.")
    text = page.read_text()
    assert "<h1>Only &lt;text&gt;</h1>" in text and "<script" not in text
    assert not (tmp_path / PLOTLY_JS).exists()


def test_an_image_outside_the_folder_is_refused(tmp_path):
    outside = tmp_path / "other.png"
    outside.write_bytes(b"\x89PNG\r\n\x1a\n")
    with pytest.raises(ValueError, match="inside the output folder"):
        write_html_report(tmp_path / "run", title="t", figures=[outside])
    with pytest.raises(ValueError, match="expected a ReportFigure"):
        write_html_report(tmp_path / "run", title="t", figures=[42])


def test_a_relative_output_folder_takes_its_figures_as_the_commands_name_them(tmp_path, monkeypatch):
    """`handeval paper -o out/paper` names its figures out/paper/fig9.png (relative to the working directory)."""
    monkeypatch.chdir(tmp_path)
    out = Path("out") / "paper"
    out.mkdir(parents=True)
    (out / "fig9.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    page = write_html_report(out, title="t", markdown="# t\n", figures=[out / "fig9.png", Path("fig9.png")])
    assert page.read_text().count('src="fig9.png"') == 2


def test_a_text_with_its_own_figures_section_keeps_one_of_each_heading(tmp_path):
    """The optimiser's report has a "## Figures" section of images; its interactive figures get their own heading,
    and every anchor on the page is unique."""
    import plotly.graph_objects as go

    (tmp_path / "fig.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    markdown = "# Run\n\n## Results\n\ntext\n\n## Figures\n\n![fig.png](fig.png)\n\n## Cost\n\ntext\n"
    figure = go.Figure(go.Scatter3d(x=[0, 1], y=[0, 1], z=[0, 1]))
    text = write_html_report(tmp_path, title="Run", markdown=markdown, figures=[figure],
                             figures_title="Interactive figures").read_text()
    headings = re.findall(r"<h2 id=\"([^\"]+)\">(.*?)</h2>", text)
    assert [t for _, t in headings] == ["Results", "Figures", "Cost", "Interactive figures"]
    ids = re.findall(r' id="([^"]+)"', text)
    assert len(ids) == len(set(ids))
    assert '<a href="#interactive-figures">Interactive figures</a>' in text
