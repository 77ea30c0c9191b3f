"""What to optimise: the vocabularies, the constraints and the tuning specification.

One place for each word of the problem (criteria, scenarios, structures, baseline rules,
Padé orders) and one table of what each field allows (:data:`FIELDS`): its Python name,
its YAML path and its rule. :class:`TuneSpec` and :class:`Constraints` validate against
the table on construction and raise :class:`~optune.errors.ParameterError` naming the
field (``b: must be in [0, 1], got -3``); the YAML layer (:mod:`optune.io.config`) reads
the same table with :data:`YAML` naming and reports a :class:`~optune.errors.ConfigError`
naming the YAML path (``controller.setpoint_weights.b: must be in [0, 1], got 2``).

:func:`check_field` validates one value for one field; the cross-field rules
(:func:`check_weights`, :func:`check_filter`, :func:`check_setpoint_weight`,
:func:`check_gain_bounds`) and the whole specification (:func:`check_spec`) are written
here once, and name their fields through the same table.

The plant is in the table too (``plant.type`` and each type's keys, :data:`PLANT_KEYS`):
:func:`check_plant` reads a plant mapping (``plant:`` of a config, an item of
``plants:``) with the table's rules, then builds the plant class
(:mod:`optune.model.plants`), whose own refusals (an improper or unstable transfer
function) are named by the same path (``plant.den: unstable pole at s = 0.5; ...``).
:meth:`TuneSpec.horizon_for` and :meth:`TuneSpec.check_plant` take any plant.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from types import MappingProxyType
from typing import Any

from .errors import NUMBER_RULES, ConfigError, ParameterError, require_number
from .model.controller import PID, Structure
from .model.discrete import ANTI_WINDUP, DISCRETISATIONS, RULE, TUNE, Implementation
from .model.forms import TIME_UNITS
from .model.pade import MAX_ORDER
from .model.plants import (
    FOPTD,
    IPTD,
    SOPTD,
    Plant,
    PlantBox,
    RationalPlant,
    is_plant,
)
from .model.plants import KINDS as PLANT_KINDS
from .validation import (
    check_choice,
    check_finite,
    check_keys,
    check_limits,
    check_number,
    check_optional_number,
    show_value,
)

__all__ = [
    "CONSTRAINT", "CONSTRAINTS", "Constraint", "SCOPES", "SENSES", "UNITS",
    "GRID_POINTS", "MAX_GRID_POINTS", "ROBUST_MODES", "UNCERTAIN", "Uncertainty",
    "AUTO_ORDERS", "BASELINE_NAMES", "IMPLEMENTATION_KEYS", "check_implementation",
    "CONSTRAINT_KEYS", "CRITERIA", "DEFAULT_FILTER_N", "FIELD",
    "FIELDS", "KINDS", "PADE_ORDER_MAX", "PYTHON", "RESPONSES", "SCENARIOS", "STRUCTURES", "YAML",
    "TIME_UNIT_NAMES", "Constraints", "DisplayUnits", "Field", "Naming", "TuneSpec",
    "PLANT_CLASSES", "PLANT_KEYS", "PLANT_OPTIONAL", "PLANT_SHAPES", "PLANT_TYPES",
    "ROBUST_TYPES", "check_field", "check_filter",
    "check_gain_bounds", "check_plant",
    "check_robust_plant", "check_setpoint_weight", "check_spec", "check_units",
    "check_weights", "field_named", "first_order", "gains_of", "plant_horizon",
    "setpoint_counts", "yaml_keys",
]

# ============================================================================ vocabularies
#: Baseline tuning rules a config may ask for (the registry of
#: :mod:`optune.rules.classic` serves exactly these).
BASELINE_NAMES: tuple[str, ...] = (
    "zn-pade", "zn-exact", "imc", "simc-tight", "simc-smooth", "simc-pid", "amigo",
    "cohen-coon", "tyreus-luyben", "itae-rovira", "itae-lopez",
)
#: Integral performance criteria.
CRITERIA: tuple[str, ...] = ("ise", "iae", "itae", "itse")
#: Responses simulated: a unit setpoint step, a unit load step at the plant input.
RESPONSES: tuple[str, ...] = ("setpoint", "disturbance")
#: Objective scenarios: one of the responses, or the weighted sum of both.
SCENARIOS: tuple[str, ...] = (*RESPONSES, "both")
#: Controller structures (``controller.type``).
STRUCTURES: tuple[str, ...] = tuple(s.value for s in Structure)
#: Largest Padé order accepted for ``model.pade_order``.
PADE_ORDER_MAX: int = MAX_ORDER
#: ``pade_order: auto``: the multi-start on Padé(2), Padé(6) if Padé(2) misses at the answer.
AUTO_ORDERS: tuple[int, ...] = (2, 6)
#: Filter factor N (tf = kd/(N kp)) of a PD/PID when no derivative filter is given.
DEFAULT_FILTER_N: float = 10.0
#: The objective over a set of plants: the nominal plant's, the worst over the set, or
#: the mean over the set's centre, vertices, extra plants and nominal plant.
ROBUST_MODES: tuple[str, ...] = ("nominal", "worst", "mean")
#: The uncertain plant parameters, YAML name -> :class:`~optune.model.plants.FOPTD`
#: attribute.
UNCERTAIN: Mapping[str, str] = MappingProxyType(
    {"gain": "k", "time_constant": "tau", "delay": "theta"})
#: Points per uncertain parameter of the box's grid (searched for the worst plant), by
#: default and at least.
GRID_POINTS: int = 5
#: Largest grid of a box: grid ** (uncertain parameters).
MAX_GRID_POINTS: int = 1000

#: The plant types (``plant.type``; :data:`optune.model.plants.KINDS`), the default first:
#: an absent ``type`` is ``foptd``, so a config of an FOPTD reads as it always did.
PLANT_TYPES: tuple[str, ...] = PLANT_KINDS
#: The plant class of each type.
PLANT_CLASSES: Mapping[str, type] = MappingProxyType(
    {"foptd": FOPTD, "soptd": SOPTD, "iptd": IPTD, "tf": RationalPlant})
#: Each type's keys under ``plant`` (the class's keyword names), in the order the messages
#: list them; each key is the field ``plant.<key>`` of :data:`FIELDS`.
PLANT_KEYS: Mapping[str, tuple[str, ...]] = MappingProxyType({
    "foptd": ("gain", "time_constant", "delay"),
    "soptd": ("gain", "time_constants", "natural_period", "damping", "delay"),
    "iptd": ("gain", "delay", "time_constant"),
    "tf": ("num", "den", "delay"),
})
#: The keys a type may leave out (or give as null: not given); the others are required.
PLANT_OPTIONAL: Mapping[str, tuple[str, ...]] = MappingProxyType({
    "soptd": ("time_constants", "natural_period", "damping"),
    "iptd": ("time_constant",),
})
#: A type given in one of several shapes: exactly one group of keys, all of that group.
PLANT_SHAPES: Mapping[str, tuple[tuple[str, ...], ...]] = MappingProxyType({
    "soptd": (("time_constants",), ("natural_period", "damping")),
})
#: The plant types robust tuning (``plant.uncertainty``, ``plants``) serves: every type.
ROBUST_TYPES: tuple[str, ...] = PLANT_TYPES

# ============================================================================ the constraints
#: A constraint's sense: an upper limit (``<=``) or a lower limit (``>=``).
SENSES: tuple[str, ...] = ("<=", ">=")
#: Where a constraint is measured: on the setpoint step (when it is simulated), on the
#: simulated responses (each, or the main one), on the exact frequency response.
SCOPES: tuple[str, ...] = ("setpoint", "response", "frequency")
#: A constraint's unit: ``%``, ``deg``, ``time`` (the problem's ``units.time``), ``u``
#: (plant-input units) or ``""`` (a ratio, a gain).
UNITS: tuple[str, ...] = ("%", "deg", "time", "u", "")


@dataclass(frozen=True)
class Constraint:
    """One closed-loop limit: what it bounds, how, in what unit, and how it is judged.

    Parameters
    ----------
    key : str
        The :class:`Constraints` field and the YAML key under ``constraints``.
    rule : str
        What a given limit must be (a key of :data:`~optune.errors.NUMBER_RULES`).
    sense : {"<=", ">="}
        The measured value must stay below (``<=``) or above (``>=``) the limit.
    symbol : str
        The quantity in the constraint's text (``M_s <= 1.6``).
    label : str
        The quantity in reports, tables and violation messages (``M_s = 1.7 > 1.6``).
    unit : str
        One of :data:`UNITS`.
    scope : str
        One of :data:`SCOPES`.
    tolerance : float
        What "meets the limit" allows on the exact delay: relative (``value <= limit (1 +
        tolerance)``, ``value >= limit (1 - tolerance)``) or, with ``relative`` False,
        absolute in the unit (``value <= limit + tolerance``).
    relative : bool
        The tolerance is relative.
    timed : bool
        The value is the time of a crossing (t_s: the last exit from the band; t_r: 10 %
        and 90 %): not smooth in the gains (finite differences, the timed back-off).
    named : bool
        Violation messages name the quantity (``M_s = 1.7 > 1.6``; the overshoot's reads
        ``1.2 % > 0 %``).
    figure : str
        For scope ``frequency``: the :class:`~optune.analysis.frequency.FrequencyMetrics`
        attribute that is its measure (``ms``, ``phase_margin``, ...).
    what : str
        What the limit is (the :class:`Constraints` documentation).
    """

    key: str
    rule: str
    sense: str
    symbol: str
    label: str
    unit: str
    scope: str
    tolerance: float = 1e-3
    relative: bool = True
    timed: bool = False
    named: bool = True
    figure: str = ""
    what: str = ""

    def __post_init__(self) -> None:
        if (self.scope == "frequency") != bool(self.figure):
            raise ParameterError(f"figure: a frequency constraint names its figure, no other "
                                 f"does, got {self.figure!r} for scope {self.scope}")
        for name, value, allowed in (("sense", self.sense, SENSES),
                                     ("scope", self.scope, SCOPES),
                                     ("unit", self.unit, UNITS),
                                     ("rule", self.rule, tuple(NUMBER_RULES))):
            if value not in allowed:
                raise ParameterError(f"{name}: must be one of {', '.join(allowed)}, "
                                     f"got {value!r}")

    @property
    def path(self) -> str:
        """The YAML path (``constraints.max_sensitivity``)."""
        return f"constraints.{self.key}"

    def unit_text(self, time_unit: str = "s") -> str:
        """The unit as printed after a number (`` %``, `` s``, ``""``)."""
        unit = time_unit if self.unit == "time" else self.unit
        return "" if unit in ("", "u") else f" {unit}"

    def text(self, limit: float, time_unit: str = "s") -> str:
        """The limit as the reports state it: ``M_s <= 1.6``, ``t_s <= 3 s``."""
        return f"{self.symbol} {self.sense} {limit:g}{self.unit_text(time_unit)}"


#: Every constraint, in the order of the YAML section, the messages, the verification's
#: checks and the NLP's rows. Everything about a constraint that is not a formula is here;
#: each layer keeps one table of its formulas by key (the measure and the excess in
#: :mod:`optune.analysis.verification`, the NLP's rows in :mod:`optune.tuning.nlp`, the
#: polish's rows in :mod:`optune.tuning.exact_polish`), and ``tests/test_constraints.py``
#: checks that every key has all of them.
CONSTRAINTS: tuple[Constraint, ...] = (
    Constraint("max_overshoot_pct", ">= 0", "<=", "overshoot", "overshoot", "%", "setpoint",
               tolerance=1e-3, relative=False, named=False,
               what="Largest setpoint-step overshoot in percent, >= 0."),
    Constraint("max_sensitivity", "> 1", "<=", "M_s", "M_s", "", "frequency", figure="ms",
               what="Largest peak sensitivity M_s = max |1/(1 + L(jw))|, > 1."),
    Constraint("max_control", "> 0", "<=", "|u|", "max |u|", "u", "response",
               what="Largest |u(t)| in plant-input units (over the horizon and the steady "
                    "state u tends to), > 0."),
    Constraint("max_settling_time", "> 0", "<=", "t_s", "t_s", "time", "response", timed=True,
               what="Largest settling time (2 %) in units.time, > 0."),
    Constraint("max_rise_time", "> 0", "<=", "t_r", "t_r", "time", "setpoint", timed=True,
               what="Largest 10-90 % rise time of the setpoint step in units.time, > 0."),
    Constraint("min_phase_margin", "in (0, 90)", ">=", "PM", "PM", "deg", "frequency",
               figure="phase_margin",
               what="Smallest phase margin in degrees, in (0, 90): the smallest over the "
                    "gain crossovers |L(jw)| = 1, on the exact delay."),
    Constraint("min_gain_margin", "> 1", ">=", "GM", "GM", "", "frequency",
               figure="gain_margin",
               what="Smallest gain margin as a ratio (not dB), > 1: the smallest 1/|L| over "
                    "the phase crossovers (L real negative)."),
    Constraint("min_delay_margin", "> 0", ">=", "DM", "DM", "time", "frequency",
               figure="delay_margin",
               what="Smallest delay margin in units.time, > 0: the extra dead time the loop "
                    "tolerates, min PM/w_gc over the gain crossovers."),
    Constraint("max_complementary_sensitivity", "> 1", "<=", "M_t", "M_t", "", "frequency",
               figure="mt",
               what="Largest peak complementary sensitivity M_t = max |L/(1 + L)|, > 1 "
                    "(with integral action |T(0)| = 1, so M_t >= 1 always; one rule for "
                    "every structure)."),
    Constraint("max_control_sensitivity", "> 0", "<=", "‖KS‖∞", "‖KS‖∞", "", "frequency",
               figure="ks",
               what="Largest peak control sensitivity ||KS||_inf = max |C/(1 + L)|, the "
                    "gain from measurement noise to u (plant-input per output units), > 0."),
)
#: The constraints by key.
CONSTRAINT: Mapping[str, Constraint] = MappingProxyType({c.key: c for c in CONSTRAINTS})
#: The constraints, in their YAML (and Python) names.
CONSTRAINT_KEYS: tuple[str, ...] = tuple(c.key for c in CONSTRAINTS)


#: The units of time a problem may be stated in (``units.time``, :attr:`TuneSpec.time_unit`).
TIME_UNIT_NAMES: tuple[str, ...] = tuple(TIME_UNITS)

# ============================================================================ the table
#: What a field's value may be (the ``kind`` of a :class:`Field`).
KINDS: tuple[str, ...] = ("number", "choice", "structure", "pade_order", "names", "pair",
                          "bounds", "flag", "count", "range", "uncertainty", "plants",
                          "numbers", "plant", "setting", "limits")


@dataclass(frozen=True)
class Field:
    """What one field of the specification allows, under its two names.

    Parameters
    ----------
    key : str
        The field's identifier: the :class:`TuneSpec` / :class:`Constraints` attribute,
        or ``weights.setpoint`` / ``weights.disturbance`` for the parts of ``weights``.
    path : str or None
        Its YAML path (``controller.setpoint_weights.b``); None = no YAML key.
    kind : str
        One of :data:`KINDS`: ``number`` (a finite number satisfying ``rule``),
        ``choice`` (one of ``choices``, case-insensitive), ``structure`` (a
        :class:`Structure` or its name), ``pade_order`` (1..PADE_ORDER_MAX or "auto"),
        ``names`` (a list of distinct ``choices``), ``pair`` (two numbers, the fields
        ``parts``), ``bounds`` (gain bounds, checked with the structure), ``flag``
        (True or False), ``count`` (an integer >= ``minimum``), ``numbers`` (a list of
        ``length`` finite numbers, each satisfying ``rule`` if given; its items are named
        ``NAME.i``), ``plant`` (a plant mapping, :func:`check_plant`).
    rule : str or None
        For ``number``: a key of :data:`~optune.errors.NUMBER_RULES` (``"> 0"``).
    choices : tuple of str
        For ``choice``, ``structure`` and ``names``: the allowed words.
    nullable : bool
        None (YAML ``null``) is an allowed value; messages say "or null".
    optional : bool
        None means "not given" (another rule decides, e.g. ``tf`` or ``filter_n``);
        messages do not offer it.
    default : object
        The value when the field is not given (``TuneSpec``'s and the YAML layer's).
    name : str
        The field's name in Python messages; defaults to ``key``.
    parts : tuple of str
        For ``pair``: the keys of its two fields.
    minimum : int or None
        For ``count``.
    length : int or None
        For ``numbers``: the number of items (None: any, at least one).
    what : str
        What the value is, for the message of a required key left out
        (``plant.delay: required (a time in units.time (s by default), >= 0), got nothing``).
    """

    key: str
    path: str | None
    kind: str
    rule: str | None = None
    choices: tuple[str, ...] = ()
    nullable: bool = False
    optional: bool = False
    default: Any = None
    name: str = ""
    parts: tuple[str, ...] = ()
    minimum: int | None = None
    length: int | None = None
    what: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ParameterError(f"kind: must be one of {', '.join(KINDS)}, got {self.kind!r}")
        if (self.kind == "number" or (self.kind == "numbers" and self.rule is not None)) \
                and self.rule not in NUMBER_RULES:
            raise ParameterError(
                f"rule: must be one of {', '.join(NUMBER_RULES)}, got {self.rule!r}")
        if not self.name:
            object.__setattr__(self, "name", self.key)


#: Every field of :class:`TuneSpec`, :class:`Constraints` and :class:`DisplayUnits`: its
#: Python name, its YAML
#: path and what it allows. In YAML order: the keys under a YAML section, in the order the
#: messages list them, are read off this table (:func:`yaml_keys`).
FIELDS: tuple[Field, ...] = (
    Field("structure", "controller.type", "structure", choices=STRUCTURES,
          default=Structure.PID),
    Field("tf", "controller.derivative_filter", "number", rule="> 0", optional=True),
    Field("filter_n", "controller.derivative_filter.n", "number", rule="> 0", optional=True),
    Field("b", "controller.setpoint_weights.b", "setting", rule="in [0, 1]", choices=(TUNE,),
          default=1.0),
    Field("c", "controller.setpoint_weights.c", "setting", rule="in [0, 1]", choices=(TUNE,),
          default=1.0),
    # the controller as it runs (optune.model.discrete.Implementation)
    Field("sample_time", "controller.sample_time", "number", rule="> 0", nullable=True),
    Field("discretisation", "controller.discretisation", "choice", choices=DISCRETISATIONS,
          default=DISCRETISATIONS[0]),
    Field("output_limits", "controller.output_limits", "limits", nullable=True),
    Field("anti_windup", "controller.anti_windup", "choice", choices=ANTI_WINDUP,
          default=ANTI_WINDUP[0]),
    Field("tracking_time", "controller.tracking_time", "setting", rule="> 0",
          choices=(RULE, TUNE), default=RULE),
    Field("criterion", "objective.criterion", "choice", choices=CRITERIA, default="itae"),
    Field("scenario", "objective.scenario", "choice", choices=SCENARIOS, default="setpoint"),
    Field("horizon", "objective.horizon", "number", rule="> 0", nullable=True),
    Field("setpoint_step", "objective.setpoint_step", "number", rule="> 0", default=1.0),
    Field("load_step", "objective.load_step", "number", rule="> 0", default=1.0),
    Field("weights", "objective.weights", "pair", parts=("weights.setpoint",
                                                         "weights.disturbance"),
          default=(0.5, 0.5)),
    Field("weights.setpoint", "objective.weights.setpoint", "number", rule=">= 0",
          default=0.5, name="weights[0] (setpoint)"),
    Field("weights.disturbance", "objective.weights.disturbance", "number", rule=">= 0",
          default=0.5, name="weights[1] (disturbance)"),
    *(Field(c.key, c.path, "number", rule=c.rule, nullable=True, name=c.path)
      for c in CONSTRAINTS),
    Field("pade_order", "model.pade_order", "pade_order", default="auto"),
    Field("baselines", "baselines", "names", choices=BASELINE_NAMES, nullable=True),
    Field("robust", "objective.robust", "choice", choices=ROBUST_MODES, default="nominal"),
    # the plant (check_plant): its type and each type's keys (PLANT_KEYS); the Python
    # names are the plant classes' keywords
    Field("plant", "plant", "plant"),
    Field("plant.type", "plant.type", "choice", choices=PLANT_TYPES, default=PLANT_TYPES[0],
          name="type"),
    Field("plant.gain", "plant.gain", "number", rule="non-zero", name="gain",
          what="gain k, non-zero"),
    Field("plant.time_constant", "plant.time_constant", "number", rule="> 0",
          name="time_constant", what="a time in units.time (s by default), > 0"),
    Field("plant.delay", "plant.delay", "number", rule=">= 0", name="delay",
          what="a time in units.time (s by default), >= 0"),
    Field("plant.time_constants", "plant.time_constants", "numbers", rule="> 0", length=2,
          name="time_constants", what="two lags [tau1, tau2] in units.time (s by default), > 0"),
    Field("plant.natural_period", "plant.natural_period", "number", rule="> 0",
          name="natural_period", what="tau0 in units.time (s by default), > 0"),
    Field("plant.damping", "plant.damping", "number", rule="> 0", name="damping",
          what="zeta, > 0"),
    Field("plant.num", "plant.num", "numbers", name="num",
          what="numerator coefficients, descending powers of s"),
    Field("plant.den", "plant.den", "numbers", name="den",
          what="denominator coefficients, descending powers of s"),
    Field("uncertainty", "plant.uncertainty", "uncertainty", optional=True),
    Field("uncertainty.gain", "plant.uncertainty.gain", "range", optional=True),
    Field("uncertainty.time_constant", "plant.uncertainty.time_constant", "range",
          optional=True),
    Field("uncertainty.delay", "plant.uncertainty.delay", "range", optional=True),
    Field("uncertainty.grid", "plant.uncertainty.grid", "count", minimum=GRID_POINTS,
          default=GRID_POINTS),
    Field("plants", "plants", "plants", default=()),
    # the unit of every time of the problem (TuneSpec.time_unit; the config's units.time)
    Field("time_unit", "units.time", "choice", choices=TIME_UNIT_NAMES, default="s"),
    # display only (DisplayUnits): the spans of the proportional band
    Field("units.output_span", "plant.units.output_span", "number", rule="> 0",
          nullable=True),
    Field("units.input_span", "plant.units.input_span", "number", rule="> 0", nullable=True),
    Field("gain_bounds", None, "bounds", optional=True),
    Field("polish", None, "flag", default=True),
    Field("n_steps", None, "count", minimum=100, default=300),
)
#: The fields by key.
FIELD: Mapping[str, Field] = MappingProxyType({f.key: f for f in FIELDS})
_BY_NAME: Mapping[str, Field] = MappingProxyType({f.name: f for f in FIELDS})


def field_named(name: str) -> Field | None:
    """The field whose Python name is ``name`` (None if there is none)."""
    return _BY_NAME.get(name)


def yaml_keys(section: str) -> tuple[str, ...]:
    """The keys directly under the YAML path ``section`` that name fields, in table order.

    ``yaml_keys("controller")`` is ``("type", "derivative_filter", "setpoint_weights")``;
    ``section=""`` gives the top-level keys of the table's fields.
    """
    prefix = f"{section}." if section else ""
    keys: list[str] = []
    for f in FIELDS:
        if f.path is None or not f.path.startswith(prefix) or f.path == section:
            continue
        key = f.path[len(prefix):].split(".", 1)[0]
        if key not in keys:
            keys.append(key)
    return tuple(keys)


@dataclass(frozen=True)
class Naming:
    """How messages name the fields, and the error they raise.

    Parameters
    ----------
    column : {"name", "path"}
        The :class:`Field` attribute that names a field (a field without a YAML path is
        named by its Python name).
    error : type
        :class:`~optune.errors.ParameterError` or a subclass.
    """

    column: str
    error: type[ParameterError]

    def __call__(self, key: str) -> str:
        """The name of field ``key`` in messages."""
        f = FIELD[key]
        return getattr(f, self.column) or f.name


#: The Python API: field names, :class:`~optune.errors.ParameterError`.
PYTHON = Naming("name", ParameterError)
#: The YAML layer: YAML paths, :class:`~optune.errors.ConfigError`.
YAML = Naming("path", ConfigError)


def check_field(key: str, value: Any, names: Naming = PYTHON, *, written: bool = False) -> Any:
    """``value`` checked (and normalised) against what field ``key`` allows.

    Parameters
    ----------
    key : str
        A key of :data:`FIELD`.
    value : object
        The given value.
    names : Naming, optional
        :data:`PYTHON` (default) or :data:`YAML`.
    written : bool, optional
        The value was written out (a YAML key given as ``null``): None then counts as a
        value, refused unless the field is nullable. Otherwise None for an optional field
        means "not given" (a Python keyword left at its default).

    Returns
    -------
    object
        The value as the specification keeps it: a float, a lower-case word, a
        :class:`Structure`, an int or "auto", a tuple of names, a (float, float) pair;
        None for an absent optional or a null nullable field.

    Raises
    ------
    ParameterError
        Of class ``names.error``: ``NAME: must be ..., got VALUE`` naming the field as
        ``names`` does.
    """
    return _check_value(FIELD[key], value, names(key), names, written=written)


def _check_value(f: Field, value: Any, name: str, names: Naming, *,
                 written: bool = False) -> Any:
    """``value`` checked against what field ``f`` allows, named ``name`` in messages (of
    class ``names.error``; ``names`` names the fields of the kinds made of fields)."""
    error = names.error
    if value is None and (f.nullable or (f.optional and not written)):
        return None
    if f.kind == "number":
        if f.nullable:
            return check_optional_number(value, name, str(f.rule), error)
        return check_number(value, name, str(f.rule), error)
    if f.kind == "choice":
        return check_choice(value, name, f.choices, error)
    if f.kind == "structure":
        if isinstance(value, Structure):
            return value
        return Structure(check_choice(value, name, f.choices, error))
    if f.kind == "pade_order":
        if isinstance(value, str) and value.strip().lower() == "auto":
            return "auto"
        if (isinstance(value, numbers.Integral) and not isinstance(value, bool)
                and 1 <= int(value) <= PADE_ORDER_MAX):
            return int(value)
        raise error(f"{name}: must be an integer 1..{PADE_ORDER_MAX} or 'auto', "
                    f"got {show_value(value)}")
    if f.kind == "names":
        if isinstance(value, str) or not isinstance(value, Sequence):
            raise error(f"{name}: must be a list of names (or null for all that apply), "
                        f"got {show_value(value)}")
        chosen: list[str] = []
        for i, item in enumerate(value):
            word = check_choice(item, f"{name}[{i}]", f.choices, error)
            if word in chosen:
                raise error(f"{name}[{i}]: must not repeat a name, got {show_value(item)} again")
            chosen.append(word)
        return tuple(chosen)
    if f.kind == "pair":
        if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
            raise error(f"{name}: must be (setpoint, disturbance), got {value!r}")
        first, second = (check_field(part, v, names) for part, v in zip(f.parts, value,
                                                                        strict=True))
        check_weights(first, second, names, shown=repr(value))
        return first, second
    if f.kind == "flag":
        if not isinstance(value, bool):
            raise error(f"{name}: must be True or False, got {value!r}")
        return value
    if f.kind == "count":
        if not (isinstance(value, int) and value >= int(f.minimum or 0)):
            raise error(f"{name}: must be an integer >= {f.minimum}, got {value!r}")
        return value
    if f.kind == "range":
        return _check_range(value, name, error)
    if f.kind == "uncertainty":
        return _check_uncertainty(value, names)
    if f.kind == "plants":
        return _check_plants(value, name, error)
    if f.kind == "numbers":
        return _check_numbers(value, name, f.rule, f.length, error)
    if f.kind == "plant":
        if is_plant(value):
            return value
        return check_plant(value, name, error)
    if f.kind == "setting":
        if isinstance(value, str) and value.strip().lower() in f.choices:
            return value.strip().lower()
        alts = [f"a number {f.rule}", *(repr(w) for w in f.choices)]
        words = ", ".join(alts[:-1]) + " or " + alts[-1]
        try:
            x = (math.nan if isinstance(value, bool) or not isinstance(value, numbers.Real)
                 else float(value))
        except OverflowError:       # an integer beyond the floats
            x = math.nan
        if not (math.isfinite(x) and NUMBER_RULES[str(f.rule)](x)):
            raise error(f"{name}: must be {words}, got {show_value(value)}")
        return x
    if f.kind == "limits":
        return check_limits(value, name, error)
    raise TypeError(f"{f.key}: a {f.kind} field depends on other fields; "
                    "check it with its rule (check_gain_bounds)")


def _check_range(value: Any, name: str, error: type[ParameterError]
                 ) -> float | tuple[float, float]:
    """An uncertainty of one parameter: a relative +- r, 0 <= r < 1, or an absolute
    [lo, hi] with lo <= hi (checked against the nominal value by
    :meth:`Uncertainty.box`)."""
    allowed = "a relative +- in [0, 1) or an absolute [lo, hi]"
    if isinstance(value, (str, bytes, bool)) or value is None:
        raise error(f"{name}: must be {allowed}, got {show_value(value)}")
    if isinstance(value, numbers.Real):
        r = check_finite(value, name, error=error)
        if not 0.0 <= r < 1.0:
            raise error(f"{name}: must be {allowed}, got {show_value(value)}")
        return r
    if not hasattr(value, "__len__") or len(value) != 2:
        raise error(f"{name}: must be {allowed}, got {show_value(value)}")
    lo, hi = (check_finite(v, f"{name}[{i}]", error=error) for i, v in enumerate(value))
    if not lo <= hi:
        raise error(f"{name}: an absolute range must have lo <= hi, got [{lo:g}, {hi:g}]")
    return (lo, hi)


def _check_uncertainty(value: Any, names: Naming) -> Uncertainty:
    """An :class:`Uncertainty` (or a mapping of its fields)."""
    if isinstance(value, Uncertainty):
        return value
    if not isinstance(value, Mapping):
        raise names.error(f"{names('uncertainty')}: must be a mapping of the plant's numeric "
                          f"fields (and grid), got {show_value(value)}")
    unknown = [k for k in value if not isinstance(k, str)
               or not (k == "grid" or k in UNCERTAIN or _field_key(k))]
    lists = [k for k in unknown if k in ("time_constants", "num", "den")]
    if lists:
        raise names.error(f"{names('uncertainty')}.{lists[0]}: a list; give its items by "
                          f"index ({lists[0]}.0, {lists[0]}.1, ...)")
    if unknown:
        raise names.error(f"{names('uncertainty')}: unknown key {show_value(unknown[0])}; "
                          f"valid keys are {_uncertainty_keys()}")
    return Uncertainty(**dict(value), names=names)


def _check_plants(value: Any, name: str, error: type[ParameterError]) -> tuple[Plant, ...]:
    """Extra plants (operating points): plants, or mappings of a plant's keys
    (:func:`check_plant`; without ``type``, of an FOPTD); that they are of the nominal's
    class is :func:`check_robust_plant`'s."""
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence):
        raise error(f"{name}: must be a list of plants (each a mapping of the plant's keys), "
                    f"got {show_value(value)}")
    out = []
    for i, item in enumerate(value):
        where = f"{name}[{i}]"
        if is_plant(item):
            out.append(item)
            continue
        if not isinstance(item, Mapping):
            raise error(f"{where}: must be a plant (a mapping of the plant's keys), "
                        f"got {show_value(item)}")
        out.append(check_plant(item, where, error))
    return tuple(out)


def _check_numbers(value: Any, name: str, rule: str | None, length: int | None,
                   error: type[ParameterError]) -> tuple[float, ...]:
    """A list of ``length`` finite numbers (any length >= 1 for None), each satisfying
    ``rule`` if given; item ``i`` is named ``NAME.i``."""
    allowed = (f"a list of {length} numbers" if length else "a list of numbers") + \
        (f" {rule}" if rule else "")
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence):
        raise error(f"{name}: must be {allowed}, got {show_value(value)}")
    if not value or (length is not None and len(value) != length):
        raise error(f"{name}: must be {allowed}, got {len(value)} "
                    f"number{'s' if len(value) != 1 else ''}")
    if rule is None:
        return tuple(check_finite(v, f"{name}.{i}", error=error) for i, v in enumerate(value))
    return tuple(check_number(v, f"{name}.{i}", rule, error) for i, v in enumerate(value))


def _other_types(keys: Sequence[Any], kind: str) -> str:
    """`` (time_constants is a key of type soptd: give type: soptd)`` for unknown keys
    that another plant type has."""
    for key in keys:
        others = [t for t in PLANT_TYPES if t != kind and key in PLANT_KEYS[t]]
        if others:
            return (f" ({key} is a key of type {' or '.join(others)}: give "
                    f"type: {others[0]})")
    return ""


def check_plant(value: Any, where: str = "plant", error: type[ParameterError] = ConfigError,
                *, types: Sequence[str] = PLANT_TYPES,
                siblings: Sequence[str] = ()) -> Plant:
    """The plant of a mapping in the YAML names (``plant:`` of a config, an item of
    ``plants:``), checked against the table and built.

    Parameters
    ----------
    value : Mapping
        ``type`` (optional, default ``foptd``) and the type's keys (:data:`PLANT_KEYS`).
    where : str
        Its path in messages (``plant``, ``plants[0]``); a key is ``WHERE.key``.
    error : type
        The exception raised (:class:`~optune.errors.ConfigError` for a config).
    types : sequence of str
        The types allowed here (every type by default).
    siblings : sequence of str
        Other keys of the mapping that are not the plant's (a config's ``plant`` section
        holds ``uncertainty`` and ``units``).

    Returns
    -------
    FOPTD, SOPTD, IPTD or RationalPlant

    Raises
    ------
    ParameterError
        Of class ``error``, one line naming ``WHERE.key``: an unknown type, a key the type
        does not have (with the type's keys), a required key left out, a value against
        the key's rule, or the plant class's refusal of the whole (an improper or
        unstable transfer function, a zero at s = 0, both SOPTD shapes).
    """
    if not isinstance(value, Mapping):
        raise error(f"{where}: must be a mapping, got {show_value(value)}")
    kind = PLANT_TYPES[0]
    if "type" in value:
        kind = check_choice(value["type"], f"{where}.type", PLANT_TYPES, error)
    if kind not in types:
        raise error(f"{where}.type: must be one of {', '.join(types)} here, got {kind}")
    keys = PLANT_KEYS[kind]
    allowed = (*keys, *siblings, "type")
    unknown = [k for k in value if k not in allowed and k not in siblings]
    if unknown:
        listed = "valid keys are" if kind == PLANT_TYPES[0] else f"valid keys for type {kind} are"
        check_keys({k: None for k in unknown}, where, allowed, error, listed=listed,
                   hint=_other_types(unknown, kind))
    optional = PLANT_OPTIONAL.get(kind, ())
    given = {k: value[k] for k in keys if k in value and not (k in optional
                                                              and value[k] is None)}
    for key in keys:       # every required key first, then the values
        if key not in optional and key not in given:
            raise error(f"{where}.{key}: required ({FIELD[f'plant.{key}'].what}), got nothing")
    groups = PLANT_SHAPES.get(kind, ())
    if groups:
        touched = [g for g in groups if any(k in given for k in g)]
        if len(touched) > 1:
            raise error(f"{where}: give {' or '.join(' and '.join(g) for g in groups)}, "
                        f"not both, got {', '.join(k for g in touched for k in g if k in given)}")
        if not touched:
            first = groups[0][0]
            raise error(f"{where}.{first}: required ({FIELD[f'plant.{first}'].what}; or "
                        f"{' or '.join(' and '.join(g) for g in groups[1:])}), got nothing")
        for k in touched[0]:
            if k not in given:
                raise error(f"{where}.{k}: required with "
                            f"{' and '.join(j for j in touched[0] if j in given)} "
                            f"({FIELD[f'plant.{k}'].what}), got nothing")
    names = Naming("path", error)
    checked = {k: _check_value(FIELD[f"plant.{k}"], v, f"{where}.{k}", names, written=True)
               for k, v in given.items()}
    try:
        return PLANT_CLASSES[kind](**checked)
    except ParameterError as exc:   # the class names its keyword: the key under WHERE
        raise error(f"{where}.{exc}") from None


def check_robust_plant(plant: Plant, uncertainty: Any, plants: Sequence[Any],
                       names: Naming | None = None) -> None:
    """Refuse extra plants (operating points) that are not of the nominal ``plant``'s class
    and family (:meth:`~optune.model.plants.Plant.family`: the tuner solves every plant of
    the set in one NLP of the nominal's form). Every class serves robust tuning
    (:data:`ROBUST_TYPES`); ``uncertainty`` is checked against the plant by
    :meth:`Uncertainty.box`.

    Raises
    ------
    ParameterError
        Of class ``names.error``: ``plants[0]: must be a plant of the nominal's type soptd
        (...), got type foptd`` (``plants[0]`` from a config too), or the same for another
        order, integrator or feedthrough of a transfer function.
    """
    names = PYTHON if names is None else names
    family = plant.family()
    for i, q in enumerate(plants):
        if not is_plant(q):
            continue
        where = f"{names('plants')}[{i}]"
        if q.kind != plant.kind:
            raise names.error(f"{where}: must be a plant of the nominal's type {plant.kind} "
                              f"(extra plants share its class), got type {q.kind}")
        if q.family() != family:
            raise names.error(
                f"{where}: must have the nominal's order {plant.order}, "
                f"{'an' if plant.integrating else 'no'} integrator and "
                f"{'a' if family[3] else 'no'} feedthrough (extra plants share its "
                f"form), got {q.describe()}")


# ============================================================================ cross-field rules
def check_weights(setpoint: float, disturbance: float, names: Naming = PYTHON, *,
                  shown: str) -> None:
    """The two scenario weights (each already checked) are not both 0; ``shown`` renders
    the given pair in the caller's form."""
    if setpoint == 0.0 and disturbance == 0.0:
        raise names.error(f"{names('weights')}: must not both be 0, got {shown}")


def check_filter(tf: Any, filter_n: Any, names: Naming = PYTHON, *,
                 default_n: float | None = None) -> tuple[float | None, float | None]:
    """The derivative filter of a PD/PID: exactly one of ``tf`` and ``filter_n``.

    A given ``tf`` takes precedence (``filter_n`` becomes None); with neither, the filter
    factor is ``default_n`` if given, else the filter is refused.

    Returns
    -------
    (tf, filter_n) : (float, None) or (None, float)
    """
    if tf is not None:
        return check_field("tf", tf, names), None
    if filter_n is not None:
        return None, check_field("filter_n", filter_n, names)
    if default_n is not None:
        return None, float(default_n)
    raise names.error(f"{names('tf')}: must be a time constant > 0 (in units.time, s by "
                      "default) or {n: N}, got neither tf nor filter_n")


def setpoint_counts(scenario: str, constraints: Constraints) -> bool:
    """True if the setpoint response is needed: in the objective, or for a limit measured
    on it (scope ``setpoint``: the overshoot, the rise time)."""
    return scenario != "disturbance" or any(c.scope == "setpoint"
                                            for c, _ in constraints.given())


def check_setpoint_weight(structure: Structure, b: float, counts: bool,
                          names: Naming = PYTHON) -> None:
    """Refuse b = 0 without integral action when the setpoint step counts (``counts``):
    u = -kp y (+ derivative), so the output never moves towards the setpoint."""
    if not structure.has_i and b == 0.0 and counts:
        raise names.error(
            f"{names('b')}: must be > 0 for a {structure.value.upper()} controller when the "
            "setpoint step counts (objective or overshoot/rise-time limit): without "
            "integral action and with b = 0 the output never moves towards the setpoint")


def gains_of(structure: Structure) -> tuple[str, ...]:
    """The structure's gains in the solver's order: kp, then ki and kd if present."""
    return ("kp",) + (("ki",) if structure.has_i else ()) + (("kd",) if structure.has_d else ())


def check_gain_bounds(bounds: Any, structure: Structure) -> dict[str, tuple[float, float]]:
    """``gain_bounds`` (Python only) as {gain: (lo, hi)} of finite floats, lo < hi, gains
    of the structure only."""
    if not isinstance(bounds, dict):
        raise ParameterError(
            f"gain_bounds: must be a dict {{gain: (lo, hi)}}, got {type(bounds).__name__}")
    out: dict[str, tuple[float, float]] = {}
    names = gains_of(structure)
    for n, pair in bounds.items():
        if n not in names:
            raise ParameterError(
                f"gain_bounds: keys must be among {', '.join(names)} for a "
                f"{structure.value.upper()}, got {n!r}")
        if isinstance(pair, (str, bytes)) or not hasattr(pair, "__len__") or len(pair) != 2:
            raise ParameterError(f"gain_bounds.{n}: must be (lo, hi), got {pair!r}")
        lo = require_number(f"gain_bounds.{n}[0]", pair[0])
        hi = require_number(f"gain_bounds.{n}[1]", pair[1])
        if not lo < hi:
            raise ParameterError(f"gain_bounds.{n}: must have lo < hi, got {pair!r}")
        out[n] = (lo, hi)
    return out


def check_spec(values: Mapping[str, Any], names: Naming = PYTHON) -> dict[str, Any]:
    """The fields of a :class:`TuneSpec` checked field by field, then across fields.

    Parameters
    ----------
    values : Mapping
        Field name -> given value; a missing field takes its default.
    names : Naming, optional
        :data:`PYTHON` (TuneSpec) or :data:`YAML` (a config's spec, named by YAML path).

    Returns
    -------
    dict
        Every field, normalised (the derivative filter of a PD/PID resolved by
        :func:`check_filter`).

    Raises
    ------
    ParameterError
        Of class ``names.error``, for the first field (or combination) not allowed.
    """
    def given(key: str) -> Any:
        return values.get(key, FIELD[key].default)

    out: dict[str, Any] = {}
    structure = out["structure"] = check_field("structure", given("structure"), names)
    constraints = values.get("constraints", Constraints())
    if not isinstance(constraints, Constraints):
        raise names.error(
            f"constraints: must be a Constraints, got {type(constraints).__name__}")
    out["constraints"] = constraints
    for key in ("weights", "b", "c", "tf", "filter_n", "horizon", "polish", "baselines"):
        out[key] = check_field(key, given(key), names)
    bounds = given("gain_bounds")
    out["gain_bounds"] = None if bounds is None else check_gain_bounds(bounds, structure)
    for key in ("criterion", "scenario", "pade_order"):
        out[key] = check_field(key, given(key), names)
    if structure.has_d:
        out["tf"], out["filter_n"] = check_filter(out["tf"], out["filter_n"], names,
                                                  default_n=DEFAULT_FILTER_N)
    if out["b"] != TUNE:
        check_setpoint_weight(structure, out["b"],
                              setpoint_counts(out["scenario"], constraints), names)
    out["n_steps"] = check_field("n_steps", given("n_steps"), names)
    for key in ("robust", "uncertainty", "plants", "time_unit", *IMPLEMENTATION_KEYS,
                "setpoint_step", "load_step"):
        out[key] = check_field(key, given(key), names)
    check_implementation(out, names)
    return out


#: The fields of :attr:`TuneSpec.implementation` (the ``controller`` keys of the
#: controller as it runs).
IMPLEMENTATION_KEYS: tuple[str, ...] = ("sample_time", "discretisation", "output_limits",
                                        "anti_windup", "tracking_time")


def check_implementation(values: Mapping[str, Any], names: Naming = PYTHON) -> None:
    """The cross-field rules of the controller as deployed (each field already checked).

    Refused: a setpoint weight to ``tune``, or output limits, on a continuous controller
    (``sample_time`` null: such a loop is simulated by
    :func:`optune.analysis.deployed.simulate_deployed` but not tuned).
    """
    sampled = values.get("sample_time") is not None
    if not sampled:
        for key in ("b", "c"):
            if values.get(key) == TUNE:
                raise names.error(f"{names(key)}: 'tune' needs {names('sample_time')} (a "
                                  "sampled controller); a continuous one takes a number in "
                                  "[0, 1]")
        if values.get("output_limits") is not None:
            raise names.error(f"{names('output_limits')}: needs {names('sample_time')} (the "
                              "controller as deployed is tuned sampled; give the PLC's scan "
                              "time)")


# ============================================================================ the spec

def _field_key(key: str) -> bool:
    """True if ``key`` names a numeric field of some plant class (``gain``,
    ``time_constants.0``, ``num.1``): a key of :data:`PLANT_KEYS`, a list's item by index."""
    base, dot, index = key.partition(".")
    lists = {"time_constants", "num", "den"}
    if not any(base in keys for keys in PLANT_KEYS.values()):
        return False
    if not dot:
        return base not in lists
    return base in lists and index.isdigit() and str(int(index)) == index


def _uncertainty_keys(plant: Plant | None = None) -> str:
    """The keys ``plant.uncertainty`` takes (of ``plant``'s class; of any class)."""
    if plant is not None:
        return ", ".join((*plant.fields(), "grid"))
    return "the numeric fields of the plant's type (gain, time_constant, delay; " \
        "time_constants.0, natural_period, damping, num.0, den.1, ...) and grid"


@dataclass(frozen=True, init=False)
class Uncertainty:
    """How far the real plant may be from the model: an interval per numeric field.

    Parameters
    ----------
    gain, time_constant, delay : float, (float, float) or None
        A relative +- r (0 <= r < 1: the parameter in [x (1 - r), x (1 + r)] of the
        nominal value x, by magnitude for a negative value), an absolute [lo, hi] (in the
        parameter's units, containing the nominal value) or None (certain).
    grid : int
        Points per uncertain parameter of the grid searched for the worst plant, >= 5;
        the grid has at most :data:`MAX_GRID_POINTS` plants.
    **others : float, (float, float) or None
        The same for any other numeric field of a plant class by its path
        (:meth:`~optune.model.plants.Plant.fields`: ``time_constants.0``,
        ``natural_period``, ``damping``, ``num.1``, ``den.2``; ``gain``, ``delay`` and an
        IPTD's ``time_constant`` as above). Which fields the plant has is checked by
        :meth:`box`.

    Raises
    ------
    ParameterError
        ``uncertainty.<name>: ...`` (``plant.uncertainty.<name>`` from a config) for a
        value that is not allowed, or a key that is no plant's field; :meth:`box` checks
        the keys and intervals against the plant.
    """

    gain: float | tuple[float, float] | None
    time_constant: float | tuple[float, float] | None
    delay: float | tuple[float, float] | None
    grid: int
    others: tuple[tuple[str, float | tuple[float, float]], ...]

    def __init__(self, gain: float | Sequence[float] | None = None,
                 time_constant: float | Sequence[float] | None = None,
                 delay: float | Sequence[float] | None = None, grid: int = GRID_POINTS, *,
                 names: Naming | None = None, **others: float | Sequence[float] | None
                 ) -> None:
        names = PYTHON if names is None else names
        given = {"gain": gain, "time_constant": time_constant, "delay": delay}
        for key, value in given.items():
            object.__setattr__(self, key,
                               check_field(f"uncertainty.{key}", value, names))
        extra = []
        for key, value in others.items():
            where = f"{names('uncertainty')}.{key}"
            if not _field_key(key):
                raise names.error(f"{names('uncertainty')}: unknown key {show_value(key)}; "
                                  f"valid keys are {_uncertainty_keys()}")
            if value is not None:
                extra.append((key, _check_range(value, where, names.error)))
        object.__setattr__(self, "others", tuple(extra))
        object.__setattr__(self, "grid", check_field("uncertainty.grid", grid, names))
        m = len(self.uncertain)
        if self.grid ** m > MAX_GRID_POINTS:
            raise names.error(
                f"{names('uncertainty.grid')}: {self.grid} points per parameter over {m} "
                f"uncertain parameters make {self.grid ** m} plants, above the limit of "
                f"{MAX_GRID_POINTS}; use grid <= {int(MAX_GRID_POINTS ** (1 / m) + 1e-9)}")

    def given(self) -> dict[str, float | tuple[float, float]]:
        """Every given interval by its field path (``gain``, ``time_constant``,
        ``delay`` first, then the others as given)."""
        out: dict[str, float | tuple[float, float]] = {}
        for key in UNCERTAIN:
            v = getattr(self, key)
            if v is not None:
                out[key] = v
        out.update(self.others)
        return out

    @property
    def uncertain(self) -> tuple[str, ...]:
        """The parameters (field paths) with a non-degenerate interval."""
        return tuple(key for key, v in self.given().items()
                     if not (v == 0.0 or (isinstance(v, tuple) and v[0] == v[1])))

    def box(self, plant: Plant, names: Naming | None = None) -> PlantBox:
        """The box of plants around ``plant`` (its nominal model), of its class.

        Raises
        ------
        ParameterError
            A key that is not a numeric field of the plant's class (the message lists
            them) or an index out of range, an absolute range that does not contain the
            nominal value, a range whose end leaves the class (a time constant reaching
            0, a delay below 0), a range containing 0 where the class refuses 0 (a gain),
            or a corner of the box that leaves the class (an unstable transfer function:
            the corner named by its fields); named as ``names`` names the field.
        """
        names = PYTHON if names is None else names
        fields_ = plant.fields()
        ranges: dict[str, tuple[float, float]] = {}
        for key, v in self.given().items():
            where = f"{names('uncertainty')}.{key}"
            if key not in fields_:
                base, dot, _ = key.partition(".")
                items = [f for f in fields_ if f.partition(".")[0] == base and "." in f]
                if dot and items:
                    raise names.error(f"{where}: index out of range; type {plant.kind} has "
                                      f"{', '.join(items)}")
                raise names.error(f"{where}: not a numeric field of type {plant.kind}; "
                                  f"valid keys are {_uncertainty_keys(plant)}")
            x = fields_[key]
            if isinstance(v, tuple):
                lo, hi = v
                if not lo <= x <= hi:
                    raise names.error(f"{where}: the range [{lo:g}, {hi:g}] must contain the "
                                      f"nominal value {x:g}")
            else:
                lo, hi = x - v * abs(x), x + v * abs(x)
            rule = _FIELD_RULES.get(key.partition(".")[0])
            if rule == "non-zero" and lo <= 0.0 <= hi and lo < hi:
                raise names.error(f"{where}: the range [{lo:g}, {hi:g}] must not contain 0 "
                                  "(the loop would change sign)")
            unit = " s" if plant.is_time(key) else ""
            if rule == "> 0" and not lo > 0.0:
                raise names.error(f"{where}: the range must stay > 0{unit}, got lo = {lo:g}")
            if rule == ">= 0" and not lo >= 0.0:
                raise names.error(f"{where}: the range must stay >= 0{unit}, got lo = {lo:g}")
            ranges[key] = (lo, hi)
        top = names("uncertainty")
        try:
            return PlantBox(plant, ranges=ranges,
                            names=lambda path: top if path is None else f"{top}.{path}")
        except ParameterError as exc:   # a corner or a 0 inside a range the class refuses
            raise names.error(str(exc)) from None

    def to_dict(self) -> dict[str, Any]:
        """In the YAML names (absolute ranges as lists): ``gain``, ``time_constant`` and
        ``delay`` (null if certain) and ``grid``, as an FOPTD's always were; with other
        fields, the given ones and ``grid``."""
        def shown(v: Any) -> Any:
            return list(v) if isinstance(v, tuple) else v

        if self.others:
            out = {key: shown(v) for key, v in self.given().items()}
        else:
            out = {key: shown(getattr(self, key)) for key in UNCERTAIN}
        out["grid"] = self.grid
        return out


#: Each plant key's rule (``plant.<key>`` of :data:`FIELDS`): what an interval must keep.
_FIELD_RULES: Mapping[str, str | None] = MappingProxyType(
    {key: FIELD[f"plant.{key}"].rule for keys in PLANT_KEYS.values() for key in keys})

def check_units(time: Any, output_span: Any, input_span: Any, names: Naming = PYTHON
                ) -> tuple[str, float | None, float | None]:
    """The display units checked: (time, output_span, input_span) (:class:`DisplayUnits`).

    Raises
    ------
    ParameterError
        Of class ``names.error``, naming the field as ``names`` does: a time unit other
        than s, min or h, a span that is not a number > 0, one span without the other.
    """
    unit = check_field("time_unit", time, names)
    out_span = check_field("units.output_span", output_span, names)
    in_span = check_field("units.input_span", input_span, names)
    if (out_span is None) != (in_span is None):
        missing, given = (("input_span", "output_span") if in_span is None
                          else ("output_span", "input_span"))
        raise names.error(f"{names(f'units.{missing}')}: required with {given} (both spans "
                          "or neither), got nothing")
    return unit, out_span, in_span


@dataclass(frozen=True)
class DisplayUnits:
    """A config's units: its time unit and the spans of the proportional band.

    Parameters
    ----------
    time : {"s", "min", "h"}
        The unit of every time of the config (YAML ``units.time``): the config's
        :class:`TuneSpec` carries it as :attr:`TuneSpec.time_unit`, and every time of the
        result and the reports is in it.
    output_span, input_span : float, optional
        Ranges of the measurement (plant output) and of the controller output (plant
        input), both > 0 and given together: the proportional band uses them (display
        only); without them it assumes unit spans (YAML ``plant.units``).

    Raises
    ------
    ParameterError
        A time unit other than s, min or h, a span that is not a number > 0, or one span
        without the other.
    """

    time: str = "s"
    output_span: float | None = None
    input_span: float | None = None

    def __post_init__(self) -> None:
        values = check_units(self.time, self.output_span, self.input_span)
        for key, value in zip(("time", "output_span", "input_span"), values, strict=True):
            object.__setattr__(self, key, value)

    def to_dict(self) -> dict[str, Any]:
        """``{"time": ..., "output_span": ..., "input_span": ...}``."""
        return {"time": self.time, "output_span": self.output_span,
                "input_span": self.input_span}


@dataclass(frozen=True)
class Constraints:
    """Closed-loop limits; ``None`` means no limit.

    One field per row of :data:`CONSTRAINTS`, in its order (the table says what each
    limit is, its rule, sense and unit); the field list is checked against the table
    when the module is imported.

    Parameters
    ----------
    max_overshoot_pct : float or None
        Largest setpoint-step overshoot in percent, >= 0.
    max_sensitivity : float or None
        Largest peak sensitivity Ms = max |1/(1 + L(jw))|, > 1.
    max_control : float or None
        Largest |u(t)| in plant-input units, > 0.
    max_settling_time : float or None
        Largest settling time in units.time, > 0.
    max_rise_time : float or None
        Largest rise time in units.time, > 0.
    min_phase_margin : float or None
        Smallest phase margin in degrees, in (0, 90) (the smallest over the crossovers).
    min_gain_margin : float or None
        Smallest gain margin as a ratio, > 1.
    min_delay_margin : float or None
        Smallest delay margin (PM/w_gc) in units.time, > 0.
    max_complementary_sensitivity : float or None
        Largest M_t = max |T(jw)|, > 1.
    max_control_sensitivity : float or None
        Largest ||KS||_inf = max |C(jw) S(jw)| (noise to u), > 0.

    Raises
    ------
    ParameterError
        If a value is not finite or out of range (the message names
        ``constraints.<field>``).
    """

    max_overshoot_pct: float | None = None
    max_sensitivity: float | None = None
    max_control: float | None = None
    max_settling_time: float | None = None
    max_rise_time: float | None = None
    min_phase_margin: float | None = None
    min_gain_margin: float | None = None
    min_delay_margin: float | None = None
    max_complementary_sensitivity: float | None = None
    max_control_sensitivity: float | None = None

    def __post_init__(self) -> None:
        for key in CONSTRAINT_KEYS:
            object.__setattr__(self, key, check_field(key, getattr(self, key)))

    def to_dict(self) -> dict[str, float | None]:
        """The constraints in the YAML key names."""
        return {key: getattr(self, key) for key in CONSTRAINT_KEYS}

    def given(self) -> tuple[tuple[Constraint, float], ...]:
        """(row of :data:`CONSTRAINTS`, limit) of every limit given, in table order."""
        return tuple((c, float(getattr(self, c.key))) for c in CONSTRAINTS
                     if getattr(self, c.key) is not None)

    def limit(self, key: str) -> float | None:
        """The limit of constraint ``key`` (None: no limit)."""
        return getattr(self, CONSTRAINT[key].key)


if tuple(f.name for f in fields(Constraints)) != CONSTRAINT_KEYS:  # pragma: no cover
    raise TypeError("Constraints: its fields must be the keys of CONSTRAINTS, in order")


@dataclass(frozen=True)
class TuneSpec:
    """What to optimise and under which constraints.

    Parameters
    ----------
    structure : Structure
        P, PI, PD or PID.
    criterion : {"ise", "iae", "itae", "itse"}
    scenario : {"setpoint", "disturbance", "both"}
        Unit setpoint step, unit load step at the plant input, or the weighted sum.
    weights : (float, float)
        (setpoint, disturbance) weights for "both".
    horizon : float or None
        Seconds; None = automatic (:func:`plant_horizon`: for an FOPTD
        :meth:`optune.model.plants.Plant.default_horizon`, at least the paper's 10 s for
        tau + theta ~ 1).
    tf : float or None
        Derivative filter time constant in seconds, > 0 (fixed) ...
    filter_n : float or None
        ... or filter factor N > 0 with tf = kd/(N kp). Exactly one for PD/PID: a
        given ``tf`` takes precedence (``filter_n`` becomes None), neither means N = 10.
    b, c : float or "tune"
        Setpoint weights, in [0, 1]; b > 0 for P/PD when the setpoint step counts.
        "tune" (a sampled controller): a decision variable in [0, 1].
    sample_time : float or None
        The controller's sample time Ts (in :attr:`time_unit`), > 0; None = continuous.
        With it the tuner optimises and verifies the controller as deployed
        (:attr:`implementation`, :func:`optune.tuning.deployed.deploy`); output limits
        and a setpoint weight to ``tune`` need it.
    discretisation : {"backward", "tustin"}
        Of the integral and the derivative filter of a sampled controller.
    output_limits : (float, float) or None
        The actuator range in the deviation variables of the step (u = 0 before it),
        lo < hi, lo <= 0 <= hi; None = unbounded.
    anti_windup : {"none", "clamping", "back_calculation"}
    tracking_time : float, "rule" or "tune"
        Back-calculation's Tt (in :attr:`time_unit`): a number > 0, "rule" (sqrt(Ti Td),
        Ti for a PI) or "tune".
    setpoint_step, load_step : float
        The step sizes, > 0 (output units; plant-input units). With output limits the
        loop is nonlinear and is verified for steps up to these sizes; without, the
        loop is linear and the result is that of unit steps (they only scale).
    constraints : Constraints
        Overshoot (%), M_s, max |u|, settling and rise time (s); None = no limit.
    pade_order : int or "auto"
    baselines : tuple of str or None
        Rules used as warm starts and report rows; None = every applicable rule.
    gain_bounds : dict or None
        Optional {"kp": (lo, hi), "ki": (lo, hi), "kd": (lo, hi)} in plant units.
    polish : bool
        Polish the best verified candidate on the exact-delay simulator.
    n_steps : int
        Base steps of the NLP discretisation over the horizon, >= 100.
    uncertainty : Uncertainty or None
        The box of plants around the nominal one on which every constraint must hold
        (robust tuning, :mod:`optune.tuning.robust`); None = the nominal plant only.
    plants : tuple of Plant
        Extra plants (operating points) on which every constraint must hold as well, of
        the nominal plant's class (:func:`check_robust_plant`).
    robust : {"nominal", "worst", "mean"}
        The objective over the set: the nominal plant's, the worst over the set, or the
        mean over the box's centre and vertices, the extra plants and the nominal plant.
    time_unit : {"s", "min", "h"}
        The unit of every time of the problem: the plant's time constants and delay (an
        integrating plant's velocity gain per unit), the horizon, the derivative filter,
        the time constraints, ki (1/unit) and kd, and so of every time of the result and
        the reports (default seconds). The tuner is invariant under a change of time
        unit, so a problem stated in minutes has the answer of the same problem in
        seconds, expressed in minutes (YAML ``units.time``).

    Notes
    -----
    The spec is about any plant (:data:`optune.model.plants.Plant`), and so is robust
    tuning (``uncertainty`` on the plant's numeric fields, ``plants`` of its class;
    :meth:`check_plant`).

    Raises
    ------
    ParameterError
        ``FIELD: must be ..., got VALUE`` for the first value (or combination) the table
        :data:`FIELDS` does not allow (:func:`check_spec`).
    """

    structure: Structure = FIELD["structure"].default
    criterion: str = FIELD["criterion"].default
    scenario: str = FIELD["scenario"].default
    weights: tuple[float, float] = FIELD["weights"].default
    horizon: float | None = FIELD["horizon"].default
    tf: float | None = FIELD["tf"].default
    filter_n: float | None = FIELD["filter_n"].default
    b: float | str = FIELD["b"].default
    c: float | str = FIELD["c"].default
    constraints: Constraints = field(default_factory=Constraints)
    pade_order: int | str = FIELD["pade_order"].default
    baselines: tuple[str, ...] | None = FIELD["baselines"].default
    gain_bounds: dict[str, tuple[float, float]] | None = FIELD["gain_bounds"].default
    polish: bool = FIELD["polish"].default
    n_steps: int = FIELD["n_steps"].default
    uncertainty: Uncertainty | None = FIELD["uncertainty"].default
    plants: tuple[Plant, ...] = FIELD["plants"].default
    robust: str = FIELD["robust"].default
    time_unit: str = FIELD["time_unit"].default
    sample_time: float | None = FIELD["sample_time"].default
    discretisation: str = FIELD["discretisation"].default
    output_limits: tuple[float, float] | None = FIELD["output_limits"].default
    anti_windup: str = FIELD["anti_windup"].default
    tracking_time: float | str = FIELD["tracking_time"].default
    setpoint_step: float = FIELD["setpoint_step"].default
    load_step: float = FIELD["load_step"].default

    def __post_init__(self) -> None:
        for key, value in check_spec({f.name: getattr(self, f.name)
                                      for f in fields(self)}).items():
            object.__setattr__(self, key, value)

    def horizon_for(self, plant: Plant) -> float:
        """The horizon in seconds for ``plant``: the spec's, or :func:`plant_horizon`.

        Raises
        ------
        ParameterError
            ``horizon: ...`` for a plant without a time scale (:func:`plant_horizon`)
            and no horizon given.
        """
        if self.horizon is not None:
            return float(self.horizon)
        return plant_horizon(plant)

    def check_plant(self, plant: Plant, names: Naming | None = None) -> None:
        """Refuse what this spec cannot do on ``plant``: not a plant, extra plants of
        another class (:func:`check_robust_plant`), an uncertainty box that does not fit
        it (:meth:`Uncertainty.box`).

        Raises
        ------
        ParameterError
            ``plant: must be ...``, ``plants[0]: must be a plant of the nominal's type
            ...`` or ``uncertainty.<field>: ...``.
        """
        names = PYTHON if names is None else names
        if not is_plant(plant):
            raise names.error(f"plant: must be an FOPTD, SOPTD, IPTD or RationalPlant, got "
                              f"{type(plant).__name__}")
        check_robust_plant(plant, self.uncertainty, self.plants, names)
        if self.uncertainty is not None:
            self.uncertainty.box(plant, names)

    def pid_from(self, kp: float, ki: float, kd: float) -> PID:
        """A PID of this structure with the spec's filter and setpoint weights."""
        st = self.structure
        ki = ki if st.has_i else 0.0
        kd = kd if st.has_d else 0.0
        if kd == 0.0:
            tf = 0.0
        elif self.tf is not None:
            tf = self.tf
        else:
            assert self.filter_n is not None  # check_filter: a PD/PID has tf or filter_n
            tf = PID.tf_from_n(kp, kd, float(self.filter_n))
        return PID(kp=kp, ki=ki, kd=kd, tf=tf, b=_weight(self.b), c=_weight(self.c))

    @property
    def deployed(self) -> bool:
        """True if the controller is the one as deployed: sampled, limited, or with a
        setpoint weight to tune (:func:`optune.tuning.deployed.deploy`)."""
        return (self.sample_time is not None or self.output_limits is not None
                or TUNE in (self.b, self.c))

    @property
    def implementation(self) -> Implementation:
        """How the controller runs: sample time, discretisation, limits, anti-windup
        (``tracking_time`` "tune" as "rule": the tuner's start)."""
        tt = self.tracking_time
        return Implementation(sample_time=self.sample_time,
                              discretisation=self.discretisation,
                              output_limits=self.output_limits, anti_windup=self.anti_windup,
                              tracking_time=RULE if isinstance(tt, str) else tt)

    def continuous(self) -> TuneSpec:
        """The idealised problem of this spec: continuous, unbounded, fixed setpoint
        weights (a weight to tune at 1), unit steps (the problem optune solved before
        :attr:`deployed`; its optimum is the deployed tuner's first start)."""
        return replace(self, sample_time=None, output_limits=None,
                       anti_windup=FIELD["anti_windup"].default,
                       tracking_time=FIELD["tracking_time"].default,
                       b=_weight(self.b), c=_weight(self.c),
                       setpoint_step=FIELD["setpoint_step"].default,
                       load_step=FIELD["load_step"].default)

    @property
    def simulates_setpoint(self) -> bool:
        """True if the setpoint response is needed (objective or a setpoint constraint)."""
        return setpoint_counts(self.scenario, self.constraints)

    @property
    def scenarios(self) -> tuple[str, ...]:
        """Responses the objective is made of."""
        return ("setpoint", "disturbance") if self.scenario == "both" else (self.scenario,)

    @property
    def gain_names(self) -> tuple[str, ...]:
        """The structure's gains in the solver's order: kp, then ki and kd if present."""
        return gains_of(self.structure)

    def plant_box(self, plant: Plant) -> PlantBox | None:
        """The uncertainty box around ``plant``, or None (no uncertain parameter).

        Raises
        ------
        ParameterError
            An interval that does not fit the plant (:meth:`Uncertainty.box`).
        """
        if self.uncertainty is None or not self.uncertainty.uncertain:
            return None
        return self.uncertainty.box(plant)

    @property
    def is_robust(self) -> bool:
        """True if the spec is about a set of plants (an uncertainty box or extra plants)."""
        return bool(self.plants) or (self.uncertainty is not None
                                     and bool(self.uncertainty.uncertain))

    def nominal(self) -> TuneSpec:
        """This spec on the nominal plant alone (no uncertainty, no extra plants)."""
        return replace(self, uncertainty=None, plants=(), robust="nominal")

    @property
    def signed_error(self) -> bool:
        """Zero-overshoot setpoint IAE/ITAE: e >= 0 on the feasible set, so |e| = e."""
        return (self.constraints.max_overshoot_pct == 0.0 and self.scenario == "setpoint"
                and self.criterion in ("iae", "itae"))


def _weight(value: float | str) -> float:
    """A setpoint weight as a number: "tune" starts at 1."""
    return 1.0 if isinstance(value, str) else float(value)


def plant_horizon(plant: Plant) -> float:
    """The automatic horizon in seconds for ``plant`` (no ``objective.horizon``).

    An FOPTD: max(:meth:`~optune.model.plants.Plant.default_horizon`, 10 (theta + tau)/1.3),
    the paper's 10 s for its theta + tau = 1.3 s, as it always was. Any other plant:
    :meth:`~optune.model.plants.Plant.default_horizon` (8 theta + 4 T_sum for a stable plant,
    40 (theta + T_sum/2) for an integrating one, an inverse response counted as delay).

    Raises
    ------
    ParameterError
        ``horizon: ...`` for a plant without a time scale (a pure integrator without
        delay, k/s): its loop's speed is set by the gains alone; give a horizon.
    """
    if isinstance(plant, FOPTD):   # the paper's rule, so that FOPTD results stay as they were
        return max(plant.default_horizon(), 10.0 * (plant.theta + plant.tau) / 1.3)
    roots = [*plant.poles(), *plant.zeros()]
    if plant.theta == 0.0 and not any(abs(r) > 0.0 for r in roots):
        raise ParameterError(f"horizon: the plant {plant.describe()} has no time scale (no "
                             "delay, no lag): give a horizon (in units.time, s by default), "
                             "got null")
    return plant.default_horizon()


def first_order(spec: TuneSpec) -> int:
    """The Padé order the tuner solves first: the spec's, or the first automatic one."""
    return int(spec.pade_order) if spec.pade_order != "auto" else AUTO_ORDERS[0]
