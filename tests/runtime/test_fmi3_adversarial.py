"""The bad-input cases of tests/test_adversarial.py in their FMI 3.0 form, for the three
FMI 3.0 FMUs: the call tables of Co-Simulation and Model Exchange (FMI 3.0 sections 2.3,
3.2, 4.2), what is not provided, NULL and out-of-range arguments, instantiation, FMU states
(freed, foreign, garbage, another version's), communication points, a refused step and its
roll-back, logging. Each case runs in a forked child (raw_host.isolated): a crash fails the
test instead of killing the run."""
from __future__ import annotations

import ctypes
import math
import os
import struct
from ctypes import byref, c_bool, c_double, c_size_t, c_uint32

import pytest
from fmpy import extract

from helifmu.fmi.catalog import every_fmu, fmu_key
from tests.helpers.raw_host import ERROR, OK, WARNING, RawFMU, isolated, play_call_table
from tests.helpers.raw_host3 import RawFMU3

FMUS = [fmu_key(m, k) for m, k in every_fmu(3)]
STEP_FAILED = "StepMode after terminateSimulation"
#: FMI 3.0 Co-Simulation: the states in which each function may be called. The Helicopter's
#: refused step is StepMode to the standard (terminateSimulation = true asks the importer to
#: end); the FMU refuses a further fmi3DoStep there (the same step cannot succeed).
PHASES = ("Instantiated", "InitializationMode", "StepMode", STEP_FAILED, "Terminated")
EVERY = set(PHASES)
ALLOWED = {
    "fmi3SetDebugLogging": EVERY,
    "fmi3EnterInitializationMode": {"Instantiated"},
    "fmi3ExitInitializationMode": {"InitializationMode"},
    "fmi3Terminate": {"StepMode", STEP_FAILED},
    "fmi3Reset": EVERY,
    "fmi3GetFloat64": EVERY,
    "fmi3SetFloat64": {"Instantiated", "InitializationMode", "StepMode", STEP_FAILED},
    "fmi3GetFMUState": EVERY,
    "fmi3SetFMUState": EVERY,
    "fmi3DoStep": {"StepMode"},
    "fmi3EnterEventMode": set(),       # hasEventMode = false
    "fmi3EnterStepMode": set(),
    "fmi3UpdateDiscreteStates": set(),
    "fmi3GetContinuousStateDerivatives": set(),   # Model Exchange only
}


@pytest.fixture(scope="session")
def unzipped(built, tmp_path_factory):
    root = tmp_path_factory.mktemp("adversarial3")
    return {key: extract(str(built[key]), unzipdir=str(root / key.replace("/", "_"))) for key in FMUS}


def _into(fmu: RawFMU3, phase: str):
    """A new Co-Simulation instance in *phase*."""
    c = fmu.instantiate()
    assert c, fmu.messages()
    if phase == "Instantiated":
        return c
    if phase == "InitializationMode":
        assert fmu.lib.fmi3EnterInitializationMode(c, False, 0.0, 0.0, False, 0.0) == OK
        return c
    values = dict(q5=1.5707, u5=1.0) if phase == STEP_FAILED else {}
    assert fmu.init(c, **values) == [OK] * 3, fmu.messages()
    if phase == STEP_FAILED:
        assert fmu.step(c, 0.0, 0.01)[:3] == (WARNING, False, True), fmu.messages()
    if phase == "Terminated":
        assert fmu.lib.fmi3Terminate(c) == OK
    return c


def _call(fmu: RawFMU3, c, function: str, state=None) -> int:
    """*function* with valid arguments."""
    lib = fmu.lib
    vr = next(v.valueReference for v in fmu.md.modelVariables if v.causality in ("input", "output"))
    inputs = [v.name for v in fmu.md.modelVariables if v.causality == "input"]
    flags = (c_bool * 5)()
    x = (c_double * 16)()
    return {
        "fmi3SetDebugLogging": lambda: lib.fmi3SetDebugLogging(c, True, 0, None),
        "fmi3EnterInitializationMode": lambda: lib.fmi3EnterInitializationMode(c, False, 0.0, 0.0, False, 0.0),
        "fmi3ExitInitializationMode": lambda: lib.fmi3ExitInitializationMode(c),
        "fmi3Terminate": lambda: lib.fmi3Terminate(c),
        "fmi3Reset": lambda: lib.fmi3Reset(c),
        "fmi3GetFloat64": lambda: lib.fmi3GetFloat64(c, (c_uint32 * 1)(vr), 1, x, 1),
        "fmi3SetFloat64": lambda: fmu.set(c, **{inputs[0]: 1.0}) if inputs else
        lib.fmi3SetFloat64(c, (c_uint32 * 1)(vr), 1, x, 1),
        "fmi3GetFMUState": lambda: fmu.get_state(c)[0],
        "fmi3SetFMUState": lambda: lib.fmi3SetFMUState(c, state),
        "fmi3DoStep": lambda: fmu.step(c, 0.0, 0.01)[0],
        "fmi3EnterEventMode": lambda: lib.fmi3EnterEventMode(c),
        "fmi3EnterStepMode": lambda: lib.fmi3EnterStepMode(c),
        "fmi3UpdateDiscreteStates": lambda: lib.fmi3UpdateDiscreteStates(c, *(byref(flags, i) for i in range(5)),
                                                                         byref(x)),
        "fmi3GetContinuousStateDerivatives": lambda: lib.fmi3GetContinuousStateDerivatives(c, x, 13),
    }[function]()


def _call_table(fmu_file, unzip_dir):
    fmu = RawFMU3(fmu_file, unzip_dir)
    phases = PHASES if fmu.name == "Helicopter" else [p for p in PHASES if p != STEP_FAILED]

    def recover(c, function, phase):
        assert fmu.lib.fmi3Reset(c) == OK, (function, phase, fmu.messages())
        assert fmu.init(c) == [OK] * 3 and fmu.step(c, 0.0, 0.01)[:3] == (OK, False, False), (function, phase)
        fmu.lib.fmi3FreeInstance(c)

    return play_call_table(fmu, ALLOWED, phases, lambda phase: _into(fmu, phase),
                           lambda c, function, state: _call(fmu, c, function, state), recover,
                           refusals=("{function}: not allowed in state {phase}", "{function}: the instance is "
                                                                                  "Co-Simulation"))


@pytest.mark.parametrize("key", FMUS)
def test_the_fmi3_call_table(built, unzipped, key):
    """Every function of the table in every state: refused with fmi3Error and a message
    naming the function and the state exactly where FMI 3.0 (or the FMU's capabilities: no
    event mode in Co-Simulation) does not allow it."""
    assert isolated(_call_table, built[key], unzipped[key]) == []


#: FMI 3.0 Model Exchange (section 3.2): the states in which each function may be called.
ME_PHASES = ("Instantiated", "InitializationMode", "EventMode", "ContinuousTimeMode", "Terminated")
ME_ALLOWED = {
    "fmi3SetTime": {"ContinuousTimeMode"},          # section 3.2.1
    "fmi3SetContinuousStates": {"ContinuousTimeMode"},
    "fmi3GetContinuousStates": {"InitializationMode", "EventMode", "ContinuousTimeMode", "Terminated"},
    "fmi3GetContinuousStateDerivatives": {"InitializationMode", "EventMode", "ContinuousTimeMode", "Terminated"},
    "fmi3GetEventIndicators": {"InitializationMode", "EventMode", "ContinuousTimeMode", "Terminated"},
    "fmi3GetNominalsOfContinuousStates": {"InitializationMode", "EventMode", "ContinuousTimeMode", "Terminated"},
    "fmi3EnterEventMode": {"ContinuousTimeMode"},   # (and Step Mode with eventModeUsed)
    "fmi3UpdateDiscreteStates": {"EventMode"},
    "fmi3EnterContinuousTimeMode": {"EventMode"},
    "fmi3CompletedIntegratorStep": {"ContinuousTimeMode"},
    "fmi3GetDirectionalDerivative": {"InitializationMode", "EventMode", "ContinuousTimeMode", "Terminated"},
    "fmi3GetAdjointDerivative": {"InitializationMode", "EventMode", "ContinuousTimeMode", "Terminated"},
    "fmi3Terminate": {"EventMode", "ContinuousTimeMode"},
    "fmi3DoStep": set(),
}


def _me_into(fmu, phase):
    c = fmu.instantiate(kind="me")
    assert c, fmu.messages()
    if phase == "Instantiated":
        return c
    assert fmu.lib.fmi3EnterInitializationMode(c, False, 0.0, 0.0, False, 0.0) == OK
    if phase == "InitializationMode":
        return c
    assert fmu.lib.fmi3ExitInitializationMode(c) == OK
    if phase == "ContinuousTimeMode":
        assert fmu.lib.fmi3EnterContinuousTimeMode(c) == OK
    if phase == "Terminated":
        assert fmu.lib.fmi3Terminate(c) == OK
    return c


def _me_call(fmu, c, function):
    n = 13
    x = (c_double * n)()
    flags = (c_bool * 6)()
    lib = fmu.lib
    return {
        "fmi3SetTime": lambda: lib.fmi3SetTime(c, 0.0),
        "fmi3SetContinuousStates": lambda: lib.fmi3SetContinuousStates(c, x, n),
        "fmi3GetContinuousStates": lambda: lib.fmi3GetContinuousStates(c, x, n),
        "fmi3GetContinuousStateDerivatives": lambda: lib.fmi3GetContinuousStateDerivatives(c, x, n),
        "fmi3GetEventIndicators": lambda: lib.fmi3GetEventIndicators(c, None, 0),
        "fmi3GetNominalsOfContinuousStates": lambda: lib.fmi3GetNominalsOfContinuousStates(c, x, n),
        "fmi3EnterEventMode": lambda: lib.fmi3EnterEventMode(c),
        "fmi3UpdateDiscreteStates": lambda: lib.fmi3UpdateDiscreteStates(c, *(byref(flags, i) for i in range(5)),
                                                                         byref(x)),
        "fmi3EnterContinuousTimeMode": lambda: lib.fmi3EnterContinuousTimeMode(c),
        "fmi3CompletedIntegratorStep": lambda: lib.fmi3CompletedIntegratorStep(c, True, byref(flags, 0),
                                                                               byref(flags, 1)),
        "fmi3GetDirectionalDerivative": lambda: fmu.partials(c, ["der(u4)"], ["q4"], [1.0])[0],
        "fmi3GetAdjointDerivative": lambda: fmu.partials(c, ["der(u4)"], ["q4"], [1.0], adjoint=True)[0],
        "fmi3Terminate": lambda: lib.fmi3Terminate(c),
        "fmi3DoStep": lambda: fmu.step(c, 0.0, 0.01)[0],
    }[function]()


def _me_call_table(fmu_file, unzip_dir):
    fmu = RawFMU3(fmu_file, unzip_dir)

    def recover(c, function, phase):
        assert fmu.lib.fmi3Reset(c) == OK
        fmu.lib.fmi3FreeInstance(c)

    return play_call_table(fmu, ME_ALLOWED, ME_PHASES, lambda phase: _me_into(fmu, phase),
                           lambda c, function, state: _me_call(fmu, c, function), recover, strict=True)


def test_the_fmi3_model_exchange_call_table(built, unzipped):
    """The Helicopter's Model Exchange instance: every function allowed exactly where FMI
    3.0 allows it (at a level state, where every call succeeds), refused elsewhere."""
    assert isolated(_me_call_table, built["fmi3/Helicopter"], unzipped["fmi3/Helicopter"]) == []


def _not_provided(fmu_file, unzip_dir):
    fmu = RawFMU3(fmu_file, unzip_dir)
    c = _into(fmu, "StepMode")
    lib, n = fmu.lib, c_size_t()
    vr, out = (c_uint32 * 1)(0), (c_double * 2)()
    out_list = []
    calls = [lambda: lib.fmi3EnterConfigurationMode(c), lambda: lib.fmi3EvaluateDiscreteStates(c),
             lambda: lib.fmi3GetOutputDerivatives(c, vr, 1, (ctypes.c_int32 * 1)(1), out, 1),
             lambda: lib.fmi3ActivateModelPartition(c, 0, 0.0),
             lambda: lib.fmi3GetInt32(c, vr, 1, (ctypes.c_int32 * 1)(), 1),
             lambda: lib.fmi3SetBoolean(c, vr, 1, (c_bool * 1)(), 1),
             lambda: lib.fmi3GetClock(c, vr, 1, (c_bool * 1)()),
             lambda: fmu.partials(c, [fmu.md.modelVariables[0].name], [fmu.md.modelVariables[0].name], [1.0])[0],
             lambda: lib.fmi3GetFloat64(c, vr, 1, out, 2),             # nValues for a scalar
             lambda: lib.fmi3SetFloat64(c, vr, 1, out, 0)]
    for call in calls:
        fmu.log.clear()
        out_list.append((call(), bool(fmu.messages())))
    # NULL instead of the instance, and NULL arrays and flags: fmi3Error, nothing read
    flags = (c_bool * 3)()
    out_list.append((lib.fmi3DoStep(None, 0.0, 0.01, True, byref(flags, 0), byref(flags, 1), byref(flags, 2),
                                    byref(c_double())), True))
    out_list.append((lib.fmi3DoStep(c, 0.0, 0.01, True, None, byref(flags, 1), byref(flags, 2), byref(c_double())),
                     "must not be NULL" in fmu.messages()))
    out_list.append((lib.fmi3GetFloat64(c, None, 3, None, 3), "must not be NULL" in fmu.messages()))
    out_list.append((lib.fmi3SetFloat64(c, None, 1, None, 1), "must not be NULL" in fmu.messages()))
    out_list.append((lib.fmi3GetNumberOfContinuousStates(c, None), "must not be NULL" in fmu.messages()))
    lib.fmi3FreeInstance(None)
    counts = lib.fmi3GetNumberOfContinuousStates(c, byref(n)), n.value
    lib.fmi3FreeInstance(c)
    return out_list, counts


@pytest.mark.parametrize("key", FMUS)
def test_what_is_not_provided_and_null_arguments_are_errors(built, unzipped, key):
    got, counts = isolated(_not_provided, built[key], unzipped[key])
    assert got == [(ERROR, True)] * 15
    assert counts == (OK, 13 if key == "fmi3/Helicopter" else 0)


def _value_references(fmu_file, unzip_dir):
    fmu = RawFMU3(fmu_file, unzip_dir)
    c = _into(fmu, "StepMode")
    n = len(fmu.md.modelVariables)          # the table and time: time's is n - 1
    out = (c_double * 2)(7.0, 7.0)
    got = []
    for vr in (n, 2 ** 32 - 1, 2 ** 31):
        got.append(fmu.lib.fmi3GetFloat64(c, (c_uint32 * 2)(0, vr), 2, out, 2))
        got.append(fmu.lib.fmi3SetFloat64(c, (c_uint32 * 1)(vr), 1, (c_double * 1)(1.0), 1))
    got.append(list(out) == [7.0, 7.0])  # nothing was written before the refusal
    got.append(all(str(vr) in fmu.messages() for vr in (n, 2 ** 32 - 1)))
    got.append(fmu.lib.fmi3SetFloat64(c, (c_uint32 * 1)(n - 1), 1, (c_double * 1)(5.0), 1))   # time
    got.append("time is the independent variable" in fmu.messages())
    assert fmu.step(c, 0.0, 0.25)[0] == OK
    got.append(fmu.get(c, "time"))
    fmu.lib.fmi3FreeInstance(c)
    return got


@pytest.mark.parametrize("key", FMUS)
def test_value_references_out_of_range_and_time_are_refused(built, unzipped, key):
    assert isolated(_value_references, built[key], unzipped[key]) == [ERROR] * 6 + [True, True, ERROR, True,
                                                                                  (OK, [0.25])]


def _instantiate_cases(fmu_file, unzip_dir, workdir):
    fmu = RawFMU3(fmu_file, unzip_dir)
    results = {}

    def attempt(label, kind="cs", **kw):
        fmu.log.clear()
        c = fmu.instantiate(kind, **kw)
        ok = bool(c) and fmu.init(c) == [OK] * 3
        if c and kind == "cs":
            ok = ok and fmu.step(c, 0.0, 0.01)[0] == OK
        if c:
            fmu.lib.fmi3FreeInstance(c)
        results[label] = (ok, bool(c), fmu.messages())

    attempt("resources")
    attempt("NULL resources", resources=None)
    attempt("odd resources", resources=str(workdir) + "/Jürgen #1 %41 x/")
    attempt("wrong token", token="{not-the-token}")
    attempt("NULL token", token=None)
    attempt("model exchange", kind="me")
    attempt("NULL logger", logger=None)
    fmu.log.clear()
    c = fmu.lib.fmi3InstantiateScheduledExecution(b"se", fmu.md.guid.encode(), None, False, True, None, fmu.logger,
                                                  None, None, None)
    results["scheduled execution"] = (False, bool(c), fmu.messages())
    return results


@pytest.mark.parametrize("key", FMUS)
def test_instantiate_with_any_resources_token_or_interface(built, unzipped, key, tmp_path):
    """The native FMUs read nothing from their resources: any path works; a wrong or NULL
    token, Model Exchange of a Co-Simulation-only FMU and Scheduled Execution are refused
    with a message; no logger is no crash."""
    r = isolated(_instantiate_cases, built[key], unzipped[key], str(tmp_path))
    for label in ("resources", "NULL resources", "odd resources", "NULL logger"):
        assert r[label][0], (label, r[label])
    assert r["wrong token"] == (False, False, r["wrong token"][2]) and \
        "instantiationToken = {not-the-token} is not the instantiation token of this FMU" in r["wrong token"][2]
    assert not r["NULL token"][1] and "instantiationToken = NULL" in r["NULL token"][2]
    if key == "fmi3/Helicopter":
        assert r["model exchange"][:2] == (True, True)
    else:
        assert not r["model exchange"][1] and "Co-Simulation FMU only" in r["model exchange"][2]
    assert not r["scheduled execution"][1] and "does not provide Scheduled Execution" in r["scheduled execution"][2]


def _states(fmu_file, unzip_dir, other_file, other_dir, fmi2_file, fmi2_dir):
    fmu, other, fmi2 = RawFMU3(fmu_file, unzip_dir), RawFMU3(other_file, other_dir), RawFMU(fmi2_file, fmi2_dir)
    c, d = _into(fmu, "StepMode"), _into(other, "StepMode")
    results = {}
    status, s = fmu.get_state(c)
    results["get"] = status == OK and s is not None
    status, same = fmu.get_state(c, s)
    results["reuse"] = status == OK and same == s
    status, blob = fmu.serialize(c, s)
    results["serialize"] = status == OK and len(blob) > 0
    status, after = fmu.free_state(c, s)
    results["free sets NULL"] = status == OK and after is None
    results["free twice"] = fmu.free_state(c, s)[0] == ERROR
    results["set freed"] = fmu.lib.fmi3SetFMUState(c, s) == ERROR
    results["set NULL"] = fmu.lib.fmi3SetFMUState(c, None) == ERROR
    results["set garbage"] = fmu.lib.fmi3SetFMUState(c, 0xDEADBEEF) == ERROR
    results["get into garbage"] = fmu.get_state(c, 0xDEADBEEF)[0] == ERROR
    _, foreign = other.get_state(d)
    results["set another FMU's state"] = fmu.lib.fmi3SetFMUState(c, foreign) == ERROR
    _, foreign_blob = other.serialize(d, foreign)
    results["deserialize another FMU's bytes"] = (fmu.deserialize(c, foreign_blob)[0] == ERROR
                                                  and "not of this FMU" in fmu.messages())
    e = fmi2.instantiate()   # the FMI 2.0 twin's state: the same model, another FMU
    assert fmi2.init(e) == [OK] * 4
    _, fmi2_state = fmi2.get_state(e)
    _, fmi2_blob = fmi2.serialize(e, fmi2_state)
    results["deserialize the FMI 2.0 twin's bytes"] = fmu.deserialize(c, fmi2_blob)[0] == ERROR
    bad = {"empty": b"", "short": blob[:10], "truncated": blob[:-8], "longer": blob + b"\0" * 8,
           "random": os.urandom(len(blob)), "zeros": bytes(len(blob))}
    nan = bytearray(blob)
    struct.pack_into("d", nan, 160, math.nan)   # the first value, after the 160-byte header
    bad["nan value"] = bytes(nan)
    for label, data in bad.items():
        results[f"deserialize {label}"] = fmu.deserialize(c, data)[0] == ERROR
    status, s = fmu.deserialize(c, blob)
    results["deserialize good"] = status == OK and fmu.lib.fmi3SetFMUState(c, s) == OK
    results["still steps"] = fmu.step(c, 0.0, 0.01)[0] == OK
    for f, inst in ((fmu, c), (other, d), (fmi2, e)):
        (f.lib.fmi3FreeInstance if f is not fmi2 else f.lib.fmi2FreeInstance)(inst)
    return results


@pytest.mark.parametrize("key", FMUS)
def test_fmu_states_bad_foreign_and_freed(built, unzipped, key):
    other = "fmi3/Controller" if key != "fmi3/Controller" else "fmi3/References"
    model = key.split("/")[1]
    twin = extract(str(built[f"native/{model}"]))
    results = isolated(_states, built[key], unzipped[key], built[other], unzipped[other], built[f"native/{model}"],
                       twin)
    assert all(results.values()), {k: v for k, v in results.items() if not v}


def _time_and_order(fmu_file, unzip_dir):
    fmu = RawFMU3(fmu_file, unzip_dir)
    results = {}
    c = fmu.instantiate()
    assert fmu.init(c, start=1e8) == [OK] * 3
    results["step at 1e8"] = fmu.step(c, 1e8, 0.01) == (OK, False, False, False, 1e8 + 0.01)
    results["gap of 0.05 s at 1e8"] = fmu.step(c, 1e8 + 0.06, 0.01)[0] == ERROR
    results["back in time"] = fmu.step(c, 1e8 - 1.0, 0.01)[0] == ERROR
    results["message"] = "is not the FMU's time" in fmu.messages() and "fmi3SetFMUState" in fmu.messages()
    results["zero step"] = fmu.step(c, 1e8 + 0.01, 0.0)[0] == ERROR
    results["nan step"] = fmu.step(c, 1e8 + 0.01, math.nan)[0] == ERROR
    results["rounding of a host's sum"] = fmu.step(c, 1e8 + 0.01 + 1e-8, 0.01)[0] == OK
    results["enter initialization mid-run"] = fmu.lib.fmi3EnterInitializationMode(c, False, 0.0, 0.0, False,
                                                                                  0.0) == ERROR
    results["exit initialization twice"] = fmu.lib.fmi3ExitInitializationMode(c) == ERROR
    results["terminate"] = fmu.lib.fmi3Terminate(c) == OK
    results["terminate twice"] = fmu.lib.fmi3Terminate(c) == ERROR
    results["step after terminate"] = fmu.step(c, 1e8 + 0.02, 0.01)[0] == ERROR
    results["reset"] = fmu.lib.fmi3Reset(c) == OK and fmu.init(c) == [OK] * 3
    results["bad experiment"] = (fmu.lib.fmi3Reset(c) == OK and
                                 fmu.lib.fmi3EnterInitializationMode(c, True, -1.0, 0.0, False, 0.0) == ERROR and
                                 fmu.lib.fmi3EnterInitializationMode(c, False, 0.0, 1.0, True, 0.5) == ERROR and
                                 fmu.lib.fmi3EnterInitializationMode(c, False, 0.0, math.inf, False, 0.0) == ERROR)
    results["exit without enter"] = fmu.lib.fmi3ExitInitializationMode(c) == ERROR
    fmu.lib.fmi3FreeInstance(c)
    return results


@pytest.mark.parametrize("key", FMUS)
def test_call_order_and_communication_points(built, unzipped, key):
    results = isolated(_time_and_order, built[key], unzipped[key])
    assert all(results.values()), {k: v for k, v in results.items() if not v}


def _refused_step(fmu_file, unzip_dir, early_return):
    fmu = RawFMU3(fmu_file, unzip_dir)
    c = fmu.instantiate(early_return=early_return)
    assert fmu.init(c, q5=1.5, u5=1.0, omega_MR=0.0) == [OK] * 3
    results, t, saved = {}, 0.0, None
    for _ in range(100):
        saved = fmu.get_state(c, saved)[1]
        got = fmu.step(c, t, 0.01)
        if got[0] != OK:
            break
        t += 0.01
    results["warning, terminateSimulation"] = got[:3] == (WARNING, False, True) and "singularity" in fmu.messages()
    results["earlyReturn as allowed"] = got[3] == early_return
    results["lastSuccessfulTime"] = got[4] == pytest.approx(t) and fmu.get(c, "time") == (OK, [pytest.approx(t)])
    results["outputs finite"] = all(map(math.isfinite, fmu.get(c, "q5", "u5", "q1")[1]))
    results["inputs can be set"] = fmu.set(c, f_MR3=1.0) == OK
    results["no step after it"] = fmu.step(c, t, 0.001)[0] == ERROR
    results["rollback"] = fmu.lib.fmi3SetFMUState(c, saved) == OK
    results["smaller step"] = fmu.step(c, t, 0.0005)[:3] == (OK, False, False)
    results["terminate"] = fmu.lib.fmi3Terminate(c) == OK
    fmu.lib.fmi3FreeInstance(c)
    return results


@pytest.mark.parametrize("early_return", [False, True])
def test_a_refused_step_ends_the_run_cleanly_and_can_be_rolled_back(built, unzipped, early_return):
    results = isolated(_refused_step, built["fmi3/Helicopter"], unzipped["fmi3/Helicopter"], early_return)
    assert all(results.values()), {k: v for k, v in results.items() if not v}


def test_fmpy_simulate_ends_at_the_refused_step(built):
    """fmpy's FMI 3.0 loop stops at terminateSimulation: a result up to the last good time,
    no exception."""
    from fmpy import simulate_fmu
    r = simulate_fmu(built["fmi3/Helicopter"], stop_time=2.0, output_interval=0.01,
                     start_values={"q5": 1.5, "u5": 1.0, "omega_MR": 0.0})
    assert 0.0 < r["time"][-1] < 0.2 and all(abs(r["q5"]) < math.pi / 2)


def _logging_off(fmu_file, unzip_dir):
    fmu = RawFMU3(fmu_file, unzip_dir)
    c = fmu.instantiate(logging=False)
    fmu.init(c)
    fmu.step(c, 0.0, -1.0)          # refused, and not logged: logging off is no logMessage call (2.3.1)
    errors = [m for s, m in fmu.log if s == ERROR]
    fmu.lib.fmi3FreeInstance(c)
    c = fmu.instantiate(logger=None)             # no logger at all: still no crash
    ok = bool(c) and fmu.init(c) == [OK] * 3 and fmu.step(c, 0.0, -1.0)[0] == ERROR
    fmu.lib.fmi3FreeInstance(c)
    return errors, ok


@pytest.mark.parametrize("key", FMUS)
def test_nothing_is_logged_with_logging_off_and_no_logger_is_no_crash(built, unzipped, key):
    errors, ok = isolated(_logging_off, built[key], unzipped[key])
    assert errors == [] and ok


def _partials(fmu_file, unzip_dir):
    """The Jacobian of the state derivatives by states and inputs, column by column
    (directional), row by row (adjoint) and by central differences of
    fmi3GetContinuousStateDerivatives; a Co-Simulation instance's refusal."""
    fmu = RawFMU3(fmu_file, unzip_dir)
    c = fmu.instantiate(kind="me")
    assert fmu.init(c, q4=0.2, q5=-0.3, u4=0.5, u5=-0.4, u6=0.7, f_MR3=80.0, t_MR1=0.1) == [OK] * 3
    derivatives = [d.variable.name for d in fmu.md.derivatives]
    knowns = [d.variable.derivative.name for d in fmu.md.derivatives] + \
        [v.name for v in fmu.md.modelVariables if v.causality == "input"]
    by_column = [fmu.partials(c, derivatives, [k], [1.0])[1] for k in knowns]
    by_row = [fmu.partials(c, [d], knowns, [1.0], adjoint=True)[1] for d in derivatives]
    mixed = fmu.partials(c, derivatives, knowns, [0.5] * len(knowns))
    assert fmu.lib.fmi3EnterContinuousTimeMode(c) == OK
    n = len(derivatives)
    x0 = (c_double * n)()
    assert fmu.lib.fmi3GetContinuousStates(c, x0, n) == OK
    z0 = list(x0) + fmu.get(c, *knowns[n:])[1]

    def dx(z):
        assert fmu.lib.fmi3SetContinuousStates(c, (c_double * n)(*z[:n]), n) == OK
        assert fmu.set(c, **dict(zip(knowns[n:], z[n:]))) == OK
        out = (c_double * n)()
        assert fmu.lib.fmi3GetContinuousStateDerivatives(c, out, n) == OK
        return list(out)

    differences = []
    for j in range(len(knowns)):
        h = 1e-5 * max(1.0, abs(z0[j]))
        up, down = list(z0), list(z0)
        up[j] += h
        down[j] -= h
        differences.append([(a - b) / (2 * h) for a, b in zip(dx(up), dx(down))])
    wrong_sizes = fmu.lib.fmi3GetDirectionalDerivative(c, (c_uint32 * 1)(fmu.vr["der(u4)"]), 1,
                                                       (c_uint32 * 1)(fmu.vr["q4"]), 1, (c_double * 1)(1.0), 2,
                                                       (c_double * 1)(), 1)
    fmu.lib.fmi3FreeInstance(c)
    cs = _into(fmu, "StepMode")
    refused = fmu.partials(cs, ["u4"], ["q4"], [1.0])[0]
    fmu.lib.fmi3FreeInstance(cs)
    return by_column, by_row, mixed, differences, wrong_sizes, refused


def test_directional_and_adjoint_derivatives_are_the_jacobian(built, unzipped):
    import numpy as np
    by_column, by_row, (status, mixed), differences, wrong_sizes, refused = isolated(
        _partials, built["fmi3/Helicopter"], unzipped["fmi3/Helicopter"])
    J = np.array(by_column).T
    fd = np.array(differences).T
    np.testing.assert_allclose(J, fd, rtol=1e-7, atol=1e-7 * np.abs(fd).max())
    np.testing.assert_allclose(np.array(by_row), J, rtol=1e-15, atol=0)
    np.testing.assert_allclose(mixed, J @ np.full(J.shape[1], 0.5), rtol=1e-14, atol=1e-14)
    assert status == OK and np.count_nonzero(J) > 20 and wrong_sizes == refused == ERROR
