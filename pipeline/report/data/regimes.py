"""The regimes' order, mildest first as the metrics name them, and where an unknown one goes.

A regime the metrics do not name (results computed under an older definition, a missing
value) ranks *after the worst*: where several runs share a cell or a value the report
shows the worst of them, and a regime it cannot place must not hide behind a milder one
it knows; in lists it comes after the known ones. On a map it has no colour code.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import pandas as pd

from pipeline.metrics import REGIMES  # a name the metrics own (docs/architecture.md)


def regime_rank(regime: Any) -> int:
    """Position of ``regime`` among the metrics' regimes, mildest first; ``len(REGIMES)`` for
    one they do not name."""
    return REGIMES.index(regime) if regime in REGIMES else len(REGIMES)


def worst_regime(regimes: Iterable[Any]) -> Any:
    """The worst of ``regimes`` (the first of equals): an unknown one over any known."""
    return max(regimes, key=regime_rank)


def by_rank(regimes: Iterable[Any]) -> list[Any]:
    """``regimes`` mildest first, unknown ones last (stable among equals)."""
    return sorted(regimes, key=regime_rank)


def regime_codes(regimes: pd.Series) -> pd.Series:
    """Each regime's rank as a number for the maps' colours; NaN where the metrics name none."""
    return pd.to_numeric(regimes.map({r: i for i, r in enumerate(REGIMES)}), errors="coerce")


def regime_order() -> list[str]:
    """Every regime the metrics name, in their order (the order of colours and codes)."""
    return list(REGIMES)
