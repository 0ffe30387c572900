"""Sobol indices of a sensitivity study, from its stored runs."""

from __future__ import annotations

import pandas as pd

from pipeline.study.sensitivity import SobolIndices, design_values, sobol_indices
from pipeline.study.types import StudySpec


def indices_from_summary(spec: StudySpec, summary: pd.DataFrame) -> list[SobolIndices]:
    """One :class:`SobolIndices` per output of ``spec``'s sensitivity section.

    Each design row takes the value of its run in ``summary``; failed runs, runs not
    stored yet and NaN values count as missing (their blocks are left out).
    """
    design = spec.sensitivity
    if design is None:
        return []
    ok = summary[summary["status"] == "ok"]
    results = []
    for output in design.outputs:
        if output not in ok.columns:
            values: dict[str, float] = {}
        else:
            column = pd.to_numeric(ok[output], errors="coerce")
            values = dict(zip(ok["run_id"].astype(str), column.astype(float), strict=True))
        results.append(sobol_indices(design, output, design_values(design, design.row_run_ids,
                                                                   values)))  # fmt: skip
    return results
