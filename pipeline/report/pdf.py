"""The PDF: title page, the report's figures one per page, tables paginated as matplotlib tables."""

from __future__ import annotations

import io
import textwrap
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path
from types import TracebackType

from matplotlib.backends.backend_pdf import PdfPages
from matplotlib.figure import Figure

from pipeline.report.style import ReportFigure, plain_figure
from pipeline.report.tables import Table
from pipeline.storage import atomic_write_bytes

#: Table rows per PDF page (landscape A4 at 8 pt).
ROWS_PER_PAGE = 24
#: Longest cell text in the PDF; longer cells are cut with an ellipsis (the HTML has it all).
MAX_CELL_CHARS = 70


class PdfReport:
    """A PDF written page by page; use as a context manager.

    The pages collect in memory; a clean exit writes ``path`` atomically (storage's
    writer), an exception leaves the old file as it was.
    """

    def __init__(self, path: Path, title: str) -> None:
        self.path = path
        self.pages = 0
        self._buffer = io.BytesIO()
        self._pdf = PdfPages(
            self._buffer,
            metadata={
                "Title": title,
                "Creator": "pipeline report",
                "CreationDate": datetime.now().astimezone(),
            },
        )

    def __enter__(self) -> PdfReport:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._pdf.close()
        if kind is None:
            atomic_write_bytes(self.path, self._buffer.getvalue())

    def add_figure(self, figure: Figure) -> None:
        self._pdf.savefig(figure)
        self.pages += 1

    def add_report_figure(self, fig: ReportFigure, caption: str) -> None:
        """A figure page with ``caption`` in the strip below the plots."""
        lines = _wrap(caption, 170)
        size = 9.5 if len(lines) <= 6 else 8.0
        if size < 9.5:
            lines = _wrap(caption, 205)
        fig.foot.text(0.02, 0.92, "\n".join(lines), va="top", ha="left", fontsize=size)
        self.add_figure(fig.figure)

    def add_text_page(self, title: str, blocks: Sequence[tuple[str, str]]) -> None:
        """Headed paragraphs (``blocks`` of (heading, text)), on more pages if they need them."""
        for n, page in enumerate(_text_layout(blocks)):
            fig = plain_figure()
            heading = title if n == 0 else f"{title} (continued)"
            fig.text(0.06, _TOP, heading, fontsize=20, weight="bold", va="top")
            for y, kind, line in page:
                if kind == "heading":
                    fig.text(0.06, y, line, fontsize=13, weight="bold", va="top")
                else:
                    fig.text(0.06, y, line, fontsize=10, va="top")
            self.add_figure(fig)

    def add_table(self, table: Table, section: str) -> None:
        """``table`` on as many pages as its rows need, header repeated."""
        rows = [tuple(_cut(c) for c in row) for row in table.rows] or [
            tuple("–" for _ in table.header)
        ]
        chunks = [rows[i : i + ROWS_PER_PAGE] for i in range(0, len(rows), ROWS_PER_PAGE)]
        for n, chunk in enumerate(chunks):
            fig = plain_figure()
            more = f" (page {n + 1} of {len(chunks)})" if len(chunks) > 1 else ""
            heading = table.title if table.title == section else f"{section}: {table.title}"
            fig.suptitle(heading + more)
            ax = fig.add_subplot()
            ax.axis("off")
            header = ["\n".join(textwrap.wrap(h, 16)) or h for h in table.header]
            drawn = ax.table(
                cellText=[list(r) for r in chunk],
                colLabels=header,
                loc="upper center",
                cellLoc="left",
            )
            drawn.auto_set_font_size(False)
            drawn.set_fontsize(8)
            drawn.auto_set_column_width(list(range(len(header))))
            for (row, _col), cell in drawn.get_celld().items():
                if row == 0:
                    cell.set_height(0.07)
                    cell.set_text_props(weight="bold")
                    cell.set_facecolor("#e8e8e8")
                else:
                    cell.set_height(0.032)
            ax.set_title("\n".join(_wrap(table.caption, 150)), fontsize=9, loc="left")
            self.add_figure(fig)


_TOP = 0.93
_BOTTOM = 0.06
_STEPS = {"heading": 0.04, "line": 0.026}


def _text_layout(blocks: Sequence[tuple[str, str]]) -> list[list[tuple[float, str, str]]]:
    """(y, kind, text) of every line, split into pages below the page title."""
    pages: list[list[tuple[float, str, str]]] = [[]]
    y = _TOP - 0.08
    for heading, text in blocks:
        items = ([("heading", heading)] if heading else []) + [
            ("line", line) for line in (_wrap(text, 125) if text else [])
        ]
        for kind, line in items:
            if y - _STEPS[kind] < _BOTTOM:
                pages.append([])
                y = _TOP - 0.08
            pages[-1].append((y, kind, line))
            y -= _STEPS[kind]
        y -= 0.02
    return pages


def text_pages(blocks: Sequence[tuple[str, str]]) -> int:
    """How many PDF pages :meth:`PdfReport.add_text_page` gives ``blocks``."""
    return len(_text_layout(blocks))


def table_pages(table: Table) -> int:
    """How many PDF pages :meth:`PdfReport.add_table` gives ``table``."""
    return max(1, -(-len(table.rows) // ROWS_PER_PAGE))


def _wrap(text: str, width: int) -> list[str]:
    lines: list[str] = []
    for paragraph in text.splitlines() or [""]:
        lines.extend(textwrap.wrap(paragraph, width) or [""])
    return lines


def _cut(text: str) -> str:
    text = " ".join(text.split())
    return text if len(text) <= MAX_CELL_CHARS else text[: MAX_CELL_CHARS - 1] + "…"
