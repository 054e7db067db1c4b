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
while thrust or tilt is saturated (anti-windup). The measured state, the references and the
integrals saturate at ``CONTROLLER_BOUND`` (1e9) and every parameter is bounded there, so
that no finite input makes an intermediate value NaN: the commands are finite and the
same in Python and C for every input a host can set.

The law is written once, in :func:`law` and :func:`integrate_law`, over an ``ops`` namespace
of the few operations it uses: :class:`FLOAT` evaluates it directly, and
:class:`helifmu.trace.Trace` records it as straight-line code, printed as the Python that
:class:`FlightController` runs and as the C of the native Controller (the same operations
in the same order). It therefore has no ``if``: branches are ``ops.select(condition, a, b)``
with both sides defined, and named intermediate values go through ``ops.let``.
Standard library only: it runs inside the FMU.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .model import Coefficients
from .codegen import compile_function
from .trace import Trace
from .variables import CONTROLLER, CONTROLLER_BOUND, PARAMETERS, STATES

#: Controller parameters that are not vehicle parameters: gains, limits, rotor torque models.
GAINS = tuple(n for n in CONTROLLER.names("parameter") if n not in PARAMETERS)
#: What :func:`law` returns, in order: the six Helicopter inputs, then for inspection.
LAW_OUTPUTS = ("f_MR3", "t_MR1", "t_MR2", "t_MR3", "f_TR2", "t_TR2", "saturated",
               "alpha1", "alpha2", "alpha3", "b1", "b2", "b3")


#: The references, in the order of r.
REFERENCE_NAMES = ("q1_ref", "q2_ref", "q3_ref", "q6_ref")
#: Names of the constants of :func:`constants`, in order.
CONSTANT_NAMES = (*Coefficients.formulas({n: 1.0 for n in PARAMETERS}), "tan_tilt")


class ControllerError(ValueError):
    """A controller parameter breaks its rule; the message names both."""


class FLOAT:
    """The operations of the law on floats."""

    sin, cos, tan, asin, atan2, sqrt = math.sin, math.cos, math.tan, math.asin, math.atan2, math.sqrt
    min, max = min, max

    @staticmethod
    def select(condition, a, b):
        return a if condition else b

    @staticmethod
    def let(name, value):
        return value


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


def constants(p, ops=FLOAT) -> dict:
    """What the law needs from the parameters *p* besides the gains: the coefficients of
    (6) and (30) (:meth:`helifmu.model.Coefficients.formulas`) and ``tan_tilt``."""
    return {**Coefficients.formulas(p), "tan_tilt": ops.tan(p["tilt_max"])}


def _clamp(ops, x, limit):
    return ops.min(ops.max(x, -limit), limit)


def _bounded(ops, values, name, limit=CONTROLLER_BOUND):
    return [ops.let(f"{name}{i}_b", _clamp(ops, v, limit)) for i, v in enumerate(values, 1)]


def _attitude_matrix(ops, q4, q5, q6, name):
    """Table 2: the columns f1, f2, f3 in n components, for body-123 angles."""
    s4, c4, s5, c5, s6, c6 = (ops.let(f"{n}_{name}", f(a)) for n, f, a in (
        ("s4", ops.sin, q4), ("c4", ops.cos, q4), ("s5", ops.sin, q5), ("c5", ops.cos, q5),
        ("s6", ops.sin, q6), ("c6", ops.cos, q6)))
    return ((c5 * c6, -c5 * s6, s5),
            (c4 * s6 + s4 * s5 * c6, c4 * c6 - s4 * s5 * s6, -s4 * c5),
            (s4 * s6 - c4 * s5 * c6, s4 * c6 + c4 * s5 * s6, c4 * c5))


def law(x, r, xi, p, k, ops=FLOAT) -> tuple:
    """The commands (:data:`LAW_OUTPUTS`) for the measured state ``x = [q1..q6, u1..u6]``, the
    references ``r = [q1_ref, q2_ref, q3_ref, q6_ref]``, the integrator state ``xi`` (3), the
    parameters *p* and the constants *k* (:func:`constants`)."""
    # the inputs saturate at CONTROLLER_BOUND: with the parameters' bound, no finite input
    # makes an intermediate value NaN (an inf is only ever clamped)
    x, r, xi = _bounded(ops, x, "x"), _bounded(ops, r, "r"), _bounded(ops, xi, "xi", p["xi_max"])
    q1, q2, q3, q4, q5, q6, u1, u2, u3, u4, u5, u6 = x
    let = ops.let
    # 1. position loop (N frame)
    b = p["b_pos"]
    a1 = let("a1", p["Kp_xy"] * (b * r[0] - q1) + p["Ki_xy"] * xi[0] - p["Kd_xy"] * u1)
    a2 = let("a2", p["Kp_xy"] * (b * r[1] - q2) + p["Ki_xy"] * xi[1] - p["Kd_xy"] * u2)
    a3 = let("a3", p["Kp_z"] * (b * r[2] - q3) + p["Ki_z"] * xi[2] - p["Kd_z"] * u3)
    R = tuple(tuple(let(f"R{i}{j}", e) for j, e in enumerate(row, 1))
              for i, row in enumerate(_attitude_matrix(ops, q4, q5, q6, "q"), 1))
    F = (k["m"] * a1, k["m"] * a2, k["m"] * (a3 + k["g"]))
    f_TR2 = 0.0
    for _ in range(2):  # the tail force enters the rotor force it depends on: iterate once
        out = _attitude(ops, p, k, F, f_TR2, R, r[3], u4, u5, u6)
        f_TR2 = out[4]
    return out


def _attitude(ops, p, k, F, f_TR2, R, yaw, u4, u5, u6) -> tuple:
    let, select = ops.let, ops.select
    # 2. main rotor force: F minus the tail side force f_TR2 f2, tilt limited
    T1 = let("T1", F[0] - f_TR2 * R[0][1])
    T2 = let("T2", F[1] - f_TR2 * R[1][1])
    T3 = let("T3", ops.max(F[2] - f_TR2 * R[2][1], 1e-3 * k["m"] * k["g"]))
    horizontal = let("horizontal", ops.sqrt(T1 * T1 + T2 * T2))
    scale = let("scale", ops.min(1.0, T3 * k["tan_tilt"] / ops.max(horizontal, 1e-300)))
    T1, T2 = let("T1s", T1 * scale), let("T2s", T2 * scale)
    thrust = let("thrust", T1 * R[0][2] + T2 * R[1][2] + T3 * R[2][2])     # along the current f3
    saturated = let("saturated", select(scale < 1.0, 1.0, select(thrust > p["f_MR3_max"], 1.0,
                                                                  select(thrust < 0.0, 1.0, 0.0))))
    thrust = let("f_MR3", ops.min(ops.max(thrust, 0.0), p["f_MR3_max"]))
    # 3. desired attitude: f3 along T, yaw from the reference
    n = let("n", ops.max(ops.sqrt(T1 * T1 + T2 * T2 + T3 * T3), 1e-300))   # 0 only if g = 0
    b1, b2, b3 = let("b1", T1 / n), let("b2", T2 / n), let("b3", T3 / n)
    # |b1| <= 1 but for the rounding of T1 / n: asin must not leave its domain
    Rd = _attitude_matrix(ops, ops.atan2(-b2, b3), ops.asin(_clamp(ops, b1, 1.0)), yaw, "d")

    def E(i, j):  # E = Rd^T R
        return let(f"E{i + 1}{j + 1}", Rd[0][i] * R[0][j] + Rd[1][i] * R[1][j] + Rd[2][i] * R[2][j])
    e1 = let("e1", 0.5 * (E(2, 1) - E(1, 2)))     # e_R = vee(E - E^T) / 2
    e2 = let("e2", 0.5 * (E(0, 2) - E(2, 0)))
    e3 = let("e3", 0.5 * (E(1, 0) - E(0, 1)))
    # yaw error beyond 90 deg: keep turning the short way
    e3 = let("e3s", select(E(0, 0) + E(1, 1) < 0.0, select(e3 >= 0.0, 1.0, -1.0), e3))
    # 4. desired angular acceleration, eq. (34) inverted
    al1 = let("alpha1", -p["Kp_att"] * e1 - p["Kd_att"] * u4)
    al2 = let("alpha2", -p["Kp_att"] * e2 - p["Kd_att"] * u5)
    al3 = let("alpha3", -p["Kp_yaw"] * e3 - p["Kd_yaw"] * u6)
    t_MR3 = let("t_MR3", -p["k_Q_MR"] * thrust)                                   # rotor drag torque
    f_TR2 = let("f_TR2", _clamp(ops, (k["K6p6"] * al3 - t_MR3 - k["K645"] * u4 * u5) / k["d_O_TRO1"],
                                p["f_TR2_max"]))
    t_TR2 = let("t_TR2", p["k_Q_TR"] * f_TR2)
    t_MR1 = let("t_MR1", _clamp(ops, k["K4p4"] * al1 - k["d_H"] * f_TR2 - (k["K456"] * u6 + k["K45"]) * u5,
                                p["t_MR_max"]))
    t_MR2 = let("t_MR2", _clamp(ops, k["K5p5"] * al2 - t_TR2 - (k["K546"] * u6 + k["K54"]) * u4,
                                p["t_MR_max"]))
    return thrust, t_MR1, t_MR2, t_MR3, f_TR2, t_TR2, saturated, al1, al2, al3, b1, b2, b3


def integrate_law(x, r, xi, h, saturated, p, ops=FLOAT) -> list:
    """The integrator after a step of h: ``xi + h (r - p)``, held while *saturated* (> 0),
    clamped to ``xi_max``."""
    x, r, xi = _bounded(ops, x[:3], "xq"), _bounded(ops, r[:3], "rq"), _bounded(ops, xi, "xiq", p["xi_max"])
    return [ops.select(saturated > 0.0, xi[i], _clamp(ops, xi[i] + h * (r[i] - x[i]), p["xi_max"]))
            for i in range(3)]


def trace_law():
    """:func:`law` and :func:`integrate_law` traced over the names of the inputs (``q1``..,
    ``q1_ref``.., ``xi1``.. ``xi3``, ``h``), gains and constants (:data:`CONSTANT_NAMES`).

    Returns
    -------
    trace : Trace
        The assignments of both, in order.
    outputs : tuple of str
        The names holding :data:`LAW_OUTPUTS`, then the three new integrator states.
    """
    xi_names = ("xi1", "xi2", "xi3")
    inputs = (*STATES, *REFERENCE_NAMES, *xi_names, "h", *GAINS, *CONSTANT_NAMES)
    t = Trace(reserved=inputs)
    x, r, xi = ([t.var(n) for n in names] for names in (STATES, REFERENCE_NAMES, xi_names))
    p, k = {n: t.var(n) for n in GAINS}, {n: t.var(n) for n in CONSTANT_NAMES}
    out = law(x, r, xi, p, k, t)
    new_xi = integrate_law(x, r, xi, t.var("h"), out[6], p, t)
    names = tuple(v.args[0] if v.kind == "var" else t.let(f"{n}_new", v).args[0]
                  for n, v in zip((*LAW_OUTPUTS, *xi_names), (*out, *new_xi)))
    return t, names


def _compiled_law():
    """The traced law as one Python function ``law(x, r, xi, h, P) -> (outputs, new xi)``,
    ``P`` the gains then the constants."""
    t, names = trace_law()
    src = ["def law(x, r, xi, h, P):",
           f"    {', '.join(STATES)}, = x",
           f"    {', '.join(REFERENCE_NAMES)}, = r",
           "    xi1, xi2, xi3 = xi",
           f"    {', '.join((*GAINS, *CONSTANT_NAMES))}, = P",
           *t.python(),
           f"    return ({', '.join(names[:-3])}), [{', '.join(names[-3:])}]"]
    return compile_function("\n".join(src), "law")


_LAW = _compiled_law()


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
        If a value breaks its rule (:meth:`helifmu.variables.Variable.rules`).
    """

    def __init__(self, **params: float):
        p = {v.name: v.start for v in CONTROLLER if v.causality == "parameter"}
        unknown = set(params) - set(p)
        if unknown:
            raise ControllerError(f"unknown parameter(s): {', '.join(sorted(unknown))}")
        p.update(params)
        for name in p:
            message = CONTROLLER[name].violation(p[name])
            if message:
                raise ControllerError(message)
        self.p = p
        self.c = Coefficients.from_parameters(**{n: p[n] for n in PARAMETERS})
        self.k = constants(p)
        self._P = tuple(float(v) for v in (*(p[n] for n in GAINS), *(self.k[n] for n in CONSTANT_NAMES)))

    def step(self, x, r, xi, h) -> tuple[tuple, list]:
        """:data:`LAW_OUTPUTS` for the measured state, references and integrator state (as
        :meth:`control`), and the integrator state after a step of *h*: the traced law."""
        return _LAW(x, r, xi, h, self._P)

    def control(self, x, r, xi) -> Output:
        """Outputs for the measured state ``x = [q1..q6, u1..u6]``, the references
        ``r = [q1_ref, q2_ref, q3_ref, q6_ref]`` and the integrator state ``xi`` (3)."""
        out, _ = _LAW(x, r, xi, 0.0, self._P)
        return Output(*out[:6], out[6] > 0.0, tuple(out[7:10]), tuple(out[10:13]))

    def integrate(self, x, r, xi, h, saturated: bool) -> list:
        """The integrator after a step of h: ``xi + h (r - p)``, held while saturated,
        clamped to ``xi_max``."""
        return integrate_law(x, r, xi, h, 1.0 if saturated else 0.0, self.p)
