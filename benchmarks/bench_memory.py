"""Benchmark: the peak memory of helifmu-loop does not grow with the stop time (the results
stream to disk, the figure and the step metrics keep a bounded copy). Runs the native loop for
60 s and for one hour of simulated time (360 000 steps), each in its own process, writing CSV,
.mat, Parquet, and CSV with the figure, and prints their peak resident memory (issue 23's
goal: the hour within 50 MB of the minute, in every format and with the figure).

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


def peak_mib(ssp: Path, stop: float, out: Path, figure: bool = False) -> tuple[float, float, int]:
    """Peak RSS (MiB) of one helifmu-loop run in a new process, its wall time, the file size."""
    code = ("import resource, sys; from helifmu.cosim.cli import main; rc = main(sys.argv[1:]); "
            "print('maxrss', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss); sys.exit(rc)")
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-c", code, str(ssp), "--stop-time", str(stop), "--no-progress",
                        *([] if figure else ["--no-plot"]), "-o", str(out)], capture_output=True, text=True,
                       check=True)
    wall = time.perf_counter() - t0
    kib = int(r.stdout.split("maxrss")[1].split()[0])
    return kib / 1024, wall, out.stat().st_size


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ssp", type=Path, default=ROOT / "models" / "native" / "HelicopterLoop.ssp")
    ap.add_argument("--hours", type=float, default=1.0)
    args = ap.parse_args(argv)
    print("| output | stop time | steps | peak RSS | wall time | file |")
    print("|---|---:|---:|---:|---:|---:|")
    worst = -1e9
    with tempfile.TemporaryDirectory() as tmp:
        for suffix, figure in ((".csv", False), (".mat", False), (".parquet", False), (".csv", True)):
            peaks = []
            for stop in (60.0, 3600.0 * args.hours):
                peak, wall, size = peak_mib(args.ssp, stop, Path(tmp) / f"out{suffix}", figure)
                peaks.append(peak)
                label = suffix[1:] + (" + figure" if figure else "")
                print(f"| {label} | {stop:g} s | {int(round(stop / 0.01))} | {peak:.1f} MiB | {wall:.1f} s | "
                      f"{size / 2**20:.0f} MiB |", flush=True)
            worst = max(worst, peaks[1] - peaks[0])
    print(f"\ngoal: the longer run within 50 MB of the 60 s run, in every format and with the figure: "
          f"{'met' if worst < 50 else 'NOT met'} (at most {worst:+.1f} MiB)")
    return 0 if worst < 50 else 1


if __name__ == "__main__":
    sys.exit(main())
