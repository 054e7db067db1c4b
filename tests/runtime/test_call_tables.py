"""Every FMU of the project against the call tables of FMI 2.0 and 3.0, each written once and
parametrized by version: Co-Simulation for every FMU, Model Exchange for the Helicopters.
Every function in every phase, in a forked child (:func:`raw_host.isolated`); the answers
are checked against the standards' own tables (written out below, per version), not
against the runtime's masks."""
from __future__ import annotations

from ctypes import byref, c_bool, c_double, c_int, c_uint32

import pytest
from fmpy.fmi2 import fmi2EventInfo

from tests.helpers.phases import EVERY, EXPORTED, ME_KIND, STEP_FAILED, enter_initialization, initialized, into
from tests.helpers.raw_host import OK, TERMINATED, RawFMU, isolated, play_call_table

# -- the tables of the standards, per version -------------------------------------------

#: FMI 2.0 co-simulation: the states in which each function may be called (section 4.2.4).
PHASES2 = ("Instantiated", "InitializationMode", "StepComplete", "StepFailed", "Terminated")
#: FMI 3.0 Co-Simulation (STEP_FAILED3: after the Helicopter's refused step).
STEP_FAILED3 = STEP_FAILED[3]
PHASES3 = ("Instantiated", "InitializationMode", "StepMode", STEP_FAILED3, "Terminated")
ALLOWED = {
    2: {
        "fmi2SetDebugLogging": set(PHASES2),
        "fmi2SetupExperiment": {"Instantiated"},
        "fmi2EnterInitializationMode": {"Instantiated"},
        "fmi2ExitInitializationMode": {"InitializationMode"},
        "fmi2Terminate": {"StepComplete", "StepFailed"},
        "fmi2Reset": set(PHASES2),
        "fmi2GetReal": {"InitializationMode", "StepComplete", "StepFailed", "Terminated"},
        "fmi2SetReal": {"Instantiated", "InitializationMode", "StepComplete"},
        "fmi2GetFMUstate": set(PHASES2),
        "fmi2SetFMUstate": set(PHASES2),
        "fmi2DoStep": {"StepComplete"},
        "fmi2GetStatus": {"StepComplete", "StepFailed", "Terminated"},
        "fmi2GetRealStatus": {"StepComplete", "StepFailed", "Terminated"},
        "fmi2GetBooleanStatus": {"StepComplete", "StepFailed", "Terminated"},
    },
    3: {
        "fmi3SetDebugLogging": set(PHASES3),
        "fmi3EnterInitializationMode": {"Instantiated"},
        "fmi3ExitInitializationMode": {"InitializationMode"},
        "fmi3Terminate": {"StepMode", STEP_FAILED3},
        "fmi3Reset": set(PHASES3),
        "fmi3GetFloat64": set(PHASES3),
        "fmi3SetFloat64": {"Instantiated", "InitializationMode", "StepMode", STEP_FAILED3},
        "fmi3GetFMUState": set(PHASES3),
        "fmi3SetFMUState": set(PHASES3),
        "fmi3DoStep": {"StepMode"},
        "fmi3EnterEventMode": set(),       # hasEventMode = false
        "fmi3EnterStepMode": set(),
        "fmi3UpdateDiscreteStates": set(),
        "fmi3GetContinuousStateDerivatives": set(),   # Model Exchange only
    },
}
PHASES = {2: PHASES2, 3: PHASES3}
REFUSALS = {2: ("{function}: not allowed in state {phase}",),
            3: ("{function}: not allowed in state {phase}", "{function}: the instance is Co-Simulation")}

#: Model Exchange: the states in which each function may be called (FMI 2.0 section 3.2.3,
#: FMI 3.0 section 3.2).
ME_PHASES = ("Instantiated", "InitializationMode", "EventMode", "ContinuousTimeMode", "Terminated")
ME_ALLOWED = {
    2: {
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
    },
    3: {
        "fmi3SetTime": {"ContinuousTimeMode"},          # section 3.2.1
        "fmi3SetContinuousStates": {"ContinuousTimeMode"},
        "fmi3GetContinuousStates": {"InitializationMode", "EventMode", "ContinuousTimeMode", "Terminated"},
        "fmi3GetContinuousStateDerivatives": {"InitializationMode", "EventMode", "ContinuousTimeMode", "Terminated"},
        "fmi3GetEventIndicators": {"InitializationMode", "EventMode", "ContinuousTimeMode", "Terminated"},
        "fmi3GetNominalsOfContinuousStates": {"InitializationMode", "EventMode", "ContinuousTimeMode",
                                              "Terminated"},
        "fmi3EnterEventMode": {"ContinuousTimeMode"},   # (and Step Mode with eventModeUsed)
        "fmi3UpdateDiscreteStates": {"EventMode"},
        "fmi3EnterContinuousTimeMode": {"EventMode"},
        "fmi3CompletedIntegratorStep": {"ContinuousTimeMode"},
        "fmi3GetDirectionalDerivative": {"InitializationMode", "EventMode", "ContinuousTimeMode", "Terminated"},
        "fmi3GetAdjointDerivative": {"InitializationMode", "EventMode", "ContinuousTimeMode", "Terminated"},
        "fmi3Terminate": {"EventMode", "ContinuousTimeMode"},
        "fmi3DoStep": set(),
    },
}
ME = [(2, "native/Helicopter"), (3, "fmi3/Helicopter")]


def _call(fmu: RawFMU, c, function: str, state=None) -> int:
    """*function* (of either version) with valid arguments."""
    lib = fmu.lib
    vr = (c_uint32 * 1)(next(v.valueReference for v in fmu.md.modelVariables if v.causality in ("input", "output")))
    inputs = [v.name for v in fmu.md.modelVariables if v.causality == "input"]
    value, status, out = (c_double * 1)(1.0), c_int(), c_double()
    flags, x = [c_bool() for _ in range(5)], (c_double * 16)()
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
        "fmi3SetDebugLogging": lambda: lib.fmi3SetDebugLogging(c, True, 0, None),
        "fmi3EnterInitializationMode": lambda: lib.fmi3EnterInitializationMode(c, False, 0.0, 0.0, False, 0.0),
        "fmi3ExitInitializationMode": lambda: lib.fmi3ExitInitializationMode(c),
        "fmi3Terminate": lambda: lib.fmi3Terminate(c),
        "fmi3Reset": lambda: lib.fmi3Reset(c),
        "fmi3GetFloat64": lambda: lib.fmi3GetFloat64(c, vr, 1, x, 1),
        "fmi3SetFloat64": lambda: fmu.set(c, **{inputs[0]: 1.0}) if inputs else lib.fmi3SetFloat64(c, vr, 1, x, 1),
        "fmi3GetFMUState": lambda: fmu.get_state(c)[0],
        "fmi3SetFMUState": lambda: lib.fmi3SetFMUState(c, state),
        "fmi3DoStep": lambda: fmu.step(c, 0.0, 0.01)[0],
        "fmi3EnterEventMode": lambda: lib.fmi3EnterEventMode(c),
        "fmi3EnterStepMode": lambda: lib.fmi3EnterStepMode(c),
        "fmi3UpdateDiscreteStates": lambda: lib.fmi3UpdateDiscreteStates(c, *(byref(f) for f in flags), byref(out)),
        "fmi3GetContinuousStateDerivatives": lambda: lib.fmi3GetContinuousStateDerivatives(c, x, 13),
    }[function]()


def _call_table(fmu_file, unzip_dir):
    fmu = RawFMU(fmu_file, unzip_dir)
    v = fmu.version
    phases = PHASES[v] if fmu.name in ("Helicopter", "HelicopterNE") else \
        [p for p in PHASES[v] if p != STEP_FAILED[v]]   # only the Helicopter can discard a step

    def recover(c, function, phase):   # refused or not, the instance goes on: reset, initialize, step
        assert fmu.f("Reset")(c) == OK, (function, phase, fmu.messages())
        assert fmu.init(c) == initialized(fmu), (function, phase)
        stepped = fmu.step(c, 0.0, 0.01)
        assert (stepped == OK if v == 2 else stepped[:3] == (OK, False, False)), (function, phase)
        fmu.f("FreeInstance")(c)

    return play_call_table(fmu, ALLOWED[v], phases, lambda phase: into(fmu, phase),
                           lambda c, function, state: _call(fmu, c, function, state), recover, refusals=REFUSALS[v])


@pytest.mark.parametrize("version, key", EVERY + EXPORTED)
def test_the_call_table(built, unzipped, version, key):
    """Every function of the version's table in every phase: refused with an Error status
    and a message naming the function and the phase exactly where the standard (or the
    FMU's capabilities: no event mode in FMI 3.0 Co-Simulation) does not allow it."""
    assert isolated(_call_table, built[key], unzipped[key]) == []


def _me_into(fmu: RawFMU, phase: str):
    c = fmu.instantiate(kind=ME_KIND[fmu.version])
    assert c, fmu.messages()
    if phase == "Instantiated":
        return c
    assert enter_initialization(fmu, c) == OK
    if phase == "InitializationMode":
        return c
    assert fmu.f("ExitInitializationMode")(c) == OK
    if phase == "ContinuousTimeMode":
        assert fmu.f("EnterContinuousTimeMode")(c) == OK
    if phase == "Terminated":
        assert fmu.f("Terminate")(c) == OK
    return c


def _me_call(fmu: RawFMU, c, function: str) -> int:
    n = 13 if fmu.version == 3 else fmu.md.numberOfContinuousStates
    x = (c_double * n)(*[0.0] * n)
    two = (c_int(), c_int()) if fmu.version == 2 else (c_bool(), c_bool())
    flags, t = [c_bool() for _ in range(5)], c_double()
    lib = fmu.lib
    return {
        "fmi2SetTime": lambda: lib.fmi2SetTime(c, 0.0),
        "fmi2SetContinuousStates": lambda: lib.fmi2SetContinuousStates(c, x, n),
        "fmi2GetContinuousStates": lambda: lib.fmi2GetContinuousStates(c, x, n),
        "fmi2GetDerivatives": lambda: lib.fmi2GetDerivatives(c, x, n),
        "fmi2GetEventIndicators": lambda: lib.fmi2GetEventIndicators(c, None, 0),
        "fmi2GetNominalsOfContinuousStates": lambda: lib.fmi2GetNominalsOfContinuousStates(c, x, n),
        "fmi2EnterEventMode": lambda: lib.fmi2EnterEventMode(c),
        "fmi2NewDiscreteStates": lambda: lib.fmi2NewDiscreteStates(c, byref(fmi2EventInfo())),
        "fmi2EnterContinuousTimeMode": lambda: lib.fmi2EnterContinuousTimeMode(c),
        "fmi2CompletedIntegratorStep": lambda: lib.fmi2CompletedIntegratorStep(c, 1, *(byref(f) for f in two)),
        "fmi2Terminate": lambda: lib.fmi2Terminate(c),
        "fmi2DoStep": lambda: lib.fmi2DoStep(c, 0.0, 0.01, 1),
        "fmi3SetTime": lambda: lib.fmi3SetTime(c, 0.0),
        "fmi3SetContinuousStates": lambda: lib.fmi3SetContinuousStates(c, x, n),
        "fmi3GetContinuousStates": lambda: lib.fmi3GetContinuousStates(c, x, n),
        "fmi3GetContinuousStateDerivatives": lambda: lib.fmi3GetContinuousStateDerivatives(c, x, n),
        "fmi3GetEventIndicators": lambda: lib.fmi3GetEventIndicators(c, None, 0),
        "fmi3GetNominalsOfContinuousStates": lambda: lib.fmi3GetNominalsOfContinuousStates(c, x, n),
        "fmi3EnterEventMode": lambda: lib.fmi3EnterEventMode(c),
        "fmi3UpdateDiscreteStates": lambda: lib.fmi3UpdateDiscreteStates(c, *(byref(f) for f in flags), byref(t)),
        "fmi3EnterContinuousTimeMode": lambda: lib.fmi3EnterContinuousTimeMode(c),
        "fmi3CompletedIntegratorStep": lambda: lib.fmi3CompletedIntegratorStep(c, True, *(byref(f) for f in two)),
        "fmi3GetDirectionalDerivative": lambda: fmu.partials(c, ["der(u4)"], ["q4"], [1.0])[0],
        "fmi3GetAdjointDerivative": lambda: fmu.partials(c, ["der(u4)"], ["q4"], [1.0], adjoint=True)[0],
        "fmi3Terminate": lambda: lib.fmi3Terminate(c),
        "fmi3DoStep": lambda: fmu.step(c, 0.0, 0.01)[0],
    }[function]()


def _me_call_table(fmu_file, unzip_dir):
    fmu = RawFMU(fmu_file, unzip_dir)

    def recover(c, function, phase):
        assert fmu.f("Reset")(c) == OK
        fmu.f("FreeInstance")(c)

    return play_call_table(fmu, ME_ALLOWED[fmu.version], ME_PHASES, lambda phase: _me_into(fmu, phase),
                           lambda c, function, state: _me_call(fmu, c, function), recover, strict=True)


@pytest.mark.parametrize("version, key", ME)
def test_the_model_exchange_call_table(built, unzipped, version, key):
    """The Model Exchange instance of the Helicopter against the version's table: every
    function allowed exactly where the standard allows it (at a level state, where every
    call succeeds), refused with a message elsewhere; no co-simulation step in Model
    Exchange."""
    assert isolated(_me_call_table, built[key], unzipped[key]) == []

