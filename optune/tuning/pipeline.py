"""Optimal PID tuning: CasADi/IPOPT on the Padé loop, verified on the exact delay.

Data flow of :func:`tune`::

    spec + plant -> baselines (warm starts, and rows of the report)
                 -> for each start: IPOPT on the Padé(n) NLP (optune.nlp), best start
                    first; a start in the basin of an optimum already found (hill-valley
                    test, optune.multistart) is skipped and reported
                 -> every candidate verified on the exact delay (simulate, frequency)
                 -> polish on the exact delay (optune.polish: SLSQP with exact gradients
                    of the exact-delay loop) from the best candidates, kept only if it
                    verifies and improves
                 -> pade_order "auto": multi-start on Padé(2), then Padé(6) from the
                    best verified controller (and the polish again), until that
                    controller verifies and |J_model - J_exact| < 1 % of J_exact there
                 -> if nothing verifies: the model's overshoot margin is tightened and
                    re-solved
                 -> TuneResult (never a silent success: ``verified`` and ``status`` say
                    what happened)

A low-order Padé model can be exploited by the optimiser (0 % overshoot on the Padé
loop, much more on the real plant): that is why nothing leaves :func:`tune` without the
exact-delay verification, and why the result says which model each number is from.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..rules.classic import baselines_for
from ..io.config import BASELINE_NAMES, Constraints, TuneConfig
from ..model.controller import PID, Structure
from ..errors import InfeasibleSpecError, ParameterError, require_number
from ..analysis.frequency import FrequencyMetrics, frequency_metrics
from ..analysis.metrics import CRITERIA, Metrics, step_metrics
from .multistart import basin_of
from .nlp import (
    PARAMS,
    BuiltNLP,
    NLPKey,
    P,
    build,
    coarse_grid,
    fine_span,
    model_values,
)
from ..model.pade import check_order
from ..model.plant import FOPTD
from .exact_polish import PolishResult, polish
from ..analysis.simulation import check_work, default_horizon, simulate, simulate_pade, steady_state

#: Tolerances of the exact-delay verification (what "meets the constraint" means).
OVERSHOOT_TOL_PCT = 1e-3   # percentage points
RELATIVE_TOL = 1e-3        # M_s, max |u|, settling and rise time (relative)
MODEL_GAP = 0.01           # auto Padé order: |J_model - J_exact| / J_exact below this
AUTO_ORDERS = (2, 6)       # auto: multi-start on Padé(2); Padé(6) if Padé(2) misses at the answer
POLISH_STARTS = 2          # polish starts: the model's best point and/or the best feasible
POLISH_DISTINCT = 0.02     # polish starts differ from each other (and polished points) by this
SCREEN_MAX_ITER = 80       # iteration cap of each multi-start run (status reported as is)
SCREEN_STEP_DIVISOR = 2    # the multi-start's grid has n_steps / this steps (at least 100)
SCREEN_TOL = 1e-6          # IPOPT tol of the multi-start on the coarse Padé(2) model
START_BISECTIONS = 6       # bisections of a start's scale factor towards the feasible edge
EDGE_BISECTIONS = 8         # bisections towards the start after a polish that restored feasibility
DETUNE_FACTORS = tuple(0.8**j for j in range(1, 11))  # rules detuned when nothing verifies
MERIT_WEIGHT = 100.0       # hill-valley merit: objective/scale + this x constraint violation
SCENARIO_CHOICES = ("setpoint", "disturbance", "both")


# ----------------------------------------------------------------------------- spec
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
        if self.scenario not in SCENARIO_CHOICES:
            raise ParameterError(
                f"scenario: must be one of {', '.join(SCENARIO_CHOICES)}, got {self.scenario!r}")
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

    @classmethod
    def from_config(cls, cfg: TuneConfig, **overrides: Any) -> TuneSpec:
        """The spec of a validated YAML config (see :mod:`optune.config`)."""
        o = cfg.objective
        ctl = cfg.controller
        kw: dict[str, Any] = dict(
            structure=ctl.structure, criterion=o.criterion, scenario=o.scenario,
            weights=(o.weight_setpoint, o.weight_disturbance), horizon=o.horizon,
            tf=ctl.tf if ctl.structure.has_d else None,
            filter_n=ctl.filter_n if ctl.structure.has_d else None,
            b=ctl.b, c=ctl.c, constraints=cfg.constraints, pade_order=cfg.pade_order,
            baselines=cfg.baselines,
        )
        kw.update(overrides)
        return cls(**kw)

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


# ----------------------------------------------------------------------------- results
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
    """

    model: str
    objective: float
    metrics: Metrics
    metrics_disturbance: Metrics | None
    frequency: FrequencyMetrics
    feasible: bool
    violations: tuple[str, ...]

    @property
    def stable(self) -> bool:
        return self.frequency.stable


@dataclass(frozen=True)
class StartOutcome:
    """One IPOPT run from one warm start.

    ``start_scale`` < 1 means the start's (normalised) gains were scaled down by that
    factor to begin inside the model's constraints (an aggressive rule such as Z-N
    otherwise costs IPOPT a hundred iterations of feasibility restoration).
    """

    name: str
    start: PID
    start_scale: float
    pade_order: int
    status: str
    success: bool
    iterations: int
    wall_time_s: float
    pid: PID
    objective_model: float
    objective_exact: float
    feasible_exact: bool
    violations: tuple[str, ...]


@dataclass(frozen=True)
class SkippedStart:
    """A start that got no IPOPT run: the hill-valley test (:mod:`optune.multistart`)
    placed it, after scaling into the model's feasible set (``start_scale``), in the
    basin of the optimum that the run from ``basin_of`` found on the Padé(``pade_order``)
    model."""

    name: str
    start: PID
    start_scale: float
    pade_order: int
    basin_of: str


@dataclass(frozen=True)
class BaselineRow:
    """A tuning rule evaluated on the exact delay (and on the Padé(``pade_order``) model)."""

    name: str
    pid: PID
    verification: Verification
    objective_model: float
    metrics_pade: Metrics
    pade_order: int = 1

    @property
    def meets_constraints(self) -> bool:
        return self.verification.feasible


@dataclass(frozen=True)
class TuneResult:
    """Everything :func:`tune` found. Check ``verified`` before trusting ``pid``.

    Attributes
    ----------
    plant : FOPTD
    spec : TuneSpec
    pid : PID
        The best controller found (verified if ``verified``).
    verified : bool
        True only if the controller meets every constraint on the exact delay.
    success : bool
        ``verified`` and at least one IPOPT run converged (statuses of every run are in
        ``starts``; the polish's SLSQP message is in ``status``).
    status : str
        The IPOPT return status of the winning start (or "polished: <scipy message>").
    objective_model, objective_exact : float
        The criterion on the Padé(n) model and on the exact delay.
    verification : Verification
    metrics_pade : Metrics
        Metrics on the Padé(n) model (fine simulation of the same LTI loop).
    pade_order : int
    warm_start : str
        Name of the start that won.
    iterations : int
        IPOPT iterations of the winning run.
    wall_time_s : float
        Total time of :func:`tune`, seconds.
    starts : tuple of StartOutcome
        Every IPOPT run.
    baselines : tuple of BaselineRow
    polished : bool
        True if the exact-delay polish improved the IPOPT solution.
    notes : tuple of str
        What happened along the way (order raised, margins tightened, ...).
    skipped : tuple of SkippedStart
        Starts of the multi-start that got no IPOPT run, with the run whose basin
        they share.
    """

    plant: FOPTD
    spec: TuneSpec
    pid: PID
    verified: bool
    success: bool
    status: str
    objective_model: float
    objective_exact: float
    verification: Verification
    metrics_pade: Metrics
    pade_order: int
    warm_start: str
    iterations: int
    wall_time_s: float
    starts: tuple[StartOutcome, ...]
    baselines: tuple[BaselineRow, ...]
    polished: bool
    notes: tuple[str, ...]
    skipped: tuple[SkippedStart, ...] = ()

    @property
    def ideal(self) -> tuple[float, float, float]:
        """(Kc, Ti, Td) of the result."""
        return self.pid.ideal()


# ----------------------------------------------------------------------------- evaluation
def _objective_of(spec: TuneSpec, ms: Metrics | None, md: Metrics | None) -> float:
    ws, wd = spec.weights
    if spec.scenario == "setpoint":
        return ms.criterion(spec.criterion)  # type: ignore[union-attr]
    if spec.scenario == "disturbance":
        return md.criterion(spec.criterion)  # type: ignore[union-attr]
    return ws * ms.criterion(spec.criterion) + wd * md.criterion(spec.criterion)  # type: ignore[union-attr]


def verify(plant: FOPTD, pid: PID, spec: TuneSpec) -> Verification:
    """Check ``pid`` on the exact delay: simulator + exact frequency response.

    Tolerances: overshoot within :data:`OVERSHOOT_TOL_PCT` percentage points of its bound,
    M_s, max |u|, settling and rise times within :data:`RELATIVE_TOL` (relative).
    """
    H = spec.horizon_for(plant)
    fm = frequency_metrics(plant, pid)
    ms_ = md = None
    if spec.simulates_setpoint:
        ms_ = step_metrics(simulate(plant, pid, H, scenario="setpoint"))
    if "disturbance" in spec.scenarios:
        md = step_metrics(simulate(plant, pid, H, scenario="disturbance"))
    J = _objective_of(spec, ms_, md)
    c = spec.constraints
    v: list[str] = []
    if not fm.stable:
        v.append(f"unstable on the exact delay ({fm.encirclements} Nyquist encirclements)")
    main = ms_ if ms_ is not None else md
    assert main is not None
    if c.max_overshoot_pct is not None and ms_ is not None:
        if not ms_.overshoot_pct <= c.max_overshoot_pct + OVERSHOOT_TOL_PCT:
            v.append(f"max_overshoot_pct: {ms_.overshoot_pct:.4g} % > {c.max_overshoot_pct:g} %")
    if c.max_sensitivity is not None and not fm.ms <= c.max_sensitivity * (1 + RELATIVE_TOL):
        v.append(f"max_sensitivity: M_s = {fm.ms:.4g} > {c.max_sensitivity:g}")
    if c.max_control is not None:
        # |u| is bounded over the whole response: the horizon and the steady state it
        # tends to (a controller still rejecting a load at the horizon is judged by where
        # its u is heading, as the pre-check does)
        umax = max(m.max_u for m in (ms_, md) if m is not None)
        uss = steady_state_control(plant, pid, spec)
        if not umax <= c.max_control * (1 + RELATIVE_TOL):
            v.append(f"max_control: max |u| = {umax:.4g} > {c.max_control:g}")
        elif not uss <= c.max_control * (1 + RELATIVE_TOL):
            v.append(f"max_control: |u| tends to {uss:.4g} (steady state) > "
                     f"{c.max_control:g}")
    if c.max_settling_time is not None:
        ts = main.settling_time
        if not ts <= c.max_settling_time * (1 + RELATIVE_TOL):
            v.append(f"max_settling_time: t_s = {ts:.4g} s > {c.max_settling_time:g} s")
    if c.max_rise_time is not None and ms_ is not None:
        tr = ms_.rise_time
        if not tr <= c.max_rise_time * (1 + RELATIVE_TOL):
            v.append(f"max_rise_time: t_r = {tr:.4g} s > {c.max_rise_time:g} s")
    if not math.isfinite(J):
        v.append("objective is not finite on the exact delay")
    return Verification(model="exact-delay", objective=float(J), metrics=main,
                        metrics_disturbance=md, frequency=fm, feasible=not v,
                        violations=tuple(v))


def steady_state_control(plant: FOPTD, pid: PID, spec: TuneSpec) -> float:
    """Largest |u| at steady state over the responses the spec simulates.

    From the loop's DC gain: y_final = k (u_final + d), so u_final = y_final/k - d; with
    integral action |u_final| is 1/|k| after a unit setpoint step and 1 after a unit load
    step (the :func:`_precheck` need), without it kp b r/(1 + k kp) or k kp/(1 + k kp).
    """
    out = 0.0
    scen = (("setpoint",) if spec.simulates_setpoint else ()) + \
        (("disturbance",) if "disturbance" in spec.scenarios else ())
    for s_ in scen:
        d = 1.0 if s_ == "disturbance" else 0.0
        out = max(out, abs(steady_state(plant, pid, s_) / plant.k - d))
    return out


def model_metrics(plant: FOPTD, pid: PID, spec: TuneSpec, order: int) -> tuple[float, Metrics]:
    """Objective and main metrics on a fine simulation of the Padé(order) loop.

    Order 0 (theta = 0) is the delay-free loop.
    """
    H = spec.horizon_for(plant)
    order = max(int(order), 1)
    ms_ = md = None
    if spec.simulates_setpoint:
        ms_ = step_metrics(simulate_pade(plant, pid, order, H, scenario="setpoint"))
    if "disturbance" in spec.scenarios:
        md = step_metrics(simulate_pade(plant, pid, order, H, scenario="disturbance"))
    main = ms_ if ms_ is not None else md
    assert main is not None
    return _objective_of(spec, ms_, md), main


# ----------------------------------------------------------------------------- NLP glue
class SolverCache:
    """Built NLPs keyed by :class:`optune.nlp.NLPKey` (build once, solve many times)."""

    def __init__(self) -> None:
        self._built: dict[NLPKey, BuiltNLP] = {}

    def get(self, key: NLPKey) -> BuiltNLP:
        if key not in self._built:
            self._built[key] = build(key)
        return self._built[key]

    def __len__(self) -> int:
        return len(self._built)


_DEFAULT_CACHE = SolverCache()


def _criterion_scale(spec: TuneSpec, Ts: float, k: float) -> tuple[float, float]:
    """Factors turning normalised criteria into plant units: (setpoint, disturbance)."""
    timew = 2 if spec.criterion in ("itae", "itse") else 1
    powk = 2 if spec.criterion in ("ise", "itse") else 1
    return Ts**timew, Ts**timew * abs(k) ** powk


def nlp_key(spec: TuneSpec, order: int, n_steps: int | None = None, tol: float = 1e-6,
            max_iter: int = 300, warm: bool = False) -> NLPKey:
    """The NLP graph key of ``spec`` at Padé ``order``."""
    c = spec.constraints
    cons = []
    if c.max_overshoot_pct is not None:
        cons.append("overshoot")
    if c.max_sensitivity is not None:
        cons.append("ms")
    if c.max_control is not None:
        cons.append("umax")
    if c.max_settling_time is not None:
        cons.append("settling")
    if c.max_rise_time is not None:
        cons.append("rise")
    scen = tuple(s for s in ("setpoint", "disturbance")
                 if (s == "setpoint" and spec.simulates_setpoint) or s in spec.scenarios)
    return NLPKey(structure=spec.structure, order=order, criterion=spec.criterion,
                  scenarios=scen, objective_scenarios=spec.scenarios,
                  filter_mode="n" if spec.filter_n is not None and spec.tf is None else "tf",
                  constraints=tuple(cons), signed_error=spec.signed_error,
                  n_steps=n_steps or spec.n_steps, tol=tol, max_iter=max_iter, warm=warm)


@dataclass(frozen=True)
class _Scaling:
    Ts: float
    sign: float
    tau_n: float
    theta_n: float

    @classmethod
    def of(cls, plant: FOPTD) -> _Scaling:
        Ts = plant.tau + plant.theta
        return cls(Ts=Ts, sign=math.copysign(1.0, plant.k), tau_n=plant.tau / Ts,
                   theta_n=plant.theta / Ts)

    def to_x(self, plant: FOPTD, pid: PID, st: Structure) -> np.ndarray:
        k = plant.k
        x = [k * pid.kp]
        if st.has_i:
            x.append(k * pid.ki * self.Ts)
        if st.has_d:
            x.append(k * pid.kd / self.Ts)
        return np.array(x, dtype=float)

    def from_x(self, plant: FOPTD, x: np.ndarray, spec: TuneSpec) -> PID:
        st = spec.structure
        k = plant.k
        kp = float(x[0]) / k
        ki = float(x[1]) / (k * self.Ts) if st.has_i else 0.0
        kd = float(x[-1]) * self.Ts / k if st.has_d else 0.0
        return spec.pid_from(kp, ki, kd)


def _param_vector(plant: FOPTD, spec: TuneSpec, sc: _Scaling, *, ov_margin: float = 0.0,
                  n_steps: int | None = None) -> np.ndarray:
    c = spec.constraints
    H = spec.horizon_for(plant)
    p = np.zeros(len(PARAMS))
    p[P["tau"]] = sc.tau_n
    p[P["theta"]] = sc.theta_n
    if not H > 1.25 * fine_span(sc.theta_n) * sc.Ts:
        raise ParameterError(
            f"horizon: must exceed 2.5 theta = {2.5 * plant.theta:g} s, got {H:g}")
    p[P["h"]], p[P["g"]] = coarse_grid(H / sc.Ts - fine_span(sc.theta_n), n_steps or spec.n_steps)
    if not p[P["h"]] > 0:
        raise ParameterError(f"horizon: too short for the grid, got {H:g} s")
    if spec.structure.has_d:
        p[P["tf"]] = spec.tf / sc.Ts if spec.tf is not None else float(spec.filter_n)
    else:
        p[P["tf"]] = 1.0
    p[P["b"]] = spec.b
    p[P["c"]] = spec.c
    ov = (c.max_overshoot_pct or 0.0) / 100.0 - ov_margin
    p[P["ov"]] = ov
    p[P["ms"]] = c.max_sensitivity if c.max_sensitivity is not None else 1.0
    um = c.max_control if c.max_control is not None else 1.0
    p[P["umax_r"]] = um * abs(plant.k)
    p[P["umax_d"]] = um
    p[P["ts"]] = c.max_settling_time / sc.Ts if c.max_settling_time is not None else 1e9
    p[P["tr"]] = c.max_rise_time / sc.Ts if c.max_rise_time is not None else 1e9
    ws, wd = spec.weights if spec.scenario == "both" else (1.0, 1.0)
    s_r, s_d = _criterion_scale(spec, sc.Ts, plant.k)
    # the NLP sums w J' in normalised units; weight so that the sum is in plant units / s_r
    p[P["w_r"]] = ws
    p[P["w_d"]] = wd * s_d / s_r
    p[P["scale"]] = 1.0   # the objective scale; tune() sets it from the starts
    p[P["tdmax"]] = derivative_time_max(plant) / sc.Ts
    p[P["tdmin"]] = 0.01 * min(plant.theta, plant.tau) / sc.Ts if plant.theta > 0 else 1e-4
    return p


def derivative_time_max(plant: FOPTD) -> float:
    """Upper bound on the derivative time Td = kd/kp in seconds: max(2 theta, 0.1 tau).

    Rules put Td between theta/3 (SIMC) and about theta/2 (Z-N); the bound leaves room
    and stops a filter tf = kd/(N kp) from turning the D term into a slow lead-lag.
    """
    return max(2.0 * plant.theta, 0.1 * plant.tau)


def _bounds(plant: FOPTD, spec: TuneSpec, sc: _Scaling) -> tuple[np.ndarray, np.ndarray]:
    st = spec.structure
    r = sc.theta_n
    kp_max = 20.0 * max(1.0, sc.tau_n / max(r, 1e-9))
    lo = [1e-6]
    hi = [kp_max]
    if st.has_i:
        lo.append(0.0)
        hi.append(20.0 * kp_max / max(min(sc.tau_n, 4 * r + 1e-9), 1e-3))
    if st.has_d:
        lo.append(0.0)
        hi.append(kp_max * max(r, 0.05))
    lo_a, hi_a = np.array(lo), np.array(hi)
    if spec.gain_bounds:
        fac = {"kp": 1.0, "ki": sc.Ts, "kd": 1.0 / sc.Ts}
        for i, n in enumerate(spec.gain_names):
            if n in spec.gain_bounds:
                a, b = spec.gain_bounds[n]
                a, b = sorted((a * plant.k * fac[n], b * plant.k * fac[n]))
                lo_a[i], hi_a[i] = max(lo_a[i], a), min(hi_a[i], b) if b > 0 else b
    return lo_a, hi_a


# ----------------------------------------------------------------------------- checks
def _precheck(plant: FOPTD, spec: TuneSpec) -> None:
    """Specifications that no controller can meet, and work beyond the simulator's
    limits (:func:`optune.simulate.check_work`: a ParameterError naming the horizon),
    found before solving."""
    c = spec.constraints
    H = spec.horizon_for(plant)
    check_spec_work(plant, spec)
    if c.max_settling_time is not None and spec.scenario != "disturbance":
        if c.max_settling_time <= plant.theta:
            raise InfeasibleSpecError(
                f"constraints.max_settling_time: {c.max_settling_time:g} s cannot be met: "
                f"the output cannot move before the delay theta = {plant.theta:g} s",
                constraint="max_settling_time")
    for name, val in (("max_settling_time", c.max_settling_time),
                      ("max_rise_time", c.max_rise_time)):
        if val is not None and val >= H:
            raise InfeasibleSpecError(
                f"constraints.{name}: {val:g} s is not below the horizon {H:g} s",
                constraint=name)
    if c.max_control is not None and spec.structure.has_i:
        # steady state of every simulated response, the same rule as verify(): |u| ->
        # r/|k| after a setpoint step, -> d = 1 after a load step, whatever the gains
        need = steady_state_control(plant, PID(kp=1.0, ki=1.0), spec)
        if c.max_control < need * (1 - 1e-9):
            raise InfeasibleSpecError(
                f"constraints.max_control: {c.max_control:g} cannot be met: the steady state "
                f"alone needs |u| = {need:g}", constraint="max_control")


def check_spec_work(plant: FOPTD, spec: TuneSpec) -> None:
    """Refuse (ParameterError) a horizon whose simulations exceed the simulator's limits:
    the exact delay with every gain's sensitivity (the polish) and the Padé loops of the
    orders the tuner may use (the highest automatic one, or the spec's)."""
    H = spec.horizon_for(plant)
    check_work(plant, None, H, n_gains=len(spec.gain_names))
    if plant.theta > 0.0:
        check_work(plant, None, H, pade_order=max(AUTO_ORDERS) if spec.pade_order == "auto"
                   else int(spec.pade_order))


def first_order(spec: TuneSpec) -> int:
    """The Padé order the tuner solves first: the spec's, or the first automatic one."""
    return int(spec.pade_order) if spec.pade_order != "auto" else AUTO_ORDERS[0]


def _verified_baselines(plant: FOPTD, spec: TuneSpec) -> list[tuple[str, PID, Verification]]:
    """(name, PID, verification on the exact delay) of every applicable baseline.

    Each rule's gains are built as the spec's controller (:meth:`TuneSpec.pid_from`:
    its filter *and* its setpoint weights b, c), so the verification, the report row
    and a baseline that wins as the tuner's answer all describe the same controller.
    """
    out = []
    for name, rule_pid in baselines_for(plant, spec.structure, spec.baselines,
                                        tf=spec.tf, filter_n=spec.filter_n):
        try:
            pid = spec.pid_from(rule_pid.kp, rule_pid.ki, rule_pid.kd)
            out.append((name, pid, verify(plant, pid, spec)))
        except ParameterError:
            continue
    return out


def _clip_to_bounds(spec: TuneSpec, pid: PID) -> PID:
    """``pid`` with each gain clipped into ``spec.gain_bounds`` (plant units)."""
    if not spec.gain_bounds:
        return pid
    g = {"kp": pid.kp, "ki": pid.ki, "kd": pid.kd}
    for n in spec.gain_names:
        if n in spec.gain_bounds:
            lo, hi = spec.gain_bounds[n]
            g[n] = min(max(g[n], lo), hi)
    return spec.pid_from(g["kp"], g["ki"], g["kd"])


def _baseline_candidates(plant: FOPTD, spec: TuneSpec,
                         base_vers: Sequence[tuple[str, PID, Verification]]
                         ) -> list[_Candidate]:
    """The baselines as answers the tuner may return.

    A rule whose gains leave ``spec.gain_bounds`` is not an admissible answer as it
    is: its gains clipped into the bounds are verified and take its place (named so).
    """
    out = []
    for name, pid, ver in base_vers:
        clipped = _clip_to_bounds(spec, pid)
        if clipped != pid:
            name, pid, ver = f"{name} clipped to gain_bounds", clipped, verify(plant, clipped,
                                                                               spec)
        out.append(_Candidate(f"baseline {name}", pid, ver.objective, ver.feasible,
                              "not an IPOPT result", 0, verification=ver))
    return out


def _detuned_candidates(plant: FOPTD, spec: TuneSpec,
                        base_vers: Sequence[tuple[str, PID, Verification]]
                        ) -> list[_Candidate]:
    """For each rule, its gains times the largest of :data:`DETUNE_FACTORS` that verifies
    (clipped into ``spec.gain_bounds``), as a candidate answer."""
    out = []
    for name, pid, _ in base_vers:
        for f in DETUNE_FACTORS:
            cand = _clip_to_bounds(spec, spec.pid_from(f * pid.kp, f * pid.ki, f * pid.kd))
            try:
                ver = verify(plant, cand, spec)
            except ParameterError:
                continue
            if ver.feasible:
                out.append(_Candidate(f"baseline {name} x{f:.3g}", cand, ver.objective, True,
                                      "not an IPOPT result", 0, verification=ver))
                break
    return out


def _baseline_row(plant: FOPTD, spec: TuneSpec, name: str, pid: PID, ver: Verification,
                  order: int) -> BaselineRow | None:
    """The report row of a verified baseline, with its Padé(``order``) model values."""
    try:
        jm, mm = model_metrics(plant, pid, spec, order)
    except ParameterError:
        return None
    return BaselineRow(name=name, pid=pid, verification=ver, objective_model=jm,
                       metrics_pade=mm, pade_order=order)


def baseline_rows(plant: FOPTD, spec: TuneSpec, order: int | None = None
                  ) -> list[BaselineRow]:
    """Every applicable baseline of ``spec``, verified on the exact delay.

    Model values (objective, metrics) are computed on the Padé(``order``) loop; None
    means the spec's order, or the first automatic one. Rules that cannot be evaluated
    for the plant are skipped (see :func:`optune.baselines.baselines_for`).
    """
    if order is None:
        order = first_order(spec)
    check_spec_work(plant, spec)
    rows = (_baseline_row(plant, spec, name, pid, ver, order)
            for name, pid, ver in _verified_baselines(plant, spec))
    return [r for r in rows if r is not None]


def _distance(a: PID, b: PID) -> float:
    """Largest relative difference of the gains (0 = same controller)."""
    out = 0.0
    for x, y in ((a.kp, b.kp), (a.ki, b.ki), (a.kd, b.kd)):
        scale = max(abs(x), abs(y), 1e-12)
        out = max(out, abs(x - y) / scale)
    return out


def _group(name: str) -> str:
    return name.split("[", 1)[0]


# ----------------------------------------------------------------------------- polish
def _polish(plant: FOPTD, pid0: PID, spec: TuneSpec, J0: float) -> PolishResult | None:
    """:func:`optune.polish.polish` with the tuner's gain bounds (plant units)."""
    sc = _Scaling.of(plant)
    lo_n, hi_n = _bounds(plant, spec, sc)
    st = spec.structure
    fac = np.array([1.0] + ([sc.Ts] if st.has_i else []) + ([1.0 / sc.Ts] if st.has_d else []))
    return polish(plant, pid0, spec, J0, lower=lo_n / (abs(plant.k) * fac),
                  upper=hi_n / (abs(plant.k) * fac), td_max=derivative_time_max(plant),
                  relative_tol=RELATIVE_TOL)


# ----------------------------------------------------------------------------- tune
def _starts(plant: FOPTD, spec: TuneSpec, sc: _Scaling, lo: np.ndarray, hi: np.ndarray
            ) -> list[tuple[str, PID, np.ndarray]]:
    rows = baselines_for(plant, spec.structure, spec.baselines,
                         tf=spec.tf, filter_n=spec.filter_n)
    out = []
    for name, pid in rows:
        # fill missing actions so the start has the run's structure
        kp, ki, kd = pid.kp, pid.ki, pid.kd
        if spec.structure.has_d and kd == 0.0:
            kd = 0.1 * kp * plant.theta
        if spec.structure.has_i and ki == 0.0:
            ki = kp / max(plant.tau, 1e-9)
        x = sc.to_x(plant, spec.pid_from(kp, ki, kd), spec.structure)
        out.append((name, pid, np.clip(x, lo, hi)))
    # a generic, rule-free start in the middle of the stable region
    x = [0.5 * sc.tau_n / max(sc.theta_n, 0.05) + 0.2]
    if spec.structure.has_i:
        x.append(x[0] / max(sc.tau_n, 0.2))
    if spec.structure.has_d:
        x.append(x[0] * sc.theta_n / 4)
    x = np.clip(np.array(x), lo, hi)
    out.append(("generic", sc.from_x(plant, x, spec), x))
    return out


def _feasible_start(built: BuiltNLP, x0: np.ndarray, p: np.ndarray, lo: np.ndarray
                    ) -> tuple[np.ndarray, float]:
    """Scale a start down (all gains by one factor) until it meets the model's constraints.

    The factor falls by 0.75 per step until the start is feasible, then
    :data:`START_BISECTIONS` bisections move it back up to the edge of the feasible set
    (within about 0.2 %): a warm start from a neighbouring plant's optimum stays next
    to it instead of a quarter of the way towards zero.
    """
    lbg, ubg = np.asarray(built.g_lb), np.asarray(built.g_ub)

    def violation(x: np.ndarray) -> float:
        g = np.asarray(built.cons(x, p)[0]).ravel()
        if not np.all(np.isfinite(g)):
            return math.inf
        return float(np.max(np.concatenate([[0.0], lbg - g, g - ubg])))

    best_x, best_v, best_a = x0, violation(x0), 1.0
    a = 1.0
    while best_v > 0.0 and a > 0.05:
        a *= 0.75
        x = np.maximum(x0 * a, lo)
        v = violation(x)
        if v < best_v:
            best_x, best_v, best_a = x, v, a
    if best_v == 0.0 and best_a < 1.0:
        lo_a, hi_a = best_a, best_a / 0.75      # feasible, infeasible
        for _ in range(START_BISECTIONS):
            mid = 0.5 * (lo_a + hi_a)
            x = np.maximum(x0 * mid, lo)
            if violation(x) == 0.0:
                lo_a, best_x, best_a = mid, x, mid
            else:
                hi_a = mid
    return best_x, best_a


def _solve(built: BuiltNLP, x0: np.ndarray, p: np.ndarray, lo: np.ndarray, hi: np.ndarray
           ) -> tuple[np.ndarray, str, bool, int, float]:
    t0 = time.perf_counter()
    sol = built.solver(x0=x0, p=p, lbx=lo, ubx=hi, lbg=built.g_lb, ubg=built.g_ub)
    st = built.solver.stats()
    x = np.array(sol["x"], dtype=float).ravel()
    return (x, str(st.get("return_status", "unknown")), bool(st.get("success", False)),
            int(st.get("iter_count", -1)), time.perf_counter() - t0)


#: IPOPT statuses after which the run continues with the exact Hessian
CONTINUE_STATUSES = ("Maximum_Iterations_Exceeded",)
#: iteration cap of that continuation
EXACT_MAX_ITER = 100


def _solve_start(built: BuiltNLP, cache: SolverCache, x0: np.ndarray, p: np.ndarray,
                 lo: np.ndarray, hi: np.ndarray
                 ) -> tuple[np.ndarray, str, bool, int, float, str | None]:
    """IPOPT from ``x0``; if the limited-memory Hessian stalls (iteration limit), continue
    from where it stopped with the exact Hessian.

    Returns x, the last run's IPOPT status, its success flag, the iterations and wall
    time of both runs, and the first run's status if it was continued (else None).

    On long, curved constraint boundaries (an M_s limit on a lag-dominant plant) the
    L-BFGS approximation ignores the constraints' curvature and crawls (steps of 1e-1
    for objective changes of 1e-6); Newton steps with the exact Hessian of the
    Lagrangian finish there in a few more iterations (7 or 8 measured at theta/tau =
    0.06). Elsewhere L-BFGS is the faster of the two, so it stays the first choice.
    The start's status is the continuation's; :func:`tune` names the stalled starts
    in a note.
    """
    x, status, ok, iters, wt = _solve(built, x0, p, lo, hi)
    if status in CONTINUE_STATUSES and built.key.hessian != "exact":
        exact = cache.get(replace(built.key, hessian="exact", max_iter=EXACT_MAX_ITER,
                                  warm=True))
        x2, status2, ok2, iters2, wt2 = _solve(exact, x, p, lo, hi)
        if np.all(np.isfinite(x2)):
            return x2, status2, ok2, iters + iters2, wt + wt2, status
    return x, status, ok, iters, wt, None


@dataclass(frozen=True)
class _Candidate:
    """A controller the tuner may return: an IPOPT outcome, a baseline or a polish."""

    name: str
    pid: PID
    objective: float                 # on the exact delay
    feasible: bool                   # verified on the exact delay
    status: str
    iterations: int
    polished: bool = False
    verification: Verification | None = None

    @classmethod
    def of_outcome(cls, o: StartOutcome, ver: Verification | None) -> _Candidate:
        return cls(o.name, o.pid, o.objective_exact, o.feasible_exact, o.status, o.iterations,
                   verification=ver)


def _model_merit(built: BuiltNLP, p: np.ndarray) -> Callable[[np.ndarray], float]:
    """The hill-valley test's merit on the model: the objective (in units of the start
    scale) plus :data:`MERIT_WEIGHT` times the largest constraint violation; ``inf``
    where the Padé loop is unstable (Routh-Hurwitz) or a value is not finite.

    An exact penalty rather than a hard feasibility test: the zero-overshoot feasible
    set is not convex, so a straight segment between two of its points leaves it by a
    little (1e-4 of overshoot measured) even inside one basin.
    """
    lbg, ubg = np.asarray(built.g_lb), np.asarray(built.g_ub)
    routh = np.array([n.startswith("routh") for n in built.g_names])
    scale = float(p[P["scale"]])

    def merit(x: np.ndarray) -> float:
        g, obj = built.cons(x, p)
        g = np.asarray(g).ravel()
        v = np.maximum(lbg - g, g - ubg)
        obj = float(obj) / scale
        if not (math.isfinite(obj) and np.all(np.isfinite(v))) or np.any(v[routh] > 0.0):
            return math.inf
        return obj + MERIT_WEIGHT * max(float(np.max(v, initial=0.0)), 0.0)

    return merit


def _run_starts(plant: FOPTD, spec: TuneSpec, sc: _Scaling, built: BuiltNLP,
                cache: SolverCache, p: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                starts: Sequence[tuple[str, PID, np.ndarray]], s_r: float, *,
                skip_basins: bool,
                ) -> tuple[list[tuple[StartOutcome, Verification | None]], list[SkippedStart],
                           list[str]]:
    """IPOPT from every start, each verified on the exact delay.

    Each start is first scaled into the model's feasible set. With ``skip_basins``
    the starts run best-first (model objective of the scaled start) and a start that
    the hill-valley test (:mod:`optune.multistart`) places in the basin of an optimum
    already found is skipped. Returns the outcomes with their verifications, the
    skipped starts and the names of starts whose run was continued with the exact
    Hessian.
    """
    order = built.key.order
    scaled = [(name, pid0, *_feasible_start(built, x0, p, lo)) for name, pid0, x0 in starts]
    # objective scale: the best scaled start's objective (an O(1) objective for IPOPT)
    p = p.copy()
    vals = [float(built.cons(xs, p)[1]) for _, _, xs, _ in scaled]
    finite = [v for v in vals if math.isfinite(v) and v > 0]
    p[P["scale"]] = min(finite) if finite else 1.0
    merit = _model_merit(built, p)
    prepared = [(name, pid0, xs, shrink, merit(xs) if skip_basins else 0.0)
                for name, pid0, xs, shrink in scaled]
    if skip_basins:
        prepared.sort(key=lambda s: s[4])     # stable: ties keep the given order
    outcomes: list[tuple[StartOutcome, Verification | None]] = []
    skipped: list[SkippedStart] = []
    continued: list[str] = []
    optima: list[tuple[str, np.ndarray, float]] = []
    for name, pid0, xs, shrink, f_start in prepared:
        shared = basin_of(merit, xs, f_start, optima) if skip_basins and optima else None
        if shared is not None:
            skipped.append(SkippedStart(name=name, start=pid0, start_scale=shrink,
                                        pade_order=order, basin_of=shared))
            continue
        x, status, ok, iters, wt, stalled = _solve_start(built, cache, xs, p, lo, hi)
        if stalled is not None:
            continued.append(f"{name}@pade{order}")
        pid = sc.from_x(plant, x, spec)
        j_model = model_values(built, x, p)[0] * s_r
        ver: Verification | None
        try:
            ver = verify(plant, pid, spec)
            j_exact, feas, viol = ver.objective, ver.feasible, ver.violations
        except ParameterError as exc:
            ver, j_exact, feas, viol = None, math.inf, False, (str(exc),)
        outcomes.append((StartOutcome(
            name=name, start=pid0, start_scale=shrink, pade_order=order, status=status,
            success=ok, iterations=iters, wall_time_s=wt, pid=pid, objective_model=j_model,
            objective_exact=j_exact, feasible_exact=feas, violations=viol), ver))
        if ok and skip_basins:
            optima.append((name, x, merit(x)))
    return outcomes, skipped, continued


def _best_outcome(outs: Sequence[StartOutcome]) -> StartOutcome:
    """The best run of one order: converged and verified first, then verified, then any."""
    good = [o for o in outs if o.success and o.feasible_exact]
    cand = good or [o for o in outs if o.feasible_exact] or list(outs)
    return min(cand, key=lambda o: (not o.feasible_exact, o.objective_exact))


def _select(plant: FOPTD, spec: TuneSpec, cands: Sequence[_Candidate],
            model_best: StartOutcome, *, n_polish: int, first_only: bool,
            notes: list[str], done: list[PID]) -> _Candidate | None:
    """The best verified candidate, after the exact-delay polish of the most promising.

    The Padé model can be exploited (derivative kicks, ringing), so the polish starts
    from the best few *exact-feasible* candidates, whichever produced them, and from the
    model's best point if that one fails the exact check but has a better objective
    (the polish can restore feasibility). A polish result replaces the incumbent only
    if it verifies and improves the objective. Returns None if nothing verifies.

    ``done`` holds the starts and results of earlier polishes (appended to here): a
    polish from within :data:`POLISH_DISTINCT` of one of them would end where that one
    did, so it is not run again.
    """
    feas = sorted((c for c in cands if c.feasible and math.isfinite(c.objective)),
                  key=lambda c: c.objective)
    best = feas[0] if feas else None
    if not spec.polish:
        return best

    def fresh(pid: PID, others: Sequence[PID]) -> bool:
        return all(_distance(pid, q) > POLISH_DISTINCT for q in others)

    chosen: list[_Candidate] = []
    for c in feas:
        if not c.polished and fresh(c.pid, [d.pid for d in chosen]) and fresh(c.pid, done):
            chosen.append(c)
        if len(chosen) == n_polish:
            break
    # the model's best point, if it misses the exact check narrowly, is usually the
    # closest to the exact optimum: the polish restores feasibility from there
    if not model_best.feasible_exact and fresh(model_best.pid, done) and (
            best is None or model_best.objective_exact < best.objective):
        chosen.insert(0, _Candidate(model_best.name, model_best.pid,
                                    model_best.objective_exact, False, model_best.status,
                                    model_best.iterations))
        chosen = chosen[:POLISH_STARTS]
    for c in chosen:
        j0 = c.objective
        pol = _polish(plant, c.pid, spec, max(j0, 1e-12) if math.isfinite(j0) else 1.0)
        done.append(c.pid)
        if pol is None:
            continue
        done.append(pol.pid)
        ver = verify(plant, pol.pid, spec)
        pid_p, how = pol.pid, f"{pol.iterations} SLSQP iterations, {pol.gradients}"
        if ver.feasible and not c.feasible:
            # the polish restored feasibility from an infeasible start; where a limit is
            # discontinuous in the gains (settling or rise time) it may have gone far past
            # the edge: the best feasible point on the segment back to the start
            pid_e, ver_e, n_e = _edge_search(plant, spec, pol.pid, ver, c.pid)
            if ver_e.objective < ver.objective:
                pid_p, ver, how = pid_e, ver_e, f"{how}, then {n_e} bisections to the edge"
        if ver.feasible and (best is None or ver.objective < best.objective * (1 - 1e-9)):
            notes.append(f"exact-delay polish from {c.name}: {j0:.6g} -> {ver.objective:.6g}"
                         f" ({how})")
            best = _Candidate(c.name, pid_p, ver.objective, True,
                              f"{c.status}; polished on the exact delay ({pol.message})",
                              c.iterations, polished=True, verification=ver)
            if first_only:
                break
    return best


def _edge_search(plant: FOPTD, spec: TuneSpec, feasible: PID, ver: Verification,
                 target: PID) -> tuple[PID, Verification, int]:
    """The best verified point found by :data:`EDGE_BISECTIONS` bisections of the segment
    from ``feasible`` (verified as ``ver``) towards the infeasible ``target``."""
    best, best_ver = feasible, ver
    lo, hi = 0.0, 1.0        # fraction of the way to the target: feasible, infeasible
    for _ in range(EDGE_BISECTIONS):
        t = 0.5 * (lo + hi)
        g = {n: (1 - t) * getattr(feasible, n) + t * getattr(target, n)
             for n in ("kp", "ki", "kd")}
        pid = spec.pid_from(g["kp"], g["ki"], g["kd"])
        try:
            v = verify(plant, pid, spec)
        except ParameterError:
            hi = t
            continue
        if v.feasible:
            lo = t
            if v.objective < best_ver.objective:
                best, best_ver = pid, v
        else:
            hi = t
    return best, best_ver, EDGE_BISECTIONS


def _tighten(plant: FOPTD, spec: TuneSpec, sc: _Scaling, cache: SolverCache,
             start: StartOutcome, start_ver: Verification | None, order: int,
             lo: np.ndarray, hi: np.ndarray, s_r: float,
             notes: list[str]) -> list[tuple[StartOutcome, Verification]]:
    """Re-solve from ``start`` (verified as ``start_ver``, None if it could not be) with
    the model's overshoot bound tightened by the excess seen on the exact delay (then
    twice it), until a solution verifies."""
    built = cache.get(nlp_key(spec, order, warm=True))
    ver0 = start_ver if start_ver is not None else verify(plant, start.pid, spec)
    excess = ver0.metrics.overshoot_pct - \
        spec.constraints.max_overshoot_pct   # type: ignore[operator]
    tried: list[tuple[StartOutcome, Verification]] = []
    for factor in (1.0, 2.0):
        if not excess > 0:
            break
        ov_margin = factor * excess / 100.0 + 1e-5
        notes.append(f"tightening the model's overshoot bound by {100 * ov_margin:.3g} pp")
        p = _param_vector(plant, spec, sc, ov_margin=ov_margin)
        p[P["scale"]] = max(start.objective_model / s_r, 1e-12)
        x, status, ok, iters, wt = _solve(
            built, sc.to_x(plant, start.pid, spec.structure), p, lo, hi)
        pid = sc.from_x(plant, x, spec)
        ver = verify(plant, pid, spec)
        jn = model_values(built, x, p)[0]
        tried.append((StartOutcome(
            name=f"{start.name}+margin", start=start.pid, start_scale=1.0, pade_order=order,
            status=status, success=ok, iterations=iters, wall_time_s=wt, pid=pid,
            objective_model=float(jn) * s_r, objective_exact=ver.objective,
            feasible_exact=ver.feasible, violations=ver.violations), ver))
        if ver.feasible:
            break
    return tried


def tune(
    plant: FOPTD,
    spec: TuneSpec | None = None,
    *,
    cache: SolverCache | None = None,
    progress: Callable[[str], None] | None = None,
    warm_starts: Sequence[tuple[str, PID]] = (),
    baseline_starts: bool = True,
    start_order: int | None = None,
    **kwargs: Any,
) -> TuneResult:
    """Optimal PID gains for ``plant`` under ``spec``, verified on the exact delay.

    Parameters
    ----------
    plant : FOPTD
    spec : TuneSpec, optional
        The problem; keyword arguments build one if not given (``tune(plant,
        criterion="ise", constraints=Constraints(max_overshoot_pct=5))``).
    cache : SolverCache, optional
        Built solvers to reuse (default: a module-level cache, so repeated calls and
        studies build each NLP once).
    progress : callable, optional
        Called with a short message at each stage.
    warm_starts : sequence of (name, PID), optional
        Extra starting points (e.g. the solution of a neighbouring study point). With
        the baselines they run best-first (the model's objective at the scaled start).
    baseline_starts : bool
        Start IPOPT from every applicable baseline too (default). With False only
        ``warm_starts`` (or the generic start if there are none) are used; the baselines
        are still evaluated and reported.
    start_order : int, optional
        With ``pade_order: "auto"``: the first Padé order to try, e.g. the order a
        neighbouring study point ended with (its optimum is the warm start; screening
        on a lower order first would only repeat it). Orders below it are skipped.

    Returns
    -------
    TuneResult
        ``verified`` is True only if the returned gains meet every constraint on the
        exact delay; otherwise the result is the least-bad candidate, flagged.

    Raises
    ------
    InfeasibleSpecError
        If the specification provably cannot be met (before solving), or every start
        of IPOPT ends in an infeasibility status.
    ParameterError
        For invalid arguments.

    Notes
    -----
    With ``pade_order: "auto"`` the multi-start runs on Padé(2); starts that the
    hill-valley test places in the basin of an optimum already found are skipped (and
    reported). The best candidates are polished on the exact delay; the order is raised
    (IPOPT on Padé(6) from the best verified controller, then the polish again) unless
    that controller verifies and its Padé-model objective is within 1 % of the exact one.
    """
    t_start = time.perf_counter()
    if spec is None:
        spec = TuneSpec(**kwargs)
    elif kwargs:
        spec = replace(spec, **kwargs)
    if not isinstance(plant, FOPTD):
        raise ParameterError(f"plant: must be an FOPTD, got {type(plant).__name__}")
    cache = _DEFAULT_CACHE if cache is None else cache
    say = progress or (lambda msg: None)
    _precheck(plant, spec)
    sc = _Scaling.of(plant)
    lo, hi = _bounds(plant, spec, sc)
    st = spec.structure
    starts = [(name, pid, np.clip(sc.to_x(plant, spec.pid_from(pid.kp, pid.ki, pid.kd), st),
                                  lo, hi))
              for name, pid in warm_starts]
    base_starts = _starts(plant, spec, sc, lo, hi)
    if baseline_starts:
        starts += base_starts
    elif not starts:
        starts = base_starts[-1:]
    notes: list[str] = []
    s_r, _ = _criterion_scale(spec, sc.Ts, plant.k)

    # baselines on the exact delay: candidates now, report rows at the end (with the
    # model values of the Padé order actually used)
    say("verifying baselines on the exact delay")
    base_vers = _verified_baselines(plant, spec)
    base_cands = _baseline_candidates(plant, spec, base_vers)

    if plant.theta == 0.0:
        orders: tuple[int, ...] = (0,)  # no delay: the model is exact, no Padé factor
        notes.append("theta = 0: no delay, the NLP model is the exact loop (Padé order 0)")
    else:
        orders = AUTO_ORDERS if spec.pade_order == "auto" else (int(spec.pade_order),)
        if spec.pade_order == "auto" and start_order is not None:
            orders = tuple(o for o in orders if o >= start_order) or orders[-1:]
    outcomes: list[StartOutcome] = []
    skipped: list[SkippedStart] = []
    continued: list[str] = []   # starts whose L-BFGS run hit the iteration limit
    inc: _Candidate | None = None          # the best verified controller so far
    model_best: StartOutcome | None = None  # the best IPOPT run of the last order
    model_best_ver: Verification | None = None
    model_at: tuple[PID, int, float, Metrics] | None = None   # Padé values at inc
    polished_from: list[PID] = []          # starts and results of the polishes so far
    # a warm-started call (a study's chain) polishes only its best candidate
    n_polish = POLISH_STARTS if baseline_starts else 1
    order_used = orders[0]
    for oi, order in enumerate(orders):
        # the multi-start runs on a coarser grid (half the steps); later orders refine
        # the best controller so far on the full grid
        screening = oi == 0 and len(orders) > 1
        n_steps = max(spec.n_steps // SCREEN_STEP_DIVISOR, 100) if screening else spec.n_steps
        # later orders start from the best controller so far, a chained study point
        # from its neighbour's optimum: both are warm starts (small initial barrier)
        warm = oi > 0 or (bool(warm_starts) and not baseline_starts)
        key = nlp_key(spec, order, n_steps, tol=SCREEN_TOL if screening else 1e-6,
                      max_iter=SCREEN_MAX_ITER if screening else 300, warm=warm)
        say(f"building/solving Padé({order}) NLP ({n_steps} steps)")
        built = cache.get(key)
        if oi == 0:
            run_starts = starts
        else:
            src = inc if inc is not None else _Candidate.of_outcome(model_best, None)  # type: ignore[arg-type]
            tag = "+polish" if src.polished else ""
            run_starts = [(f"{src.name}@pade{order_used}{tag}", src.pid,
                           sc.to_x(plant, src.pid, st))]
        p = _param_vector(plant, spec, sc, n_steps=n_steps)
        runs, order_skipped, order_continued = _run_starts(
            plant, spec, sc, built, cache, p, lo, hi, run_starts, s_r,
            skip_basins=oi == 0 and len(run_starts) > 1)
        order_out = [o for o, _ in runs]
        outcomes.extend(order_out)
        skipped.extend(order_skipped)
        continued.extend(order_continued)
        if oi == 0 and not any(o.success and o.feasible_exact for o in order_out) \
                and all("Infeasible" in o.status for o in order_out):
            # every start says infeasible: name the worst constraint group
            g, _ = built.cons(sc.to_x(plant, order_out[0].pid, st), p)
            g = np.array(g).ravel()
            lbg, ubg = np.array(built.g_lb), np.array(built.g_ub)
            viol = np.maximum(lbg - g, g - ubg)
            worst = _group(built.g_names[int(np.argmax(viol))])
            raise InfeasibleSpecError(
                f"constraints: no {st.value.upper()} controller found that meets "
                f"them on the Padé({order}) model; the most violated is {worst} "
                f"(IPOPT: {order_out[0].status})", constraint=worst)
        model_best = _best_outcome(order_out)
        model_best_ver = next(v for o, v in runs if o is model_best)
        order_used = order
        cands = [_Candidate.of_outcome(o, v) for o, v in runs]
        cands += base_cands if oi == 0 else []
        cands += [inc] if inc is not None else []
        if spec.polish:
            say(f"polishing on the exact delay (Padé({order}) candidates)")
        inc = _select(plant, spec, cands, model_best, n_polish=n_polish,
                      first_only=not baseline_starts, notes=notes, done=polished_from)
        if inc is None:
            why = "no candidate verifies on the exact delay"
        else:
            j_m, m_m = model_metrics(plant, inc.pid, spec, order)
            model_at = (inc.pid, order, j_m, m_m)
            gap = abs(j_m - inc.objective) / max(abs(inc.objective), 1e-300)
            if gap < MODEL_GAP:
                break
            why = (f"at the best verified controller the model's objective differs from the "
                   f"exact one by {100 * gap:.2f} %")
        if oi + 1 < len(orders):
            notes.append(f"Padé({order}): {why}; raising the order")
        elif inc is not None and spec.pade_order == "auto":
            notes.append(f"Padé({order}): {why}, above {100 * MODEL_GAP:g} %, and no higher "
                         "automatic order; the answer itself is verified on the exact delay")
    assert model_best is not None
    if skipped:
        notes.append(f"{len(skipped)} of {len(starts)} starts skipped: the hill-valley test "
                     f"put each in the basin of an optimum already found on the Padé("
                     f"{skipped[0].pade_order}) model (listed with the starts)")
    if continued:
        notes.append(f"IPOPT with the limited-memory Hessian reached its iteration limit "
                     f"from {len(continued)} start(s) ({', '.join(continued[:4])}"
                     f"{', ...' if len(continued) > 4 else ''}); each continued from there "
                     "with the exact Hessian (its status is the one reported)")
    if inc is None and base_vers:
        # nothing verifies: the rules detuned (all gains by one factor) are candidates
        # too, so that a controller meeting every constraint wins over "UNVERIFIED"
        detuned = _detuned_candidates(plant, spec, base_vers)
        notes.append(f"no candidate verifies: {len(detuned)} detuned rule(s) verify "
                     f"(gains x {DETUNE_FACTORS[0]:g} .. {DETUNE_FACTORS[-1]:.2g})")
        if detuned:
            inc = _select(plant, spec, detuned, model_best, n_polish=1, first_only=True,
                          notes=notes, done=polished_from)
    # the model's answer fails on the exact delay and nothing repaired it (no candidate
    # verifies, or the polish is off): tighten the model's overshoot bound by the
    # observed excess (then twice it) and re-solve from the model's best point; a
    # tightened solution counts only if it verifies and beats the incumbent
    if spec.constraints.max_overshoot_pct is not None and (
            inc is None or (not spec.polish and not model_best.feasible_exact)):
        tried = _tighten(plant, spec, sc, cache, model_best, model_best_ver, order_used,
                         lo, hi, s_r, notes)
        outcomes.extend(o for o, _ in tried)
        if any(o.feasible_exact for o, _ in tried):
            inc = _select(plant, spec, [_Candidate.of_outcome(o, v) for o, v in tried]
                          + ([inc] if inc is not None else []),
                          _best_outcome([o for o, _ in tried]), n_polish=1,
                          first_only=True, notes=notes, done=polished_from)
    final = inc if inc is not None else _Candidate.of_outcome(model_best, None)
    ver = final.verification if final.verification is not None else \
        verify(plant, final.pid, spec)
    x_fin = sc.to_x(plant, final.pid, st)
    at_bound = [n for n, xv, h_ in zip(spec.gain_names, x_fin, hi, strict=True)
                if xv >= 0.99 * h_]
    if at_bound:
        notes.append(f"{', '.join(at_bound)} at the upper gain bound: the problem may be "
                     "unbounded without a max_control or max_sensitivity limit")
    if model_at is not None and model_at[0] == final.pid and model_at[1] == order_used:
        j_model, m_pade = model_at[2], model_at[3]
    else:
        j_model, m_pade = model_metrics(plant, final.pid, spec, order_used)
    rows = (_baseline_row(plant, spec, name, pid, bver, order_used)
            for name, pid, bver in base_vers)
    base_rows = [r for r in rows if r is not None]
    ipopt_ok = any(o.success for o in outcomes)
    # success: verified on the exact delay, and IPOPT converged on the model at least once
    success = ver.feasible and ipopt_ok
    if not ipopt_ok:
        notes.append("no IPOPT run reported success (see starts)")
    if not ver.feasible:
        notes.append("UNVERIFIED: the best controller found fails on the exact delay: "
                     + "; ".join(ver.violations))
    return TuneResult(
        plant=plant, spec=spec, pid=final.pid, verified=ver.feasible, success=success,
        status=final.status, objective_model=j_model, objective_exact=ver.objective,
        verification=ver, metrics_pade=m_pade, pade_order=order_used,
        warm_start=final.name, iterations=final.iterations,
        wall_time_s=time.perf_counter() - t_start, starts=tuple(outcomes),
        baselines=tuple(base_rows), polished=final.polished, notes=tuple(notes),
        skipped=tuple(skipped))


def tune_config(cfg: TuneConfig, **kwargs: Any) -> TuneResult:
    """:func:`tune` for a validated config (:func:`optune.config.load_config`)."""
    return tune(cfg.plant, TuneSpec.from_config(cfg), **kwargs)
