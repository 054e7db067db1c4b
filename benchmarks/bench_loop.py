"""Benchmark: wall time of the 60 s closed loop (Controller, Helicopter, References FMUs at
a 0.01 s communication step) through the project's master, as a real-time factor.

    python benchmarks/bench_loop.py [--ssp models/HelicopterLoop.ssp] [--repeat 5]
"""
from __future__ import annotations

import argparse
import platform
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fmu_src"))
from helifmu.master import ORDERINGS, Master  # noqa: E402


def main(argv=None) -> int:
    repo = Path(__file__).resolve().parents[1]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ssp", type=Path, default=repo / "models" / "HelicopterLoop.ssp")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    if not args.ssp.exists():
        ap.error(f"{args.ssp} not found: run python build_fmu.py first")
    print(f"60 s closed loop, 6000 steps of 0.01 s, median of {args.repeat}; "
          f"{platform.machine()}, Python {platform.python_version()}\n")
    print("| master ordering | wall time | per step | real-time factor |")
    print("|---|---:|---:|---:|")
    for ordering in ORDERINGS:
        master = Master(args.ssp, ordering=ordering)
        walls = []
        for _ in range(args.repeat):
            r = master.run(60.0)
            walls.append(r.wall_time)
        wall = statistics.median(walls)
        print(f"| {ordering} | {wall:.3f} s | {wall / 6000 * 1e6:.0f} µs | {60.0 / wall:.0f}x |")
    print("\ngoal: at least 100x real time")
    return 0


if __name__ == "__main__":
    sys.exit(main())
