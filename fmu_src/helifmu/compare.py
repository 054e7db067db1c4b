"""Compare a tool's result with a reference result: ``helifmu-compare RESULT REFERENCE``.

Both are CSV files with a time column and columns named alike (a plain header; lines that
start with ``#`` are skipped; names may be quoted, as the FMI cross-check writes them). The
result is interpolated linearly to the reference's times within its own time span; for
every column both have, the largest absolute difference is printed (a table), with the time
where it is. Exit status 0, or 1 with ``--tolerance`` when a difference exceeds it.
"""
from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

from .cli import UserError


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """The columns of a CSV with a header, by name."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: no such file")
    with open(path, newline="") as f:
        rows = [r for r in csv.reader(f) if r and not r[0].lstrip().startswith("#")]
    if len(rows) < 2:
        raise UserError(f"{path}: a header and at least one row are needed")
    names = [n.strip().strip('"') for n in rows[0]]
    try:
        data = np.array([[float(x) for x in r] for r in rows[1:]])
    except ValueError as e:
        raise UserError(f"{path}: not all numbers ({e})") from None
    if data.shape[1] != len(names):
        raise UserError(f"{path}: {data.shape[1]} values a row but {len(names)} names in the header")
    if "time" not in names:
        raise UserError(f"{path}: no column named time")
    return {n: data[:, i] for i, n in enumerate(names)}


def compare(result: dict, reference: dict) -> list[tuple[str, float, float]]:
    """``(name, largest |result - reference|, at time)`` for each column both have, at the
    reference's times that lie within the result's time span."""
    t_ref, t_res = reference["time"], result["time"]
    inside = (t_ref >= t_res[0] - 1e-12) & (t_ref <= t_res[-1] + 1e-12)
    if not inside.any():
        raise UserError("the two results have no time in common")
    out = []
    for name in reference:
        if name == "time" or name not in result:
            continue
        diff = np.abs(np.interp(t_ref[inside], t_res, result[name]) - reference[name][inside])
        i = int(np.argmax(diff))
        out.append((name, float(diff[i]), float(t_ref[inside][i])))
    if not out:
        raise UserError("the two results have no column in common besides time")
    return out


def _main(argv) -> int:
    ap = argparse.ArgumentParser(prog="helifmu-compare", formatter_class=argparse.ArgumentDefaultsHelpFormatter,
                                 description=__doc__.splitlines()[0])
    ap.add_argument("result", type=Path, help="a tool's result, CSV (e.g. from fmpy simulate)")
    ap.add_argument("reference", type=Path, help="the reference, CSV (e.g. models/Helicopter_ref.csv)")
    ap.add_argument("--tolerance", type=float, help="exit status 1 if a difference exceeds this")
    ap.add_argument("--debug", action="store_true", help="show the traceback of an error")
    args = ap.parse_args(argv)
    rows = compare(read_csv(args.result), read_csv(args.reference))
    print("| column | largest difference | at time |\n|---|---:|---:|")
    for name, d, t in rows:
        print(f"| {name} | {d:.3g} | {t:g} s |")
    worst = max(d for _, d, _ in rows)
    print(f"\nlargest: {worst:.3g}")
    return 1 if args.tolerance is not None and worst > args.tolerance else 0


def main(argv=None) -> int:
    from .cli import run
    return run("helifmu-compare", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
