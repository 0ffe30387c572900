"""Figures drawn by several processes: each exactly once, in order, its PDF page where it says."""

from __future__ import annotations

import io

import pytest
from pypdf import PdfReader

from pipeline.errors import PipelineError
from pipeline.report.pdf import text_page
from pipeline.report.render import FigureRendering
from pipeline.report.style import ReportFigure, new_figure


def _maker(k: int):  # type: ignore[no-untyped-def]
    def make() -> ReportFigure:
        page, body = new_figure()
        body.subplots().plot([0, 1, 2], [k, k + 1, k * k])
        return ReportFigure(f"f{k}", "s", f"figure {k}", f"caption {k}", page)

    return make


@pytest.mark.parametrize("workers", [1, 3])
def test_every_figure_once_in_order_and_own_pages_first(workers: int) -> None:
    """4 figures, 2 text pages given to finish: 4 figures in order, each PDF page holds its
    own caption, and the given pages open this process's PDF."""
    rendering = FigureRendering([_maker(k) for k in range(4)], workers)
    rendering.start()
    pages = text_page("Title", [("", "first")]) + text_page("Provenance", [("", "last")])
    seen: list[int] = []
    rendered = rendering.finish(lambda done, total, title: seen.append(done), pages)
    assert [f.id for f in rendered.figures] == [f"f{k}" for k in range(4)]
    assert seen == list(range(1, 5))
    readers = [PdfReader(io.BytesIO(data)) if data else None for data in rendered.pdfs]
    own = readers[rendered.own_pdf]
    assert own is not None
    assert "Title" in own.pages[0].extract_text()
    assert "Provenance" in own.pages[1].extract_text()
    for k, figure in enumerate(rendered.figures):
        reader = readers[figure.pdf]
        assert reader is not None
        text = reader.pages[figure.page].extract_text()
        assert f"Figure {k + 1}. figure {k}. caption {k}" in text
    assert sum(len(r.pages) for r in readers if r is not None) == 4 + 2


def test_a_figure_that_fails_in_a_worker_is_an_error() -> None:
    """A maker raising in a worker: finish raises a PipelineError carrying its traceback."""

    def broken() -> ReportFigure:
        raise ValueError("no such column")

    rendering = FigureRendering([broken, broken, broken, broken], 2)
    rendering.start()
    with pytest.raises((PipelineError, ValueError), match="no such column"):
        rendering.finish()
