"""The coefficients (30) of the seed paper's helicopter and the parameters' rules.

Fuselage F plus constant-speed main rotor MR; equation numbers are the paper's:
(6) centre of mass H_O, (14) kinematic differential equations, (30) coefficients,
(34) dynamical differential equations. The equations of motion are derived symbolically
(:mod:`helifmu.derivation`, Kane's method as in the paper, and Newton–Euler) and generated
into :mod:`helifmu.generated`; this module binds them to parameters and checks the
parameters' rules with the coefficients (30). Standard library only: it runs inside the FMU.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ...codegen import Equations, rhs_function
from ...equations import load
from .table import DEFAULTS, HELICOPTER, PARAMETERS

#: |cos q5| below this bound is treated as the body-123 singularity (pitch = +-90 deg).
SINGULARITY_COS = 1e-6

# Why a step is discarded: printf formats shared by the Python and the C integrator, so
# that both kinds of FMU say the same (helifmu.models.helicopter.model_h writes them into
# model.h; the integrator's own, MESSAGE_STEP_FLOOR and MESSAGE_MAX_STEPS, are in
# helifmu.integrator).
#: The pitch reached the singularity: % (q5, SINGULARITY_COS).
MESSAGE_SINGULARITY = ("pitch q5 = %.9g rad reached the body-123 singularity (|cos q5| < %g): "
                       "the kinematic equations (14) divide by cos q5")
#: A state at the singularity: % (repr of q5, SINGULARITY_COS).
MESSAGE_AT_SINGULARITY = "q5 = %s rad is at the body-123 singularity (|cos q5| < %g)"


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

    @staticmethod
    def formulas(p) -> dict:
        """The coefficients from the parameters *p* (a mapping by name): arithmetic only, so
        that sympy symbols give the expressions that the native Controller is generated from."""
        m_F, m_MR, I_MR11 = p["m_F"], p["m_MR"], p["I_MR11"]
        m = m_F + m_MR
        delta = p["d_O_FO3"] - p["d_O_MRO3"]
        md2 = m_F * m_MR * (delta * delta) / m                              # (30)
        return dict(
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

    #: The coefficients that must be positive: the mass matrix' diagonal of (34).
    POSITIVE = ("K4p4", "K5p5", "K6p6")

    @classmethod
    def from_parameters(cls, **params: float) -> "Coefficients":
        """Check the parameters and compute the coefficients.

        Parameters
        ----------
        **params
            Any of :data:`helifmu.models.helicopter.table.PARAMETERS`; missing ones take their defaults.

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
            message = HELICOPTER[name].violation(p[name])
            if message:
                raise ParameterError(message)
        c = cls(**cls.formulas(p))
        for name in cls.POSITIVE:
            value = getattr(c, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ParameterError(f"coefficient {name} = {value!r} of eq. (30): must be positive")
        return c


def bound_equations(params: dict | None = None, derivation: str = "kane") -> Equations:
    """The generated equations of *derivation* (:mod:`helifmu.equations`) for the parameters
    *params* (missing ones take their defaults), checked by :class:`Coefficients` first."""
    p = {**DEFAULTS, **(params or {})}
    Coefficients.from_parameters(**p)
    return load(derivation).bind(p)


def make_rhs(params: dict | None = None, derivation: str = "kane"):
    """Return ``rhs(x, f) -> dx/dt`` for ``x = [q1..q6, u1..u6]`` and
    ``f = [f_MR3, t_MR1, t_MR2, t_MR3, f_TR2, t_TR2]``, eqs. (14) and (34)."""
    return rhs_function(bound_equations(params, derivation))
