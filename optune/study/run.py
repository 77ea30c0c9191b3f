"""Running a design study: plan, resume, execute, collect, summarise.

:func:`run_study` runs (or resumes) the study of a config into an output folder:

1. the ``study:`` block is validated (:mod:`optune.study.schema`) and the points planned
   (:mod:`optune.study.plan`);
2. the folder is checked and locked (:class:`optune.io.publish.OutputDir`) and an
   existing ``study.csv`` read back (:mod:`optune.study.store`): finished points are
   skipped, ``error`` rows retried;
3. the pending points are cut into contiguous chunks and solved by an executor
   (:mod:`optune.study.execute`: in-process, forked processes or Dask), each chunk a
   warm-started chain (:mod:`optune.study.solve`); a chunk whose predecessor along the
   sweep is finished starts from its verified gains;
4. every finished row is appended to ``study.csv`` by the parent process as it arrives,
   and reported as a :class:`~optune.study.progress.StudyProgress` event;
5. when every point is done the CSV is rewritten sorted by ``index`` (atomically), and
   ``study.md`` (:mod:`optune.study.markdown`) and the figures (:mod:`optune.study.plot`)
   are written.

Ctrl-C or SIGTERM stops the workers and raises
:class:`~optune.study.result.StudyInterrupted`; the CSV stays valid and the same call
resumes it.

Outputs (``out_dir``): ``study.csv``, ``study.md``, ``gains_vs_<field>.png`` per axis,
``pareto_ms.png`` (objective vs M_s; when M_s is swept or the plant is fixed),
``pareto_overshoot.png`` (when ``max_overshoot_pct`` is swept), ``baseline_ratio.png``
(each baseline's exact objective over the optimum's, against θ/τ; when the plant's
delay, time constant or ``delay_ratio`` is swept and baselines are evaluated).
"""

from __future__ import annotations

import math
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from ..io import OutputDir, TuneConfig, parse_config
from ..io.publish import atomic_write
from ..validation import show_value
from .execute import run_dask, run_inprocess, run_processes, split_chunks, with_seeds
from .markdown import study_markdown
from .plan import Point, baseline_names, has_robust, plan_points
from .plot import write_figures
from .progress import StudyProgress
from .result import StudyInterrupted, StudyResult
from .rows import columns, pid_of_row, point_row
from .schema import parse_study
from .solve import SolveOptions
from .store import CsvWriter, csv_bytes, prepare_csv, roundtrip

__all__ = ["run_study"]


class _Collector:
    """Receives rows (parent process only): writes the CSV, keeps counts, reports progress."""

    def __init__(self, writer: CsvWriter, cols: Sequence[tuple[str, str]],
                 plan: Mapping[str, Point], done_rows: dict[str, dict[str, Any]],
                 total: int, progress: Callable[[StudyProgress], None] | None) -> None:
        self.writer, self.cols, self.plan = writer, cols, plan
        self.rows = done_rows
        self.total = total
        self.progress = progress
        self.computed = 0
        self.tune_calls = 0
        self.t0 = time.perf_counter()
        self.lock = threading.Lock()

    def event(self, row: Mapping[str, Any] | None) -> StudyProgress:
        el = time.perf_counter() - self.t0
        rate = self.computed / el if el > 0 else 0.0
        left = self.total - len(self.rows)
        eta = left / rate if rate > 0 else None
        return StudyProgress(done=len(self.rows), total=self.total, computed=self.computed,
                             elapsed_s=el, rate=rate, eta_s=eta, row=row)

    def add(self, row: Mapping[str, Any]) -> None:
        with self.lock:
            pid = row.get("point_id")
            if not isinstance(pid, str) or pid in self.rows or pid not in self.plan:
                return  # a duplicate (Dask stream + result) or a stranger
            self.writer.append(row)
            self.rows[pid] = roundtrip(self.cols, row)
            self.computed += 1
            self.tune_calls += int(row.get("tune_calls") or 0)
        if self.progress is not None:
            self.progress(self.event(self.rows[pid]))

    def missing(self, points: Iterable[Point]) -> list[Point]:
        return [p for p in points if p.id not in self.rows]

    def error_rows(self, points: Iterable[Point], status: str, message: str = "") -> None:
        for p in self.missing(points):
            row = point_row(p, None)
            try:
                row.update(point_row(p, parse_config(p.raw)))
            except ConfigError:
                pass
            row.update(status=status, verified=False, tune_calls=0, message=message)
            self.add(row)


class _SignalGuard:
    """Turn SIGTERM into StudyInterrupted-like KeyboardInterrupt while a study runs."""

    def __init__(self) -> None:
        self.signum: int = signal.SIGINT
        self.old: Any = None

    def __enter__(self) -> _SignalGuard:
        if threading.current_thread() is threading.main_thread():
            def handler(signum: int, frame: Any) -> None:
                self.signum = signum
                raise KeyboardInterrupt

            self.old = signal.signal(signal.SIGTERM, handler)
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.old is not None:
            signal.signal(signal.SIGTERM, self.old)


def _default_workers() -> int:
    return max(1, os.cpu_count() or 1)


def run_study(cfg: TuneConfig, out_dir: Path, *, workers: int | None = None,
              progress: Callable[[StudyProgress], None] | None = None,
              outputs: bool = True) -> StudyResult:
    """Run (or resume) the study of ``cfg`` into ``out_dir``.

    Parameters
    ----------
    cfg : TuneConfig
        A validated config with a ``study:`` block.
    out_dir : Path
        Created if needed (with its parent folders). ``study.csv`` there is resumed.
        It is locked for the whole run, with the lock every optune writer takes
        (:class:`optune.io.publish.OutputDir`): a second study, tune, compare or reproduce
        into it is refused.
    workers : int, optional
        Overrides ``study.workers`` (None there = ``os.cpu_count()``; 1 = in-process).
        Ignored by the Dask executor (it uses the cluster's threads).
    progress : callable, optional
        Called with a :class:`StudyProgress` at the start and after every point.
    outputs : bool
        Write study.md and the figures (default True).

    Returns
    -------
    StudyResult

    Raises
    ------
    ConfigError
        Bad ``study:`` block or point values, an ``out_dir`` that cannot be created or
        written or that another optune run holds, a CSV of another study in
        ``out_dir``, an unreachable Dask scheduler or missing dask.
    StudyInterrupted
        On Ctrl-C / SIGTERM, after stopping the workers (the CSV is valid).
    """
    t0 = time.perf_counter()
    study = parse_study(cfg.study)
    points = plan_points(cfg, study)
    plan = {p.id: p for p in points}
    names = baseline_names(points, study)
    robust = has_robust(points, study)
    cols = columns(study.fields, names, robust=robust)
    opts = SolveOptions(polish=study.polish, baselines=study.baselines, baseline_names=names,
                        robust=robust)
    out_dir = Path(out_dir)
    csv_path = out_dir / "study.csv"
    nworkers = workers if workers is not None else (study.workers or _default_workers())
    if not (isinstance(nworkers, int) and nworkers >= 1):
        raise ConfigError(f"workers: must be an integer >= 1, got {show_value(nworkers)}")
    # checked and locked (the lock every optune writer takes, see optune.io.publish) before
    # any work, and held until the last file is written
    with OutputDir(out_dir) as dest:
        dest.make()
        done, dropped = prepare_csv(csv_path, cols, plan)
        resumed = len(done)
        pending = [p for p in points if p.id not in done]
        writer = CsvWriter(csv_path, cols)
        col = _Collector(writer, cols, plan, done, len(points), progress)
        # a chunk whose predecessor along the sweep is finished starts from its gains
        by_index = {p.index: p for p in points}
        seeds: dict[str, dict] = {}
        for p in pending:
            before = by_index.get(p.index - 1)
            if before is not None and before.id in done:
                r = done[before.id]
                if pid_of_row(r) is not None:
                    seeds[p.id] = {k: r[k] for k in ("kp", "ki", "kd", "tf")}
        interrupted = False
        guard = _SignalGuard()
        used = 1
        if progress is not None:
            progress(col.event(None))
        try:
            with guard:
                if pending and study.executor == "dask":
                    used = run_dask(pending, seeds, opts, col, str(study.scheduler),
                                    study.chunk_size)
                elif pending:
                    n = (nworkers if study.chunk_size is None
                         else math.ceil(len(pending) / study.chunk_size))
                    chunks = with_seeds(split_chunks(pending, n), seeds)
                    used = min(nworkers, len(chunks))
                    if used <= 1:
                        run_inprocess(chunks, opts, col)
                    else:
                        run_processes(chunks, opts, col, used)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            writer.close()
        rows = sorted(col.rows.values(), key=lambda r: r["index"])
        result = StudyResult(out_dir=out_dir, csv_path=csv_path, md_path=None, figures=[],
                             rows=rows, points=points, total=len(points),
                             computed=col.computed, resumed=resumed,
                             tune_calls=col.tune_calls, dropped_lines=dropped,
                             wall_time_s=time.perf_counter() - t0, workers=used,
                             executor=study.executor if pending else "none",
                             interrupted=interrupted)
        if interrupted:
            raise StudyInterrupted(result, guard.signum)
        if len(rows) == len(points) and col.computed:
            atomic_write(csv_path, csv_bytes(cols, rows))
        if outputs:
            figures = write_figures(result, study, names)
            md_path = out_dir / "study.md"
            atomic_write(md_path, study_markdown(result, cfg, study, names,
                                                 figures).encode("utf-8"))
            result = replace(result, figures=figures, md_path=md_path)
        return replace(result, wall_time_s=time.perf_counter() - t0)

