"""Tuning configuration: YAML file -> validated, frozen dataclasses.

A configuration names the plant, the controller structure, the objective, the
constraints, the Padé order of the optimisation model and the baseline tunings
to compare against. The YAML key names are a public contract::

    name: paper                                   # optional
    plant:       {gain: 1.0, time_constant: 1.0, delay: 0.3}        # required
    # or another type: {type: soptd, gain: 1, time_constants: [10, 2], delay: 1},
    # {type: soptd, gain: 1, natural_period: 4, damping: 0.5, delay: 1},
    # {type: iptd, gain: 0.2, delay: 2} (optional time_constant: a lag),
    # {type: tf, num: [0.5, 1], den: [2, 3, 1], delay: 0.5}
    controller:  {type: pid, derivative_filter: 0.01,
                  setpoint_weights: {b: 1.0, c: 1.0}}
    objective:   {criterion: itae, scenario: setpoint, horizon: 10.0,
                  weights: {setpoint: 0.5, disturbance: 0.5}}
    constraints: {max_overshoot_pct: 0.0, max_sensitivity: null, max_control: null,
                  max_settling_time: null, max_rise_time: null}
    model:       {pade_order: auto}
    baselines:   [zn-pade, zn-exact, imc, simc-tight, simc-smooth]
    study: {...}                                  # optional, kept raw

Every error is a :class:`~optune.errors.ConfigError` with a one-line message
``path.to.field: <what is allowed>, got <given>``. What each field of the spec allows is
not written here: this module maps the YAML paths onto the fields of the one table,
:data:`optune.spec.FIELDS`, and checks them there with YAML naming (:data:`optune.spec.YAML`),
so the Python API and the YAML refuse a value with the same words.

Notes
-----
* Files are read with a :class:`yaml.SafeLoader` subclass that also refuses
  duplicate keys and reads exponent floats without a dot (``1e-3``) as numbers,
  as YAML 1.2 does (plain YAML 1.1 would read them as strings).
* A section written as ``controller:`` with nothing under it (``null``) means
  "all defaults", like an absent section.
* ``objective.weights`` is validated for every scenario but only used with
  ``scenario: both``; otherwise the weights are 1/0 (setpoint) or 0/1
  (disturbance).
* ``plant.type`` is optional (``foptd``); each type's keys are
  :data:`optune.spec.PLANT_KEYS`, read by :func:`optune.spec.check_plant`. Robust tuning
  takes any type: ``plant.uncertainty`` on its numeric fields (a list's items by index,
  ``time_constants.0``, ``num.1``), ``plants`` of its class (an item without ``type`` is
  of the plant's type).
"""

from __future__ import annotations

import copy
import numbers
import os
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import yaml

from ..errors import ConfigError, ParameterError
from ..model.controller import Structure
from ..model.plants import Plant, is_plant
from ..spec import (
    CONSTRAINT_KEYS,
    DEFAULT_FILTER_N,
    FIELD,
    IMPLEMENTATION_KEYS,
    YAML,
    Constraints,
    DisplayUnits,
    TuneSpec,
    Uncertainty,
    check_field,
    check_filter,
    check_plant,
    check_robust_plant,
    check_spec,
    check_units,
    check_weights,
    field_named,
    plant_horizon,
    yaml_keys,
)
from ..validation import check_keys as _check_keys
from ..validation import show_value

if TYPE_CHECKING:   # the tuner (CasADi) is imported when a config is tuned, not read
    from ..tuning import TuneResult

__all__ = [
    "ObjectiveSpec",
    "ControllerSpec",
    "TuneConfig",
    "check_keys",
    "config_error",
    "load_config",
    "one_line",
    "parse_config",
    "parse_plant",
    "read_yaml",
    "apply_overrides",
    "tune_config",
]

_TOP_KEYS = ("name", "plant", "controller", "objective", "constraints", "model", "baselines",
             "plants", "units", "study")
#: Keys of the plant section that are not the plant's own (parsed beside it).
_PLANT_SIBLINGS = ("uncertainty", "units")
_UNITS_KEYS = yaml_keys("units")
_SPAN_KEYS = yaml_keys("plant.units")
# the keys of the spec's sections: the YAML paths of optune.spec.FIELDS
_CONTROLLER_KEYS = yaml_keys("controller")
_FILTER_KEYS = yaml_keys("controller.derivative_filter")
_SETPOINT_WEIGHT_KEYS = yaml_keys("controller.setpoint_weights")
_OBJECTIVE_KEYS = yaml_keys("objective")
_WEIGHT_KEYS = yaml_keys("objective.weights")
_MODEL_KEYS = yaml_keys("model")
_TOP = "config"  # label of the top level in messages
_DEFAULT_SOURCE = "<config>"

# --------------------------------------------------------------------------- value checks
# the spec's table (optune.spec.FIELDS) read with YAML naming: ConfigError, YAML path

def one_line(text: object) -> str:
    """Collapse whitespace (including newlines) of ``str(text)`` to single spaces."""
    return " ".join(str(text).split())


def _show(value: Any) -> str:
    return show_value(value)


def _check(key: str, value: Any) -> Any:
    """A value written in the YAML for spec field ``key``, checked against what the field
    allows, named by its YAML path."""
    return check_field(key, value, YAML, written=True)


def _typed(plants: Any, plant: Plant) -> Any:
    """``plants`` with the plant's ``type`` on each mapping that gives none (an extra plant
    is of the nominal's class)."""
    if isinstance(plants, (str, bytes, Mapping)) or not isinstance(plants, Sequence):
        return plants
    return [{"type": plant.kind, **q} if isinstance(q, Mapping) and "type" not in q else q
            for q in plants]


def _leaf(key: str) -> str:
    """The YAML key of spec field ``key`` inside its section."""
    return str(FIELD[key].path).rsplit(".", 1)[-1]


def config_error(exc: ParameterError, source: str | None = None) -> ConfigError:
    """``exc`` as a :class:`ConfigError` naming the YAML path of the field it names.

    For errors raised in Python names below the spec (the simulator's work limit names
    ``horizon``, a plant class its keyword): a message starting with a field's Python
    name (``horizon: ...``, or an item of it, ``baselines[1]: ...``,
    ``time_constants.1: ...``) is given that field's YAML path, from the same
    table (:data:`optune.spec.FIELDS`); other messages are kept. A ConfigError is
    returned unchanged. ``source`` adds `` (in SOURCE)``.
    """
    if isinstance(exc, ConfigError):
        return exc
    msg = str(exc)
    head, sep, rest = msg.partition(":")
    base, bracket, index = head.partition("[")
    stem, dot, element = head.rpartition(".")
    items = [(head, ""), (base, bracket + index)]
    if dot and element.isdigit():      # an item of a list field: time_constants.1
        items.append((stem, dot + element))
    for name, item in items:
        f = field_named(name)
        if sep and f is not None and f.path is not None:
            msg = f"{f.path}{item}{sep}{rest}"
            break
    return ConfigError(msg if source is None else f"{msg} (in {source})")


def _name(value: Any) -> str | None:
    """``None`` or a non-empty string (``name``)."""
    if value is None:
        return None
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(f"name: must be a non-empty string or null, got {_show(value)}")
    return value


def _plain(obj: Any, memo: dict[int, Any] | None = None) -> Any:
    """Deep copy with every mapping turned into a dict and every list/tuple into a list."""
    memo = {} if memo is None else memo
    if id(obj) in memo:
        return memo[id(obj)]
    if isinstance(obj, Mapping):
        out: dict[Any, Any] = {}
        memo[id(obj)] = out
        for key, val in obj.items():
            out[key] = _plain(val, memo)
        return out
    if isinstance(obj, (list, tuple)):
        seq: list[Any] = []
        memo[id(obj)] = seq
        seq.extend(_plain(item, memo) for item in obj)
        return seq
    return copy.deepcopy(obj)


def _study(value: Any) -> dict[str, Any] | None:
    """``None`` or a deep-copied dict (``study``; validated elsewhere)."""
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise ConfigError(f"study: must be a mapping, got {_show(value)}")
    return _plain(value)


# --------------------------------------------------------------------------- dataclasses
# The config's sections in the YAML layout. They keep no rule of their own: every value is
# checked by optune.spec (check_field and the cross-field rules) with YAML naming.


@dataclass(frozen=True)
class ObjectiveSpec:
    """What the optimiser minimises.

    Parameters
    ----------
    criterion : {"ise", "iae", "itae", "itse"}
        Integral criterion of the error.
    scenario : {"setpoint", "disturbance", "both"}
        Setpoint step, load-disturbance step at the plant input, or both.
    horizon : float or None
        Integration horizon in seconds, > 0; ``None`` = chosen automatically.
    weight_setpoint, weight_disturbance : float
        Weights of the two scenarios when ``scenario == "both"`` (>= 0, not both
        0). For the other scenarios they are set to 1/0 (setpoint) or 0/1
        (disturbance) whatever is passed (after validation).
    robust : {"nominal", "worst", "mean"}
        The objective over a set of plants (``plant.uncertainty``, ``plants``).
    setpoint_step, load_step : float
        The step sizes, > 0 (output units; plant-input units): with output limits the
        loop is verified for every step up to these sizes.

    Raises
    ------
    ConfigError
        If a value is not allowed (the message names the YAML path).
    """

    criterion: str = FIELD["criterion"].default
    scenario: str = FIELD["scenario"].default
    horizon: float | None = FIELD["horizon"].default
    weight_setpoint: float = FIELD["weights.setpoint"].default
    weight_disturbance: float = FIELD["weights.disturbance"].default
    robust: str = FIELD["robust"].default
    setpoint_step: float = FIELD["setpoint_step"].default
    load_step: float = FIELD["load_step"].default

    def __post_init__(self) -> None:
        object.__setattr__(self, "robust", _check("robust", self.robust))
        for key in ("setpoint_step", "load_step"):
            object.__setattr__(self, key, _check(key, getattr(self, key)))
        criterion = _check("criterion", self.criterion)
        scenario = _check("scenario", self.scenario)
        horizon = _check("horizon", self.horizon)
        ws = _check("weights.setpoint", self.weight_setpoint)
        wd = _check("weights.disturbance", self.weight_disturbance)
        check_weights(ws, wd, YAML, shown=f"{{setpoint: {_show(self.weight_setpoint)}, "
                                          f"disturbance: {_show(self.weight_disturbance)}}}")
        if scenario == "setpoint":
            ws, wd = 1.0, 0.0
        elif scenario == "disturbance":
            ws, wd = 0.0, 1.0
        object.__setattr__(self, "criterion", criterion)
        object.__setattr__(self, "scenario", scenario)
        object.__setattr__(self, "horizon", horizon)
        object.__setattr__(self, "weight_setpoint", ws)
        object.__setattr__(self, "weight_disturbance", wd)

    def to_dict(self) -> dict[str, Any]:
        """The objective in the YAML key names (``weights`` only for ``both``)."""
        out: dict[str, Any] = {
            "criterion": self.criterion,
            "scenario": self.scenario,
            "horizon": self.horizon,
            "robust": self.robust,
            "setpoint_step": self.setpoint_step,
            "load_step": self.load_step,
        }
        if self.scenario == "both":
            out["weights"] = {"setpoint": self.weight_setpoint,
                              "disturbance": self.weight_disturbance}
        return out


@dataclass(frozen=True)
class ControllerSpec:
    """Controller structure, derivative filter and setpoint weights.

    Parameters
    ----------
    structure : Structure or str
        ``p``, ``pi``, ``pd`` or ``pid``.
    tf : float or None
        Fixed derivative-filter time constant in seconds, > 0. When given it
        takes precedence and ``filter_n`` is set to ``None``.
    filter_n : float or None
        Filter factor N > 0, so that tf = kd / (N kp), used when ``tf`` is None.
        Exactly one of ``tf`` and ``filter_n`` is not None after construction.
    b, c : float or "tune"
        Setpoint weights of the proportional and derivative actions, in [0, 1], or
        "tune" (a sampled controller).
    sample_time, discretisation, output_limits, anti_windup, tracking_time
        The controller as it runs (:class:`~optune.spec.TuneSpec`'s fields of the same
        names): ``sample_time`` null = continuous.

    Raises
    ------
    ConfigError
        If a value is not allowed or neither ``tf`` nor ``filter_n`` is given (the
        message names the YAML path).
    """

    structure: Structure = FIELD["structure"].default
    tf: float | None = FIELD["tf"].default
    filter_n: float | None = DEFAULT_FILTER_N
    b: float | str = FIELD["b"].default
    c: float | str = FIELD["c"].default
    sample_time: float | None = FIELD["sample_time"].default
    discretisation: str = FIELD["discretisation"].default
    output_limits: tuple[float, float] | None = FIELD["output_limits"].default
    anti_windup: str = FIELD["anti_windup"].default
    tracking_time: float | str = FIELD["tracking_time"].default

    def __post_init__(self) -> None:
        for key in IMPLEMENTATION_KEYS:
            object.__setattr__(self, key, _check(key, getattr(self, key)))
        structure = _check("structure", self.structure)
        tf, n = check_filter(self.tf, self.filter_n, YAML)
        object.__setattr__(self, "structure", structure)
        object.__setattr__(self, "tf", tf)
        object.__setattr__(self, "filter_n", n)
        object.__setattr__(self, "b", _check("b", self.b))
        object.__setattr__(self, "c", _check("c", self.c))

    def to_dict(self) -> dict[str, Any]:
        """The controller section in the YAML key names."""
        dfilter: float | dict[str, float] = (
            self.tf if self.tf is not None else {"n": float(self.filter_n or 0.0)}
        )
        return {
            "type": self.structure.value,
            "derivative_filter": dfilter,
            "setpoint_weights": {"b": self.b, "c": self.c},
            "sample_time": self.sample_time,
            "discretisation": self.discretisation,
            "output_limits": None if self.output_limits is None else list(self.output_limits),
            "anti_windup": self.anti_windup,
            "tracking_time": self.tracking_time,
        }


@dataclass(frozen=True)
class TuneConfig:
    """A complete, validated tuning configuration.

    Parameters
    ----------
    plant : FOPTD, SOPTD, IPTD or RationalPlant
        The process model (``plant.type``, default ``foptd``).
    controller : ControllerSpec
        Structure, derivative filter and setpoint weights.
    objective : ObjectiveSpec
        Criterion, scenario, horizon and scenario weights.
    constraints : Constraints
        Closed-loop limits.
    pade_order : int or "auto"
        Padé order of the delay in the optimisation model (1..12) or ``"auto"``.
    baselines : tuple of str or None
        Baseline rules to compare against (from :data:`BASELINE_NAMES`);
        ``None`` = all that apply.
    name : str or None
        Optional name of the configuration.
    uncertainty : Uncertainty or None
        ``plant.uncertainty``: the box around the plant where every constraint must
        hold, on the plant's numeric fields (checked against the plant on construction).
    plants : tuple of Plant
        ``plants``: extra plants (operating points) where every constraint must hold, of
        the plant's class (a mapping without ``type`` is of the plant's type).
    units : DisplayUnits
        ``units.time`` and ``plant.units`` (output_span, input_span): how reports show
        the controller (display only).
    study : Mapping or None
        The raw ``study:`` section (deep-copied; validated by the study module).
    raw : Mapping
        The raw mapping that was parsed, after overrides (for reports). Not
        compared, hashed or shown in the repr.

    Raises
    ------
    ConfigError
        If a value, or a combination of the spec (b = 0 without integral action when the
        setpoint step counts), is not allowed; the message names the YAML path.
    """

    plant: Plant
    controller: ControllerSpec
    objective: ObjectiveSpec
    constraints: Constraints
    pade_order: int | str = "auto"
    baselines: tuple[str, ...] | None = None
    name: str | None = None
    uncertainty: Uncertainty | None = None
    plants: tuple[Plant, ...] = ()
    units: DisplayUnits = DisplayUnits()
    study: Mapping[str, Any] | None = field(default=None, hash=False)
    raw: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        if not is_plant(self.plant):
            raise ConfigError(f"plant: must be a FOPTD, SOPTD, IPTD or RationalPlant, got "
                              f"{type(self.plant).__name__}")
        parts = (("controller", ControllerSpec), ("objective", ObjectiveSpec),
                 ("constraints", Constraints), ("units", DisplayUnits))
        for key, cls in parts:
            if not isinstance(getattr(self, key), cls):
                raise ConfigError(
                    f"{key}: must be a {cls.__name__}, got {type(getattr(self, key)).__name__}"
                )
        object.__setattr__(self, "pade_order", _check("pade_order", self.pade_order))
        object.__setattr__(self, "baselines", _check("baselines", self.baselines))
        object.__setattr__(self, "name", _name(self.name))
        object.__setattr__(self, "uncertainty", check_field("uncertainty", self.uncertainty,
                                                            YAML))
        object.__setattr__(self, "plants", _check("plants", _typed(self.plants, self.plant)))
        check_robust_plant(self.plant, self.uncertainty, self.plants, YAML)
        if self.uncertainty is not None:
            self.uncertainty.box(self.plant, YAML)   # the intervals fit the plant
        object.__setattr__(self, "study", _study(self.study))
        if not isinstance(self.raw, Mapping):
            raise ConfigError(f"raw: must be a mapping, got {_show(self.raw)}")
        check_spec(self._spec_fields(), YAML)  # the cross-field rules, by YAML path
        if self.objective.horizon is None:     # a plant without a time scale needs one
            try:
                plant_horizon(self.plant)
            except ParameterError as exc:
                raise config_error(exc) from None

    def _spec_fields(self) -> dict[str, Any]:
        """The :class:`~optune.spec.TuneSpec` fields this config gives."""
        o = self.objective
        ctl = self.controller
        return dict(
            structure=ctl.structure, criterion=o.criterion, scenario=o.scenario,
            weights=(o.weight_setpoint, o.weight_disturbance), horizon=o.horizon,
            tf=ctl.tf if ctl.structure.has_d else None,
            filter_n=ctl.filter_n if ctl.structure.has_d else None,
            b=ctl.b, c=ctl.c, **{key: getattr(ctl, key) for key in IMPLEMENTATION_KEYS},
            setpoint_step=o.setpoint_step, load_step=o.load_step,
            constraints=self.constraints, pade_order=self.pade_order,
            baselines=self.baselines, robust=o.robust, uncertainty=self.uncertainty,
            plants=self.plants, time_unit=self.units.time,
        )

    def spec(self, **overrides: Any) -> TuneSpec:
        """The :class:`~optune.spec.TuneSpec` of this config (``overrides`` replace fields).

        Raises
        ------
        ParameterError
            If ``overrides`` make a value or combination that is not allowed (the config
            itself was checked on construction).
        """
        return TuneSpec(**{**self._spec_fields(), **overrides})

    def to_dict(self) -> dict[str, Any]:
        """Canonical, fully-defaulted dict in the YAML key names.

        Plain dicts, lists, floats, strings and ``None`` only, so it can be
        written with :func:`yaml.safe_dump`; ``parse_config(cfg.to_dict()) == cfg``.
        """
        units = {"output_span": self.units.output_span, "input_span": self.units.input_span}
        plant: dict[str, Any] = self.plant.to_config()   # an FOPTD's: no type (ids)
        # an FOPTD's uncertainty, null or not (as it always was); another plant's if given
        if self.plant.kind == "foptd" or self.uncertainty is not None:
            plant["uncertainty"] = (None if self.uncertainty is None
                                    else self.uncertainty.to_dict())
        plant["units"] = units
        return {
            "name": self.name,
            "plant": plant,
            "plants": [q.to_config() for q in self.plants],
            "controller": self.controller.to_dict(),
            "objective": self.objective.to_dict(),
            "constraints": self.constraints.to_dict(),
            "model": {"pade_order": self.pade_order},
            "baselines": None if self.baselines is None else list(self.baselines),
            "units": {"time": self.units.time},
            "study": None if self.study is None else _plain(self.study),
        }


# --------------------------------------------------------------------------- parsing


def check_keys(mapping: Mapping[Any, Any], path: str, allowed: Sequence[str]) -> None:
    """Refuse keys of ``mapping`` that are not in ``allowed``
    (:func:`optune.validation.check_keys` with :class:`ConfigError`)."""
    _check_keys(mapping, path, allowed, ConfigError)


def _mapping(value: Any, path: str, allowed: Sequence[str]) -> Mapping[Any, Any]:
    """A mapping with only ``allowed`` keys; ``None`` counts as empty."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ConfigError(f"{path}: must be a mapping, got {_show(value)}")
    check_keys(value, path, allowed)
    return value


def parse_plant(value: Any) -> Plant:
    """The plant of a config's ``plant:`` section: an FOPTD {gain, time_constant, delay}
    (all required) when ``type`` is absent, or another type's keys
    (:func:`optune.spec.check_plant`; ``uncertainty`` and ``units`` are the section's
    other keys, read beside it).

    Raises
    ------
    ConfigError
        One line naming ``plant.<key>``.
    """
    if value is None:
        raise ConfigError("plant: required section is missing (needs gain, time_constant, "
                          "delay; or a type and its keys)")
    return check_plant(value, str(FIELD["plant"].path), ConfigError,
                       siblings=_PLANT_SIBLINGS)


def _parse_filter(value: Any) -> tuple[float | None, float | None]:
    """``derivative_filter``: seconds -> (tf, None); ``{n: N}`` -> (None, N)."""
    path, n_path = FIELD["tf"].path, FIELD["filter_n"].path
    if isinstance(value, Mapping):
        check_keys(value, str(path), _FILTER_KEYS)
        if _leaf("filter_n") not in value:
            raise ConfigError(f"{n_path}: required in {{n: N}} (filter factor N > 0), "
                              "got nothing")
        return None, _check("filter_n", value[_leaf("filter_n")])
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(
            f"{path}: must be a time constant > 0 (in units.time, s by default) or {{n: N}}, "
            f"got {_show(value)}"
        )
    return _check("tf", value), None


def _parse_controller(value: Any) -> ControllerSpec:
    """The ``controller`` section (all keys optional)."""
    section = _mapping(value, "controller", _CONTROLLER_KEYS)
    structure = _check("structure", section.get(_leaf("structure"), FIELD["structure"].default))
    dfilter = section.get(_leaf("tf"), {_leaf("filter_n"): DEFAULT_FILTER_N})
    tf, n = _parse_filter(dfilter)
    weights = _mapping(section.get("setpoint_weights"), "controller.setpoint_weights",
                       _SETPOINT_WEIGHT_KEYS)
    return ControllerSpec(structure=structure, tf=tf, filter_n=n,
                          b=weights.get(_leaf("b"), FIELD["b"].default),
                          c=weights.get(_leaf("c"), FIELD["c"].default),
                          **{key: section.get(_leaf(key), FIELD[key].default)
                             for key in IMPLEMENTATION_KEYS})


def _parse_objective(value: Any) -> ObjectiveSpec:
    """The ``objective`` section (all keys optional)."""
    section = _mapping(value, "objective", _OBJECTIVE_KEYS)
    weights = _mapping(section.get(_leaf("weights")), str(FIELD["weights"].path), _WEIGHT_KEYS)
    def given(mapping: Mapping[Any, Any], key: str) -> Any:
        return mapping.get(_leaf(key), FIELD[key].default)

    return ObjectiveSpec(
        criterion=given(section, "criterion"),
        scenario=given(section, "scenario"),
        horizon=given(section, "horizon"),
        weight_setpoint=given(weights, "weights.setpoint"),
        weight_disturbance=given(weights, "weights.disturbance"),
        robust=given(section, "robust"),
        setpoint_step=given(section, "setpoint_step"),
        load_step=given(section, "load_step"),
    )


def _parse_constraints(value: Any) -> Constraints:
    """The ``constraints`` section (all keys optional, null = no limit)."""
    section = _mapping(value, "constraints", CONSTRAINT_KEYS)
    return Constraints(**{key: _check(key, section.get(key)) for key in CONSTRAINT_KEYS})


def _parse_units(units: Any, spans: Any) -> DisplayUnits:
    """``units: {time}`` and ``plant.units: {output_span, input_span}`` (display only)."""
    top = _mapping(units, "units", _UNITS_KEYS)
    plant_units = _mapping(spans, "plant.units", _SPAN_KEYS)
    time = top.get(_leaf("time_unit"), FIELD["time_unit"].default)
    values = check_units(time, plant_units.get("output_span"), plant_units.get("input_span"),
                         YAML)
    return DisplayUnits(*values)


def _parse(raw: Any) -> TuneConfig:
    """Validate a raw top-level mapping (errors without the source suffix)."""
    if not isinstance(raw, Mapping):
        raise ConfigError(f"{_TOP}: must be a mapping, got {_show(raw)}")
    plain: dict[Any, Any] = _plain(raw)
    check_keys(plain, _TOP, _TOP_KEYS)
    plant = parse_plant(plain.get("plant"))
    uncertainty = (plain.get("plant") or {}).get("uncertainty")
    controller = _parse_controller(plain.get("controller"))
    objective = _parse_objective(plain.get("objective"))
    constraints = _parse_constraints(plain.get("constraints"))
    model = _mapping(plain.get("model"), "model", _MODEL_KEYS)
    units = _parse_units(plain.get("units"), (plain.get("plant") or {}).get("units"))
    return TuneConfig(
        plant=plant,
        controller=controller,
        objective=objective,
        constraints=constraints,
        pade_order=model.get(_leaf("pade_order"), FIELD["pade_order"].default),
        baselines=plain.get(_leaf("baselines"), FIELD["baselines"].default),
        name=plain.get("name"),
        uncertainty=uncertainty,
        plants=FIELD["plants"].default if plain.get("plants") is None else plain["plants"],
        units=units,
        study=plain.get("study"),
        raw=plain,
    )


def parse_config(raw: Mapping[str, Any], *, source: str = _DEFAULT_SOURCE) -> TuneConfig:
    """Validate a raw configuration mapping.

    Parameters
    ----------
    raw : Mapping
        The mapping read from YAML (or built in Python), in the YAML key names.
    source : str, optional
        Where ``raw`` came from (a file name); unless it is the default
        ``"<config>"`` it is appended to error messages as ``(in SOURCE)``.

    Returns
    -------
    TuneConfig
        The validated configuration; ``raw`` holds a deep copy of the input.

    Raises
    ------
    ConfigError
        ``path.to.field: <what is allowed>, got <given>`` for the first problem found.
    """
    try:
        return _parse(raw)
    except ConfigError as exc:
        if source == _DEFAULT_SOURCE:
            raise
        raise ConfigError(f"{exc} (in {source})") from None


# --------------------------------------------------------------------------- YAML


_EXPONENT_FLOAT = re.compile(
    r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"
)


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate keys and reads ``1e-3`` as a float."""

    _paths: dict[int, str]

    def construct_document(self, node: yaml.Node) -> Any:
        self._paths = _mapping_paths(node)
        return super().construct_document(node)

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        if isinstance(node, yaml.MappingNode):
            self._refuse_duplicates(node)
        return super().construct_mapping(node, deep=deep)

    def _refuse_duplicates(self, node: yaml.MappingNode) -> None:
        """Raise a ConstructorError at the second occurrence of a scalar key."""
        seen: dict[Any, int] = {}
        parent = getattr(self, "_paths", {}).get(id(node), "")
        for key_node, _ in node.value:
            if not isinstance(key_node, yaml.ScalarNode) or key_node.tag.endswith(":merge"):
                continue
            key = self.construct_object(key_node)
            try:
                first = seen.get(key)
            except TypeError:  # unhashable: the base class reports it
                continue
            if first is not None:
                dotted = f"{parent}.{key}" if parent else str(key)
                raise yaml.constructor.ConstructorError(
                    None, None,
                    f"duplicate key '{dotted}' (first defined on line {first})",
                    key_node.start_mark,
                )
            seen[key] = key_node.start_mark.line + 1


_StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", _EXPONENT_FLOAT, list("-+0123456789.")
)


def _mapping_paths(root: yaml.Node) -> dict[int, str]:
    """Dotted path of every mapping node under ``root``, keyed by ``id(node)``."""
    paths: dict[int, str] = {}
    stack: list[tuple[yaml.Node, str]] = [(root, "")]
    while stack:
        node, path = stack.pop()
        if isinstance(node, yaml.MappingNode):
            if id(node) in paths:
                continue
            paths[id(node)] = path
            for key_node, value_node in node.value:
                if isinstance(key_node, yaml.ScalarNode):
                    stack.append((value_node, f"{path}.{key_node.value}" if path else
                                  str(key_node.value)))
        elif isinstance(node, yaml.SequenceNode):
            if id(node) in paths:
                continue
            paths[id(node)] = path
            stack.extend((item, f"{path}[{i}]") for i, item in enumerate(node.value))
    return paths


def _yaml_load(text: str | bytes) -> Any:
    """Load one YAML document with :class:`_StrictLoader` (yaml errors propagate)."""
    loader = _StrictLoader(text)
    try:
        return loader.get_single_data()
    finally:
        loader.dispose()


def _yaml_problem(exc: yaml.YAMLError) -> tuple[int | None, str]:
    """(1-based line or None, one-line problem) of a YAML error."""
    if isinstance(exc, yaml.MarkedYAMLError):
        mark = exc.problem_mark or exc.context_mark
        line = None if mark is None else mark.line + 1
        problem = exc.problem or ""
        if exc.context:
            problem = f"{problem} ({exc.context})" if problem else exc.context
        return line, one_line(problem or str(exc))
    return None, one_line(str(exc))


def read_yaml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a YAML config file into its raw top-level mapping.

    Parameters
    ----------
    path : str or os.PathLike
        The file to read.

    Returns
    -------
    dict
        The raw mapping (not validated beyond being a mapping).

    Raises
    ------
    ConfigError
        ``CONFIG: file not found: PATH``; ``PATH:LINE: invalid YAML: ...`` for
        syntax errors and duplicate keys; an empty file or a top level that is
        not a mapping.
    """
    source = os.fsdecode(path)
    try:
        with open(source, "rb") as fh:
            data = fh.read()
    except FileNotFoundError:
        raise ConfigError(f"CONFIG: file not found: {source}") from None
    except IsADirectoryError:
        raise ConfigError(f"CONFIG: not a file: {source}") from None
    except OSError as exc:
        raise ConfigError(f"CONFIG: cannot read {source}: {exc.strerror or exc}") from None
    try:
        raw = _yaml_load(data)
    except yaml.YAMLError as exc:
        line, problem = _yaml_problem(exc)
        where = source if line is None else f"{source}:{line}"
        raise ConfigError(f"{where}: invalid YAML: {problem}") from None
    if raw is None:
        raise ConfigError(
            f"{source}: must be a mapping with at least a 'plant' section, got an empty file"
        )
    if not isinstance(raw, dict):
        raise ConfigError(f"{source}: top level must be a mapping, got {_show(raw)}")
    return raw


def load_config(path: str | os.PathLike[str], overrides: Sequence[str] = (), *,
                check: Callable[[TuneConfig], object] | None = None) -> TuneConfig:
    """Read, override and validate a YAML config file.

    Parameters
    ----------
    path : str or os.PathLike
        The YAML file.
    overrides : sequence of str, optional
        ``PATH=VALUE`` overrides (see :func:`apply_overrides`), applied in order.
    check : callable, optional
        More validation of the config (``check(cfg)`` raises a ParameterError, e.g. the
        simulator's work limit for the spec); its messages are attributed like the
        parser's.

    Returns
    -------
    TuneConfig
        The validated configuration (``raw`` holds the mapping after overrides).

    Raises
    ------
    ConfigError
        On any problem. A validation message ends with where the offending value came
        from: `` (in PATH)`` for the file, `` (in --set ITEM)`` for the override that
        caused it (the file alone does not give that message, and without that override
        the message changes).
    """
    source = os.fsdecode(path)
    raw_file = read_yaml(path)
    items: Sequence[str] = (overrides,) if isinstance(overrides, str) else overrides

    def problem(raw: Mapping[str, Any]) -> tuple[TuneConfig | None, str | None]:
        """(config, None) if ``raw`` is valid, else (None, its message)."""
        try:
            cfg = _parse(raw)
            if check is not None:
                check(cfg)
        except ParameterError as exc:   # ConfigError included
            return None, str(config_error(exc))
        return cfg, None

    cfg, message = problem(apply_overrides(raw_file, items))
    if message is None:
        assert cfg is not None
        return cfg
    raise ConfigError(f"{message} (in {_origin(raw_file, items, message, problem, source)})")


def _origin(raw_file: Mapping[str, Any], items: Sequence[str], message: str,
            problem: Callable[[Mapping[str, Any]], tuple[Any, str | None]],
            source: str) -> str:
    """Where the config's error ``message`` comes from: ``source`` (the file) if the file
    alone gives it; else the last ``--set ITEM`` without which the message changes; else
    every ``--set`` (they cause it together)."""
    if not items or problem(raw_file)[1] == message:
        return source
    for i in reversed(range(len(items))):
        try:
            rest = apply_overrides(raw_file, [*items[:i], *items[i + 1:]])
        except ConfigError:   # pragma: no cover - every item applied once already
            continue
        if problem(rest)[1] != message:
            return f"--set {items[i]}"
    return ", ".join(f"--set {item}" for item in items)


# --------------------------------------------------------------------------- overrides


def _parse_override(item: Any) -> tuple[list[str], Any]:
    """Split ``a.b.c=VALUE`` into (["a", "b", "c"], parsed VALUE)."""
    if not isinstance(item, str) or "=" not in item:
        raise ConfigError(
            "--set: expected PATH=VALUE (e.g. constraints.max_sensitivity=1.6), "
            f"got {_show(item)}"
        )
    path, _, text = item.partition("=")
    keys = [key.strip() for key in path.split(".")]
    if not all(keys):
        raise ConfigError(
            "--set: expected a dotted PATH of non-empty keys before '=' "
            f"(e.g. constraints.max_sensitivity=1.6), got {_show(item)}"
        )
    try:
        value = _yaml_load(text)
    except yaml.YAMLError as exc:
        _, problem = _yaml_problem(exc)
        raise ConfigError(
            f"--set: VALUE must be a YAML scalar or flow value ({problem}), got {_show(item)}"
        ) from None
    return keys, value


def _set_path(root: dict[Any, Any], keys: Sequence[str], value: Any, item: str) -> None:
    """Set ``root[k0][k1]...[kn] = value``, creating missing mappings; a key that is an
    integer i steps into a list (item i, which must exist: ``plant.time_constants.1``)."""
    node: Any = root
    for depth, key in enumerate(keys):
        last = depth == len(keys) - 1
        where = ".".join(keys[: depth + 1])
        if isinstance(node, list):
            if not key.isdigit() or int(key) >= len(node):
                raise ConfigError(
                    f"--set: {'.'.join(keys[:depth])} is a list of {len(node)} item"
                    f"{'s' if len(node) != 1 else ''}: {key!r} must be an index 0.."
                    f"{len(node) - 1} (from {_show(item)})")
            index: Any = int(key)
        else:
            index = key
        if last:
            node[index] = value
            return
        child = node[index] if isinstance(node, list) else node.get(key)
        if child is None:
            child = {}
            node[index] = child
        elif not isinstance(child, (dict, list)):
            raise ConfigError(
                f"--set: {where} must be a mapping to set a key inside it, "
                f"got {_show(child)} (from {_show(item)})"
            )
        node = child


def apply_overrides(raw: Mapping[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """Apply ``--set PATH=VALUE`` overrides to a raw config mapping.

    Parameters
    ----------
    raw : Mapping
        The raw configuration (not modified).
    overrides : sequence of str
        Items ``dotted.path=VALUE``; VALUE is read as YAML (``null``, ``1.6``,
        ``[a, b]``, ``{n: 10}``; empty = null). Missing intermediate mappings
        are created; unknown keys are left for :func:`parse_config` to refuse. In a
        list, a key is an index (``plant.time_constants.1=3``, ``plant.num.0=-0.5``;
        the item must exist). A single string is taken as one override.

    Returns
    -------
    dict
        A new, deep-copied mapping with the overrides applied in order.

    Raises
    ------
    ConfigError
        If an item has no ``=``, an empty path or key, an unreadable VALUE, its path
        goes through a value that is not a mapping or a list, or an index that is not
        in its list.
    """
    if not isinstance(raw, Mapping):
        raise ConfigError(f"{_TOP}: must be a mapping, got {_show(raw)}")
    items: Sequence[str] = (overrides,) if isinstance(overrides, str) else overrides
    result: dict[str, Any] = _plain(raw)
    for item in items:
        keys, value = _parse_override(item)
        _set_path(result, keys, value, item)
    return result


# --------------------------------------------------------------------------- tuning


def tune_config(cfg: TuneConfig | str | os.PathLike[str], *, overrides: Sequence[str] = (),
                **kwargs: Any) -> TuneResult:
    """:func:`tune` for a config: a validated one or a YAML file, as ``optune tune`` reads it.

    Parameters
    ----------
    cfg : TuneConfig or str or os.PathLike
        A config from :func:`load_config` / :func:`parse_config`, or the path of a YAML
        file (read with :func:`load_config`).
    overrides : sequence of str, optional
        ``PATH=VALUE`` overrides for a file (``optune tune --set``), e.g.
        ``["plant.delay=0.5"]``; with a TuneConfig they are applied to its ``raw`` mapping
        (or to :meth:`TuneConfig.to_dict` when it has none).
    **kwargs
        Passed to :func:`optune.tuning.tune` (``cache``, ``progress``, ...).

    Returns
    -------
    TuneResult

    Raises
    ------
    ConfigError
        If the file or an override is invalid.
    """
    if not isinstance(cfg, TuneConfig):
        cfg = load_config(cfg, overrides)
    elif overrides:
        cfg = parse_config(apply_overrides(cfg.raw or cfg.to_dict(), overrides))
    from ..tuning import tune

    return tune(cfg.plant, cfg.spec(), **kwargs)
