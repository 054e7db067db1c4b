"""Build the project's FMUs with pythonfmu (``python build_fmu.py``; ``--help`` for options).

Each FMU bundles the ``helifmu`` package under ``resources/`` and loads it under a private
module name derived from a hash of its files, so the FMU runs the code it bundles even in a
process where another version of helifmu is importable, and FMUs of different builds load
side by side. The binary is :file:`shim.c` (see there) in front of pythonfmu's library.
"""
from __future__ import annotations

import argparse
import hashlib
import shutil
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import fmpy
from pythonfmu import FmuBuilder

from .docs import index_html

PACKAGE = Path(__file__).resolve().parents[1]
SHIM = Path(__file__).with_name("shim.c")
FMI_HEADERS = Path(fmpy.__file__).parent / "c-code"
REPO = PACKAGE.parents[1]
DEFAULT_OUT = REPO / "models"

STUB = '''"""FMU entry point written by build_fmu.py: runs the helifmu bundled in this FMU."""
import importlib
import importlib.util
import pathlib
import sys


def _resources():
    # pythonfmu puts the instance's resources folder first on sys.path; this module may be a
    # cached one from another extraction of the same FMU, so its __file__ is not used first.
    for entry in sys.path:
        try:
            if (pathlib.Path(entry) / "slavemodule.txt").read_text().strip() == "{model}_{tag}":
                return pathlib.Path(entry)
        except OSError:
            continue
    return pathlib.Path(__file__).resolve().parent


_NAME = "_helifmu_{tag}"
_loaded = sys.modules.get(_NAME)
if _loaded is not None and not pathlib.Path(_loaded.__path__[0]).is_dir():
    # loaded from an extraction of this FMU that is gone: load it again from here
    for _key in [k for k in sys.modules if k == _NAME or k.startswith(_NAME + ".")]:
        del sys.modules[_key]
if _NAME not in sys.modules:
    _root = _resources() / "helifmu"
    _spec = importlib.util.spec_from_file_location(
        _NAME, _root / "__init__.py", submodule_search_locations=[str(_root)])
    _module = importlib.util.module_from_spec(_spec)
    sys.modules[_NAME] = _module
    _spec.loader.exec_module(_module)
_slave = importlib.import_module(_NAME + ".fmi.{module}")


class {model}(_slave.{slave}):
    """{doc}"""

    # pythonfmu 0.7.0 instantiates a second instance only if the class defines __init__.
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
'''


@dataclass(frozen=True)
class FmuSpec:
    """What the build needs to know about one pythonfmu FMU."""

    model: str          # modelIdentifier and class name
    module: str         # module of helifmu.fmi that defines the slave
    slave: str          # the slave class
    data: tuple = ()    # (option name, file name in resources/) of data files it bundles


FMUS = {
    "Helicopter": FmuSpec("Helicopter", "slave", "HelicopterSlave"),
    "HelicopterNE": FmuSpec("HelicopterNE", "slave", "HelicopterNESlave"),
    "Controller": FmuSpec("Controller", "loop_slaves", "ControllerSlave"),
    "References": FmuSpec("References", "loop_slaves", "ReferencesSlave",
                          (("references", "references.csv"),)),
}
#: The FMUs that are also built natively (C99, no Python), into ``native/``.
NATIVE = ("Helicopter", "Controller", "References")
#: Data files bundled by default (``--references`` and so on override them).
DEFAULT_DATA = {"references": REPO / "models" / "references.csv"}


def _package_files() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def source_tag() -> str:
    """Hash of the bundled package: the private module name of the FMU's code."""
    h = hashlib.sha256()
    for p in _package_files():
        h.update(str(p.relative_to(PACKAGE)).encode() + b"\0" + p.read_bytes())
    return h.hexdigest()[:12]


def compile_shims(work: Path) -> dict[str, Path]:
    """Compile :file:`shim.c` for linux64 (cc) and, where MinGW-w64 is installed, win64."""
    shims = {}
    if sys.platform.startswith("linux"):
        out = work / "shim.so"
        subprocess.run(["cc", "-shared", "-fPIC", "-O2", "-std=c99", "-Wall", "-Werror",
                        f"-I{FMI_HEADERS}", str(SHIM), "-o", str(out), "-ldl"], check=True)
        shims["linux64"] = out
    mingw = shutil.which("x86_64-w64-mingw32-gcc")
    if mingw:
        out = work / "shim.dll"
        subprocess.run([mingw, "-shared", "-O2", "-std=c99", "-Wall", "-Werror",
                        f"-I{FMI_HEADERS}", str(SHIM), "-o", str(out), "-static-libgcc"], check=True)
        shims["win64"] = out
    return shims


def _install_shims(fmu: Path, model: str, shims: dict[str, Path]) -> None:
    """Put the shim in as the FMU's binary and pythonfmu's library beside it."""
    ext = {"linux64": ".so", "win64": ".dll"}
    tmp = fmu.with_suffix(".tmp")
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item)
            platform = item.filename.split("/")[1] if item.filename.startswith("binaries/") else None
            if platform in shims and item.filename == f"binaries/{platform}/{model}{ext[platform]}":
                zout.writestr(f"binaries/{platform}/pythonfmu-export{ext[platform]}", data)
                zout.write(shims[platform], item.filename)
            else:
                zout.writestr(item, data)
    tmp.replace(fmu)


def build(spec: FmuSpec, out_dir: Path, shims: dict[str, Path], work: Path, data=None) -> Path:
    """Build one FMU into *out_dir* and return its path; *data* maps data option names
    (see :class:`FmuSpec`) to files, default :data:`DEFAULT_DATA`."""
    import importlib

    slave_cls = getattr(importlib.import_module(f"{__package__}.{spec.module}"), spec.slave)
    data = {**DEFAULT_DATA, **(data or {})}
    stage = work / spec.model
    pkg = stage / "helifmu"
    shutil.copytree(PACKAGE, pkg, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.c"))
    extra = []
    for option, name in spec.data:
        shutil.copy(data[option], stage / name)
        extra.append(stage / name)
    check = getattr(slave_cls, "check_resources", None)
    if check:
        check(stage)  # a bad data file fails the build, not the FMU
    tag = source_tag()
    script = stage / f"{spec.model}_{tag}.py"
    script.write_text(STUB.format(tag=tag, model=spec.model, module=spec.module, slave=spec.slave,
                                  doc=slave_cls.description))
    doc = stage / "documentation"
    doc.mkdir()
    (doc / "index.html").write_text(index_html(spec.model, slave_cls.description, slave_cls.table))
    out_dir.mkdir(parents=True, exist_ok=True)
    fmu = Path(FmuBuilder.build_FMU(
        script, dest=out_dir / f"{spec.model}.fmu", project_files=[pkg, *extra],
        documentation_folder=doc, needsExecutionTool=False,
        canHandleVariableCommunicationStepSize=True,
        canGetAndSetFMUstate=True, canSerializeFMUstate=True))
    for key in [k for k in sys.modules if k == script.stem or k.startswith(f"_helifmu_{tag}")]:
        del sys.modules[key]  # the builder imported them from the staging folder
    _install_shims(fmu, spec.model, shims)
    return fmu


#: Components of the closed loop in their Gauss–Seidel order (see helifmu.master).
LOOP = ("Controller", "Helicopter", "References")
#: Plant parameters that the mismatch parameter sets scale (masses and inertias).
MISMATCHED = ("m_F", "m_MR", "I_F11", "I_F22", "I_F33", "I_MR11")


def loop_parameter_sets() -> dict[str, dict[str, float]]:
    """``nominal`` (the defaults), ``plant_heavy`` and ``plant_light`` (the Helicopter's masses
    and inertias 20% above and below what the Controller assumes)."""
    from ..variables import DEFAULTS

    sets = {"nominal": {f"Helicopter.{n}": DEFAULTS[n] for n in MISMATCHED}}
    for name, k in (("plant_heavy", 1.2), ("plant_light", 0.8)):
        sets[name] = {f"Helicopter.{n}": DEFAULTS[n] * k for n in MISMATCHED}
    return sets


def build_loop_ssp(out_dir: Path, plant: str = "Helicopter") -> Path:
    """``HelicopterLoop.ssp`` (or ``HelicopterLoopNE.ssp`` with the Newton–Euler plant): the
    three FMUs of *out_dir*, connected by name; the plant's component is always named
    ``Helicopter``."""
    from ..ssp import write_ssp

    fmus = {n: Path(out_dir) / f"{plant if n == 'Helicopter' else n}.fmu" for n in LOOP}
    name = "HelicopterLoop" + plant[len("Helicopter"):]
    return write_ssp(Path(out_dir) / f"{name}.ssp", name, fmus, loop_parameter_sets(),
                     default_set="nominal", stop_time=60.0, step_size=0.01)


def build_all(out_dir: Path = DEFAULT_OUT, names=None, data=None) -> list[Path]:
    """Build the FMUs called *names* (default: all) into *out_dir*, and the loop's SSP when
    all of its FMUs are there."""
    names = list(FMUS) if not names else names
    from ..equations import DERIVATIONS_BUILT, load
    for derivation in DERIVATIONS_BUILT:  # generated (or taken from the cache) before bundling
        load(derivation)
    with tempfile.TemporaryDirectory(prefix="helifmu_build_") as tmp:
        work = Path(tmp)
        shims = compile_shims(work)
        built = [build(FMUS[n], Path(out_dir), shims, work, data) for n in names]
    native = [n for n in names if n in NATIVE]
    if native and sys.platform.startswith("linux"):
        from ..native.generate import build_native
        with tempfile.TemporaryDirectory(prefix="helifmu_native_") as tmp:
            compilers = {"win64": shutil.which("x86_64-w64-mingw32-gcc")}
            built += [build_native(n, Path(out_dir) / "native", Path(tmp), FMI_HEADERS, compilers,
                                   {**DEFAULT_DATA, **(data or {})}) for n in native]
    for folder, plant in ((out_dir, "Helicopter"), (out_dir, "HelicopterNE"), (Path(out_dir) / "native", "Helicopter")):
        if all((Path(folder) / f"{plant if n == 'Helicopter' else n}.fmu").exists() for n in LOOP):
            built.append(build_loop_ssp(folder, plant))
    return built


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="build_fmu.py",
        description="Build the project's FMI 2.0 co-simulation FMUs (pythonfmu) into a folder.")
    parser.add_argument("-o", "--out", type=Path, default=DEFAULT_OUT,
                        help=f"output folder (default: {DEFAULT_OUT})")
    parser.add_argument("models", nargs="*", metavar="MODEL",
                        help=f"FMUs to build (default: all of {', '.join(FMUS)})")
    parser.add_argument("--references", type=Path, default=DEFAULT_DATA["references"],
                        help=f"reference CSV for References.fmu (default: {DEFAULT_DATA['references']})")
    parser.add_argument("--list", action="store_true", help="list the FMUs that can be built and exit")
    args = parser.parse_args(argv)
    unknown = [m for m in args.models if m not in FMUS]
    if unknown:
        parser.error(f"unknown model(s) {', '.join(unknown)}; choose from {', '.join(FMUS)}")
    if args.list:
        for name, spec in FMUS.items():
            print(f"{name}: {spec.slave}")
        return 0
    for fmu in build_all(args.out, args.models, {"references": args.references}):
        print(f"built {fmu}")
    return 0
