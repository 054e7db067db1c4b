"""Real-time pacing of the master's steps to the wall clock, and its report."""
from __future__ import annotations

import time as _time

import numpy as np


class Pacer:
    """Real-time pacing: step k may not end before k + 1 steps of wall time from the start.
    The task execution time of a step (its FMI calls and recording, before any wait) is
    measured; a step whose task execution time exceeds the step size is an overrun. A step
    that ends after its deadline (an overrun, or earlier ones that ran late) starts the next
    at once: the loop catches up instead of drifting. The jitter is how late each wait
    wakes up after its deadline."""

    def __init__(self, h: float, n_steps: int):
        self.h, self.t0, self.tet, self.overruns = h, _time.perf_counter(), np.empty(n_steps), 0
        self.late = np.zeros(n_steps)
        self.k = 0

    def begin(self, k):
        self.started = _time.perf_counter()

    def end(self, k):
        now = _time.perf_counter()
        self.tet[k], self.k = now - self.started, k + 1
        if self.tet[k] > self.h:
            self.overruns += 1
        deadline = self.t0 + (k + 1) * self.h
        if now > deadline:
            return
        while True:   # sleep most of the way, then wait out the rest
            left = deadline - _time.perf_counter()
            if left <= 0:
                break
            _time.sleep(left - 0.0005 if left > 0.001 else 0)
        self.late[k] = _time.perf_counter() - deadline

    def report(self) -> dict:
        tet, late = self.tet[:self.k], self.late[:self.k]
        return {"steps": int(self.k), "step_size_s": self.h, "wall_time_s": _time.perf_counter() - self.t0,
                "tet_mean_s": float(tet.mean()) if len(tet) else 0.0,
                "tet_p99_s": float(np.percentile(tet, 99)) if len(tet) else 0.0,
                "tet_max_s": float(tet.max()) if len(tet) else 0.0, "overruns": int(self.overruns),
                "jitter_mean_s": float(late.mean()) if len(late) else 0.0,
                "jitter_max_s": float(late.max()) if len(late) else 0.0}
