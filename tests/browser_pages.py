"""Open the HTML pages a command wrote in a real, headless Chromium (Debian's ``chromium``) and check them.

For each page: it loads with no console error and no uncaught exception; it
requests nothing but files of its own folder (every other request is recorded
and aborted); each plotly figure renders: its screenshot, and the part of it
over each 3-D scene, is not blank (:data:`tolerances.BROWSER_MIN_COLOURS`,
:data:`tolerances.BROWSER_MIN_INK_FRACTION`).

The browser is driven through Playwright's Python client with
``executable_path`` set to the system Chromium (Playwright's own browser
download is never used). No browser means the test fails, it does not skip.
"""

from __future__ import annotations

import dataclasses
import io
import shutil
import tempfile
from pathlib import Path

import numpy as np

from tolerances import BROWSER_MIN_COLOURS, BROWSER_MIN_INK_FRACTION

#: Flags of the headless browser: nothing of its own goes to the network either.
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)
VIEWPORT = {"width": 1400, "height": 1000}
# How long a page and its figures may take to draw, ms (a loaded 2-core CI machine, software WebGL).
LOAD_TIMEOUT_MS = 60_000

_SCENE_RECTS = """() => Array.from(document.querySelectorAll('.plotly-graph-div')).map(gd => {
  const box = gd.getBoundingClientRect();
  const full = gd._fullLayout || {}, size = full._size || {l: 0, t: 0, w: 0, h: 0};
  const scenes = Object.keys(full).filter(k => /^scene\\d*$/.test(k)).map(k => {
    const d = full[k].domain;
    return {x: size.l + d.x[0] * size.w, y: size.t + (1 - d.y[1]) * size.h,
            w: (d.x[1] - d.x[0]) * size.w, h: (d.y[1] - d.y[0]) * size.h};
  });
  return {id: gd.id, width: box.width, height: box.height, scenes: scenes};
})"""

_ALL_DRAWN = """() => Array.from(document.querySelectorAll('.plotly-graph-div')).every(gd =>
  gd._fullLayout && gd.querySelector('.main-svg'))"""


def chromium_path() -> str:
    """The system Chromium; an error (the test fails) when it is not installed."""
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        raise RuntimeError("no `chromium` on PATH: install Debian's package (apt-get install -y chromium); .ci/run does")
    return path


@dataclasses.dataclass
class PageCheck:
    """What one page did in the browser."""

    url: str
    console_errors: list[str]
    outside_requests: list[str]
    requests: list[str]
    figures: list[dict]
    broken_images: list[str]

    def problems(self) -> list[str]:
        """Everything wrong with the page, one line each (empty when it passes)."""
        out = [f"console error: {e}" for e in self.console_errors]
        out += [f"request outside the folder: {u}" for u in self.outside_requests]
        out += [f"image not shown: {src}" for src in self.broken_images]
        for fig in self.figures:
            for part in fig["parts"]:
                if part["colours"] < BROWSER_MIN_COLOURS or part["ink"] < BROWSER_MIN_INK_FRACTION:
                    out.append(f"figure {fig['id']} {part['name']} is blank: {part['colours']} colours, "
                               f"{100 * part['ink']:.2f}% ink")
        return out


def _ink(image: np.ndarray) -> tuple[int, float]:
    """Distinct colours and the fraction of not-near-white pixels of an (h, w, 3) uint8 image."""
    flat = image.reshape(-1, image.shape[-1])
    colours = len(np.unique(flat[:, 0].astype(np.uint32) << 16 | flat[:, 1].astype(np.uint32) << 8 | flat[:, 2]))
    ink = float((flat.min(axis=1) < 235).mean()) if len(flat) else 0.0
    return colours, ink


class Browser:
    """One headless Chromium (fresh profile) for many pages; a context manager."""

    def __enter__(self) -> "Browser":
        from playwright.sync_api import sync_playwright

        executable = chromium_path()  # before anything starts: no browser, no test
        self._profile = tempfile.mkdtemp(prefix="handeval-chromium-")
        self._pw = sync_playwright().start()
        self._context = self._pw.chromium.launch_persistent_context(
            self._profile, executable_path=executable, headless=True, args=list(CHROMIUM_FLAGS),
            viewport=VIEWPORT, device_scale_factor=1, offline=True,
        )  # fmt: skip
        return self

    def __exit__(self, *exc) -> None:
        self._context.close()
        self._pw.stop()
        shutil.rmtree(self._profile, ignore_errors=True)

    def check(self, page_path: Path, shots: Path | None = None) -> PageCheck:
        """Open ``page_path`` (file://), wait for its figures, and report what it did.

        ``shots``: a folder for the screenshots of its figures (for a person to look at).
        """
        page_path = Path(page_path).resolve()
        folder = page_path.parent.as_uri() + "/"
        errors: list[str] = []
        requests: list[str] = []
        outside: list[str] = []
        page = self._context.new_page()

        def on_route(route):
            url = route.request.url
            if url.startswith(folder):
                route.continue_()
            else:
                outside.append(url)
                route.abort()

        def on_request(request):
            requests.append(request.url)
            if not request.url.startswith(folder) and request.url not in outside:
                outside.append(request.url)

        page.route("**/*", on_route)
        page.on("request", on_request)
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(f"uncaught: {e}"))
        page.goto(page_path.as_uri(), wait_until="load", timeout=LOAD_TIMEOUT_MS)
        # plotly.js is a blocking script: after "load" it ran, or it never will (it could not be fetched)
        if page.evaluate("() => document.querySelector('.plotly-graph-div') !== null && typeof Plotly === 'undefined'"):
            errors.append("plotly.js did not load")
        else:
            page.wait_for_function(_ALL_DRAWN, timeout=LOAD_TIMEOUT_MS)
        # two animation frames: WebGL scenes draw on the frame after the layout
        page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        figures = []
        for k, info in enumerate(page.evaluate(_SCENE_RECTS)):
            element = page.locator(".plotly-graph-div").nth(k)
            element.scroll_into_view_if_needed()
            page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
            png = element.screenshot(timeout=LOAD_TIMEOUT_MS)
            if shots is not None:
                shots.mkdir(parents=True, exist_ok=True)
                (shots / f"{page_path.stem}-{k + 1}.png").write_bytes(png)
            image = _decode(png)
            parts = [dict(zip(("colours", "ink"), _ink(image)), name="element")]
            for j, s in enumerate(info["scenes"]):
                crop = image[int(s["y"]) : int(s["y"] + s["h"]), int(s["x"]) : int(s["x"] + s["w"])]
                parts.append(dict(zip(("colours", "ink"), _ink(crop)), name=f"scene {j + 1}"))
            figures.append({"id": info["id"], "parts": parts})
        broken = page.evaluate("() => Array.from(document.images).filter(i => !(i.complete && i.naturalWidth > 0))"
                               ".map(i => i.getAttribute('src'))")
        page.close()
        return PageCheck(page_path.as_uri(), errors, outside, requests, figures, broken)


def _decode(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def check_pages(browser: Browser, folder: Path, expected: dict[str, int]) -> dict[str, PageCheck]:
    """Check every ``*.html`` page of ``folder``; ``expected``: page name -> its number of plotly figures.

    Asserts that the folder's pages are exactly ``expected``'s, that each passes
    (:meth:`PageCheck.problems`) and shows that many figures.
    """
    pages = sorted(p.name for p in Path(folder).glob("*.html"))
    assert pages == sorted(expected), f"pages of {folder}: {pages}, expected {sorted(expected)}"
    out = {}
    for name in pages:
        result = browser.check(Path(folder) / name)
        assert not result.problems(), f"{name}: " + "; ".join(result.problems())
        assert len(result.figures) == expected[name], f"{name}: {len(result.figures)} figures, expected {expected[name]}"
        assert result.requests and result.requests[0] == result.url
        out[name] = result
    return out
