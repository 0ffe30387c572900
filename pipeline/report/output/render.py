"""Drawing a report's figures, in worker processes and in this one.

Each figure is drawn once for the page (PNG, caption strip cut off) and once as a
PDF page, then dropped, so memory stays flat however large the study. Workers are
forked after the figures are planned, so they inherit the study's data and the
makers instead of receiving them. Every drawing process takes the next figure not
yet taken (a shared counter), so a slow figure holds up no queue behind it; each
draws into one PDF of its own (fonts are embedded once per PDF, a dear step) and a
worker sends each PNG back as soon as it is drawn, so the caller can show progress.
The calling process joins in drawing the figures left when it calls ``finish``.
"""

from __future__ import annotations

import contextlib
import gc
import io
import multiprocessing
import os
import queue as _queue
import signal
import struct
import threading
import traceback
import weakref
import zlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.backends.backend_pdf import PdfPages
from matplotlib.figure import Figure
from matplotlib.ticker import FixedFormatter, FixedLocator, NullLocator

from pipeline.errors import PipelineError
from pipeline.processes import die_with_parent
from pipeline.report.figures.style import ReportFigure
from pipeline.report.output.pdf import caption_figure, freeze_layout

Maker = Callable[[], ReportFigure]
Progress = Callable[[int, int, str], None]
#: Drawing processes at most, this one included (more gains nothing: a report has
#: tens of figures).
MAX_WORKERS = 4
#: zlib level of the PNGs: 1 is several times faster than the default, files ~15 % larger.
PNG_COMPRESS_LEVEL = 1
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: zlib level of the PDFs' streams: 1 saves a tenth of each page's time, files ~18 % larger.
PDF_COMPRESS_LEVEL = 1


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


#: Spine → (its tick line, its tick labels), as :meth:`matplotlib.axis.Tick` names them.
_SPINE_SIDES = {
    "bottom": ("tick1line", "label1"),
    "left": ("tick1line", "label1"),
    "top": ("tick2line", "label2"),
    "right": ("tick2line", "label2"),
}


def measure_spines_only_where_needed(figure: Figure) -> None:
    """Leave out of the layout each spine whose extent cannot widen what it measures.

    Constrained layout measures every spine of every Axes, twice, and each
    measurement recomputes that axis' ticks (locator, formatter, tick artists). A spine reaches past
    the Axes box only by the tick marks on its side, and where that side also shows
    tick labels, the labels (measured anyway) reach further still: the layout, and so
    every pixel, is the same without it. Spines with tick marks but no labels (inner
    panels of shared axes) stay measured.
    """
    for ax in figure.get_axes():
        for name, spine in ax.spines.items():
            sides = _SPINE_SIDES.get(name)
            axis = getattr(spine, "axis", None)
            if sides is None or axis is None or not spine.get_in_layout():
                continue
            tick_line, label = sides
            ticks = [*axis.get_major_ticks(1), *axis.get_minor_ticks(1)]  # styles as all
            marks = any(getattr(t, tick_line).get_visible() for t in ticks)
            labelled = getattr(axis.get_major_ticks(1)[0], label).get_visible()
            if not marks or labelled:
                spine.set_in_layout(False)


def freeze_ticks(figure: Figure) -> None:
    """Fix every axis' ticks and their labels where they now are (after the layout).

    Each draw asks every locator and formatter again, several times per axis; once
    the Axes stop moving the answers cannot change (an automatic locator depends on
    the view limits and the Axes' size in inches, both fixed now, not on the DPI), so
    the PNG and the PDF page are drawn from fixed lists: the same ticks, the same text.
    """
    for ax in figure.get_axes():
        for axis in (ax.xaxis, ax.yaxis):
            for which in (axis.major, axis.minor):
                locator, formatter = which.locator, which.formatter
                if locator is None or formatter is None or isinstance(locator, NullLocator):
                    continue
                locs = list(locator())
                labels = formatter.format_ticks(locs)
                fixed = FixedFormatter(labels)
                fixed.set_offset_string(formatter.get_offset())
                fixed.set_axis(axis)
                fixed_locs = FixedLocator(locs)
                fixed_locs.set_axis(axis)
                which.locator, which.formatter = fixed_locs, fixed


def _png(fig: ReportFigure) -> tuple[bytes, tuple[int, int]]:
    """The figure's plots as PNG, without the (empty) caption strip."""
    measure_spines_only_where_needed(fig.figure)
    canvas = FigureCanvasAgg(fig.figure)
    engine = fig.figure.get_layout_engine()
    if engine is not None:  # as the draw would, but first, so the ticks can be fixed after it
        engine.execute(fig.figure)
    # The layout just found holds for the PDF page too (positions are page fractions):
    # freezing it saves a second constrained-layout pass, the dearest step.
    freeze_layout(fig.figure)
    freeze_ticks(fig.figure)
    canvas.draw()
    pixels = np.asarray(canvas.buffer_rgba())
    cut = int(round(fig.body.bbox.y0))  # display coordinates count from the bottom
    pixels = pixels[: pixels.shape[0] - cut]
    return encode_png(pixels), (pixels.shape[1], pixels.shape[0])


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    crc = zlib.crc32(kind + data) & 0xFFFFFFFF
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)


def encode_png(rgba: np.ndarray) -> bytes:
    """``(height, width, 4)`` 8-bit pixels as a PNG: RGB when every pixel is opaque.

    Rows are stored unfiltered and deflated at :data:`PNG_COMPRESS_LEVEL`: on plots (wide
    flat areas) that is as small as Pillow's adaptively filtered rows and three times
    faster to write.
    """
    opaque = bool((rgba[..., 3] == 255).all())
    pixels = rgba[..., :3] if opaque else rgba
    height, width, channels = pixels.shape
    rows = np.empty((height, width * channels + 1), np.uint8)
    rows[:, 0] = 0  # filter type of each row: none
    rows[:, 1:] = pixels.reshape(height, width * channels)
    header = struct.pack(">IIBBBBB", width, height, 8, 2 if opaque else 6, 0, 0, 0)
    return (
        _PNG_SIGNATURE
        + _png_chunk(b"IHDR", header)
        + _png_chunk(b"IDAT", zlib.compress(rows.tobytes(), PNG_COMPRESS_LEVEL))
        + _png_chunk(b"IEND", b"")
    )


@contextlib.contextmanager
def _pdf_pages(buffer: io.BytesIO) -> Iterator[PdfPages]:
    """A PDF written into ``buffer``, its streams compressed at :data:`PDF_COMPRESS_LEVEL`."""
    with matplotlib.rc_context({"pdf.compression": PDF_COMPRESS_LEVEL}), PdfPages(buffer) as pdf:
        yield pdf


def _draw_one(makers: Sequence[Maker], index: int, pdf: PdfPages, doc: int) -> RenderedFigure:
    """Draw figure ``index`` of ``makers``: its PNG, and its page appended to ``pdf``."""
    fig = makers[index]()
    png, size = _png(fig)
    caption_figure(fig, f"Figure {index + 1}. {fig.title}. {fig.caption}")
    pdf.savefig(fig.figure)
    return RenderedFigure(fig.id, fig.title, fig.caption, png, size, doc, pdf.get_pagecount() - 1)


@contextlib.contextmanager
def long_lived_frozen() -> Iterator[None]:
    """Leave the objects that exist now out of the garbage collector's passes, until the end.

    Drawing figures makes and drops many objects, so the collector runs hundreds of times
    during a report, and each full pass walks every object of every loaded module and of
    the study's data: 0.25–0.28 s of a process's figure CPU (2 full passes for the 13
    figures of ``wob_rpm_map``), 0.08–0.09 s once frozen. Workers forked inside inherit the
    frozen set. At the end the objects are handed back to the collector (``gc.unfreeze``),
    so a process that builds many reports leaks none of their cycles.
    """
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


def default_workers(n_figures: int) -> int:
    """One drawing process per core, at most :data:`MAX_WORKERS` and one per figure."""
    return max(1, min(os.cpu_count() or 1, MAX_WORKERS, n_figures))


class _Counter:
    """The next figure to draw, shared by every drawing process (or this one alone).

    Figures are handed out last first: a report's last sections (sweeps, then time
    histories) hold its dearest figures, up to twice a map's time, so drawn first they
    leave the cheap ones to even out the processes' finish (longest first scheduling).
    """

    def __init__(self, total: int, shared: Any = None) -> None:
        self.total = total
        self._shared = shared
        self._next = 0

    def take(self) -> int | None:
        """The index of a figure nobody has taken yet, or None when all are taken."""
        if self._shared is None:
            index, self._next = self._next, self._next + 1
        else:
            with self._shared.get_lock():
                index = self._shared.value
                self._shared.value = index + 1
        return self.total - 1 - index if index < self.total else None


class FigureRendering:
    """Figures being drawn: start the workers with :meth:`start`, collect with :meth:`finish`.

    The caller may do other work between the two; :meth:`finish` then draws figures
    too until none is left.
    """

    def __init__(self, makers: Sequence[Maker], workers: int | None = None) -> None:
        self.makers = list(makers)
        n = default_workers(len(self.makers)) if workers is None else max(1, workers)
        forkable = "fork" in multiprocessing.get_all_start_methods()
        #: Drawing processes, this one included.
        self.n_workers = n if forkable and len(self.makers) > 1 else 1
        self._processes: list[Any] = []
        self._queue: Any = None
        self._counter = _Counter(len(self.makers))

    def start(self) -> None:
        """Fork the workers (none when this process draws alone); they start drawing."""
        if self.n_workers == 1:
            return
        context = multiprocessing.get_context("fork")
        self._queue = context.Queue()
        self._counter = _Counter(len(self.makers), context.Value("i", 0))
        with _interrupts_held():
            for k in range(self.n_workers - 1):
                process = context.Process(
                    target=_worker,
                    args=(self.makers, self._counter, k, self._queue, os.getpid()),
                    daemon=True,
                )
                process.start()
                self._processes.append(process)
        # Should the caller fail before :meth:`finish`, the workers go when this object does.
        weakref.finalize(self, _stop, list(self._processes))

    def finish(self, progress: Progress | None = None) -> Rendered:
        """Every figure, in order; ``progress(done, total, title)`` as each one arrives."""
        total = len(self.makers)
        own = len(self._processes)  # this process's PDF comes after the workers'
        figures: dict[int, RenderedFigure] = {}
        pdfs: dict[int, bytes] = {}

        def receive(message: tuple[str, Any]) -> None:
            kind, payload = message
            if kind == "figure":
                index, figure = payload
                figures[index] = figure
                if progress is not None:
                    progress(len(figures), total, figure.title)
            elif kind == "pdf":
                pdfs[payload[0]] = payload[1]
            else:
                raise PipelineError(f"drawing a report figure failed:\n{payload}")

        def drain() -> None:  # what the workers sent so far, without waiting
            while self._queue is not None:
                try:
                    message = self._queue.get_nowait()
                except _queue.Empty:
                    return
                receive(message)

        try:
            buffer = io.BytesIO()
            with _pdf_pages(buffer) as pdf:
                drain()
                while (index := self._counter.take()) is not None:
                    receive(("figure", (index, _draw_one(self.makers, index, pdf, own))))
                    drain()
            pdfs[own] = buffer.getvalue()
            while len(pdfs) < own + 1:
                receive(self._wait())
        except BaseException:
            _stop(self._processes)
            raise
        for process in self._processes:
            process.join(timeout=5)
            if process.is_alive():
                process.kill()
        return Rendered([figures[i] for i in range(total)], [pdfs[k] for k in sorted(pdfs)])

    def _wait(self) -> tuple[str, Any]:
        """The next message of a worker; an error when one died without a word."""
        while True:
            try:
                message: tuple[str, Any] = self._queue.get(timeout=1.0)
                return message
            except _queue.Empty:
                dead = [p.exitcode for p in self._processes if p.exitcode not in (None, 0)]
                if dead:
                    raise PipelineError(
                        f"a process drawing report figures died (exit code {dead[0]})"
                    ) from None


@contextlib.contextmanager
def _interrupts_held() -> Any:
    """Hold Ctrl-C while the workers fork, and raise it after: a KeyboardInterrupt raised
    inside ``os.fork``'s own hooks is printed and dropped, so the report would finish as
    though it never came."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: pending.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if pending:
        raise KeyboardInterrupt


def _stop(processes: Sequence[Any]) -> None:
    """End the figure workers at once (Ctrl-C, an error): SIGKILL, not SIGTERM. They only
    draw into memory, and a worker forked a moment ago still runs the parent's SIGTERM
    handler, which would print its traceback on the way out."""
    for process in processes:
        if process.is_alive():
            process.kill()
            process.join(timeout=5)


def _worker(
    makers: Sequence[Maker], counter: _Counter, k: int, queue: Any, parent_pid: int
) -> None:
    die_with_parent(parent_pid)
    try:
        buffer = io.BytesIO()
        with _pdf_pages(buffer) as pdf:
            while (index := counter.take()) is not None:
                queue.put(("figure", (index, _draw_one(makers, index, pdf, k))))
        queue.put(("pdf", (k, buffer.getvalue())))
    except BaseException:  # report it to the parent, which is waiting for this worker
        queue.put(("error", traceback.format_exc()))
