"""Soak: many steps and many instances in one process, memory measured as it goes.

10^5 doSteps of 0.01 s of the native Helicopter and 2x10^4 of the Python one (in a slow
manoeuvre, FMU states saved and restored every 100 steps), then 1000 cycles of
instantiate, initialize, ten steps, terminate and free of each; the resident memory of the
process (/proc/self/statm) every tenth of the way. Prints a Markdown table and exits with
status 1 if memory grew by more than 1 MiB after the first tenth (warm-up).

    python benchmarks/soak.py [--models models] [--scale 1.0]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

START = {"q3": 10.0, "u4": 0.05, "u5": -0.03, "u6": 0.1}
INPUTS = {"f_MR3": 80.442, "t_MR1": 0.001, "t_MR2": -0.001}


def rss_kib() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4


def started_slave(fmu: Path, unzip: str, name: str, start=START, inputs=INPUTS):
    """An instance of *fmu* (fmpy's FMU2Slave) initialized at *start* with the constant
    *inputs* set, and its value references by name."""
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.setReal([vr[k] for k in START], list(START.values()))
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.setReal([vr[k] for k in inputs], list(inputs.values()))
    return s, vr


def steps(fmu: Path, unzip: str, n: int) -> list[int]:
    s, _ = started_slave(fmu, unzip, "steps")
    state, samples, t = s.getFMUstate(), [], 0.0
    for k in range(n):
        s.doStep(t, 0.01)
        t += 0.01
        if k % 100 == 99:
            s.fmi2GetFMUstate(s.component, state)   # reused
            s.setFMUstate(state)
        if k % (n // 10) == 0:
            samples.append(rss_kib())
    s.freeFMUstate(state)
    s.terminate()
    s.freeInstance()
    return samples


def cycles(fmu: Path, unzip: str, n: int) -> list[int]:
    samples = []
    for k in range(n):
        s, _ = started_slave(fmu, unzip, f"cycle{k}")
        for j in range(10):
            s.doStep(j * 0.01, 0.01)
        s.terminate()
        s.freeInstance()
        if k % (n // 10) == 0:
            samples.append(rss_kib())
    return samples


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", type=Path, default=Path(__file__).resolve().parents[1] / "models")
    ap.add_argument("--scale", type=float, default=1.0, help="multiply every count (0.1 for a quick run)")
    args = ap.parse_args(argv)
    runs = [("native Helicopter", "native/Helicopter.fmu", steps, int(1e5 * args.scale)),
            ("Python Helicopter", "Helicopter.fmu", steps, int(2e4 * args.scale)),
            ("native Helicopter", "native/Helicopter.fmu", cycles, int(1000 * args.scale)),
            ("Python Helicopter", "Helicopter.fmu", cycles, int(1000 * args.scale))]
    print("| FMU | run | count | wall time | RSS after 1/10 | RSS at the end | growth |")
    print("|---|---|---:|---:|---:|---:|---:|")
    worst = 0
    for label, rel, run, n in runs:
        fmu = args.models / rel
        unzip = extract(str(fmu))
        t0 = time.perf_counter()
        samples = run(fmu, unzip, n)
        wall = time.perf_counter() - t0
        end = rss_kib()
        growth = end - samples[1]
        worst = max(worst, growth)
        print(f"| {label} | {'doSteps' if run is steps else 'instantiate/free cycles'} | {n} | {wall:.1f} s "
              f"| {samples[1] / 1024:.1f} MiB | {end / 1024:.1f} MiB | {growth} KiB |", flush=True)
    ok = worst <= 1024
    print(f"\nmemory {'flat' if ok else 'GROWS'}: at most {worst} KiB after the warm-up (limit 1024 KiB)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
