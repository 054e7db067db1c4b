#!/usr/bin/env python3
"""Build every FMU of the project into models/: ``python build_fmu.py`` (``--help`` for options)."""
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT / "fmu_src"))  # build this checkout's code

from helifmu.build.all import main  # noqa: E402

if __name__ == "__main__":
    # the defaults: this checkout's models/ folder and the reference CSV kept there
    sys.exit(main(default_out=ROOT / "models", default_data={"references": ROOT / "models" / "references.csv"}))
