"""The built FMU as users meet it: fmpy validate and simulate from the shell, a C host
without Python, code isolation between FMUs and versions."""
from __future__ import annotations

import csv
import os
import re
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest
from fmpy import read_model_description

from helifmu.paths import FMI_HEADERS


FMPY = [str(Path(sys.executable).with_name("fmpy"))]  # the console script, as from the shell


def test_fmpy_validate_finds_no_problems(helicopter_fmu):
    out = subprocess.run([*FMPY, "validate", str(helicopter_fmu)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "No problems found" in out.stdout


def test_model_description_contract(helicopter_fmu):
    md = read_model_description(str(helicopter_fmu))
    cs = md.coSimulation
    assert cs.modelIdentifier == "Helicopter"
    assert not cs.needsExecutionTool and cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert cs.canHandleVariableCommunicationStepSize
    assert md.defaultExperiment.startTime == "0.0" and float(md.defaultExperiment.stopTime) == 10.0
    assert float(md.defaultExperiment.stepSize) == 0.01 and md.defaultExperiment.tolerance
    units = {u.name for u in md.unitDefinitions}
    for v in md.modelVariables:
        assert v.description and v.unit in units, v.name
    assert all(u.dependencies == [] for u in md.outputs)
    assert [u.variable.name for u in md.initialUnknowns] == ["u7"]
    assert [d.name for d in md.initialUnknowns[0].dependencies] == ["omega_MR"]


def test_fmu_contains_documentation(helicopter_fmu):
    import zipfile
    with zipfile.ZipFile(helicopter_fmu) as z:
        import html
        doc = html.unescape(z.read("documentation/index.html").decode())
    assert "K4p4 u4' = t_MR1 + d_H f_TR2 + (K456 u6 + K45) u5" in doc
    assert "<code>f_MR3</code>" in doc


def test_fmpy_simulate_from_the_shell(helicopter_fmu, tmp_path):
    cmd = [*FMPY, "simulate", str(helicopter_fmu), "--start-values", "q3", "10", "--stop-time", "5"]
    assert subprocess.run(cmd, capture_output=True, cwd=tmp_path).returncode == 0
    out = tmp_path / "out.csv"
    r = subprocess.run([*cmd, "--output-file", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(out.open()))
    assert float(rows[-1]["time"]) == pytest.approx(5.0)
    assert float(rows[-1]["q3"]) == pytest.approx(10 - 9.81 * 25 / 2, abs=1e-9)


def _libpython() -> str:
    return os.path.join(sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LDLIBRARY"))


def _loaded_libpython(stderr: str) -> list[str]:
    """The libpythons the dynamic linker opened (LD_DEBUG=files)."""
    return re.findall(r"opening file=(\S*libpython[^\s\[]*)", stderr)


def test_c_host_without_python(helicopter_fmu, c_host, tmp_path):
    """A C program that does not link Python runs the Python FMU from a bare environment,
    nothing preloaded, nothing set: the binary loads the libpython of the interpreter it was
    built with, starts it and finds its standard library beside it."""
    nm = subprocess.run(["nm", "-D", "--undefined-only", str(c_host.exe)], capture_output=True, text=True)
    assert "Py" not in nm.stdout
    env = {"PATH": "/usr/bin:/bin", "LD_DEBUG": "files"}
    r = c_host.run(helicopter_fmu, tmp_path / "fmu", env)
    assert r.returncode == 0, r.stderr[-2000:]
    t, q3, u3 = map(float, r.stdout.split("\n")[0].split())
    assert t == pytest.approx(1.0) and q3 == pytest.approx(10 - 9.81 / 2, abs=1e-9)
    assert u3 == pytest.approx(-9.81, abs=1e-9)
    assert "bad step status 3" in r.stdout  # fmi2Error
    assert "communicationStepSize" in r.stderr
    assert _loaded_libpython(r.stderr) == [str(Path(_libpython()).resolve().with_name(
        sysconfig.get_config_var("INSTSONAME")))], _loaded_libpython(r.stderr)
    # A PYTHONHOME without a standard library is refused at fmi2Instantiate, not an abort.
    r = c_host.run(helicopter_fmu, tmp_path / "fmu3", {"PATH": "/usr/bin:/bin", "PYTHONHOME": str(tmp_path)})
    assert r.returncode == 3 and "has no standard library of Python" in r.stderr, r.stderr


def _without_recorded_python(fmu: Path, out: Path) -> Path:
    """*fmu* with its linux64 binary rebuilt from its sources/ as on a machine where the
    interpreter it was built with is gone (PY_LIBRARY a path that does not exist)."""
    import zipfile

    work = out.parent / f"{out.stem}_src"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(work)
    model_h = work / "sources" / "model.h"
    text = re.sub(r'#define PY_LIBRARY "[^"]*"', '#define PY_LIBRARY "/nonexistent/lib/libpython3.11.so.1.0"',
                  model_h.read_text())
    model_h.write_text(text)
    identifier = read_model_description(str(fmu)).coSimulation.modelIdentifier
    subprocess.run(["cc", "-shared", "-fPIC", "-O2", "-std=c99", f"-I{FMI_HEADERS}", f"-I{work / 'sources'}",
                    str(work / "sources" / "fmi2.c"), "-o", str(work / "binaries" / "linux64" / f"{identifier}.so"),
                    "-lm", "-ldl", "-lpthread"], check=True)
    with zipfile.ZipFile(out, "w") as z:
        for p in sorted(work.rglob("*")):
            if p.is_file():
                z.write(p, p.relative_to(work).as_posix())
    return out


def test_c_host_finds_python_where_the_builds_is_gone(helicopter_fmu, c_host, tmp_path):
    """Where the build's interpreter is gone, the binary takes the libpython under PYTHONHOME,
    else one on the library path (the system's), and runs the same."""
    fmu = _without_recorded_python(helicopter_fmu, tmp_path / "moved.fmu")
    home = sysconfig.get_config_var("prefix")
    r = c_host.run(fmu, tmp_path / "home", {"PATH": "/usr/bin:/bin", "PYTHONHOME": home, "LD_DEBUG": "files"})
    assert r.returncode == 0, r.stderr[-2000:]
    assert _loaded_libpython(r.stderr)[-1].startswith(home), _loaded_libpython(r.stderr)
    system = [p for p in ("/lib/x86_64-linux-gnu", "/usr/lib/x86_64-linux-gnu", "/usr/lib", "/usr/local/lib")
              if list(Path(p).glob("libpython3.1*.so.1.0"))]
    if not system:
        pytest.skip("no system libpython on the library path of this machine")
    r = c_host.run(fmu, tmp_path / "system", {"PATH": "/usr/bin:/bin", "LD_DEBUG": "files"})
    assert r.returncode == 0, r.stderr[-2000:]
    assert float(r.stdout.split()[1]) == pytest.approx(10 - 9.81 / 2, abs=1e-9)
    assert "/nonexistent/" not in _loaded_libpython(r.stderr)[-1]


@pytest.mark.parametrize("kind", ["", "native/"])
def test_c_host_threads_each_with_an_instance(built, kind, c_host, tmp_path):
    """Four threads of a host that is not Python, each running its own instance at the same
    time: the Python FMU takes the interpreter's lock for every call (the runtime started
    the interpreter in the first fmi2Instantiate and released the lock)."""
    env = {"PATH": "/usr/bin:/bin", "THREADS": "4"}
    r = c_host.run(built[f"{kind}Helicopter"], tmp_path / "fmu", env)
    assert r.returncode == 0, r.stdout + r.stderr
    rows = [line.split() for line in r.stdout.splitlines()]
    assert len(rows) == 4
    for i, (_, index, status, q3) in enumerate(rows):
        assert (int(index), int(status)) == (i, 0)
        assert float(q3) == pytest.approx(10 + i - 9.81 * 9 / 2, abs=1e-9)


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_c_host_exits_without_memory_errors(helicopter_fmu, c_host, tmp_path):
    """The runtime started the interpreter in a host that is not Python: valgrind finds no
    invalid access in the FMU's binary, to the exit of the process."""
    env = {"PATH": "/usr/bin:/bin", "PYTHONMALLOC": "malloc"}
    r = c_host.run(helicopter_fmu, tmp_path / "fmu", env,
                   prefix=["valgrind", "--leak-check=no", "--num-callers=30"], timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    records = re.split(r"\n==\d+== \n", r.stderr)  # valgrind separates its reports so
    bad = [rec for rec in records if "Invalid" in rec and "Helicopter.so" in rec]
    assert not bad, bad[0]


SCRIPT = """
import sys, helifmu
assert helifmu.__file__.startswith({fake!r}), helifmu.__file__
from fmpy import simulate_fmu
for fmu, g in {cases!r}:
    res = simulate_fmu(fmu, stop_time=1.0, start_values={{"q3": 10.0}})
    q3 = res["q3"][-1]
    assert abs(q3 - (10 - g / 2)) < 1e-9, (fmu, q3)
print("ok", helifmu.__version__)
"""


#: The derived equations do not depend on a default value: a new derivation from the changed
#: copy (30-40 s) writes the same modules but for their sources' hash (and the CPU time it
#: took), so the copy keeps its generated modules with the hash of its own sources.
KEEP_EQUATIONS = """
import re
from pathlib import Path
from helifmu import equations
for name in equations.DERIVATIONS_BUILT:
    path = Path(equations.__file__).parent / "generated" / f"{name}.py"
    path.write_text(re.sub(r"SOURCE_HASH = '[0-9a-f]+'", f"SOURCE_HASH = {equations.source_hash(name)!r}",
                           path.read_text()))
"""


def test_fmu_runs_its_own_code_beside_another_helifmu(helicopter_fmu, tmp_path):
    """A process that imported a different (broken) helifmu still runs the bundled one,
    and two FMUs built from different code load in one process and each run their own."""
    from helifmu.build import fmu as build_module

    fake = tmp_path / "fake"
    shutil.copytree(build_module.PACKAGE, fake / "helifmu")
    (fake / "helifmu" / "__init__.py").write_text('__version__ = "fake"\n')
    (fake / "helifmu" / "model.py").write_text("raise ImportError('the fake helifmu must not run')\n")

    # A second FMU from changed code: its default g is that of the Moon.
    moon = tmp_path / "moon"
    shutil.copytree(build_module.PACKAGE, moon / "helifmu")
    variables = moon / "helifmu" / "models" / "helicopter" / "table.py"
    variables.write_text(variables.read_text().replace('"g", "m/s2", 9.81', '"g", "m/s2", 1.62'))
    subprocess.run([sys.executable, "-c", KEEP_EQUATIONS], check=True, env={**os.environ, "PYTHONPATH": str(moon)})
    out = subprocess.run(
        [sys.executable, "-c", "import sys; from helifmu.build import fmu as r; from helifmu.build import all as b; "
         "from pathlib import Path; r.PACKAGE = Path(sys.argv[1]); "
         "print(b.build_all(Path(sys.argv[2]), [\"Helicopter\"], kinds=(\"python\",))[0])", str(moon / "helifmu"),
         str(tmp_path / "moon_fmu")],
        capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(moon)})
    assert out.returncode == 0, out.stderr
    moon_fmu = out.stdout.strip().splitlines()[-1]

    cases = [(str(helicopter_fmu), 9.81), (moon_fmu, 1.62), (str(helicopter_fmu), 9.81)]
    r = subprocess.run([sys.executable, "-c", SCRIPT.format(fake=str(fake), cases=cases)],
                       capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(fake)})
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("ok fake")


FMI2_FUNCTIONS = """fmi2GetTypesPlatform fmi2GetVersion fmi2SetDebugLogging fmi2Instantiate
fmi2FreeInstance fmi2SetupExperiment fmi2EnterInitializationMode fmi2ExitInitializationMode
fmi2Terminate fmi2Reset fmi2GetReal fmi2GetInteger fmi2GetBoolean fmi2GetString fmi2SetReal
fmi2SetInteger fmi2SetBoolean fmi2SetString fmi2GetFMUstate fmi2SetFMUstate fmi2FreeFMUstate
fmi2SerializedFMUstateSize fmi2SerializeFMUstate fmi2DeSerializeFMUstate
fmi2GetDirectionalDerivative fmi2SetRealInputDerivatives fmi2GetRealOutputDerivatives
fmi2DoStep fmi2CancelStep fmi2GetStatus fmi2GetRealStatus fmi2GetIntegerStatus
fmi2GetBooleanStatus fmi2GetStringStatus""".split()


@pytest.mark.parametrize("key", ["Helicopter", "export/Oscillator"])
def test_binaries_export_fmi2_and_link_no_python(built, key, tmp_path):
    """linux64 always, win64 where MinGW-w64 is installed (CI installs it): the binary (the
    project's runtime, no pythonfmu library: of pythonfmu only its Python files, the authoring
    API, with its licence, in resources/helifmu/vendor/) exports every FMI 2.0 co-simulation function and links
    no Python: it looks up the functions of runtime/pyapi.h (the stable ABI) at run time, in
    the process or in the libpython / python3.dll it loads."""
    import zipfile

    from helifmu.build.fmu import python_names
    name = key.rsplit("/", 1)[-1]
    with zipfile.ZipFile(built[key]) as z:
        names = set(z.namelist())
        z.extractall(tmp_path)
    vendored = "resources/helifmu/vendor/pythonfmu/"
    assert f"binaries/linux64/{name}.so" in names
    assert not any("pythonfmu" in n and not n.startswith(vendored) or
                   n.startswith("resources/") and n.endswith((".so", ".dll")) for n in names), names
    assert {f"{vendored}fmi2slave.py", f"{vendored}LICENSE"} <= names
    lib = str(tmp_path / f"binaries/linux64/{name}.so")
    nm = subprocess.run(["nm", "-D", "--defined-only", lib], capture_output=True, text=True, check=True).stdout
    assert set(FMI2_FUNCTIONS) <= {line.split()[-1] for line in nm.splitlines()}
    undefined = subprocess.run(["nm", "-D", "--undefined-only", lib], capture_output=True, text=True).stdout
    python = {line.split()[-1] for line in undefined.splitlines() if line.split()[-1].startswith("Py")}
    assert not python, python
    binary = (tmp_path / f"binaries/linux64/{name}.so").read_bytes()
    assert len(python_names()) >= 20 and all(name.encode() + b"\0" in binary for name in python_names())
    objdump = shutil.which("x86_64-w64-mingw32-objdump")
    if objdump is None:
        assert not os.environ.get("CI"), "CI must install MinGW-w64 (see .ci/run)"
        pytest.skip("MinGW-w64 not installed: no win64 binary")
    dump = subprocess.run([objdump, "-p", str(tmp_path / f"binaries/win64/{name}.dll")],
                          capture_output=True, text=True, check=True).stdout
    assert all(f"] {name}\n" in dump for name in FMI2_FUNCTIONS)
    imported = {line.split(":")[1].strip().lower() for line in dump.splitlines() if "DLL Name:" in line}
    assert imported == {"kernel32.dll", "msvcrt.dll"}, imported


def test_repeated_simulations_in_one_process(helicopter_fmu):
    """fmpy.simulate_fmu extracts the FMU anew each time and deletes the folder afterwards;
    the FMU's code must load from the new folder every time (in a fresh process)."""
    script = ("from fmpy import simulate_fmu\n"
              "for k in range(4):\n"
              "    r = simulate_fmu(%r, stop_time=1.0, start_values={'q3': 10.0})\n"
              "    assert abs(r['q3'][-1] - (10 - 9.81 / 2)) < 1e-9\n"
              "print('ok')\n" % str(helicopter_fmu))
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr
