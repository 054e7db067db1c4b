"""Issue 10's goals for the flight controller, through fmpy on the FMUs (Controller and
Helicopter, Python and native, Gauss–Seidel at 0.01 s): a table of steps from hover, sizes
0.1 m to 50 m, the three axes and diagonals, alone or with yaw steps up to pi and across
+-pi; the nominal plant, and the plant 20% heavier and lighter than the controller assumes;
and a new reference every 2 s. Measured against the goals, not against a recorded run.
"""
from __future__ import annotations

import math
import random

import pytest

from helifmu.build.all import MISMATCHED
from helifmu.models.controller.table import CONTROLLER
from helifmu.models.helicopter.table import DEFAULTS
from tests.helpers.flight import fly, limits_kept, overshoot, settling_time, tilt, yaw_error

V_MAX = CONTROLLER["v_max"].start
TILT_LIMIT = CONTROLLER["tilt_max"].start + math.radians(3.0)
T0 = 1.0   # the step comes after 1 s of hover

#: (label, step of q1, q2, q3 in m, yaw from, yaw to in rad)
STEPS = [
    ("0.1 m along n1", (0.1, 0, 0), 0.0, 0.0),
    ("1 m along n2", (0, 1, 0), 0.0, 0.0),
    ("4 m up", (0, 0, 4), 0.0, 0.0),
    ("4 m down", (0, 0, -4), 0.0, 0.0),
    ("4 m along n2", (0, 4, 0), 0.0, 0.0),
    ("10 m diagonal n1 n2", (7.071, -7.071, 0), 0.0, 0.0),
    ("20 m diagonal n1 n2 n3", (11.547, 11.547, -11.547), 0.0, 0.0),
    ("50 m along n1", (50, 0, 0), 0.0, 0.0),
    ("50 m up", (0, 0, 50), 0.0, 0.0),
    ("50 m diagonal with yaw pi", (-30, 30, 28.28), 0.0, math.pi),
    ("yaw pi alone", (0, 0, 0), 0.0, math.pi),
    ("yaw 3 to -3 across pi", (0, 0, 0), 3.0, -3.0),
    ("4 m along n1 with yaw -3 to 3", (4, 0, 0), -3.0, 3.0),
]
PLANTS = {"nominal": 1.0, "plant_heavy": 1.2, "plant_light": 0.8}


def _fly(built, kind, step, yaw0, yaw1, k):
    plant = {n: DEFAULTS[n] * k for n in MISMATCHED}
    d = math.dist(step, (0, 0, 0))
    budget = d / V_MAX + (6.0 if k == 1.0 else 10.0)
    f = fly(built[f"{kind}Helicopter"], built[f"{kind}Controller"], [(0.0, 0, 0, 0, yaw0), (T0, *step, yaw1)],
            T0 + budget + 3.0, plant=plant, start={"q6": yaw0})
    return f, d, budget


@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("kind", ["", "native/"])
def test_steps_of_any_size_settle_in_time_without_overshoot(built, kind, plant):
    k = PLANTS[plant]
    failures = []
    for label, step, yaw0, yaw1 in STEPS:
        f, d, budget = _fly(built, kind, step, yaw0, yaw1, k)
        nominal = k == 1.0
        settled = settling_time(f, T0, 0.02 if nominal else 0.10, math.radians(1.0 if nominal else 2.0))
        if not settled <= budget:
            failures.append(f"{label}: settles after {settled:.2f} s, budget {budget:.2f} s")
        if nominal:
            if overshoot(f, T0, (0, 0, 0)) > 0.02:
                failures.append(f"{label}: overshoot {overshoot(f, T0, (0, 0, 0)):.3f} m")
            if tilt(f) > TILT_LIMIT:
                failures.append(f"{label}: tilt {math.degrees(tilt(f)):.1f} deg")
        if not limits_kept(f):
            failures.append(f"{label}: a command outside its limits")
    assert not failures, failures


@pytest.mark.parametrize("kind", ["", "native/"])
def test_yaw_takes_the_short_way_across_pi(built, kind):
    """From 3 rad to -3 rad is a turn of 0.28 rad through pi, not 6 rad back."""
    f, _, _ = _fly(built, kind, (0, 0, 0), 3.0, -3.0, 1.0)
    travelled = [abs(yaw_error(q6, 3.0)) for q6 in f.q[:, 5]]
    assert max(travelled) < 2 * math.pi - 6.0 + 0.01


@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("kind", ["", "native/"])
def test_a_new_reference_every_2_s_is_followed_without_windup(built, kind, plant):
    """Fifteen references 2 s apart (up to 20 m and any yaw): nothing settles in between,
    then the last one settles within its budget from where the vehicle was; the commands
    stay inside their limits and the vehicle upright. (The tilt reaches about 25 deg when
    the yaw reverses while the vehicle moves, the tail rotor's side force swinging: more
    than the 23 deg of a step from hover.)"""
    k = PLANTS[plant]
    rng = random.Random(3)
    refs = [(1.0 + 2.0 * i, rng.uniform(-20, 20), rng.uniform(-20, 20), rng.uniform(-10, 10),
             rng.uniform(-math.pi, math.pi)) for i in range(15)]
    last = refs[-1]
    f = fly(built[f"{kind}Helicopter"], built[f"{kind}Controller"], refs, last[0] + 25.0,
            plant={n: DEFAULTS[n] * k for n in MISMATCHED})
    i = int(round(last[0] / 0.01))
    d = math.dist(last[1:4], f.q[i, :3])
    budget = d / V_MAX + (6.0 if k == 1.0 else 10.0)
    settled = settling_time(f, last[0], 0.02 if k == 1.0 else 0.10, math.radians(1.0 if k == 1.0 else 2.0))
    assert settled <= budget, (settled, budget)
    assert limits_kept(f) and tilt(f) < math.radians(35.0)


@pytest.mark.parametrize("kind", ["", "native/"])
def test_v_max_is_the_speed_of_the_step(built, kind):
    """v_max set by the host (1.5 m/s) is the speed of a 20 m step: it settles within
    20 / 1.5 + 6 s and not before 20 / 1.5 s. The trajectory never goes faster than v_max;
    the vehicle, catching up with it after the step, by at most 0.4 m/s (1.86 m/s measured
    here, 3.21 m/s with the default 3 m/s)."""
    f = fly(built[f"{kind}Helicopter"], built[f"{kind}Controller"], [(T0, 20.0, 0, 0, 0)], T0 + 22.0,
            controller={"v_max": 1.5})
    settled = settling_time(f, T0)
    assert 20 / 1.5 < settled <= 20 / 1.5 + 6.0, settled
    assert max(f.q[:, 6]) <= 1.5 + 0.4      # u1
