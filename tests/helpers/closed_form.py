"""Eqs. (14) and (34) with (30) as printed in the paper (and in each FMU's documentation),
written out by hand: the reference that the generated equations are tested against."""
from dataclasses import asdict

from helifmu.codegen import Equations, rhs_function
from helifmu.models.helicopter.coefficients import Coefficients
from helifmu.models.helicopter.table import INPUTS, STATES

#: (s_i = sin q_i, c_i = cos q_i). q7 is not a state here: by the constraint (15),
#: q7' = u7 = omega_MR exactly. d_q4 and d_q6 divide by cos q5; callers check the singularity.
CLOSED_FORM = Equations(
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




def closed_form_rhs(**params):
    """rhs(x, f) of the hand-written (14), (34) with the coefficients (30) of *params*."""
    return rhs_function(CLOSED_FORM.bind(asdict(Coefficients.from_parameters(**params))))
