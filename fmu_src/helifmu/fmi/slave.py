"""pythonfmu slaves driven by a variable table.

:class:`TableSlave` turns a :class:`helifmu.variables.Table` into FMI variables (the value
reference of a variable is its index in the table), checks every value the host sets, keeps
the whole state for fmi2Get/SetFMUstate, and completes modelDescription.xml from the same
table. :class:`HelicopterSlave` adds the dynamics of :class:`helifmu.plant.HelicopterModel`.

Errors: no exception ever reaches pythonfmu. pythonfmu 0.7.0 reports a Python exception as
fmi2Fatal and leaves the instance broken (freeing it then crashed the host, seen here).
Instead every FMI entry point catches the error, logs its message (naming the variable and
the rule) with status fmi2Error and returns; the status shim that is the FMU's binary
(``shim.c``) sees that log message and returns fmi2Error from the call. A failed
integration step (singularity, step size underflow) returns fmi2Discard and leaves the FMU
at the start of the step.
"""
from __future__ import annotations

import functools
import math

from pythonfmu import Fmi2Slave, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability

from .. import __version__
from ..integrator import IntegrationError
from ..model import ParameterError
from ..plant import HelicopterModel, SingularityError
from ..variables import HELICOPTER, STATES, Table
from .description import complete_model_description

#: The default experiment of every FMU of the project: 0-10 s, 0.01 s steps.
DEFAULT_EXPERIMENT = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01, tolerance=1e-6)


class FmuError(Exception):
    """Bad input from the host: caught by :func:`fmi_call`, logged, fmi2Error."""


def fmi_call(default=None):
    """Decorate an FMI entry point so that no exception escapes to pythonfmu.

    An :class:`FmuError` is logged as it is, anything else as an internal error, both with
    status fmi2Error (which the shim returns); the call then returns ``default(args)``.
    """
    def wrap(method):
        @functools.wraps(method)
        def guarded(self, *args):
            try:
                return method(self, *args)
            except FmuError as e:
                self.log(str(e), Fmi2Status.error)
            except Exception as e:  # a bug: report it, keep the host alive
                self.log(f"internal error in {method.__name__}: {e!r}", Fmi2Status.error)
            return default(*args) if default else None
        return guarded
    return wrap


_INF = math.inf


def _zeros(vrs, *_):
    return [0] * len(vrs)


class TableSlave(Fmi2Slave):
    """Base slave whose variables come from :attr:`table`; subclasses add the behaviour."""

    table: Table
    author = "helifmu developers"
    license = "MIT"
    version = __version__
    default_experiment = DEFAULT_EXPERIMENT

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.values = self.table.starts()
        self.initialized = False
        self.start_time = 0.0
        self.tolerance = type(self).default_experiment.tolerance
        for vr, v in enumerate(self.table):
            self.register_variable(Real(
                v.name,
                start=v.start,
                causality=Fmi2Causality[v.causality],
                variability=Fmi2Variability[v.variability],
                initial=Fmi2Initial[v.initial] if v.initial else None,
                description=f"{v.description} [{v.unit}]",
                getter=lambda vr=vr: self.values[vr],
            ), nested=False)
        self._update_calculated()

    # -- hooks for subclasses --------------------------------------------------------------
    def _update_calculated(self) -> None:
        """Recompute calculated outputs from parameters (before initialization)."""

    def _initialize(self) -> None:
        """Check parameters and start values and build the model; raise FmuError."""

    def _step(self, t: float, h: float) -> bool:
        """Advance from t to t + h; return False (fmi2Discard) when the step fails."""
        raise NotImplementedError

    def _tuned(self) -> None:
        """Hook: tunable parameters changed after initialization; raise FmuError to refuse."""

    def _started(self, start_time: float) -> None:
        """Hook: fmi2SetupExperiment gave the start time."""

    def _snapshot(self) -> dict:
        return {}

    def _restore(self, snap: dict) -> None:
        pass

    # -- errors ----------------------------------------------------------------------------
    @staticmethod
    def fail(message: str):
        """Abort the current FMI call with fmi2Error and log *message*."""
        raise FmuError(message)

    # -- FMI calls -------------------------------------------------------------------------
    def to_xml(self, model_options: dict | None = None):
        root = super().to_xml(model_options or {})
        return complete_model_description(root, self.table)

    @fmi_call()
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        if not math.isfinite(start_time):
            self.fail(f"startTime = {start_time!r}: must be a finite number")
        if tolerance is not None:
            if not (math.isfinite(tolerance) and tolerance > 0.0):
                self.fail(f"tolerance = {tolerance!r}: must be a positive finite number")
            self.tolerance = tolerance
        self.start_time = start_time
        self._started(start_time)

    @fmi_call()
    def exit_initialization_mode(self):
        self._initialize()
        self.initialized = True

    @fmi_call(lambda *a: False)
    def do_step(self, current_time, step_size):
        if not (self.initialized and 0.0 < step_size < _INF and abs(current_time) < _INF):
            self._check_step(current_time, step_size)
        return self._step(current_time, step_size)

    def _check_step(self, t, h):
        """Raise FmuError naming what is wrong with a doStep(t, h) request."""
        if not self.initialized:
            self.fail("fmi2DoStep called before fmi2ExitInitializationMode")
        if not 0.0 < h < _INF:
            self.fail(f"communicationStepSize = {h!r}: must be positive and finite")
        if not abs(t) < _INF:
            self.fail(f"currentCommunicationPoint = {t!r}: must be finite")

    @fmi_call(_zeros)
    def get_real(self, vrs):
        values = self.values
        try:
            return [values[vr] for vr in vrs]
        except IndexError:
            self.fail(f"fmi2GetReal: value references {list(vrs)} include one that is not a "
                      f"Real variable of {self.modelName} (0..{len(values) - 1})")

    @fmi_call()
    def set_real(self, vrs, values):
        table, n = self.table, len(self.table)
        for vr, value in zip(vrs, values):
            if not 0 <= vr < n:
                self.fail(f"fmi2SetReal: value reference {vr} is not a Real variable of "
                          f"{self.modelName} (0..{n - 1})")
            var = table[vr]
            if not math.isfinite(value):
                self.fail(f"{var.name} = {value!r}: must be a finite number ({var.description}, {var.unit})")
            if var.initial == "calculated":
                self.fail(f"{var.name} is calculated by the FMU and cannot be set")
            if self.initialized and var.causality != "input" and var.variability != "tunable":
                self.fail(f"{var.name} is a {var.variability} {var.causality} and can only be set "
                          "before fmi2ExitInitializationMode")
        tuned = self.initialized and any(table[vr].variability == "tunable" for vr in vrs)
        old = list(self.values)
        for vr, value in zip(vrs, values):
            self.values[vr] = float(value)
        if not self.initialized:
            self._update_calculated()
        elif tuned:
            try:
                self._tuned()
            except FmuError:
                self.values = old  # a rejected value leaves the FMU as it was
                raise

    def _no_such(self, kind, vrs):
        self.fail(f"{self.modelName} has no {kind} variables (value references {list(vrs)})")

    @fmi_call(_zeros)
    def get_integer(self, vrs):
        self._no_such("Integer", vrs)

    @fmi_call(_zeros)
    def get_boolean(self, vrs):
        self._no_such("Boolean", vrs)

    @fmi_call(lambda vrs: [''] * len(vrs))
    def get_string(self, vrs):
        self._no_such("String", vrs)

    @fmi_call()
    def set_integer(self, vrs, values):
        self._no_such("Integer", vrs)

    @fmi_call()
    def set_boolean(self, vrs, values):
        self._no_such("Boolean", vrs)

    @fmi_call()
    def set_string(self, vrs, values):
        self._no_such("String", vrs)

    @fmi_call(lambda: {})
    def _get_fmu_state(self):
        return {"values": list(self.values), "initialized": self.initialized,
                "start_time": self.start_time, "tolerance": self.tolerance,
                "model": self._snapshot() if self.initialized else None}

    @fmi_call()
    def _set_fmu_state(self, state):
        self.values = list(state["values"])
        self.start_time, self.tolerance = state["start_time"], state["tolerance"]
        self.initialized = state["initialized"]
        if self.initialized:
            self._restore(state["model"])


class HelicopterSlave(TableSlave):
    """The seed paper's helicopter: inputs f_MR3..t_TR2, outputs q1..q7, u1..u7."""

    table = HELICOPTER
    description = ("Small-size helicopter of Sandino, Bejar and Ollero (RED-UAS 2011): fuselage and "
                   "constant-speed main rotor, Kane's method, eqs. (14) and (34)")
    #: Which generated equations of motion the FMU runs (helifmu.equations).
    derivation = "kane"

    _P = [HELICOPTER.vr(n) for n in HELICOPTER.names("parameter")]
    _X = [HELICOPTER.vr(n) for n in STATES]
    _Q7, _U7, _OMEGA = HELICOPTER.vr("q7"), HELICOPTER.vr("u7"), HELICOPTER.vr("omega_MR")
    # Contiguous value references, copied as slices: inputs, q1..q6, u1..u6.
    _IN = HELICOPTER.span(HELICOPTER.names("input"))
    _Q = HELICOPTER.span(STATES[:6])
    _U = HELICOPTER.span(STATES[6:])

    def __init__(self, **kwargs):
        self.model: HelicopterModel | None = None
        super().__init__(**kwargs)

    def _update_calculated(self):
        self.values[self._U7] = self.values[self._OMEGA]

    def _build(self):
        v = self.values
        params = {HELICOPTER[vr].name: v[vr] for vr in self._P}
        try:
            model = HelicopterModel(self.tolerance, self.derivation, **params)
        except ParameterError as e:
            self.fail(str(e))
        return model

    def _initialize(self):
        model = self._build()
        v = self.values
        try:
            model.set(**{HELICOPTER[vr].name: v[vr] for vr in self._X}, q7=v[self._Q7])
        except SingularityError as e:
            self.fail(f"initial attitude: {e}")
        model.t = self.start_time
        self.model = model
        self._update_calculated()

    def do_step(self, current_time, step_size):
        """:meth:`TableSlave.do_step` written out for speed (the FMU's hot path): the same
        checks, the same errors, no exception escapes."""
        model, v = self.model, self.values
        try:
            if not (model is not None and 0.0 < step_size < _INF
                    and abs(current_time - model.t) <= 1e-9 * (1.0 + abs(current_time))):
                self._check_step(current_time, step_size)
            model.advance(step_size, v[self._IN], current_time)
        except IntegrationError as e:  # SingularityError included
            self.log(f"doStep from t = {current_time!r} s: {e}", Fmi2Status.discard)
            return False
        except FmuError as e:
            self.log(str(e), Fmi2Status.error)
            return False
        except Exception as e:  # a bug: report it, keep the host alive
            self.log(f"internal error in do_step: {e!r}", Fmi2Status.error)
            return False
        x = model.x
        v[self._Q] = x[:6]
        v[self._U] = x[6:]
        v[self._Q7] = model.q7
        return True

    def _check_step(self, t, h):
        TableSlave._check_step(self, t, h)
        self.fail(f"currentCommunicationPoint = {t!r} s does not match the FMU's time "
                  f"{self.model.t!r} s (use fmi2SetFMUstate to go back)")

    def _snapshot(self):
        return self.model.snapshot()

    def _restore(self, snap):
        self.model = self._build()
        self.model.restore(snap)


class HelicopterNESlave(HelicopterSlave):
    """The same helicopter with the equations derived by Newton–Euler (same interface)."""

    description = ("Small-size helicopter of Sandino, Bejar and Ollero (RED-UAS 2011), equations of "
                   "motion derived by Newton-Euler (the paper's comparison, section 3.4)")
    derivation = "newton_euler"
