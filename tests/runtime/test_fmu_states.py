"""FMU states and the refused step, FMI 2.0 and 3.0 written once: states freed, reused,
foreign, garbage, serialized by another FMU or version; a step refused at the singularity
(2.0 fmi2Discard, 3.0 terminateSimulation) and the roll-back of a master. Each case in a
forked child (:func:`raw_host.isolated`)."""
from __future__ import annotations

import math
import os
import struct

import pytest
from fmpy import extract

from tests.helpers.phases import EVERY, EXPORTED, HELICOPTERS, REFUSED_STEP, STEPPING, initialized, into
from tests.helpers.raw_host import DISCARD, ERROR, OK, RawFMU, isolated


def _bad_phase(fmu, c, blob):
    """Every int32 that holds the phase 4 (StepComplete) set to 7: refused."""
    refused = []
    for offset in range(0, len(blob) - 3, 4):
        if struct.unpack_from("<i", blob, offset)[0] == 4:
            data = bytearray(blob)
            struct.pack_into("<i", data, offset, 7)
            refused.append(fmu.deserialize(c, bytes(data))[0] == ERROR)
    return bool(refused) and any(refused)


def _states(fmu_file, unzip_dir, other_file, other_dir, twin_file=None, twin_dir=None):
    fmu, other = RawFMU(fmu_file, unzip_dir), RawFMU(other_file, other_dir)
    stepping = STEPPING[fmu.version]
    c, d = into(fmu, stepping), into(other, stepping)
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
    set_state = fmu.f("SetFMUState" if fmu.version == 3 else "SetFMUstate")
    results["set freed"] = set_state(c, s) == ERROR
    results["set NULL"] = set_state(c, None) == ERROR
    results["set garbage"] = set_state(c, 0xDEADBEEF) == ERROR
    results["get into garbage"] = fmu.get_state(c, 0xDEADBEEF)[0] == ERROR
    _, foreign = other.get_state(d)
    results["set another FMU's state"] = set_state(c, foreign) == ERROR
    _, foreign_blob = other.serialize(d, foreign)
    results["deserialize another FMU's bytes"] = (fmu.deserialize(c, foreign_blob)[0] == ERROR and "not of this FMU"
                                                  in (fmu.last() if fmu.version == 2 else fmu.messages()))
    if twin_file:   # FMI 3.0: the FMI 2.0 twin's state, the same model, another FMU
        twin = RawFMU(twin_file, twin_dir)
        e = twin.instantiate()
        assert twin.init(e) == [OK] * 4
        _, twin_state = twin.get_state(e)
        _, twin_blob = twin.serialize(e, twin_state)
        results["deserialize the FMI 2.0 twin's bytes"] = fmu.deserialize(c, twin_blob)[0] == ERROR
        twin.lib.fmi2FreeInstance(e)
    bad = {"empty": b"", "short": blob[:10], "truncated": blob[:-8], "longer": blob + b"\0" * 8,
           "random": os.urandom(len(blob)), "zeros": bytes(len(blob))}
    # the right header with values that cannot be: NaN (the first value, after the 160
    # bytes of the header of runtime/states.h)
    nan = bytearray(blob)
    struct.pack_into("d", nan, 160, math.nan)
    bad["nan value"] = bytes(nan)
    for label, data in bad.items():
        results[f"deserialize {label}"] = fmu.deserialize(c, data)[0] == ERROR
    if fmu.version == 2:   # an impossible phase
        results["phase"] = _bad_phase(fmu, c, blob)
    # after all that the instance and the interpreter work: restore a good state, step on
    status, s = fmu.deserialize(c, blob)
    results["deserialize good"] = status == OK and set_state(c, s) == OK
    results["still steps"] = fmu.do_step(c, 0.0, 0.01) == OK
    if fmu.version == 2:
        e = fmu.instantiate("another")
        results["still instantiates"] = bool(e) and fmu.init(e) == [OK] * 4
        fmu.lib.fmi2FreeInstance(e)
    fmu.f("FreeInstance")(c)
    other.f("FreeInstance")(d)
    return results


#: Another FMU of the same version whose states must be refused: (for any FMU, for that one).
OTHER = {2: ("native/Controller", "Controller"), 3: ("fmi3/Controller", "fmi3/References")}


@pytest.mark.parametrize("version, key", EVERY + EXPORTED)
def test_fmu_states_bad_foreign_and_freed(built, unzipped, version, key):
    """FMU states as the standards say (freed sets NULL, a given state is reused) and every
    bad one refused with an Error: freed, NULL, garbage, another FMU's (in memory and
    serialized; FMI 3.0: the FMI 2.0 twin's), bytes that are not a state, a state with
    values that cannot be; the instance (and the embedded interpreter) work afterwards."""
    other = OTHER[version][key == OTHER[version][0]]
    twin = ()
    if version == 3:
        native = f"native/{key.split('/')[1]}"
        twin = (built[native], extract(str(built[native])))
    results = isolated(_states, built[key], unzipped[key], built[other], unzipped[other], *twin)
    assert all(results.values()), {k: v for k, v in results.items() if not v}


def _refused_step(fmu_file, unzip_dir, early_return):
    """Steps to the singularity; FMI 2.0 fmi2Discard, FMI 3.0 fmi3Warning with
    terminateSimulation; then a roll-back and a smaller step."""
    fmu = RawFMU(fmu_file, unzip_dir)
    v = fmu.version
    c = fmu.instantiate(early_return=early_return)
    assert fmu.init(c, q5=1.5, u5=1.0, omega_MR=0.0) == initialized(fmu)
    results, t, saved = {}, 0.0, None
    for _ in range(100):
        saved = fmu.get_state(c, saved)[1]
        got = fmu.step(c, t, 0.01)
        if (got if v == 2 else got[0]) != OK:
            break
        t += 0.01
    if v == 2:
        results["discard"] = got == DISCARD and "singularity" in fmu.last()
        results["terminated"] = fmu.boolean_status(c) == (OK, 1)
        results["last successful time"] = fmu.real_status(c) == (OK, pytest.approx(t))
    else:
        results["warning, terminateSimulation"] = got[:3] == REFUSED_STEP[3] and "singularity" in fmu.messages()
        results["earlyReturn as allowed"] = got[3] == early_return
        results["lastSuccessfulTime"] = got[4] == pytest.approx(t) and fmu.get(c, "time") == (OK, [pytest.approx(t)])
    results["outputs finite"] = all(map(math.isfinite, fmu.get(c, "q5", "u5", "q1")[1]))
    if v == 3:
        results["inputs can be set"] = fmu.set(c, f_MR3=1.0) == OK
    results["no step after it"] = fmu.do_step(c, t, 0.001) == ERROR
    # a master that rolls back: the saved state, a smaller step, on
    if v == 2:
        results["rollback"] = fmu.lib.fmi2SetFMUstate(c, saved) == OK and fmu.boolean_status(c) == (OK, 0)
        results["smaller step"] = fmu.step(c, t, 0.0005) == OK   # q5 stays short of pi/2
    else:
        results["rollback"] = fmu.lib.fmi3SetFMUState(c, saved) == OK
        results["smaller step"] = fmu.step(c, t, 0.0005)[:3] == (OK, False, False)
    results["terminate"] = fmu.f("Terminate")(c) == OK
    fmu.f("FreeInstance")(c)
    return results


@pytest.mark.parametrize("version, key, early_return", [(2, key, False) for key in HELICOPTERS] +
                         [(3, "fmi3/Helicopter", False), (3, "fmi3/Helicopter", True)])
def test_a_refused_step_ends_the_run_and_can_be_rolled_back(built, unzipped, version, key, early_return):
    """FMI 2.0: fmi2Discard, the run terminated, the last successful time; FMI 3.0
    (earlyReturn allowed or not): fmi3Warning with terminateSimulation, earlyReturn only if
    allowed, lastSuccessfulTime and time, inputs may still be set. Both: outputs finite, no
    further step, a roll-back and a smaller step work."""
    results = isolated(_refused_step, built[key], unzipped[key], early_return)
    assert all(results.values()), {k: v for k, v in results.items() if not v}


def test_fmpy_simulate_ends_at_the_refused_step(built):
    """fmpy's FMI 3.0 loop stops at terminateSimulation: a result up to the last good time,
    no exception."""
    from fmpy import simulate_fmu
    r = simulate_fmu(built["fmi3/Helicopter"], stop_time=2.0, output_interval=0.01,
                     start_values={"q5": 1.5, "u5": 1.0, "omega_MR": 0.0})
    assert 0.0 < r["time"][-1] < 0.2 and all(abs(r["q5"]) < math.pi / 2)

