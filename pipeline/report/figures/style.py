"""The one style of every figure the package draws: backend, sizes, DPI, colours, saving.

Report pages (maps, sweeps, histories), the paper's figures and ``simulate --plot``
all take their look from here, and their labels from :mod:`pipeline.report.words.labels`.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # never a window; set before anything imports pyplot

from matplotlib.figure import Figure, SubFigure  # noqa: E402

from pipeline.storage import atomic_write_bytes  # noqa: E402

#: Every report figure is an A4 landscape page, so the PDF needs no rescaling.
PAGE_SIZE_IN = (11.69, 8.27)
#: Width of a stand-alone figure (paper figures, ``simulate --plot``) [in].
STANDALONE_WIDTH_IN = 10.0
#: PNG resolution of every figure: a report page is ~1120 px wide, shown at up to 960 px.
PNG_DPI = 96
#: Share of a figure page kept below the plots for the caption (PDF only; cropped in the PNG).
CAPTION_SHARE = 0.13

#: Regime colours in the metrics' order (calm to violent, then stalled and bit bounce):
#: light to dark, so the order holds in grey print too. A regime this table lacks is grey.
REGIME_COLOURS = {
    "smooth": "#fde725",
    "oscillating": "#7ad151",
    "stick-slip": "#22a884",
    "stalled": "#2a788e",
    "bit-bounce": "#440154",
}
UNKNOWN_REGIME_COLOUR = "#969696"
FAILED_COLOUR = "#bdbdbd"
#: Hatch over cells of runs that finished but whose numbers are in doubt.
DOUBT_COLOUR = "#808080"
#: Lines drawn over colour maps: black with a white halo, visible on every colour.
LINE_COLOUR = "black"

#: Colour maps (perceptually uniform) per metric.
METRIC_CMAPS = {
    "stick_slip_severity": "cividis",
    "rop_mean_m_h": "viridis",
    "rop_std_m_h": "viridis",
    "rop_cv": "viridis",
    "off_bottom_fraction": "magma",
}

#: Okabe–Ito colours, safe for colour-blind readers: every colour a figure names by hand.
BLUE = "#0072b2"
VERMILION = "#d55e00"
BLUISH_GREEN = "#009e73"
REDDISH_PURPLE = "#cc79a7"
SKY_BLUE = "#56b4e9"
#: Curves that stand for different runs or quantities, cycled with :data:`LINE_STYLES` so
#: they stay apart in grey.
SERIES_COLOURS = (BLUE, VERMILION, BLUISH_GREEN, REDDISH_PURPLE)
#: The best run or point of a figure (an optimization's, the trade-off's).
BEST_COLOUR = VERMILION
#: Runs drawn as points of one metric against an axis (the middle of viridis).
POINT_COLOUR = "#21918c"
LINE_STYLES = ("-", "--", "-.", ":")
#: Reference lines (targets, natural frequencies) and shaded spans.
REFERENCE_COLOUR = "0.25"
SHADE_COLOUR = "0.9"

RC_PARAMS: dict[str, Any] = {
    "font.size": 12,
    "axes.titlesize": 12,
    "axes.labelsize": 12,
    "legend.fontsize": 10,
    "figure.titlesize": 14,
    # Type 3 fonts keep PDF text searchable and extractable (glyph names map to Unicode)
    # and embed several times faster than TrueType (Type 42) subsets.
    "pdf.fonttype": 3,
    "axes.grid": False,
    "image.cmap": "viridis",
}


def series_style(k: int) -> dict[str, Any]:
    """Colour and line style of the ``k``-th curve of a figure."""
    return {
        "color": SERIES_COLOURS[k % len(SERIES_COLOURS)],
        "ls": LINE_STYLES[k % len(LINE_STYLES)],
    }


@dataclass(frozen=True)
class ReportFigure:
    """One figure of the report and the words around it."""

    id: str  #: HTML anchor, unique in the report
    section: str  #: id of the section it belongs to
    title: str
    caption: str
    figure: Figure  #: made by :func:`new_figure`: plots in ``subfigs[0]``, caption room below

    @property
    def body(self) -> SubFigure:
        return self.figure.subfigs[0]

    @property
    def foot(self) -> SubFigure:
        return self.figure.subfigs[1]


def new_figure() -> tuple[Figure, SubFigure]:
    """A page-sized figure with constrained layout (no overlapping labels).

    Returns the figure and the sub-figure to draw in; the strip below it holds the
    caption on the PDF page and is cut off the PNG.
    """
    fig = Figure(figsize=PAGE_SIZE_IN, dpi=PNG_DPI, layout="constrained")
    fig.subfigures(2, 1, height_ratios=[1.0 - CAPTION_SHARE, CAPTION_SHARE])
    return fig, fig.subfigs[0]


def standalone_figure(height_in: float) -> Figure:
    """A figure outside the report (paper figures, ``simulate --plot``), full width."""
    return Figure(figsize=(STANDALONE_WIDTH_IN, height_in), dpi=PNG_DPI, layout="constrained")


def save_png(fig: Figure, path: Path | str) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically (a reader never sees half a file)."""
    buffer = io.BytesIO()
    with matplotlib.rc_context(RC_PARAMS):  # type: ignore[arg-type]  # ticks are made at draw time
        fig.savefig(buffer, format="png", dpi=PNG_DPI)
    atomic_write_bytes(path, buffer.getvalue())
    return Path(path)
