"""A run's identity: the hash of its canonical parameter JSON and the model version."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Mapping
from typing import Any

from pipeline.model.parameters import MODEL_VERSION, PARAMETERS, ModelParams, sections_data

#: Hex characters kept of the sha256 digest (64 bits: no collision in any realistic study).
RUN_ID_LENGTH = 16


def _canonical_value(name: str, value: Any) -> Any:
    kind = PARAMETERS[name].type
    if kind is tuple:  # string.sections: each section's fields in SI, in order
        return sections_data(value)
    if kind is float:
        # float() folds ints and numpy scalars into one spelling; + 0.0 turns -0.0 into 0.0,
        # so parameters that compare equal always hash equal.
        return float(value) + 0.0
    if kind is bool:
        return bool(value)
    if kind is int:
        return int(value)
    return str(value)


def _left_out(name: str, value: object) -> bool:
    """True for a parameter added later that sits at its default (see ``parameters.ADDED``)."""
    spec = PARAMETERS[name]
    return spec.added and value == spec.default


def _record(params: ModelParams) -> dict[str, Any]:
    record: dict[str, Any] = {
        name: _canonical_value(name, value)
        for name, value in params.flat().items()
        if not _left_out(name, value)
    }
    record["model_version"] = MODEL_VERSION
    return record


def canonical_json(params: ModelParams) -> str:
    """Every parameter of ``params`` and ``model_version`` as compact JSON with sorted keys.

    Floats are written by ``repr`` (what :mod:`json` does), which round-trips exactly.
    """
    return json.dumps(_record(params), sort_keys=True, separators=(",", ":"), allow_nan=False)


def _id_of(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:RUN_ID_LENGTH]


def run_id_for(params: ModelParams, place: Mapping[str, object] | None = None) -> str:
    """The run id of ``params``: the first 16 hex characters of the sha256 of its canonical JSON.

    ``place``: where the run stands in a chain whose runs carry their state on (a
    sequential sweep: its values, direction, start and step), hashed after the
    parameters, since the same parameters are visited going up and going down. The one
    run-id function of the package; :class:`RunIds` gives the same ids faster.
    """
    text = canonical_json(params)
    if place is not None:
        text += "|sweep|" + json.dumps(place, sort_keys=True, separators=(",", ":"))
    return _id_of(text)


def _fragment(key: str, value: Any) -> str:
    """``"key":value`` as :func:`canonical_json` writes one entry."""
    return (
        json.dumps(key)
        + ":"
        + json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)
    )


class RunIds:
    """The run ids of parameter sets that each differ from one ``base`` in a few names.

    The same ids as :func:`run_id_for`, from the base's canonical JSON entries encoded
    once, only the changed names written again: a grid of 20 000 runs over two axes
    spells each of its ~60 parameters once, not once per run.
    """

    def __init__(self, base: ModelParams) -> None:
        record = _record(base)
        #: Entries in the sorted order of the JSON; replacing a value keeps its place.
        self._entries = {key: _fragment(key, record[key]) for key in sorted(record)}

    def run_id(self, params: ModelParams, changed: Iterable[str]) -> str:
        """The run id of ``params``, equal to the base but perhaps in the names ``changed``."""
        entries = dict(self._entries)
        reorder = False
        for name in changed:
            spec = PARAMETERS[name]
            value = getattr(getattr(params, spec.group), spec.field)
            if _left_out(name, value):
                entries.pop(name, None)
                continue
            reorder = reorder or name not in entries
            entries[name] = _fragment(name, _canonical_value(name, value))
        fragments = (entries[key] for key in sorted(entries)) if reorder else entries.values()
        return _id_of("{" + ",".join(fragments) + "}")
