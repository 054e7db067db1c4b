"""Where things are: the package's own folders, the FMI headers, and the models folder a
command uses when it is given no path. Standard library only (the Python FMUs bundle it):
``FMI_HEADERS``, the FMI 2.0 and 3.0 headers as fmpy ships them, is looked up on first use.
"""
from __future__ import annotations

import os
from pathlib import Path

#: The installed package (its Python sources are bundled into every Python FMU).
PACKAGE = Path(__file__).resolve().parent
#: The generic C runtime of every FMU (``runtime.h``, ``fmi2.c``, ``fmi3.c``, ...).
RUNTIME = PACKAGE / "runtime"
#: The environment variable that names the models folder of the commands.
MODELS_ENV = "HELIFMU_MODELS"


def models_dir() -> Path:
    """The folder of the FMUs and SSPs a command uses by default: ``$HELIFMU_MODELS`` if set,
    else ``models/`` in the current folder (where ``build_fmu.py`` writes them)."""
    return Path(os.environ.get(MODELS_ENV) or "models")


def __getattr__(name):
    if name == "FMI_HEADERS":   # fmpy only where the headers are wanted (a build, the compiled loop)
        import fmpy
        return Path(fmpy.__file__).parent / "c-code"
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
