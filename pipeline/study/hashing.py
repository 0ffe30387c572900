"""A run's identity: the hash of its canonical parameter JSON and the model version."""

from __future__ import annotations

import hashlib
import json

from pipeline.model.parameters import MODEL_VERSION, PARAMETERS, ModelParams

#: Hex characters kept of the sha256 digest (64 bits: no collision in any realistic study).
RUN_ID_LENGTH = 16


def _canonical_value(name: str, value: float | int | str) -> float | int | str:
    kind = PARAMETERS[name].type
    if kind is float:
        # float() folds ints and numpy scalars into one spelling; + 0.0 turns -0.0 into 0.0,
        # so parameters that compare equal always hash equal.
        return float(value) + 0.0
    if kind is int:
        return int(value)
    return str(value)


def canonical_json(params: ModelParams) -> str:
    """Every parameter of ``params`` and ``model_version`` as compact JSON with sorted keys.

    Floats are written by ``repr`` (what :mod:`json` does), which round-trips exactly.
    """
    record: dict[str, float | int | str] = {
        name: _canonical_value(name, value) for name, value in params.flat().items()
    }
    record["model_version"] = MODEL_VERSION
    return json.dumps(record, sort_keys=True, separators=(",", ":"), allow_nan=False)


def run_id_for(params: ModelParams) -> str:
    """The run id of ``params``: the first 16 hex characters of the sha256 of its canonical JSON."""
    return hashlib.sha256(canonical_json(params).encode("utf-8")).hexdigest()[:RUN_ID_LENGTH]
