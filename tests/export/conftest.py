"""The test slaves of tests/export/slaves/ exported once per session (helifmu-export), and
pythonfmu's own example slaves (those its tests use, from the installed wheel)."""
from __future__ import annotations

from pathlib import Path

import pytest

from helifmu.export.fmu import export

SLAVES = Path(__file__).parent / "slaves"


def pythonfmu_tests() -> Path:
    """pythonfmu's own tests folder in the installed wheel: slaves/ and data/."""
    import pythonfmu

    return Path(pythonfmu.__file__).parent / "tests"


@pytest.fixture(scope="session")
def exported(tmp_path_factory):
    """Factory: the FMU of a script (exported once per session and arguments)."""
    made = {}

    def make(script, project_files=(), class_name=None) -> Path:
        key = (str(script), tuple(map(str, project_files)), class_name)
        if key not in made:
            out = tmp_path_factory.mktemp("exported")
            made[key] = export(script, out, project_files, class_name)
        return made[key]

    return make
