"""Comparison: the same pythonfmu slaves exported by ``helifmu-export`` and built by stock
``pythonfmu build``, what each FMU does with a bad resource folder, a bad state and an
exception, and what fmpy's validation says. Each probe runs in a new process (stock
pythonfmu's binary can crash its host); a table in Markdown is printed (the README's).

    python benchmarks/export_vs_pythonfmu.py
"""
from __future__ import annotations

import ctypes
import os
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "fmu_src"))
sys.path.insert(0, str(REPO))
from tests.helpers.raw_host import Crashed, RawFMU, file_uri, in_new_process  # noqa: E402

STATUS = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal"}
CASES = {
    "validate": "fmpy validate",
    "odd folder": "fmpy simulate_fmu in a folder named `Jürgen #%1 ä`",
    "missing resources": "fmi2Instantiate with a resource URI of a folder that does not exist",
    "garbage bytes": "fmi2DeSerializeFMUstate of 256 random bytes",
    "foreign state": "fmi2SetFMUstate of a pointer that is no state (0xDEADBEEF)",
    "exception": "an exception in do_step (pythonfmu's PythonSlaveWithException)",
    "after exception": "a new instance after that exception",
}


def probe(fmu: str, case: str, work: str) -> str:
    """What the FMU does in *case*, in words."""
    from fmpy import extract
    if case == "validate":
        from fmpy.validation import validate_fmu
        problems = validate_fmu(fmu)
        return "no problem" if not problems else f"{len(problems)} problems: {problems[0].splitlines()[0]}"
    if case == "odd folder":   # fmpy extracts the FMU into the temporary folder
        from fmpy import simulate_fmu
        folder = Path(work) / "Jürgen #%1 ä"
        folder.mkdir(exist_ok=True)
        tempfile.tempdir = str(folder)
        r = simulate_fmu(fmu, stop_time=0.1, output_interval=0.01, validate=False)
        return f"runs ({len(r)} rows)"
    import fmpy

    from tests.helpers import raw_host
    raw_host.read_model_description = lambda path: fmpy.read_model_description(path, validate=False)
    fmu_ = RawFMU(fmu, extract(fmu))
    if case == "missing resources":
        c = fmu_.instantiate(resources=file_uri(Path(work) / "nowhere"))
        return f"NULL, log: {fmu_.last()[:90]}" if not c else "an instance"
    c = fmu_.instantiate()
    fmu_.init(c)
    fmu_.log.clear()
    if case == "garbage bytes":
        status, _ = fmu_.deserialize(c, os.urandom(256))
    elif case == "foreign state":
        status = fmu_.lib.fmi2SetFMUstate(c, ctypes.c_void_p(0xDEADBEEF))
    else:
        status = fmu_.do_step(c, 0.0, 0.1)
        if case == "after exception":
            d = fmu_.instantiate("again")
            return "instantiates and initializes" if d and fmu_.init(d) == [0] * 4 else "fails"
    return f"{STATUS.get(status, status)}, log: {fmu_.last()[:90] or '(none)'}"


def build(tmp: Path, script: Path) -> dict:
    """The FMUs of *script* by each exporter."""
    out = {}
    for name, command in (("helifmu-export", [sys.executable, "-m", "helifmu.export", str(script), "-o"]),
                          ("pythonfmu build", [sys.executable, "-m", "pythonfmu", "build", "-f", str(script),
                                               "--no-external-tool", "--handle-state", "--serialize-state", "-d"])):
        folder = tmp / name.replace(" ", "_") / script.stem
        folder.mkdir(parents=True)
        subprocess.run([*command, str(folder)], check=True, capture_output=True)
        out[name] = str(next(folder.glob("*.fmu")))
    return out


def main():
    import pythonfmu
    oscillator = REPO / "tests" / "export" / "slaves" / "oscillator.py"
    raising = Path(pythonfmu.__file__).parent / "tests" / "slaves" / "PythonSlaveWithException.py"
    with tempfile.TemporaryDirectory(prefix="export_vs_") as tmp:
        fmus = {s: build(Path(tmp), s) for s in (oscillator, raising)}
        print("| case | helifmu-export | pythonfmu build |\n|---|---|---|")
        for case, words in CASES.items():
            cells = []
            for exporter in ("helifmu-export", "pythonfmu build"):
                fmu = fmus[raising if "exception" in case else oscillator][exporter]
                work = tempfile.mkdtemp(dir=tmp)
                try:
                    cells.append(in_new_process("benchmarks.export_vs_pythonfmu:probe", fmu, case, work))
                except Crashed as e:
                    code = int(str(e).split("failed with status ")[1].split(":")[0])
                    cells.append(f"**crashes the host** (signal {-code})" if code < 0 else
                                 "the host raises: " + str(e).strip().splitlines()[-1][:90])
            print(f"| {words} | " + " | ".join(c.replace("|", "/").replace("\n", " ") for c in cells) + " |")


if __name__ == "__main__":
    main()
