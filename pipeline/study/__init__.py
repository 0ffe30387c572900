"""Study definitions: strict YAML → validated, expanded runs with stable ids."""

from pipeline.study.expand import AXIS_FORMS, SAMPLERS
from pipeline.study.hashing import canonical_json, run_id_for
from pipeline.study.kinds import KINDS
from pipeline.study.spec import (
    DEFAULT_MAX_RUNS,
    StudyFile,
    available_studies,
    expand_study,
    load_study,
    parse_study,
    read_study_file,
    study_path,
)
from pipeline.study.types import MapSpec, RunSpec, StudySpec

__all__ = [
    "AXIS_FORMS",
    "DEFAULT_MAX_RUNS",
    "KINDS",
    "SAMPLERS",
    "MapSpec",
    "RunSpec",
    "StudyFile",
    "StudySpec",
    "available_studies",
    "canonical_json",
    "expand_study",
    "load_study",
    "parse_study",
    "read_study_file",
    "run_id_for",
    "study_path",
]
