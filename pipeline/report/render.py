"""Drawing a report's figures, in worker processes when there are several.

Each figure is drawn once for the page (PNG, caption strip cut off) and once as a
PDF page, then dropped, so memory stays flat however large the study. Workers are
forked after the figures are planned, so they inherit the study's data and the
makers instead of receiving them. Worker ``k`` draws figures ``k, k + n, …`` into
one PDF of its own (fonts are embedded once per PDF, a dear step) and sends each
PNG back as soon as it is drawn, so the caller can show progress.
"""

from __future__ import annotations

import io
import multiprocessing
import os
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.backends.backend_pdf import PdfPages
from PIL import Image

from pipeline.errors import PipelineError
from pipeline.report.pdf import caption_figure
from pipeline.report.style import ReportFigure

Maker = Callable[[], ReportFigure]
#: Workers at most (more gains nothing: a report has tens of figures).
MAX_WORKERS = 4
#: zlib level of the PNGs: 1 is several times faster than the default, files ~15 % larger.
PNG_COMPRESS_LEVEL = 1


@dataclass(frozen=True)
class RenderedFigure:
    """One drawn figure: the page's PNG and its pixel size; its PDF page is ``page`` of ``pdf``."""

    id: str
    title: str
    caption: str
    png: bytes
    size_px: tuple[int, int]
    pdf: int  #: which of :attr:`Rendered.pdfs`
    page: int  #: page index in that PDF


@dataclass(frozen=True)
class Rendered:
    """Every figure in order, and the PDFs holding their pages."""

    figures: list[RenderedFigure]
    pdfs: list[bytes]


def _png(fig: ReportFigure) -> tuple[bytes, tuple[int, int]]:
    """The figure's plots as PNG, without the (empty) caption strip."""
    canvas = FigureCanvasAgg(fig.figure)
    canvas.draw()
    pixels = np.asarray(canvas.buffer_rgba())
    # The layout just found holds for the PDF page too (positions are page fractions):
    # freezing it saves a second constrained-layout pass, the dearest step.
    fig.figure.set_layout_engine("none")
    cut = int(round(fig.body.bbox.y0))  # display coordinates count from the bottom
    pixels = pixels[: pixels.shape[0] - cut]
    buffer = io.BytesIO()
    Image.fromarray(pixels).save(buffer, format="png", compress_level=PNG_COMPRESS_LEVEL)
    return buffer.getvalue(), (pixels.shape[1], pixels.shape[0])


def _draw(
    makers: Sequence[Maker], indices: Sequence[int], worker: int, send: Callable[[Any], None]
) -> bytes:
    """Draw ``indices`` of ``makers``; ``send`` each figure's message; return their PDF."""
    buffer = io.BytesIO()
    with PdfPages(buffer) as pdf:
        for page, index in enumerate(indices):
            fig = makers[index]()
            png, size = _png(fig)
            caption_figure(fig, f"Figure {index + 1}. {fig.title}. {fig.caption}")
            pdf.savefig(fig.figure)
            send((index, RenderedFigure(fig.id, fig.title, fig.caption, png, size, worker, page)))
    return buffer.getvalue()


def default_workers(n_figures: int) -> int:
    """One worker per core, at most :data:`MAX_WORKERS` and one per figure."""
    return max(1, min(os.cpu_count() or 1, MAX_WORKERS, n_figures))


class FigureRendering:
    """Figures being drawn: start with :meth:`start`, collect with :meth:`finish`.

    The caller may do other work between the two (the text and table pages).
    """

    def __init__(self, makers: Sequence[Maker], workers: int | None = None) -> None:
        self.makers = list(makers)
        n = default_workers(len(self.makers)) if workers is None else max(1, workers)
        forkable = "fork" in multiprocessing.get_all_start_methods()
        self.n_workers = n if forkable and len(self.makers) > 1 else 1
        self._processes: list[Any] = []
        self._queue: Any = None

    def start(self) -> None:
        if self.n_workers == 1:
            return
        context = multiprocessing.get_context("fork")
        self._queue = context.Queue()
        for k in range(self.n_workers):
            indices = list(range(k, len(self.makers), self.n_workers))
            process = context.Process(
                target=_worker, args=(self.makers, indices, k, self._queue), daemon=True
            )
            process.start()
            self._processes.append(process)

    def finish(self, progress: Callable[[int, int, str], None] | None = None) -> Rendered:
        """Every figure, in order; ``progress(done, total, title)`` as each one arrives."""
        total = len(self.makers)
        figures: dict[int, RenderedFigure] = {}

        def receive(message: tuple[int, RenderedFigure]) -> None:
            index, figure = message
            figures[index] = figure
            if progress is not None:
                progress(len(figures), total, figure.title)

        if self.n_workers == 1:
            pdf = _draw(self.makers, range(total), 0, receive)
            return Rendered([figures[i] for i in range(total)], [pdf])
        pdfs: dict[int, bytes] = {}
        try:
            while len(pdfs) < self.n_workers:
                kind, payload = self._queue.get()
                if kind == "figure":
                    receive(payload)
                elif kind == "pdf":
                    pdfs[payload[0]] = payload[1]
                else:
                    raise PipelineError(f"drawing a report figure failed:\n{payload}")
        finally:
            for process in self._processes:
                process.join(timeout=5)
                if process.is_alive():
                    process.terminate()
        return Rendered([figures[i] for i in range(total)], [pdfs[k] for k in sorted(pdfs)])


def _worker(makers: Sequence[Maker], indices: list[int], k: int, queue: Any) -> None:
    try:
        pdf = _draw(makers, indices, k, lambda message: queue.put(("figure", message)))
        queue.put(("pdf", (k, pdf)))
    except BaseException:  # report it to the parent, which is waiting for this worker
        queue.put(("error", traceback.format_exc()))
