"""pythonfmu's own example slaves (those of its tests, from the installed wheel: slaves/ and
data/) exported with helifmu-export and built by stock ``pythonfmu build``: through fmpy the
two FMUs give the same results, bit for bit; ours passes fmpy's validation; a slave that
raises in do_step is fmi2Error with the text in the log. Stock pythonfmu's build and its FMU
run in child processes (its binary can crash the host)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.export.conftest import pythonfmu_tests
from tests.helpers.raw_host import in_new_process

#: slave script: (project files, stop time or None for the default experiment, the outputs
#: compared, the String variables read after initialization).
SLAVES = {
    "pythonslave.py": ((), 0.5, ["realOut", "intOut"], ["stringVariable", "stringParameter"]),
    "pythonslave_default_ex.py": ((), None, ["dummy"], []),
    "pythonslave_read_file.py": (("data/hello.txt",), 0.2, [], ["file_content"]),
    "slavewithdep.py": (("slaves/localmodule.py",), 0.3, ["realOut"], []),
}


def run_fmu(path: str, stop, outputs, strings, validate: bool):
    """fmpy's simulate_fmu of *outputs* (every 0.01 s), and the *strings* after initialization
    (through fmpy's FMU2Slave): Python literals, for :func:`in_new_process`."""
    from fmpy import extract, read_model_description, simulate_fmu
    from fmpy.fmi2 import FMU2Slave

    kwargs = {} if stop is None else {"stop_time": stop, "output_interval": 0.01}
    r = simulate_fmu(path, validate=validate, output=outputs or None, **kwargs)
    rows = [tuple(float(x) for x in row) for row in (r[outputs].tolist() if outputs else [])]
    md = read_model_description(path, validate=False)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="strings")
    s.instantiate()
    s.setupExperiment(startTime=float(md.defaultExperiment.startTime or 0.0) if md.defaultExperiment else 0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    texts = [t.decode() for t in s.getString([vr[n] for n in strings])] if strings else []
    s.terminate()
    s.freeInstance()
    return [[float(t) for t in r["time"]], rows, texts]


def stock_build(script: Path, out: Path, project_files) -> Path:
    r = subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d", str(out),
                        "--no-external-tool", *map(str, project_files)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    return next(out.glob("*.fmu"))


@pytest.mark.parametrize("script", SLAVES)
def test_pythonfmu_example_slaves_equal_stock_pythonfmu(script, exported, tmp_path):
    tests = pythonfmu_tests()
    files, stop, outputs, strings = SLAVES[script]
    project = [tests / f for f in files]
    ours = exported(tests / "slaves" / script, project)
    stock = stock_build(tests / "slaves" / script, tmp_path, project)
    assert ours.name == stock.name
    mine = in_new_process("tests.export.test_pythonfmu:run_fmu", str(ours), stop, outputs, strings, True)
    theirs = in_new_process("tests.export.test_pythonfmu:run_fmu", str(stock), stop, outputs, strings, False)
    assert mine == theirs and len(mine[0]) > 10
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(ours)) == []


def steps_of_the_raising_slave(path: str):
    """(status of fmi2DoStep, the log) of pythonfmu's PythonSlaveWithException."""
    from tests.helpers.raw_host import RawFMU

    from fmpy import extract
    fmu = RawFMU(path, extract(path))
    c = fmu.instantiate()
    fmu.init(c)
    status = fmu.do_step(c, 0.0, 0.1)
    again = fmu.instantiate("again")
    ok = bool(again) and fmu.init(again) == [0] * 4
    return [status, fmu.messages(), ok]


def test_an_exception_in_do_step_is_an_error_with_its_text(exported):
    ours = exported(pythonfmu_tests() / "slaves" / "PythonSlaveWithException.py")
    status, log, again = in_new_process("tests.export.test_pythonfmu:steps_of_the_raising_slave", str(ours))
    assert status == 3 and "exception in the slave's do_step: RuntimeError" in log and again, log
