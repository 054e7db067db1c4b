"""Test helpers for calling an FMU as an adversarial host would.

:class:`RawFMU` loads an FMU's binary with ctypes and calls its FMI 2.0 functions directly:
any argument (NULL pointers, foreign states, garbage bytes), every status returned, every
log message recorded. :func:`isolated` runs a function in a forked child process, so that a
crash or a hang fails the test that asked for it instead of killing pytest.
"""
from __future__ import annotations

import ctypes
import os
import pickle
import select
import signal
import time
import traceback
from ctypes import (CFUNCTYPE, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p)
from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi2 import fmi2CallbackFunctions

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
TERMINATED, LAST_SUCCESSFUL_TIME, DO_STEP_STATUS = 3, 2, 0  # fmi2StatusKind

LOGGER = CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p)
ALLOCATE = CFUNCTYPE(c_void_p, c_size_t, c_size_t)
FREE = CFUNCTYPE(None, c_void_p)
_libc = ctypes.CDLL(None)
_libc.calloc.restype, _libc.calloc.argtypes = c_void_p, [c_size_t, c_size_t]
_libc.free.argtypes = [c_void_p]

_SIGNATURES = {
    "fmi2Instantiate": (c_void_p, [c_char_p, c_int, c_char_p, c_char_p, c_void_p, c_int, c_int]),
    "fmi2FreeInstance": (None, [c_void_p]),
    "fmi2SetDebugLogging": (c_int, [c_void_p, c_int, c_size_t, c_void_p]),
    "fmi2SetupExperiment": (c_int, [c_void_p, c_int, c_double, c_double, c_int, c_double]),
    "fmi2EnterInitializationMode": (c_int, [c_void_p]),
    "fmi2ExitInitializationMode": (c_int, [c_void_p]),
    "fmi2Terminate": (c_int, [c_void_p]),
    "fmi2Reset": (c_int, [c_void_p]),
    "fmi2GetReal": (c_int, [c_void_p, c_void_p, c_size_t, c_void_p]),
    "fmi2SetReal": (c_int, [c_void_p, c_void_p, c_size_t, c_void_p]),
    "fmi2GetInteger": (c_int, [c_void_p, c_void_p, c_size_t, c_void_p]),
    "fmi2SetInteger": (c_int, [c_void_p, c_void_p, c_size_t, c_void_p]),
    "fmi2GetBoolean": (c_int, [c_void_p, c_void_p, c_size_t, c_void_p]),
    "fmi2SetBoolean": (c_int, [c_void_p, c_void_p, c_size_t, c_void_p]),
    "fmi2GetString": (c_int, [c_void_p, c_void_p, c_size_t, c_void_p]),
    "fmi2SetString": (c_int, [c_void_p, c_void_p, c_size_t, c_void_p]),
    "fmi2GetFMUstate": (c_int, [c_void_p, c_void_p]),
    "fmi2SetFMUstate": (c_int, [c_void_p, c_void_p]),
    "fmi2FreeFMUstate": (c_int, [c_void_p, c_void_p]),
    "fmi2SerializedFMUstateSize": (c_int, [c_void_p, c_void_p, c_void_p]),
    "fmi2SerializeFMUstate": (c_int, [c_void_p, c_void_p, c_void_p, c_size_t]),
    "fmi2DeSerializeFMUstate": (c_int, [c_void_p, c_void_p, c_size_t, c_void_p]),
    "fmi2GetDirectionalDerivative": (c_int, [c_void_p, c_void_p, c_size_t, c_void_p, c_size_t, c_void_p, c_void_p]),
    "fmi2SetRealInputDerivatives": (c_int, [c_void_p, c_void_p, c_size_t, c_void_p, c_void_p]),
    "fmi2GetRealOutputDerivatives": (c_int, [c_void_p, c_void_p, c_size_t, c_void_p, c_void_p]),
    "fmi2DoStep": (c_int, [c_void_p, c_double, c_double, c_int]),
    "fmi2CancelStep": (c_int, [c_void_p]),
    "fmi2GetStatus": (c_int, [c_void_p, c_int, c_void_p]),
    "fmi2GetRealStatus": (c_int, [c_void_p, c_int, c_void_p]),
    "fmi2GetIntegerStatus": (c_int, [c_void_p, c_int, c_void_p]),
    "fmi2GetBooleanStatus": (c_int, [c_void_p, c_int, c_void_p]),
    "fmi2GetStringStatus": (c_int, [c_void_p, c_int, c_void_p]),
}
#: Model Exchange's functions, where the FMU has them.
_ME_SIGNATURES = {
    "fmi2SetTime": (c_int, [c_void_p, c_double]),
    "fmi2SetContinuousStates": (c_int, [c_void_p, c_void_p, c_size_t]),
    "fmi2GetContinuousStates": (c_int, [c_void_p, c_void_p, c_size_t]),
    "fmi2GetDerivatives": (c_int, [c_void_p, c_void_p, c_size_t]),
    "fmi2GetEventIndicators": (c_int, [c_void_p, c_void_p, c_size_t]),
    "fmi2GetNominalsOfContinuousStates": (c_int, [c_void_p, c_void_p, c_size_t]),
    "fmi2EnterEventMode": (c_int, [c_void_p]),
    "fmi2NewDiscreteStates": (c_int, [c_void_p, c_void_p]),
    "fmi2EnterContinuousTimeMode": (c_int, [c_void_p]),
    "fmi2CompletedIntegratorStep": (c_int, [c_void_p, c_int, c_void_p, c_void_p]),
}


#: The default of an argument of :meth:`RawFMU.instantiate` (None is NULL).
DEFAULT = object()


def file_uri(path: Path) -> str:
    """The file URI of *path*, percent-encoded as hosts such as fmpy write it."""
    return Path(path).resolve().as_uri()


class RawFMU:
    """The binary of an extracted FMU, its functions callable with any arguments.

    Parameters
    ----------
    fmu : path
        The .fmu (for its modelDescription).
    unzip_dir : path
        Where it is extracted.
    """

    def __init__(self, fmu, unzip_dir):
        self.md = read_model_description(str(fmu))
        self.dir = Path(unzip_dir)
        self.name = self.md.coSimulation.modelIdentifier
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.lib = ctypes.CDLL(str(self.dir / "binaries" / "linux64" / f"{self.name}.so"))
        for fn, (restype, argtypes) in _SIGNATURES.items():
            f = getattr(self.lib, fn)
            f.restype, f.argtypes = restype, argtypes
        for fn, (restype, argtypes) in _ME_SIGNATURES.items():
            f = getattr(self.lib, fn, None)
            if f is not None:
                f.restype, f.argtypes = restype, argtypes
        self.log: list[tuple[int, str]] = []

        def logger(env, instance, status, category, message):
            self.log.append((status, (message or b"").decode("utf-8", "replace")))

        self._keep = (LOGGER(logger), ALLOCATE(_libc.calloc), FREE(_libc.free))
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = ctypes.cast(self._keep[0], type(self.callbacks.logger))
        self.callbacks.allocateMemory = ctypes.cast(self._keep[1], type(self.callbacks.allocateMemory))
        self.callbacks.freeMemory = ctypes.cast(self._keep[2], type(self.callbacks.freeMemory))

    def __getattr__(self, fn):
        return getattr(self.lib, fn)

    def instantiate(self, name="raw", kind=1, guid=DEFAULT, resources=DEFAULT, callbacks=DEFAULT,
                    logging=True):
        """fmi2Instantiate: by default with the FMU's GUID, the extraction's resources URI and
        recording callbacks; None passes NULL, a str is passed UTF-8 encoded."""
        guid = self.md.guid if guid is DEFAULT else guid
        resources = file_uri(self.dir / "resources") if resources is DEFAULT else resources
        cb = ctypes.byref(self.callbacks) if callbacks is DEFAULT else callbacks
        encode = lambda s: s.encode() if isinstance(s, str) else s
        return self.lib.fmi2Instantiate(encode(name), kind, encode(guid), encode(resources), cb, 0, int(logging))

    def messages(self) -> str:
        return "\n".join(m for _, m in self.log)

    def last(self) -> str:
        return self.log[-1][1] if self.log else ""

    # convenience wrappers that return (status, values)
    def get(self, c, *names):
        vrs = (c_uint * len(names))(*(self.vr[n] for n in names))
        out = (c_double * len(names))()
        status = self.lib.fmi2GetReal(c, vrs, len(names), out)
        return status, list(out)

    def set(self, c, **values):
        vrs = (c_uint * len(values))(*(self.vr[n] for n in values))
        vals = (c_double * len(values))(*values.values())
        return self.lib.fmi2SetReal(c, vrs, len(values), vals)

    def init(self, c, start=0.0, tolerance=None, **values):
        """setupExperiment, set *values*, enter and exit initialization: the statuses."""
        return [self.lib.fmi2SetupExperiment(c, tolerance is not None, tolerance or 0.0, start, 0, 0.0),
                self.set(c, **values) if values else OK,
                self.lib.fmi2EnterInitializationMode(c), self.lib.fmi2ExitInitializationMode(c)]

    def get_state(self, c, state=None):
        p = c_void_p(state)
        return self.lib.fmi2GetFMUstate(c, ctypes.byref(p)), p.value

    def free_state(self, c, state):
        p = c_void_p(state)
        return self.lib.fmi2FreeFMUstate(c, ctypes.byref(p)), p.value

    def serialize(self, c, state) -> tuple[int, bytes]:
        size = c_size_t()
        status = self.lib.fmi2SerializedFMUstateSize(c, state, ctypes.byref(size))
        if status != OK:
            return status, b""
        buf = ctypes.create_string_buffer(size.value)
        return self.lib.fmi2SerializeFMUstate(c, state, buf, size.value), buf.raw

    def deserialize(self, c, data: bytes, state=None):
        p = c_void_p(state)
        buf = ctypes.create_string_buffer(data, len(data)) if data else None
        return self.lib.fmi2DeSerializeFMUstate(c, buf, len(data), ctypes.byref(p)), p.value

    def boolean_status(self, c, kind=TERMINATED):
        out = c_int(-1)
        return self.lib.fmi2GetBooleanStatus(c, kind, ctypes.byref(out)), out.value

    def real_status(self, c, kind=LAST_SUCCESSFUL_TIME):
        out = c_double(float("nan"))
        return self.lib.fmi2GetRealStatus(c, kind, ctypes.byref(out)), out.value


class Crashed(AssertionError):
    """The isolated function crashed, hung or raised: the message says which."""


def isolated(fn, *args, timeout: float = 60.0):
    """Run ``fn(*args)`` in a forked child and return its (picklable) result.

    Raises
    ------
    Crashed
        If the child died of a signal, did not finish within *timeout* seconds (it is
        killed) or raised (the child's traceback is in the message).
    """
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: never returns into pytest
        os.close(read)
        try:
            payload = pickle.dumps(("ok", fn(*args)))
        except BaseException:
            payload = pickle.dumps(("raised", traceback.format_exc()))
        with os.fdopen(write, "wb") as f:
            f.write(payload)
        os._exit(0)
    os.close(write)
    chunks, deadline = [], time.monotonic() + timeout
    with os.fdopen(read, "rb") as f:
        while True:
            left = deadline - time.monotonic()
            ready, _, _ = select.select([f], [], [], max(left, 0))
            if not ready:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                raise Crashed(f"{getattr(fn, '__name__', fn)} hung: killed after {timeout} s")
            chunk = os.read(f.fileno(), 1 << 16)
            if not chunk:
                break
            chunks.append(chunk)
    _, status = os.waitpid(pid, 0)
    if os.WIFSIGNALED(status):
        raise Crashed(f"{getattr(fn, '__name__', fn)} crashed the process: signal "
                      f"{signal.Signals(os.WTERMSIG(status)).name}")
    if not chunks:
        raise Crashed(f"{getattr(fn, '__name__', fn)} ended the process (exit status {os.WEXITSTATUS(status)})")
    outcome, value = pickle.loads(b"".join(chunks))
    if outcome == "raised":
        raise Crashed(f"in the child process:\n{value}")
    return value


def in_new_process(function: str, *args, timeout: float = 120.0):
    """``module.function(*args)`` (*function* as ``"module:function"``, a module of tests/) in a
    new Python process, not a fork: for measurements that a fork of a large process would
    spoil (its pages are copied as the child touches them, and count in its memory). The
    arguments and the result are Python literals."""
    import ast
    import subprocess
    import sys

    module, name = function.split(":")
    args = tuple(str(a) if isinstance(a, Path) else a for a in args)
    code = (f"import sys; sys.path.insert(0, {str(Path(__file__).parents[2])!r}); "
            f"from {module} import {name}; print(repr({name}(*{args!r})))")
    try:
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise Crashed(f"{function} hung: killed after {timeout} s") from None
    if r.returncode != 0:
        raise Crashed(f"{function} failed with status {r.returncode}:\n{r.stderr[-3000:]}")
    return ast.literal_eval(r.stdout.strip().splitlines()[-1])


def play_call_table(fmu, allowed: dict, phases, into, call, recover, strict: bool = False,
                    refusals=("{function}: not allowed in state {phase}",)) -> list:
    """Every function of *allowed* (``{function: the phases where it is allowed}``) in every
    phase of *phases*, on *fmu* (a RawFMU or RawFMU3): ``into(phase)`` makes an instance in
    that phase, ``call(c, function, state)`` calls the function with valid arguments (state:
    an FMU state of the same phase), ``recover(c, function, phase)`` resets and frees it
    (asserting that it still works). Where allowed the call returns OK (*strict*) or OK or
    an error that is not about the call sequence; elsewhere Error with one of *refusals* in
    the log. The cases that are not so: ``(function, phase, status, messages)``."""
    wrong = []
    for function, where in allowed.items():
        for phase in phases:
            c = into(phase)
            _, state = fmu.get_state(c)
            fmu.log.clear()
            got = call(c, function, state)
            text = fmu.messages()
            if phase in where:
                bad = got != OK if strict else (got not in (OK, ERROR) or "not allowed in state" in text)
            else:
                bad = got != ERROR or not any(r.format(function=function, phase=phase) in text for r in refusals)
            if bad:
                wrong.append((function, phase, got, text))
            fmu.free_state(c, state)
            recover(c, function, phase)
    return wrong
