"""Figure style shared by HTML and PDF: Agg backend, page size, colours that survive grey print."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import matplotlib

matplotlib.use("Agg")  # the report never opens a window; set before pyplot loads

from matplotlib.figure import Figure, SubFigure  # noqa: E402

#: Every figure is an A4 landscape page, so the PDF needs no rescaling.
PAGE_SIZE_IN = (11.69, 8.27)
#: PNG resolution for the HTML: ~1120 px wide, shown at up to 960 px.
PNG_DPI = 96
#: Share of a figure page kept below the plots for the caption (PDF only; cropped in the PNG).
CAPTION_SHARE = 0.13

#: Regime colours: viridis end and middle points, so light / mid / dark also in grey.
REGIME_COLOURS = {
    "smooth": "#fde725",
    "oscillating": "#21918c",
    "stick-slip": "#440154",
}
FAILED_COLOUR = "#bdbdbd"

#: Colour maps (perceptually uniform) per metric.
METRIC_CMAPS = {
    "stick_slip_severity": "cividis",
    "rop_mean_m_h": "viridis",
    "rop_std_m_h": "viridis",
    "rop_cv": "viridis",
}

#: Line styles cycled with colours so curves stay apart in grey.
LINE_STYLES = ("-", "--", ":", "-.")

RC_PARAMS: dict[str, Any] = {
    "font.size": 12,
    "axes.titlesize": 12,
    "axes.labelsize": 12,
    "legend.fontsize": 10,
    "figure.titlesize": 14,
    "pdf.fonttype": 42,  # embed TrueType so PDF text can be searched and extracted
    "axes.grid": False,
    "image.cmap": "viridis",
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


def plain_figure() -> Figure:
    """A page-sized figure for text and tables."""
    return Figure(figsize=PAGE_SIZE_IN, dpi=PNG_DPI, layout="constrained")
