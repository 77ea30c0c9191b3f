"""The verdict on the exact delay: a controller checked against a specification.

:func:`verify` simulates the loop with the *exact* delay (:mod:`optune.analysis.simulation`)
and evaluates the exact frequency response (:mod:`optune.analysis.frequency`); it never
uses the Padé model, CasADi or the tuner.

Every constraint of :data:`~optune.spec.CONSTRAINTS` has one measure here
(:data:`MEASURES`: its value from the exact-delay responses and frequency response,
:class:`LoopFigures`) and one normalised :func:`excess` over its limit (> 0: violated,
within the table's tolerance); :func:`verify`, the robust checks
(:mod:`optune.analysis.robust`) and the reports read the same two.
:data:`OVERSHOOT_TOL_PCT` and :data:`RELATIVE_TOL` are the table's tolerances;
:func:`within_limit` is the relative rule for :func:`precheck`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from ..errors import InfeasibleSpecError
from ..model.controller import PID
from ..model.plants import Plant
from ..spec import CONSTRAINT, CONSTRAINTS, TuneSpec
from .budget import check_spec_work
from .frequency import FrequencyMetrics, frequency_metrics
from .metrics import Metrics, step_metrics
from .simulation import simulate, simulate_pade, steady_input

__all__ = ["OVERSHOOT_TOL_PCT", "RELATIVE_TOL", "within_limit", "Verification", "objective_of",
    "verify", "steady_state_control", "model_metrics", "check_spec_work",
    "precheck", "LoopFigures", "MEASURES", "excess", "measure", "violation_text",
    "EXCESS_FAILED"]

#: Tolerances of the exact-delay verification (what "meets the constraint" means): the
#: table's (:data:`~optune.spec.CONSTRAINTS`), absolute for the overshoot ...
OVERSHOOT_TOL_PCT = CONSTRAINT["max_overshoot_pct"].tolerance   # percentage points
#: ... and relative for the others (M_s, max |u|, settling and rise time, ...).
RELATIVE_TOL = CONSTRAINT["max_sensitivity"].tolerance
#: The excess of a value that is not a number or grows without bound (an unstable loop).
EXCESS_FAILED = 1e6


def within_limit(value: float, limit: float) -> bool:
    """True if ``value`` meets the upper ``limit`` within :data:`RELATIVE_TOL`: the one
    rule of the verification's relative limits (M_s, max |u|, settling and rise time)
    and of :func:`precheck`, which refuses only what no controller can meet by it.
    False for NaN."""
    return bool(value <= limit * (1.0 + RELATIVE_TOL))


@dataclass(frozen=True, eq=False)
class LoopFigures:
    """What the measures read: one loop's exact-delay responses and frequency response.

    Attributes
    ----------
    plant : Plant
    pid : PID
    spec : TuneSpec
    setpoint : Metrics or None
        The setpoint step's metrics (None: not simulated).
    disturbance : Metrics or None
        The load step's metrics (None: not simulated).
    frequency : FrequencyMetrics
    """

    plant: Plant
    pid: PID
    spec: TuneSpec
    setpoint: Metrics | None
    disturbance: Metrics | None
    frequency: FrequencyMetrics

    @classmethod
    def of(cls, plant: Plant, pid: PID, spec: TuneSpec, ver: Verification) -> LoopFigures:
        """The figures of a :class:`Verification` of ``pid`` on ``plant``."""
        sp = ver.metrics if spec.simulates_setpoint else None
        return cls(plant, pid, spec, sp, ver.metrics_disturbance, ver.frequency)

    @property
    def main(self) -> Metrics:
        """The setpoint step's metrics, or the load step's if it is the only one."""
        main = self.setpoint if self.setpoint is not None else self.disturbance
        assert main is not None
        return main


def _control(f: LoopFigures) -> tuple[float, str]:
    """max |u| over the responses and the steady state u tends to (a controller still
    rejecting a load at the horizon is judged by where its u is heading, as the pre-check
    does)."""
    umax = max(m.max_u for m in (f.setpoint, f.disturbance) if m is not None)
    uss = steady_state_control(f.plant, f.pid, f.spec)
    if uss > umax:
        return max(umax, uss), f"|u| tends to {uss:.4g} (steady state)"
    return max(umax, uss), ""


def _setpoint(get: Callable[[Metrics], float]) -> Callable[[LoopFigures], float | None]:
    return lambda f: None if f.setpoint is None else float(get(f.setpoint))


def _figure(name: str) -> Callable[[LoopFigures], float | None]:
    return lambda f: float(getattr(f.frequency, name))


#: The measure of each constraint (by key): its value on one loop, None where the spec
#: does not simulate what it is measured on (an overshoot without a setpoint step).
#: A frequency constraint's measure is its figure of the exact frequency response
#: (:attr:`~optune.spec.Constraint.figure`).
MEASURES: Mapping[str, Callable[[LoopFigures], float | None]] = MappingProxyType({
    "max_overshoot_pct": _setpoint(lambda m: m.overshoot_pct),
    "max_control": lambda f: _control(f)[0],
    "max_settling_time": lambda f: float(f.main.settling_time),
    "max_rise_time": _setpoint(lambda m: m.rise_time),
    **{c.key: _figure(c.figure) for c in CONSTRAINTS if c.scope == "frequency"},
})

#: A violation message's own wording of the value, where the measure has one.
_DETAILS: Mapping[str, Callable[[LoopFigures], str]] = MappingProxyType({
    "max_control": lambda f: _control(f)[1],
})


def measure(key: str, figures: LoopFigures) -> float | None:
    """The value of constraint ``key`` on one loop (:data:`MEASURES`)."""
    return MEASURES[key](figures)


def excess(key: str, value: float, limit: float) -> float:
    """The normalised excess of ``value`` over the ``limit`` of constraint ``key``: > 0 if
    it violates the limit within the table's tolerance.

    ``(value - limit - tol)/100`` for the overshoot (absolute, in fractions of y_final),
    ``value/(limit (1 + tol)) - 1`` for an upper limit, ``1 - value/(limit (1 - tol))`` for
    a lower one; :data:`EXCESS_FAILED` for a value that is not a number or infinite on the
    violating side, ``-EXCESS_FAILED`` on the other (a gain margin of inf).
    """
    c = CONSTRAINT[key]
    if not c.relative:
        x = (value - limit - c.tolerance) / (100.0 if c.unit == "%" else 1.0)
    elif c.sense == "<=":
        x = value / (limit * (1.0 + c.tolerance)) - 1.0
    else:
        x = 1.0 - value / (limit * (1.0 - c.tolerance))
    if math.isfinite(x):
        return x
    return -EXCESS_FAILED if x < 0.0 else EXCESS_FAILED


def violation_text(key: str, value: float, limit: float, time_unit: str = "s",
                   detail: str = "") -> str:
    """``max_sensitivity: M_s = 1.7 > 1.6`` (``detail`` in place of ``M_s = 1.7``)."""
    c = CONSTRAINT[key]
    u = c.unit_text(time_unit)
    shown = detail or (f"{c.label} = {value:.4g}{u}" if c.named else f"{value:.4g}{u}")
    return f"{key}: {shown} {'>' if c.sense == '<=' else '<'} {limit:g}{u}"


@dataclass(frozen=True)
class Verification:
    """A controller checked on the exact delay (independent simulator + exact e^(-jw theta)).

    Attributes
    ----------
    model : str
        Always "exact-delay".
    objective : float
        The criterion (weighted for "both") on the exact delay.
    metrics : Metrics
        Setpoint-step metrics (or disturbance, if that is the only scenario).
    metrics_disturbance : Metrics or None
        Load-step metrics when the disturbance response was simulated.
    frequency : FrequencyMetrics
    feasible : bool
        Stable (Nyquist) and every constraint met within the stated tolerances.
    violations : tuple of str
        Human-readable list of what failed (empty when feasible).
    failed : tuple of str
        The constraint of each violation, in the same order: "stable", a
        :class:`~optune.spec.Constraints` field (``max_settling_time``, ...) or
        "objective" (not finite).
    measured : dict
        The value of each constraint given (:func:`measure`), by key.
    """

    model: str
    objective: float
    metrics: Metrics
    metrics_disturbance: Metrics | None
    frequency: FrequencyMetrics
    feasible: bool
    violations: tuple[str, ...]
    failed: tuple[str, ...] = ()
    measured: dict[str, float] = field(default_factory=dict, compare=False)

    @property
    def stable(self) -> bool:
        return self.frequency.stable


def objective_of(spec: TuneSpec, ms: Metrics | None, md: Metrics | None) -> float:
    ws, wd = spec.weights
    if spec.scenario == "setpoint":
        return ms.criterion(spec.criterion)  # type: ignore[union-attr]
    if spec.scenario == "disturbance":
        return md.criterion(spec.criterion)  # type: ignore[union-attr]
    return ws * ms.criterion(spec.criterion) + wd * md.criterion(spec.criterion)  # type: ignore[union-attr]


def verify(plant: Plant, pid: PID, spec: TuneSpec) -> Verification:
    """Check ``pid`` on the exact delay: simulator + exact frequency response.

    Any plant class (:data:`~optune.model.plants.Plant`): the exact-delay simulator and
    :func:`~optune.analysis.frequency.frequency_metrics` of the plant itself; an
    integrating plant's load response settles into 2 % of its peak deviation
    (:func:`~optune.analysis.metrics.step_metrics`), its steady-state control is
    :func:`~optune.analysis.simulation.steady_input`'s.

    Every constraint given is judged by its measure and :func:`excess` (the table's
    tolerance: overshoot within :data:`OVERSHOOT_TOL_PCT` percentage points of its bound,
    the others within :data:`RELATIVE_TOL`, relative).
    """
    H = spec.horizon_for(plant)
    fm = frequency_metrics(plant, pid)
    ms_ = md = None
    integ = plant.integrating
    if spec.simulates_setpoint:
        ms_ = step_metrics(simulate(plant, pid, H, scenario="setpoint"), integrating=integ)
    if "disturbance" in spec.scenarios:
        md = step_metrics(simulate(plant, pid, H, scenario="disturbance"), integrating=integ)
    J = objective_of(spec, ms_, md)
    v: list[tuple[str, str]] = []    # (constraint, what failed)
    if not fm.stable:
        v.append(("stable",
                  f"unstable on the exact delay ({fm.encirclements} Nyquist encirclements)"))
    figures = LoopFigures(plant, pid, spec, ms_, md, fm)
    measured: dict[str, float] = {}
    for con, limit in spec.constraints.given():
        value = measure(con.key, figures)
        if value is None:
            continue
        measured[con.key] = value
        if excess(con.key, value, limit) > 0.0:
            detail = _DETAILS[con.key](figures) if con.key in _DETAILS else ""
            v.append((con.key, violation_text(con.key, value, limit, spec.time_unit, detail)))
    if not math.isfinite(J):
        v.append(("objective", "objective is not finite on the exact delay"))
    return Verification(model="exact-delay", objective=float(J), metrics=figures.main,
                        metrics_disturbance=md, frequency=fm, feasible=not v,
                        violations=tuple(m for _, m in v), failed=tuple(n for n, _ in v),
                        measured=measured)


def steady_state_control(plant: Plant, pid: PID, spec: TuneSpec) -> float:
    """Largest |u| at steady state over the responses the spec simulates
    (:func:`~optune.analysis.simulation.steady_input` of each, unit steps).

    With integral action |u_final| is 1/|k| after a unit setpoint step and 1 after a unit
    load step on a self-regulating plant (the :func:`precheck` need), 0 and 1 on an
    integrating one.
    """
    out = 0.0
    scen = (("setpoint",) if spec.simulates_setpoint else ()) + \
        (("disturbance",) if "disturbance" in spec.scenarios else ())
    for s_ in scen:
        out = max(out, abs(steady_input(plant, pid, s_)))
    return out


def model_metrics(plant: Plant, pid: PID, spec: TuneSpec, order: int) -> tuple[float, Metrics]:
    """Objective and main metrics on a fine simulation of the Padé(order) loop.

    Order 0 (theta = 0) is the delay-free loop.
    """
    H = spec.horizon_for(plant)
    order = max(int(order), 1)
    ms_ = md = None
    integ = plant.integrating
    if spec.simulates_setpoint:
        ms_ = step_metrics(simulate_pade(plant, pid, order, H, scenario="setpoint"),
                           integrating=integ)
    if "disturbance" in spec.scenarios:
        md = step_metrics(simulate_pade(plant, pid, order, H, scenario="disturbance"),
                          integrating=integ)
    main = ms_ if ms_ is not None else md
    assert main is not None
    return objective_of(spec, ms_, md), main


def precheck(plant: Plant, spec: TuneSpec) -> None:
    """Specifications that no controller can meet, and work beyond the simulator's
    limits (:func:`check_spec_work`), found before solving.

    Raises
    ------
    InfeasibleSpecError
        A settling time within the delay, a time limit beyond the horizon, a
        ``max_control`` below the steady state's need (integral action).
    ParameterError
        A horizon whose simulations exceed the simulator's limits.
    """
    c, t = spec.constraints, spec.time_unit
    H = spec.horizon_for(plant)
    check_spec_work(plant, spec)
    if c.max_settling_time is not None and spec.scenario != "disturbance":
        if c.max_settling_time <= plant.theta:
            raise InfeasibleSpecError(
                f"constraints.max_settling_time: {c.max_settling_time:g} {t} cannot be met: "
                f"the output cannot move before the delay theta = {plant.theta:g} {t}",
                constraint="max_settling_time")
    for name, val in (("max_settling_time", c.max_settling_time),
                      ("max_rise_time", c.max_rise_time)):
        if val is not None and val >= H:
            raise InfeasibleSpecError(
                f"constraints.{name}: {val:g} {t} is not below the horizon {H:g} {t}",
                constraint=name)
    if c.max_control is not None and spec.structure.has_i:
        # steady state of every simulated response, judged as verify() judges it
        # (within_limit): |u| -> r/|k| after a setpoint step (0 on an integrating plant),
        # -> d = 1 after a load step, whatever the gains
        need = steady_state_control(plant, PID(kp=1.0, ki=1.0), spec)
        if not within_limit(need, c.max_control):
            raise InfeasibleSpecError(
                f"constraints.max_control: {c.max_control:g} cannot be met: the steady state "
                f"alone needs |u| = {need:g}", constraint="max_control")
