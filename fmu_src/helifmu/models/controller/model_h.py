"""``model.h`` of the Controller FMU (build time): the tables and rules from the variable
table, then for a native FMU :func:`helifmu.models.controller.controller.law` traced
(:mod:`helifmu.trace`) and printed as C, the same straight-line code the Python Controller
runs, and its hand-written hooks ``controller.h``; for a Python FMU the hooks that call its
Python class (``python.h``, :mod:`helifmu.models.controller.hooks`).
"""
from __future__ import annotations

from ...trace import Trace
from ..header import c_array, check_parameters, check_state, end, read_names, tables
from ..helicopter.coefficients import Coefficients
from ..helicopter.table import PARAMETERS, STATES
from .controller import CONSTANT_NAMES, LAW_OUTPUTS, REFERENCE_NAMES, STATE_NAMES, constants, trace_law
from .table import CONTROLLER


def model_h(kind: str, identifier: str, guid: str, tolerance: float, table=CONTROLLER, data=None, python=None) -> str:
    """model.h of the Controller."""
    vr = table.vr
    params = table.names("parameter")
    law, names = trace_law()
    k_trace = Trace()
    k = constants({n: k_trace.var(n) for n in params}, k_trace)
    commands = LAW_OUTPUTS[:6]
    lines = tables(table, identifier, guid, tolerance, "helifmu.models.controller.controller.law, traced")
    lines += check_parameters(table, [(n, k[n].print(1)) for n in Coefficients.POSITIVE])
    lines += check_state()
    if kind == "python":
        return "\n".join([*lines, *end(kind, "", python)])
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
              "/* the control law traced from helifmu.models.controller.controller.law: out = the commands, saturated,",
              "   alpha1..3, b1..b3, ad1..ad3, then the state after a step of h */",
              "static void control_law(const double *v, const double *w, double h, double *out)", "{"]
    lines += read_names(table, (*STATES, *REFERENCE_NAMES, *(n for n in params if n not in PARAMETERS)))
    lines += [f"    const double {n} = w[{i}];" for i, n in enumerate(STATE_NAMES)]
    lines += [f"    const double {n} = w[N_STATE + {i}];" for i, n in enumerate(CONSTANT_NAMES)]
    lines += law.c()
    lines += [f"    out[{i}] = {n};" for i, n in enumerate(names)]
    lines += [f"    (void){n};" for n in (*(t for t, _ in law.assignments), *CONSTANT_NAMES, "h")]
    return "\n".join([*lines, "}", "", *end(kind, "controller.h", python)])
