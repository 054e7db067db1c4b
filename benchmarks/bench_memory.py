"""Benchmark: the peak memory of helifmu-loop does not grow with the stop time (the results
stream to disk). Runs the native loop for 60 s and for one hour of simulated time (360 000
steps), each in its own process, and prints their peak resident memory (issue 11's goal: the
hour within 50 MB of the minute).

    python benchmarks/bench_memory.py [--ssp models/native/HelicopterLoop.ssp] [--hours 1]
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def peak_mib(ssp: Path, stop: float, out: Path) -> tuple[float, float, int]:
    """Peak RSS (MiB) of one helifmu-loop run in a new process, its wall time, the file size."""
    code = ("import resource, sys; from helifmu.master import main; rc = main(sys.argv[1:]); "
            "print('maxrss', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss); sys.exit(rc)")
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-c", code, str(ssp), "--stop-time", str(stop), "--no-progress",
                        "--no-plot", "-o", str(out)], capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t0
    kib = int(r.stdout.split("maxrss")[1].split()[0])
    return kib / 1024, wall, out.stat().st_size


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ssp", type=Path, default=ROOT / "models" / "native" / "HelicopterLoop.ssp")
    ap.add_argument("--hours", type=float, default=1.0)
    args = ap.parse_args(argv)
    print("| stop time | steps | peak RSS | wall time | CSV |")
    print("|---:|---:|---:|---:|---:|")
    peaks = []
    with tempfile.TemporaryDirectory() as tmp:
        for stop in (60.0, 3600.0 * args.hours):
            peak, wall, size = peak_mib(args.ssp, stop, Path(tmp) / "out.csv")
            peaks.append(peak)
            print(f"| {stop:g} s | {int(stop / 0.01)} | {peak:.1f} MiB | {wall:.1f} s | {size / 2**20:.0f} MiB |",
                  flush=True)
    grown = peaks[1] - peaks[0]
    print(f"\ngoal: the longer run within 50 MB of the 60 s run: {'met' if grown < 50 else 'NOT met'} "
          f"({grown:+.1f} MiB)")
    return 0 if grown < 50 else 1


if __name__ == "__main__":
    sys.exit(main())
