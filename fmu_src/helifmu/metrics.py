"""Step-response numbers of a closed-loop run: for every change of a reference, its rise
time, settling time and overshoot, from the recorded outputs (``References.q1_ref`` ...
and ``Helicopter.q1`` ..., as :class:`helifmu.master.Result` names them).
"""
from __future__ import annotations

import math

import numpy as np

#: (reference, state, unit, settling band): positions in m within 2 cm, yaw in rad within 1 deg.
TRACKED = (("q1_ref", "q1", "m", 0.02), ("q2_ref", "q2", "m", 0.02), ("q3_ref", "q3", "m", 0.02),
           ("q6_ref", "q6", "rad", math.radians(1.0)))


def _wrap(x):
    return (np.asarray(x) + math.pi) % (2 * math.pi) - math.pi


def step_metrics(time, values: dict) -> list[dict]:
    """One entry per step of a reference: ``time`` (s), ``state``, ``from``, ``to``, ``rise``
    (10% to 90% of the step, s), ``settling`` (from the step until the error stays within
    the band, s; None if it does not), ``overshoot`` (beyond the target along the step, in
    the state's unit, 0 if none), each over the time until the next change of any reference
    (what follows is the response to that). Yaw errors are taken the short way round."""
    time = np.asarray(time)
    out = []
    every = sorted({int(i) for r, _, _, _ in TRACKED if f"References.{r}" in values
                    for i in np.flatnonzero(np.diff(np.asarray(values[f"References.{r}"])) != 0) + 1})
    for ref_name, state, unit, band in TRACKED:
        ref, y = values.get(f"References.{ref_name}"), values.get(f"Helicopter.{state}")
        if ref is None or y is None:
            continue
        ref, y = np.asarray(ref), np.asarray(y)
        changes = np.flatnonzero(np.diff(ref) != 0) + 1
        for i0 in changes:
            i1 = next((i for i in every if i > i0), len(time))
            start, target = ref[i0 - 1], ref[i0]
            yw = y[i0 - 1:i1]
            if unit == "rad":   # continuous, and the target's equivalent where the yaw went
                yw = np.unwrap(yw)
                aim = target + 2 * math.pi * round((yw[-1] - target) / (2 * math.pi))
                base = yw[0] + _wrap(start - yw[0])
            else:
                aim, base = target, start
            step = aim - base
            err = yw[1:] - aim
            progress = (yw[1:] - base) / step if step else np.ones_like(err)
            t = time[i0:i1] - time[i0]
            above10, above90 = np.flatnonzero(progress >= 0.1), np.flatnonzero(progress >= 0.9)
            rise = float(t[above90[0]] - t[above10[0]]) if len(above10) and len(above90) else None
            outside = np.flatnonzero(np.abs(err) >= band)
            if len(outside) and outside[-1] == len(err) - 1:
                settling = None
            else:
                settling = float(t[outside[-1] + 1]) if len(outside) else 0.0
            beyond = float(max(0.0, np.max(err * np.sign(step)))) if step else 0.0
            out.append({"time": float(time[i0]), "state": state, "unit": unit, "from": float(start),
                        "to": float(target), "rise": rise, "settling": settling, "overshoot": beyond})
    return sorted(out, key=lambda m: (m["time"], m["state"]))


def table(metrics: list[dict]) -> str:
    """The numbers as a Markdown table (angles in degrees, overshoot in cm or degrees)."""
    rows = ["| t | state | step | rise | settling | overshoot |", "|---:|---|---:|---:|---:|---:|"]
    for m in metrics:
        deg = m["unit"] == "rad"
        k, unit, small = (math.degrees(1), "deg", "deg") if deg else (1.0, "m", "cm")
        over = m["overshoot"] * (math.degrees(1) if deg else 100.0)
        rise = f"{m['rise']:.2f} s" if m["rise"] is not None else "-"
        settle = f"{m['settling']:.2f} s" if m["settling"] is not None else "not settled"
        rows.append(f"| {m['time']:g} s | {m['state']} | {m['from'] * k:g} → {m['to'] * k:g} {unit} | {rise} "
                    f"| {settle} | {over:.2f} {small} |")
    return "\n".join(rows)
