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


#: The README is a landing page: what the tool is, two commands, one study, one query,
#: one figure, where to read on. The depth lives in docs/.
README_MAX_LINES = 200

_LINK = re.compile(r"(?<!\\)\[(?:[^\]\\]|\\.)*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
_FENCE = re.compile(r"^(```|~~~)")


def _prose(text: str) -> str:
    """``text`` without its fenced code blocks and inline code (links there are not links)."""
    kept, fenced = [], False
    for line in text.splitlines():
        if _FENCE.match(line.strip()):
            fenced = not fenced
            continue
        if not fenced:
            kept.append(re.sub(r"`[^`]*`", "", line))
    return "\n".join(kept)


def heading_anchors(text: str) -> set[str]:
    """GitHub's anchors of the headings of ``text``: lower case, punctuation dropped, spaces
    as hyphens, a repeated heading numbered ``-1``, ``-2``, …"""
    anchors: set[str] = set()
    fenced = False
    for line in text.splitlines():
        if _FENCE.match(line.strip()):
            fenced = not fenced
        match = None if fenced else re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if match is None:
            continue
        slug = re.sub(r"[^\w\- ]", "", match.group(1).replace("`", "").lower()).replace(" ", "-")
        candidate, n = slug, 0
        while candidate in anchors:
            n += 1
            candidate = f"{slug}-{n}"
        anchors.add(candidate)
    return anchors


def _documents() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def test_heading_anchors_follow_githubs_rule() -> None:
    """Known slugs: ``## §8 The reference point`` → ``8-the-reference-point``; backticks and
    punctuation go, a repeated heading gets ``-1``."""
    text = "## §8 The reference point\n### Bit lift-off: `bit.contact`\n## A\n## A\n"
    assert heading_anchors(text) == {"8-the-reference-point", "bit-lift-off-bitcontact", "a", "a-1"}


def test_every_relative_link_and_anchor_resolves() -> None:
    """Every relative link of README.md and docs/*.md names a file of the repository, and
    every ``#anchor`` (in the same page or another .md) a heading there."""
    broken = []
    for path in _documents():
        for target in _LINK.findall(_prose(path.read_text(encoding="utf-8"))):
            if re.match(r"^[a-z][a-z+.-]*:", target):  # https:, mailto: …: not in the repo
                continue
            file_part, _, anchor = target.partition("#")
            linked = (path.parent / file_part).resolve() if file_part else path
            if not linked.exists() or ROOT not in linked.parents:
                broken.append(f"{path.name}: {target} (no such file)")
            elif anchor and anchor not in heading_anchors(linked.read_text(encoding="utf-8")):
                broken.append(f"{path.name}: {target} (no such heading)")
    assert not broken, broken


def test_the_link_check_finds_links_and_skips_code() -> None:
    """A link in prose is found, one inside a code block or inline code is not."""
    text = "See [a](docs/a.md#b) and `[x](nope.md)`.\n```\n[y](nope.md)\n```\n![f](figures/f.png)\n"
    assert _LINK.findall(_prose(text)) == ["docs/a.md#b", "figures/f.png"]


def test_readme_is_a_landing_page() -> None:
    """At most README_MAX_LINES lines, and it links every page the depth moved to."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(readme.splitlines()) <= README_MAX_LINES
    linked = set(_LINK.findall(_prose(readme)))
    for page in ("studies", "results", "reliability", "performance", "validation", "model"):
        assert f"docs/{page}.md" in linked, page
    assert "docs/architecture.md" in linked
