"""FMI behaviour of the Helicopter FMU through fmpy's FMU2Slave: state save/restore and
serialization, reset, independent instances, tolerance and communication step handling."""
from __future__ import annotations

import numpy as np

from helifmu.models.helicopter.table import STATES

FORCED = dict(f_MR3=85.0, t_MR1=0.05, t_MR2=-0.04, t_MR3=0.02, f_TR2=1.5, t_TR2=0.01)
START = dict(q3=2.0, q4=0.1, q5=-0.1, u4=0.4, u5=-0.3, u6=0.5)


def _run(heli, n, h=0.01):
    out = []
    for _ in range(n):
        heli.step(h)
        out.append(heli.get(*STATES, "q7"))
    return np.array(out)


def test_state_replay_is_bit_for_bit(instance):
    heli = instance().init(**START, **FORCED)
    _run(heli, 37)
    t_saved = heli.t
    state = heli.slave.getFMUstate()
    first = _run(heli, 50)
    heli.slave.setFMUstate(state)
    heli.t = t_saved
    again = _run(heli, 50)
    assert np.array_equal(first, again)
    heli.slave.freeFMUstate(state)


def test_serialized_state_replays_in_a_new_instance(instance):
    heli = instance("a").init(**START, **FORCED)
    _run(heli, 23)
    blob = heli.slave.serializeFMUstate(heli.slave.getFMUstate())
    t_saved = heli.t
    first = _run(heli, 40)

    other = instance("b").init()  # defaults: a different vehicle state
    state = other.slave.deSerializeFMUstate(blob)
    other.slave.setFMUstate(state)
    other.t = t_saved
    assert np.array_equal(first, _run(other, 40))


def test_reset_returns_to_start_values(instance, helicopter_fmu):
    heli = instance().init(**START, **FORCED)
    fresh = _run(heli, 30)
    heli.slave.reset()
    from fmpy import read_model_description
    md = read_model_description(str(helicopter_fmu))
    heli.slave.setupExperiment(startTime=0.0)
    heli.slave.enterInitializationMode()   # values can be read from here on (FMI 2.0)
    for v in md.modelVariables:
        if v.start is not None:
            assert heli.get(v.name)[0] == float(v.start), v.name
    heli.slave.reset()
    heli.init(**START, **FORCED)
    assert np.array_equal(fresh, _run(heli, 30))


def test_instances_are_independent(instance):
    a = instance("a").init(**START, **FORCED)
    b = instance("b").init(m_F=5.0, q3=-1.0, u6=2.0, f_MR3=10.0)
    interleaved_a, interleaved_b = [], []
    for _ in range(40):
        interleaved_a.append(_run(a, 1)[0])
        interleaved_b.append(_run(b, 1)[0])
    solo = instance("c").init(**START, **FORCED)
    assert np.array_equal(np.array(interleaved_a), _run(solo, 40))
    solo_b = instance("d").init(m_F=5.0, q3=-1.0, u6=2.0, f_MR3=10.0)
    assert np.array_equal(np.array(interleaved_b), _run(solo_b, 40))


def test_splitting_the_interval_changes_the_result_in_proportion_to_the_tolerance(instance):
    """canHandleVariableCommunicationStepSize: one 2 s step, 200 steps of 0.01 s and four of
    0.5 s. The tolerance bounds each internal step's error, not the result's: the global
    error against a 1e-13 solution is about 60-80 times the tolerance over these 2 s, and
    the ways of splitting differ by at most 30 times it (20 measured at 1e-6) - the README's
    statement; both shrink with the tolerance."""
    def finals(tol):
        out = []
        for steps in ([2.0], [0.01] * 200, [0.5] * 4):
            heli = instance().init(tolerance=tol, **START, **FORCED)
            for h in steps:
                heli.step(h)
            out.append(np.array(heli.get(*STATES)))
        return out

    tight = finals(1e-13)[0]
    for tol in (1e-6, 1e-9):
        results = finals(tol)
        split = max(np.max(np.abs(r - results[0])) for r in results[1:])
        error = max(np.max(np.abs(r - tight)) for r in results)
        assert 0 < split < 30 * tol, (tol, split / tol)
        assert error < 100 * tol, (tol, error / tol)


def test_tolerance_from_setup_experiment_is_used(instance):
    """A looser tolerance gives a visibly larger error against a tight solution."""
    def final(tol):
        heli = instance().init(tolerance=tol, **START, **FORCED)
        _run(heli, 100)
        return np.array(heli.get(*STATES))

    exact = final(1e-12)
    err_loose, err_tight = (np.max(np.abs(final(tol) - exact)) for tol in (1e-3, 1e-8))
    assert err_loose > 100 * err_tight
    assert err_tight < 1e-6


def test_u7_follows_omega_before_and_after_initialization(instance):
    heli = instance()
    heli.slave.setupExperiment(startTime=0.0)
    heli.slave.enterInitializationMode()
    assert heli.get("u7") == [167.0]
    heli.set(omega_MR=150.0)
    assert heli.get("u7") == [150.0]
    heli.slave.exitInitializationMode()
    heli.step(0.1)
    assert heli.get("u7", "q7") == [150.0, 15.0]
