"""Benchmark: what a rollback master pays, fmi2GetFMUstate and fmi2SetFMUstate, against
fmi2DoStep of 0.01 s, for every FMU, through fmpy's FMU2Slave (median of repeated runs).
Goal (issue 9): fmi2SetFMUstate well under 1 ms, under 10 doSteps of the same FMU.

    python benchmarks/bench_state.py [--models models] [--n 2000] [--repeat 5]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fmu_src"))
from helifmu.models import every_fmu, fmu_path  # noqa: E402

START = dict(q3=10.0, u4=0.1, u5=-0.05, u6=0.2, f_MR3=80.4)


def measure(fmu: Path, n: int, repeat: int) -> tuple[float, float, float]:
    """Median seconds of one doStep, one getFMUstate (reusing the state) and one setFMUstate."""
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu)), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="bench")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    start = {k: v for k, v in START.items() if k in vr and md.modelVariables[vr[k]].causality != "output"
             or (k in vr and md.modelVariables[vr[k]].initial == "exact")}
    if start:
        s.setReal([vr[k] for k in start], list(start.values()))
    s.enterInitializationMode()
    s.exitInitializationMode()
    t, state = 0.0, s.getFMUstate()
    steps, gets, sets = [], [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(n):
            s.doStep(t, 0.01)
            t += 0.01
        steps.append((time.perf_counter() - t0) / n)
        t0 = time.perf_counter()
        for _ in range(n):
            s.fmi2GetFMUstate(s.component, state)   # given back: reused
        gets.append((time.perf_counter() - t0) / n)
        s.fmi2GetFMUstate(s.component, state)
        t_saved = t
        t0 = time.perf_counter()
        for _ in range(n):
            s.setFMUstate(state)
        sets.append((time.perf_counter() - t0) / n)
        t = t_saved
    s.freeFMUstate(state)
    s.terminate()
    s.freeInstance()
    return statistics.median(steps), statistics.median(gets), statistics.median(sets)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", type=Path, default=Path(__file__).resolve().parents[1] / "models")
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    print("| FMU | doStep 0.01 s | getFMUstate | setFMUstate | setFMUstate / doStep |")
    print("|---|---:|---:|---:|---:|")
    worst = 0.0
    for model, kind in every_fmu():
        fmu = fmu_path(args.models, model, kind)
        step, get, set_ = measure(fmu, args.n, args.repeat)
        worst = max(worst, set_ / step)
        label = f"{'native/' if kind == 'native' else ''}{model.name}"
        print(f"| {label} | {step * 1e6:.1f} µs | {get * 1e6:.1f} µs | {set_ * 1e6:.1f} µs | {set_ / step:.2f} |")
    print(f"\ngoal: setFMUstate under 10 doSteps and well under 1 ms: "
          f"{'met' if worst < 10 else 'NOT met'} (at most {worst:.2f} doSteps)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
