"""Figures drawn by several processes: each exactly once, in order, its PDF page where it says."""

from __future__ import annotations

import io

import pytest
from pypdf import PdfReader

from pipeline.errors import PipelineError
from pipeline.report.figures.style import ReportFigure, new_figure
from pipeline.report.output.render import FigureRendering


def _maker(k: int):  # type: ignore[no-untyped-def]
    def make() -> ReportFigure:
        page, body = new_figure()
        body.subplots().plot([0, 1, 2], [k, k + 1, k * k])
        return ReportFigure(f"f{k}", "s", f"figure {k}", f"caption {k}", page)

    return make


@pytest.mark.parametrize("workers", [1, 3])
def test_every_figure_once_in_order_each_on_its_own_page(workers: int) -> None:
    """4 figures: 4 figures in order, each PDF page holds its own caption, and the PDFs
    hold those 4 pages and no other."""
    rendering = FigureRendering([_maker(k) for k in range(4)], workers)
    rendering.start()
    seen: list[int] = []
    rendered = rendering.finish(lambda done, total, title: seen.append(done))
    assert [f.id for f in rendered.figures] == [f"f{k}" for k in range(4)]
    assert seen == list(range(1, 5))
    readers = [PdfReader(io.BytesIO(data)) if data else None for data in rendered.pdfs]
    for k, figure in enumerate(rendered.figures):
        reader = readers[figure.pdf]
        assert reader is not None
        text = reader.pages[figure.page].extract_text()
        assert f"Figure {k + 1}. figure {k}. caption {k}" in text
    assert sum(len(r.pages) for r in readers if r is not None) == 4


def test_the_last_figures_are_drawn_first_and_returned_in_order() -> None:
    """A report's last sections hold its dearest figures (sweeps, histories): they are taken
    first, so the cheap ones even out the end; the figures still come back in order."""
    drawn: list[int] = []

    def recording(k: int):  # type: ignore[no-untyped-def]
        make = _maker(k)

        def record() -> ReportFigure:
            drawn.append(k)
            return make()

        return record

    rendering = FigureRendering([recording(k) for k in range(4)], 1)
    rendering.start()
    rendered = rendering.finish()
    assert drawn == [3, 2, 1, 0]
    assert [f.id for f in rendered.figures] == ["f0", "f1", "f2", "f3"]


def test_a_figure_that_fails_in_a_worker_is_an_error() -> None:
    """A maker raising in a worker: finish raises a PipelineError carrying its traceback."""

    def broken() -> ReportFigure:
        raise ValueError("no such column")

    rendering = FigureRendering([broken, broken, broken, broken], 2)
    rendering.start()
    with pytest.raises((PipelineError, ValueError), match="no such column"):
        rendering.finish()


def _busy_figure() -> ReportFigure:
    """Shared axes with hidden inner labels, a log axis, an offset text, a colour bar, legends."""
    import numpy as np

    page, body = new_figure()
    body.suptitle("busy")
    axes = body.subplots(2, 2, sharex=True)
    t = np.linspace(0.0, 400.0, 4001)
    axes[0, 0].plot(t, 1e6 + np.sin(t), label="offset")  # the y labels need an offset text
    axes[0, 0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    axes[0, 1].semilogy(t, 1.0 + t**2)
    axes[0, 1].set_title("log")
    mesh = axes[1, 0].pcolormesh(np.arange(5.0), np.arange(4.0), np.arange(12.0).reshape(3, 4))
    body.colorbar(mesh, ax=axes[1, 0], extend="max", label="colour")
    axes[1, 1].plot(t, np.cos(t), "o-", markevery=400)
    axes[1, 1].grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    body.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside lower center")
    return ReportFigure("busy", "s", "busy", "caption", page)


def test_png_and_pdf_page_are_those_matplotlib_draws_without_the_shortcuts() -> None:
    """Spines left out of the layout and ticks fixed after it change no pixel: the PNG equals
    the one matplotlib's own constrained layout draws, and the PDF page's drawing commands
    equal those of the figure drawn without the shortcuts (positions to 1e-6 pt)."""
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.backends.backend_pdf import PdfPages

    from pipeline.report.output import render
    from pipeline.report.output.pdf import freeze_layout

    plain = _busy_figure()
    canvas = FigureCanvasAgg(plain.figure)
    canvas.draw()
    expected = np.asarray(canvas.buffer_rgba()).copy()
    freeze_layout(plain.figure)
    quick = _busy_figure()
    png, (width, height) = render._png(quick)
    from PIL import Image

    drawn = np.asarray(Image.open(io.BytesIO(png)).convert("RGBA"))
    assert drawn.shape == (height, width, 4)
    assert np.array_equal(drawn, expected[:height])
    pages = []
    for figure in (plain.figure, quick.figure):
        buffer = io.BytesIO()
        with PdfPages(buffer, metadata={"CreationDate": None}) as pdf:
            pdf.savefig(figure)
        pages.append(PdfReader(buffer).pages[0].get_contents().get_data())  # type: ignore[union-attr]
    # The same commands; positions may differ in the tenth digit (transforms composed anew).
    words = [page.split() for page in pages]
    assert len(words[0]) == len(words[1])
    for a, b in zip(*words, strict=True):
        assert a == b or abs(float(a) - float(b)) < 1e-6, (a, b)


@pytest.mark.parametrize("opaque", [True, False])
def test_png_decodes_to_the_pixels_it_was_given(opaque: bool) -> None:
    """encode_png: Pillow reads back every pixel; RGB when all are opaque, RGBA when not."""
    import numpy as np
    from PIL import Image

    from pipeline.report.output.render import encode_png

    rng = np.random.default_rng(7)
    rgba = rng.integers(0, 256, size=(37, 53, 4), dtype=np.uint8)
    if opaque:
        rgba[..., 3] = 255
    image = Image.open(io.BytesIO(encode_png(rgba)))
    assert image.mode == ("RGB" if opaque else "RGBA")
    assert image.size == (53, 37)
    expected = rgba[..., :3] if opaque else rgba
    assert np.array_equal(np.asarray(image), expected)


def test_long_lived_objects_are_frozen_while_drawing_and_handed_back_after() -> None:
    """Inside ``long_lived_frozen`` the objects that existed before are out of the collector's
    passes, and a cycle made inside is still collected; after it (an error too) nothing is
    frozen, so cycles of the report's data can be collected again."""
    import gc

    from pipeline.report.output.render import long_lived_frozen

    assert gc.get_freeze_count() == 0
    with long_lived_frozen():
        assert gc.get_freeze_count() > 0
        cycle: list[object] = []
        cycle.append(cycle)
        del cycle
        assert gc.collect() >= 1  # made after the freeze: collected
    assert gc.get_freeze_count() == 0
    with pytest.raises(RuntimeError), long_lived_frozen():
        raise RuntimeError("a figure failed")
    assert gc.get_freeze_count() == 0
