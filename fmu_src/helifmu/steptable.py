"""The piecewise-constant table of the references: read from a CSV with its rules, and played
as the References FMU plays it: at time t the last row at or before t (within 1e-9 relative),
the first row before it (``runtime/steptable.h`` is the same lookup in C).

Standard library only: this module runs inside the Python FMUs.
"""
from __future__ import annotations

import bisect
import csv
import math


def read_references(path, columns) -> tuple[list[float], list[list[float]]]:
    """Times and rows of a reference CSV: the header ``time`` then *columns* (the References'
    outputs, ``q1_ref,q2_ref,q3_ref,q6_ref``; lines starting with ``#`` are comments), then
    rows of finite numbers, the first at time 0, the times increasing; each row holds from
    its time on.

    Raises
    ------
    ValueError
        Naming the file, the line and the rule.
    """
    names = ["time", *columns]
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


def row_at(times, t: float) -> int:
    """The index of the row shown at time *t*: the last whose time is at or before t (within
    1e-9 relative), the first (0) before it. *times* increase."""
    return max(bisect.bisect_right(times, t + 1e-9 * max(1.0, abs(t))) - 1, 0)
