"""The References' variable table (:class:`helifmu.variables.Table`): the Controller's
reference inputs as outputs.

Only the standard library is used: this module runs inside the FMU.
"""
from __future__ import annotations

from ...variables import Table, Variable
from ..controller.table import REFERENCE_INPUTS

#: The reference player: piecewise-constant references read from a CSV file.
REFERENCES = Table(tuple(
    Variable(v.name, "output", "continuous", v.unit, f"{v.description}, held from the CSV row at or "
             "before the time", None, "calculated") for v in REFERENCE_INPUTS))
