"""Build the native FMUs (build time only): Helicopter, Controller and References.

Each is ``fmu.c`` (the FMI functions, generic) with the model's generated ``model.h``
(:mod:`helifmu.native.models`) and hand-written hooks, compiled for linux64 with the system
C compiler and for win64 with MinGW-w64 where installed, with the C sources in
``sources/``. The modelDescription.xml is the pythonfmu FMU's, from the same table.
"""
from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path
from xml.dom.minidom import parseString
from xml.etree.ElementTree import SubElement, tostring

from .. import __version__

HERE = Path(__file__).resolve().parent
#: The hand-written C: fmu.c (the FMI functions), and per model what its model.h includes.
RUNTIME = "fmu.c"
HOOKS = {"Helicopter": ("helicopter.h", "dopri5.h"), "Controller": ("controller.h",),
         "References": ("references.h",)}


def _model_description(name: str, slave, holder: dict) -> bytes:
    """The pythonfmu slave's description (the same table), as a native source FMU."""
    root = slave.to_xml({"needsExecutionTool": "false"})
    root.set("generationTool", f"helifmu {__version__} (native C99)")
    root.set("modelName", name)
    root.set("description", f"{type(slave).description} (native C99)")
    cs = root.find("CoSimulation")
    cs.set("modelIdentifier", name)
    for key, value in (("needsExecutionTool", "false"), ("canHandleVariableCommunicationStepSize", "true"),
                       ("canGetAndSetFMUstate", "true"), ("canSerializeFMUstate", "true"),
                       ("canNotUseMemoryManagementFunctions", "true")):
        cs.set(key, value)
    files = SubElement(cs, "SourceFiles")
    SubElement(files, "File", name="fmu.c")
    holder["guid"] = root.get("guid")
    return parseString(tostring(root, "UTF-8")).toprettyxml(encoding="UTF-8")


def _slave_and_header(name: str, data: dict):
    """The pythonfmu slave of *name* (for its description) and ``model.h`` from the guid."""
    from ..fmi import loop_slaves, slave
    from ..fmi.slave import DEFAULT_EXPERIMENT
    from . import models

    tol = DEFAULT_EXPERIMENT.tolerance
    if name == "Helicopter":
        return slave.HelicopterSlave(instance_name="native"), lambda guid: models.helicopter(guid, tol)
    if name == "Controller":
        return loop_slaves.ControllerSlave(instance_name="native"), lambda guid: models.controller(guid, tol)
    if name == "References":
        csv = Path(data["references"])
        times, rows = loop_slaves.read_references(csv)
        folder = Path(data["work"]) / "References_resources"  # the file as the slave expects it
        folder.mkdir(parents=True, exist_ok=True)
        shutil.copy(csv, folder / loop_slaves.REFERENCE_FILE)
        return (loop_slaves.ReferencesSlave(instance_name="native", resources=str(folder)),
                lambda guid: models.references(guid, tol, times, rows, csv.name))
    raise ValueError(f"no native {name}")


def build_native(name: str, out_dir: Path, work: Path, fmi_headers: Path, compilers: dict, data: dict) -> Path:
    """``out_dir/<name>.fmu``, the native FMU of *name* (sources and binaries); *compilers*
    maps ``win64`` to a MinGW-w64 gcc or None; *data* as for :func:`helifmu.fmi.build.build`."""
    from ..fmi.docs import index_html

    slave, header = _slave_and_header(name, {**data, "work": work})
    holder = {}
    xml = _model_description(name, slave, holder)
    src = work / f"{name}_src"
    src.mkdir(parents=True, exist_ok=True)
    for f in (RUNTIME, *HOOKS[name]):
        shutil.copy(HERE / f, src / f)
    (src / "model.h").write_text(header(holder["guid"]))
    sources = sorted(p.name for p in src.iterdir())
    binaries = {}
    flags = ["-shared", "-O2", "-std=c99", "-Wall", "-Werror", f"-I{fmi_headers}", f"-I{src}", str(src / "fmu.c")]
    if shutil.which("cc"):
        binaries[f"linux64/{name}.so"] = work / f"{name}.so"
        subprocess.run(["cc", *flags[:1], "-fPIC", *flags[1:], "-o", str(work / f"{name}.so"), "-lm"], check=True)
    if compilers.get("win64"):
        binaries[f"win64/{name}.dll"] = work / f"{name}.dll"
        subprocess.run([compilers["win64"], *flags, "-o", str(work / f"{name}.dll"), "-static-libgcc"], check=True)
    out_dir.mkdir(parents=True, exist_ok=True)
    fmu = out_dir / f"{name}.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", xml)
        for arc, path in binaries.items():
            z.write(path, f"binaries/{arc}")
        for f in sources:
            z.write(src / f, f"sources/{f}")
        z.writestr("documentation/index.html",
                   index_html(name, f"{type(slave).description} (native C99)", slave.table))
    return fmu
