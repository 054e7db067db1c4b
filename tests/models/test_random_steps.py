"""Issue 22, item 5: any sequence of steps, drawn at random (seeded), settles in its budget.

Each sequence starts in hover at a random heading and flies 3 to 5 steps: a random direction
in three dimensions, a size log-uniform in 0.1..50 m (the range of tests/models/test_steps.py's
table), a new yaw, a third of them across +-pi; half of the steps but the last are
interrupted, the next one coming while the vehicle still moves (5% to 100% of the step's
budget). Every step the next one waits for is judged from where the vehicle was when it
came, d the distance to its reference: the position error (norm) stays below 10 cm and the
yaw error below 2 deg from d / v_max + 10 s on (until the next step) on a plant whose masses
and inertias are 0.8..1.2 times what the controller assumes (a factor for the masses, one
for the inertias), below 2 cm and 1 deg from d / v_max + 6 s on the nominal plant. The
commands stay inside their limits throughout. The flights run the Python plant and law
directly (tests/helpers/flight.py's fly_python); the last tests check that this is what the
FMUs fly, the native Controller's C included.
"""
from __future__ import annotations

import math
import random

import numpy as np
import pytest

from helifmu.models.controller.table import CONTROLLER
from helifmu.models.helicopter.table import DEFAULTS
from tests.helpers.flight import fly, fly_python, limits_kept, yaw_error

V_MAX = CONTROLLER["v_max"].start
H = 0.01
MASSES, INERTIAS = ("m_F", "m_MR"), ("I_F11", "I_F22", "I_F33", "I_MR11")
#: plant: (position band m, yaw band rad, budget beyond d / v_max in s)
GOALS = {"nominal": (0.02, math.radians(1.0), 6.0), "mismatched": (0.10, math.radians(2.0), 10.0)}
SEEDS = range(20)


def _crosses_pi(yaw0, yaw1):
    """Whether the short way from yaw0 to yaw1 passes through +-pi."""
    return abs(yaw0 + yaw_error(yaw1, yaw0)) > math.pi


def sequence(seed: int, plant: str):
    """(references [(t, q1_ref, q2_ref, q3_ref, q6_ref)], the indices of the judged steps,
    the plant's parameters, the stop time) of sequence *seed*."""
    rng = random.Random(f"{plant} {seed}")
    km, ki = (1.0, 1.0) if plant == "nominal" else (rng.uniform(0.8, 1.2), rng.uniform(0.8, 1.2))
    params = {**{n: DEFAULTS[n] * km for n in MASSES}, **{n: DEFAULTS[n] * ki for n in INERTIAS}}
    extra = GOALS[plant][2]
    position, yaw = np.zeros(3), rng.uniform(-math.pi, math.pi)
    refs, judged, t, behind = [(0.0, 0.0, 0.0, 0.0, yaw)], [], 1.0, 0.0
    n = rng.randint(3, 5)
    for i in range(n):
        d = math.exp(rng.uniform(math.log(0.1), math.log(50.0)))
        u = np.array([rng.gauss(0.0, 1.0) for _ in range(3)])
        position = position + d * u / np.linalg.norm(u)
        if rng.random() < 1 / 3:       # across +-pi, towards the nearer of the two
            side = math.copysign(1.0, yaw)
            turn = math.pi - abs(yaw) + rng.uniform(0.05, 0.95) * max(abs(yaw), 0.2)
            yaw = float(yaw_error(yaw + side * turn, 0.0))
        else:
            yaw = rng.uniform(-math.pi, math.pi)
        refs.append((t, *position, yaw))
        budget = d / V_MAX + extra
        if i < n - 1 and rng.random() < 0.5:
            t += rng.uniform(0.05, 1.0) * budget       # interrupted: the vehicle still moves
            behind += d
        else:                                         # long enough for d from the vehicle
            judged.append(len(refs) - 1)
            t += budget + behind / V_MAX + 1.0
            behind = d
    return refs, judged, params, t


def judge(f, refs, judged, plant):
    """For each judged step: (the time from the step after which the error stays inside the
    bands until the next step, its budget, the largest position and yaw error from the
    budget on)."""
    band, yaw_band, extra = GOALS[plant]
    results = []
    for j in judged:
        t0, *r = refs[j]
        i0 = int(round(t0 / H))
        i1 = int(round(refs[j + 1][0] / H)) if j + 1 < len(refs) else len(f.time) - 1
        budget = math.dist(r[:3], f.q[i0, :3]) / V_MAX + extra
        pos = np.linalg.norm(f.q[i0:i1 + 1, :3] - r[:3], axis=1)
        yaw = np.abs(yaw_error(f.q[i0:i1 + 1, 5], r[3]))
        bad = np.nonzero((pos >= band) | (yaw >= yaw_band))[0]
        settled = 0.0 if not len(bad) else math.inf if bad[-1] == len(pos) - 1 else f.time[bad[-1] + 1]
        ib = int(round(budget / H))
        if ib >= len(pos):   # farther than the sequence allows for: the last step was not followed
            results.append((math.inf, budget, pos[-1], yaw[-1]))
            continue
        results.append((settled, budget, pos[ib:].max(), yaw[ib:].max()))
    return results


def flight(seed, plant):
    refs, judged, params, stop = sequence(seed, plant)
    return fly_python(refs, stop, plant=params, start={"q6": refs[0][4]}), refs, judged


@pytest.mark.parametrize("plant", GOALS)
def test_random_sequences_of_steps_settle_within_their_budget(plant):
    failures, worst = [], (-math.inf,)
    for seed in SEEDS:
        f, refs, judged = flight(seed, plant)
        for j, (settled, budget, pos, yaw) in zip(judged, judge(f, refs, judged, plant)):
            worst = max(worst, (settled - budget, seed, j, settled, budget, pos, math.degrees(yaw)))
            if not settled <= budget:
                failures.append(f"seed {seed} step {j}: settles after {settled:.2f} s, budget {budget:.2f} s, "
                                f"then {pos:.3f} m, {math.degrees(yaw):.2f} deg")
        if not limits_kept(f):
            failures.append(f"seed {seed}: a command outside its limits")
    assert not failures, failures
    print(f"{plant}: worst margin {-worst[0]:.2f} s (seed {worst[1]}, step {worst[2]}: {worst[3]:.2f} s "
          f"of {worst[4]:.2f} s)")


def test_the_sequences_cover_what_the_issue_asks():
    """Interrupted steps, yaw steps across +-pi, large and small steps, plants over most of
    0.8..1.2: so that the test above cannot pass by drawing only easy sequences."""
    interrupted = crossings = large = small = judged_steps = 0
    factors = []
    for seed in SEEDS:
        refs, judged, params, _ = sequence(seed, "mismatched")
        factors += [params["m_F"] / DEFAULTS["m_F"], params["I_F11"] / DEFAULTS["I_F11"]]
        interrupted += len(refs) - 1 - len(judged)
        judged_steps += len(judged)
        for a, b in zip(refs, refs[1:]):
            crossings += _crosses_pi(a[4], b[4])
            d = math.dist(a[1:4], b[1:4])
            large, small = large + (d > 20.0), small + (d < 1.0)
    assert interrupted >= 10 and crossings >= 10 and large >= 10 and small >= 5 and judged_steps >= 30
    assert min(factors) < 0.85 and max(factors) > 1.15 and all(0.8 <= k <= 1.2 for k in factors)


@pytest.mark.parametrize("controller", ["", "native/"])
def test_the_fmus_fly_the_same_sequence_to_the_bit(built, controller):
    """A mismatched sequence through fmpy: the Python Helicopter FMU with the Python or the
    native Controller (the C of the traced law) flies exactly what fly_python flies."""
    refs, judged, params, _ = sequence(0, "mismatched")
    stop = refs[2][0] + 4.0      # through the first steps, to keep it short
    a = fly_python(refs, stop, plant=params, start={"q6": refs[0][4]})
    b = fly(built["Helicopter"], built[f"{controller}Controller"], refs, stop, plant=params,
            start={"q6": refs[0][4]})
    assert np.array_equal(a.q, b.q) and np.array_equal(a.commands, b.commands)
    assert np.ptp(a.q[:, :3]) > 1.0       # it flew
