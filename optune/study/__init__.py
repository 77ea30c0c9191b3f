"""Design studies: sweeps of config fields, a tune per point, resumable CSV, figures."""

from .run import (
    Axis,
    Point,
    StudyInterrupted,
    StudyProgress,
    StudyResult,
    StudySpec,
    parse_study,
    plan_points,
    read_study_csv,
    run_study,
    study_markdown,
)

__all__ = ["Axis", "Point", "StudyInterrupted", "StudyProgress", "StudyResult", "StudySpec",
           "parse_study", "plan_points", "read_study_csv", "run_study", "study_markdown"]
