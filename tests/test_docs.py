"""The physics documentation lives in the repository and every reference to it resolves."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_model_doc_has_every_section_the_code_cites() -> None:
    """Every ``model.md §N`` in a docstring or test names a ``## §N`` heading of docs/model.md."""
    doc = (ROOT / "docs" / "model.md").read_text(encoding="utf-8")
    headings = set(re.findall(r"^## §(\d+)", doc, re.M))
    cited: set[str] = set()
    for path in [*(ROOT / "pipeline").rglob("*.py"), *(ROOT / "tests").glob("*.py")]:
        for refs in re.findall(r"model\.md §([\d–,\s-]+)", path.read_text(encoding="utf-8")):
            cited.update(re.findall(r"\d+", refs))
    assert cited and cited <= headings, sorted(cited - headings)


def test_readme_and_docs_point_inside_the_repository() -> None:
    """README and docs link docs/model.md and never the team's folder outside the repo."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "docs/model.md" in readme
    for path in [ROOT / "README.md", *(ROOT / "docs").glob("*.md")]:
        assert "shared/spec" not in path.read_text(encoding="utf-8"), path.name
