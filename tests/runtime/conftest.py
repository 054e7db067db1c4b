"""The FMUs extracted once for the adversarial suites."""
import pytest
from fmpy import extract

from tests.helpers.phases import EVERY, EXPORTED


@pytest.fixture(scope="session")
def unzipped(built, tmp_path_factory):
    root = tmp_path_factory.mktemp("adversarial")
    return {key: extract(str(built[key]), unzipdir=str(root / key.replace("/", "_"))) for _, key in EVERY + EXPORTED}

