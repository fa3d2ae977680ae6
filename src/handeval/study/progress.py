"""Progress of a study's stages: a rich bar with rate and ETA, plain log lines under CI, or nothing.

:meth:`Progress.from_env` picks the mode: ``quiet`` when asked, ``plain``
when the environment variable ``CI`` is true or stderr is not a terminal, and
``rich`` otherwise. Everything is written to stderr, so stdout stays clean for
scripts.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from typing import Any, Iterator, Literal, TextIO

Mode = Literal["rich", "plain", "quiet"]

# Plain mode writes a line when this fraction more is done, or this many seconds have passed.
PLAIN_STEP_FRACTION = 0.1
PLAIN_STEP_SECONDS = 10.0


def _ci() -> bool:
    return os.environ.get("CI", "").strip().lower() in ("1", "true", "yes")


def _duration(seconds: float) -> str:
    seconds = max(0.0, seconds)
    if seconds < 60:
        return f"{seconds:.0f}s"
    minutes, secs = divmod(int(round(seconds)), 60)
    if minutes < 60:
        return f"{minutes}m{secs:02d}s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours}h{minutes:02d}m"


class StageBar:
    """The progress of one stage; :meth:`advance` by points computed (or loaded from the cache)."""

    def __init__(self, progress: "Progress", name: str, total: int, unit: str):
        self.progress = progress
        self.name = name
        self.total = int(total)
        self.unit = unit
        self.done = 0
        self.computed = 0
        self.start = time.perf_counter()
        self._last_line_time = self.start
        self._last_line_done = 0
        self._rich_task: Any = None

    def advance(self, points: int, *, cached: bool = False) -> None:
        self.done += int(points)
        if not cached:
            self.computed += int(points)
        self.progress._update(self)

    def rate(self) -> float:
        """Points computed per second since the stage began (cache hits excluded)."""
        elapsed = time.perf_counter() - self.start
        return self.computed / elapsed if elapsed > 0 else 0.0

    def line(self) -> str:
        fraction = self.done / self.total if self.total else 1.0
        rate = self.rate()
        remaining = self.total - self.done
        eta = _duration(remaining / rate) if rate > 0 and remaining > 0 else "-"
        return (
            f"handeval: {self.name}: {self.done}/{self.total} {self.unit} ({100 * fraction:.0f}%), "
            f"{rate:.1f} {self.unit}/s, ETA {eta}"
        )


class Progress:
    """Progress reporting for the stages of a study.

    Parameters
    ----------
    mode : {"rich", "plain", "quiet"}
    stream : text stream, default stderr
    """

    def __init__(self, mode: Mode = "plain", stream: TextIO | None = None):
        if mode not in ("rich", "plain", "quiet"):
            from handeval.design.errors import DesignError

            raise DesignError("progress", mode, "rich, plain or quiet")
        self.mode = mode
        self.stream = stream if stream is not None else sys.stderr
        self._rich: Any = None

    @classmethod
    def from_env(cls, *, quiet: bool = False, stream: TextIO | None = None) -> "Progress":
        """``quiet`` if asked; ``plain`` under CI (``CI=true``) or without a terminal; else ``rich``."""
        stream = stream if stream is not None else sys.stderr
        if quiet:
            return cls("quiet", stream)
        if _ci() or not getattr(stream, "isatty", lambda: False)():
            return cls("plain", stream)
        return cls("rich", stream)

    def log(self, message: str) -> None:
        """One line of information (not in quiet mode)."""
        if self.mode == "quiet":
            return
        if self._rich is not None:
            self._rich.console.print(message, markup=False, highlight=False)
        else:
            print(message, file=self.stream, flush=True)

    @contextlib.contextmanager
    def stage(self, name: str, total: int, *, unit: str = "points") -> Iterator[StageBar]:
        """Show one stage of ``total`` points while the block runs."""
        bar = StageBar(self, name, total, unit)
        if self.mode == "rich":
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress as RichProgress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self._rich = RichProgress(
                TextColumn("{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[rate]}"),
                TimeElapsedColumn(),
                TextColumn("ETA"),
                TimeRemainingColumn(),
                console=Console(file=self.stream),
                transient=False,
            )
            self._rich.start()
            bar._rich_task = self._rich.add_task(name, total=max(total, 1), rate="")
        elif self.mode == "plain":
            print(f"handeval: {name}: {total} {unit} to do", file=self.stream, flush=True)
        try:
            yield bar
        finally:
            if self._rich is not None:
                self._rich.update(bar._rich_task, completed=bar.done, rate=f"{bar.rate():.1f} {unit}/s")
                self._rich.stop()
                self._rich = None
            elif self.mode == "plain":
                print(bar.line(), file=self.stream, flush=True)

    def _update(self, bar: StageBar) -> None:
        if self.mode == "rich" and self._rich is not None:
            self._rich.update(bar._rich_task, completed=bar.done, rate=f"{bar.rate():.1f} {bar.unit}/s")
        elif self.mode == "plain":
            now = time.perf_counter()
            step = max(1, int(PLAIN_STEP_FRACTION * bar.total))
            if bar.done < bar.total and (
                bar.done - bar._last_line_done >= step or now - bar._last_line_time >= PLAIN_STEP_SECONDS
            ):
                bar._last_line_done = bar.done
                bar._last_line_time = now
                print(bar.line(), file=self.stream, flush=True)
