"""Benchmark: wall time of the 60 s closed loop (Controller, Helicopter, References FMUs at
a 0.01 s communication step) as a real-time factor: the Python, the native FMI 2.0 and the
native FMI 3.0 loops through the project's master (its inner loop in C, and on fmpy), and
the native loops in ecospy's ``ecos simulate`` (C++, no Python). The results are kept in
memory; then the native loop again writing every output at every step to a file, CSV
(shortest round-trip text, in C), Parquet and .mat, everything from opening the file to
closing it counted (goal: at least 3000x real time in CSV and Parquet, the median). Each
line gives the median and the spread (slowest–fastest run) of the real-time factor; the file
rows also the CPU time of the run (both threads: what one free core would take), and the
load average is printed before and after (the machine may be shared).

    python benchmarks/bench_loop.py [--ssp models/HelicopterLoop.ssp] [--repeat 5]
"""
from __future__ import annotations

import argparse
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fmu_src"))
from helifmu.cosim.master import ORDERINGS, Master  # noqa: E402
from helifmu.cosim.sinks import CsvSink, MatSink, ParquetSink  # noqa: E402


def row(kind: str, how: str, walls: list[float]) -> str:
    """A line of the table: the median wall time, and the real-time factor's median and spread
    (the slowest and the fastest run: the machine is shared)."""
    wall = statistics.median(walls)
    return (f"| {kind} | {how} | {wall * 1e3:.1f} ms | {wall / 6000 * 1e6:.1f} µs | {60.0 / wall:.0f}x "
            f"| {60.0 / max(walls):.0f}–{60.0 / min(walls):.0f}x |")


def ecos_walls(ssp: Path, repeat: int) -> list[float] | None:
    """Wall times of ``ecos simulate`` over the 60 s (its own report), no Python."""
    try:
        import ecospy
    except ImportError:
        return None
    walls = []
    with tempfile.TemporaryDirectory() as tmp:
        ecos = Path(tmp) / "ecos"
        shutil.copy(Path(ecospy.__file__).parent / "binaries" / "ecos", ecos)
        ecos.chmod(0o755)
        shutil.copy(ssp, Path(tmp) / ssp.name)
        for _ in range(repeat):
            out = subprocess.run([str(ecos), "simulate", "--path", ssp.name, "--stepSize", "0.01", "--stopTime",
                                  "60", "--noCsv"], cwd=tmp, env={"PATH": "/usr/bin:/bin"}, capture_output=True,
                                 text=True, check=True).stdout
            walls.append(float(re.findall(r"simulated 60\.000s in ([0-9.]+)s", out)[-1]))
    return walls


def main(argv=None) -> int:
    repo = Path(__file__).resolve().parents[1]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ssp", type=Path, default=repo / "models" / "HelicopterLoop.ssp")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    if not args.ssp.exists():
        ap.error(f"{args.ssp} not found: run python build_fmu.py first")
    print(f"60 s closed loop, 6000 steps of 0.01 s, median of {args.repeat}; "
          f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; load average "
          f"{os.getloadavg()[0]:.2f}\n")
    print("| FMUs | master, engine, ordering | wall time | per step | real-time factor | spread |")
    print("|---|---|---:|---:|---:|---:|")
    native = args.ssp.parent / "native" / args.ssp.name
    fmi3 = args.ssp.parent / "fmi3" / args.ssp.name
    for kind, ssp in (("Python", args.ssp), ("native C99", native), ("native C99, FMI 3.0", fmi3)):
        if not ssp.exists():
            continue
        engines = ("compiled", "fmpy")
        for engine in engines:
            for ordering in ORDERINGS:
                master = Master(ssp, ordering=ordering, engine=engine)
                print(row(kind, f"helifmu-loop, {engine}, {ordering}",
                          [master.run(60.0).wall_time for _ in range(args.repeat)]))
    if native.exists():   # the Helicopter through Model Exchange: CVode over each step
        master = Master(native, model_exchange=("Helicopter",))
        print(row("native C99, Helicopter as Model Exchange", "helifmu-loop, fmpy, gauss-seidel",
                  [master.run(60.0).wall_time for _ in range(args.repeat)]))
    for kind, ssp in (("native C99", native), ("native C99, FMI 3.0", fmi3)):
        walls = ecos_walls(ssp, args.repeat) if ssp.exists() else None
        if walls:
            print(row(kind, "ecos simulate, jacobi", walls))
    factors, cpu_rows = {}, []
    if native.exists():   # every output at every step into a file
        master = Master(native)
        cpu = statistics.median(master.run(60.0).cpu_time for _ in range(args.repeat + 1))
        cpu_rows.append(f"| (none: kept in memory) | {cpu * 1e3:.1f} ms | {60.0 / cpu:.0f}x |")
        with tempfile.TemporaryDirectory() as tmp:
            for label, sink in (("CSV", CsvSink), ("Parquet", ParquetSink), (".mat", MatSink)):
                master = Master(native)
                master.run(60.0, sink=sink(Path(tmp) / f"r.{label.lower().strip('.')}"))   # warm (imports)
                runs = [master.run(60.0, sink=sink(Path(tmp) / f"r.{label.lower().strip('.')}"))
                        for _ in range(args.repeat)]
                walls = [r.wall_time for r in runs]
                factors[label] = 60.0 / statistics.median(walls)
                print(row(f"native C99, every output at every step to {label}", "helifmu-loop, compiled, gauss-seidel",
                          walls))
                cpu = statistics.median(r.cpu_time for r in runs)
                cpu_rows.append(f"| {label} | {cpu * 1e3:.1f} ms | {60.0 / cpu:.0f}x |")
    if cpu_rows:
        print("\n| every output at every step to | CPU time (both threads) | 60 s / CPU time |\n|---|---:|---:|")
        print("\n".join(cpu_rows))
    print("\ngoals: at least 100x real time; the native loop, compiled, at least 3000x (20 ms)")
    if factors:
        met = all(factors[k] >= 3000 for k in ("CSV", "Parquet"))
        print(f"goal: every output at every step in CSV and Parquet at least 3000x real time: "
              f"{'met' if met else 'NOT met'} (CSV {factors['CSV']:.0f}x, Parquet {factors['Parquet']:.0f}x)")
    print(f"load average {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
