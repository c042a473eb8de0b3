"""Progress of a long loop (training steps, rendered frames) for a person watching or a log file.

On a terminal it is a rich bar (done / total, named fields such as the loss, ETA). Where standard
error is not a terminal (a log file, CI, ``nohup``) a live bar prints nothing until it stops, so
there it writes a plain line at most every ``every_s`` seconds and one when the loop ends:

    train: 120/1000 steps (12.0 %), loss 0.123, 1.90 steps/s, elapsed 1:03, ETA 7:43

Nothing here feeds back into what the loop computes: the clock only decides when to print.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

EVERY_S = 30.0
"""Seconds between plain lines (the first one comes after this long too)."""


def clock(seconds: float) -> str:
    """``h:mm:ss`` or ``m:ss`` of a duration in seconds."""
    s = int(round(max(seconds, 0.0)))
    h, rest = divmod(s, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class PlainLines:
    """Plain progress lines to ``stream``; ``update`` sets the count and the named fields."""

    def __init__(self, label: str, total: int, start: int, unit: str, stream: TextIO,
                 every_s: float = EVERY_S, now=time.monotonic) -> None:
        self.label, self.total, self.unit, self.stream, self.every_s, self.now = label, total, unit, stream, every_s, now
        self.done = self.first = start
        self.fields: dict[str, str] = {}
        self.started = self.last = now()

    def update(self, done: int, **fields) -> None:
        self.done = done
        self.fields.update({k: v if isinstance(v, str) else f"{v:.4g}" for k, v in fields.items()})
        t = self.now()
        if t - self.last >= self.every_s:
            self.last = t
            self.write(t)

    def line(self, t: float) -> str:
        elapsed, here = t - self.started, self.done - self.first
        share = f" ({100.0 * self.done / self.total:.1f} %)" if self.total else ""
        parts = [f"{self.label}: {self.done}/{self.total} {self.unit}{share}"]
        parts += [f"{k} {v}" for k, v in self.fields.items()]
        if here > 0 and elapsed > 0:
            rate = here / elapsed
            parts += [f"{rate:.3g} {self.unit}/s", f"elapsed {clock(elapsed)}",
                      f"ETA {clock((self.total - self.done) / rate)}"]
        else:
            parts.append(f"elapsed {clock(elapsed)}")
        return ", ".join(parts)

    def write(self, t: float) -> None:
        self.stream.write(self.line(t) + "\n")
        self.stream.flush()

    def close(self) -> None:
        self.write(self.now())


class RichBar:
    """A rich live bar with the same ``update`` / ``close`` as ``PlainLines``."""

    def __init__(self, label: str, total: int, start: int, unit: str, fields: tuple[str, ...]) -> None:
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, \
            TimeRemainingColumn

        columns = [TextColumn(f"[bold]{label}"), BarColumn(), MofNCompleteColumn(), TextColumn(unit)]
        columns += [TextColumn(f"{name} {{task.fields[{name}]}}") for name in fields]
        columns += [TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn()]
        self.bar = Progress(*columns)
        self.bar.start()
        self.task = self.bar.add_task(label, total=total, completed=start, **{name: "-" for name in fields})

    def update(self, done: int, **fields) -> None:
        shown = {k: v if isinstance(v, str) else f"{v:.4g}" for k, v in fields.items()}
        self.bar.update(self.task, completed=done, **shown)

    def close(self) -> None:
        self.bar.stop()


class Quiet:
    """No output (progress switched off)."""

    def update(self, done: int, **fields) -> None:
        pass

    def close(self) -> None:
        pass


class progress:
    """Context yielding an object with ``update(done, **fields)``: a rich bar on a terminal, plain lines
    elsewhere, nothing when ``enabled`` is false. ``fields`` names the values shown beside the count."""

    def __init__(self, label: str, total: int, start: int = 0, unit: str = "steps", fields: tuple[str, ...] = (),
                 enabled: bool = True, stream: TextIO | None = None) -> None:
        self.args = (label, total, start, unit)
        self.fields, self.enabled, self.stream = fields, enabled, stream

    def __enter__(self):
        stream = self.stream if self.stream is not None else sys.stderr
        if not self.enabled:
            self.shown = Quiet()
        elif stream.isatty():
            self.shown = RichBar(*self.args, self.fields)
        else:
            self.shown = PlainLines(*self.args, stream)
        return self.shown

    def __exit__(self, *exc) -> None:
        self.shown.close()
