"""Complete pythonfmu's modelDescription.xml from the variable table.

pythonfmu 0.7.0 writes no units, no ``dependencies`` and no InitialUnknowns. This adds
UnitDefinitions and each variable's unit, and rebuilds ModelStructure: every output with
``dependencies=""`` (no direct feedthrough, so a master sees no algebraic loop) and every
calculated output in InitialUnknowns with the variables it is computed from.
"""
from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

from ..variables import UNITS, Table


def complete_model_description(root: Element, table: Table) -> Element:
    """Add units and a complete ModelStructure to *root* (an ``fmiModelDescription``)."""
    used = []
    for sv in root.find("ModelVariables"):
        var = table[sv.get("name")]
        real = sv.find("Real")
        real.set("unit", var.unit)
        if var.unit not in used:
            used.append(var.unit)

    units = Element("UnitDefinitions")
    for name in used:
        SubElement(SubElement(units, "Unit", name=name), "BaseUnit",
                   {k: str(e) for k, e in UNITS[name].items()})
    root.insert(list(root).index(root.find("CoSimulation")) + 1, units)

    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    outputs = SubElement(structure, "Outputs")
    initial = [(i, v) for i, v in enumerate(table, 1) if v.causality == "output" and v.initial != "exact"]
    for i, v in enumerate(table, 1):
        if v.causality == "output":
            SubElement(outputs, "Unknown", index=str(i), dependencies="")
    if initial:
        unknowns = SubElement(structure, "InitialUnknowns")
        for i, v in initial:
            deps = " ".join(str(table.vr(n) + 1) for n in v.depends_on)
            SubElement(unknowns, "Unknown", index=str(i), dependencies=deps)
    return root
