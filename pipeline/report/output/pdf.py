"""The PDF, page by page: text pages, tables laid out to fit, figure pages two to a sheet.

Text and table pages are laid out here and written by :mod:`pipeline.report.output.text_pdf`
(standard fonts, no matplotlib); figure pages are saved into a PDF per drawing
process (:mod:`pipeline.report.output.render`), and :func:`assemble` joins those: figure
pages that fit go two to a portrait sheet, each scaled to its width; full-page
figures, text and tables keep their landscape page.
"""

from __future__ import annotations

import io
import re
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import matplotlib
from matplotlib.figure import Figure

from pipeline.report.figures.style import PAGE_SIZE_IN, ReportFigure
from pipeline.report.output.text_pdf import Box, Page, Rule, Text
from pipeline.report.words.tables import Table
from pipeline.storage import atomic_write_bytes

#: Table text size [pt] and the width laid out per character [pt] (DejaVu Sans digits:
#: the Helvetica the pages are set in is narrower, so every cell fits its column).
TABLE_FONT_PT = 8.0
_CHAR_PT = 0.62 * TABLE_FONT_PT
_LINE_PT = 1.3 * TABLE_FONT_PT
_CELL_PAD_PT = 3.0
#: Page margins [pt] of text and table pages.
_MARGIN_PT = 40.0
#: A column never gets narrower than this many characters while others are shrunk.
_MIN_COLUMN_CHARS = 8
_NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")

#: Grey of a table's header band and of the rules under its rows (0 black, 1 white).
_HEADER_GREY = 0xE8 / 0xFF
_RULE_GREY = 0xB0 / 0xFF

_TOP = 0.93
_BOTTOM = 0.06
_STEPS = {"heading": 0.04, "line": 0.026, "entry": 0.019}
#: Font size [pt] and weight of each kind of line of a text page.
_FONTS = {"heading": (13.0, True), "line": (10.0, False), "entry": (9.0, False)}


# ---------------------------------------------------------------- figure pages


def freeze_layout(figure: Figure) -> None:
    """Keep ``figure``'s artists where its last draw put them: no layout engine at all.

    ``set_layout_engine("none")`` after constrained layout leaves a placeholder engine,
    and with any engine ``savefig`` draws the whole figure once more before the page
    itself (a pass as dear as the page); without one it draws the page only, the same
    bytes.
    """
    no_engine = {"figure.autolayout": False, "figure.constrained_layout.use": False}
    with matplotlib.rc_context(no_engine):  # type: ignore[arg-type]
        figure.set_layout_engine(None)


def caption_figure(fig: ReportFigure, caption: str) -> None:
    """Write ``caption`` into the strip below the figure's plots (its PDF page)."""
    lines = _wrap(caption, 170)
    size = 9.5 if len(lines) <= 6 else 8.0
    if size < 9.5:
        lines = _wrap(caption, 205)
    fig.foot.text(0.02, 0.92, "\n".join(lines), va="top", ha="left", fontsize=size)


# ---------------------------------------------------------------- text pages


def _text_layout(
    blocks: Sequence[tuple[str, str]], listing: bool = False
) -> list[list[tuple[float, str, str]]]:
    """(y, kind, text) of every line, split into pages below the page title.

    ``listing``: the lines are short entries (``key: value``), set smaller and closer.
    """
    body = "entry" if listing else "line"
    pages: list[list[tuple[float, str, str]]] = [[]]
    y = _TOP - 0.08
    for heading, text in blocks:
        items = ([("heading", heading)] if heading else []) + [
            (body, line) for line in (_wrap(text, 125) if text else [])
        ]
        for kind, line in items:
            if y - _STEPS[kind] < _BOTTOM:
                pages.append([])
                y = _TOP - 0.08
            pages[-1].append((y, kind, line))
            y -= _STEPS[kind]
        y -= 0.02
    return pages


def text_pages(blocks: Sequence[tuple[str, str]], listing: bool = False) -> int:
    """How many PDF pages :func:`text_page` gives ``blocks``."""
    return len(_text_layout(blocks, listing))


def text_page(title: str, blocks: Sequence[tuple[str, str]], listing: bool = False) -> list[Page]:
    """Headed paragraphs (``blocks`` of (heading, text)), on more pages if they need them.

    ``listing``: the text is a list of short entries (the provenance), set closer.
    """
    pages = []
    x = 0.06 * _PAGE_W_PT
    for n, lines in enumerate(_text_layout(blocks, listing)):
        heading = title if n == 0 else f"{title} (continued)"
        items = [Text(x, _TOP * _PAGE_H_PT, (heading,), 20, bold=True)]
        for y, kind, line in lines:
            size, bold = _FONTS[kind]
            items.append(Text(x, y * _PAGE_H_PT, (line,), size, bold=bold))
        pages.append(Page(_PAGE_W_PT, _PAGE_H_PT, tuple(items)))
    return pages


# ---------------------------------------------------------------- tables


@dataclass(frozen=True)
class _TableLayout:
    widths: tuple[int, ...]  #: column widths [characters]
    header: tuple[tuple[str, ...], ...]  #: header cells, wrapped
    rows: tuple[tuple[tuple[str, ...], ...], ...]  #: body cells, wrapped
    numeric: tuple[tuple[bool, ...], ...]
    pages: tuple[tuple[int, ...], ...]  #: row indices per page


_PAGE_W_PT = PAGE_SIZE_IN[0] * 72.0
_PAGE_H_PT = PAGE_SIZE_IN[1] * 72.0
#: Room above the table for the page title and the caption [pt].
_TABLE_HEAD_PT = 95.0


def _fit_widths(natural: list[int], available: int) -> list[int]:
    """Shrink the widest columns until the row fits ``available`` characters."""
    widths = list(natural)
    while sum(widths) > available:
        widest = max(range(len(widths)), key=lambda i: widths[i])
        if widths[widest] <= _MIN_COLUMN_CHARS:
            break
        widths[widest] -= 1
    return widths


def _wrap_cell(text: str, width: int) -> tuple[str, ...]:
    return tuple(textwrap.wrap(text, width, break_long_words=True)) or ("",)


def _table_layout(table: Table) -> _TableLayout:
    header_text = list(table.header)
    rows_text = [list(row) for row in table.rows] or [["–" for _ in header_text]]
    pad_chars = 2 * _CELL_PAD_PT / _CHAR_PT
    available = int((_PAGE_W_PT - 2 * _MARGIN_PT) / _CHAR_PT - pad_chars * len(header_text))
    natural = []
    for col, head in enumerate(header_text):
        longest_word = max((len(w) for w in head.split()), default=1)
        cells = [len(" ".join(row[col].split())) for row in rows_text]
        natural.append(max(longest_word, min(max(len(head), 1), 16), *cells, 1))
    widths = _fit_widths(natural, available)
    header = tuple(_wrap_cell(h, w) for h, w in zip(header_text, widths, strict=True))
    rows = tuple(
        tuple(_wrap_cell(" ".join(c.split()), w) for c, w in zip(row, widths, strict=True))
        for row in rows_text
    )
    numeric = tuple(tuple(bool(_NUMBER.match(c.strip())) for c in row) for row in rows_text)
    header_h = max(len(h) for h in header) * _LINE_PT + 2 * _CELL_PAD_PT
    room = _PAGE_H_PT - 2 * _MARGIN_PT - _TABLE_HEAD_PT - header_h
    pages: list[list[int]] = [[]]
    used = 0.0
    for i, row in enumerate(rows):
        height = max(len(c) for c in row) * _LINE_PT + 2 * _CELL_PAD_PT
        if pages[-1] and used + height > room:
            pages.append([])
            used = 0.0
        pages[-1].append(i)
        used += height
    return _TableLayout(tuple(widths), header, rows, numeric, tuple(tuple(p) for p in pages))


def table_pages(table: Table) -> int:
    """How many PDF pages :func:`table_page` gives ``table``."""
    return len(_table_layout(table).pages)


def table_heading(table: Table, section: str) -> str:
    """The page title: the table's own when it already says the section's, else both."""
    if section.lower() in table.title.lower():
        return table.title
    return f"{section}: {table.title}"


def table_page(table: Table, section: str) -> list[Page]:
    """``table`` on as many pages as its rows need, header repeated, no cell cut off.

    Long cells wrap inside their column; numbers are right-aligned.
    """
    layout = _table_layout(table)
    pages = []
    for n, rows in enumerate(layout.pages):
        more = f" (page {n + 1} of {len(layout.pages)})" if len(layout.pages) > 1 else ""
        top = _PAGE_H_PT - _MARGIN_PT
        items: list[Text | Box | Rule] = [
            Text(_MARGIN_PT, top, (table_heading(table, section) + more,), 14, bold=True),
            Text(_MARGIN_PT, top - 26, tuple(_wrap(table.caption, 150)), 9),
        ]
        y = _PAGE_H_PT - _MARGIN_PT - _TABLE_HEAD_PT
        y = _draw_row(items, layout.widths, layout.header, None, y, header=True)
        for i in rows:
            y = _draw_row(items, layout.widths, layout.rows[i], layout.numeric[i], y)
        pages.append(Page(_PAGE_W_PT, _PAGE_H_PT, tuple(items)))
    return pages


def _draw_row(
    items: list[Text | Box | Rule],
    widths: tuple[int, ...],
    cells: tuple[tuple[str, ...], ...],
    numeric: tuple[bool, ...] | None,
    top_pt: float,
    *,
    header: bool = False,
) -> float:
    """One table row from ``top_pt`` (points from the page bottom) down; returns its bottom."""
    height = max(len(c) for c in cells) * _LINE_PT + 2 * _CELL_PAD_PT
    bottom = top_pt - height
    left = _MARGIN_PT
    total = sum(w * _CHAR_PT + 2 * _CELL_PAD_PT for w in widths)
    if header:
        items.append(Box(left, bottom, total, height, _HEADER_GREY))
    x = left
    for col, (width, lines) in enumerate(zip(widths, cells, strict=True)):
        cell_w = width * _CHAR_PT + 2 * _CELL_PAD_PT
        right = bool(numeric and numeric[col])
        tx = (x + cell_w - _CELL_PAD_PT) if right else (x + _CELL_PAD_PT)
        items.append(
            Text(tx, top_pt - _CELL_PAD_PT, lines, TABLE_FONT_PT, bold=header, right=right,
                 pitch_pt=_LINE_PT)
        )  # fmt: skip
        x += cell_w
    items.append(Rule(left, left + total, bottom, _RULE_GREY, 0.5))
    return bottom


# ---------------------------------------------------------------- assembly


#: A page of one of the PDFs being joined: (which PDF, page index).
PageRef = tuple[int, int]


def pair_count(full_page: Sequence[bool]) -> int:
    """PDF pages of figures whose ``full_page`` flags are given: fitting neighbours pair up."""
    return len(pair_figures(full_page))


def pair_figures(full_page: Sequence[bool]) -> list[list[int]]:
    """Indices of the figures on each page: consecutive figures that fit share a sheet."""
    pages: list[list[int]] = []
    for i, full in enumerate(full_page):
        if not full and pages and len(pages[-1]) == 1 and not full_page[pages[-1][0]]:
            pages[-1].append(i)
        else:
            pages.append([i])
    return pages


def assemble(
    path: Path, pdfs: Sequence[bytes], sheets: Sequence[Sequence[PageRef]], title: str
) -> int:
    """Join pages of ``pdfs`` into the PDF at ``path`` (written atomically); returns its pages.

    Each sheet holds one page as it is, or two landscape pages scaled to the width
    of a portrait sheet, one above the other.
    """
    from pypdf import PdfReader, PdfWriter
    from pypdf.generic import DictionaryObject, NameObject, StreamObject

    readers = [PdfReader(io.BytesIO(data)) if data else None for data in pdfs]
    writer = PdfWriter()
    for sheet in sheets:
        sources = [readers[doc].pages[page] for doc, page in sheet]  # type: ignore[union-attr]
        if len(sources) == 1:
            writer.add_page(sources[0])
            continue
        width = float(sources[0].mediabox.width)
        height = float(sources[0].mediabox.height)
        scale = height / width  # a landscape page's width onto a portrait sheet
        target = writer.add_blank_page(width=height, height=width)
        resources = DictionaryObject()
        xobjects = DictionaryObject()
        commands = []
        for k, source in enumerate(sources):
            name = f"/Half{k}"
            xobjects[NameObject(name)] = writer._add_object(_form_xobject(writer, source))
            offset = width - (k + 1) * height * scale
            commands.append(f"q {scale:.6f} 0 0 {scale:.6f} 0 {offset:.4f} cm {name} Do Q")
        resources[NameObject("/XObject")] = xobjects
        target[NameObject("/Resources")] = resources
        content = StreamObject()
        content.set_data("\n".join(commands).encode("ascii"))
        target[NameObject("/Contents")] = writer._add_object(content)
    writer.add_metadata(
        {
            "/Title": title,
            "/Creator": "pipeline report",
            "/CreationDate": datetime.now().astimezone().strftime("D:%Y%m%d%H%M%S"),
        }
    )
    buffer = io.BytesIO()
    writer.write(buffer)
    atomic_write_bytes(path, buffer.getvalue())
    return len(writer.pages)


def _form_xobject(writer: Any, page: Any) -> Any:
    """``page`` as a form XObject of ``writer``: its content bytes as they are, not re-parsed.

    (pypdf's ``merge_transformed_page`` parses every drawing operator of the page
    in Python, slower than drawing the page.)
    """
    from pypdf.generic import ArrayObject, FloatObject, NameObject, StreamObject

    form = StreamObject()
    form.set_data(page._get_contents_as_bytes() or b"")
    form[NameObject("/Type")] = NameObject("/XObject")
    form[NameObject("/Subtype")] = NameObject("/Form")
    form[NameObject("/BBox")] = ArrayObject(FloatObject(v) for v in page.mediabox)
    form[NameObject("/Resources")] = page["/Resources"].clone(writer)
    return form


def _wrap(text: str, width: int) -> list[str]:
    lines: list[str] = []
    for paragraph in text.splitlines() or [""]:
        lines.extend(textwrap.wrap(paragraph, width) or [""])
    return lines
