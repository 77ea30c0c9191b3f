"""Design studies: sweep config fields over a grid and tune every point.

A study is a tuning config (as for ``optune tune``) plus a ``study:`` block::

    study:
      sweep:                        # axes, combined as a product (mode: product) or zipped
        - {field: plant.delay_ratio, logspace: {start: 0.05, stop: 10, num: 20}}
        - {field: constraints.max_overshoot_pct, values: [0, 5]}
      mode: product                 # product | zip
      workers: null                 # null = all cores (os.cpu_count()), 1 = in-process
      executor: processes           # processes | dask
      scheduler: null               # dask scheduler address (required for dask)
      baselines: true               # evaluate the config's baselines at every point
      polish: true                  # tune()'s exact-delay polish (false: faster, Padé optimum)
      chunk_size: null              # points per warm-started chain; null = pending / workers

Any config field is sweepable by its dotted YAML path (the point's config is the base
config with :func:`optune.config.apply_overrides` applied, validated by
:func:`optune.config.parse_config`, so a bad value names the field). The virtual field
``plant.delay_ratio`` sets ``plant.delay = ratio * plant.time_constant`` (θ/τ).
``linspace``/``logspace`` take ``{start, stop, num}``; for ``logspace`` start and stop
are the values themselves (geometric spacing), not exponents.

Execution
---------
* Points are ordered along the sweep (a product is walked as a "snake", so consecutive
  points differ in one axis by one grid step) and cut into contiguous chunks. A chunk
  is solved in order: each point is warm-started from the previous point's verified
  gains (``tune(..., warm_starts=[("neighbour", pid)], baseline_starts=False)``) and
  falls back to the full multi-start when that result is not verified or fails.
  On a resumed study a chunk starts from the verified gains of the finished point
  just before it, if any.
* Each worker process keeps its own :class:`~optune.optimize.SolverCache` (one built
  NLP per structure/order/criterion/constraint set, reused with new parameters).
  ``executor: processes`` forks worker processes (``fork`` on Linux); ``workers: 1``
  runs in-process. ``executor: dask`` submits chunks to an existing Dask
  ``distributed`` scheduler (``pip install 'optune[dask]'``); rows stream back through
  a ``distributed.Queue``.
* ``study.csv`` is the resumable artefact: one complete line per finished point,
  appended by the parent process with a single ``write`` + ``fsync``. On restart it
  is read back (a partial last line, from a kill mid-write, is dropped; so are
  malformed lines), points are matched by ``point_id`` (a hash of the point's
  effective configuration) and skipped. ``error`` rows are retried; ``verified``,
  ``unverified`` and ``infeasible`` rows are results and are kept. A CSV from a
  different study (other columns, or ids that are not points of this study) is
  refused. When every point is done the CSV is rewritten sorted by ``index``
  (atomically).
* Statuses: ``verified``, ``unverified``, ``infeasible`` (the
  :class:`~optune.errors.InfeasibleSpecError` message in ``message``) and
  ``error: <type>: <message>``. No point is ever dropped.

Outputs (``out_dir``): ``study.csv``, ``study.md``, ``gains_vs_<field>.png`` per axis,
``pareto_ms.png`` (objective vs M_s; when M_s is swept or the plant is fixed),
``pareto_overshoot.png`` (when ``max_overshoot_pct`` is swept), ``baseline_ratio.png``
(each baseline's exact objective over the optimum's, against θ/τ; when the plant's
delay, time constant or ``delay_ratio`` is swept and baselines are evaluated). The
figures are drawn by :mod:`optune.study_plot`.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import numbers
import os
import signal
import socket
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from ..errors import ConfigError, InfeasibleSpecError
from ..io.config import (
    TuneConfig,
    apply_overrides,
    check_keys,  # the same unknown-key message as config errors
    one_line,
    parse_config,
)
from ..io.publish import OutputDir, atomic_write
from ..model.controller import PID
from ..rules.classic import applicable
from ..spec import BASELINE_NAMES, show_value
from ..threads import limit_threads

__all__ = [
    "SWEEPABLE_FIELDS",
    "STUDY_KEYS",
    "Axis",
    "StudySpec",
    "Point",
    "StudyProgress",
    "StudyResult",
    "StudyInterrupted",
    "ProgressBar",
    "parse_study",
    "plan_points",
    "run_chunk",
    "run_study",
    "read_study_csv",
    "study_markdown",
]

#: Figure functions that moved to :mod:`optune.study_plot`; still importable from here.
_MOVED_TO_STUDY_PLOT = ("gains_figure", "pareto_ms_figure", "pareto_overshoot_figure",
                        "baseline_ratio_figure", "write_figures")


def __getattr__(name: str) -> Any:
    """Backwards compatibility: ``optune.study.gains_figure`` etc. and ``study_main``
    (PEP 562, lazy so that importing this module imports neither
    :mod:`optune.study_plot` nor :mod:`optune.cli`)."""
    if name in _MOVED_TO_STUDY_PLOT:
        from . import plot as study_plot

        return getattr(study_plot, name)
    if name == "study_main":
        from ..cli import study_main

        return study_main
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

# ============================================================================ schema
#: Keys of the ``study:`` block.
STUDY_KEYS: tuple[str, ...] = ("sweep", "mode", "workers", "executor", "scheduler", "baselines",
                               "polish", "chunk_size")
_AXIS_KEYS = ("field", "values", "linspace", "logspace")
_GRID_KEYS = ("start", "stop", "num")
_MODES = ("product", "zip")
_EXECUTORS = ("processes", "dask")
#: Config fields a sweep axis may name (YAML key paths), plus the virtual θ/τ.
SWEEPABLE_FIELDS: tuple[str, ...] = (
    "plant.gain", "plant.time_constant", "plant.delay", "plant.delay_ratio",
    "controller.type", "controller.derivative_filter", "controller.derivative_filter.n",
    "controller.setpoint_weights.b", "controller.setpoint_weights.c",
    "objective.criterion", "objective.scenario", "objective.horizon",
    "objective.weights.setpoint", "objective.weights.disturbance",
    "constraints.max_overshoot_pct", "constraints.max_sensitivity", "constraints.max_control",
    "constraints.max_settling_time", "constraints.max_rise_time",
    "model.pade_order",
)
DELAY_RATIO = "plant.delay_ratio"
MAX_POINTS = 100_000
#: How long to wait for a Dask scheduler.
DASK_CONNECT_TIMEOUT = "20s"
_PLANT_FIELDS = ("plant.delay", "plant.delay_ratio", "plant.time_constant")


def _real(value: Any, path: str, rule: str = "") -> float:
    try:   # an int beyond the float range (400 digits) overflows float()
        x = float(value) if isinstance(value, numbers.Real) else math.nan
    except OverflowError:
        x = math.nan
    if isinstance(value, bool) or not math.isfinite(x):
        raise ConfigError(f"{path}: must be a finite number{' ' + rule if rule else ''}, "
                          f"got {show_value(value)}")
    if rule == "> 0" and not x > 0:
        raise ConfigError(f"{path}: must be > 0, got {show_value(value)}")
    return x


def _is_scalar(v: Any) -> bool:
    return v is None or isinstance(v, (str, bool)) or (
        isinstance(v, numbers.Real) and math.isfinite(float(v)))


def _norm(v: Any) -> Any:
    """A swept value in plain Python types (numpy scalars -> int/float)."""
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return v
    if isinstance(v, numbers.Integral):
        return int(v)
    return float(v)


@dataclass(frozen=True)
class Axis:
    """One sweep axis: a config field and its values.

    Attributes
    ----------
    field : str
        Dotted config path (or ``plant.delay_ratio``).
    values : tuple
        The grid, in order.
    grid : {"values", "linspace", "logspace"}
        How it was given (``logspace`` axes are drawn on a log scale).
    """

    field: str
    values: tuple[Any, ...]
    grid: str = "values"

    @property
    def numeric(self) -> bool:
        return all(isinstance(v, numbers.Real) and not isinstance(v, bool) for v in self.values)

    @property
    def log(self) -> bool:
        if self.grid == "logspace":
            return True
        if self.grid == "values" and self.numeric and len(self.values) > 2:
            lo, hi = min(self.values), max(self.values)
            return lo > 0 and hi / lo >= 100
        return False

    def describe(self) -> str:
        if self.grid in ("linspace", "logspace") and len(self.values) > 1:
            return (f"{self.field}: {self.grid} {self.values[0]:g} … {self.values[-1]:g}, "
                    f"{len(self.values)} points")
        return f"{self.field}: {', '.join(show_value(v) for v in self.values)}"


@dataclass(frozen=True)
class StudySpec:
    """The validated ``study:`` block (see the module docstring)."""

    axes: tuple[Axis, ...]
    mode: str = "product"
    workers: int | None = None
    executor: str = "processes"
    scheduler: str | None = None
    baselines: bool = True
    polish: bool = True
    chunk_size: int | None = None

    @property
    def fields(self) -> tuple[str, ...]:
        return tuple(a.field for a in self.axes)

    @property
    def size(self) -> int:
        if self.mode == "zip":
            return len(self.axes[0].values)
        return math.prod(len(a.values) for a in self.axes)  # exact (np.prod wraps at 2^63)


def _grid(value: Any, path: str, kind: str) -> tuple[float, ...]:
    if not isinstance(value, Mapping):
        raise ConfigError(f"{path}: must be a mapping {{start, stop, num}}, got {show_value(value)}")
    check_keys(value, path, _GRID_KEYS)
    for key in _GRID_KEYS:
        if key not in value:
            raise ConfigError(f"{path}.{key}: required, got nothing")
    rule = "> 0" if kind == "logspace" else ""
    start = _real(value["start"], f"{path}.start", rule)
    stop = _real(value["stop"], f"{path}.stop", rule)
    num = value["num"]
    if isinstance(num, bool) or not isinstance(num, numbers.Integral) or not int(num) >= 1:
        raise ConfigError(f"{path}.num: must be an integer >= 1, got {show_value(num)}")
    num = int(num)
    if num > MAX_POINTS:
        raise ConfigError(f"{path}.num: must be at most {MAX_POINTS}, got {num}")
    if num > 1 and start == stop:
        raise ConfigError(f"{path}: start and stop must differ for num > 1, got {start:g} twice")
    if kind == "linspace":
        arr = np.linspace(start, stop, num)
    else:
        arr = np.geomspace(start, stop, num)
        if num > 1:
            arr[0], arr[-1] = start, stop
    return tuple(float(x) for x in arr)


def _parse_axis(item: Any, path: str) -> Axis:
    if not isinstance(item, Mapping):
        raise ConfigError(f"{path}: must be a mapping with field and one of values, linspace, "
                          f"logspace, got {show_value(item)}")
    check_keys(item, path, _AXIS_KEYS)
    if "field" not in item:
        raise ConfigError(f"{path}.field: required (a config field path such as "
                          f"plant.delay_ratio), got nothing")
    fld = item["field"]
    if not isinstance(fld, str) or fld.strip() not in SWEEPABLE_FIELDS:
        raise ConfigError(f"{path}.field: must be one of {', '.join(SWEEPABLE_FIELDS)}, "
                          f"got {show_value(fld)}")
    fld = fld.strip()
    given = [k for k in ("values", "linspace", "logspace") if k in item]
    if len(given) != 1:
        got = "none" if not given else " and ".join(given)
        raise ConfigError(f"{path}: needs exactly one of values, linspace, logspace, got {got}")
    kind = given[0]
    if kind == "values":
        vals = item["values"]
        if isinstance(vals, (str, Mapping)) or not isinstance(vals, Sequence) or not vals:
            raise ConfigError(f"{path}.values: must be a non-empty list, got {show_value(vals)}")
        out: list[Any] = []
        for j, v in enumerate(vals):
            if not _is_scalar(v):
                raise ConfigError(f"{path}.values[{j}]: must be a number, string, boolean or "
                                  f"null, got {show_value(v)}")
            v = _norm(v)
            if any(_same(v, w) for w in out):
                raise ConfigError(f"{path}.values[{j}]: must not repeat a value, got "
                                  f"{show_value(v)} again")
            out.append(v)
        if len(out) > MAX_POINTS:
            raise ConfigError(f"{path}.values: must have at most {MAX_POINTS} values, "
                              f"got {len(out)}")
        return Axis(fld, tuple(out), "values")
    return Axis(fld, _grid(item[kind], f"{path}.{kind}", kind), kind)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, bool) or isinstance(b, bool) or a is None or b is None:
        return a is b or (a == b and type(a) is type(b))
    if isinstance(a, numbers.Real) and isinstance(b, numbers.Real):
        return float(a) == float(b)
    return a == b


def parse_study(raw: Any) -> StudySpec:
    """Validate the raw ``study:`` mapping of a config.

    Raises
    ------
    ConfigError
        One line ``study.path: what is allowed, got X`` for the first problem.
    """
    if raw is None:
        raise ConfigError("study: required section is missing (needs sweep: a list of axes), "
                          "got nothing")
    if not isinstance(raw, Mapping):
        raise ConfigError(f"study: must be a mapping, got {show_value(raw)}")
    check_keys(raw, "study", STUDY_KEYS)
    sweep = raw.get("sweep")
    if isinstance(sweep, Mapping):
        sweep = [sweep]
    if isinstance(sweep, str) or not isinstance(sweep, Sequence) or not sweep:
        raise ConfigError(f"study.sweep: must be a non-empty list of axes "
                          f"({{field: ..., values|linspace|logspace: ...}}), got {show_value(sweep)}")
    axes: list[Axis] = []
    for i, item in enumerate(sweep):
        ax = _parse_axis(item, f"study.sweep[{i}]")
        for j, prev in enumerate(axes):
            if prev.field == ax.field:
                raise ConfigError(f"study.sweep[{i}].field: must not repeat a field, got "
                                  f"{ax.field!r} again (study.sweep[{j}])")
            if {prev.field, ax.field} == {"plant.delay", DELAY_RATIO}:
                raise ConfigError(f"study.sweep[{i}].field: plant.delay_ratio sets plant.delay, "
                                  f"which study.sweep[{j}] sweeps too, got {ax.field!r}")
        axes.append(ax)
    mode = raw.get("mode", "product")
    if not isinstance(mode, str) or mode.strip().lower() not in _MODES:
        raise ConfigError(f"study.mode: must be one of {', '.join(_MODES)}, got {show_value(mode)}")
    mode = mode.strip().lower()
    if mode == "zip":
        n0 = len(axes[0].values)
        for i, ax in enumerate(axes[1:], start=1):
            if len(ax.values) != n0:
                raise ConfigError(f"study.sweep[{i}]: mode zip needs every axis to have {n0} "
                                  f"values (as study.sweep[0]), got {len(ax.values)}")
    workers = raw.get("workers")
    if workers is not None and (isinstance(workers, bool) or
                                not isinstance(workers, numbers.Integral) or int(workers) < 1):
        raise ConfigError(f"study.workers: must be an integer >= 1 or null (all cores), "
                          f"got {show_value(workers)}")
    executor = raw.get("executor", "processes")
    if not isinstance(executor, str) or executor.strip().lower() not in _EXECUTORS:
        raise ConfigError(f"study.executor: must be one of {', '.join(_EXECUTORS)}, "
                          f"got {show_value(executor)}")
    executor = executor.strip().lower()
    scheduler = raw.get("scheduler")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
        raise ConfigError(f"study.scheduler: must be a scheduler address such as "
                          f"tcp://127.0.0.1:8786 or null, got {show_value(scheduler)}")
    if executor == "dask" and scheduler is None:
        raise ConfigError("study.scheduler: required with executor: dask (an address such as "
                          "tcp://127.0.0.1:8786), got nothing")
    flags = {}
    for key in ("baselines", "polish"):
        v = raw.get(key, True)
        if not isinstance(v, bool):
            raise ConfigError(f"study.{key}: must be true or false, got {show_value(v)}")
        flags[key] = v
    chunk = raw.get("chunk_size")
    if chunk is not None and (isinstance(chunk, bool) or not isinstance(chunk, numbers.Integral)
                              or int(chunk) < 1):
        raise ConfigError(f"study.chunk_size: must be an integer >= 1 or null (automatic), "
                          f"got {show_value(chunk)}")
    spec = StudySpec(axes=tuple(axes), mode=mode,
                     workers=None if workers is None else int(workers), executor=executor,
                     scheduler=None if scheduler is None else scheduler.strip(),
                     baselines=flags["baselines"], polish=flags["polish"],
                     chunk_size=None if chunk is None else int(chunk))
    if spec.size > MAX_POINTS:
        raise ConfigError(f"study.sweep: must give at most {MAX_POINTS} points, got "
                          f"{spec.size} ({mode} of "
                          f"{' x '.join(str(len(a.values)) for a in axes)})")
    return spec


# ============================================================================ points
@dataclass(frozen=True)
class Point:
    """One point of the study.

    Attributes
    ----------
    index : int
        Position along the sweep (the order the points are solved in).
    id : str
        Stable id: a hash of the point's effective configuration and the study options
        that change its row (baselines, polish).
    values : tuple of (field, value)
        The swept values, in axis order.
    raw : dict
        The point's raw config (base + overrides, without ``study``).
    """

    index: int
    id: str
    values: tuple[tuple[str, Any], ...]
    raw: dict[str, Any] = field(compare=False, repr=False)

    def value(self, fld: str) -> Any:
        return dict(self.values)[fld]

    def label(self) -> str:
        return _values_label(self.values)


def _values_label(values: Iterable[tuple[str, Any]]) -> str:
    """``field=value, ...`` of a point's swept values (for messages)."""
    return ", ".join(f"{f}={show_value(v)}" for f, v in values)


def _grid_order(spec: StudySpec) -> list[tuple[Any, ...]]:
    """Swept values per point along the sweep (zip: in order; product: snake walk)."""
    if spec.mode == "zip":
        return list(zip(*(a.values for a in spec.axes), strict=True))
    combos: list[tuple[Any, ...]] = [()]
    for ax in spec.axes:
        # boustrophedon: reverse this axis on every other pass of the outer axes, so two
        # consecutive points differ in one axis by one grid step (good warm starts)
        nxt: list[tuple[Any, ...]] = []
        for k, c in enumerate(combos):
            vals = ax.values if k % 2 == 0 else tuple(reversed(ax.values))
            nxt.extend(c + (v,) for v in vals)
        combos = nxt
    return combos


def _override_text(fld: str, value: Any) -> str:
    return f"{fld}={json.dumps(value)}"


def _base_raw(cfg: TuneConfig) -> dict[str, Any]:
    raw = dict(cfg.raw) if cfg.raw else cfg.to_dict()
    raw.pop("study", None)
    return json.loads(json.dumps(raw))  # plain, deep copy


def point_config(base: Mapping[str, Any], values: Iterable[tuple[str, Any]]) -> TuneConfig:
    """The validated config of one point (base raw config + swept values)."""
    return parse_config(_point_raw(base, values))


def _point_raw(base: Mapping[str, Any], values: Iterable[tuple[str, Any]]) -> dict[str, Any]:
    vals = list(values)
    items = [_override_text(f, v) for f, v in vals if f != DELAY_RATIO]
    if any(f == "controller.derivative_filter.n" for f, _ in vals):
        # the base may give the filter in seconds: sweeping N replaces it by {n: N}
        ctl = base.get("controller")
        if isinstance(ctl, Mapping) and not isinstance(ctl.get("derivative_filter"),
                                                       (Mapping, type(None))):
            base = json.loads(json.dumps(base))
            base["controller"]["derivative_filter"] = {}
    raw = apply_overrides(base, items)
    for f, v in vals:
        if f == DELAY_RATIO:
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not float(v) >= 0 \
                    or not math.isfinite(float(v)):
                raise ConfigError(f"plant.delay_ratio: must be a finite number >= 0 "
                                  f"(theta/tau), got {show_value(v)}")
            plant = raw.get("plant")
            tc = plant.get("time_constant") if isinstance(plant, dict) else None
            if isinstance(tc, numbers.Real) and not isinstance(tc, bool):
                raw = apply_overrides(raw, [_override_text("plant.delay",
                                                           float(v) * float(tc))])
    return raw


def _fingerprint(point_cfg: TuneConfig, study: StudySpec) -> str:
    d = point_cfg.to_dict()
    d.pop("name", None)
    d.pop("study", None)
    d["_study"] = {"baselines": study.baselines, "polish": study.polish}
    text = json.dumps(d, sort_keys=True, default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def _axis_path(study: StudySpec, i: int) -> str:
    ax = study.axes[i]
    return f"study.sweep[{i}].{ax.grid}"


def plan_points(cfg: TuneConfig, study: StudySpec | None = None) -> list[Point]:
    """Every point of the study, in sweep order, each with its validated config.

    Raises
    ------
    ConfigError
        ``study.sweep[i].values[j]: <field>: <problem>`` for a value the config refuses,
        ``study.sweep: point ...: <problem>`` for a combination, or for two points with
        the same effective configuration.
    """
    study = study or parse_study(cfg.study)
    base = _base_raw(cfg)
    # each value alone first, so the message can name the axis and the value
    for i, ax in enumerate(study.axes):
        for j, v in enumerate(ax.values):
            try:
                point_config(base, [(ax.field, v)])
            except ConfigError as exc:
                where = f"study.sweep[{i}].values[{j}]" if ax.grid == "values" else \
                    f"{_axis_path(study, i)} (value {v:g})"
                raise ConfigError(f"{where}: {one_line(exc)}") from None
    points: list[Point] = []
    seen: dict[str, Point] = {}
    for k, combo in enumerate(_grid_order(study)):
        values = tuple(zip(study.fields, combo, strict=True))
        label = _values_label(values)
        try:
            raw = _point_raw(base, values)
            pc = parse_config(raw)
        except ConfigError as exc:
            raise ConfigError(f"study.sweep: point {label}: {one_line(exc)}") from None
        pid = _fingerprint(pc, study)
        if pid in seen:
            raise ConfigError(f"study.sweep: points {seen[pid].label()} and {label} give the "
                              f"same configuration (a swept field has no effect), got both")
        pt = Point(index=k, id=pid, values=values, raw=raw)
        seen[pid] = pt
        points.append(pt)
    return points


def _baseline_names(points: Sequence[Point], study: StudySpec) -> tuple[str, ...]:
    if not study.baselines:
        return ()
    names: list[str] = []
    for pt in points:
        pc = parse_config(pt.raw)
        chosen = pc.baselines if pc.baselines is not None else BASELINE_NAMES
        for n in chosen:
            if n not in names and applicable(n, pc.controller.structure):
                names.append(n)
    return tuple(names)


# ============================================================================ rows
_METRIC_COLS = ("overshoot_pct", "rise_time", "settling_time", "iae", "ise", "itae", "itse",
                "max_u")
_DIST_COLS = ("peak", "iae", "ise", "itae", "itse", "max_u")
_BL_FIELDS = (("kp", "float"), ("ki", "float"), ("kd", "float"), ("objective", "float"),
              ("ms", "float"), ("overshoot_pct", "float"), ("feasible", "bool"),
              ("ratio", "float"))
STATUSES = ("verified", "unverified", "infeasible", "error")


def columns(fields: Sequence[str], baselines: Sequence[str]) -> list[tuple[str, str]]:
    """(name, type) of every CSV column of a study (type: str, int, float, bool, any)."""
    cols: list[tuple[str, str]] = [("point_id", "str"), ("index", "int")]
    cols += [(f, "any") for f in fields]
    cols += [("gain", "float"), ("time_constant", "float"), ("delay", "float"),
             ("delay_ratio", "float"), ("structure", "str"),
             ("status", "str"), ("verified", "bool"), ("solver_success", "bool"),
             ("warm_started", "bool"), ("start", "str"), ("pade_order", "int"),
             ("iterations", "int"), ("polished", "bool"), ("tune_calls", "int"),
             ("wall_time_s", "float"), ("worker", "str"),
             ("kp", "float"), ("ki", "float"), ("kd", "float"), ("tf", "float"),
             ("Kc", "float"), ("Ti", "float"), ("Td", "float"),
             ("objective_model", "float"), ("objective_exact", "float")]
    cols += [(c, "float") for c in _METRIC_COLS]
    cols += [(f"dist_{c}", "float") for c in _DIST_COLS]
    cols += [(c, "float") for c in ("ms", "mt", "gain_margin", "phase_margin", "delay_margin")]
    for b in baselines:
        cols += [(f"{b}.{f}", t) for f, t in _BL_FIELDS]
    cols.append(("message", "str"))
    return cols


@dataclass(frozen=True)
class _Options:
    """What a worker needs besides the points (picklable, small)."""

    polish: bool
    baselines: bool
    baseline_names: tuple[str, ...]


def _f(x: Any) -> float | None:
    if x is None:
        return None
    try:
        return float(x)
    except (TypeError, ValueError):
        return None


def _num(x: Any) -> float:
    v = _f(x)
    return math.nan if v is None else v


def _base_row(pt: Point, pc: TuneConfig | None) -> dict[str, Any]:
    row: dict[str, Any] = {"point_id": pt.id, "index": pt.index}
    row.update({f: _norm(v) for f, v in pt.values})
    if pc is not None:
        p = pc.plant
        row.update(gain=p.k, time_constant=p.tau, delay=p.theta, delay_ratio=p.theta / p.tau,
                   structure=pc.controller.structure.value)
    return row


def _result_row(row: dict[str, Any], res: Any, opts: _Options) -> None:
    pid = res.pid
    ver = res.verification
    row.update(status="verified" if res.verified else "unverified", verified=bool(res.verified),
               solver_success=bool(res.success), start=str(res.warm_start),
               pade_order=int(res.pade_order), iterations=int(res.iterations),
               polished=bool(res.polished), kp=pid.kp, ki=pid.ki, kd=pid.kd, tf=pid.tf,
               objective_model=_f(res.objective_model), objective_exact=_f(res.objective_exact))
    try:
        row["Kc"], row["Ti"], row["Td"] = pid.ideal()
    except Exception:  # kp = 0: no ideal form
        pass
    md = ver.metrics_disturbance
    ms_ = ver.metrics if ver.metrics is not md else None
    if ms_ is not None:
        for c in _METRIC_COLS:
            row[c] = _f(getattr(ms_, c, None))
    if md is not None:
        for c in _DIST_COLS:
            row[f"dist_{c}"] = _f(getattr(md, c, None))
    fm = ver.frequency
    for c in ("ms", "mt", "gain_margin", "phase_margin", "delay_margin"):
        row[c] = _f(getattr(fm, c, None))
    if opts.baselines:
        j_opt = row["objective_exact"]
        for b in res.baselines:
            if b.name not in opts.baseline_names:
                continue
            bv = b.verification
            jb = _f(bv.objective)
            bm = bv.metrics if bv.metrics is not bv.metrics_disturbance else None
            row.update({f"{b.name}.kp": b.pid.kp, f"{b.name}.ki": b.pid.ki,
                        f"{b.name}.kd": b.pid.kd, f"{b.name}.objective": jb,
                        f"{b.name}.ms": _f(bv.frequency.ms),
                        f"{b.name}.overshoot_pct": None if bm is None else
                        _f(bm.overshoot_pct),
                        f"{b.name}.feasible": bool(bv.feasible)})
            if jb is not None and j_opt is not None and j_opt > 0 and math.isfinite(j_opt):
                row[f"{b.name}.ratio"] = jb / j_opt
    msg = list(ver.violations) if not res.verified else []
    msg += [n for n in res.notes if not n.startswith("UNVERIFIED")]
    row["message"] = "; ".join(msg)


_WORKER_CACHE: Any = None


def _worker_cache() -> Any:
    """This process's SolverCache (one per process; CasADi objects are not shared)."""
    global _WORKER_CACHE
    if _WORKER_CACHE is None:
        from ..tuning import SolverCache

        _WORKER_CACHE = SolverCache()
    return _WORKER_CACHE


def _solve_point(pt: Point, opts: _Options, prev: PID | None) -> tuple[dict[str, Any], PID | None]:
    """Tune one point (warm-started from ``prev`` if given); never raises except
    KeyboardInterrupt/SystemExit. Returns the row and the gains to warm-start the next
    point from."""
    from ..tuning import tune

    t0 = time.perf_counter()
    row = _base_row(pt, None)
    row.update(tune_calls=0, warm_started=False, worker=f"{socket.gethostname()}:{os.getpid()}")
    try:
        pc = parse_config(pt.raw)
        row.update(_base_row(pt, pc))
        spec = pc.spec(polish=opts.polish)
        cache = _worker_cache()
        res = None
        if prev is not None:
            wspec = spec if opts.baselines else replace(spec, baselines=())
            row["tune_calls"] += 1
            try:
                r = tune(pc.plant, wspec, cache=cache, warm_starts=[("neighbour", prev)],
                         baseline_starts=False)
                if r.verified:
                    res = r
                    row["warm_started"] = True
            except Exception:  # noqa: BLE001 - the full multi-start decides
                res = None
        if res is None:
            row["tune_calls"] += 1
            res = tune(pc.plant, spec, cache=cache)
        _result_row(row, res, opts)
        nxt = res.pid if res.verified else prev
    except InfeasibleSpecError as exc:
        row.update(status="infeasible", verified=False, message=one_line(exc))
        nxt = prev
    except Exception as exc:  # noqa: BLE001 - a row with the error, never a lost point
        row.update(status=f"error: {type(exc).__name__}: {one_line(exc)}"[:500], verified=False,
                   message=one_line(traceback.format_exc(limit=3))[-800:])
        nxt = prev
    row["wall_time_s"] = time.perf_counter() - t0
    return row, nxt


def _pid_of_row(row: Mapping[str, Any]) -> PID | None:
    try:
        if row.get("status") != "verified":
            return None
        kp, ki, kd, tf = (float(row[k]) for k in ("kp", "ki", "kd", "tf"))
        if not all(math.isfinite(x) for x in (kp, ki, kd, tf)):
            return None
        return PID(kp=kp, ki=ki, kd=kd, tf=tf)
    except (KeyError, TypeError, ValueError):
        return None


def run_chunk(points: Sequence[Point], options: _Options, seed: Mapping[str, float] | None = None,
              emit: Callable[[dict[str, Any]], None] | None = None,
              queue: str | None = None) -> list[dict[str, Any]]:
    """Solve a contiguous chunk of points in order, warm-starting each from the previous.

    A top-level, picklable function (the task of the process and Dask executors).

    Parameters
    ----------
    points : sequence of Point
    options : _Options
    seed : mapping, optional
        Gains (kp, ki, kd, tf) of a verified point just before the chunk.
    emit : callable, optional
        Called with each row as soon as it is done (in-process / forked workers).
    queue : str, optional
        Name of a ``distributed.Queue`` to stream rows to (Dask workers; best effort).

    Returns
    -------
    list of dict
        One row per point, in order.
    """
    prev = _pid_of_row({**seed, "status": "verified"}) if seed else None
    q = None
    if queue is not None:
        try:
            from distributed import Queue

            q = Queue(queue)
        except Exception:  # noqa: BLE001 - streaming is an optimisation
            q = None
    rows = []
    for pt in points:
        row, prev = _solve_point(pt, options, prev)
        rows.append(row)
        if emit is not None:
            emit(row)
        if q is not None:
            try:
                q.put(row)
            except Exception:  # noqa: BLE001
                q = None
    return rows


# ============================================================================ CSV store
def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        x = float(value)
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return repr(x)
    return one_line(value)


def _parse_cell(text: str, kind: str) -> Any:
    if text == "":
        return None
    if kind == "str":
        return text
    if kind == "int":
        return int(text)
    if kind == "float":
        return float(text)
    if kind == "bool":
        if text not in ("true", "false"):
            raise ValueError(f"not a boolean: {text!r}")
        return text == "true"
    # any: the swept values (restored from the plan when the id matches)
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(text, text)


def _csv_line(cells: Sequence[str]) -> bytes:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(cells)
    return buf.getvalue().encode("utf-8")


def _line(cols: Sequence[tuple[str, str]], row: Mapping[str, Any]) -> bytes:
    return _csv_line([_cell(row.get(c)) for c, _ in cols])


def _header(cols: Sequence[tuple[str, str]]) -> bytes:
    return _csv_line([c for c, _ in cols])


def _csv_bytes(cols: Sequence[tuple[str, str]], rows: Iterable[Mapping[str, Any]]) -> bytes:
    """A whole study CSV: the header and one line per row, in the given order."""
    return _header(cols) + b"".join(_line(cols, r) for r in rows)


@dataclass
class CsvState:
    """What :func:`read_study_csv` found."""

    header: list[str] | None
    rows: list[dict[str, Any]]
    dropped: int            # partial or malformed lines
    partial_last: bool


def read_study_csv(path: Path, cols: Sequence[tuple[str, str]] | None = None) -> CsvState:
    """Read a study CSV, dropping a partial last line and malformed lines.

    With ``cols`` the cells are converted to their types; otherwise they stay strings.
    """
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return CsvState(None, [], 0, False)
    partial = bool(data) and not data.endswith(b"\n")
    text = data.decode("utf-8", errors="replace")
    lines = text.split("\n")
    if partial:
        lines = lines[:-1]
    elif lines and lines[-1] == "":
        lines = lines[:-1]
    if not lines:
        return CsvState(None, [], int(partial), partial)
    header = next(csv.reader([lines[0]]))
    kinds = dict(cols) if cols is not None else {}
    rows: list[dict[str, Any]] = []
    dropped = int(partial)
    for ln in lines[1:]:
        try:
            cells = next(csv.reader([ln]))
        except (csv.Error, StopIteration):
            dropped += 1
            continue
        if len(cells) != len(header) or not cells[0]:
            dropped += 1
            continue
        try:
            row = {h: _parse_cell(c, kinds.get(h, "str")) for h, c in zip(header, cells,
                                                                          strict=True)}
        except ValueError:
            dropped += 1
            continue
        rows.append(row)
    return CsvState(header, rows, dropped, partial)


# one implementation for every output folder (locking, atomic writes): optune.outdir
_atomic_write = atomic_write


class _CsvWriter:
    """Appends complete lines to study.csv: one ``write`` + ``fsync`` per row."""

    def __init__(self, path: Path, cols: Sequence[tuple[str, str]]) -> None:
        self.path, self.cols = path, list(cols)
        self.fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        if os.fstat(self.fd).st_size == 0:
            self._write(_header(self.cols))

    def _write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            n = os.write(self.fd, view)
            view = view[n:]
        os.fsync(self.fd)

    def append(self, row: Mapping[str, Any]) -> None:
        self._write(_line(self.cols, row))

    def close(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1


def _roundtrip(cols: Sequence[tuple[str, str]], row: Mapping[str, Any]) -> dict[str, Any]:
    """The row as it will read back from the CSV (same types fresh or resumed)."""
    cells = next(csv.reader([_line(cols, row).decode("utf-8").rstrip("\n")]))
    return {c: _parse_cell(x, k) for (c, k), x in zip(cols, cells, strict=True)}


# ============================================================================ progress
@dataclass(frozen=True)
class StudyProgress:
    """A progress event (one at the start, then one per finished point).

    Attributes
    ----------
    done, total : int
        Finished points (resumed ones included) and all points.
    computed : int
        Points finished by this run.
    elapsed_s : float
    rate : float
        ``computed / elapsed_s`` (points per second; 0 at the start).
    eta_s : float or None
        Estimated seconds left (None until a point is done).
    row : dict or None
        The row just finished (None for the start event).
    """

    done: int
    total: int
    computed: int
    elapsed_s: float
    rate: float
    eta_s: float | None
    row: Mapping[str, Any] | None = None


def _duration(s: float | None) -> str:
    if s is None or not math.isfinite(s):
        return "--"
    s = int(round(s))
    if s >= 3600:
        return f"{s // 3600}h{s % 3600 // 60:02d}m"
    if s >= 60:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s}s"


class ProgressBar:
    """A plain-text progress bar on a stream (stderr): points done/total, rate, ETA.

    On a terminal it redraws one line with ``\\r``; otherwise it prints a line at most
    every ``interval`` seconds (and at the end).
    """

    def __init__(self, stream: TextIO | None = None, *, width: int = 28,
                 interval: float = 10.0) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.interval = interval
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last = -math.inf
        self._shown = False

    def __call__(self, ev: StudyProgress) -> None:
        frac = ev.done / ev.total if ev.total else 1.0
        fill = int(round(frac * self.width))
        bar = "#" * fill + "-" * (self.width - fill)
        resumed = ev.done - ev.computed
        text = (f"study [{bar}] {ev.done}/{ev.total} points  {ev.rate:.2f} pt/s  "
                f"ETA {_duration(ev.eta_s)}  elapsed {_duration(ev.elapsed_s)}"
                + (f"  ({resumed} resumed)" if resumed else ""))
        now = time.monotonic()
        final = ev.done >= ev.total
        if self.tty:
            self.stream.write("\r" + text + ("\n" if final else ""))
            self.stream.flush()
            self._shown = not final
        elif final or now - self._last >= self.interval or ev.row is None:
            self.stream.write(text + "\n")
            self.stream.flush()
            self._last = now

    def close(self) -> None:
        if self.tty and self._shown:
            self.stream.write("\n")
            self.stream.flush()
            self._shown = False


# ============================================================================ execution
class StudyInterrupted(KeyboardInterrupt):
    """Raised by :func:`run_study` after Ctrl-C / SIGTERM; the CSV is valid and resumable.

    Attributes
    ----------
    result : StudyResult
        What was finished (``interrupted`` is True).
    signum : int
        SIGINT or SIGTERM.
    """

    def __init__(self, result: StudyResult, signum: int = signal.SIGINT) -> None:
        super().__init__(f"study interrupted: {result.done}/{result.total} points done")
        self.result = result
        self.signum = signum


@dataclass
class StudyResult:
    """The outcome of :func:`run_study`.

    Attributes
    ----------
    out_dir, csv_path : Path
    md_path : Path or None
        None if the study was interrupted (no summary written).
    figures : list of Path
    rows : list of dict
        One per finished point, sorted by ``index`` (typed as read back from the CSV).
    points : list of Point
    total : int
    computed : int
        Points tuned by this run (the rest were resumed from the CSV).
    resumed : int
    tune_calls : int
        Calls of :func:`optune.optimize.tune` made by this run.
    dropped_lines : int
        Partial or malformed CSV lines dropped on resume.
    wall_time_s : float
    workers : int
    executor : str
    interrupted : bool
    """

    out_dir: Path
    csv_path: Path
    md_path: Path | None
    figures: list[Path]
    rows: list[dict[str, Any]]
    points: list[Point]
    total: int
    computed: int
    resumed: int
    tune_calls: int
    dropped_lines: int
    wall_time_s: float
    workers: int
    executor: str
    interrupted: bool = False

    @property
    def done(self) -> int:
        return len(self.rows)

    def counts(self) -> dict[str, int]:
        """Rows per status class (verified, unverified, infeasible, error)."""
        out = dict.fromkeys(STATUSES, 0)
        for r in self.rows:
            s = str(r.get("status") or "error")
            key = "error" if s.startswith("error") else s
            out[key] = out.get(key, 0) + 1
        return out

    @property
    def exit_code(self) -> int:
        """0 all points done (infeasible ones are results), 1 any error/unverified, 130
        interrupted."""
        if self.interrupted:
            return 130
        c = self.counts()
        return 1 if (c["error"] or c["unverified"] or self.done < self.total) else 0


def _chunks(points: Sequence[Point], n: int) -> list[list[Point]]:
    """Cut into ``n`` contiguous chunks of near-equal size."""
    n = max(1, min(n, len(points)))
    size, extra = divmod(len(points), n)
    out, k = [], 0
    for i in range(n):
        m = size + (1 if i < extra else 0)
        if m:
            out.append(list(points[k:k + m]))
        k += m
    return out


class _Collector:
    """Receives rows (parent process only): writes the CSV, keeps counts, reports progress."""

    def __init__(self, writer: _CsvWriter, cols: Sequence[tuple[str, str]],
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
            if pid in self.rows or pid not in self.plan:
                return  # a duplicate (Dask stream + result) or a stranger
            self.writer.append(row)
            self.rows[pid] = _roundtrip(self.cols, row)
            self.computed += 1
            self.tune_calls += int(row.get("tune_calls") or 0)
        if self.progress is not None:
            self.progress(self.event(self.rows[pid]))

    def missing(self, points: Iterable[Point]) -> list[Point]:
        return [p for p in points if p.id not in self.rows]

    def error_rows(self, points: Iterable[Point], status: str, message: str = "") -> None:
        for p in self.missing(points):
            row = _base_row(p, None)
            try:
                row.update(_base_row(p, parse_config(p.raw)))
            except ConfigError:
                pass
            row.update(status=status, verified=False, tune_calls=0, message=message)
            self.add(row)


def _run_inprocess(chunks: Sequence[tuple[list[Point], dict | None]], opts: _Options,
                   col: _Collector) -> None:
    for pts, seed in chunks:
        run_chunk(pts, opts, seed, emit=col.add)


# ---------------------------------------------------------------- forked processes
def _set_pdeathsig() -> None:
    """Linux: the worker gets SIGKILL when the parent dies (kill -9 of the study)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _worker_main(tasks: Any, results: Any, opts: _Options, parent: int) -> None:
    limit_threads()   # a worker process of the study's own (optune.threads)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _set_pdeathsig()
    if os.getppid() != parent:
        os._exit(0)
    wid = os.getpid()
    try:
        while True:
            task = tasks.get()
            if task is None:
                break
            cid, pts, seed = task
            results.put(("start", wid, cid))

            def emit(row: dict[str, Any]) -> None:
                results.put(("row", wid, row))
                if os.getppid() != parent:  # orphaned: stop
                    os._exit(0)

            run_chunk(pts, opts, seed, emit=emit)
            results.put(("done", wid, cid))
    except BaseException:  # noqa: BLE001 - report and die
        results.put(("fatal", wid, one_line(traceback.format_exc(limit=4))[-800:]))
        raise
    finally:
        results.put(("exit", wid, None))


def _start_method() -> str:
    import multiprocessing as mp

    return "fork" if sys.platform.startswith("linux") and \
        "fork" in mp.get_all_start_methods() else "spawn"


def _run_processes(chunks: Sequence[tuple[list[Point], dict | None]], opts: _Options,
                   col: _Collector, workers: int) -> None:
    import multiprocessing as mp
    import queue as queue_mod

    ctx = mp.get_context(_start_method())
    tasks, results = ctx.Queue(), ctx.Queue()
    for cid, (pts, seed) in enumerate(chunks):
        tasks.put((cid, pts, seed))
    for _ in range(workers):
        tasks.put(None)
    procs = [ctx.Process(target=_worker_main, args=(tasks, results, opts, os.getpid()),
                         daemon=True, name=f"optune-study-{i}") for i in range(workers)]
    for p in procs:
        p.start()
    current: dict[int, int] = {}      # worker pid -> chunk id
    exited: set[int] = set()
    try:
        while len(exited) < len(procs):
            try:
                kind, wid, data = results.get(timeout=0.5)
            except queue_mod.Empty:
                for p in procs:
                    if p.pid not in exited and not p.is_alive():
                        exited.add(p.pid)  # died without a word (SIGKILL, OOM)
                        _worker_died(p, current, chunks, col)
                continue
            if kind == "row":
                col.add(data)
            elif kind == "start":
                current[wid] = data
            elif kind == "done":
                current.pop(wid, None)
            elif kind == "fatal":
                cid = current.pop(wid, None)
                if cid is not None:
                    col.error_rows(chunks[cid][0], "error: WorkerFailed: worker process failed",
                                   data)
            elif kind == "exit":
                exited.add(wid)
        for p in procs:
            p.join(timeout=5)
    finally:
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            p.join(timeout=5)
            if p.is_alive():
                p.kill()
                p.join(timeout=5)
        for q in (tasks, results):
            q.cancel_join_thread()
            q.close()
    left = [pt for pts, _ in chunks for pt in pts]
    col.error_rows(left, "error: WorkerDied: no worker left to run this point")


def _worker_died(p: Any, current: dict[int, int], chunks: Sequence[tuple[list[Point], Any]],
                 col: _Collector) -> None:
    cid = current.pop(p.pid, None)
    if cid is not None:
        col.error_rows(chunks[cid][0], f"error: WorkerDied: worker process exited with code "
                                       f"{p.exitcode}")


# ---------------------------------------------------------------- dask
def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise ConfigError("study.executor: dask needs the optional dependency "
                          "dask[distributed] (pip install 'optune[dask]'), which is not "
                          "installed") from None
    return distributed


def _dask_slots(client: Any) -> int:
    try:
        return max(1, int(sum(client.nthreads().values())))
    except Exception:  # noqa: BLE001
        return 1


def _run_dask(points: Sequence[Point], seeds: Mapping[str, dict], opts: _Options,
              col: _Collector, address: str, chunk_size: int | None) -> int:
    distributed = _import_distributed()
    try:
        client = distributed.Client(address, timeout=DASK_CONNECT_TIMEOUT,
                                    set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ConfigError(f"study.scheduler: cannot connect to {address}: "
                          f"{one_line(exc)}") from None
    futures: dict[Any, list[Point]] = {}
    qname = f"optune-study-{os.getpid()}-{time.time_ns()}"
    try:
        slots = _dask_slots(client)
        n = slots if chunk_size is None else math.ceil(len(points) / chunk_size)
        chunks = _with_seeds(_chunks(points, n), seeds)
        try:
            q = distributed.Queue(qname, client=client)
        except Exception:  # noqa: BLE001 - streaming is best effort
            q = None
        for pts, seed in chunks:
            fut = client.submit(run_chunk, pts, opts, seed, None, qname if q else None,
                                pure=False, key=f"optune-study-chunk-{pts[0].id}-{qname}")
            futures[fut] = pts
        pending = set(futures)
        while pending:
            if q is not None:
                try:
                    for row in q.get(batch=True, timeout=1):
                        col.add(row)
                except Exception:  # noqa: BLE001
                    pass
            done = [f for f in pending if f.done()]
            for f in done:
                pending.discard(f)
                try:
                    for row in f.result():
                        col.add(row)
                except Exception as exc:  # noqa: BLE001 - KilledWorker, ...
                    col.error_rows(futures[f], f"error: {type(exc).__name__}: "
                                               f"{one_line(exc)}"[:500])
            if not done:
                time.sleep(0.2)
        return slots
    finally:
        try:
            client.cancel(list(futures), force=True)
        except Exception:  # noqa: BLE001
            pass
        client.close()


def _with_seeds(chunks: Sequence[list[Point]], seeds: Mapping[str, dict]
                ) -> list[tuple[list[Point], dict | None]]:
    return [(c, seeds.get(c[0].id)) for c in chunks]


# ---------------------------------------------------------------- run_study
class _SignalGuard:
    """Turn SIGTERM into StudyInterrupted-like KeyboardInterrupt while a study runs."""

    def __init__(self) -> None:
        self.signum = signal.SIGINT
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


def _prepare_csv(csv_path: Path, cols: Sequence[tuple[str, str]], plan: Mapping[str, Point]
                 ) -> tuple[dict[str, dict[str, Any]], int]:
    """Read and repair an existing CSV; returns (finished rows by id, dropped lines)."""
    state = read_study_csv(csv_path, cols)
    if state.header is None:
        if csv_path.exists() and csv_path.stat().st_size:
            _atomic_write(csv_path, _header(cols))
        return {}, state.dropped
    names = [c for c, _ in cols]
    if state.header != names:
        raise ConfigError(f"--out: {csv_path} holds a study with other columns (the config or "
                          f"the sweep changed); use another --out or delete it, got "
                          f"{len(state.header)} columns instead of {len(names)}")
    keep: dict[str, dict[str, Any]] = {}
    foreign = 0
    retry = 0
    for row in state.rows:
        pid = row.get("point_id")
        if pid not in plan:
            foreign += 1
            continue
        if str(row.get("status") or "").startswith("error") or not row.get("status"):
            retry += 1
            continue
        if pid in keep:
            state.dropped += 1
            continue
        pt = plan[pid]
        row["index"] = pt.index
        row.update({f: _norm(v) for f, v in pt.values})
        keep[pid] = row
    if foreign:
        raise ConfigError(f"--out: {csv_path} holds {foreign} rows that are not points of this "
                          f"study (the config or the sweep changed); use another --out or delete "
                          f"it, got {foreign} unknown point ids")
    if state.dropped or retry:
        _atomic_write(csv_path, _csv_bytes(cols, sorted(keep.values(),
                                                        key=lambda r: r["index"])))
    return keep, state.dropped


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
        (:class:`optune.outdir.OutputDir`): a second study, tune, compare or reproduce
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
    names = _baseline_names(points, study)
    cols = columns(study.fields, names)
    opts = _Options(polish=study.polish, baselines=study.baselines, baseline_names=names)
    out_dir = Path(out_dir)
    csv_path = out_dir / "study.csv"
    nworkers = workers if workers is not None else (study.workers or _default_workers())
    if not (isinstance(nworkers, int) and nworkers >= 1):
        raise ConfigError(f"workers: must be an integer >= 1, got {show_value(nworkers)}")
    # checked and locked (the lock every optune writer takes, see optune.outdir) before
    # any work, and held until the last file is written
    with OutputDir(out_dir) as dest:
        dest.make()
        done, dropped = _prepare_csv(csv_path, cols, plan)
        resumed = len(done)
        pending = [p for p in points if p.id not in done]
        writer = _CsvWriter(csv_path, cols)
        col = _Collector(writer, cols, plan, done, len(points), progress)
        # a chunk whose predecessor along the sweep is finished starts from its gains
        by_index = {p.index: p for p in points}
        seeds: dict[str, dict] = {}
        for p in pending:
            before = by_index.get(p.index - 1)
            if before is not None and before.id in done:
                r = done[before.id]
                if _pid_of_row(r) is not None:
                    seeds[p.id] = {k: r[k] for k in ("kp", "ki", "kd", "tf")}
        interrupted = False
        guard = _SignalGuard()
        used = 1
        if progress is not None:
            progress(col.event(None))
        try:
            with guard:
                if pending and study.executor == "dask":
                    used = _run_dask(pending, seeds, opts, col, str(study.scheduler),
                                     study.chunk_size)
                elif pending:
                    n = (nworkers if study.chunk_size is None
                         else math.ceil(len(pending) / study.chunk_size))
                    chunks = _with_seeds(_chunks(pending, n), seeds)
                    used = min(nworkers, len(chunks))
                    if used <= 1:
                        _run_inprocess(chunks, opts, col)
                    else:
                        _run_processes(chunks, opts, col, used)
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
            _atomic_write(csv_path, _csv_bytes(cols, rows))
        if outputs:
            from .plot import write_figures  # lazily: study_plot imports this module

            result.figures = write_figures(result, study, names)
            result.md_path = out_dir / "study.md"
            _atomic_write(result.md_path, study_markdown(result, cfg, study, names,
                                                         result.figures).encode("utf-8"))
        result.wall_time_s = time.perf_counter() - t0
        return result


# ============================================================================ markdown
def _fmt(x: Any, sig: int = 4) -> str:
    from ..io.report import format_number

    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, str):
        return x
    return format_number(x, sig=sig)


def _table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    from ..io.report import markdown_table

    return markdown_table(headers, rows)


def _describe_config(cfg: TuneConfig, study: StudySpec) -> list[str]:
    p = cfg.plant
    ctl = cfg.controller
    o = cfg.objective
    swept = set(study.fields)
    plant = (f"k = {p.k:g}" + ("" if "plant.gain" not in swept else " (swept)")
             + f", τ = {p.tau:g} s" + (" (swept)" if "plant.time_constant" in swept else "")
             + (", θ swept" if swept & {"plant.delay", DELAY_RATIO} else f", θ = {p.theta:g} s"))
    cons = [f"{k} = {v:g}" for k, v in cfg.constraints.to_dict().items() if v is not None]
    scen = o.scenario + (f" (weights {o.weight_setpoint:g}/{o.weight_disturbance:g})"
                         if o.scenario == "both" else "")
    return [
        f"- Plant: G(s) = k e^(-θs)/(τs + 1), {plant}",
        f"- Controller: {ctl.structure.value.upper()}"
        + (f", derivative filter {f'tf = {ctl.tf:g} s' if ctl.tf else f'N = {ctl.filter_n:g}'}"
           if ctl.structure.has_d else ""),
        f"- Objective: {o.criterion.upper()}, scenario {scen}, horizon "
        f"{'automatic' if o.horizon is None else f'{o.horizon:g} s'}",
        f"- Constraints (base): {', '.join(cons) if cons else 'none'}",
        f"- Padé order: {cfg.pade_order}; exact-delay polish: "
        f"{'on' if study.polish else 'off'}",
        "- Sweep (" + study.mode + "): " + "; ".join(a.describe() for a in study.axes)
        + f" → {study.size} points",
    ]


def study_markdown(result: StudyResult, cfg: TuneConfig, study: StudySpec,
                   baselines: Sequence[str], figures: Sequence[Path] = ()) -> str:
    """The study.md summary."""
    name = cfg.name or result.out_dir.name
    c = result.counts()
    rows = result.rows
    lines = [f"# Design study: {name}", ""]
    lines += _describe_config(cfg, study)
    warm = sum(1 for r in rows if r.get("warm_started"))
    lines += [
        "",
        f"**Points:** {result.done}/{result.total} done — {c['verified']} verified, "
        f"{c['unverified']} unverified, {c['infeasible']} infeasible, {c['error']} errors. "
        f"This run computed {result.computed} ({result.tune_calls} tune calls), resumed "
        f"{result.resumed}; {warm} of all points were warm-started from their neighbour.",
        "",
        "Every optimum was re-checked on the exact delay (independent simulator and exact "
        "frequency response e^(-jωθ)); objectives and metrics below are exact-delay values "
        "unless marked Padé.",
        "",
    ]
    if figures:
        lines += ["## Figures", ""]
        lines += [f"![{p.stem}]({p.name})" for p in figures]
        lines.append("")
    solved = [r for r in rows if r.get("status") == "verified"]
    if baselines and solved:
        lines += ["## Baselines against the optimum", "",
                  "Ratio = J(baseline) / J(optimum) on the exact delay. A baseline that "
                  "violates the constraints can score below 1.", ""]
        body = []
        for b in baselines:
            rs = [r for r in solved if math.isfinite(_num(r.get(f"{b}.ratio")))]
            if not rs:
                continue
            ratios = np.array([_num(r[f"{b}.ratio"]) for r in rs])
            worst = rs[int(np.argmax(ratios))]
            where = ", ".join(f"{f.split('.')[-1]}={_fmt(worst.get(f))}" for f in study.fields)
            feas = sum(bool(r.get(f"{b}.feasible")) for r in rs)
            body.append([b, _fmt(float(ratios.min())), _fmt(float(np.median(ratios))),
                         _fmt(float(ratios.max())), where, f"{feas}/{len(rs)}"])
        if body:
            lines.append(_table(["baseline", "min ratio", "median", "max ratio",
                                 "worst at", "meets constraints"], body))
    lines += ["## Points", ""]
    head = [f.split(".")[-1] for f in study.fields] + \
        ["kp", "ki", "kd", "J exact", "J Padé", "M_s", "overshoot %", "status", "warm"]
    body = []
    for r in rows:
        status = str(r.get("status"))
        body.append([_fmt(r.get(f)) for f in study.fields] +
                    [_fmt(r.get(k)) for k in ("kp", "ki", "kd", "objective_exact",
                                              "objective_model", "ms", "overshoot_pct")] +
                    [status if len(status) < 60 else status[:57] + "...",
                     "yes" if r.get("warm_started") else "no"])
    lines.append(_table(head, body))
    bad = [r for r in rows if r.get("status") != "verified"]
    if bad:
        lines += ["## Points not verified", ""]
        lines += [f"- {', '.join(f'{f}={_fmt(r.get(f))}' for f in study.fields)}: "
                  f"{r.get('status')} — {r.get('message') or ''}".rstrip(" —") for r in bad]
        lines.append("")
    lines += ["## Files", "", "- `study.csv`: one row per point (resumable; see the columns "
              "for gains, objectives, exact metrics, M_s, baselines and status)",
              "- `study.md`: this summary"]
    lines += [f"- `{p.name}`" for p in figures]
    return "\n".join(lines) + "\n"
