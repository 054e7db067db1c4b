"""Step-response numbers computed as the run goes, from every communication step (not from
the recorded or the figure's rows): :class:`StepStream` gives what
:func:`helifmu.report.metrics.step_metrics` gives on the full series, in constant memory.

Each change of a reference opens a window that the next change of any reference (or the end)
closes; inside it the rise (first 10% and 90% crossings), the settling (the sample after the
last one outside the band) and the overshoot (the largest excursion beyond the target) are
running quantities. The yaw's target is the equivalent of the reference nearest to where the
yaw is at the window's end, which is known only then: the quantities are kept for the nine
equivalents around the yaw at the window's start (four turns either way) and the one that
applies is chosen at the end; a window in which the yaw turned more than four times is
reported as neither risen nor settled. The samples of a window go through the compiled loop's
C version of :meth:`_Window.add` where it runs (``loop_window_add``: the same operations, the
same numbers bit for bit, a tenth of the time), else through numpy.
"""
from __future__ import annotations

import math

import numpy as np

from ..report.metrics import TRACKED

TURNS = 4   # the yaw's equivalents kept either side of where a window starts
USE_C = True   # the C version of _Window.add where the compiled loop runs (False: numpy's, for the tests)


def _kernel():
    """The compiled loop's ``loop_window_add``, or None (numpy then)."""
    from . import compiled

    return compiled.library().loop_window_add if USE_C and compiled.available() else None


def _wrap(x):
    return (x + math.pi) % (2 * math.pi) - math.pi


class _Window:
    """One reference step of one state, from its change (global index *i0*, time *t0*)."""

    def __init__(self, state, unit, band, t0, start, target, y_before, column, kernel=None):
        self.column, self.kernel = column, kernel
        self.state, self.unit, self.band, self.t0 = state, unit, band, t0
        self.start, self.target = start, target
        yaw = unit == "rad"
        self.yaw = yaw
        if yaw:
            self.base = y_before + _wrap(start - y_before)
            m0 = round((y_before - target) / (2 * math.pi))
            self.m = np.arange(m0 - TURNS, m0 + TURNS + 1)
            self.aims = target + 2 * math.pi * self.m
        else:
            self.base, self.m, self.aims = start, np.zeros(1, int), np.array([target], float)
        c = len(self.aims)
        # one block, as the C version takes it: aims, steps, signs, rise10, rise90, settle, beyond, state
        block = self.block = np.empty(7 * c + 3)
        block[:c] = self.aims
        block[c:2 * c] = self.aims - self.base
        block[2 * c:3 * c] = np.sign(block[c:2 * c])
        block[3 * c:5 * c] = np.nan
        block[5 * c:6 * c] = t0               # settle: the time of the sample after the last one outside
        block[6 * c:] = 0.0
        block[7 * c:] = y_before              # the C version's last raw, unwrapped and latest sample
        self.aims, self.steps, self.sign, self.rise10, self.rise90, self.settle, self.beyond = \
            (block[i * c:(i + 1) * c] for i in range(7))
        self.pending = np.zeros(c, bool)      # the last sample seen was outside
        self.prev_raw = self.prev_uw = y_before
        self.last = y_before
        if kernel is not None:
            self.pointers = (block.ctypes.data, self.pending.ctypes.data)

    def add(self, t, y):
        """Samples *y* at times *t* (inside this window)."""
        if self.kernel is not None and y.dtype == np.float64 and t.flags.c_contiguous and y.strides[0] % 8 == 0:
            uw = np.empty(len(t))   # updates the block and pending in place
            self.kernel(len(self.aims), *self.pointers, self.base, self.band, self.yaw, t.ctypes.data, y.ctypes.data,
                        y.strides[0] // 8, len(t), uw.ctypes.data)
            self.prev_raw, self.prev_uw, self.last = self.block[-3:].tolist()
            return
        if self.yaw:
            uw = np.unwrap(np.concatenate(([self.prev_raw], y)))[1:] + (self.prev_uw - self.prev_raw)
            self.prev_raw, self.prev_uw = float(y[-1]), float(uw[-1])
        else:
            uw = y
        self.last = float(uw[-1])
        # one row per equivalent, the samples along it: the reductions run over contiguous memory
        err = uw[None, :] - self.aims[:, None]
        if np.isnan(self.rise90).any():   # not yet risen for every equivalent
            moved = (uw - self.base)[None, :]
            if self.steps.all():
                progress = moved / self.steps[:, None]
            else:
                with np.errstate(divide="ignore", invalid="ignore"):
                    progress = np.where(self.steps[:, None] != 0, moved / self.steps[:, None], 1.0)
            for level, first in ((0.1, self.rise10), (0.9, self.rise90)):
                crossed = progress >= level
                todo = np.isnan(first) & crossed.any(axis=1)
                if todo.any():
                    first[todo] = t[np.argmax(crossed[todo], axis=1)]
        outside = np.abs(err) >= self.band
        n = len(t)
        any_out = outside.any(axis=1)
        last_out = n - 1 - np.argmax(outside[:, ::-1], axis=1)
        ends_out = any_out & (last_out == n - 1)
        settled_inside = any_out & ~ends_out
        self.settle[settled_inside] = t[np.minimum(last_out[settled_inside] + 1, n - 1)]
        clear = ~any_out & self.pending   # outside at the end of the last chunk, inside all of this one
        self.settle[clear] = t[0]
        self.pending[:] = ends_out   # in place, as the C version keeps them
        np.maximum(self.beyond, np.max(err * self.sign[:, None], axis=1), out=self.beyond)

    def result(self) -> dict:
        j = 0
        if self.yaw:
            m = round((self.last - self.target) / (2 * math.pi))
            hits = np.flatnonzero(self.m == m)
            j = int(hits[0]) if len(hits) else -1
        out = {"time": float(self.t0), "state": self.state, "unit": self.unit, "from": float(self.start),
               "to": float(self.target), "rise": None, "settling": None, "overshoot": 0.0}
        if j < 0:
            return out
        if not (np.isnan(self.rise10[j]) or np.isnan(self.rise90[j])):
            out["rise"] = float(self.rise90[j] - self.rise10[j])
        out["settling"] = None if self.pending[j] else float(self.settle[j] - self.t0)
        out["overshoot"] = float(max(0.0, self.beyond[j])) if self.steps[j] else 0.0
        return out


class StepStream:
    """The step metrics of a run fed its rows (every step) in order: :meth:`add` rows of
    the outputs *names* (``References.q1_ref``, ``Helicopter.q1`` ...), :meth:`metrics` at the
    end: the list :func:`helifmu.report.metrics.step_metrics` would give for all of them."""

    def __init__(self, names):
        index = {n: i for i, n in enumerate(names)}
        self.tracked = [(index[f"References.{r}"], index[f"Helicopter.{s}"], s, unit, band)
                        for r, s, unit, band in TRACKED
                        if f"References.{r}" in index and f"Helicopter.{s}" in index]
        self.refs = [index[f"References.{r}"] for r, *_ in TRACKED if f"References.{r}" in index]
        self.open: dict[str, _Window] = {}
        self.done: list[dict] = []
        self.kernel = _kernel() if self.tracked else None
        self.prev = None   # the last row seen
        self.n = 0

    def __bool__(self):
        return bool(self.tracked)

    def add(self, times, rows):
        """Rows ``rows[i]`` (all outputs, in *names*' order) at ``times[i]``."""
        if not self.tracked:
            return
        times = np.ascontiguousarray(times, float)
        rows = np.asarray(rows, float).reshape(len(times), -1)
        if not len(times):
            return
        refs = rows[:, self.refs]
        before = np.vstack([self.prev[self.refs][None, :] if self.prev is not None else refs[:1], refs])
        changed = np.flatnonzero((np.diff(before, axis=0) != 0).any(axis=1))
        cuts = [0, *[int(c) for c in changed if c > 0 or self.prev is not None], len(times)]
        for a, b in zip(cuts[:-1], cuts[1:]):
            if a < b and a in changed and (a > 0 or self.prev is not None):
                self._change(rows[a - 1] if a > 0 else self.prev, rows[a], times[a])
            if a < b:
                for w in self.open.values():
                    w.add(times[a:b], rows[a:b, w.column])
        self.prev = rows[-1].copy()
        self.n += len(times)

    def _change(self, before, now, t):
        """The references changed between the rows *before* and *now* (at time *t*)."""
        for w in self.open.values():
            self.done.append(w.result())
        self.open = {}
        for ref, col, state, unit, band in self.tracked:
            if before[ref] != now[ref]:
                self.open[state] = _Window(state, unit, band, t, float(before[ref]), float(now[ref]),
                                           float(before[col]), col, self.kernel)

    def metrics(self) -> list[dict]:
        """The numbers of every step so far (the open windows closed at the last row)."""
        out = self.done + [w.result() for w in self.open.values()]
        return sorted(out, key=lambda m: (m["time"], m["state"]))
