"""The Python hooks of the References FMU (:class:`helifmu.models.hooks.Hooks`) and the
reference CSV they play.

Standard library only: this module runs inside the FMU.
"""
from __future__ import annotations

import bisect
import csv
import math
from pathlib import Path

from ..hooks import Hooks
from .table import REFERENCES

#: Name of the reference file inside the References FMU's resources.
REFERENCE_FILE = "references.csv"


def read_references(path) -> tuple[list[float], list[list[float]]]:
    """Times and rows of a reference CSV: the header ``time,q1_ref,q2_ref,q3_ref,q6_ref``
    (lines starting with ``#`` are comments), then rows of finite numbers, the first at time
    0, the times increasing; each row holds from its time on.

    Raises
    ------
    ValueError
        Naming the file, the line and the rule.
    """
    names = ["time", *REFERENCES.names("output")]
    try:   # utf-8-sig: a byte order mark (as spreadsheets write it) is not part of the header
        with open(path, newline="", encoding="utf-8-sig") as f:
            rows = [(n, row) for n, row in enumerate(csv.reader(f), 1)
                    if row and not row[0].lstrip().startswith("#")]
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text (CSV) file; the references are a CSV with the header "
                         f"{','.join(names)}") from None
    if not rows:
        raise ValueError(f"{path}: empty; the header must be {','.join(names)}")
    header = [h.strip() for h in rows[0][1]]
    if header != names:
        raise ValueError(f"{path}, line {rows[0][0]}: the header must be {','.join(names)}, not {','.join(header)}")
    times, values = [], []
    for n, row in rows[1:]:
        try:
            numbers = [float(x) for x in row]
        except ValueError:
            raise ValueError(f"{path}, line {n}: {','.join(row)} is not {len(names)} numbers") from None
        if len(numbers) != len(names) or not all(map(math.isfinite, numbers)):
            raise ValueError(f"{path}, line {n}: expected {len(names)} finite numbers, not {','.join(row)}")
        if not times and numbers[0] != 0.0:
            raise ValueError(f"{path}, line {n}: the first row must be at time 0 (the references before "
                             f"{numbers[0]!r} s would be undefined)")
        if times and numbers[0] <= times[-1]:
            raise ValueError(f"{path}, line {n}: time {numbers[0]!r} s is not after the previous row's "
                             f"{times[-1]!r} s (each row holds from its time on: the times must increase)")
        times.append(numbers[0])
        values.append(numbers[1:])
    if not times:
        raise ValueError(f"{path}: no rows after the header")
    return times, values


class ReferencesHooks(Hooks):
    """Plays the reference CSV bundled in its resources, piecewise constant: at time t the
    last row whose time is at or before t (within 1e-9 s relative), the first row before it.
    ``w[0]`` is the time shown."""

    table = REFERENCES
    n_internal = 1

    def __init__(self, resources):
        super().__init__(resources)
        self.times, self.rows = read_references(Path(resources) / REFERENCE_FILE)

    def _show(self, t):
        i = bisect.bisect_right(self.times, t + 1e-9 * max(1.0, abs(t))) - 1
        row = self.rows[max(i, 0)]
        for j, value in enumerate(row):
            self.v[j] = value
        self.w[0] = t
        return ""

    def started(self, start_time):
        return self._show(start_time)

    def restored(self, stepping, tolerance):
        return self._show(self.w[0])

    def do_step(self, t, h, tolerance):
        return self._show(t + h)
