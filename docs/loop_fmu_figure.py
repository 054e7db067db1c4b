"""The figure docs/loop_fmu.png: HelicopterLoop.fmu alone, as fmpy simulates it, drawn by
helifmu's figure (helifmu.report.figure.plot), the references being the table it plays.

    .venv/bin/fmpy simulate models/native/HelicopterLoop.fmu --start-values play_references true \
        --output-interval 0.01 --output-file models/results/native/HelicopterLoop_fmu.csv
    .venv/bin/python docs/loop_fmu_figure.py models/results/native/HelicopterLoop_fmu.csv docs/loop_fmu.png
"""
import csv
import sys
from pathlib import Path

import numpy as np

from helifmu import steptable
from helifmu.cosim.master import Result
from helifmu.models.controller.table import CONTROLLER
from helifmu.models.helicopter.table import INPUTS
from helifmu.models.references.hooks import read_references


def main(result_csv: str, png: str, references: str = "models/references.csv") -> Path:
    with open(result_csv, newline="") as f:
        rows = list(csv.reader(f))
    head = [h.strip('"') for h in rows[0]]
    data = np.array([[float(x) for x in r] for r in rows[1:]])
    col = {n: data[:, i] for i, n in enumerate(head)}
    # the names of the SSP loop's result, which the figure reads
    values = {f"{'Controller' if n in INPUTS else 'Helicopter'}.{n}": col[n] for n in head[1:] if not n.startswith("e_")}
    times, table = read_references(references)   # what play_references plays
    for j, n in enumerate(("q1_ref", "q2_ref", "q3_ref", "q6_ref")):
        values[f"References.{n}"] = np.array([table[steptable.row_at(times, t)][j] for t in col["time"]])
    params = {f"Controller.{v.name}": v.start for v in CONTROLLER if v.causality == "parameter"}
    from helifmu.report.figure import plot
    return plot(Result(time=col["time"], values=values, wall_time=0.0, parameters=params), Path(png),
                title="models/native/HelicopterLoop.fmu alone: fmpy simulate --start-values play_references true")


if __name__ == "__main__":
    print(main(*sys.argv[1:]))
