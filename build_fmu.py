#!/usr/bin/env python3
"""Build every FMU of the project into models/, and the compiled inner loop of helifmu-loop:
``python build_fmu.py`` (``--help`` for options)."""
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT / "fmu_src"))  # build this checkout's code

from helifmu.build.all import main  # noqa: E402
from helifmu.cosim import compiled  # noqa: E402


def compiled_loop() -> str:
    """The compiled loop of helifmu-loop and the campaigns, built into the user's cache (Linux)."""
    if not sys.platform.startswith("linux"):
        return "build_fmu.py: the compiled loop is Linux only: helifmu-loop runs on fmpy here"
    try:
        return f"built {compiled.build()}"
    except compiled.BuildError as e:
        return f"build_fmu.py: the compiled loop cannot be built here ({e}): helifmu-loop runs on fmpy"


if __name__ == "__main__":
    # the defaults: this checkout's models/ folder and the reference CSV kept there
    sys.exit(main(default_out=ROOT / "models", default_data={"references": ROOT / "models" / "references.csv"},
                  also=(compiled_loop,)))
