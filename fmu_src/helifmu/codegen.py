"""Straight-line Python code from equations written as assignments.

The equations of a model are a sequence of ``(target, expression)`` pairs over named states,
inputs and constants (this is also the form that a symbolic derivation with
common-subexpression elimination produces). From that one source, this module writes
Python functions with the constants inlined as float literals: a right-hand side
``rhs(x, f)``, and :mod:`helifmu.integrator` fuses it into its Runge–Kutta step.
Standard library only: it runs inside the FMU.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

_NAME = re.compile(r"\b[A-Za-z_]\w*\b")
#: The functions generated code may call (the equations of motion, the traced control law).
FUNCTIONS = {"sin": math.sin, "cos": math.cos, "tan": math.tan, "sqrt": math.sqrt, "asin": math.asin,
             "atan2": math.atan2}


@dataclass(frozen=True)
class Equations:
    """Assignments that compute ``d_<state>`` for every state.

    Parameters
    ----------
    states, inputs : tuple of str
        Names of the state vector x and the input vector f, in order.
    code : tuple of (str, str)
        ``(target, expression)`` in evaluation order; targets ``d_<state>`` are the
        derivatives, others are temporaries.
    constants : tuple of (str, str)
        Assignments that depend on parameters only, evaluated once by :meth:`bind`.
    """

    states: tuple[str, ...]
    inputs: tuple[str, ...]
    code: tuple[tuple[str, str], ...]
    constants: tuple[tuple[str, str], ...] = ()

    def __post_init__(self):
        targets = {t for t, _ in self.code}
        missing = [s for s in self.states if f"d_{s}" not in targets]
        if missing:
            raise ValueError(f"no equation for d_{missing[0]}")

    def read(self) -> set[str]:
        """Names that the expressions read."""
        return {n for _, e in self.code for n in _NAME.findall(e)}

    def bind(self, parameters: dict[str, float]) -> "Equations":
        """The same equations for the given *parameters*: the :attr:`constants` (assignments
        that depend on parameters only) are evaluated once, and every parameter or constant
        in :attr:`code` becomes a float literal."""
        values = dict(parameters)
        namespace = dict(FUNCTIONS)
        for target, expr in self.constants:
            values[target] = float(eval(expr, namespace, dict(values)))  # generated, not input

        def literal(match):
            name = match.group(0)
            return f"({values[name]!r})" if name in values else name

        code = tuple((t, _NAME.sub(literal, e)) for t, e in self.code)
        return Equations(self.states, self.inputs, code)

    def size(self) -> int:
        """Characters of the code (constants included): the size of the generated model."""
        return sum(len(t) + len(e) + 4 for t, e in (*self.constants, *self.code))

    def lines(self, indent: str = "    ", rename=None) -> list[str]:
        """The assignments as source lines; ``rename(target)`` may rename targets."""
        rename = rename or (lambda t: t)
        return [f"{indent}{rename(t)} = {e}" for t, e in self.code]


def compile_namespace(source: str) -> dict:
    """Execute generated *source* (never outside input); return its namespace."""
    namespace = dict(FUNCTIONS)
    exec(compile(source, "<generated>", "exec"), namespace)
    return namespace


def compile_function(source: str, name: str):
    """Execute generated *source* and return the function *name*."""
    return compile_namespace(source)[name]


def rhs_function(eq: Equations):
    """``rhs(x, f) -> list`` of the derivatives of *eq* (constants bound already)."""
    src = ["def rhs(x, f):",
           f"    {', '.join(eq.states)}, = x",
           f"    {', '.join(eq.inputs)}, = f",
           *eq.lines(),
           f"    return [{', '.join(f'd_{s}' for s in eq.states)}]"]
    return compile_function("\n".join(src), "rhs")
