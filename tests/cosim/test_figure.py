"""The loop's figure: the yaw and its reference wrapped the same way (a full turn of the yaw
is no tracking error), the tilt_max line inside its panel, the step table from the run's
metrics; the figure is written."""
from __future__ import annotations

import math

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from helifmu.report.figure import plot  # noqa: E402
from helifmu.cosim.master import Result  # noqa: E402

NAMES = [*(f"Helicopter.{n}" for n in ("q1", "q2", "q3", "q4", "q5", "q6", "u1", "u2", "u3", "u4", "u5", "u6")),
         *(f"References.{n}_ref" for n in ("q1", "q2", "q3", "q6")),
         *(f"Controller.{n}" for n in ("f_MR3", "t_MR1", "t_MR2", "t_MR3", "f_TR2", "t_TR2"))]


def test_yaw_wrapped_alike_and_tilt_limit_inside(tmp_path, monkeypatch):
    t = np.linspace(0, 10, 1001)
    v = {n: np.zeros_like(t) for n in NAMES}
    v["References.q6_ref"] = np.where(t >= 2, -1.0, 0.0)        # -57 deg
    v["Helicopter.q6"] = np.where(t >= 2, 2 * math.pi - 1.0, 0.0)   # the same heading, a turn on (+303 deg)
    v["Helicopter.q4"] = np.full_like(t, 0.05)
    tilt_max = 0.35
    figs = []
    monkeypatch.setattr(plt, "close", lambda fig: figs.append(fig))
    steps = [{"time": 2.0, "state": "q6", "unit": "rad", "from": 0.0, "to": -1.0, "rise": 0.5, "settling": 1.0,
              "overshoot": 0.0}]
    out = plot(Result(t, v, 0.1, parameters={"Controller.tilt_max": tilt_max}, steps=steps), tmp_path / "f.png")
    assert out.stat().st_size > 10000
    (fig,) = figs
    yaw = next(ax for ax in fig.axes if ax.get_ylabel().startswith("q6 [deg]"))
    q6, ref = (np.asarray(line.get_ydata(), float) for line in yaw.get_lines()[:2])
    assert np.nanmax(np.abs(q6 - ref)) < 1e-9   # drawn on the reference, not 360 deg away
    assert np.nanmin(ref) == np.degrees(-1.0)
    tilt = next(ax for ax in fig.axes if ax.get_ylabel().startswith("tilt"))
    low, high = tilt.get_ylim()
    assert low <= 0 and high > 1.1 * math.degrees(tilt_max)   # the limit's line inside the panel
    table = next(ax for ax in fig.axes if ax.tables)
    cells = {c.get_text().get_text() for c in table.tables[0].get_celld().values()}
    assert {"2 s", "q6", "0 → -57.3 deg", "0.50 s", "1.00 s"} <= cells
