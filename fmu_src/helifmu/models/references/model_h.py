"""``model.h`` of the References FMU (build time): the tables and rules from the variable
table, then for a native FMU the rows of the reference CSV compiled in and its hand-written
hooks ``references.h``; for a Python FMU the hooks that call its Python class (``python.h``,
:mod:`helifmu.models.references.hooks`), which reads the CSV from its resources.
"""
from __future__ import annotations

from pathlib import Path

from ..header import c_array, check_parameters, check_state, end, tables
from .hooks import read_references
from .table import REFERENCES


def model_h(kind: str, identifier: str, guid: str, tolerance: float, table=REFERENCES, data=None, python=None) -> str:
    """model.h of the References: for a native FMU the rows of the CSV ``data["references"]``
    compiled in (a Python FMU reads them from its resources)."""
    csv = Path(data["references"])
    times, rows = read_references(csv) if kind == "native" else ((), ())
    source = csv.name
    vr = table.vr
    outputs = table.names("output")
    lines = tables(table, identifier, guid, tolerance, f"the rows of {source}")
    lines += [*check_parameters(table), *check_state()]
    if kind == "python":
        return "\n".join([*lines, *end(kind, "", python)])
    lines += [f"#define N_ROWS {len(times)}", f"#define N_REFS {len(outputs)}",
              c_array("unsigned", "REF_VR", (vr(n) for n in outputs)),
              c_array("double", "ROW_TIMES", map(repr, map(float, times))),
              f"static const double ROWS[][N_REFS] = {{{', '.join('{' + ', '.join(map(repr, map(float, r))) + '}' for r in rows)}}};",
              ""]
    return "\n".join([*lines, *end(kind, "references.h", python)])
