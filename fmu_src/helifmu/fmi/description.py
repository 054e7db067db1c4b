"""modelDescription.xml (FMI 2.0 co-simulation) of every FMU, from its variable table.

One writer for both kinds: the variables with their units (UnitDefinitions), the
capabilities that the runtime (``runtime/fmu.c``) has, the log categories it uses, the
default experiment, and ModelStructure: every output with ``dependencies=""`` (no direct
feedthrough: a master sees no algebraic loop) and every calculated output in InitialUnknowns
with the variables it is computed from. The GUID is a hash of the FMU's contents, so that
the same sources give the same FMU.
"""
from __future__ import annotations

import hashlib
import uuid
from xml.dom.minidom import parseString
from xml.etree.ElementTree import Element, SubElement, tostring

from .. import __version__
from ..variables import UNITS, Table

#: The default experiment of every FMU: (startTime, stopTime, stepSize, tolerance).
DEFAULT_EXPERIMENT = (0.0, 10.0, 0.01, 1e-6)
#: The categories of the runtime's log messages (one per status).
LOG_CATEGORIES = (("logStatusWarning", "Messages with status fmi2Warning"),
                  ("logStatusDiscard", "Messages with status fmi2Discard: why a step was refused"),
                  ("logStatusError", "Messages with status fmi2Error: the refused call and the rule"),
                  ("logStatusFatal", "Messages with status fmi2Fatal"))


def _number(x: float) -> str:
    return repr(float(x))


def model_description(name: str, table: Table, description: str, guid: str, generator: str,
                      source_files=("fmu.c",), derivative_dependencies: dict | None = None) -> bytes:
    """The XML of the FMU *name*; *generator* completes ``generationTool``. With
    *derivative_dependencies* (``{derivative name: [names of the states and inputs it
    depends on]}``) the FMU is Model Exchange too: the variables with a ``derivative`` are
    the state derivatives, in table order the continuous states."""
    start, stop, step, tolerance = DEFAULT_EXPERIMENT
    root = Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": name, "guid": guid, "description": description,
        "author": "helifmu developers", "version": __version__, "license": "MIT",
        "generationTool": f"helifmu {__version__} ({generator})", "variableNamingConvention": "flat",
        "numberOfEventIndicators": "0"})
    common = {"modelIdentifier": name, "needsExecutionTool": "false", "canNotUseMemoryManagementFunctions": "true",
              "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true"}
    if derivative_dependencies is not None:
        me = SubElement(root, "ModelExchange", {**common, "completedIntegratorStepNotNeeded": "true",
                                                "canBeInstantiatedOnlyOncePerProcess": "false",
                                                "providesDirectionalDerivative": "true"})
        if source_files:
            files = SubElement(me, "SourceFiles")
            for f in source_files:
                SubElement(files, "File", name=f)
    cs = SubElement(root, "CoSimulation", {
        "modelIdentifier": name, "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": "true", "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0", "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false", "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true",
        "providesDirectionalDerivative": "false"})
    if source_files:
        files = SubElement(cs, "SourceFiles")
        for f in source_files:
            SubElement(files, "File", name=f)
    units = SubElement(root, "UnitDefinitions")
    for unit in dict.fromkeys(v.unit for v in table):
        SubElement(SubElement(units, "Unit", name=unit), "BaseUnit", {k: str(e) for k, e in UNITS[unit].items()})
    categories = SubElement(root, "LogCategories")
    for category, text in LOG_CATEGORIES:
        SubElement(categories, "Category", name=category, description=text)
    SubElement(root, "DefaultExperiment", startTime=_number(start), stopTime=_number(stop),
               stepSize=_number(step), tolerance=_number(tolerance))
    variables = SubElement(root, "ModelVariables")
    for vr, v in enumerate(table):
        attrs = {"name": v.name, "valueReference": str(vr), "description": f"{v.description} [{v.unit}]",
                 "causality": v.causality, "variability": v.variability}
        if v.initial:
            attrs["initial"] = v.initial
        real = {"unit": v.unit}
        if v.start is not None:
            real = {"start": _number(v.start), **real}
        if v.derivative and derivative_dependencies is not None:
            real["derivative"] = str(table.vr(v.derivative) + 1)
        SubElement(SubElement(variables, "ScalarVariable", attrs), "Real", real)
    structure = SubElement(root, "ModelStructure")
    outputs = SubElement(structure, "Outputs")
    for i, v in enumerate(table, 1):
        if v.causality == "output":
            SubElement(outputs, "Unknown", index=str(i), dependencies="")
    if derivative_dependencies is not None:
        derivatives = SubElement(structure, "Derivatives")
        for i, v in enumerate(table, 1):
            if v.derivative:
                SubElement(derivatives, "Unknown", index=str(i), dependencies=" ".join(
                    str(table.vr(n) + 1) for n in sorted(derivative_dependencies[v.name], key=table.vr)))
    initial = [(i, v) for i, v in enumerate(table, 1)
               if (v.causality == "output" or v.derivative and derivative_dependencies is not None)
               and v.initial != "exact"]
    if initial:
        unknowns = SubElement(structure, "InitialUnknowns")
        for i, v in initial:
            if v.causality == "local":   # a derivative at initialization: of everything known
                SubElement(unknowns, "Unknown", index=str(i))
            else:
                SubElement(unknowns, "Unknown", index=str(i),
                           dependencies=" ".join(str(table.vr(n) + 1) for n in v.depends_on))
    return parseString(tostring(root, "UTF-8")).toprettyxml(indent="  ", encoding="UTF-8")


def content_guid(*parts: bytes) -> str:
    """A GUID from the FMU's contents (its description without the GUID, its sources)."""
    h = hashlib.sha256()
    for part in parts:
        h.update(hashlib.sha256(part).digest())
    return "{" + str(uuid.UUID(bytes=h.digest()[:16], version=4)) + "}"
