"""How the real string moves the linear stick-slip boundary, against the reference string.

When a study's string is not the reference study's uniform pipe in air (sections, mud,
an inclined well with wall friction), the caller computes the same map's linear boundary
for that reference string as well (``reference_growth`` beside ``growth`` in each entry
of :mod:`pipeline.execution.linear_maps`); this module puts the two side by side in words.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pipeline.report.data.results import StudyData
from pipeline.report.words.labels import (
    format_number,
    lower_first,
    point_label,
    pretty_name,
    with_unit,
)

#: What the comparison is against, in words.
REFERENCE_STRING = (
    "the uniform reference string in air (3 000 m of 5\" pipe, the BHA as the bit's mass)"
)


def boundary_crossings(values: np.ndarray, growth: np.ndarray) -> list[float]:
    """Where ``growth`` (sampled at ``values``) changes sign, by linear interpolation."""
    found = []
    side = growth > 0.0  # a zero counts as stable: the boundary is where growth turns > 0
    for i in np.flatnonzero(side[:-1] != side[1:]):
        g0, g1 = float(growth[i]), float(growth[i + 1])
        found.append(float(values[i] + (values[i + 1] - values[i]) * g0 / (g0 - g1)))  # g0 ≠ g1
    return found


def _first_onsets(along: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Per column of ``grid`` (rows follow ``along``): the first sign change, NaN if none."""
    out = np.full(grid.shape[1], np.nan)
    for j in range(grid.shape[1]):
        crossings = boundary_crossings(along, grid[:, j])
        if crossings:
            out[j] = crossings[0]
    return out


def _span(values: np.ndarray, name: str) -> str:
    finite = values[np.isfinite(values)]
    low, high = format_number(float(np.min(finite)), 3), format_number(float(np.max(finite)), 3)
    return with_unit(low if low == high else f"{low}–{high}", name)


def shift_sentence(entry: dict[str, Any]) -> str:
    """One entry's comparison in words ("" without a reference boundary)."""
    if "reference_growth" not in entry:
        return ""
    x, y = entry["x"], entry["y"]
    xs, ys = np.asarray(entry["x_values"]), np.asarray(entry["y_values"])
    own, ref = np.asarray(entry["growth"]), np.asarray(entry["reference_growth"])
    if "rock.wob_kn" in (x, y):  # the critical WOB at each value of the other axis
        along, across, grid_own, grid_ref = (ys, xs, own, ref) if y == "rock.wob_kn" else (
            xs, ys, own.T, ref.T)  # fmt: skip
        other = x if y == "rock.wob_kn" else y
        mine, theirs = _first_onsets(along, grid_own), _first_onsets(along, grid_ref)
        both = np.isfinite(mine) & np.isfinite(theirs)
        words = (
            f"Linear stick-slip boundary over {lower_first(pretty_name(other))} "
            f"{_span(across, other)}: "
        )
        if not np.any(np.isfinite(mine)):
            words += "this string has no boundary on the map (it is "
            words += "unstable" if np.all(grid_own > 0) else "stable"
            words += f" everywhere on it), {REFERENCE_STRING} "
            words += (f"has it at WOB {_span(theirs, 'rock.wob_kn')}."
                      if np.any(np.isfinite(theirs)) else "has none either.")  # fmt: skip
            return words
        words += f"WOB {_span(mine, 'rock.wob_kn')} for this string, against "
        if not np.any(both):
            return words + f"none on the map for {REFERENCE_STRING}."
        shift = float(np.mean(mine[both] - theirs[both]))
        direction = "lower" if shift < 0 else "higher"
        return (
            words + f"{_span(theirs, 'rock.wob_kn')} for {REFERENCE_STRING}: the string in the "
            f"hole moves it {with_unit(format_number(abs(shift), 3), 'rock.wob_kn')} "
            f"{direction} on average."
        )
    share_own, share_ref = float(np.mean(own > 0)), float(np.mean(ref > 0))
    return (
        f"{100 * share_own:.0f} % of the {pretty_name(x)} × {pretty_name(y)} map is linearly "
        f"unstable for this string, {100 * share_ref:.0f} % for {REFERENCE_STRING}."
    )


def boundary_shift_sentences(data: StudyData) -> tuple[str, ...]:
    """The comparison for every boundary entry that has one, in study order."""
    linear = data.linear or {}
    out = []
    for entry in linear.get("boundaries", []):
        text = shift_sentence(entry)
        fixed = entry.get("fixed") or {}
        if text and fixed:
            text = f"At {point_label(list(fixed), list(fixed.values()))}: {lower_first(text)}"
        if text:
            out.append(text)
    return tuple(out)
