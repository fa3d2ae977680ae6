"""One offline HTML page per run: ``report.html`` beside ``report.md``.

:func:`write_html_report` turns the Markdown a command already writes (the
subset the reports use: headings, paragraphs, bullet and numbered lists, pipe
tables, fenced code, inline code, bold, images and links) and the figures it
made (PNG files in the output folder, plotly figures) into one page.

The page works with no network: plotly.js is written once per output folder
as ``plotly.min.js`` (from the installed plotly package, see
:func:`write_plotlyjs`) and referenced by a relative ``<script src>``; styles
are inline, fonts are the system's, images are files of the folder. A remote
image in the Markdown becomes a plain link, so opening the page never makes a
request that leaves the machine. :func:`write_plotly_page` writes a standalone
interactive page the same way (the ``fig*.html`` files).
"""

from __future__ import annotations

import dataclasses
import html
import re
from pathlib import Path
from collections.abc import Sequence
from typing import Any

#: The file name of plotly.js inside an output folder.
PLOTLY_JS = "plotly.min.js"

_STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, "Helvetica Neue", Arial, sans-serif;
       max-width: 78rem; margin: 1.5rem auto; padding: 0 1.5rem; line-height: 1.5; color: #1b1b1b; }
h1 { font-size: 1.6rem; border-bottom: 2px solid #ccc; padding-bottom: .3rem; }
h2 { font-size: 1.3rem; margin-top: 2rem; border-bottom: 1px solid #ddd; }
h3 { font-size: 1.1rem; }
table { border-collapse: collapse; margin: .8rem 0; font-size: .9rem; display: block; overflow-x: auto; }
th, td { border: 1px solid #ccc; padding: .25rem .55rem; text-align: left; vertical-align: top; }
th { background: #f1f3f5; }
tr:nth-child(even) td { background: #fafafa; }
code { font-family: ui-monospace, "DejaVu Sans Mono", Menlo, Consolas, monospace; background: #f1f3f5;
       padding: 0 .2rem; border-radius: 3px; font-size: .88em; }
pre { background: #f1f3f5; padding: .7rem; overflow-x: auto; }
pre code { background: none; padding: 0; }
figure { margin: 1.2rem 0; }
img { max-width: 100%; height: auto; }
figure img { border: 1px solid #eee; }
figcaption { font-size: .9rem; color: #444; margin-top: .3rem; }
figure.interactive .plotly-graph-div { border: 1px solid #eee; }
nav.toc { font-size: .9rem; background: #f8f9fa; padding: .5rem 1rem; border: 1px solid #e3e3e3; }
nav.toc ul { margin: .2rem 0; padding-left: 1.2rem; }
"""


@dataclasses.dataclass(frozen=True)
class ReportFigure:
    """A figure of the page: a plotly figure (interactive) or an image file in the output folder.

    Attributes
    ----------
    figure : plotly.graph_objects.Figure or str or pathlib.Path
        A plotly figure, embedded interactive; or the path of a PNG/SVG/JPEG
        file inside the output folder (absolute, or relative to it), shown as
        an image.
    caption : str
        Text under the figure (plain text; may be empty).
    height_px : int or None
        Height of an interactive figure in the page, px (default: the
        figure's layout height, else 600).
    """

    figure: Any
    caption: str = ""
    height_px: int | None = None


def write_plotlyjs(out_dir: Path) -> Path:
    """Write the installed plotly.js as ``out_dir / plotly.min.js`` (once) and return its path.

    The file is rewritten only when it is missing or differs from the
    installed plotly's bundle, so every page of a folder shares one copy.
    """
    from plotly.offline import get_plotlyjs

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / PLOTLY_JS
    text = get_plotlyjs().encode("utf-8")
    if not path.is_file() or path.stat().st_size != len(text) or path.read_bytes() != text:
        path.write_bytes(text)
    return path


def write_plotly_page(path: Path, figure: Any) -> Path:
    """Write a standalone interactive page of ``figure`` at ``path``; plotly.js is the folder's local copy."""
    path = Path(path)
    write_plotlyjs(path.parent)
    figure.write_html(path, include_plotlyjs=PLOTLY_JS, full_html=True, div_id=re.sub(r"\W", "-", path.stem),
                      config={"displaylogo": False})
    return path


def write_html_report(
    out_dir: Path,
    *,
    title: str,
    markdown: str | None = None,
    figures: Sequence[ReportFigure | Any] = (),
    filename: str = "report.html",
    figures_title: str = "Figures",
) -> Path:
    """Write one offline HTML page: the Markdown report, then its figures; returns the page's path.

    Parameters
    ----------
    out_dir : pathlib.Path
        The run's output folder; the page, ``plotly.min.js`` (when a figure is
        interactive) and every image it shows are in it.
    title : str
        The page title; also its top heading when ``markdown`` does not start
        with a level-1 heading.
    markdown : str or None
        The report text (e.g. ``report.md``'s contents). Images and links with
        relative paths refer to files of ``out_dir``.
    figures : sequence
        Shown after the text, under "Figures", in order. Each is a
        :class:`ReportFigure`, a plotly figure, or a path of an image file in
        ``out_dir`` (the caption is then the file name).
    filename : str
        The page's file name in ``out_dir``.
    figures_title : str
        The heading of the figures' section (its anchor is made unique among
        the text's headings, e.g. when the Markdown has a "Figures" section of
        its own images).

    Returns
    -------
    pathlib.Path
        ``out_dir / filename``.

    Raises
    ------
    ValueError
        An image figure that is not a file inside ``out_dir``.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    items = [_as_figure(f) for f in figures]
    body = markdown_to_html(markdown or "")
    interactive = any(not _is_path(f.figure) for f in items)
    head_script = ""
    if interactive:
        write_plotlyjs(out_dir)
        head_script = f'<script src="{PLOTLY_JS}"></script>\n'
    parts = []
    if not re.match(r"\s*#\s", markdown or ""):
        parts.append(f"<h1>{html.escape(title)}</h1>")
    used = set(re.findall(r'<h[1-6] id="([^"]+)">', body))
    figures_anchor = _anchor(figures_title, used)
    toc = _contents(body, (figures_anchor, figures_title) if items else None)
    if toc and body.startswith("<h1"):  # the contents under the page's heading
        end = body.index("</h1>") + len("</h1>")
        parts += [body[:end], toc, body[end:]]
    else:
        parts += [toc, body] if toc else [body]
    if items:
        parts.append(f'<h2 id="{figures_anchor}">{html.escape(figures_title)}</h2>')
        for k, item in enumerate(items):
            parts.append(_figure_html(out_dir, item, k))
    page = (
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
        "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
        f"<title>{html.escape(title)}</title>\n<style>{_STYLE}</style>\n{head_script}</head>\n<body>\n"
        + "\n".join(parts)
        + "\n</body>\n</html>\n"
    )
    path = out_dir / filename
    path.write_text(page, encoding="utf-8")
    return path


def _is_path(value: Any) -> bool:
    return isinstance(value, (str, Path))


def _as_figure(value: Any) -> ReportFigure:
    if isinstance(value, ReportFigure):
        return value
    if _is_path(value):
        return ReportFigure(value, Path(value).name)
    if hasattr(value, "to_html"):
        return ReportFigure(value)
    raise ValueError(f"figure {value!r}: expected a ReportFigure, a plotly figure or an image path")


def _figure_html(out_dir: Path, item: ReportFigure, index: int) -> str:
    caption = f"<figcaption>{html.escape(item.caption)}</figcaption>" if item.caption else ""
    if _is_path(item.figure):
        src = _local_name(out_dir, Path(item.figure))
        return f'<figure class="image"><img src="{html.escape(src)}" alt="{html.escape(item.caption or src)}">{caption}</figure>'
    fig = item.figure
    height = item.height_px or fig.layout.height or 600
    div = fig.to_html(
        full_html=False,
        include_plotlyjs=False,
        include_mathjax=False,
        div_id=f"figure-{index + 1}",
        default_height=f"{int(height)}px",
        default_width="100%",
        config={"displaylogo": False, "responsive": True},
    )
    return f'<figure class="interactive">{div}{caption}</figure>'


def _local_name(out_dir: Path, path: Path) -> str:
    # a relative path names a file in the output folder, or one relative to the working directory
    # (as the commands pass their outputs when -o is relative, e.g. out/paper/fig9.png)
    full = path if path.is_absolute() or (path.is_file() and not (out_dir / path).is_file()) else out_dir / path
    try:
        rel = full.resolve().relative_to(out_dir.resolve())
    except ValueError:
        raise ValueError(f"figure {path}: expected an image file inside the output folder {out_dir}") from None
    if not full.is_file():
        raise ValueError(f"figure {path}: expected an existing image file in {out_dir}")
    return rel.as_posix()


def _contents(body: str, figures: tuple[str, str] | None) -> str:
    """A list of links to the level-2 headings (when there are at least three); ``figures``: (anchor, title) of the
    figures' section after the text, None for none."""
    entries = re.findall(r'<h2 id="([^"]+)">(.*?)</h2>', body)
    if figures is not None:
        entries.append((figures[0], html.escape(figures[1])))
    if len(entries) < 3:
        return ""
    links = "".join(f'<li><a href="#{anchor}">{text}</a></li>' for anchor, text in entries)
    return f'<nav class="toc"><strong>Contents</strong><ul>{links}</ul></nav>'


# --- Markdown (the subset the reports write) ---------------------------------------------------------

_TABLE_RULE = re.compile(r"^\|?\s*:?-{3,}:?\s*(\|\s*:?-{3,}:?\s*)*\|?\s*$")
_BULLET = re.compile(r"^\s*[-*+]\s+(.*)$")
_NUMBERED = re.compile(r"^\s*\d+[.)]\s+(.*)$")
_HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")


def markdown_to_html(text: str) -> str:
    """HTML of a Markdown text (headings, paragraphs, lists, pipe tables, fenced code, inline code, bold,
    images, links). Everything else is shown as text, HTML-escaped."""
    lines = text.splitlines()
    out: list[str] = []
    used: set[str] = set()
    i = 0
    while i < len(lines):
        line = lines[i]
        if not line.strip():
            i += 1
            continue
        if line.lstrip().startswith("```"):
            code, i = [], i + 1
            while i < len(lines) and not lines[i].lstrip().startswith("```"):
                code.append(lines[i])
                i += 1
            out.append("<pre><code>" + html.escape("\n".join(code)) + "</code></pre>")
            i += 1
            continue
        heading = _HEADING.match(line)
        if heading:
            level = len(heading.group(1))
            anchor = _anchor(heading.group(2), used)
            out.append(f'<h{level} id="{anchor}">{_inline(heading.group(2))}</h{level}>')
            i += 1
            continue
        if line.lstrip().startswith("|") and i + 1 < len(lines) and _TABLE_RULE.match(lines[i + 1].strip()):
            header = _cells(line)
            i += 2
            rows = []
            while i < len(lines) and lines[i].lstrip().startswith("|"):
                rows.append(_cells(lines[i]))
                i += 1
            out.append(_table(header, rows))
            continue
        for pattern, tag in ((_BULLET, "ul"), (_NUMBERED, "ol")):
            if pattern.match(line):
                entries: list[str] = []
                while i < len(lines) and lines[i].strip():
                    item = pattern.match(lines[i])
                    if item:
                        entries.append(item.group(1))
                    elif entries and lines[i][:1].isspace():
                        entries[-1] += " " + lines[i].strip()
                    else:
                        break
                    i += 1
                out.append(f"<{tag}>" + "".join(f"<li>{_inline(e)}</li>" for e in entries) + f"</{tag}>")
                break
        else:
            paragraph = []
            while i < len(lines) and lines[i].strip() and not _starts_block(lines, i):
                paragraph.append(lines[i].strip())
                i += 1
            out.append(f"<p>{_inline(' '.join(paragraph))}</p>")
    return "\n".join(out)


def _starts_block(lines: list[str], i: int) -> bool:
    line = lines[i]
    return bool(
        _HEADING.match(line)
        or line.lstrip().startswith("```")
        or _BULLET.match(line)
        or _NUMBERED.match(line)
        or (line.lstrip().startswith("|") and i + 1 < len(lines) and _TABLE_RULE.match(lines[i + 1].strip()))
    )


def _anchor(text: str, used: set[str]) -> str:
    base = re.sub(r"[^a-z0-9]+", "-", re.sub(r"`|\*\*", "", text).lower()).strip("-") or "section"
    anchor, n = base, 2
    while anchor in used:
        anchor, n = f"{base}-{n}", n + 1
    used.add(anchor)
    return anchor


def _cells(line: str) -> list[str]:
    """The cells of a pipe-table row (a ``|`` inside inline code stays in its cell)."""
    row = line.strip()
    row = row[1:] if row.startswith("|") else row
    row = row[:-1] if row.endswith("|") and not row.endswith("\\|") else row
    cells, current, in_code = [], "", False
    for ch in row:
        if ch == "`":
            in_code = not in_code
        if ch == "|" and not in_code and not current.endswith("\\"):
            cells.append(current.strip())
            current = ""
        else:
            current += ch
    cells.append(current.strip())
    return [c.replace("\\|", "|") for c in cells]


def _table(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{_inline(c)}</th>" for c in header)
    body = "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


_INLINE = re.compile(
    r"(?P<code>`[^`]+`)"
    r"|(?P<image>!\[(?P<alt>[^\]]*)\]\((?P<src>[^)\s]+)\))"
    r"|(?P<link>\[(?P<label>[^\]]+)\]\((?P<href>[^)\s]+)\))"
    r"|(?P<bold>\*\*(?P<strong>[^*]+)\*\*)"
)
_REMOTE = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:|^//")


def _inline(text: str) -> str:
    """Inline Markdown of one block's text as HTML."""
    out, pos = [], 0
    for m in _INLINE.finditer(text):
        out.append(html.escape(text[pos : m.start()]))
        if m.group("code"):
            out.append(f"<code>{html.escape(m.group('code')[1:-1])}</code>")
        elif m.group("image"):
            alt, src = html.escape(m.group("alt")), html.escape(m.group("src"))
            if _REMOTE.match(m.group("src")):  # never fetched on load: a link to it instead
                out.append(f'<a href="{src}">{alt or src}</a>')
            else:
                out.append(f'<img src="{src}" alt="{alt}">')
        elif m.group("link"):
            out.append(f'<a href="{html.escape(m.group("href"))}">{_inline(m.group("label"))}</a>')
        else:
            out.append(f"<strong>{_inline(m.group('strong'))}</strong>")
        pos = m.end()
    out.append(html.escape(text[pos:]))
    return "".join(out)
