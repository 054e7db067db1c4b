"""Benchmark: campaign throughput, closed-loop runs of 60 s per second of wall time, on a
local Dask cluster (helifmu-campaign's own), with the native and the Python FMUs; each
campaign draws the Helicopter's fuselage mass and roll inertia.

    python benchmarks/bench_campaign.py [--workers 2] [--native-runs 1000] [--python-runs 60]

The wall time counts everything from the spec to the consolidated results (the cluster's
start, about a second, included); the rate "running" counts from the first finished chunk.
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fmu_src"))

from helifmu.campaign.cli import run_campaign  # noqa: E402
from helifmu.campaign.spec import read_spec  # noqa: E402

SPEC = """ssp = "{ssp}"
stop_time = 60.0
samples = {n}
seed = 1
[vary]
"Helicopter.m_F" = {{ uniform = [6.5, 9.0] }}
"Helicopter.I_F11" = {{ normal = [0.18, 0.02], bounds = [0.1, 0.3] }}
"""


def main(argv=None) -> int:
    repo = Path(__file__).resolve().parents[1]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--native-runs", type=int, default=1000)
    ap.add_argument("--python-runs", type=int, default=60)
    args = ap.parse_args(argv)
    print(f"60 s closed loop per run, {args.workers} local workers; {platform.machine()}, "
          f"{os.cpu_count()} cores, Python {platform.python_version()}\n")
    print("| FMUs | runs | wall time | runs per second | goal |")
    print("|---|---:|---:|---:|---:|")
    for kind, ssp, n, goal in (("native C99", repo / "models" / "native" / "HelicopterLoop.ssp", args.native_runs, 50),
                               ("Python", repo / "models" / "HelicopterLoop.ssp", args.python_runs, 3)):
        if not ssp.exists():
            print(f"| {kind} | {ssp} not built: python build_fmu.py | | | |")
            continue
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "spec.toml"
            path.write_text(SPEC.format(ssp=ssp, n=n))
            t0 = time.perf_counter()
            table, _, _ = run_campaign(read_spec(path), Path(tmp) / "runs.parquet", workers=args.workers,
                                       progress=False)
            wall = time.perf_counter() - t0
        ok = table.column("status").to_pylist().count("ok")
        print(f"| {kind} | {table.num_rows} ({ok} ok) | {wall:.2f} s | {table.num_rows / wall:.1f} | {goal} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
