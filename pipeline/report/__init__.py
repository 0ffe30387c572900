"""Report room: figures, HTML and PDF of a study's stored results."""

from pipeline.report.build import ReportOutput, build_report, resolve_study_dir
from pipeline.report.data.results import StudyData, load_study_data, reference_point

__all__ = [
    "ReportOutput",
    "StudyData",
    "build_report",
    "load_study_data",
    "reference_point",
    "resolve_study_dir",
]
