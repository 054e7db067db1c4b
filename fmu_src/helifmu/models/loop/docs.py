"""The documentation sections of the HelicopterLoop FMU (``documentation/index.html``)."""
from __future__ import annotations

from ..sections import pre
from . import table


def sections():
    return (("The loop", pre(open_doc())),
            ("Errors", "<p>The Helicopter's and the Controller's: a parameter outside its range or breaking its "
             "rule is refused when set (a coefficient of eq. (30) that is not positive at "
             "fmi2ExitInitializationMode, the message says of which model); a step the plant cannot complete "
             "(the body-123 singularity, the integrator) is fmi2Discard and changes nothing.</p>"))


def open_doc() -> str:
    from . import model_h   # build time: the loop's C composition
    return f"{table.__doc__}\n\n{model_h.__doc__}\n\n{LOOP_TIMING}"


#: How the loop ticks (loop.h says it in C).
LOOP_TIMING = """\
Timing: the controller ticks at t_k = start + k control_period. At each tick it samples the
vehicle and the references (the inputs q1_ref, q2_ref, q3_ref, q6_ref as last set) and the
plant flies its commands to t_(k+1), as the SSP loop's Gauss-Seidel order (Controller,
Helicopter, References) does with the communication step control_period. A doStep of any
size integrates the plant up to each tick inside it. After a doStep ending at t the outputs
are the vehicle at t, the commands of the last tick before t and the errors e_qi = qi_ref
(sampled at that tick) - qi(t)."""
