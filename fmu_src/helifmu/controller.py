"""A nonlinear flight controller for the helicopter of :mod:`helifmu.model`.

Sampled at each communication point and held in between (zero-order hold):

1. Position, per axis, PID with setpoint weight b (a 2-degree-of-freedom PID): the
   desired acceleration ``a = Kp (b r - p) + Ki xi - Kd v``, ``xi' = r - p``. With
   ``Kd = 3 lam, Kp = 3 lam^2, Ki = lam^3, b = 1/3`` the ideal loop is
   ``p = lam^2 / (s + lam)^2 r``: no overshoot.
2. Desired force ``F = m (a + g n3)``; the main rotor supplies ``F - f_TR2 f2`` (the tail
   rotor's side force is compensated), tilted at most ``tilt_max`` from n3; thrust
   ``f_MR3`` is that vector's component along the current f3.
3. Desired attitude: f3 along the rotor force (body-123: f3 does not depend on yaw, so
   roll and pitch follow from it), yaw ``q6_ref``. Attitude error on SO(3),
   ``e_R = vee(Rd^T R - R^T Rd) / 2``, taken the short way round.
4. Desired angular acceleration ``alpha = -Kp_att e_R - Kd_att w`` (yaw with its own gains),
   and eq. (34) inverted, the gyroscopic terms K45, K54 and the cross terms included:
   ``t_MR1 = K4p4 alpha1 - d_H f_TR2 - (K456 u6 + K45) u5``,
   ``t_MR2 = K5p5 alpha2 - t_TR2 - (K546 u6 + K54) u4``,
   ``f_TR2 = (K6p6 alpha3 - t_MR3 - K645 u4 u5) / d_O_TRO1``.
5. Torques the controller puts on the rotors, as models of their aerodynamic reaction:
   ``t_MR3 = -k_Q_MR f_MR3`` (main rotor drag torque, against its spin about +f3) and
   ``t_TR2 = k_Q_TR f_TR2`` (tail rotor drag torque about f2); the yaw and pitch loops
   compensate both.

Thrust, torques, tail force and tilt saturate at declared limits; the integrator stops
while thrust or tilt is saturated (anti-windup). Standard library only: it runs inside the FMU.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .model import Coefficients
from .variables import CONTROLLER, PARAMETERS

#: Controller parameters that are not vehicle parameters: gains, limits, rotor torque models.
GAINS = tuple(n for n in CONTROLLER.names("parameter") if n not in PARAMETERS)


class ControllerError(ValueError):
    """A controller parameter breaks its rule; the message names both."""


@dataclass
class Output:
    """The six Helicopter inputs, whether thrust or tilt saturated, and for inspection the
    desired angular acceleration (in F) and direction of the rotor force (in N)."""

    f_MR3: float
    t_MR1: float
    t_MR2: float
    t_MR3: float
    f_TR2: float
    t_TR2: float
    saturated: bool
    alpha: tuple = ()
    direction: tuple = ()

    def as_list(self):
        return [self.f_MR3, self.t_MR1, self.t_MR2, self.t_MR3, self.f_TR2, self.t_TR2]


def _clamp(x, limit):
    return limit if x > limit else -limit if x < -limit else x


class FlightController:
    """The control law with its parameters folded in.

    Parameters
    ----------
    **params
        Controller parameters named as in :data:`helifmu.variables.CONTROLLER`: the vehicle
        parameters it assumes (Helicopter names) and the gains and limits; missing ones take
        their defaults.

    Raises
    ------
    ControllerError, helifmu.model.ParameterError
        If a value breaks its rule.
    """

    def __init__(self, **params: float):
        p = {v.name: v.start for v in CONTROLLER if v.causality == "parameter"}
        unknown = set(params) - set(p)
        if unknown:
            raise ControllerError(f"unknown parameter(s): {', '.join(sorted(unknown))}")
        p.update(params)
        for name in GAINS:
            value = p[name]
            if not math.isfinite(value):
                raise ControllerError(f"parameter {name} = {value!r}: must be a finite number")
            if CONTROLLER[name].positive and not value > 0.0:
                raise ControllerError(f"parameter {name} = {value!r}: must be positive "
                                      f"({CONTROLLER[name].description.lower()})")
        if not 0.0 < p["tilt_max"] < math.pi / 2:
            raise ControllerError(f"parameter tilt_max = {p['tilt_max']!r}: must be between 0 and pi/2 rad")
        if p["d_O_TRO1"] == 0.0:
            raise ControllerError("parameter d_O_TRO1 = 0.0: the tail rotor needs an arm to control yaw")
        self.p = p
        self.c = Coefficients.from_parameters(**{n: p[n] for n in PARAMETERS})
        self.tan_tilt = math.tan(p["tilt_max"])

    def control(self, x, r, xi) -> Output:
        """Outputs for the measured state ``x = [q1..q6, u1..u6]``, the references
        ``r = [q1_ref, q2_ref, q3_ref, q6_ref]`` and the integrator state ``xi`` (3)."""
        p, c = self.p, self.c
        sin, cos = math.sin, math.cos
        q1, q2, q3, q4, q5, q6, u1, u2, u3, u4, u5, u6 = x
        # 1. position loop (N frame)
        b = p["b_pos"]
        kp, kd, ki = p["Kp_xy"], p["Kd_xy"], p["Ki_xy"]
        a1 = kp * (b * r[0] - q1) + ki * xi[0] - kd * u1
        a2 = kp * (b * r[1] - q2) + ki * xi[1] - kd * u2
        kp, kd, ki = p["Kp_z"], p["Kd_z"], p["Ki_z"]
        a3 = kp * (b * r[2] - q3) + ki * xi[2] - kd * u3
        # current attitude, Table 2: columns f1, f2, f3 in n components
        s4, c4, s5, c5, s6, c6 = sin(q4), cos(q4), sin(q5), cos(q5), sin(q6), cos(q6)
        R = ((c5 * c6, -c5 * s6, s5),
             (c4 * s6 + s4 * s5 * c6, c4 * c6 - s4 * s5 * s6, -s4 * c5),
             (s4 * s6 - c4 * s5 * c6, s4 * c6 + c4 * s5 * s6, c4 * c5))
        m = c.m
        F = (m * a1, m * a2, m * (a3 + c.g))
        f_TR2 = 0.0
        for _ in range(2):  # the tail force enters the rotor force it depends on: iterate once
            out = self._attitude(F, f_TR2, R, r[3], u4, u5, u6)
            f_TR2 = out.f_TR2
        return out

    def _attitude(self, F, f_TR2, R, yaw, u4, u5, u6) -> Output:
        p, c = self.p, self.c
        # 2. main rotor force: F minus the tail side force f_TR2 f2, tilt limited
        T1 = F[0] - f_TR2 * R[0][1]
        T2 = F[1] - f_TR2 * R[1][1]
        T3 = F[2] - f_TR2 * R[2][1]
        saturated = False
        T3 = max(T3, 1e-3 * c.m * c.g)
        horizontal = math.hypot(T1, T2)
        if horizontal > T3 * self.tan_tilt:
            scale = T3 * self.tan_tilt / horizontal
            T1, T2 = T1 * scale, T2 * scale
            saturated = True
        thrust = T1 * R[0][2] + T2 * R[1][2] + T3 * R[2][2]     # along the current f3
        if thrust > p["f_MR3_max"] or thrust < 0.0:
            thrust = min(max(thrust, 0.0), p["f_MR3_max"])
            saturated = True
        # 3. desired attitude: f3 along T, yaw from the reference
        n = math.sqrt(T1 * T1 + T2 * T2 + T3 * T3)
        b1, b2, b3 = T1 / n, T2 / n, T3 / n
        q5d = math.asin(b1)
        q4d = math.atan2(-b2, b3)
        s4, c4, s5, c5 = math.sin(q4d), math.cos(q4d), math.sin(q5d), math.cos(q5d)
        s6, c6 = math.sin(yaw), math.cos(yaw)
        Rd = ((c5 * c6, -c5 * s6, s5),
              (c4 * s6 + s4 * s5 * c6, c4 * c6 - s4 * s5 * s6, -s4 * c5),
              (s4 * s6 - c4 * s5 * c6, s4 * c6 + c4 * s5 * s6, c4 * c5))
        # E = Rd^T R; e_R = vee(E - E^T) / 2
        def E(i, j):
            return Rd[0][i] * R[0][j] + Rd[1][i] * R[1][j] + Rd[2][i] * R[2][j]
        e1 = 0.5 * (E(2, 1) - E(1, 2))
        e2 = 0.5 * (E(0, 2) - E(2, 0))
        e3 = 0.5 * (E(1, 0) - E(0, 1))
        if E(0, 0) + E(1, 1) < 0.0:  # yaw error beyond 90 deg: keep turning the short way
            e3 = math.copysign(1.0, e3) if e3 else 1.0
        # 4. desired angular acceleration, eq. (34) inverted
        al1 = -p["Kp_att"] * e1 - p["Kd_att"] * u4
        al2 = -p["Kp_att"] * e2 - p["Kd_att"] * u5
        al3 = -p["Kp_yaw"] * e3 - p["Kd_yaw"] * u6
        t_MR3 = -p["k_Q_MR"] * thrust                                     # rotor drag torque
        f_TR2 = _clamp((c.K6p6 * al3 - t_MR3 - c.K645 * u4 * u5) / c.d_O_TRO1, p["f_TR2_max"])
        t_TR2 = p["k_Q_TR"] * f_TR2
        t_MR1 = _clamp(c.K4p4 * al1 - c.d_H * f_TR2 - (c.K456 * u6 + c.K45) * u5, p["t_MR_max"])
        t_MR2 = _clamp(c.K5p5 * al2 - t_TR2 - (c.K546 * u6 + c.K54) * u4, p["t_MR_max"])
        return Output(thrust, t_MR1, t_MR2, t_MR3, f_TR2, t_TR2, saturated, (al1, al2, al3), (b1, b2, b3))

    def integrate(self, x, r, xi, h, saturated: bool) -> list:
        """The integrator after a step of h: ``xi + h (r - p)``, held while saturated,
        clamped to ``xi_max``."""
        if saturated:
            return list(xi)
        lim = self.p["xi_max"]
        return [_clamp(xi[i] + h * (r[i] - x[i]), lim) for i in range(3)]
