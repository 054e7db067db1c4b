"""Either version's instance brought into a phase of its Co-Simulation state machine, for
the adversarial suites: the FMUs by version, the phase a good instance steps in, the one
after a refused step and what that step returns."""
from __future__ import annotations

from helifmu.models import every_fmu, fmu_key
from tests.helpers.raw_host import DISCARD, OK, WARNING, RawFMU

FMUS = {v: [fmu_key(m, kind) for m, kind in every_fmu(v)] for v in (2, 3)}
EVERY = [(v, key) for v in (2, 3) for key in FMUS[v]]
HELICOPTERS = [k for k in FMUS[2] if k.endswith(("Helicopter", "HelicopterNE"))]
#: An exported pythonfmu slave (helifmu-export), which the generic adversarial cases play too.
EXPORTED = [(2, "export/Oscillator")]

#: The FMI 3.0 Helicopter's refused step is StepMode to the standard (terminateSimulation =
#: true asks the importer to end); the FMU refuses a further fmi3DoStep there (the same step
#: cannot succeed).
STEP_FAILED3 = "StepMode after terminateSimulation"
#: Where a step was refused, and the phase a good instance steps in.
STEP_FAILED = {2: "StepFailed", 3: STEP_FAILED3}
STEPPING = {2: "StepComplete", 3: "StepMode"}
#: What a refused step returns: FMI 2.0 fmi2Discard; FMI 3.0 fmi3Warning, eventHandlingNeeded
#: false, terminateSimulation true.
REFUSED_STEP = {2: DISCARD, 3: (WARNING, False, True)}
#: Start values whose first step of 0.01 s is refused: the plants' (the pitch at the
#: singularity), the exported oscillator's (tests/export/slaves/oscillator.py: |x| > x_max).
REFUSING = (dict(q5=1.5707, u5=1.0), dict(x_max=0.5))
#: The interface argument of :meth:`RawFMU.instantiate` for Model Exchange.
ME_KIND = {2: 0, 3: "me"}


def enter_initialization(fmu: RawFMU, c) -> int:
    """The experiment (FMI 2.0) and Initialization Mode: the first status that is not OK."""
    if fmu.version == 2:
        return fmu.lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) or fmu.lib.fmi2EnterInitializationMode(c)
    return fmu.lib.fmi3EnterInitializationMode(c, False, 0.0, 0.0, False, 0.0)


def initialized(fmu: RawFMU) -> list:
    """What :meth:`RawFMU.init` returns when every call succeeds."""
    return [OK] * (4 if fmu.version == 2 else 3)


def into(fmu: RawFMU, phase: str):
    """A new Co-Simulation instance in *phase*."""
    c = fmu.instantiate()
    assert c, fmu.messages()
    if phase == "Instantiated":
        return c
    if phase == "InitializationMode":
        assert enter_initialization(fmu, c) == OK
        return c
    failed = phase == STEP_FAILED[fmu.version]
    values = next(v for v in REFUSING if set(v) <= set(fmu.vr)) if failed else {}
    assert fmu.init(c, **values) == initialized(fmu), fmu.messages()
    if failed:
        got = fmu.step(c, 0.0, 0.01)
        assert (got if fmu.version == 2 else got[:3]) == REFUSED_STEP[fmu.version], fmu.messages()
    if phase == "Terminated":
        assert fmu.f("Terminate")(c) == OK
    return c

