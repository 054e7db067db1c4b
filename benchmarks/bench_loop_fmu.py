"""Benchmark: the 60 s closed loop as one FMU (``models/native/HelicopterLoop.fmu``,
play_references, 6000 doSteps of 0.01 s) in a C host (``benchmarks/loop_fmu_host.c``, dlopen,
no Python) and through fmpy (``fmpy.simulate_fmu``, and FMU2Slave's doStep alone), beside
``helifmu-loop`` on the native SSP of the three FMUs (compiled engine, Gauss–Seidel). Goal:
the one-FMU loop at least as fast as the compiled master loop, and at least 6000x real time
in the C host.

    python benchmarks/bench_loop_fmu.py [--models models] [--repeat 5]
"""
from __future__ import annotations

import argparse
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "fmu_src"))
from helifmu.cosim.master import Master  # noqa: E402
from helifmu.paths import FMI_HEADERS  # noqa: E402

STEPS, H = 6000, 0.01


def c_host(fmu: Path, repeat: int) -> tuple[float, float]:
    """Median wall time of the 6000 doSteps in the C host, and q1 at 60 s."""
    from fmpy import extract, read_model_description

    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / "host"
        subprocess.run(["cc", "-std=c99", "-O2", f"-I{FMI_HEADERS}", str(ROOT / "benchmarks" / "loop_fmu_host.c"),
                        "-o", str(exe), "-ldl"], check=True)
        unzip = Path(extract(str(fmu), unzipdir=str(Path(tmp) / "fmu")))
        lib = unzip / "binaries" / "linux64" / "HelicopterLoop.so"
        walls, q1 = [], None
        for _ in range(repeat):
            out = subprocess.run([str(exe), str(lib), md.guid, (unzip / "resources").as_uri(), str(vr["play_references"]),
                                  str(vr["q1"]), str(STEPS), repr(H)], capture_output=True, text=True, check=True)
            wall, q1 = map(float, out.stdout.split())
            walls.append(wall)
    return statistics.median(walls), q1


def fmpy_simulate(fmu: Path, repeat: int) -> float:
    from fmpy import simulate_fmu

    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        simulate_fmu(str(fmu), stop_time=60.0, step_size=H, output_interval=H,
                     start_values={"play_references": True})
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls)


def fmpy_steps(fmu: Path, repeat: int) -> float:
    """FMU2Slave: the 6000 doSteps alone (instantiation and extraction not counted)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    walls = []
    with tempfile.TemporaryDirectory() as tmp:
        unzip = extract(str(fmu), unzipdir=tmp)
        for _ in range(repeat):
            s = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier="HelicopterLoop", instanceName="b")
            s.instantiate()
            s.setupExperiment(startTime=0.0)
            s.setBoolean([vr["play_references"]], [True])
            s.enterInitializationMode()
            s.exitInitializationMode()
            t0 = time.perf_counter()
            for k in range(STEPS):
                s.doStep(k * H, H)
            walls.append(time.perf_counter() - t0)
            s.terminate()
            s.freeInstance()
    return statistics.median(walls)


def master_loop(ssp: Path, repeat: int) -> float:
    return statistics.median(Master(ssp, engine="compiled").run(60.0).wall_time for _ in range(repeat))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--models", type=Path, default=ROOT / "models")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    fmu, ssp = args.models / "native" / "HelicopterLoop.fmu", args.models / "native" / "HelicopterLoop.ssp"
    print(f"60 s closed loop, {STEPS} steps of {H} s, median of {args.repeat}; {platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}")
    print("| what | run by | wall time | per step | real-time factor |")
    print("|---|---|---:|---:|---:|")
    c_wall, q1 = c_host(fmu, args.repeat)
    rows = [("HelicopterLoop.fmu (one FMU)", "C host (loop_fmu_host.c), doSteps", c_wall),
            ("HelicopterLoop.fmu (one FMU)", "fmpy FMU2Slave, doSteps", fmpy_steps(fmu, args.repeat)),
            ("HelicopterLoop.fmu (one FMU)", "fmpy simulate_fmu, whole run (extract, load, record)",
             fmpy_simulate(fmu, args.repeat)),
            ("native/HelicopterLoop.ssp (three FMUs)", "helifmu-loop, compiled, gauss-seidel", master_loop(ssp, args.repeat))]
    for what, by, wall in rows:
        print(f"| {what} | {by} | {wall * 1e3:.1f} ms | {wall / STEPS * 1e6:.2f} µs | {60.0 / wall:.0f}x |")
    print(f"\nq1 at 60 s in the C host: {q1!r}")
    print(f"goal: the C host at least 6000x real time ({'met' if 60.0 / c_wall >= 6000 else 'NOT met'}) and at least "
          f"as fast as the compiled master loop ({'met' if c_wall <= rows[-1][2] else 'NOT met'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
