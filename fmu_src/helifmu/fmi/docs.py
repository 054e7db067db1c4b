"""Documentation generated from the variable tables: each FMU's ``documentation/index.html``
and the Markdown variable tables of the README (``python -m helifmu.fmi.docs [MODEL ...]``)."""
from __future__ import annotations

import html
import inspect
import sys

from ..coefficients import SINGULARITY_COS
from ..variables import HELICOPTER, Table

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


def _start(v) -> str:
    return "calculated" if v.start is None else f"{v.start:g}"


def _range(v) -> str:
    return f"{v.range[0]:g} .. {v.range[1]:g}" if v.range else ""


def markdown_table(table: Table = HELICOPTER) -> str:
    """The variable table as Markdown (value reference, name, causality, variability, unit,
    start, range (min .. max), description)."""
    rows = ["| vr | name | causality | variability | unit | start | range | description |",
            "|---:|---|---|---|---|---:|---|---|"]
    for vr, v in enumerate(table):
        rows.append(f"| {vr} | `{v.name}` | {v.causality} | {v.variability} | {v.unit} | {_start(v)} "
                    f"| {_range(v)} | {v.description} |")
    return "\n".join(rows)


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


def _pre(text: str) -> str:
    return f"<pre>{html.escape(inspect.cleandoc(text))}</pre>"


def _timing():
    return ("Timing", "<p>Sampled at the start of each communication step and held over it "
            "(<code>dependencies=\"\"</code>): after doStep(t, h) the Controller outputs the commands "
            "computed from its inputs at t, for the Helicopter's step from t to t + h; the References "
            "output the values at t + h.</p>")


def helicopter_sections():
    """The Helicopter's documentation sections (both derivations)."""
    return HELICOPTER_SECTIONS


def controller_sections():
    from .. import controller
    return (("Control law", _pre(controller.__doc__)), _timing(),
            ("Errors", "<p>A NaN or infinite value: fmi2Error naming the variable. A parameter "
             "outside its range or breaking its rule (see the table): fmi2Error when it is set "
             "(the old value is kept).</p>"))


def references_sections():
    from . import hooks
    return (("Data", _pre(hooks.ReferencesHooks.__doc__)), _timing())


def sections_for(model: str):
    """The documentation sections of the FMU *model* (its descriptor names them)."""
    from .catalog import MODELS
    return globals()[MODELS[model].documentation]()


#: What a host needs, by kind of FMU.
HOST = {
    "python": """<p>This FMU runs Python code: the machine needs a Python 3 interpreter, 3.11 or
later, with its shared library (standard library only). A host that is itself a Python process
(fmpy, ecospy, libcosimpy) lends its own. Any other host (OMSimulator, fmusim, Simulink) needs
nothing set: the binary loads a libpython itself, the one of the interpreter it was built with,
else one under <code>PYTHONHOME</code>, beside a <code>python3</code> on <code>PATH</code> or on
the library path; on Windows <code>python3.dll</code> of an installed Python (or under
<code>PYTHONHOME</code>). Where it finds none, instantiation fails with one log line that says
where it looked.</p>""",
    "native": """<p>None: the binaries are C99 and need no Python; <code>sources/</code> builds
them for another platform.</p>""",
    "fmi3": """<p>An FMI 3.0 importer; nothing else: the binaries are C99 and need no Python;
<code>sources/</code> (with <code>buildDescription.xml</code>) builds them for another platform.
Besides the variables below, <code>time</code> (value reference after the last) is the
independent variable.</p>""",
}


def index_html(model_name: str, description: str, table: Table = HELICOPTER, sections=None,
               kind: str = "python") -> str:
    """The FMU's ``documentation/index.html``."""
    e = html.escape
    rows = "\n".join(
        f"<tr><td>{vr}</td><td><code>{e(v.name)}</code></td><td>{v.causality}</td>"
        f"<td>{v.variability}</td><td>{e(v.unit)}</td><td>{_start(v)}</td><td>{e(v.description)}</td></tr>"
        for vr, v in enumerate(table))
    body = "\n".join(f"<h2>{e(title)}</h2>\n{content}" for title, content in
                     (sections if sections is not None else sections_for(model_name)))
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{e(model_name)}</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto}}td,th{{padding:.2em .6em;border-bottom:1px solid #ccc;text-align:left}}pre{{background:#f6f6f6;padding:1em}}</style>
</head><body>
<h1>{e(model_name)}</h1>
<p>{e(description)}.</p>
{body}
<h2>Variables</h2>
<table><tr><th>vr</th><th>name</th><th>causality</th><th>variability</th><th>unit</th><th>start</th><th>description</th></tr>
{rows}
</table>
<h2>Host requirements</h2>
{HOST[kind]}
</body></html>
"""


def _tables() -> dict:
    """The variable tables by the first model of the catalog that has each (HelicopterNE
    shares the Helicopter's)."""
    from .catalog import MODELS
    tables = {}
    for name, model in MODELS.items():
        if all(model.table is not t for t in tables.values()):
            tables[name] = model.table
    return tables


TABLES = _tables()


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m helifmu.fmi.docs",
                                 description="Print the variable tables of the FMUs as Markdown (the README's).")
    ap.add_argument("models", nargs="*", metavar="MODEL",
                    help=f"whose table: {', '.join(TABLES)} (default: Helicopter)")
    models = ap.parse_args(argv).models or ["Helicopter"]
    unknown = [m for m in models if m not in TABLES]
    if unknown:
        ap.error(f"unknown model(s) {', '.join(unknown)}: choose from {', '.join(TABLES)}")
    for name in models:
        sys.stdout.write(markdown_table(TABLES[name]) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
