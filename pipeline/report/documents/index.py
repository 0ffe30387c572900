"""``results/index.html``: every study, its state and run counts, and a link to its report."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from pipeline import storage as _storage
from pipeline.errors import PipelineError
from pipeline.report.output.html import render_template

INDEX_NAME = "index.html"


@dataclass(frozen=True)
class IndexEntry:
    """One study as the index lists it."""

    name: str
    state: str  #: "complete", "partial k of n", "not run", ...
    runs: int | None  #: runs in the study file; None when it has none (or is invalid)
    stored: int
    failed: int
    last_run_utc: str | None
    report_href: str | None = None  #: relative link to its report.html, when there is one
    pdf_href: str | None = None
    sessions: int = 0  #: invocations recorded in its manifest (the first plus resumptions)
    #: (relative link, label) of what it wrote, for an entry that is not a study's results
    #: (``make paper``'s validation page and metrics table); its report links stay None
    links: tuple[tuple[str, str], ...] = ()
    #: the study's headline sentences, as its last report wrote them (``headline.json``)
    headline: tuple[str, ...] = ()


def with_links(entries: Sequence[IndexEntry], results_root: Path) -> list[IndexEntry]:
    """``entries`` with links to the reports that exist under ``results_root``."""
    linked = []
    for entry in entries:
        if entry.links:
            linked.append(entry)
            continue
        try:
            html, pdf = _storage.report_paths(_storage.study_dir(results_root, entry.name))
        except PipelineError:
            linked.append(entry)
            continue
        linked.append(
            IndexEntry(
                **{
                    **entry.__dict__,
                    "report_href": f"{entry.name}/{html.name}" if html.is_file() else None,
                    "pdf_href": f"{entry.name}/{pdf.name}" if pdf.is_file() else None,
                }
            )
        )
    return linked


def write_index(
    results_root: Path | str, entries: Sequence[IndexEntry], studies_dir: Path | str = "studies"
) -> Path:
    """Write ``results_root/index.html`` listing ``entries`` (atomically); returns its path."""
    root = Path(results_root)
    root.mkdir(parents=True, exist_ok=True)
    extra = []
    if (root / "paper" / "validation.html").is_file():
        extra.append(("paper/validation.html", "Validation against the reference study"))
    path = root / INDEX_NAME
    render_template(
        "index.html.j2",
        path,
        studies=with_links(entries, root),
        results_root=str(root),
        studies_dir=str(studies_dir),
        built=datetime.now().astimezone().isoformat(timespec="seconds"),
        extra_links=extra,
    )
    return path
