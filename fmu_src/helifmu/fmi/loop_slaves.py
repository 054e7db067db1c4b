"""The other two FMUs of the closed loop: the flight controller and the reference player.

Both sample at the start of each communication step and hold their outputs over it, so
their outputs do not depend directly on their inputs (``dependencies=""``): after
``doStep(t, h)`` the Controller outputs the commands computed from its inputs at t, for the
Helicopter's step from t to t + h; the References output the values at t + h.
"""
from __future__ import annotations

import bisect
import csv
import math
from pathlib import Path

from ..controller import ControllerError, FlightController
from ..model import ParameterError
from ..variables import CONTROLLER, REFERENCES, STATES
from .slave import TableSlave

#: Name of the reference file inside the References FMU's resources.
REFERENCE_FILE = "references.csv"


class ControllerSlave(TableSlave):
    """The flight controller of :mod:`helifmu.controller` as an FMU."""

    table = CONTROLLER
    description = ("Nonlinear flight controller for the Helicopter FMU: position loops with integral "
                   "action, attitude loop inverting eq. (34) with the rotor's gyroscopic terms, yaw "
                   "through the tail rotor")

    _P = [CONTROLLER.vr(v.name) for v in CONTROLLER if v.causality == "parameter"]
    _X = CONTROLLER.span(STATES)
    _R = CONTROLLER.span(("q1_ref", "q2_ref", "q3_ref", "q6_ref"))
    _OUT = CONTROLLER.span(("f_MR3", "t_MR1", "t_MR2", "t_MR3", "f_TR2", "t_TR2"))

    def __init__(self, **kwargs):
        self.controller: FlightController | None = None
        self.xi = [0.0, 0.0, 0.0]
        super().__init__(**kwargs)

    def _build(self):
        try:
            return FlightController(**{CONTROLLER[vr].name: self.values[vr] for vr in self._P})
        except (ControllerError, ParameterError) as e:
            self.fail(str(e))

    def _initialize(self):
        self.controller = self._build()
        self.xi = [0.0, 0.0, 0.0]
        v = self.values
        v[self._OUT] = self.controller.control(v[self._X], v[self._R], self.xi).as_list()

    def _tuned(self):
        self.controller = self._build()  # checks the new gains and limits

    def _step(self, t, h):
        v, fc = self.values, self.controller
        x, r = v[self._X], v[self._R]
        out, self.xi = fc.step(x, r, self.xi, h)
        v[self._OUT] = out[:6]
        return True

    def _snapshot(self):
        return {"xi": list(self.xi)}

    def _restore(self, snap):
        self.controller = self._build()
        self.xi = list(snap["xi"])


def read_references(path) -> tuple[list[float], list[list[float]]]:
    """Times and rows of a reference CSV (``time,q1_ref,q2_ref,q3_ref,q6_ref``).

    Raises
    ------
    ValueError
        If the header differs, a value is not a finite number or the times decrease.
    """
    names = ["time", *REFERENCES.names("output")]
    with open(path, newline="") as f:
        rows = [row for row in csv.reader(f) if row and not row[0].lstrip().startswith("#")]
    header = [h.strip() for h in rows[0]]
    if header != names:
        raise ValueError(f"{path}: the header must be {','.join(names)}, not {','.join(header)}")
    times, values = [], []
    for n, row in enumerate(rows[1:], 2):
        try:
            numbers = [float(x) for x in row]
        except ValueError:
            raise ValueError(f"{path}, line {n}: {row} is not numbers") from None
        if len(numbers) != len(names) or not all(map(math.isfinite, numbers)):
            raise ValueError(f"{path}, line {n}: expected {len(names)} finite numbers")
        if times and numbers[0] < times[-1]:
            raise ValueError(f"{path}, line {n}: time {numbers[0]} is before {times[-1]}")
        times.append(numbers[0])
        values.append(numbers[1:])
    if not times:
        raise ValueError(f"{path}: no rows")
    return times, values


class ReferencesSlave(TableSlave):
    """Plays the reference CSV bundled in its resources, piecewise constant: at time t the
    last row whose time is at or before t (within 1e-9 s relative), the first row before it."""

    table = REFERENCES
    description = "Piecewise-constant references q1_ref, q2_ref, q3_ref, q6_ref read from a CSV file"

    @staticmethod
    def check_resources(folder):
        """Raise ValueError if the reference file in *folder* (the build's) is not valid."""
        read_references(Path(folder) / REFERENCE_FILE)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.times, self.rows = read_references(Path(self.resources) / REFERENCE_FILE)
        self.t = 0.0
        self._show(0.0)

    def _show(self, t):
        i = bisect.bisect_right(self.times, t + 1e-9 * max(1.0, abs(t))) - 1
        self.values[:] = self.rows[max(i, 0)]
        self.t = t

    def _started(self, start_time):
        self._show(start_time)

    def _step(self, t, h):
        self._show(t + h)
        return True

    def _snapshot(self):
        return {"t": self.t}

    def _restore(self, snap):
        self._show(snap["t"])
