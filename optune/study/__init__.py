"""Design studies: sweeps of config fields, a tune per point, a resumable CSV, figures.

One concept per module, each importing only the ones above it in this list::

    schema    the ``study:`` block: Axis, StudySpec, parse_study, the sweepable fields
    plan      the points along the sweep: Point, plan_points, point configs and ids
    rows      what one row holds: columns, statuses, the point's cells, gains read back
    store     the resumable study.csv: cells, lines, read_study_csv, CsvWriter, resuming
    solve     one warm-started chunk of points: run_chunk, SolveOptions, worker_cache
    execute   the executors: in-process, forked processes, Dask
    progress  StudyProgress events and the ProgressBar
    result    StudyResult and StudyInterrupted
    markdown  study.md
    plot      the figures (drawn from the rows)
    run       run_study: plan, resume, execute, collect, summarise

The command line (``optune study``) is :func:`optune.cli.study_main`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import attach

if TYPE_CHECKING:   # the re-exports, imported on first use (optune.lazy)
    from .markdown import study_markdown
    from .plan import Point, baseline_names, plan_points, point_config
    from .plot import (
        baseline_ratio_figure,
        gains_figure,
        pareto_ms_figure,
        pareto_overshoot_figure,
        write_figures,
    )
    from .progress import ProgressBar, StudyProgress
    from .result import StudyInterrupted, StudyResult
    from .rows import STATUSES, columns
    from .run import run_study
    from .schema import DELAY_RATIO, STUDY_KEYS, SWEEPABLE_FIELDS, Axis, StudySpec, parse_study
    from .solve import SolveOptions, run_chunk, worker_cache
    from .store import CsvState, read_study_csv

__getattr__, __dir__, _exports = attach(__name__, __file__)

__all__ = [
    "DELAY_RATIO",
    "STATUSES",
    "STUDY_KEYS",
    "SWEEPABLE_FIELDS",
    "Axis",
    "CsvState",
    "Point",
    "ProgressBar",
    "SolveOptions",
    "StudyInterrupted",
    "StudyProgress",
    "StudyResult",
    "StudySpec",
    "baseline_names",
    "baseline_ratio_figure",
    "columns",
    "gains_figure",
    "pareto_ms_figure",
    "pareto_overshoot_figure",
    "parse_study",
    "plan_points",
    "point_config",
    "read_study_csv",
    "run_chunk",
    "run_study",
    "study_markdown",
    "worker_cache",
    "write_figures",
]
