"""What an exported slave's failures become (tests/export/slaves/raising.py): an exception
in __init__, in a getter, in a setter or in do_step is fmi2Error with the exception's type
and text in the log, and the next call and the next instance work; do_step returning False
is fmi2Discard with a log line; the slave's own log messages reach the host with their
status. Each case in a forked child (:func:`raw_host.isolated`)."""
from __future__ import annotations

from ctypes import c_int, c_uint32

from fmpy import extract

from tests.export.conftest import SLAVES
from tests.helpers.raw_host import DISCARD, ERROR, OK, WARNING, RawFMU, isolated


def _failures(fmu_file, unzip_dir):
    fmu = RawFMU(fmu_file, unzip_dir)
    got = {}

    def mode(c, m):
        return fmu.lib.fmi2SetInteger(c, (c_uint32 * 1)(fmu.vr["mode"]), 1, (c_int * 1)(m))

    fmu.log.clear()
    got["init raises"] = (fmu.instantiate("raise-in-init 1"), fmu.messages())
    c = fmu.instantiate("good")
    got["next instance"] = bool(c) and fmu.init(c) == [OK] * 4 and fmu.do_step(c, 0.0, 0.5) == OK
    for m, label in ((1, "do_step raises"), (2, "getter raises")):
        d = fmu.instantiate(f"mode {m}")
        fmu.init(d)
        fmu.log.clear()
        got[label] = (mode(d, m) if m == 2 else fmu.do_step(d, 0.0, 0.1) if mode(d, m) == OK else None, fmu.last())
        fmu.lib.fmi2FreeInstance(d)
    d = fmu.instantiate("mode 3")
    fmu.init(d)
    mode(d, 3)
    fmu.log.clear()
    got["do_step False"] = (fmu.do_step(d, 0.0, 0.1), fmu.log[-1] if fmu.log else None, fmu.boolean_status(d))
    fmu.lib.fmi2FreeInstance(d)
    d = fmu.instantiate("mode 4")
    fmu.init(d)
    mode(d, 4)
    fmu.log.clear()
    got["log"] = (fmu.do_step(d, 0.0, 0.25), list(fmu.log))
    fmu.lib.fmi2FreeInstance(d)
    fmu.log.clear()
    got["setter raises"] = (fmu.set(c, gain=-2.0), fmu.last(), fmu.get(c, "gain"), fmu.set(c, gain=3.0),
                            fmu.get(c, "gain"))
    got["first still steps"] = fmu.do_step(c, 0.5, 0.5) == OK and fmu.get(c, "y") == (OK, [1.0])
    fmu.lib.fmi2FreeInstance(c)
    return got


def test_exceptions_are_errors_with_their_text_and_the_next_instance_works(exported):
    fmu = exported(SLAVES / "raising.py")
    got = isolated(_failures, fmu, extract(str(fmu)))
    instance, text = got["init raises"]
    assert instance is None and "RuntimeError: no instance raise-in-init 1 today" in text, text
    assert got["next instance"] and got["first still steps"]
    status, text = got["do_step raises"]
    assert status == ERROR and "exception in the slave's do_step: ValueError: do_step failed at t = 0.0" in text, text
    status, text = got["getter raises"]   # the getter of z, pulled after the set
    assert status == ERROR and "fmi2SetInteger" in text and "KeyError" in text and "the getter of z" in text \
        and "mode 2" in text, text
    status, (level, text), terminated = got["do_step False"]
    assert status == DISCARD and level == DISCARD and "Raising.do_step(0.0, 0.1) returned False" in text
    assert terminated == (OK, 1)
    refused, text, before, accepted, after = got["setter raises"]
    assert refused == ERROR and "ValueError: the setter of gain: gain = -2.0: must not be negative" in text, text
    assert before == (OK, [1.0]) and accepted == OK and after == (OK, [3.0])
    status, log = got["log"]
    assert status == OK and (WARNING, "mode 4 at t = 0.0") in log, log
