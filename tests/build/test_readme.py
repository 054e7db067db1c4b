"""The README's variable tables are the ones generated from the variable tables."""
import pytest

from helifmu.build.docs import TABLES, markdown_table
from tests.helpers import REPO

README = REPO / "README.md"


@pytest.mark.parametrize("model", sorted(TABLES))
def test_readme_variable_table_matches_the_code(model):
    assert markdown_table(TABLES[model]) in README.read_text()
