"""The figures of the reference study's experiments (``pipeline paper``).

Inputs are plain arrays (histories keyed by :data:`pipeline.model.result.TIMESERIES_NAMES`),
so this module needs nothing from the rooms that compute them. Style and labels
are the report's (:mod:`pipeline.report.figures.style`, :mod:`pipeline.report.words.labels`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from pipeline.model.parameters import RAD_S_TO_RPM  # a name the model owns (docs/architecture.md)
from pipeline.report.figures.histories import shade_start_up
from pipeline.report.figures.style import (
    RC_PARAMS,
    REFERENCE_COLOUR,
    save_png,
    series_style,
    standalone_figure,
)
from pipeline.report.words.labels import axis_label

#: ``(name, histories)`` of one run, as the figures take them.
History = tuple[str, Mapping[str, np.ndarray]]
#: ``(wob_kn, bit speed [rad/s], torque on bit [kN m])`` of one bit-torque curve.
Curve = tuple[float, np.ndarray, np.ndarray]


def _new_figure(rows: int, height_per_row_in: float = 2.1) -> tuple[Figure, list[Axes]]:
    fig = standalone_figure(1.0 + height_per_row_in * rows)
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel(axis_label("t_s"))
    return fig, list(axes)


def _time_limits(ax: Axes, histories: Sequence[History]) -> None:
    ends = [float(ts["t_s"][-1]) for _, ts in histories if len(ts["t_s"])]
    if ends:
        ax.set_xlim(0.0, max(ends))


def _legend_on_top(fig: Figure, ax: Axes, title: str) -> None:
    """The title, then the legend in one row above the plots, where it hides no curve."""
    fig.suptitle(title)
    n_labels = len(ax.get_legend_handles_labels()[1])
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncols=min(n_labels, 3),
              fontsize="small", frameon=False)  # fmt: skip


def overlay_figure(
    histories: Sequence[History],
    columns: Sequence[str],
    title: str,
    window_start_s: float | None = None,
    references: Mapping[str, tuple[float, str]] | None = None,
) -> Figure:
    """One row per column of ``columns``, every run of ``histories`` overlaid in each row.

    ``references`` maps a column to a ``(value, label)`` drawn as a thin horizontal line.
    """
    fig, axes = _new_figure(len(columns), 2.8 if len(columns) > 1 else 4.0)
    for ax, column in zip(axes, columns, strict=True):
        shade_start_up(ax, window_start_s, label=ax is axes[0])
        for k, (name, ts) in enumerate(histories):
            ax.plot(ts["t_s"], ts[column], lw=1.3, label=name, **series_style(k))
        if references and column in references:
            value, label = references[column]
            ax.axhline(value, color=REFERENCE_COLOUR, ls=":", lw=1.2, label=label)
        ax.set_ylabel(axis_label(column))
    _time_limits(axes[-1], histories)
    _legend_on_top(fig, axes[0], title)
    return fig


def stacked_figure(
    histories: Sequence[History],
    column: str,
    title: str,
    window_start_s: float | None = None,
) -> Figure:
    """One row per run, same time and value axes: for histories that hide each other overlaid."""
    fig, axes = _new_figure(len(histories))
    lows = [float(np.min(ts[column])) for _, ts in histories if len(ts[column])]
    highs = [float(np.max(ts[column])) for _, ts in histories if len(ts[column])]
    for k, (ax, (name, ts)) in enumerate(zip(axes, histories, strict=True)):
        shade_start_up(ax, window_start_s)
        ax.plot(ts["t_s"], ts[column], color=series_style(k)["color"], lw=1.0)
        ax.set_ylabel(axis_label(column))
        ax.set_title(name, loc="left", fontsize="medium")
    if lows:
        pad = 0.05 * max(max(highs) - min(lows), 1e-9)
        for ax in axes:
            ax.set_ylim(min(lows) - pad, max(highs) + pad)
    _time_limits(axes[-1], histories)
    fig.suptitle(title)
    return fig


def law_comparison_figure(
    laws: Sequence[tuple[str, Sequence[History]]],
    column: str,
    title: str,
    window_start_s: float | None = None,
) -> Figure:
    """One row per experiment, ``column`` under each ROP law overlaid (style per law)."""
    n_rows = min(len(histories) for _, histories in laws)
    fig, axes = _new_figure(n_rows, 2.4)
    for k, ax in enumerate(axes):
        shade_start_up(ax, window_start_s, label=k == 0)
        for j, (law, histories) in enumerate(laws):
            name, ts = histories[k]
            ax.plot(ts["t_s"], ts[column], lw=1.4, **series_style(j),
                    label=f"{law} ROP law")  # fmt: skip
        ax.set_title(laws[0][1][k][0], loc="left", fontsize="medium")
        ax.set_ylabel(axis_label(column))
    _time_limits(axes[-1], [h for _, hs in laws for h in hs])
    _legend_on_top(fig, axes[0], title)
    return fig


def penetration_figure(
    histories: Sequence[History], title: str, window_start_s: float | None = None
) -> Figure:
    """Accumulated penetration of each run and, below, its difference to the first run [mm].

    The curves lie within millimetres of each other, so the difference shows what
    the overlay cannot; it is drawn only for runs sampled at the first run's times.
    """
    fig, (total, diff) = _new_figure(2, 3.0)
    first = histories[0][1]
    for k, (name, ts) in enumerate(histories):
        style: dict[str, Any] = {**series_style(k), "lw": 1.4, "label": name}
        total.plot(ts["t_s"], ts["penetration_m"], **style)
        if len(ts["t_s"]) == len(first["t_s"]) and np.allclose(ts["t_s"], first["t_s"]):
            diff.plot(ts["t_s"], 1e3 * (ts["penetration_m"] - first["penetration_m"]), **style)
    for ax in (total, diff):
        shade_start_up(ax, window_start_s, label=ax is total)
    total.set_ylabel(axis_label("penetration_m"))
    diff.set_ylabel(f"Penetration − {histories[0][0].split(' (')[0]} [mm]")
    _time_limits(diff, histories)
    _legend_on_top(fig, total, title)
    return fig


def _to_rpm(w: Any) -> Any:
    return np.asarray(w) * RAD_S_TO_RPM


def _to_rad_s(rpm: Any) -> Any:
    return np.asarray(rpm) / RAD_S_TO_RPM


def bit_torque_figure(
    curves: Sequence[Curve], eps_rad_s: float | None = None, operating_rpm: float | None = None
) -> Figure:
    """The regularized torque-on-bit law ``T_bit(w)``, one curve per weight on bit."""
    fig = standalone_figure(5.5)
    ax = fig.subplots()
    ax.grid(True, alpha=0.3)
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.axvline(0.0, color="0.5", lw=0.8)
    for k, (wob_kn, w, torque_knm) in enumerate(curves):
        ax.plot(w, torque_knm, lw=1.6, **series_style(k),
                label=f"WOB = {wob_kn:g} kN")  # fmt: skip
    if eps_rad_s:
        for sign in (-1, 1):
            ax.axvline(sign * eps_rad_s, color=REFERENCE_COLOUR, ls=":", lw=1.0,
                       label=f"w = ±ε = ±{eps_rad_s:g} rad/s" if sign > 0 else None)  # fmt: skip
    if operating_rpm:
        ax.axvline(operating_rpm / RAD_S_TO_RPM, color=REFERENCE_COLOUR, ls="-.", lw=1.0,
                   label=f"operating point {operating_rpm:g} RPM")  # fmt: skip
    ax.set_xlabel("Bit speed w [rad/s]")
    ax.set_ylabel("Torque on bit T_bit [kN·m]")
    rpm_axis = ax.secondary_xaxis("top", functions=(_to_rpm, _to_rad_s))
    rpm_axis.set_xlabel("Bit speed [RPM]")
    if curves:
        ax.set_xlim(float(curves[0][1][0]), float(curves[0][1][-1]))
    ax.legend(loc="lower right", fontsize="small", framealpha=0.9)
    fig.suptitle("Regularized bit-torque law")
    return fig


#: The files :func:`save_paper_figures` writes.
PAPER_FIGURES = (
    "bit_torque.png",
    "speeds.png",
    "drive_torque.png",
    "bit_torque_history.png",
    "wob.png",
    "rop.png",
    "penetration.png",
    "penetration_laws.png",
)


def save_paper_figures(
    out_dir: Path | str,
    laws: Sequence[tuple[str, Sequence[History]]],
    curves: Sequence[Curve],
    *,
    window_start_s: float | None = None,
    eps_rad_s: float | None = None,
    operating_rpm: float | None = None,
) -> list[Path]:
    """Write every figure of :data:`PAPER_FIGURES` into ``out_dir``.

    Parameters
    ----------
    laws
        ``(rop_law, histories of experiments 1–3)``; the first law's runs give the
        per-quantity figures, all laws the penetration comparison.
    curves
        The bit-torque curves to draw.
    window_start_s
        Start of the metrics window [s]; earlier times are shaded.
    """
    with matplotlib.rc_context(RC_PARAMS):  # type: ignore[arg-type]
        figures = _paper_figures(laws, curves, window_start_s, eps_rad_s, operating_rpm)
    return [save_png(fig, Path(out_dir) / name) for name, fig in figures.items()]


def _paper_figures(
    laws: Sequence[tuple[str, Sequence[History]]],
    curves: Sequence[Curve],
    window_start_s: float | None,
    eps_rad_s: float | None,
    operating_rpm: float | None,
) -> dict[str, Figure]:
    law, runs = laws[0]
    on = f" ({law} ROP law)"
    return {
        "bit_torque.png": bit_torque_figure(curves, eps_rad_s, operating_rpm),
        "speeds.png": overlay_figure(
            runs,
            ("top_rpm", "bit_rpm"),
            "Top-drive and bit speed" + on,
            window_start_s,
            {c: (operating_rpm, f"target {operating_rpm:g} RPM") for c in ("top_rpm", "bit_rpm")}
            if operating_rpm
            else None,
        ),
        "drive_torque.png": overlay_figure(
            runs, ("torque_top_knm",), "Drive torque" + on, window_start_s
        ),
        "bit_torque_history.png": overlay_figure(
            runs, ("tob_knm",), "Torque on bit" + on, window_start_s
        ),
        "wob.png": stacked_figure(runs, "wob_kn", "Weight on bit" + on, window_start_s),
        "rop.png": stacked_figure(runs, "rop_m_h", "Rate of penetration" + on, window_start_s),
        "penetration.png": penetration_figure(runs, "Accumulated penetration" + on, window_start_s),
        "penetration_laws.png": law_comparison_figure(
            laws, "penetration_m", "Accumulated penetration under both ROP laws", window_start_s
        ),
    }
