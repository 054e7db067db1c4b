""":class:`RawFMU3`: an FMI 3.0 FMU's binary called with ctypes as an adversarial host
would, as :class:`raw_host.RawFMU` is for FMI 2.0: any argument, every status returned,
every log message recorded. Run its calls through :func:`raw_host.isolated`."""
from __future__ import annotations

import ctypes
from ctypes import CFUNCTYPE, c_bool, c_char_p, c_double, c_int, c_size_t, c_uint32, c_void_p
from pathlib import Path

from fmpy import read_model_description

from tests.helpers.raw_host import DEFAULT, OK

LOG_MESSAGE = CFUNCTYPE(None, c_void_p, c_int, c_char_p, c_char_p)
P = c_void_p
_SIGNATURES = {
    "fmi3InstantiateCoSimulation": (P, [c_char_p, c_char_p, c_char_p, c_bool, c_bool, c_bool, c_bool, P, c_size_t,
                                        P, P, P]),
    "fmi3InstantiateModelExchange": (P, [c_char_p, c_char_p, c_char_p, c_bool, c_bool, P, P]),
    "fmi3InstantiateScheduledExecution": (P, [c_char_p, c_char_p, c_char_p, c_bool, c_bool, P, P, P, P, P]),
    "fmi3FreeInstance": (None, [P]),
    "fmi3SetDebugLogging": (c_int, [P, c_bool, c_size_t, P]),
    "fmi3EnterInitializationMode": (c_int, [P, c_bool, c_double, c_double, c_bool, c_double]),
    "fmi3ExitInitializationMode": (c_int, [P]),
    "fmi3EnterEventMode": (c_int, [P]),
    "fmi3Terminate": (c_int, [P]),
    "fmi3Reset": (c_int, [P]),
    "fmi3GetFloat64": (c_int, [P, P, c_size_t, P, c_size_t]),
    "fmi3SetFloat64": (c_int, [P, P, c_size_t, P, c_size_t]),
    "fmi3GetInt32": (c_int, [P, P, c_size_t, P, c_size_t]),
    "fmi3SetBoolean": (c_int, [P, P, c_size_t, P, c_size_t]),
    "fmi3GetClock": (c_int, [P, P, c_size_t, P]),
    "fmi3GetFMUState": (c_int, [P, P]),
    "fmi3SetFMUState": (c_int, [P, P]),
    "fmi3FreeFMUState": (c_int, [P, P]),
    "fmi3SerializedFMUStateSize": (c_int, [P, P, P]),
    "fmi3SerializeFMUState": (c_int, [P, P, P, c_size_t]),
    "fmi3DeserializeFMUState": (c_int, [P, P, c_size_t, P]),
    "fmi3GetDirectionalDerivative": (c_int, [P, P, c_size_t, P, c_size_t, P, c_size_t, P, c_size_t]),
    "fmi3GetAdjointDerivative": (c_int, [P, P, c_size_t, P, c_size_t, P, c_size_t, P, c_size_t]),
    "fmi3EnterConfigurationMode": (c_int, [P]),
    "fmi3EvaluateDiscreteStates": (c_int, [P]),
    "fmi3UpdateDiscreteStates": (c_int, [P, P, P, P, P, P, P]),
    "fmi3EnterContinuousTimeMode": (c_int, [P]),
    "fmi3CompletedIntegratorStep": (c_int, [P, c_bool, P, P]),
    "fmi3SetTime": (c_int, [P, c_double]),
    "fmi3SetContinuousStates": (c_int, [P, P, c_size_t]),
    "fmi3GetContinuousStateDerivatives": (c_int, [P, P, c_size_t]),
    "fmi3GetEventIndicators": (c_int, [P, P, c_size_t]),
    "fmi3GetContinuousStates": (c_int, [P, P, c_size_t]),
    "fmi3GetNominalsOfContinuousStates": (c_int, [P, P, c_size_t]),
    "fmi3GetNumberOfContinuousStates": (c_int, [P, P]),
    "fmi3GetNumberOfEventIndicators": (c_int, [P, P]),
    "fmi3EnterStepMode": (c_int, [P]),
    "fmi3GetOutputDerivatives": (c_int, [P, P, c_size_t, P, P, c_size_t]),
    "fmi3DoStep": (c_int, [P, c_double, c_double, c_bool, P, P, P, P]),
    "fmi3ActivateModelPartition": (c_int, [P, c_uint32, c_double]),
}


def _vrs(values) -> ctypes.Array:
    return (c_uint32 * len(values))(*values)


def _doubles(values) -> ctypes.Array:
    return (c_double * len(values))(*values)


class RawFMU3:
    """The binary (x86_64-linux) of an extracted FMI 3.0 FMU, its functions callable with
    any arguments (``fmu.lib.fmi3...``), the messages of its instances in :attr:`log`."""

    def __init__(self, fmu, unzip_dir):
        self.md = read_model_description(str(fmu))
        self.dir = Path(unzip_dir)
        self.name = self.md.coSimulation.modelIdentifier
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.lib = ctypes.CDLL(str(self.dir / "binaries" / "x86_64-linux" / f"{self.name}.so"))
        for fn, (restype, argtypes) in _SIGNATURES.items():
            f = getattr(self.lib, fn)
            f.restype, f.argtypes = restype, argtypes
        self.log: list[tuple[int, str]] = []

        def log_message(env, status, category, message):
            self.log.append((status, (message or b"").decode("utf-8", "replace")))

        self.logger = LOG_MESSAGE(log_message)

    def instantiate(self, kind="cs", token=DEFAULT, resources=DEFAULT, logger=DEFAULT, early_return=False,
                    logging=True):
        """fmi3InstantiateCoSimulation (*kind* ``cs``) or fmi3InstantiateModelExchange
        (``me``): by default with the FMU's token, the extraction's resources folder and the
        recording logger; None passes NULL."""
        token = self.md.guid if token is DEFAULT else token
        resources = str(self.dir / "resources") + "/" if resources is DEFAULT else resources
        logger = self.logger if logger is DEFAULT else logger
        enc = [s.encode() if isinstance(s, str) else s for s in ("raw", token, resources)]
        if kind == "me":
            return self.lib.fmi3InstantiateModelExchange(*enc, False, logging, None, logger)
        return self.lib.fmi3InstantiateCoSimulation(*enc, False, logging, False, early_return, None, 0, None,
                                                    logger, None)

    def messages(self) -> str:
        return "\n".join(m for _, m in self.log)

    def get(self, c, *names):
        out = (c_double * len(names))()
        status = self.lib.fmi3GetFloat64(c, _vrs([self.vr[n] for n in names]), len(names), out, len(names))
        return status, list(out)

    def set(self, c, **values):
        return self.lib.fmi3SetFloat64(c, _vrs([self.vr[n] for n in values]), len(values),
                                       _doubles(list(values.values())), len(values))

    def init(self, c, start=0.0, **values):
        """Set *values*, enter and exit initialization: the statuses."""
        return [self.set(c, **values) if values else OK,
                self.lib.fmi3EnterInitializationMode(c, False, 0.0, start, False, 0.0),
                self.lib.fmi3ExitInitializationMode(c)]

    def step(self, c, t, h):
        """fmi3DoStep: (status, eventHandlingNeeded, terminateSimulation, earlyReturn,
        lastSuccessfulTime)."""
        flags = [c_bool(True), c_bool(False), c_bool(True)]
        reached = c_double(float("nan"))
        status = self.lib.fmi3DoStep(c, t, h, True, *(ctypes.byref(f) for f in flags), ctypes.byref(reached))
        return (status, *(f.value for f in flags), reached.value)

    def get_state(self, c, state=None):
        p = c_void_p(state)
        return self.lib.fmi3GetFMUState(c, ctypes.byref(p)), p.value

    def free_state(self, c, state):
        p = c_void_p(state)
        return self.lib.fmi3FreeFMUState(c, ctypes.byref(p)), p.value

    def serialize(self, c, state) -> tuple[int, bytes]:
        size = c_size_t()
        status = self.lib.fmi3SerializedFMUStateSize(c, state, ctypes.byref(size))
        if status != OK:
            return status, b""
        buf = ctypes.create_string_buffer(size.value)
        return self.lib.fmi3SerializeFMUState(c, state, buf, size.value), buf.raw

    def deserialize(self, c, data: bytes, state=None):
        p = c_void_p(state)
        buf = ctypes.create_string_buffer(data, len(data)) if data else None
        return self.lib.fmi3DeserializeFMUState(c, buf, len(data), ctypes.byref(p)), p.value

    def partials(self, c, unknowns, knowns, seed, adjoint=False):
        """fmi3GetDirectionalDerivative (or, *adjoint*, fmi3GetAdjointDerivative) of the
        names *unknowns* by *knowns*: (status, sensitivity)."""
        out = (c_double * (len(knowns) if adjoint else len(unknowns)))()
        f = self.lib.fmi3GetAdjointDerivative if adjoint else self.lib.fmi3GetDirectionalDerivative
        status = f(c, _vrs([self.vr[n] for n in unknowns]), len(unknowns), _vrs([self.vr[n] for n in knowns]),
                   len(knowns), _doubles(seed), len(seed), out, len(out))
        return status, list(out)
