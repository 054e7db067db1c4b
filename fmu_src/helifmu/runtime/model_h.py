"""``model.h`` of each FMU (build time): the tables and rules from the variable table, then
for a native FMU what is generated for that model and its hand-written hooks
(``helicopter.h``, ``controller.h``, ``references.h``), for a Python FMU the hooks that call
its Python class (``python.h``, :mod:`helifmu.fmi.hooks`).

- Helicopter: (14) and (34) as the C99 printing of the generated derivation, the same code
  the Python FMU runs (:mod:`helifmu.derivation.generate`).
- Controller: :func:`helifmu.controller.law` traced (:mod:`helifmu.trace`) and printed as C,
  the same straight-line code the Python Controller runs.
- References: the rows of the reference CSV, compiled in.
"""
from __future__ import annotations

import importlib

from ..controller import CONSTANT_NAMES, LAW_OUTPUTS, REFERENCE_NAMES, STATE_NAMES, constants, trace_law
from ..equations import load
from ..coefficients import (MESSAGE_AT_SINGULARITY, MESSAGE_MAX_STEPS, MESSAGE_SINGULARITY, MESSAGE_STEP_FLOOR,
                     SINGULARITY_COS, Coefficients)
from ..trace import Trace
from ..variables import CONTROLLER, HELICOPTER, INPUTS, PARAMETERS, REFERENCES, STATES
from .header import c_array, c_string, check_parameters, check_state, read_names, tables

#: The kinds of FMU: C hooks compiled in, or the hooks of a Python class.
KINDS = ("native", "python")


def _end(kind: str, hooks: str, python: tuple | None) -> list[str]:
    """The tail of model.h: the native hooks header, or the Python class's hooks."""
    if kind == "native":
        return [f'#include "{hooks}"', "", "#endif", ""]
    cls, tag, n_internal, library = python
    return [f"#define N_INTERNAL {n_internal}", f"#define PY_CLASS {c_string(cls)}",
            f"#define PY_TAG {c_string(tag)}", f"#define PY_LIBRARY {c_string(library)}  /* the build's libpython */",
            '#include "python.h"', "", "#endif", ""]


def helicopter(kind: str, identifier: str, guid: str, tolerance: float, derivation: str = "kane", python=None,
               table=HELICOPTER) -> str:
    """model.h of the Helicopter (*derivation* ``kane`` or ``newton_euler``); *python* is
    ``(class, tag, n_internal)`` for a Python FMU; a *table* with state derivatives makes
    it Model Exchange too (the states, derivatives and the Jacobian of the derivation)."""
    load(derivation)
    gen = importlib.import_module(f"{__package__.rsplit('.', 1)[0]}.generated.{derivation}")
    vr = table.vr
    consts = [t for t, _ in gen.C_CONSTANTS]
    lines = tables(table, identifier, guid, tolerance, f"the {derivation} derivation (helifmu.generated.{derivation})")
    lines += [f"#define N_X {len(STATES)}", f"#define N_U {len(INPUTS)}",
              f"#define N_CONSTANTS {max(len(consts), 1)}", f"#define Q5_INDEX {STATES.index('q5')}",
              f"#define VR_Q5 {vr('q5')}", f"#define VR_Q7 {vr('q7')}", f"#define VR_U7 {vr('u7')}",
              f"#define VR_OMEGA_MR {vr('omega_MR')}", f"#define SINGULARITY_COS {SINGULARITY_COS!r}",
              f"#define MESSAGE_SINGULARITY {c_string(MESSAGE_SINGULARITY)}",
              f"#define MESSAGE_STEP_FLOOR {c_string(MESSAGE_STEP_FLOOR)}",
              f"#define MESSAGE_MAX_STEPS {c_string(MESSAGE_MAX_STEPS % 100000)}",
              c_array("unsigned", "X_VR", (vr(n) for n in STATES)),
              c_array("unsigned", "U_VR", (vr(n) for n in INPUTS)), ""]
    lines += check_parameters(table, gen.C_CHECKS)   # K4p4, K5p5, K6p6: the mass matrix' diagonal
    # the body-123 singularity of (14): no state may be at it
    lines += check_state(f"fabs(cos(v[{vr('q5')}])) >= {SINGULARITY_COS!r}", MESSAGE_AT_SINGULARITY,
                         [f"v[{vr('q5')}]"], [repr(SINGULARITY_COS)])
    if kind == "python":
        return "\n".join([*lines, *_end(kind, "", python)])
    if any(v.derivative for v in table):
        lines += model_exchange(table, gen)
    lines += ["static void model_constants(const double *v, double *k)", "{", *read_names(table, PARAMETERS)]
    for i, (t, expr) in enumerate(gen.C_CONSTANTS):
        lines += [f"    const double {t} = {expr};", f"    k[{i}] = {t};"]
    lines += ["    (void)k;" if not consts else "", "}", "",
              "/* (14) and (34), generated with common-subexpression elimination */",
              "static void model_rhs(const double *x, const double *f, const double *k, double *dx)", "{"]
    lines += [f"    const double {n} = x[{i}];" for i, n in enumerate(STATES)]
    lines += [f"    const double {n} = f[{i}];" for i, n in enumerate(INPUTS)]
    lines += [f"    const double {t} = k[{i}];" for i, t in enumerate(consts)]
    lines += [f"    const double {t} = {expr};" for t, expr in gen.C_CODE]
    lines += [f"    dx[{i}] = d_{n};" for i, n in enumerate(STATES)]
    lines += [f"    (void){n};" for n in (*STATES, *INPUTS)]
    return "\n".join([*lines, "}", "", *_end(kind, "helicopter.h", python)])


def model_exchange(table, gen) -> list[str]:
    """The Model Exchange part of a native Helicopter's model.h: the continuous states in
    the order of their derivatives in the table, the state of the integrator (STATES) each
    is, the knowns of the Jacobian (STATES, then INPUTS) and model_jacobian, the derivation's
    Jacobian at the values v, one entry per element of its pattern."""
    vr = table.vr
    derivatives = [v for v in table if v.derivative]
    knowns = (*STATES, *INPUTS)
    pattern = gen.JACOBIAN_PATTERN
    lines = ["/* Model Exchange: the continuous states, their derivatives and the Jacobian */",
             "#define MODEL_EXCHANGE 1", f"#define N_STATES {len(derivatives)}",
             c_array("unsigned", "STATE_VR", (vr(v.derivative) for v in derivatives)),
             c_array("unsigned", "DERIVATIVE_VR", (vr(v.name) for v in derivatives)),
             c_array("int", "STATE_ROW", (STATES.index(v.derivative) if v.derivative in STATES else -1
                                          for v in derivatives)),
             c_array("int", "DERIVED", (int(v.causality == "local") for v in table)),
             f"#define N_KNOWN {len(knowns)}", c_array("unsigned", "KNOWN_VR", (vr(n) for n in knowns)),
             f"#define N_JACOBIAN {len(pattern)}",
             c_array("int", "J_ROW", (r for r, _ in pattern)), c_array("int", "J_COL", (c for _, c in pattern)), "",
             "/* the Jacobian of (14) and (34) by STATES, then INPUTS: J[k] at (J_ROW[k], J_COL[k]) */",
             "static void model_jacobian(const double *v, double *J)", "{",
             *read_names(table, (*STATES, *INPUTS, *PARAMETERS))]
    lines += [f"    const double {t} = {e};" for t, e in gen.C_JACOBIAN]
    lines += [f"    J[{k}] = J{r}_{c};" for k, (r, c) in enumerate(pattern)]
    return lines + ["}", ""]


def controller(kind: str, identifier: str, guid: str, tolerance: float, python=None) -> str:
    """model.h of the Controller."""
    table, vr = CONTROLLER, CONTROLLER.vr
    params = table.names("parameter")
    law, names = trace_law()
    k_trace = Trace()
    k = constants({n: k_trace.var(n) for n in params}, k_trace)
    commands = LAW_OUTPUTS[:6]
    lines = tables(table, identifier, guid, tolerance, "helifmu.controller.law, traced")
    lines += check_parameters(table, [(n, k[n].print(1)) for n in Coefficients.POSITIVE])
    lines += check_state()
    if kind == "python":
        return "\n".join([*lines, *_end(kind, "", python)])
    lines += [f"#define N_CONSTANTS {len(CONSTANT_NAMES)}", f"#define N_STATE {len(STATE_NAMES)}",
              "#define N_INTERNAL (N_STATE + N_CONSTANTS) /* the state " + " ".join(STATE_NAMES)
              + ", then the constants */",
              f"#define N_LAW {len(names)}", f"#define N_COMMANDS {len(commands)}",
              f"#define LAW_SATURATED {LAW_OUTPUTS.index('saturated')}",
              c_array("unsigned", "COMMAND_VR", (vr(n) for n in commands)),
              c_array("unsigned", "SHAPER_START_VR", (vr(n) for n in (*STATES[:3], *STATES[6:9]))), ""]
    lines += ["/* the constants of (6), (30) and tan(tilt_max) */",
              "static void model_constants(const double *v, double *k)", "{", *read_names(table, params)]
    lines += [f"    k[{i}] = {k[n].print(1)}; /* {n} */" for i, n in enumerate(CONSTANT_NAMES)]
    lines += ["}", "",
              "/* the control law traced from helifmu.controller.law: out = the commands, saturated,",
              "   alpha1..3, b1..b3, ad1..ad3, then the state after a step of h */",
              "static void control_law(const double *v, const double *w, double h, double *out)", "{"]
    lines += read_names(table, (*STATES, *REFERENCE_NAMES, *(n for n in params if n not in PARAMETERS)))
    lines += [f"    const double {n} = w[{i}];" for i, n in enumerate(STATE_NAMES)]
    lines += [f"    const double {n} = w[N_STATE + {i}];" for i, n in enumerate(CONSTANT_NAMES)]
    lines += law.c()
    lines += [f"    out[{i}] = {n};" for i, n in enumerate(names)]
    lines += [f"    (void){n};" for n in (*(t for t, _ in law.assignments), *CONSTANT_NAMES, "h")]
    return "\n".join([*lines, "}", "", *_end(kind, "controller.h", python)])


def references(kind: str, identifier: str, guid: str, tolerance: float, times, rows, source: str, python=None) -> str:
    """model.h of the References: for a native FMU the rows of *source* compiled in (a Python
    FMU reads them from its resources)."""
    table, vr = REFERENCES, REFERENCES.vr
    outputs = table.names("output")
    lines = tables(table, identifier, guid, tolerance, f"the rows of {source}")
    lines += [*check_parameters(table), *check_state()]
    if kind == "python":
        return "\n".join([*lines, *_end(kind, "", python)])
    lines += [f"#define N_ROWS {len(times)}", f"#define N_REFS {len(outputs)}",
              c_array("unsigned", "REF_VR", (vr(n) for n in outputs)),
              c_array("double", "ROW_TIMES", map(repr, map(float, times))),
              f"static const double ROWS[][N_REFS] = {{{', '.join('{' + ', '.join(map(repr, map(float, r))) + '}' for r in rows)}}};",
              ""]
    return "\n".join([*lines, *_end(kind, "references.h", python)])
