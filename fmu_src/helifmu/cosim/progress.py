"""The progress lines on stderr: :class:`Progress` of a run (simulated time), :class:`RunsProgress`
of a campaign (runs done)."""
from __future__ import annotations

import sys
import time as _time


class Progress:
    """One line on stderr, from the first second on: simulated time, rate, time left."""

    def __init__(self, start: float, stop: float):
        self.start, self.stop = start, stop
        self.t0 = self.shown = _time.perf_counter()
        self.t = start
        self.tty = sys.stderr.isatty()

    def update(self, t: float, final: bool = False):
        self.t = t
        now = _time.perf_counter()
        wait = 0.2 if self.tty else (1.0 if self.shown == self.t0 else 10.0)   # a log: after 1 s, then every 10 s
        if not final and now - self.shown < wait:
            return
        self.shown = now
        done = (t - self.start) / (self.stop - self.start)
        rate = (t - self.start) / max(now - self.t0, 1e-9)
        left = (self.stop - t) / rate if rate > 0 else float("inf")
        line = (f"[{'#' * int(30 * done)}{'.' * (30 - int(30 * done))}] {100 * done:5.1f}%  t = {t:.2f} s of "
                f"{self.stop:g} s  {rate:.0f}x real time  {left:.0f} s left")
        sys.stderr.write(("\r" + line) if self.tty else line + "\n")
        sys.stderr.flush()

    def close(self):
        if self.shown == self.t0 and self.t <= self.start:   # nothing ran (an error before the first step)
            return
        self.update(self.t, final=True)
        if self.tty:
            sys.stderr.write("\n")


class RunsProgress:
    """One line on stderr for a campaign: runs done, rate, time left."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled, self.done, self.t0 = total, enabled, 0, _time.perf_counter()

    def update(self, n: int):
        self.done += n
        if not self.enabled:
            return
        elapsed = _time.perf_counter() - self.t0
        rate = self.done / max(elapsed, 1e-9)
        left = (self.total - self.done) / rate if rate > 0 else float("inf")
        sys.stderr.write(f"\rcampaign: {self.done}/{self.total} runs ({100 * self.done / max(1, self.total):.1f}%), "
                         f"{rate:.1f} runs/s, {left:.0f} s left   ")
        sys.stderr.flush()

    def close(self):
        if self.enabled:
            sys.stderr.write("\n")
