#!/usr/bin/env python3
"""Build every FMU of the project into models/: ``python build_fmu.py`` (``--help`` for options)."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent / "fmu_src"))  # build this checkout's code

from helifmu.fmi.build import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
