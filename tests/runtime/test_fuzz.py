"""Property-based fuzzing of every FMU, FMI 2.0 and 3.0 (hypothesis): random sequences of
values set (any value reference, NaN, infinities, 1e308, subnormals), steps (any size,
gaps), phase changes, FMU states saved, restored, serialized and corrupted. Whatever the
sequence: no crash, no hang (each FMU's run is in a forked child), never Fatal, and every
value read after OK is finite. Derandomized: the same examples in every run.
"""
from __future__ import annotations

import ctypes
import math

import pytest
from fmpy import extract
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.helpers.raw_host import DISCARD, ERROR, OK, WARNING, RawFMU, isolated
from tests.helpers.phases import FMUS

VALUES = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-10.0, 10.0),
                   st.sampled_from([0.0, -0.0, 1e308, -1e308, 1.7e308, 5e-324, 1e154, 1e9, 1e10]))
STEPS = st.one_of(st.just(0.01), st.floats(1e-6, 2.0), st.floats(allow_nan=True, allow_infinity=True),
                  st.sampled_from([0.0, -0.01, 1e-300, 1e300]))
OPS = st.lists(st.one_of(
    st.tuples(st.just("set"), st.integers(0, 60), VALUES),
    st.tuples(st.just("step"), st.sampled_from([0.0, 0.0, 0.0, 0.05, -0.05]), STEPS),
    st.tuples(st.just("save")),
    st.tuples(st.just("restore")),
    st.tuples(st.just("corrupt"), st.integers(0, 10 ** 6), st.integers(0, 255)),
    st.tuples(st.just("phase"), st.sampled_from(["reset", "terminate", "enter", "exit", "setup", "init"])),
), max_size=30)


class _FMI2:
    """The calls of the fuzzer in FMI 2.0."""

    def __init__(self, fmu_file, unzip_dir):
        self.fmu = RawFMU(fmu_file, unzip_dir)
        lib = self.fmu.lib
        self.free, self.reset, self.terminate = lib.fmi2FreeInstance, lib.fmi2Reset, lib.fmi2Terminate
        self.enter, self.exit = lib.fmi2EnterInitializationMode, lib.fmi2ExitInitializationMode
        self.setup = lambda c: lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
        self.set_state = lib.fmi2SetFMUstate
        self.get_all = lambda c, vrs, n, out: lib.fmi2GetReal(c, vrs, n, out)
        self.set_one = lambda c, vr, x: lib.fmi2SetReal(c, (ctypes.c_uint * 1)(vr), 1, (ctypes.c_double * 1)(x))

    def step(self, c, gap, h):
        status, t = self.fmu.real_status(c)
        return self.fmu.lib.fmi2DoStep(c, (t if status == OK else 0.0) + gap, h, 1)


class _FMI3(_FMI2):
    """The calls of the fuzzer in FMI 3.0 (its refused step is a warning)."""

    def __init__(self, fmu_file, unzip_dir):
        self.fmu = RawFMU(fmu_file, unzip_dir)
        lib = self.fmu.lib
        self.free, self.reset, self.terminate = lib.fmi3FreeInstance, lib.fmi3Reset, lib.fmi3Terminate
        self.enter = lambda c: lib.fmi3EnterInitializationMode(c, False, 0.0, 0.0, False, 0.0)
        self.exit, self.setup = lib.fmi3ExitInitializationMode, self.enter
        self.set_state = lib.fmi3SetFMUState
        self.get_all = lambda c, vrs, n, out: lib.fmi3GetFloat64(c, vrs, n, out, n)
        self.set_one = lambda c, vr, x: lib.fmi3SetFloat64(c, (ctypes.c_uint32 * 1)(vr), 1,
                                                           (ctypes.c_double * 1)(x), 1)

    def step(self, c, gap, h):
        status, (t,) = self.fmu.get(c, "time")
        return self.fmu.step(c, (t if status == OK else 0.0) + gap, h)[0]


def _fuzz(fmu_file, unzip_dir, examples, version=2):
    api = (_FMI3 if version == 3 else _FMI2)(fmu_file, unzip_dir)
    fmu = api.fmu
    reals = [v for v in fmu.md.modelVariables if v.type in ("Real", "Float64")]   # a Boolean is read otherwise
    n = len(reals)
    every = (ctypes.c_uint * n)(*(v.valueReference for v in reals))
    out = (ctypes.c_double * n)()

    @settings(max_examples=examples, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))
    @given(OPS)
    def run(ops):
        fmu.log.clear()
        c = fmu.instantiate()
        assert c, fmu.messages()
        fmu.init(c)
        state = {"saved": None, "blob": b""}   # the last state saved, and its bytes
        try:
            for op in ops:
                status = _apply(api, c, op, state)
                assert status in (OK, WARNING, DISCARD, ERROR), (op, status, fmu.messages())
                if api.get_all(c, every, n, out) == OK:
                    bad = [reals[i].name for i in range(n) if not math.isfinite(out[i])]
                    assert not bad, (op, bad)
        finally:
            api.free(c)

    run()
    return True


def _apply(api, c, op, state):
    fmu, kind = api.fmu, op[0]
    if kind == "set":
        return api.set_one(c, op[1], op[2])
    if kind == "step":
        return api.step(c, op[1], op[2])
    if kind == "save":
        status, state["saved"] = fmu.get_state(c, state["saved"])
        if status == OK:
            status, state["blob"] = fmu.serialize(c, state["saved"])
        return status
    if kind == "restore":
        return api.set_state(c, state["saved"]) if state["saved"] else OK
    if kind == "corrupt":
        blob = bytearray(state["blob"])
        if blob:
            blob[op[1] % len(blob)] = op[2]
        status, s = fmu.deserialize(c, bytes(blob))
        if status == OK:
            status = api.set_state(c, s)
            fmu.free_state(c, s)
        return status
    return {"reset": api.reset, "terminate": api.terminate, "enter": api.enter, "exit": api.exit,
            "setup": api.setup, "init": lambda c: max(fmu.init(c))}[op[1]](c)


@pytest.mark.parametrize("key", FMUS[2] + FMUS[3])
def test_random_call_sequences_never_crash_or_lie(built, key, tmp_path):
    unzip = extract(str(built[key]), unzipdir=str(tmp_path / "fmu"))
    assert isolated(_fuzz, built[key], unzip, 150, 3 if key in FMUS[3] else 2, timeout=240)
