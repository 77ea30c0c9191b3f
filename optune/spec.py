"""What to optimise: the vocabularies, the constraints and the tuning specification.

One place for each word of the problem (criteria, scenarios, structures, baseline rules,
Padé orders) and one validation of each field: :class:`TuneSpec` and
:class:`Constraints` check their values on construction and raise
:class:`~optune.errors.ParameterError` naming the field; the YAML layer
(:mod:`optune.io.config`) maps its paths onto these and reports a
:class:`~optune.errors.ConfigError` naming the YAML path.

The value checks (:func:`check_number` and friends) are shared by both layers, so a
value is refused with the same words wherever it comes from.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from .errors import NUMBER_RULES, ParameterError, require_number
from .model.controller import PID, Structure
from .model.pade import MAX_ORDER, check_order
from .model.plant import FOPTD, default_horizon

__all__ = [
    "AUTO_ORDERS", "BASELINE_NAMES", "CONSTRAINT_KEYS", "CRITERIA", "PADE_ORDER_MAX",
    "RESPONSES", "SCENARIOS", "STRUCTURES", "Constraints", "TuneSpec", "check_choice",
    "check_finite", "check_number", "check_optional_number", "show_value",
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
#: The constraints, in their YAML (and Python) names.
CONSTRAINT_KEYS: tuple[str, ...] = ("max_overshoot_pct", "max_sensitivity", "max_control",
                                    "max_settling_time", "max_rise_time")

# ============================================================================ value checks
#: Longest rendering of a given value in a message.
MAX_SHOWN = 60


def show_value(value: Any) -> str:
    """Render a given value for an error message, YAML-like and on one line."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, Mapping):
        return "mapping"
    if isinstance(value, (list, tuple)):
        return "list"
    text = repr(value)
    if len(text) > MAX_SHOWN:
        text = text[: MAX_SHOWN - 3] + "..."
    return text


def check_finite(value: Any, path: str, *, nullable: bool = False,
                 error: type[ParameterError] = ParameterError) -> float:
    """Return ``float(value)`` for a finite real number (bools refused)."""
    allowed = "a finite number or null" if nullable else "a finite number"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise error(f"{path}: must be {allowed}, got {show_value(value)}")
    try:
        x = float(value)
    except (OverflowError, ValueError, TypeError):
        raise error(f"{path}: must be {allowed}, got {show_value(value)}") from None
    if not math.isfinite(x):
        raise error(f"{path}: must be {allowed}, got {show_value(value)}")
    return x


def check_number(value: Any, path: str, rule: str,
                 error: type[ParameterError] = ParameterError) -> float:
    """A finite number satisfying ``rule`` (a key of ``NUMBER_RULES``)."""
    x = check_finite(value, path, error=error)
    if not NUMBER_RULES[rule](x):
        raise error(f"{path}: must be {rule}, got {show_value(value)}")
    return x


def check_optional_number(value: Any, path: str, rule: str,
                 error: type[ParameterError] = ParameterError) -> float | None:
    """``None`` or a finite number satisfying ``rule``."""
    if value is None:
        return None
    x = check_finite(value, path, nullable=True, error=error)
    if not NUMBER_RULES[rule](x):
        raise error(f"{path}: must be {rule} or null, got {show_value(value)}")
    return x


def check_choice(value: Any, path: str, allowed: Sequence[str],
                 error: type[ParameterError] = ParameterError) -> str:
    """One of ``allowed`` (case-insensitive, returned in lower case)."""
    if isinstance(value, str) and value.strip().lower() in allowed:
        return value.strip().lower()
    raise error(f"{path}: must be one of {', '.join(allowed)}, got {show_value(value)}")


@dataclass(frozen=True)
class Constraints:
    """Closed-loop limits; ``None`` means no limit.

    Parameters
    ----------
    max_overshoot_pct : float or None
        Largest setpoint-step overshoot in percent, >= 0.
    max_sensitivity : float or None
        Largest peak sensitivity Ms = max |1/(1 + L(jw))|, > 1.
    max_control : float or None
        Largest |u(t)| in plant-input units, > 0.
    max_settling_time : float or None
        Largest settling time in seconds, > 0.
    max_rise_time : float or None
        Largest rise time in seconds, > 0.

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

    def __post_init__(self) -> None:
        rules = {
            "max_overshoot_pct": ">= 0",
            "max_sensitivity": "> 1",
            "max_control": "> 0",
            "max_settling_time": "> 0",
            "max_rise_time": "> 0",
        }
        for key, rule in rules.items():
            value = check_optional_number(getattr(self, key), f"constraints.{key}", rule)
            object.__setattr__(self, key, value)

    def to_dict(self) -> dict[str, float | None]:
        """The constraints in the YAML key names."""
        return {key: getattr(self, key) for key in CONSTRAINT_KEYS}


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
        Seconds; None = automatic (:func:`optune.simulate.default_horizon`, at least
        the paper's 10 s for tau + theta ~ 1).
    tf : float or None
        Derivative filter time constant in seconds (fixed) ...
    filter_n : float or None
        ... or filter factor N with tf = kd/(N kp). Exactly one for PD/PID.
    b, c : float
        Setpoint weights.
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
        Base steps of the NLP discretisation over the horizon.
    """

    structure: Structure = Structure.PID
    criterion: str = "itae"
    scenario: str = "setpoint"
    weights: tuple[float, float] = (0.5, 0.5)
    horizon: float | None = None
    tf: float | None = None
    filter_n: float | None = None
    b: float = 1.0
    c: float = 1.0
    constraints: Constraints = field(default_factory=Constraints)
    pade_order: int | str = "auto"
    baselines: tuple[str, ...] | None = None
    gain_bounds: dict[str, tuple[float, float]] | None = None
    polish: bool = True
    n_steps: int = 300

    def __post_init__(self) -> None:
        object.__setattr__(self, "structure", Structure.parse(self.structure))
        if not isinstance(self.constraints, Constraints):
            raise ParameterError(
                f"constraints: must be a Constraints, got {type(self.constraints).__name__}")
        w = self.weights
        if isinstance(w, (str, bytes)) or not hasattr(w, "__len__") or len(w) != 2:
            raise ParameterError(f"weights: must be (setpoint, disturbance), got {w!r}")
        ws = require_number("weights[0] (setpoint)", w[0], ">= 0")
        wd = require_number("weights[1] (disturbance)", w[1], ">= 0")
        if ws == 0.0 and wd == 0.0:
            raise ParameterError(f"weights: must not both be 0, got {w!r}")
        object.__setattr__(self, "weights", (ws, wd))
        object.__setattr__(self, "b", require_number("b", self.b, "in [0, 1]"))
        object.__setattr__(self, "c", require_number("c", self.c, "in [0, 1]"))
        if self.tf is not None:
            object.__setattr__(self, "tf", require_number("tf", self.tf))
        if self.filter_n is not None:
            object.__setattr__(self, "filter_n", require_number("filter_n", self.filter_n, "> 0"))
        if self.horizon is not None:
            object.__setattr__(self, "horizon", require_number("horizon", self.horizon, "> 0"))
        if not isinstance(self.polish, bool):
            raise ParameterError(f"polish: must be True or False, got {self.polish!r}")
        if self.baselines is not None:
            if isinstance(self.baselines, str):
                raise ParameterError(
                    f"baselines: must be a sequence of rule names, got {self.baselines!r}")
            names = tuple(self.baselines)
            for n in names:
                if n not in BASELINE_NAMES:
                    raise ParameterError(
                        f"baselines: must be among {', '.join(BASELINE_NAMES)}, got {n!r}")
            object.__setattr__(self, "baselines", names)
        if self.gain_bounds is not None:
            object.__setattr__(self, "gain_bounds", self._checked_bounds(self.gain_bounds))
        if self.criterion not in CRITERIA:
            raise ParameterError(
                f"criterion: must be one of {', '.join(CRITERIA)}, got {self.criterion!r}")
        if self.scenario not in SCENARIOS:
            raise ParameterError(
                f"scenario: must be one of {', '.join(SCENARIOS)}, got {self.scenario!r}")
        if self.pade_order != "auto":
            check_order(self.pade_order)
        if self.structure.has_d:
            if self.tf is None and self.filter_n is None:
                object.__setattr__(self, "filter_n", 10.0)
            if self.tf is not None and not self.tf > 0.0:
                raise ParameterError(
                    f"derivative_filter: the tuner needs tf > 0 s (an ideal derivative makes "
                    f"the exact-delay loop neutral), got {self.tf!r}")
        if not self.structure.has_i and self.b == 0.0 and self.simulates_setpoint:
            raise ParameterError(
                f"b: must be > 0 for a {self.structure.value.upper()} controller when the "
                "setpoint step counts (objective or overshoot/rise-time limit): without "
                "integral action and with b = 0 the output never moves towards the setpoint")
        if self.horizon is not None and not (self.horizon > 0 and math.isfinite(self.horizon)):
            raise ParameterError(f"horizon: must be a finite number > 0 s, got {self.horizon!r}")
        if not (isinstance(self.n_steps, int) and self.n_steps >= 100):
            raise ParameterError(f"n_steps: must be an integer >= 100, got {self.n_steps!r}")

    def _checked_bounds(self, bounds: Any) -> dict[str, tuple[float, float]]:
        """``gain_bounds`` as {gain: (lo, hi)} of finite floats, lo < hi, gains of the
        structure only."""
        if not isinstance(bounds, dict):
            raise ParameterError(
                f"gain_bounds: must be a dict {{gain: (lo, hi)}}, got {type(bounds).__name__}")
        out: dict[str, tuple[float, float]] = {}
        names = self.gain_names
        for n, pair in bounds.items():
            if n not in names:
                raise ParameterError(
                    f"gain_bounds: keys must be among {', '.join(names)} for a "
                    f"{self.structure.value.upper()}, got {n!r}")
            if isinstance(pair, (str, bytes)) or not hasattr(pair, "__len__") or len(pair) != 2:
                raise ParameterError(f"gain_bounds.{n}: must be (lo, hi), got {pair!r}")
            lo = require_number(f"gain_bounds.{n}[0]", pair[0])
            hi = require_number(f"gain_bounds.{n}[1]", pair[1])
            if not lo < hi:
                raise ParameterError(f"gain_bounds.{n}: must have lo < hi, got {pair!r}")
            out[n] = (lo, hi)
        return out

    def horizon_for(self, plant: FOPTD) -> float:
        """The horizon in seconds for ``plant``."""
        if self.horizon is not None:
            return float(self.horizon)
        return max(default_horizon(plant), 10.0 * (plant.theta + plant.tau) / 1.3)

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
            tf = PID.tf_from_n(kp, kd, float(self.filter_n))
        return PID(kp=kp, ki=ki, kd=kd, tf=tf, b=self.b, c=self.c)

    @property
    def simulates_setpoint(self) -> bool:
        """True if the setpoint response is needed (objective or a setpoint constraint)."""
        c = self.constraints
        return self.scenario != "disturbance" or c.max_overshoot_pct is not None or \
            c.max_rise_time is not None

    @property
    def scenarios(self) -> tuple[str, ...]:
        """Responses the objective is made of."""
        return ("setpoint", "disturbance") if self.scenario == "both" else (self.scenario,)

    @property
    def gain_names(self) -> tuple[str, ...]:
        """The structure's gains in the solver's order: kp, then ki and kd if present."""
        st = self.structure
        return ("kp",) + (("ki",) if st.has_i else ()) + (("kd",) if st.has_d else ())

    @property
    def signed_error(self) -> bool:
        """Zero-overshoot setpoint IAE/ITAE: e >= 0 on the feasible set, so |e| = e."""
        return (self.constraints.max_overshoot_pct == 0.0 and self.scenario == "setpoint"
                and self.criterion in ("iae", "itae"))


def first_order(spec: TuneSpec) -> int:
    """The Padé order the tuner solves first: the spec's, or the first automatic one."""
    return int(spec.pade_order) if spec.pade_order != "auto" else AUTO_ORDERS[0]
