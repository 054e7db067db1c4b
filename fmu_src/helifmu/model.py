"""Equations of motion of the seed paper's helicopter (Kane's method).

Fuselage F plus constant-speed main rotor MR; equation numbers are the paper's:
(6) centre of mass H_O, (14) kinematic differential equations, (30) coefficients,
(34) dynamical differential equations. This module is the one place where they are written
(:data:`EQUATIONS`, :class:`Coefficients`); every FMU variant is generated from it by
:mod:`helifmu.codegen`. Plain float arithmetic, standard library only: it runs inside the FMU.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from .codegen import Equations, rhs_function
from .variables import DEFAULTS, HELICOPTER, INPUTS, PARAMETERS, STATES

#: |cos q5| below this bound is treated as the body-123 singularity (pitch = +-90 deg).
SINGULARITY_COS = 1e-6


class ParameterError(ValueError):
    """A parameter is not finite or breaks a physical rule; the message names both."""


@dataclass(frozen=True)
class Coefficients:
    """Constants of eqs. (6), (30) and (34) computed once from the parameters."""

    m: float        # m_F + m_MR
    g: float
    d_H: float      # (6) d_O_HO3
    d_O_TRO1: float
    omega_MR: float
    K456: float
    K4p4: float
    K45: float
    K546: float
    K5p5: float
    K54: float
    K645: float
    K6p6: float

    @classmethod
    def from_parameters(cls, **params: float) -> "Coefficients":
        """Check the parameters and compute the coefficients.

        Parameters
        ----------
        **params
            Any of :data:`helifmu.variables.PARAMETERS`; missing ones take their defaults.

        Raises
        ------
        ParameterError
            If a value is not finite, a mass or inertia is not positive, or one of
            K4p4, K5p5, K6p6 is not positive.
        """
        unknown = set(params) - set(PARAMETERS)
        if unknown:
            raise ParameterError(f"unknown parameter(s): {', '.join(sorted(unknown))}")
        p = {**DEFAULTS, **params}
        for name in PARAMETERS:
            value = p[name]
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ParameterError(f"parameter {name} = {value!r}: must be a finite number")
            if HELICOPTER[name].positive and not value > 0.0:
                raise ParameterError(f"parameter {name} = {value!r}: must be positive "
                                     f"({HELICOPTER[name].description.lower()})")
        m_F, m_MR, I_MR11 = p["m_F"], p["m_MR"], p["I_MR11"]
        m = m_F + m_MR
        delta = p["d_O_FO3"] - p["d_O_MRO3"]
        md2 = m_F * m_MR * (delta * delta) / m                              # (30)
        c = cls(
            m=m,
            g=p["g"],
            d_H=(m_F * p["d_O_FO3"] + m_MR * p["d_O_MRO3"]) / m,           # (6)
            d_O_TRO1=p["d_O_TRO1"],
            omega_MR=p["omega_MR"],
            K456=p["I_F22"] - p["I_F33"] - I_MR11 + md2,                   # (30)
            K4p4=p["I_F11"] + I_MR11 + md2,
            K45=-2.0 * I_MR11 * p["omega_MR"],
            K546=p["I_F33"] - p["I_F11"] + I_MR11 - md2,
            K5p5=p["I_F22"] + I_MR11 + md2,
            K54=2.0 * I_MR11 * p["omega_MR"],
            K645=p["I_F11"] - p["I_F22"],
            K6p6=p["I_F33"] + 2.0 * I_MR11,
        )
        for name in ("K4p4", "K5p5", "K6p6"):
            value = getattr(c, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ParameterError(f"coefficient {name} = {value!r} of eq. (30): must be positive")
        return c


#: Eqs. (14) and (34), the one statement of the equations of motion that every FMU variant is
#: built from (s_i = sin q_i, c_i = cos q_i). q7 is not a state here: by the constraint (15),
#: q7' = u7 = omega_MR exactly. d_q4 and d_q6 divide by cos q5; callers check the singularity.
EQUATIONS = Equations(
    states=STATES,
    inputs=INPUTS,
    code=(
        ("s4", "sin(q4)"), ("c4", "cos(q4)"),
        ("s5", "sin(q5)"), ("c5", "cos(q5)"),
        ("s6", "sin(q6)"), ("c6", "cos(q6)"),
        ("d_q1", "u1"), ("d_q2", "u2"), ("d_q3", "u3"),                           # (14)
        ("d_q4", "(c6 * u4 - s6 * u5) / c5"),
        ("d_q5", "s6 * u4 + c6 * u5"),
        ("d_q6", "u6 - s5 * d_q4"),
        ("d_u1", "(f_MR3 * s5 - f_TR2 * c5 * s6) / m"),                            # (34)
        ("d_u2", "(f_TR2 * (c4 * c6 - s4 * s5 * s6) - f_MR3 * s4 * c5) / m"),
        ("d_u3", "(f_MR3 * c4 * c5 + f_TR2 * (s4 * c6 + c4 * s5 * s6) - m * g) / m"),
        ("d_u4", "(t_MR1 + d_H * f_TR2 + (K456 * u6 + K45) * u5) / K4p4"),
        ("d_u5", "(t_MR2 + t_TR2 + (K546 * u6 + K54) * u4) / K5p5"),
        ("d_u6", "(t_MR3 + d_O_TRO1 * f_TR2 + K645 * u4 * u5) / K6p6"),
    ),
)


def bound_equations(c: Coefficients) -> Equations:
    """:data:`EQUATIONS` with the coefficients *c* as literals."""
    return EQUATIONS.bind(asdict(c))


def make_rhs(c: Coefficients):
    """Return ``rhs(x, f) -> dx/dt`` for ``x = [q1..q6, u1..u6]`` and
    ``f = [f_MR3, t_MR1, t_MR2, t_MR3, f_TR2, t_TR2]``, with *c* folded in."""
    return rhs_function(bound_equations(c))
