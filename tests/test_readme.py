"""The README's variable table is the one generated from the variable table."""
from pathlib import Path

from helifmu.fmi.docs import markdown_table

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_variable_table_matches_the_code():
    assert markdown_table() in README.read_text()
