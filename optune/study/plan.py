"""The points of a study: the sweep walked in order, each point's config and its id.

:func:`plan_points` turns a config and its :class:`~optune.study.schema.StudySpec` into
the :class:`Point` list, in the order the points are solved: a zip in order, a product
walked as a "snake" (boustrophedon), so consecutive points differ in one axis by one grid
step (good warm starts). A point's config is the base config with the swept values
applied by :func:`optune.io.config.apply_overrides` and validated by
:func:`optune.io.config.parse_config`, so a bad value names the field. Its id is a hash
of that effective configuration and of the study options that change its row, which is
what matches a resumed CSV line to its point (:mod:`optune.study.store`).
"""

from __future__ import annotations

import hashlib
import json
import math
import numbers
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..errors import ConfigError
from ..io import TuneConfig, apply_overrides, parse_config
from ..io.config import one_line, parse_plant
from ..rules import applicable
from ..spec import BASELINE_NAMES, FIELD, IMPLEMENTATION_KEYS
from ..validation import show_value
from .schema import DELAY_RATIO, UNCERTAINTY_FIELDS, StudySpec, parse_study, ratio_time_constant

__all__ = ["Point", "baseline_names", "has_robust", "plan_points", "point_config"]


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
            kind = plant.get("type") if isinstance(plant, dict) else None
            if kind is None or (isinstance(kind, str) and kind.strip().lower() == "foptd"):
                tc = plant.get("time_constant") if isinstance(plant, dict) else None
                if isinstance(tc, numbers.Real) and not isinstance(tc, bool):
                    raw = apply_overrides(raw, [_override_text("plant.delay",
                                                               float(v) * float(tc))])
                continue
            raw = _delay_from_ratio(raw, float(v))
    return raw


def _delay_from_ratio(raw: dict[str, Any], ratio: float) -> dict[str, Any]:
    """``plant.delay = ratio * tau`` for a plant other than an FOPTD (tau:
    :func:`~optune.study.schema.ratio_time_constant`); a plant that does not read is
    left for :func:`parse_config` to refuse."""
    try:
        plant = parse_plant(raw["plant"])
    except ConfigError:
        return raw
    tc = ratio_time_constant(plant)
    if tc is None:
        raise ConfigError(f"plant.delay_ratio: theta/tau is defined for type foptd (tau) "
                          f"and soptd (the larger lag tau1, or tau0), not for type "
                          f"{plant.kind}: sweep plant.delay")
    return apply_overrides(raw, [_override_text("plant.delay", ratio * tc)])


#: The constraints a point's id has always named (the others only when given).
_ID_CONSTRAINTS = ("max_overshoot_pct", "max_sensitivity", "max_control", "max_settling_time",
                   "max_rise_time")


def _fingerprint(point_cfg: TuneConfig, study: StudySpec) -> str:
    d = point_cfg.to_dict()
    d.pop("name", None)
    d.pop("study", None)
    # the robust keys at their defaults leave the id of a point as it was before they
    # existed (a study.csv written then still resumes)
    if d["plant"].get("uncertainty") is None:
        d["plant"].pop("uncertainty", None)
    if not d.get("plants"):
        d.pop("plants", None)
    if d["objective"].get("robust") == "nominal":
        d["objective"].pop("robust", None)
    # so do the constraints added since (the frequency specifications) when not given
    for key in [k for k, v in d["constraints"].items() if v is None and k not in _ID_CONSTRAINTS]:
        d["constraints"].pop(key)
    # and the controller as deployed, and the step sizes, at their defaults (continuous)
    for section, keys in (("controller", IMPLEMENTATION_KEYS),
                          ("objective", ("setpoint_step", "load_step"))):
        for key in keys:
            if d[section].get(key) == FIELD[key].default:
                d[section].pop(key, None)
    # the units change no number of a point (the spans are display only, and the tuner is
    # invariant under a change of time unit): never part of its id
    d.pop("units", None)
    d["plant"].pop("units", None)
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


def has_robust(points: Sequence[Point], study: StudySpec) -> bool:
    """True if a point is tuned robustly (an uncertainty box or extra plants) or the sweep
    sizes the box: the study's rows then have the robust columns
    (:data:`optune.study.rows.ROBUST_COLUMNS`); a nominal study's columns stay as they
    were."""
    if any(f in UNCERTAINTY_FIELDS for f in study.fields):
        return True
    for pt in points:
        pc = parse_config(pt.raw)
        if pc.plants or (pc.uncertainty is not None and pc.uncertainty.uncertain):
            return True
    return False


def baseline_names(points: Sequence[Point], study: StudySpec) -> tuple[str, ...]:
    """The baselines evaluated at some point, in first-seen order (their CSV columns).

    The config's ``baselines`` (all rules when it gives none) that apply to the point's
    controller structure; empty when ``study.baselines`` is false.
    """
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
