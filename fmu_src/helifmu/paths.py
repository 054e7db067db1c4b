"""Where things are: the package's own folders, the FMI headers, and the models folder a
command uses when it is given no path.
"""
from __future__ import annotations

import os
from pathlib import Path

import fmpy

#: The installed package (its Python sources are bundled into every Python FMU).
PACKAGE = Path(__file__).resolve().parent
#: The generic C runtime of every FMU (``runtime.h``, ``fmi2.c``, ``fmi3.c``, ...).
RUNTIME = PACKAGE / "runtime"
#: The FMI 2.0 and 3.0 headers (``fmi2Functions.h``, ``fmi3Functions.h``), as fmpy ships them.
FMI_HEADERS = Path(fmpy.__file__).parent / "c-code"
#: The environment variable that names the models folder of the commands.
MODELS_ENV = "HELIFMU_MODELS"


def models_dir() -> Path:
    """The folder of the FMUs and SSPs a command uses by default: ``$HELIFMU_MODELS`` if set,
    else ``models/`` in the current folder (where ``build_fmu.py`` writes them)."""
    return Path(os.environ.get(MODELS_ENV) or "models")
