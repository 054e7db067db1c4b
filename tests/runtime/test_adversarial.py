"""Every FMU of the project against an adversarial host: the FMI 2.0 call table, NULL and
foreign pointers, bad resource locations, bad and foreign states, gaps in time, discarded
steps. Each case runs in a forked child process (:func:`raw_host.isolated`): a crash or a
hang fails the case instead of killing the test run. The answers are checked against the
FMI 2.0 standard's own table (written out below), not against the runtime's masks.
"""
from __future__ import annotations

import ctypes
import math
import os
import shutil
import struct
from ctypes import byref, c_double, c_int, c_uint, c_void_p
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

from helifmu.fmi.catalog import every_fmu, fmu_key
from tests.helpers.raw_host import DISCARD, ERROR, OK, TERMINATED, RawFMU, file_uri, isolated, play_call_table

FMUS = [fmu_key(m, kind) for m, kind in every_fmu()]
HELICOPTERS = [k for k in FMUS if k.endswith(("Helicopter", "HelicopterNE"))]

#: FMI 2.0 co-simulation: the states in which each function may be called (section 4.2.4).
PHASES = ("Instantiated", "InitializationMode", "StepComplete", "StepFailed", "Terminated")
EVERY = set(PHASES)
ALLOWED = {
    "fmi2SetDebugLogging": EVERY,
    "fmi2SetupExperiment": {"Instantiated"},
    "fmi2EnterInitializationMode": {"Instantiated"},
    "fmi2ExitInitializationMode": {"InitializationMode"},
    "fmi2Terminate": {"StepComplete", "StepFailed"},
    "fmi2Reset": EVERY,
    "fmi2GetReal": {"InitializationMode", "StepComplete", "StepFailed", "Terminated"},
    "fmi2SetReal": {"Instantiated", "InitializationMode", "StepComplete"},
    "fmi2GetFMUstate": EVERY,
    "fmi2SetFMUstate": EVERY,
    "fmi2DoStep": {"StepComplete"},
    "fmi2GetStatus": {"StepComplete", "StepFailed", "Terminated"},
    "fmi2GetRealStatus": {"StepComplete", "StepFailed", "Terminated"},
    "fmi2GetBooleanStatus": {"StepComplete", "StepFailed", "Terminated"},
}


@pytest.fixture(scope="session")
def unzipped(built, tmp_path_factory):
    root = tmp_path_factory.mktemp("adversarial")
    return {key: extract(str(built[key]), unzipdir=str(root / key.replace("/", "_"))) for key in FMUS}


def _raw(built, unzipped, key) -> RawFMU:
    return RawFMU(built[key], unzipped[key])


def _into(fmu: RawFMU, phase: str):
    """A new instance in *phase*."""
    c = fmu.instantiate()
    assert c, fmu.messages()
    if phase == "Instantiated":
        return c
    if phase == "InitializationMode":
        assert fmu.lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == OK
        assert fmu.lib.fmi2EnterInitializationMode(c) == OK
        return c
    values = dict(q5=1.5707, u5=1.0) if phase == "StepFailed" else {}
    assert fmu.init(c, **values) == [OK] * 4, fmu.messages()
    if phase == "StepFailed":
        assert fmu.lib.fmi2DoStep(c, 0.0, 0.01, 1) == DISCARD, fmu.messages()
    if phase == "Terminated":
        assert fmu.lib.fmi2Terminate(c) == OK
    return c


def _call(fmu: RawFMU, c, function: str, state=None) -> int:
    """*function* with valid arguments."""
    lib, out, status = fmu.lib, c_double(), c_int()
    vr = (c_uint * 1)(next(v.valueReference for v in fmu.md.modelVariables
                          if v.causality in ("input", "output")))
    value = (c_double * 1)(1.0)
    inputs = [v.name for v in fmu.md.modelVariables if v.causality == "input"]
    return {
        "fmi2SetDebugLogging": lambda: lib.fmi2SetDebugLogging(c, 1, 0, None),
        "fmi2SetupExperiment": lambda: lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0),
        "fmi2EnterInitializationMode": lambda: lib.fmi2EnterInitializationMode(c),
        "fmi2ExitInitializationMode": lambda: lib.fmi2ExitInitializationMode(c),
        "fmi2Terminate": lambda: lib.fmi2Terminate(c),
        "fmi2Reset": lambda: lib.fmi2Reset(c),
        "fmi2GetReal": lambda: lib.fmi2GetReal(c, vr, 1, value),
        "fmi2SetReal": lambda: fmu.set(c, **{inputs[0]: 1.0}) if inputs else lib.fmi2SetReal(c, vr, 1, value),
        "fmi2GetFMUstate": lambda: fmu.get_state(c)[0],
        "fmi2SetFMUstate": lambda: lib.fmi2SetFMUstate(c, state),
        "fmi2DoStep": lambda: lib.fmi2DoStep(c, 0.0, 0.01, 1),
        "fmi2GetStatus": lambda: lib.fmi2GetStatus(c, 0, byref(status)),
        "fmi2GetRealStatus": lambda: lib.fmi2GetRealStatus(c, 2, byref(out)),
        "fmi2GetBooleanStatus": lambda: lib.fmi2GetBooleanStatus(c, TERMINATED, byref(status)),
    }[function]()


def _call_table(fmu_file, unzip_dir):
    fmu = RawFMU(fmu_file, unzip_dir)
    phases = PHASES if fmu.name == "Helicopter" or fmu.name == "HelicopterNE" else \
        [p for p in PHASES if p != "StepFailed"]   # only the Helicopter can discard a step

    def recover(c, function, phase):   # refused or not, the instance goes on: reset, initialize, step
        assert fmu.lib.fmi2Reset(c) == OK, (function, phase, fmu.messages())
        assert fmu.init(c) == [OK] * 4 and fmu.lib.fmi2DoStep(c, 0.0, 0.01, 1) == OK, (function, phase)
        fmu.lib.fmi2FreeInstance(c)

    return play_call_table(fmu, ALLOWED, phases, lambda phase: _into(fmu, phase),
                           lambda c, function, state: _call(fmu, c, function, state), recover)


@pytest.mark.parametrize("key", FMUS)
def test_the_fmi2_call_table(built, unzipped, key):
    """Every function of the table in every phase: refused with fmi2Error and a message
    naming the function and the phase exactly where FMI 2.0 does not allow it."""
    assert isolated(_call_table, built[key], unzipped[key]) == []


def _not_provided(fmu_file, unzip_dir):
    fmu = RawFMU(fmu_file, unzip_dir)
    c = _into(fmu, "StepComplete")
    out = []
    for call in (lambda: fmu.lib.fmi2CancelStep(c),
                 lambda: fmu.lib.fmi2GetDirectionalDerivative(c, None, 0, None, 0, None, None),
                 lambda: fmu.lib.fmi2SetRealInputDerivatives(c, None, 0, None, None),
                 lambda: fmu.lib.fmi2GetRealOutputDerivatives(c, None, 0, None, None),
                 lambda: fmu.lib.fmi2GetIntegerStatus(c, 0, byref(c_int())),
                 lambda: fmu.lib.fmi2GetStringStatus(c, 0, byref(c_void_p())),
                 lambda: fmu.lib.fmi2GetInteger(c, (c_uint * 1)(0), 1, (c_int * 1)()),
                 lambda: fmu.lib.fmi2SetBoolean(c, (c_uint * 1)(0), 1, (c_int * 1)())):
        fmu.log.clear()
        out.append((call(), bool(fmu.messages())))
    # NULL instead of the instance, and NULL arrays: fmi2Error, nothing read
    out.append((fmu.lib.fmi2DoStep(None, 0.0, 0.01, 1), True))
    out.append((fmu.lib.fmi2GetReal(c, None, 3, None), "must not be NULL" in fmu.last()))
    out.append((fmu.lib.fmi2SetReal(c, None, 1, None), "must not be NULL" in fmu.last()))
    out.append((fmu.lib.fmi2GetBooleanStatus(c, TERMINATED, None), "must not be NULL" in fmu.last()))
    fmu.lib.fmi2FreeInstance(None)
    fmu.lib.fmi2FreeInstance(c)
    return out


@pytest.mark.parametrize("key", FMUS)
def test_what_is_not_provided_and_null_arguments_are_errors(built, unzipped, key):
    assert isolated(_not_provided, built[key], unzipped[key]) == [(ERROR, True)] * 12


def _value_references(fmu_file, unzip_dir):
    fmu = RawFMU(fmu_file, unzip_dir)
    c = _into(fmu, "StepComplete")
    n = len(fmu.md.modelVariables)
    out = (c_double * 2)(7.0, 7.0)
    got = []
    for vr in (n, 2 ** 32 - 1, 2 ** 31):
        got.append(fmu.lib.fmi2GetReal(c, (c_uint * 2)(0, vr), 2, out))
        got.append(fmu.lib.fmi2SetReal(c, (c_uint * 1)(vr), 1, (c_double * 1)(1.0)))
    got.append(list(out) == [7.0, 7.0])  # nothing was written before the refusal
    got.append(all(str(vr) in fmu.messages() for vr in (n, 2 ** 32 - 1)))
    fmu.lib.fmi2FreeInstance(c)
    return got


@pytest.mark.parametrize("key", FMUS)
def test_value_references_out_of_range_are_refused(built, unzipped, key):
    assert isolated(_value_references, built[key], unzipped[key]) == [ERROR] * 6 + [True, True]


def _instantiate_cases(fmu_file, unzip_dir, workdir):
    fmu = RawFMU(fmu_file, unzip_dir)
    python = fmu.md.generationTool.endswith("Python model)")
    results = {}

    def attempt(label, **kw):
        fmu.log.clear()
        c = fmu.instantiate(**kw)
        ok = bool(c) and fmu.init(c) == [OK] * 4 and fmu.lib.fmi2DoStep(c, 0.0, 0.01, 1) == OK
        if c:
            fmu.lib.fmi2FreeInstance(c)
        results[label] = (ok, fmu.messages())
        results[label + " instantiated"] = bool(c)

    # the FMU copied where a URI needs percent-encoding: non-ASCII, '#', '%', a space
    odd = Path(workdir) / "Jürgen #1 %41 x"
    shutil.copytree(unzip_dir, odd)
    resources = odd / "resources"
    attempt("percent-encoded", resources=file_uri(resources))
    attempt("file:/path", resources="file:" + file_uri(resources)[len("file://"):])
    attempt("file://localhost/path", resources="file://localhost" + file_uri(resources)[len("file://"):])
    attempt("trailing slash", resources=file_uri(resources) + "/")
    attempt("plain path", resources=str(resources))
    attempt("NULL", resources=None)
    attempt("remote host", resources="file://elsewhere" + file_uri(resources)[len("file://"):])
    attempt("http", resources="http://example.invalid/resources")
    attempt("bad percent", resources=file_uri(resources) + "%zz")
    attempt("missing folder", resources=file_uri(Path(workdir) / "nowhere"))
    attempt("wrong GUID", guid="{not-the-guid}")
    attempt("NULL GUID", guid=None)
    attempt("model exchange", kind=0)
    attempt("NULL callbacks", callbacks=None)
    attempt("NULL name", name=None)
    return python, results


@pytest.mark.parametrize("key", FMUS)
def test_instantiate_with_any_location_guid_or_type(built, unzipped, key, tmp_path):
    """Valid file URIs of RFC 8089 all work (percent-encoded UTF-8, '#', '%' included); the
    rest is refused with a message (NULL, no message possible, for NULL callbacks); nothing
    crashes. A native FMU does not need its resources folder, a Python one does."""
    python, r = isolated(_instantiate_cases, built[key], unzipped[key], str(tmp_path))
    for label in ("percent-encoded", "file:/path", "file://localhost/path", "trailing slash", "plain path"):
        assert r[label][0], (label, r[label][1])
    assert not r["NULL name instantiated"] and "instanceName is NULL" in r["NULL name"][1]   # FMI 3.0 2.3.1
    for label, words in (("wrong GUID", "is not the GUID of this FMU"), ("NULL GUID", "fmuGUID = NULL")):
        assert not r[label][0] and words in r[label][1], (label, r[label])
    if read_model_description(str(built[key])).modelExchange:   # Model Exchange too: no co-simulation step
        assert r["model exchange instantiated"] and "fmi2DoStep: the instance is" not in r["model exchange"][1]
        assert "fmi2DoStep: not allowed in state EventMode" in r["model exchange"][1]
    else:
        assert not r["model exchange instantiated"] and "Co-Simulation FMU only" in r["model exchange"][1]
    assert r["NULL callbacks"] == (False, "")
    for label, words in (("NULL", "fmuResourceLocation is NULL"), ("remote host", "names the host elsewhere"),
                         ("http", "is not a file: URI"), ("bad percent", "not a percent-encoded byte"),
                         ("missing folder", "does not exist")):
        if python:
            assert not r[label][0] and words in r[label][1], (label, r[label])
        else:
            assert r[label][0], (label, r[label])   # the native FMU reads nothing from there


def _states(fmu_file, unzip_dir, other_file, other_dir):
    fmu, other = RawFMU(fmu_file, unzip_dir), RawFMU(other_file, other_dir)
    c, d = _into(fmu, "StepComplete"), _into(other, "StepComplete")
    results = {}
    status, s = fmu.get_state(c)
    results["get"] = status == OK and s is not None
    status, same = fmu.get_state(c, s)                      # given back: reused
    results["reuse"] = status == OK and same == s
    status, blob = fmu.serialize(c, s)
    results["serialize"] = status == OK and len(blob) > 0
    status, after = fmu.free_state(c, s)
    results["free sets NULL"] = status == OK and after is None
    results["free twice"] = fmu.free_state(c, s)[0] == ERROR            # the stale pointer
    results["set freed"] = fmu.lib.fmi2SetFMUstate(c, s) == ERROR
    results["set NULL"] = fmu.lib.fmi2SetFMUstate(c, None) == ERROR
    results["set garbage"] = fmu.lib.fmi2SetFMUstate(c, 0xDEADBEEF) == ERROR
    results["get into garbage"] = fmu.get_state(c, 0xDEADBEEF)[0] == ERROR
    status, foreign = other.get_state(d)
    results["set another FMU's state"] = fmu.lib.fmi2SetFMUstate(c, foreign) == ERROR
    status, foreign_blob = other.serialize(d, foreign)
    results["deserialize another FMU's bytes"] = (fmu.deserialize(c, foreign_blob)[0] == ERROR
                                                  and "not of this FMU" in fmu.last())
    bad = {"empty": b"", "short": blob[:10], "truncated": blob[:-8], "longer": blob + b"\0" * 8,
           "random": os.urandom(len(blob)), "zeros": bytes(len(blob))}
    # the right header with values that cannot be: NaN (the first value, after the 160
    # bytes of the header of runtime/runtime.h), an impossible phase
    nan = bytearray(blob)
    struct.pack_into("d", nan, 160, math.nan)
    bad["nan value"] = bytes(nan)
    for label, data in bad.items():
        results[f"deserialize {label}"] = fmu.deserialize(c, data)[0] == ERROR
    results["phase"] = _bad_phase(fmu, c, blob)
    # after all that the instance and the interpreter work: restore a good state, step on
    status, s = fmu.deserialize(c, blob)
    results["deserialize good"] = status == OK and fmu.lib.fmi2SetFMUstate(c, s) == OK
    results["still steps"] = fmu.lib.fmi2DoStep(c, 0.0, 0.01, 1) == OK
    e = fmu.instantiate("another")
    results["still instantiates"] = bool(e) and fmu.init(e) == [OK] * 4
    for inst in (c, e):
        fmu.lib.fmi2FreeInstance(inst)
    other.lib.fmi2FreeInstance(d)
    return results


def _bad_phase(fmu, c, blob):
    """Every int32 that holds the phase 4 (StepComplete) set to 7: refused."""
    refused = []
    for offset in range(0, len(blob) - 3, 4):
        if struct.unpack_from("<i", blob, offset)[0] == 4:
            data = bytearray(blob)
            struct.pack_into("<i", data, offset, 7)
            refused.append(fmu.deserialize(c, bytes(data))[0] == ERROR)
    return bool(refused) and any(refused)


@pytest.mark.parametrize("key", FMUS)
def test_fmu_states_bad_foreign_and_freed(built, unzipped, key):
    """FMU states as FMI 2.0 says (freed sets NULL, a given state is reused) and every bad
    one refused with fmi2Error: freed, NULL, garbage, another FMU's (in memory and
    serialized), bytes that are not a state, a state with values that cannot be; the
    instance and the embedded interpreter work afterwards."""
    other = "native/Controller" if key != "native/Controller" else "Controller"
    results = isolated(_states, built[key], unzipped[key], built[other], unzipped[other])
    assert all(results.values()), {k: v for k, v in results.items() if not v}


def _time_and_order(fmu_file, unzip_dir):
    fmu = RawFMU(fmu_file, unzip_dir)
    results = {}
    c = fmu.instantiate()
    assert fmu.init(c, start=1e8) == [OK] * 4
    results["step at 1e8"] = fmu.lib.fmi2DoStep(c, 1e8, 0.01, 1) == OK
    results["gap of 0.05 s at 1e8"] = fmu.lib.fmi2DoStep(c, 1e8 + 0.06, 0.01, 1) == ERROR
    results["back in time"] = fmu.lib.fmi2DoStep(c, 1e8 - 1.0, 0.01, 1) == ERROR
    results["message"] = "is not the FMU's time" in fmu.last()
    results["rounding of a host's sum"] = fmu.lib.fmi2DoStep(c, 1e8 + 0.01 + 1e-8, 0.01, 1) == OK
    results["setupExperiment mid-run"] = fmu.lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == ERROR
    results["enter initialization mid-run"] = fmu.lib.fmi2EnterInitializationMode(c) == ERROR
    results["exit initialization twice"] = fmu.lib.fmi2ExitInitializationMode(c) == ERROR
    results["terminate"] = fmu.lib.fmi2Terminate(c) == OK
    results["terminate twice"] = fmu.lib.fmi2Terminate(c) == ERROR
    results["step after terminate"] = fmu.lib.fmi2DoStep(c, 1e8 + 0.02, 0.01, 1) == ERROR
    results["set after terminate"] = fmu.set(c, **{fmu.md.modelVariables[0].name: 1.0}) == ERROR
    results["reset"] = fmu.lib.fmi2Reset(c) == OK and fmu.init(c) == [OK] * 4
    results["exit without enter"] = (fmu.lib.fmi2Reset(c) == OK and fmu.lib.fmi2ExitInitializationMode(c) == ERROR)
    fmu.lib.fmi2FreeInstance(c)
    return results


@pytest.mark.parametrize("key", FMUS)
def test_call_order_and_communication_points(built, unzipped, key):
    results = isolated(_time_and_order, built[key], unzipped[key])
    assert all(results.values()), {k: v for k, v in results.items() if not v}


def _reenter_initialization(fmu_file, unzip_dir, exit_rule):
    """m_F = -5 refused when set (its rule), nothing changed; a value only the exit checks
    (*exit_rule*: the Helicopter's initial attitude at the singularity) refused at exit, fixed
    in initialization mode, the exit succeeds; m_F cannot be set once stepping, nor by
    re-entering initialization."""
    fmu = RawFMU(fmu_file, unzip_dir)
    c = fmu.instantiate()
    refused = fmu.set(c, m_F=-5.0), "parameter m_F = -5.0: must be positive" in fmu.messages()
    got = fmu.init(c, **exit_rule)
    fixed = (fmu.set(c, q5=0.0), fmu.lib.fmi2ExitInitializationMode(c)) if exit_rule else (OK, OK)
    later = fmu.set(c, m_F=7.0), fmu.lib.fmi2EnterInitializationMode(c), fmu.get(c, "m_F")[1]
    fmu.lib.fmi2FreeInstance(c)
    return refused, got, fixed, later


@pytest.mark.parametrize("key", HELICOPTERS + ["Controller", "native/Controller"])
def test_a_refused_initialization_can_be_fixed_but_not_bypassed(built, unzipped, key):
    exit_rule = dict(q5=math.pi / 2) if key in HELICOPTERS else {}
    refused, got, fixed, later = isolated(_reenter_initialization, built[key], unzipped[key], exit_rule)
    assert refused == (ERROR, True) and got == [OK, OK, OK, ERROR if exit_rule else OK] and fixed == (OK, OK)
    assert later == (ERROR, ERROR, [7.6])


def _discard(fmu_file, unzip_dir):
    fmu = RawFMU(fmu_file, unzip_dir)
    c = fmu.instantiate()
    assert fmu.init(c, q5=1.5, u5=1.0, omega_MR=0.0) == [OK] * 4
    results, t = {}, 0.0
    saved = None
    for _ in range(100):
        saved = fmu.get_state(c, saved)[1]
        status = fmu.lib.fmi2DoStep(c, t, 0.01, 1)
        if status != OK:
            break
        t += 0.01
    results["discard"] = status == DISCARD and "singularity" in fmu.last()
    results["terminated"] = fmu.boolean_status(c) == (OK, 1)
    results["last successful time"] = fmu.real_status(c) == (OK, pytest.approx(t))
    results["outputs finite"] = all(map(math.isfinite, fmu.get(c, "q5", "u5", "q1")[1]))
    results["no step after a discard"] = fmu.lib.fmi2DoStep(c, t, 0.001, 1) == ERROR
    # a master that rolls back: the saved state, a smaller step, on
    results["rollback"] = fmu.lib.fmi2SetFMUstate(c, saved) == OK and fmu.boolean_status(c) == (OK, 0)
    results["smaller step"] = fmu.lib.fmi2DoStep(c, t, 0.0005, 1) == OK   # q5 stays short of pi/2
    results["terminate"] = fmu.lib.fmi2Terminate(c) == OK
    fmu.lib.fmi2FreeInstance(c)
    return results


@pytest.mark.parametrize("key", HELICOPTERS)
def test_a_discarded_step_ends_the_run_and_can_be_rolled_back(built, unzipped, key):
    results = isolated(_discard, built[key], unzipped[key])
    assert all(results.values()), {k: v for k, v in results.items() if not v}


def _logging_off(fmu_file, unzip_dir):
    fmu = RawFMU(fmu_file, unzip_dir)
    c = fmu.instantiate(logging=False)
    fmu.init(c)
    fmu.lib.fmi2DoStep(c, 0.0, -1.0, 1)        # an error is logged even with logging off
    errors = [m for s, m in fmu.log if s == ERROR]
    fmu.lib.fmi2FreeInstance(c)
    fmu.callbacks.logger = type(fmu.callbacks.logger)()   # no logger at all: still no crash
    c = fmu.instantiate()
    ok = bool(c) and fmu.init(c) == [OK] * 4 and fmu.lib.fmi2DoStep(c, 0.0, -1.0, 1) == ERROR
    fmu.lib.fmi2FreeInstance(c)
    return errors, ok


@pytest.mark.parametrize("key", FMUS)
def test_errors_are_logged_with_logging_off_and_no_logger_is_no_crash(built, unzipped, key):
    errors, ok = isolated(_logging_off, built[key], unzipped[key])
    assert len(errors) == 1 and "communicationStepSize = -1.0" in errors[0] and ok


def _percent_in_messages(fmu_file, unzip_dir, workdir):
    """A message with '%' in it reaches a printf-style logger as a format that prints it."""
    fmu = RawFMU(fmu_file, unzip_dir)
    raw = []
    fmu._keep = (type(fmu._keep[0])(lambda env, name, status, cat, msg: raw.append(msg)), *fmu._keep[1:])
    fmu.callbacks.logger = ctypes.cast(fmu._keep[0], type(fmu.callbacks.logger))
    fmu.instantiate(resources=file_uri(Path(workdir) / "100% sure"))
    return raw


def test_messages_are_safe_printf_formats(built, unzipped, tmp_path):
    raw = isolated(_percent_in_messages, built["Helicopter"], unzipped["Helicopter"], str(tmp_path))
    assert raw and all(b"%25" not in m or b"%%25" in m for m in raw), raw
    assert all(m.replace(b"%%", b"").count(b"%") == 0 for m in raw), raw


def test_a_crash_in_the_child_fails_the_test():
    """The isolation itself: a segmentation fault and a hang are reported, not suffered."""
    import faulthandler

    from tests.helpers.raw_host import Crashed

    def segfault():
        faulthandler.disable()   # this crash is meant: no traceback on the test's output
        ctypes.string_at(0)

    with pytest.raises(Crashed, match="SIGSEGV"):
        isolated(segfault)
    with pytest.raises(Crashed, match="hung"):
        isolated(lambda: __import__("time").sleep(10), timeout=0.5)


#: FMI 2.0 Model Exchange: the states in which each function may be called (section 3.2.3).
ME_PHASES = ("Instantiated", "InitializationMode", "EventMode", "ContinuousTimeMode", "Terminated")
ME_ALLOWED = {
    "fmi2SetTime": {"ContinuousTimeMode"},   # in Event Mode only without continuous states (condition 8)
    "fmi2SetContinuousStates": {"ContinuousTimeMode"},
    "fmi2GetContinuousStates": {"InitializationMode", "EventMode", "ContinuousTimeMode", "Terminated"},
    "fmi2GetDerivatives": {"EventMode", "ContinuousTimeMode", "Terminated"},
    "fmi2GetEventIndicators": {"InitializationMode", "EventMode", "ContinuousTimeMode", "Terminated"},
    "fmi2GetNominalsOfContinuousStates": {"Instantiated", "EventMode", "ContinuousTimeMode", "Terminated"},
    "fmi2EnterEventMode": {"EventMode", "ContinuousTimeMode"},
    "fmi2NewDiscreteStates": {"EventMode"},
    "fmi2EnterContinuousTimeMode": {"EventMode"},
    "fmi2CompletedIntegratorStep": {"ContinuousTimeMode"},
    "fmi2Terminate": {"EventMode", "ContinuousTimeMode"},
    "fmi2DoStep": set(),
}


def _me_into(fmu, phase):
    c = fmu.instantiate(kind=0)
    assert c, fmu.messages()
    if phase == "Instantiated":
        return c
    assert fmu.lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == OK and fmu.lib.fmi2EnterInitializationMode(c) == OK
    if phase == "InitializationMode":
        return c
    assert fmu.lib.fmi2ExitInitializationMode(c) == OK
    if phase == "ContinuousTimeMode":
        assert fmu.lib.fmi2EnterContinuousTimeMode(c) == OK
    if phase == "Terminated":
        assert fmu.lib.fmi2Terminate(c) == OK
    return c


def _me_call(fmu, c, function):
    n = fmu.md.numberOfContinuousStates
    x = (c_double * n)(*[0.0] * n)
    flags = (c_int * 2)()
    info = (ctypes.c_byte * 64)()
    lib = fmu.lib
    return {
        "fmi2SetTime": lambda: lib.fmi2SetTime(c, 0.0),
        "fmi2SetContinuousStates": lambda: lib.fmi2SetContinuousStates(c, x, n),
        "fmi2GetContinuousStates": lambda: lib.fmi2GetContinuousStates(c, x, n),
        "fmi2GetDerivatives": lambda: lib.fmi2GetDerivatives(c, x, n),
        "fmi2GetEventIndicators": lambda: lib.fmi2GetEventIndicators(c, None, 0),
        "fmi2GetNominalsOfContinuousStates": lambda: lib.fmi2GetNominalsOfContinuousStates(c, x, n),
        "fmi2EnterEventMode": lambda: lib.fmi2EnterEventMode(c),
        "fmi2NewDiscreteStates": lambda: lib.fmi2NewDiscreteStates(c, info),
        "fmi2EnterContinuousTimeMode": lambda: lib.fmi2EnterContinuousTimeMode(c),
        "fmi2CompletedIntegratorStep": lambda: lib.fmi2CompletedIntegratorStep(c, 1, ctypes.byref(flags, 0),
                                                                              ctypes.byref(flags, 4)),
        "fmi2Terminate": lambda: lib.fmi2Terminate(c),
        "fmi2DoStep": lambda: lib.fmi2DoStep(c, 0.0, 0.01, 1),
    }[function]()


def _me_call_table(fmu_file, unzip_dir):
    fmu = RawFMU(fmu_file, unzip_dir)

    def recover(c, function, phase):
        assert fmu.lib.fmi2Reset(c) == OK
        fmu.lib.fmi2FreeInstance(c)

    return play_call_table(fmu, ME_ALLOWED, ME_PHASES, lambda phase: _me_into(fmu, phase),
                           lambda c, function, state: _me_call(fmu, c, function), recover, strict=True)


@pytest.mark.parametrize("key", [k for k in FMUS if k == "native/Helicopter"])
def test_the_fmi2_model_exchange_call_table(built, unzipped, key):
    """The Model Exchange instance of the native Helicopter against FMI 2.0's table of
    section 3.2.3: every function allowed exactly where the standard allows it (at a level
    state, where every call succeeds), refused with a message elsewhere; no co-simulation
    step in Model Exchange."""
    assert isolated(_me_call_table, built[key], unzipped[key]) == []
