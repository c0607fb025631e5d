"""The README's parameter tables are the schemas' own (generated, never edited by hand)."""

from __future__ import annotations

from tools.docs import README, render


def test_readme_parameter_tables_match_the_schemas() -> None:
    text = README.read_text(encoding="utf-8")
    assert render(text) == text, "run: python -m tools.docs --write"
