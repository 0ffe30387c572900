"""Study definitions: strict YAML → validated, expanded runs with stable ids."""

from pipeline.study.expand import AXIS_FORMS, SAMPLERS
from pipeline.study.hashing import canonical_json, run_id_for
from pipeline.study.spec import (
    DEFAULT_MAX_RUNS,
    available_studies,
    load_study,
    parse_study,
    study_path,
)
from pipeline.study.types import MapSpec, RunSpec, StudySpec

__all__ = [
    "AXIS_FORMS",
    "DEFAULT_MAX_RUNS",
    "SAMPLERS",
    "MapSpec",
    "RunSpec",
    "StudySpec",
    "available_studies",
    "canonical_json",
    "load_study",
    "parse_study",
    "run_id_for",
    "study_path",
]
