"""A study's objective in an engineer's words, with units, for the report's prose.

:meth:`pipeline.study.objective.Objective.describe` speaks in column names
(``valid is true, stalled is false``), which is what a query needs; a report reader
wants ``the highest mean ROP among the finished runs that are valid (settled,
and the WOB never zero on a locked bit), do not stall and are not in the stick-slip
regime``.
"""

from __future__ import annotations

from pipeline.report.words.labels import (
    and_list,
    format_number,
    lower_first,
    pretty_name,
    short_value,
)
from pipeline.study.objective import TIE_PERCENT, Constraint, Objective

#: (flag, required value) → what a run that meets it does, as a verb phrase.
FLAG_WORDS: dict[tuple[str, bool], str] = {
    ("valid", True): "are valid (settled, and the WOB never zero on a locked bit)",
    ("valid", False): "are not valid",
    ("stalled", False): "do not stall",
    ("stalled", True): "stall",
    ("settled", True): "are settled in the analysis window",
    ("settled", False): "are not settled in the analysis window",
    ("bit_bounce", False): "have no bit bounce",
    ("bit_bounce", True): "have bit bounce",
    ("rock_drives_bit", False): "never have the rock drive the bit",
    ("rock_drives_bit", True): "have the rock drive the bit",
}


def _name(metric: str) -> str:
    return lower_first(pretty_name(metric))


def constraint_words(constraint: Constraint) -> str:
    """What a run meeting ``constraint`` does, as a verb phrase: ``do not stall``, ``are not
    in the stick-slip regime``, ``have a stick-slip severity of at most 0.8``, ``have a
    mean ROP of 15–20 m/h``."""
    c, name = constraint, _name(constraint.metric)
    if c.equals is not None:
        known = FLAG_WORDS.get((c.metric, c.equals))
        return known or f"have {name} {'true' if c.equals else 'false'}"
    if c.one_of is not None:
        if c.metric == "regime":
            return f"are in the {and_list(c.one_of, 'or')} regime"
        return f"have {name} {and_list(c.one_of, 'or')}"
    if c.none_of is not None:
        if c.metric == "regime":
            return f"are not in the {and_list(c.none_of, 'or')} regime"
        return f"have {name} other than {and_list(c.none_of, 'or')}"
    article = "an" if name[:1].lower() in "aeiou" else "a"
    if c.min is not None and c.max is not None:
        bounds = f"{format_number(c.min)}–{short_value(c.metric, c.max)}"
        return f"have {article} {name} of {bounds}"
    if c.min is not None:
        return f"have {article} {name} of at least {short_value(c.metric, c.min)}"
    if c.max is not None:
        return f"have {article} {name} of at most {short_value(c.metric, c.max)}"
    return f"have {article} {name}"


def conditions_words(constraints: tuple[Constraint, ...]) -> str:
    """``finished runs that are valid (…), do not stall and …`` (each condition once)."""
    clauses = list(dict.fromkeys(constraint_words(c) for c in constraints))
    return f"finished runs that {and_list(clauses)}" if clauses else "finished runs"


def objective_words(objective: Objective, n_runs: int | None = None) -> str:
    """``the highest mean ROP among the [107] finished runs that are valid (…), do not stall
    and are not in the stick-slip regime`` (``n_runs``: how many such runs there are)."""
    extreme = "highest" if objective.sense == "maximize" else "lowest"
    clauses = list(dict.fromkeys(constraint_words(c) for c in objective.constraints))
    among = "the finished runs"
    if n_runs is not None:
        among = f"the {n_runs} finished runs" if n_runs != 1 else "the finished runs (one)"
    tie = ""
    if objective.tie_break:
        tie = (
            f" (of those within {format_number(TIE_PERCENT)} % of it, the smallest "
            f"{_name(objective.tie_break)})"
        )
    return f"the {extreme} {_name(objective.metric)}{tie} among {among} that {and_list(clauses)}"
