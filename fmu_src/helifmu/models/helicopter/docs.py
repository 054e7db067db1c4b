"""The documentation sections of the Helicopter and HelicopterNE FMUs (``documentation/index.html``)."""
from __future__ import annotations

import html

from .coefficients import SINGULARITY_COS

#: The equations as the FMU implements them (paper numbering), for people to read.
EQUATIONS = """\
(6)  d_H = (m_F d_O_FO3 + m_MR d_O_MRO3) / (m_F + m_MR)        centre of mass H_O along f3

(14) q1' = u1    q2' = u2    q3' = u3
     q4' = (c6 u4 - s6 u5) / c5
     q5' = s6 u4 + c6 u5
     q6' = u6 - s5 (c6 u4 - s6 u5) / c5
     q7' = u7 = omega_MR                                           (motion constraint (15))

(30) md2  = m_F m_MR (d_O_FO3 - d_O_MRO3)^2 / (m_F + m_MR)
     K456 = I_F22 - I_F33 - I_MR11 + md2     K4p4 = I_F11 + I_MR11 + md2     K45 = -2 I_MR11 omega_MR
     K546 = I_F33 - I_F11 + I_MR11 - md2     K5p5 = I_F22 + I_MR11 + md2     K54 =  2 I_MR11 omega_MR
     K645 = I_F11 - I_F22                    K6p6 = I_F33 + 2 I_MR11

(34) m u1'    = f_MR3 s5 - f_TR2 c5 s6                                m = m_F + m_MR
     m u2'    = f_TR2 (c4 c6 - s4 s5 s6) - f_MR3 s4 c5
     m u3'    = f_MR3 c4 c5 + f_TR2 (s4 c6 + c4 s5 s6) - m g
     K4p4 u4' = t_MR1 + d_H f_TR2 + (K456 u6 + K45) u5
     K5p5 u5' = t_MR2 + t_TR2 + (K546 u6 + K54) u4
     K6p6 u6' = t_MR3 + d_O_TRO1 f_TR2 + K645 u4 u5

s_i = sin q_i, c_i = cos q_i."""


#: What each FMU's documentation says besides its variable table: (title, HTML) sections.
HELICOPTER_SECTIONS = (
    ("Behaviour", """<p>FMI 2.0 co-simulation. Inputs are held constant over each communication
step; inside a step the states are integrated by an adaptive Dormand&ndash;Prince 5(4) method
whose relative (and absolute) tolerance is the one given to fmi2SetupExperiment, else the
DefaultExperiment's. Start values of the outputs q1&hellip;q7, u1&hellip;u6 are the initial
conditions.</p>"""),
    ("Errors", f"""<ul>
<li>A call that FMI 2.0 does not allow in the instance's state (say fmi2DoStep after
fmi2Terminate): fmi2Error, naming the function and the state. A refused call changes
nothing.</li>
<li>A NaN or infinite value set for any variable, a value reference out of range, a fixed
parameter or start value set after initialization: fmi2Error, naming the variable.</li>
<li>A parameter outside its range (min .. max in the table and modelDescription.xml) or
breaking its rule (masses and inertias positive): fmi2Error when it is set, naming the
parameter and the rule; K4p4, K5p5, K6p6 not positive, or an initial pitch at the
singularity: fmi2Error at fmi2ExitInitializationMode (fix it and exit again).</li>
<li>A step past the stopTime of fmi2SetupExperiment: fmi2Error.</li>
<li>A communication step size that is not positive, or a communication point that is not
the FMU's time (a gap or an overlap): fmi2Error.</li>
<li>|cos q5| &lt; {SINGULARITY_COS:g} (pitch &plusmn;90&deg;, the body-123 singularity of eq. (14)), or a
step the integrator cannot complete, or an output that would not be finite: fmi2Discard; the
FMU stays at the start of the step and asks to be terminated
(fmi2GetBooleanStatus(fmi2Terminated) is true); fmi2SetFMUstate rolls back.</li>
<li>An FMU state that is not one of this FMU's (freed, another FMU's, bytes that are not a
state or hold values that cannot be): fmi2Error.</li>
</ul>"""),
    ("Equations", """<p>Sandino, Bejar, Ollero, &ldquo;Tutorial for the application of Kane&rsquo;s
Method to model a small-size helicopter&rdquo;, RED-UAS 2011. Frames N (inertial, n3 up), F
(fuselage, body-123 angles q4, q5, q6) and MR (rotor, q7 about f3).</p>
<pre>""" + html.escape(EQUATIONS) + "</pre>"),
)


def sections():
    """The Helicopter's documentation sections (both derivations)."""
    return HELICOPTER_SECTIONS
