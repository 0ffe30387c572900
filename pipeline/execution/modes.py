"""Natural frequencies of one configuration: the FEM model beside the continuous bar."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from pipeline.model.modal import ModalFrequencies, exact_frequencies, fem_frequencies
from pipeline.model.parameters import ModelParams, build_params


@dataclass(frozen=True)
class ModalComparison:
    """The first modes of both fields, finite-element and exact, for ``params``."""

    params: ModelParams
    fem: ModalFrequencies
    exact: ModalFrequencies


def compare_modes(overrides: Mapping[str, object], count: int) -> ModalComparison:
    """First ``count`` axial and torsional frequencies of the reference point with ``overrides``."""
    params = build_params(overrides)
    return ModalComparison(params, fem_frequencies(params, count), exact_frequencies(params, count))
