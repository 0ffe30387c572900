"""The HTML: one self-contained page (inline CSS, figures as base64 PNG) from a jinja2 template."""

from __future__ import annotations

import base64
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jinja2

from pipeline.report.words.tables import Table
from pipeline.storage import atomic_write_text

_TEMPLATES = Path(__file__).with_name("templates")
_NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


@dataclass(frozen=True)
class HtmlFigure:
    """A rendered figure: PNG bytes in base64 and its pixel size."""

    id: str
    number: int
    title: str
    caption: str
    png: str
    width: int
    height: int


@dataclass
class Section:
    """A section of the page: an intro paragraph, then its tables, then its figures."""

    id: str
    title: str
    intro: str = ""
    tables: list[Table] = field(default_factory=list)
    figures: list[HtmlFigure] = field(default_factory=list)
    items: list[str] = field(default_factory=list)  #: a bulleted list after the intro
    #: interactive maps after the figures (``output.interactive.interactive_maps``)
    interactive: list[dict[str, Any]] = field(default_factory=list)

    @property
    def entries(self) -> list[dict[str, str]]:
        """Table-of-contents entries below the section (figures and sub-tables)."""
        items = [{"id": f.id, "title": f"Figure {f.number}. {f.title}"} for f in self.figures]
        if len(self.tables) > 1:
            items += [{"id": f"{t.id}-heading", "title": t.title} for t in self.tables]
        return items


def encode_png(
    png: bytes, number: int, id_: str, title: str, caption: str, size_px: tuple[int, int]
) -> HtmlFigure:
    """Wrap PNG bytes for the template."""
    return HtmlFigure(
        id_, number, title, caption, base64.b64encode(png).decode("ascii"), size_px[0], size_px[1]
    )


def _environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(_TEMPLATES),
        autoescape=jinja2.select_autoescape(["html", "j2"]),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    env.globals.update(zip=zip, is_num=lambda text: bool(_NUMBER.match(str(text))))
    return env


def render_template(name: str, path: Path, **context: Any) -> None:
    """Write template ``name`` rendered with ``context`` to ``path`` (atomically)."""
    atomic_write_text(path, _environment().get_template(name).render(**context))


def render_html(path: Path, sections: Sequence[Section], **context: Any) -> None:
    """Write the report page to ``path`` (via a temporary file, so a reader never sees half)."""
    template = _environment().get_template("report.html.j2")
    n_images = sum(len(s.figures) for s in sections)
    text = template.render(sections=list(sections), n_images=n_images, **context)
    atomic_write_text(path, text)
