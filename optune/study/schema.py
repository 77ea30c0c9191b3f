"""The ``study:`` block of a config: the sweep axes and the study options.

A study is a tuning config (as for ``optune tune``) plus a ``study:`` block::

    study:
      sweep:                        # axes, combined as a product (mode: product) or zipped
        - {field: plant.delay_ratio, logspace: {start: 0.05, stop: 10, num: 20}}
        - {field: constraints.max_overshoot_pct, values: [0, 5]}
      mode: product                 # product | zip (side by side; values may repeat)
      workers: null                 # null = all cores (os.cpu_count()), 1 = in-process
      executor: processes           # processes | dask
      scheduler: null               # dask scheduler address (required for dask)
      baselines: true               # evaluate the config's baselines at every point
      polish: true                  # tune()'s exact-delay polish (false: faster, Padé optimum)
      chunk_size: null              # points per warm-started chain; null = pending / workers

Any field of :data:`SWEEPABLE_FIELDS` is sweepable by its dotted YAML path (the point's
config is the base config with :func:`optune.io.config.apply_overrides` applied,
validated by :func:`optune.io.config.parse_config`, see :mod:`optune.study.plan`). Every
key of every plant type is (:data:`optune.spec.PLANT_KEYS`), ``plant.type`` too, and an
item of a list by its index: ``plant.time_constants.1``, ``plant.num.0``, ``plant.den.2``
(the item of the list as the config writes it; it must exist). The
virtual field ``plant.delay_ratio`` sets ``plant.delay = ratio * plant.time_constant``
(θ/τ); for an SOPTD the time constant is the larger lag τ1 (or the natural period τ0,
:func:`ratio_time_constant`), and it is refused for an IPTD and a transfer function
(their dynamics have no one time constant to scale θ by: sweep ``plant.delay``).
``plant.uncertainty.<parameter>`` sweeps the uncertainty box of robust tuning (a
relative ± or an absolute [lo, hi], as in the config); a point whose box is empty (every
swept uncertainty 0) is tuned on the nominal plant alone. ``linspace``/``logspace`` take
``{start, stop, num}``; for ``logspace`` start and stop are the values themselves
(geometric spacing), not exponents.

:func:`parse_study` validates the block into a :class:`StudySpec`; a bad value is one
:class:`~optune.errors.ConfigError` line naming its ``study.`` path.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..io.config import check_keys  # the same unknown-key message as config errors
from ..model.plants import Plant
from ..spec import CONSTRAINTS, FIELDS
from ..validation import show_value

__all__ = [
    "DELAY_RATIO",
    "LIST_FIELDS",
    "MAX_POINTS",
    "PLANT_FIELDS",
    "STUDY_KEYS",
    "SWEEPABLE_FIELDS",
    "UNCERTAINTY_FIELDS",
    "Axis",
    "StudySpec",
    "is_sweepable",
    "parse_study",
    "plain_value",
    "ratio_time_constant",
    "short_name",
]

#: Keys of the ``study:`` block.
STUDY_KEYS: tuple[str, ...] = ("sweep", "mode", "workers", "executor", "scheduler", "baselines",
                               "polish", "chunk_size")
_AXIS_KEYS = ("field", "values", "linspace", "logspace")
_GRID_KEYS = ("start", "stop", "num")
_MODES = ("product", "zip")
_EXECUTORS = ("processes", "dask")
#: The plant's list fields of any length (their items are swept by index, ``plant.num.0``).
LIST_FIELDS: tuple[str, ...] = tuple(
    str(f.path) for f in FIELDS if f.kind == "numbers" and f.length is None)
#: The other plant fields of the table (optune.spec.FIELDS), a fixed-length list by item.
_PLANT_KEYS: tuple[str, ...] = tuple(
    p for f in FIELDS if f.path is not None and f.key.startswith("plant.")
    and f.kind in ("number", "choice", "numbers") and f.path not in LIST_FIELDS
    and f.path not in ("plant.gain", "plant.time_constant", "plant.delay")
    for p in ((f.path,) if f.kind != "numbers" else
              tuple(f"{f.path}.{i}" for i in range(int(f.length or 0)))))
#: Config fields a sweep axis may name (YAML key paths), plus the virtual θ/τ; an item
#: of a list field (:data:`LIST_FIELDS`) by ``<field>.<index>`` (:func:`is_sweepable`).
SWEEPABLE_FIELDS: tuple[str, ...] = (
    "plant.gain", "plant.time_constant", "plant.delay", "plant.delay_ratio", *_PLANT_KEYS,
    "controller.type", "controller.derivative_filter", "controller.derivative_filter.n",
    "controller.setpoint_weights.b", "controller.setpoint_weights.c",
    "controller.sample_time", "controller.discretisation", "controller.anti_windup",
    "controller.tracking_time", "controller.output_limits.0", "controller.output_limits.1",
    "objective.criterion", "objective.scenario", "objective.horizon",
    "objective.setpoint_step", "objective.load_step",
    "objective.weights.setpoint", "objective.weights.disturbance",
    *(c.path for c in CONSTRAINTS),
    "model.pade_order",
    "plant.uncertainty.gain", "plant.uncertainty.time_constant", "plant.uncertainty.delay",
    "plant.uncertainty.grid", "objective.robust",
)
#: Swept fields that change the uncertainty box (robust tuning): the robustness figure
#: is drawn when one of them is swept.
UNCERTAINTY_FIELDS: tuple[str, ...] = (
    "plant.uncertainty.gain", "plant.uncertainty.time_constant", "plant.uncertainty.delay")
#: The virtual field θ/τ: sets ``plant.delay = ratio * plant.time_constant``.
DELAY_RATIO = "plant.delay_ratio"
#: Most values of an axis, and most points of a study.
MAX_POINTS = 100_000
#: Swept fields that change the plant's θ/τ (the baseline-ratio figure is drawn
#: against θ/τ when one of them is swept).
PLANT_FIELDS: tuple[str, ...] = ("plant.delay", "plant.delay_ratio", "plant.time_constant",
                                 "plant.time_constants.0", "plant.time_constants.1",
                                 "plant.natural_period")


def is_sweepable(fld: str) -> bool:
    """True for a field of :data:`SWEEPABLE_FIELDS` or an item ``<list field>.<i>``."""
    if fld in SWEEPABLE_FIELDS:
        return True
    stem, _, index = fld.rpartition(".")
    return stem in LIST_FIELDS and index.isdigit()


def short_name(fld: str) -> str:
    """A swept field's name in table headers and file names: its last key, with the list
    for an item (``delay_ratio``, ``time_constants.1``, ``num.0``)."""
    parts = fld.split(".")
    return ".".join(parts[-2:]) if len(parts) > 1 and parts[-1].isdigit() else parts[-1]


def ratio_time_constant(plant: Plant) -> float | None:
    """The time constant tau of ``plant.delay_ratio`` = theta/tau: an FOPTD's tau, an
    SOPTD's larger lag tau1 (its natural period tau0 when given so); None for an IPTD and
    a transfer function (no one time constant): :meth:`~optune.model.Plant.ratio_time_constant`."""
    return plant.ratio_time_constant()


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


def plain_value(v: Any) -> Any:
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
        raise ConfigError(f"{path}: must be a mapping {{start, stop, num}}, "
                          f"got {show_value(value)}")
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


def _parse_axis(item: Any, path: str, *, repeats: bool = False) -> Axis:
    if not isinstance(item, Mapping):
        raise ConfigError(f"{path}: must be a mapping with field and one of values, linspace, "
                          f"logspace, got {show_value(item)}")
    check_keys(item, path, _AXIS_KEYS)
    if "field" not in item:
        raise ConfigError(f"{path}.field: required (a config field path such as "
                          f"plant.delay_ratio), got nothing")
    fld = item["field"]
    if not isinstance(fld, str) or not is_sweepable(fld.strip()):
        items = ", ".join(f"{f}.<i>" for f in LIST_FIELDS)
        raise ConfigError(f"{path}.field: must be one of {', '.join(SWEEPABLE_FIELDS)}, "
                          f"{items}, got {show_value(fld)}")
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
            v = plain_value(v)
            if not repeats and any(_same(v, w) for w in out):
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
                          f"({{field: ..., values|linspace|logspace: ...}}), "
                          f"got {show_value(sweep)}")
    mode = raw.get("mode", "product")
    if not isinstance(mode, str) or mode.strip().lower() not in _MODES:
        raise ConfigError(f"study.mode: must be one of {', '.join(_MODES)}, got {show_value(mode)}")
    mode = mode.strip().lower()
    axes: list[Axis] = []
    for i, item in enumerate(sweep):
        # zipped axes may repeat a value (one box size for two parameter sets); points
        # that are the same configuration are refused by the plan
        ax = _parse_axis(item, f"study.sweep[{i}]", repeats=mode == "zip")
        for j, prev in enumerate(axes):
            if prev.field == ax.field:
                raise ConfigError(f"study.sweep[{i}].field: must not repeat a field, got "
                                  f"{ax.field!r} again (study.sweep[{j}])")
            if {prev.field, ax.field} == {"plant.delay", DELAY_RATIO}:
                raise ConfigError(f"study.sweep[{i}].field: plant.delay_ratio sets plant.delay, "
                                  f"which study.sweep[{j}] sweeps too, got {ax.field!r}")
        axes.append(ax)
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

