"""The paper's Table 4, reproduced: Kane's method against Newton–Euler.

(a) CPU time of the symbolic derivation (sympy here, Autolev scripts in the paper), size of
the generated code, and the mean task execution time (TET) of the model per 0.01 s step over
the 60 s closed-loop scenario; (b) max |q_Kane - q_NE| for q1..q6 over that run.

    python benchmarks/bench_table4.py [--models models] [--repeat 3]
"""
from __future__ import annotations

import argparse
import platform
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "fmu_src"))
from helifmu import equations  # noqa: E402
from helifmu.cosim.master import Master  # noqa: E402

PAPER_A = {"cpu": (1.58, 2.35), "size": ("16 kB", "24 kB"), "tet": (2.24e-4, 4.85e-4)}
PAPER_B = [3.3398e-4, 3.3527e-4, 4.2196e-5, 3.9635e-5, 4.0048e-5, 2.4435e-6]
TIMER = ("import time, sys; sys.path.insert(0, {src!r}); "
         "from helifmu.derivation.{module} import derive; "
         "t = time.process_time(); derive(); print(time.process_time() - t)")


def derivation_cpu(module: str, repeat: int) -> float:
    """Median CPU time of ``derive()`` in fresh processes (sympy's caches start empty)."""
    times = []
    for _ in range(repeat):
        out = subprocess.run([sys.executable, "-c", TIMER.format(src=str(ROOT / "fmu_src"), module=module)],
                             capture_output=True, text=True, check=True)
        times.append(float(out.stdout.strip().splitlines()[-1]))
    return statistics.median(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", type=Path, default=ROOT / "models")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    ssp = {d: args.models / f"HelicopterLoop{'' if d == 'kane' else 'NE'}.ssp" for d in ("kane", "newton_euler")}
    for path in ssp.values():
        if not path.exists():
            ap.error(f"{path} not found: run python build_fmu.py first")

    cpu = {d: derivation_cpu(d, args.repeat) for d in ("kane", "newton_euler")}
    size = {}
    for d in ("kane", "newton_euler"):   # the Python equations the FMU runs (the generated
        size[d] = equations.load(d).size()  # module also holds their C printing, for the native FMU)
    runs = {d: [Master(ssp[d]).run(60.0, step_times=True) for _ in range(args.repeat)] for d in ssp}
    tet = {d: statistics.median(r.step_times["Helicopter"] for r in runs[d]) / 6000 for d in runs}
    q = {d: np.column_stack([runs[d][0][f"Helicopter.q{i}"] for i in range(1, 7)]) for d in runs}
    diff = np.max(np.abs(q["kane"] - q["newton_euler"]), axis=0)

    print(f"Table 4 of the paper beside ours ({platform.machine()}, Python {platform.python_version()}; "
          f"median of {args.repeat}).\n")
    print("(a) Computational efficiency\n")
    print("| | paper: Newton–Euler | paper: Kane | ours: Newton–Euler | ours: Kane |")
    print("|---|---:|---:|---:|---:|")
    print(f"| CPU time of the derivation | {PAPER_A['cpu'][1]} s (Autolev) | {PAPER_A['cpu'][0]} s (Autolev) "
          f"| {cpu['newton_euler']:.2f} s (sympy) | {cpu['kane']:.2f} s (sympy) |")
    print(f"| generated code | {PAPER_A['size'][1]} (MATLAB) | {PAPER_A['size'][0]} (MATLAB) "
          f"| {size['newton_euler'] / 1024:.1f} kB (Python) | {size['kane'] / 1024:.1f} kB (Python) |")
    print(f"| mean TET per 0.01 s step | {PAPER_A['tet'][1]:.2e} s (xPC) | {PAPER_A['tet'][0]:.2e} s (xPC) "
          f"| {tet['newton_euler']:.2e} s (FMU doStep) | {tet['kane']:.2e} s (FMU doStep) |")
    print("\n(b) Accuracy: max |q_Kane - q_NE| over the 60 s closed loop\n")
    print("| r | paper | ours |")
    print("|---:|---:|---:|")
    for r in range(6):
        print(f"| {r + 1} | {PAPER_B[r]:.4e} | {diff[r]:.4e} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
