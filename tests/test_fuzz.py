"""Property-based fuzzing of every FMU (hypothesis): random sequences of values set (any
value reference, NaN, infinities, 1e308, subnormals), steps (any size, gaps), phase changes,
FMU states saved, restored, serialized and corrupted. Whatever the sequence: no crash, no
hang (each FMU's run is in a forked child), never fmi2Fatal, and every value read after
fmi2OK is finite. Derandomized: the same examples in every run.
"""
from __future__ import annotations

import ctypes
import math

import pytest
from fmpy import extract
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from raw_host import DISCARD, ERROR, OK, RawFMU, isolated
from test_adversarial import FMUS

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


def _fuzz(fmu_file, unzip_dir, examples):
    fmu = RawFMU(fmu_file, unzip_dir)
    n = len(fmu.md.modelVariables)
    every = (ctypes.c_uint * n)(*range(n))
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
                status = _apply(fmu, c, op, state)
                assert status in (OK, DISCARD, ERROR), (op, status, fmu.messages())
                if fmu.lib.fmi2GetReal(c, every, n, out) == OK:
                    bad = [fmu.md.modelVariables[i].name for i in range(n) if not math.isfinite(out[i])]
                    assert not bad, (op, bad)
        finally:
            fmu.lib.fmi2FreeInstance(c)

    run()
    return True


def _apply(fmu, c, op, state):
    lib = fmu.lib
    kind = op[0]
    if kind == "set":
        return lib.fmi2SetReal(c, (ctypes.c_uint * 1)(op[1]), 1, (ctypes.c_double * 1)(op[2]))
    if kind == "step":
        status, t = fmu.real_status(c)
        t = t if status == OK else 0.0
        return lib.fmi2DoStep(c, t + op[1], op[2], 1)
    if kind == "save":
        status, state["saved"] = fmu.get_state(c, state["saved"])
        if status == OK:
            status, state["blob"] = fmu.serialize(c, state["saved"])
        return status
    if kind == "restore":
        return lib.fmi2SetFMUstate(c, state["saved"]) if state["saved"] else OK
    if kind == "corrupt":
        blob = bytearray(state["blob"])
        if blob:
            blob[op[1] % len(blob)] = op[2]
        status, s = fmu.deserialize(c, bytes(blob))
        if status == OK:
            status = lib.fmi2SetFMUstate(c, s)
            fmu.free_state(c, s)
        return status
    return {"reset": lambda: lib.fmi2Reset(c), "terminate": lambda: lib.fmi2Terminate(c),
            "enter": lambda: lib.fmi2EnterInitializationMode(c),
            "exit": lambda: lib.fmi2ExitInitializationMode(c),
            "setup": lambda: lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0),
            "init": lambda: max(fmu.init(c))}[op[1]]()


@pytest.mark.parametrize("key", FMUS)
def test_random_call_sequences_never_crash_or_lie(built, key, tmp_path):
    unzip = extract(str(built[key]), unzipdir=str(tmp_path / "fmu"))
    assert isolated(_fuzz, built[key], unzip, 150, timeout=240)
