"""Physics of the Helicopter FMU, through fmpy, against results that do not come from its code:
closed forms, conservation laws and an independent Newton–Euler model."""
from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import simulate_fmu

from helifmu.models.helicopter.table import HELICOPTER, DEFAULTS, STATES
from tests.helpers import REPO
from tests.helpers.reference import NewtonEuler, angle_difference, rotation_body123

G = DEFAULTS["g"]
M = DEFAULTS["m_F"] + DEFAULTS["m_MR"]


def test_free_fall_closed_form(helicopter_fmu):
    """Zero inputs: q3 = q3_0 - g t^2 / 2 and the attitude stays as it started."""
    start = {"q1": 1.0, "q2": -2.0, "q3": 10.0, "q4": 0.1, "q5": -0.2, "q6": 0.3}
    res = simulate_fmu(helicopter_fmu, stop_time=5.0, output_interval=0.01,
                       start_values=start, relative_tolerance=1e-8)
    t = res["time"]
    np.testing.assert_allclose(res["q3"], 10.0 - G * t ** 2 / 2, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res["u3"], -G * t, rtol=0, atol=1e-9)
    for name in ("q1", "q2", "q4", "q5", "q6"):
        np.testing.assert_allclose(res[name], start[name], rtol=0, atol=1e-12)
    # q7 advances at omega_MR, u7 = omega_MR
    np.testing.assert_allclose(res["q7"], DEFAULTS["omega_MR"] * t, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(res["u7"], DEFAULTS["omega_MR"])


def test_hover_holds_position(helicopter_fmu):
    """f_MR3 = m g at level attitude keeps H_O where it is."""
    inputs = np.array([(0.0, M * G)], dtype=[("time", float), ("f_MR3", float)])
    res = simulate_fmu(helicopter_fmu, stop_time=10.0, output_interval=0.01, input=inputs,
                       start_values={"q1": 3.0, "q2": 4.0, "q3": 5.0, "q6": 1.0})
    for name, value in {"q1": 3.0, "q2": 4.0, "q3": 5.0, "q4": 0, "q5": 0, "q6": 1.0}.items():
        np.testing.assert_allclose(res[name], value, atol=1e-9)


def test_thrust_tilted_accelerates_sideways(helicopter_fmu):
    """Hover thrust at a constant roll q4: u2' = -f_MR3 sin q4 cos q5 / m (eq. 34 by hand)."""
    q4 = 0.2
    inputs = np.array([(0.0, M * G)], dtype=[("time", float), ("f_MR3", float)])
    res = simulate_fmu(helicopter_fmu, stop_time=2.0, output_interval=0.01, input=inputs,
                       start_values={"q4": q4}, relative_tolerance=1e-9)
    t = res["time"]
    np.testing.assert_allclose(res["u2"], -G * math.sin(q4) * t, atol=1e-8)
    np.testing.assert_allclose(res["u3"], G * (math.cos(q4) - 1) * t, atol=1e-8)


def _angular_momentum_N(p, q, u):
    """Angular momentum of both bodies about H_O, in N components, from first principles."""
    m_F, m_MR = p["m_F"], p["m_MR"]
    d_H = (m_F * p["d_O_FO3"] + m_MR * p["d_O_MRO3"]) / (m_F + m_MR)
    pa = m_F * (p["d_O_FO3"] - d_H) ** 2 + m_MR * (p["d_O_MRO3"] - d_H) ** 2
    u4, u5, u6 = u
    H_F = np.array([(p["I_F11"] + p["I_MR11"] + pa) * u4,
                    (p["I_F22"] + p["I_MR11"] + pa) * u5,
                    p["I_F33"] * u6 + 2 * p["I_MR11"] * (u6 + p["omega_MR"])])
    return rotation_body123(*q) @ H_F


def _kinetic_energy(p, v, u):
    m_F, m_MR = p["m_F"], p["m_MR"]
    d_H = (m_F * p["d_O_FO3"] + m_MR * p["d_O_MRO3"]) / (m_F + m_MR)
    pa = m_F * (p["d_O_FO3"] - d_H) ** 2 + m_MR * (p["d_O_MRO3"] - d_H) ** 2
    u4, u5, u6 = u
    return 0.5 * ((m_F + m_MR) * float(np.dot(v, v)) + (p["I_F11"] + p["I_MR11"] + pa) * u4 ** 2
                  + (p["I_F22"] + p["I_MR11"] + pa) * u5 ** 2 + p["I_F33"] * u6 ** 2
                  + 2 * p["I_MR11"] * (u6 + p["omega_MR"]) ** 2)


@pytest.mark.parametrize("axisymmetric", [False, True])
def test_torque_free_conservation(instance, axisymmetric):
    """No forces, no torques, rotor spinning: angular momentum about H_O (in N) is conserved.

    Kinetic energy: the motor that holds omega_MR constant does work P = omega_MR * tau3,
    tau3 = 2 I_MR11 u6'. With I_F11 = I_F22 (u6' = 0) the kinetic energy itself is
    conserved; in general T - 2 I_MR11 omega_MR u6 is.
    """
    p = dict(DEFAULTS, g=0.0, d_O_FO3=-0.05)
    if axisymmetric:
        p["I_F22"] = p["I_F11"]
    start = dict(u1=0.3, u2=-0.2, u3=0.1, u4=0.8, u5=-0.6, u6=1.5, q4=0.2, q5=-0.3, q6=0.4)
    heli = instance().init(tolerance=1e-10, **p, **start)
    H0 = _angular_momentum_N(p, [0.2, -0.3, 0.4], [0.8, -0.6, 1.5])
    T0 = _kinetic_energy(p, [0.3, -0.2, 0.1], [0.8, -0.6, 1.5])
    E0 = T0 - 2 * p["I_MR11"] * p["omega_MR"] * 1.5
    H_scale = float(np.linalg.norm(H0))
    worst_H = worst_E = worst_T = 0.0
    for _ in range(300):
        heli.step(0.01)
        q4, q5, q6, v1, v2, v3, u4, u5, u6 = heli.get("q4", "q5", "q6", "u1", "u2", "u3", "u4", "u5", "u6")
        H = _angular_momentum_N(p, [q4, q5, q6], [u4, u5, u6])
        T = _kinetic_energy(p, [v1, v2, v3], [u4, u5, u6])
        worst_H = max(worst_H, float(np.linalg.norm(H - H0)) / H_scale)
        worst_E = max(worst_E, abs(T - 2 * p["I_MR11"] * p["omega_MR"] * u6 - E0) / T0)
        worst_T = max(worst_T, abs(T - T0) / T0)
    assert worst_H < 1e-8
    assert worst_E < 1e-8
    if axisymmetric:
        assert worst_T < 1e-8
    else:
        assert worst_T > 1e-6  # the motor's work is visible: this check can tell the two apart


def _random_case(rng):
    p = dict(
        m_F=rng.uniform(5, 10), m_MR=rng.uniform(0.3, 1.0),
        I_F11=rng.uniform(0.1, 0.3), I_F22=rng.uniform(0.25, 0.45), I_F33=rng.uniform(0.2, 0.4),
        I_MR11=rng.uniform(0.03, 0.08), d_O_FO3=rng.uniform(-0.1, 0.05),
        d_O_MRO3=rng.uniform(0.15, 0.3), d_O_TRO1=rng.uniform(-1.1, -0.7),
        omega_MR=rng.uniform(120, 200), g=9.81)
    q0 = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-0.3, 0.3, 3)])
    u0 = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-0.5, 0.5, 3)])
    return p, q0, u0


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_agrees_with_newton_euler_rotation_matrix_model(instance, seed):
    """Random parameters, states and piecewise-constant inputs, 5 s of forced flight with the
    rotor's gyroscopic coupling: at tolerance 1e-10 the FMU agrees with the Newton–Euler
    rotation-matrix model integrated at 1e-13 to about 1e-7."""
    rng = np.random.default_rng(seed)
    p, q0, u0 = _random_case(rng)
    m = p["m_F"] + p["m_MR"]
    dt, n = 0.05, 100
    inputs = np.column_stack([
        m * p["g"] * rng.uniform(0.9, 1.1, n), rng.uniform(-0.3, 0.3, (n, 3)),
        rng.uniform(-2, 2, n), rng.uniform(-0.2, 0.2, n)])
    ref = NewtonEuler(**p).simulate(q0, u0, inputs, dt)
    assert np.all(np.abs(ref[:, 4]) < 1.3), "reference case must stay clear of the singularity"

    heli = instance().init(tolerance=1e-10, **p, **dict(zip(STATES, [*q0, *u0])))
    names = ["f_MR3", "t_MR1", "t_MR2", "t_MR3", "f_TR2", "t_TR2"]
    got = [heli.get(*STATES)]
    for f in inputs:
        heli.set(**dict(zip(names, f)))
        heli.step(dt)
        got.append(heli.get(*STATES))
    got = np.array(got)
    err = np.abs(got - ref)
    err[:, 3:6] = np.abs(angle_difference(got[:, 3:6], ref[:, 3:6]))
    assert err.max() < 2e-7, f"max deviation {err.max():.3g} in state {STATES[err.max(0).argmax()]}"
    # The case is not trivial: attitude and rates moved well away from the start.
    assert np.ptp(ref[:, 9:12], axis=0).max() > 0.2


@pytest.mark.parametrize("model", ["Helicopter", "HelicopterNE"])
def test_reproduces_the_reference_result_shipped_in_models(built, model):
    """models/Helicopter_ref.csv (the independent model at 1e-13, see tests/helpers/reference.py):
    what an importer should get with the scenario of Helicopter_ref.md; a plain header
    (MATLAB's readtable, OpenModelica's CSV reader) and every output of the FMU."""
    from tests.helpers.reference import REFERENCE_INPUTS, REFERENCE_START

    ref_path = REPO / "models" / "Helicopter_ref.csv"
    assert ref_path.read_text().splitlines()[0] == "time," + ",".join(HELICOPTER.names("output"))
    ref = np.genfromtxt(ref_path, delimiter=",", names=True)
    names = [("time", float)] + [(n, float) for n in REFERENCE_INPUTS]
    inputs = np.array([(0.0, *REFERENCE_INPUTS.values()), (5.0, *REFERENCE_INPUTS.values())], dtype=names)
    res = simulate_fmu(built[model], stop_time=5.0, output_interval=0.01, start_values=REFERENCE_START,
                       input=inputs, relative_tolerance=1e-10)
    for name in HELICOPTER.names("output"):
        np.testing.assert_allclose(res[name], ref[name], rtol=0, atol=2e-7, err_msg=name)
