"""Progress lines for logs (``augment.progress``): when they are written and what they say."""

from __future__ import annotations

import io

from augment.progress import PlainLines, Quiet, clock, progress


class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_clock_formats():
    assert clock(0) == "0:00"
    assert clock(61.4) == "1:01"
    assert clock(3725) == "1:02:05"


def test_plain_lines_every_period_with_rate_and_eta():
    out, now = io.StringIO(), FakeClock()
    lines = PlainLines("train", 1000, 100, "steps", out, every_s=30.0, now=now)
    for step in range(101, 161):  # 60 steps in 60 s: 1 step/s
        now.t += 1.0
        lines.update(step, loss=0.12345)
    written = out.getvalue().splitlines()
    assert len(written) == 2  # at 30 s and at 60 s
    assert written[0].startswith("train: 130/1000 steps (13.0 %), loss 0.1235")
    assert written[1] == "train: 160/1000 steps (16.0 %), loss 0.1235, 1 steps/s, elapsed 1:00, ETA 14:00"
    lines.close()
    assert len(out.getvalue().splitlines()) == 3


def test_plain_lines_before_any_step_has_no_rate():
    out, now = io.StringIO(), FakeClock()
    lines = PlainLines("rendering", 40, 0, "frames", out, now=now)
    now.t += 5.0
    lines.close()
    assert out.getvalue() == "rendering: 0/40 frames (0.0 %), elapsed 0:05\n"


def test_non_terminal_stream_gets_plain_lines_and_disabled_gets_nothing():
    out = io.StringIO()
    with progress("train", 10, fields=("loss",), stream=out) as shown:
        assert isinstance(shown, PlainLines)
        shown.update(10, loss=1.0)
    assert out.getvalue().startswith("train: 10/10 steps (100.0 %), loss 1")
    quiet = io.StringIO()
    with progress("train", 10, enabled=False, stream=quiet) as shown:
        assert isinstance(shown, Quiet)
        shown.update(5)
    assert quiet.getvalue() == ""
