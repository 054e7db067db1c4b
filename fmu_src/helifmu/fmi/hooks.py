"""The models of the Python FMUs, as the hooks the FMI runtime calls (``runtime/python.h``).

The runtime (``runtime/runtime.h``, the same for the native FMUs) does the FMI part: the state
machine, the checks of every value, the parameters' rules, FMU states. It keeps the values
``v`` (by value reference) and the model's own numbers ``w``; before each hook it copies them
into :attr:`Hooks.v` and :attr:`Hooks.w`, and after a hook that returned ``""`` it copies them
back. A hook returns ``""`` when done, else a message: the call is refused (fmi2Error), for
:meth:`Hooks.do_step` the step is discarded (fmi2Discard); in both cases nothing changes. An
exception is a bug: the runtime reports it as an internal error (fmi2Error) and goes on.

Both sample their inputs at the start of each communication step and hold their outputs
over it (``dependencies=""``): after ``doStep(t, h)`` the Controller outputs the commands
computed from its inputs at t, for the Helicopter's step from t to t + h; the References
output the values at t + h.

Standard library only: this module runs inside the FMU.
"""
from __future__ import annotations

import bisect
import csv
import math
import struct
from pathlib import Path

from ..controller import STATE_NAMES, ControllerError, FlightController
from ..integrator import IntegrationError
from ..coefficients import ParameterError
from ..plant import HelicopterModel
from ..variables import CONTROLLER, HELICOPTER, PARAMETERS, REFERENCES, STATES, Table

#: Name of the reference file inside the References FMU's resources.
REFERENCE_FILE = "references.csv"


class Hooks:
    """Base of the models: :attr:`v` and :attr:`w` over the bytearrays the runtime fills.

    Parameters
    ----------
    resources : str
        The FMU's resources folder (the decoded fmuResourceLocation).
    """

    table: Table
    #: Length of w, the model's own numbers in the FMU state.
    n_internal = 1

    def __init__(self, resources: str):
        self.resources = resources
        self._v = bytearray(8 * len(self.table))
        self._w = bytearray(8 * self.n_internal)
        self.v = memoryview(self._v).cast("d")
        self.w = memoryview(self._w).cast("d")

    def update_calculated(self) -> str:
        """Calculated variables from the parameters (before initialization)."""
        return ""

    def started(self, start_time: float) -> str:
        """fmi2SetupExperiment gave the start time."""
        return ""

    def initialize(self, tolerance: float) -> str:
        """fmi2ExitInitializationMode: the parameters passed their rules."""
        return ""

    def tuned(self) -> str:
        """Tunable parameters changed after initialization (their rules checked)."""
        return ""

    def restored(self, stepping: int, tolerance: float) -> str:
        """fmi2SetFMUstate put in v and w; *stepping*: the state is past initialization."""
        return ""

    def do_step(self, t: float, h: float, tolerance: float) -> str:
        """Advance from t to t + h."""
        return ""


def _pack(table: Table, names):
    """A Struct writing the doubles of *names* (contiguous in *table*) at their offset."""
    span = table.span(names)
    return struct.Struct(f"{span.stop - span.start}d"), 8 * span.start, span


class HelicopterHooks(Hooks):
    """The seed paper's helicopter (:class:`helifmu.plant.HelicopterModel`); ``w[0]`` is the
    step size the integrator proposes next (0 before the first step)."""

    table = HELICOPTER
    n_internal = 1
    #: Which generated equations of motion the FMU runs (helifmu.equations).
    derivation = "kane"

    _PARAMS = HELICOPTER.span(PARAMETERS)
    _IN = HELICOPTER.span(HELICOPTER.names("input"))
    _Q_PACK, _Q_OFF, _Q = _pack(HELICOPTER, STATES[:6])
    _U_PACK, _U_OFF, _U = _pack(HELICOPTER, STATES[6:])
    _Q7, _U7, _OMEGA = HELICOPTER.vr("q7"), HELICOPTER.vr("u7"), HELICOPTER.vr("omega_MR")

    def __init__(self, resources):
        super().__init__(resources)
        self.model: HelicopterModel | None = None
        self._key = None

    def update_calculated(self):
        self.v[self._U7] = self.v[self._OMEGA]   # u7 = omega_MR, the motion constraint (15)
        return ""

    def _bind(self, tolerance):
        """The model for the parameters in v (built again only when they changed)."""
        key = (tuple(self.v[self._PARAMS]), tolerance)
        if key != self._key:
            try:
                self.model = HelicopterModel(tolerance, self.derivation,
                                             **dict(zip(PARAMETERS, key[0])))
            except ParameterError as e:
                return str(e)
            self._key = key
        return ""

    def initialize(self, tolerance):
        self.w[0] = 0.0
        return self._bind(tolerance)

    def restored(self, stepping, tolerance):
        return self._bind(tolerance) if stepping else ""

    def do_step(self, t, h, tolerance):
        v, model = self.v, self.model
        h_next = self.w[0]
        model.integrator.h = h_next if h_next > 0.0 else None
        model.x = v[self._Q].tolist() + v[self._U].tolist()
        try:
            model.advance(h, v[self._IN].tolist(), t)
        except IntegrationError as e:  # SingularityError included
            return str(e)
        x = model.x
        self._Q_PACK.pack_into(self._v, self._Q_OFF, *x[:6])
        self._U_PACK.pack_into(self._v, self._U_OFF, *x[6:])
        v[self._Q7] = v[self._Q7] + v[self._OMEGA] * h     # q7' = omega_MR, as the native FMU
        self.w[0] = model.integrator.h
        return ""


class HelicopterNEHooks(HelicopterHooks):
    """The same helicopter with the equations derived by Newton–Euler (same interface)."""

    derivation = "newton_euler"


class ControllerHooks(Hooks):
    """The flight controller of :mod:`helifmu.controller`; ``w`` is its state
    (:data:`helifmu.controller.STATE_NAMES`): the integrals of the position errors, the
    shaped reference's position and velocity."""

    table = CONTROLLER
    n_internal = len(STATE_NAMES)

    _PARAMS = [v.name for v in CONTROLLER if v.causality == "parameter"]
    _P = [CONTROLLER.vr(n) for n in _PARAMS]
    _X = CONTROLLER.span(STATES)
    _R = CONTROLLER.span(("q1_ref", "q2_ref", "q3_ref", "q6_ref"))
    _OUT_PACK, _OUT_OFF, _OUT = _pack(CONTROLLER, ("f_MR3", "t_MR1", "t_MR2", "t_MR3", "f_TR2", "t_TR2"))
    _STATE = struct.Struct(f"{len(STATE_NAMES)}d")

    def __init__(self, resources):
        super().__init__(resources)
        self.controller: FlightController | None = None
        self._key = None

    def _bind(self):
        key = tuple(self.v[i] for i in self._P)
        if key != self._key:
            try:
                self.controller = FlightController(**dict(zip(self._PARAMS, key)))
            except (ControllerError, ParameterError) as e:
                return str(e)
            self._key = key
        return ""

    def _command(self, h):
        out, state = self.controller.step(self.v[self._X].tolist(), self.v[self._R].tolist(), self.w.tolist(), h)
        self._OUT_PACK.pack_into(self._v, self._OUT_OFF, *out[:6])
        return state

    def initialize(self, tolerance):
        message = self._bind()
        if not message:
            self._STATE.pack_into(self._w, 0, *self.controller.start(self.v[self._X].tolist()))
            self._command(0.0)
        return message

    def update_calculated(self):
        """Before initialization ends: the commands initialization would give (the
        InitialUnknowns' dependencies), unless a parameter breaks a rule (the exit refuses)."""
        self.initialize(0.0)
        return ""

    def tuned(self):
        return self._bind()

    def restored(self, stepping, tolerance):
        return self._bind() if stepping else ""

    def do_step(self, t, h, tolerance):
        self._STATE.pack_into(self._w, 0, *self._command(h))
        return ""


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
