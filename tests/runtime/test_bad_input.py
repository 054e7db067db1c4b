"""Bad input gives an FMI error status and a log message naming the variable and the rule;
the host process never crashes and never reads NaN after fmi2OK."""
from __future__ import annotations

import math
import time

import pytest
from fmpy.fmi1 import FMICallException

from helifmu.models.helicopter.table import HELICOPTER, STATES

ERROR, DISCARD = 3, 2


def _status(excinfo):
    return excinfo.value.status


def _error_messages(heli):
    return [m for status, _, m in heli.log if status == ERROR]


@pytest.mark.parametrize("name", ["f_MR3", "t_TR2", "m_F", "omega_MR", "q3", "u6"])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_value_is_an_error_naming_the_variable(instance, name, value):
    heli = instance()
    if HELICOPTER[name].causality == "input":
        heli.init()
    else:
        heli.slave.setupExperiment(startTime=0.0)
        heli.slave.enterInitializationMode()   # where values can be set and read
    with pytest.raises(FMICallException) as e:
        heli.set(**{name: value})
    assert _status(e) == ERROR
    assert any(m.startswith(f"fmi2SetReal: {name} = ") and "finite" in m for m in _error_messages(heli)), heli.log
    assert all(math.isfinite(v) for v in heli.get(name))


@pytest.mark.parametrize("name", ["m_F", "m_MR", "I_F11", "I_F22", "I_F33", "I_MR11"])
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_non_positive_mass_or_inertia_is_refused_when_set(instance, name, value):
    heli = instance()
    heli.slave.setupExperiment(startTime=0.0)
    with pytest.raises(FMICallException) as e:
        heli.set(**{name: value})
    assert e.value.function == "fmi2SetReal" and _status(e) == ERROR
    msg = "\n".join(_error_messages(heli))
    assert f"parameter {name} = {value!r}: must be positive" in msg
    heli.slave.enterInitializationMode()
    heli.slave.exitInitializationMode()                # the refused value was never set
    assert heli.get(name) == [HELICOPTER[name].start]


@pytest.mark.parametrize("name,value", [("d_O_MRO3", 1e200), ("omega_MR", -1e4), ("g", -9.81), ("I_F33", 1e308)])
def test_a_parameter_out_of_its_range_is_refused_when_set(instance, name, value):
    """Its range is min and max in modelDescription.xml; an overflowing geometry (which broke
    K4p4 of eq. (30)) cannot be set."""
    heli = instance()
    with pytest.raises(FMICallException) as e:
        heli.set(**{name: value})
    low, high = HELICOPTER[name].range
    assert _status(e) == ERROR and f"parameter {name} = {value!r}: must be between {low:g} and {high:g}" in \
        heli.messages()


def test_error_is_recoverable_with_a_saved_state(instance):
    """fmi2Error, not fmi2Fatal: the instance can go back to a saved state and go on."""
    heli = instance().init(q3=1.0)
    state = heli.slave.getFMUstate()
    with pytest.raises(FMICallException):
        heli.set(f_MR3=math.nan)
    heli.slave.setFMUstate(state)
    heli.step(0.1)
    assert heli.get("q3")[0] == pytest.approx(1.0 - 9.81 * 0.01 / 2, abs=1e-9)


@pytest.mark.parametrize("h", [0.0, -0.01, math.nan])
def test_non_positive_step_size_is_an_error(instance, h):
    heli = instance().init()
    with pytest.raises(FMICallException) as e:
        heli.slave.doStep(0.0, h)
    assert _status(e) == ERROR
    assert "communicationStepSize" in heli.messages()


def test_parameter_cannot_change_after_initialization(instance):
    heli = instance().init()
    with pytest.raises(FMICallException) as e:
        heli.set(m_F=8.0)
    assert _status(e) == ERROR and "m_F" in heli.messages()


def test_pitch_singularity_discards_the_step(instance):
    """Pitching through 90 deg (q5' = u5 = 1 rad/s from q5 = 1.5 rad) is refused with a
    message; the FMU stays at the start of the step, with finite outputs."""
    heli = instance().init(q5=1.5, u5=1.0, omega_MR=0.0)
    steps = 0
    with pytest.raises(FMICallException) as e:
        for steps in range(1, 100):  # noqa: B007 (read after the loop)
            heli.step(0.01)
    assert _status(e) == DISCARD
    assert steps == 8  # pi/2 - 1.5 = 0.0708 rad: reached during the 8th step
    assert "singularity" in heli.messages()
    values = heli.get(*STATES)
    assert all(math.isfinite(v) for v in values)
    assert values[STATES.index("q5")] == pytest.approx(1.5 + 0.07, abs=1e-9)


def test_initial_attitude_at_the_singularity_is_an_error(instance):
    heli = instance()
    heli.slave.setupExperiment(startTime=0.0)
    heli.set(q5=math.pi / 2)
    heli.slave.enterInitializationMode()
    with pytest.raises(FMICallException) as e:
        heli.slave.exitInitializationMode()
    assert _status(e) == ERROR and "singularity" in heli.messages()


@pytest.mark.parametrize("inputs", [dict(f_MR3=1e308, t_MR1=1e308, t_MR2=-1e308),
                                    dict(t_MR1=1e150, t_MR2=1e150)])
def test_overflowing_inputs_terminate_with_discard(instance, inputs):
    heli = instance().init()
    heli.set(**inputs)
    t0 = time.perf_counter()
    with pytest.raises(FMICallException) as e:
        for _ in range(100):
            heli.step(0.01)
    assert time.perf_counter() - t0 < 30
    assert _status(e) == DISCARD
    assert all(math.isfinite(v) for v in heli.get(*STATES))


def test_step_count_is_bounded(instance):
    """A huge communication step in fast rotation stops after max_steps, not never."""
    heli = instance().init(tolerance=1e-12, u4=20.0, u5=-20.0, u6=5.0)
    with pytest.raises(FMICallException) as e:
        heli.step(1e6)
    assert _status(e) == DISCARD
    assert "steps did not reach" in heli.messages()
