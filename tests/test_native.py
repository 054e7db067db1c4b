"""The native (C99) Helicopter FMU: same interface, same equations, same integrator and
error rules as the pythonfmu FMU; no Python on the host."""
from __future__ import annotations

import math
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException

from conftest import Instance
from helifmu.variables import STATES

FMPY = str(Path(sys.executable).with_name("fmpy"))
START = dict(zip(STATES, [0.1, -0.2, 1.0, 0.1, -0.1, 0.3, 0.2, 0.0, -0.1, 0.3, -0.2, 0.4]))


@pytest.fixture(scope="session")
def native_fmu(built):
    return built["native/Helicopter"]


def test_validates_and_keeps_the_interface(native_fmu, helicopter_fmu):
    out = subprocess.run([FMPY, "validate", str(native_fmu)], capture_output=True, text=True)
    assert "No problems found" in out.stdout, out.stdout + out.stderr
    a, b = read_model_description(str(native_fmu)), read_model_description(str(helicopter_fmu))
    key = lambda md: [(v.name, v.valueReference, v.causality, v.variability, v.unit, v.start, v.description)
                      for v in md.modelVariables]
    assert key(a) == key(b)
    assert a.buildConfigurations[0].sourceFileSets[0].sourceFiles == ["fmu.c"]
    with zipfile.ZipFile(native_fmu) as z:
        assert {"sources/fmu.c", "sources/model.h", "binaries/linux64/Helicopter.so"} <= set(z.namelist())


def test_no_python_symbols(native_fmu, tmp_path):
    lib = Path(extract(str(native_fmu), unzipdir=str(tmp_path))) / "binaries/linux64/Helicopter.so"
    undefined = subprocess.run(["nm", "-D", "--undefined-only", str(lib)], capture_output=True, text=True).stdout
    assert "Py" not in undefined and "python" not in undefined.lower()


def test_agrees_with_the_pythonfmu_fmu(native_fmu, helicopter_fmu, helicopter_dir):
    rng = np.random.default_rng(5)
    a = Instance(helicopter_fmu, helicopter_dir, "py").init(tolerance=1e-10, **START)
    b = Instance(native_fmu, name="c").init(tolerance=1e-10, **START)
    try:
        worst = 0.0
        for _ in range(100):
            f = dict(f_MR3=80 * rng.uniform(0.9, 1.1), t_MR1=rng.uniform(-0.2, 0.2), t_MR2=rng.uniform(-0.2, 0.2),
                     t_MR3=0.05, f_TR2=rng.uniform(-1, 1), t_TR2=0.01)
            for inst in (a, b):
                inst.set(**f)
                inst.step(0.1)
            worst = max(worst, float(np.max(np.abs(np.subtract(a.get(*STATES), b.get(*STATES))))))
        assert worst < 1e-9
    finally:
        a.close()
        b.close()


def test_free_fall_from_the_shell(native_fmu, tmp_path):
    out = tmp_path / "fall.csv"
    r = subprocess.run([FMPY, "simulate", str(native_fmu), "--start-values", "q3", "10", "--stop-time", "5",
                        "--output-file", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    last = out.read_text().strip().splitlines()[-1].split(",")
    assert float(last[0]) == pytest.approx(5.0) and float(last[3]) == pytest.approx(10 - 9.81 * 12.5, abs=1e-9)


def test_errors_and_state(native_fmu):
    c = Instance(native_fmu, name="errors")
    try:
        c.slave.setupExperiment(startTime=0.0)
        c.set(m_F=-1.0)
        c.slave.enterInitializationMode()
        with pytest.raises(FMICallException) as e:
            c.slave.exitInitializationMode()
        assert e.value.status == 3 and "parameter m_F = -1: must be positive" in c.messages()
        c.slave.reset()
        c.init(**START)
        with pytest.raises(FMICallException) as e:
            c.set(f_MR3=math.nan)
        assert e.value.status == 3 and "f_MR3 = nan: must be a finite number" in c.messages()
        with pytest.raises(FMICallException) as e:
            c.slave.doStep(c.t, 0.0)
        assert e.value.status == 3
        state, t = c.slave.getFMUstate(), c.t
        first = [(c.step(0.01), c.get(*STATES))[1] for _ in range(20)]
        blob = c.slave.serializeFMUstate(state)
        c.slave.setFMUstate(c.slave.deSerializeFMUstate(blob))
        c.t = t
        assert first == [(c.step(0.01), c.get(*STATES))[1] for _ in range(20)]
    finally:
        c.close()
    d = Instance(native_fmu, name="singular").init(q5=1.5, u5=1.0, omega_MR=0.0)
    try:
        with pytest.raises(FMICallException) as e:
            for _ in range(100):
                d.step(0.01)
        assert e.value.status == 2 and "singularity" in d.messages()
        assert all(math.isfinite(v) for v in d.get(*STATES))
    finally:
        d.close()


def test_c_host_without_python(native_fmu, c_host, tmp_path):
    """No LD_PRELOAD, no PYTHONHOME: a bare environment."""
    r = c_host.run(native_fmu, tmp_path / "fmu", {"PATH": "/usr/bin:/bin"})
    assert r.returncode == 0, r.stderr
    t, q3, u3 = map(float, r.stdout.split("\n")[0].split())
    assert q3 == pytest.approx(10 - 9.81 / 2, abs=1e-9) and u3 == pytest.approx(-9.81, abs=1e-9)
    assert "bad step status 3" in r.stdout


def test_fmpy_compile_rebuilds_it_from_sources(native_fmu, tmp_path):
    src = tmp_path / "src"
    with zipfile.ZipFile(native_fmu) as z:
        z.extractall(src)
    shutil.rmtree(src / "binaries")
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as z:
        for f in src.rglob("*"):
            if f.is_file():
                z.write(f, f.relative_to(src))
    r = subprocess.run([FMPY, "compile", str(rebuilt)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    kwargs = dict(stop_time=3.0, start_values=START, relative_tolerance=1e-10)
    a, b = simulate_fmu(native_fmu, **kwargs), simulate_fmu(rebuilt, **kwargs)
    for name in STATES:
        np.testing.assert_allclose(a[name], b[name], rtol=0, atol=1e-12)


@pytest.fixture(scope="module")
def native_plant_loop(built, tmp_path_factory):
    """The closed loop with the native Helicopter and the pythonfmu Controller and References."""
    from helifmu.fmi.build import LOOP, loop_parameter_sets
    from helifmu.ssp import write_ssp

    fmus = {n: built["native/Helicopter"] if n == "Helicopter" else built[n] for n in LOOP}
    return write_ssp(tmp_path_factory.mktemp("ssp") / "NativePlantLoop.ssp", "NativePlantLoop", fmus,
                     loop_parameter_sets(), default_set="nominal", stop_time=60.0, step_size=0.01)


def test_native_and_pythonfmu_agree_over_the_60_s_closed_loop(native_plant_loop, built):
    from helifmu.master import Master

    a = Master(built["HelicopterLoop"]).run()
    b = Master(native_plant_loop).run()
    for i in range(1, 7):
        np.testing.assert_allclose(a[f"Helicopter.q{i}"], b[f"Helicopter.q{i}"], rtol=0, atol=1e-9)
    assert np.ptp(b["Helicopter.q1"]) > 0.9      # the loop flew the scenario


def test_native_fmu_in_ecospy(native_plant_loop):
    """A master not built on fmpy (libecos, C++) runs the native FMU; it matches the
    project's master in Jacobi ordering to round-off."""
    from ecospy.EcosSimulation import EcosSimulation
    from helifmu.master import Master

    sim = EcosSimulation(step_size=0.01, ssp_path=str(native_plant_loop))
    sim.init()
    q = []
    for _ in range(1000):
        sim.step()
        q.append(sim.get_real("Helicopter::q1"))
    sim.terminate()
    sim.free()
    ours = Master(native_plant_loop, ordering="jacobi").run(10.0)
    np.testing.assert_allclose(q, ours["Helicopter.q1"][1:], rtol=0, atol=1e-9)


def test_native_fmu_in_the_ecos_program_without_python(native_fmu, tmp_path):
    """ecospy's ``ecos simulate`` program, outside Python and with no preload."""
    import ecospy

    ecos = tmp_path / "ecos"
    shutil.copy(Path(ecospy.__file__).parent / "binaries" / "ecos", ecos)
    ecos.chmod(0o755)
    work = tmp_path / "run"
    work.mkdir()
    shutil.copy(native_fmu, work / "Helicopter.fmu")
    r = subprocess.run([str(ecos), "simulate", "--path", "Helicopter.fmu", "--stepSize", "0.01", "--stopTime", "1"],
                       cwd=work, env={"PATH": "/usr/bin:/bin"}, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    rows = [line.split(",") for line in (work / "Helicopter.csv").read_text().strip().splitlines()]
    header = [h.strip() for h in rows[0]]
    last = dict(zip(header, (x.strip() for x in rows[-1])))
    t = float(last["time"])
    assert t > 0.9
    assert float(last["instance::q3[REAL]"]) == pytest.approx(-9.81 * t * t / 2, abs=1e-5)   # free fall
