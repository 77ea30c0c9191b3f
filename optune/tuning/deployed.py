"""Optimal gains for the controller as deployed: sampled, saturating, with anti-windup (issue 21).

:func:`deploy` is the tuner of a spec with a sample time (``TuneSpec.deployed``), which
:func:`optune.tune` calls after the idealised (continuous) problem; :func:`deploy_robust`
the same on a set of plants (below)::

    continuous   optune.tune on the same plant, criterion and constraints (the reference:
                 its gains typed into the deployed controller are the row "continuous
                 optimum as deployed")
    starts       the continuous optimum, every applicable rule (optune.rules), the
                 continuous optimum detuned (DETUNE_FACTORS); ranked by the penalised
                 exact objective on the deployed loop, the best N_NLP_STARTS others and
                 the continuous optimum go to IPOPT
    nlp          IPOPT on the deployed NLP (optune.tuning.deployed_nlp: the exact ZOH plant,
                 the controller's difference equations, a smooth saturation in a homotopy
                 SAT_EPS), each outcome evaluated on the exact hybrid loop
    exact        Nelder-Mead on the exact hybrid loop (optune.analysis.deployed) of the
                 penalised objective (exact l1 penalty on the overshoot and M_s excess, a
                 sampled-loop pole on or outside the unit circle refused) from the best
                 N_POLISH candidates: with output limits always (the NLP's clip is
                 smoothed), without them only if the best NLP outcome fails the
                 verification (the NLP's loop is then the exact one, to quadrature)
    verify       every candidate and row on the exact hybrid loop (below); the result is
                 the best verified one, never an unverified one reported as verified

Verification (:func:`check_deployed`): on the exact hybrid simulation
(:func:`~optune.analysis.deployed.simulate_deployed`, the continuous output between
samples) at the full step and, with output limits (the loop is not linear then), at the
fractions :data:`CHECK_FRACTIONS` of it (setpoint and load step alike): the overshoot
bound (within :data:`~optune.analysis.verification.OVERSHOOT_TOL_PCT`), every response
settled in its last tenth of the horizon (|y - y_final| <= 2 % of its largest
deviation), the linear sampled loop's poles inside the unit circle
(:func:`~optune.analysis.deployed.sampled_loop`) and M_s on the unit circle
(:func:`~optune.analysis.deployed.sampled_sensitivity`, within
:data:`~optune.analysis.verification.RELATIVE_TOL`). Without limits the loop is linear:
one step size stands for all.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from scipy.optimize import minimize

from ..analysis.deployed import (
    delay_split,
    sampled_frequency_metrics,
    sampled_loop,
    sampled_sensitivity,
    simulate_deployed,
)
from ..analysis.frequency import FrequencyMetrics
from ..analysis.metrics import Metrics
from ..analysis.robust import Checker, PlantSet, RobustVerification, screen_set, verify_set
from ..analysis.verification import (
    OVERSHOOT_TOL_PCT,
    LoopFigures,
    Verification,
    excess,
    measure,
    violation_text,
)
from ..errors import InfeasibleSpecError, ParameterError, SolverError
from ..model.controller import PID, Structure
from ..model.discrete import TUNE, Implementation, discretise, tracking_time_rule
from ..model.plants import Plant
from ..rules import baselines_for
from ..spec import Constraints, TuneSpec, plant_horizon
from .deployed_nlp import (
    AO_MAX,
    DeployedBuilt,
    DeployedKey,
    build_deployed,
    deployed_key,
    deployed_params,
)
from .result import (
    DeployedCheck,
    DeployedResult,
    DeployedRow,
    RobustBaseline,
    RobustRound,
    TuneResult,
)
from .scaling import derivative_time_max
from .solver import DEFAULT_CACHE, SolverCache

__all__ = ["AO_MIN", "CHECK_FRACTIONS", "DETUNE_FACTORS", "N_NLP_STARTS", "N_POLISH",
           "PENALTY", "ROBUST_CUTS", "ROBUST_EVALS_PER_VAR", "ROBUST_PENALTY", "ROBUST_ROUNDS",
           "SAT_EPS", "STRICT_PENALTY", "TUNE", "DeployedCheck", "DeployedResult",
           "DeployedRobust", "DeployedRow", "DeployedSolverCache", "check_deployed", "deploy",
           "deploy_robust", "deployed_checker", "deployed_rows", "deployed_spec",
           "verify_deployed"]

#: Fractions of setpoint_step / load_step checked with output limits.
CHECK_FRACTIONS = (1.0, 0.5, 0.25, 0.1)
#: Gain factors of the detuned continuous optimum (starts).
DETUNE_FACTORS = (0.85, 0.7, 0.5)
#: IPOPT starts beyond the continuous optimum, and Nelder-Mead polishes.
N_NLP_STARTS = 1
N_POLISH = 1
#: The smooth saturation's eps, as fractions of the step's input scale (one level: a
#: homotopy from 0.05 ended farther from the optimum with clamping, PID on the paper's
#: plant at +-2: ITAE 0.3735 against 0.3016 from 0.005 alone and 0.2906 by the global
#: search; the same answers with back-calculation, 15 % faster).
SAT_EPS = (0.005,)
#: Smallest back-calculation gain Ts/Tt of the search (Tt <= Ts/AO_MIN).
AO_MIN = 1e-4
#: Exact l1 penalty of the polish: objective units (J/J_ref) per percentage point of
#: overshoot excess, per unit of relative M_s excess.
PENALTY = 1.0
#: The penalty of a second polish where the first stopped just outside a bound.
STRICT_PENALTY = 100.0
#: The polish aims this far inside the overshoot bound (percentage points).
OVERSHOOT_MARGIN = 0.2 * OVERSHOOT_TOL_PCT
#: Nelder-Mead's evaluation cap per variable.
NM_EVALS_PER_VAR = 150
#: Settled: |y - y_final| in the last tenth of the horizon within this fraction of the
#: response's largest deviation.
SETTLED_BAND = 0.02


class DeployedSolverCache:
    """Built deployed NLPs keyed by :class:`~optune.tuning.deployed_nlp.DeployedKey`, kept
    among the other objects of a :class:`~optune.tuning.solver.SolverCache` (most recently
    used last; :meth:`trim` and :meth:`clear` drop them as the solver cache's)."""

    def __init__(self, store: SolverCache | None = None) -> None:
        self._store = SolverCache() if store is None else store

    def get(self, key: DeployedKey) -> DeployedBuilt:
        """The built NLP of ``key``, built on first use."""
        built: DeployedBuilt = self._store.other(key, lambda: build_deployed(key))
        return built

    def trim(self, keep: int) -> int:
        """Drop all but the ``keep`` most recently used objects of the store."""
        return self._store.trim(keep)

    def clear(self) -> int:
        """Drop every object of the store."""
        return self._store.clear()


#: The deployed NLPs of the process, kept in the solver cache of the continuous ones
#: (:data:`optune.tuning.solver.DEFAULT_CACHE`), so one trim bounds both.
DEFAULT_DEPLOYED_CACHE = DeployedSolverCache(DEFAULT_CACHE)


# ----------------------------------------------------------------------------- problem
@dataclass(frozen=True)
class _Problem:
    """The deployed problem: the plant, the spec (its implementation, constraints, step
    sizes) and the resolved horizon and implementation."""

    plant: Plant
    spec: TuneSpec
    impl: Implementation             # tracking_time a number or "rule"
    horizon: float

    @property
    def structure(self) -> Structure:
        return self.spec.structure

    @property
    def criterion(self) -> str:
        return self.spec.criterion

    @property
    def scenario(self) -> str:
        return self.spec.scenario

    @property
    def weights(self) -> tuple[float, float]:
        return self.spec.weights

    @property
    def tf(self) -> float | None:
        return self.spec.tf

    @property
    def filter_n(self) -> float | None:
        return self.spec.filter_n

    @property
    def max_overshoot_pct(self) -> float | None:
        return self.spec.constraints.max_overshoot_pct

    @property
    def max_sensitivity(self) -> float | None:
        return self.spec.constraints.max_sensitivity

    @property
    def setpoint_step(self) -> float:
        return self.size("setpoint")

    @property
    def load_step(self) -> float:
        return self.size("disturbance")

    @property
    def objective_scenarios(self) -> tuple[str, ...]:
        return self.spec.scenarios

    @property
    def scenarios(self) -> tuple[str, ...]:
        """The responses simulated: the objective's and those a constraint is measured on
        (a setpoint step for the overshoot or the rise time)."""
        s = set(self.objective_scenarios)
        if self.spec.simulates_setpoint:
            s.add("setpoint")
        return tuple(x for x in ("setpoint", "disturbance") if x in s)

    @property
    def fractions(self) -> tuple[float, ...]:
        """The step sizes checked, as fractions of the full ones: with output limits the
        loop is nonlinear (:data:`CHECK_FRACTIONS`); without, one size stands for all."""
        return CHECK_FRACTIONS if self.impl.limited else (1.0,)

    @property
    def frequency_keys(self) -> tuple[str, ...]:
        """The constraints given that are measured on the frequency response."""
        return tuple(c.key for c, _ in self.spec.constraints.given()
                     if c.scope == "frequency")

    @property
    def td_max(self) -> float:
        """Upper bound of Td = kd/kp (s): the Padé tuner's
        (:func:`~optune.tuning.scaling.derivative_time_max`)."""
        return derivative_time_max(self.plant)

    @property
    def td_min(self) -> float:
        """Lower bound of Td with tf = kd/(N kp) (s): the Padé tuner's (a finite filter
        pole), 1 % of min(theta, the fastest time scale)."""
        fast = self.plant.time_scales()[0]
        return 0.01 * min(self.plant.theta, fast) if self.plant.theta > 0 else 1e-4

    def size(self, scenario: str) -> float:
        """The full step of ``scenario``: the spec's with output limits, 1 without (the
        loop is linear: every figure but the integrals and |u| is size-free)."""
        if not self.impl.limited:
            return 1.0
        return self.spec.setpoint_step if scenario == "setpoint" else self.spec.load_step

    def pid(self, kp: float, ki: float, kd: float, b: float, c: float) -> PID:
        """The spec's controller (:meth:`~optune.spec.TuneSpec.pid_from`) with weights
        ``b``, ``c``."""
        return replace(self.spec.pid_from(kp, ki, kd), b=b, c=c)


# ----------------------------------------------------------------------------- verification
def _settled(res: Any, horizon: float) -> bool:
    y, t = res.y, res.t
    if not np.all(np.isfinite(y)) or not math.isfinite(res.y_final):
        return False
    dev = np.abs(y - res.y_final)
    tail = dev[t >= 0.9 * horizon]
    return bool(tail.size and np.max(tail) <= SETTLED_BAND * max(float(np.max(dev)), 1e-300))


def _objective_of(prob: _Problem, mets: dict[str, Metrics]) -> float:
    ws, wd = prob.weights if prob.scenario == "both" else (1.0, 1.0)
    J = 0.0
    for s in prob.objective_scenarios:
        J += (ws if s == "setpoint" else wd) * float(getattr(mets[s], prob.criterion))
    return J


def _runs(prob: _Problem, pid: PID, impl: Implementation, fracs: Sequence[float]
          ) -> list[tuple[float, dict[str, Any]]]:
    """The exact hybrid responses at each fraction of the full steps (setpoint and load
    alike): [(fraction, {scenario: DeployedResponse})]."""
    out = []
    for f in fracs:
        out.append((f, {s: simulate_deployed(prob.plant, pid, impl, prob.horizon, scenario=s,
                                             size=f * prob.size(s))
                        for s in prob.scenarios}))
    return out


def _time_figures(prob: _Problem, pid: PID, runs: dict[str, Any],
                  frequency: FrequencyMetrics) -> LoopFigures:
    return LoopFigures(prob.plant, pid, prob.spec,
                       runs["setpoint"].metrics if "setpoint" in runs else None,
                       runs["disturbance"].metrics if "disturbance" in runs else None,
                       frequency)


def _check(prob: _Problem, pid: PID, impl: Implementation) -> DeployedCheck:
    """Verify ``pid`` run as ``impl``: every given constraint at every checked step size
    (the worst counts), the linear sampled loop's poles, settling, the objective."""
    fm = sampled_frequency_metrics(prob.plant, pid, impl)
    sizes: list[tuple[str, float, float, bool]] = []
    bad: list[tuple[str, str]] = []
    worst: dict[str, float] = {}
    failed_at: dict[str, float] = {}
    full: dict[str, Any] = {}
    for f, runs in _runs(prob, pid, impl, prob.fractions):
        if f == 1.0:
            full = runs
        for s, res in runs.items():
            ok = _settled(res, prob.horizon)
            ov = float(res.metrics.overshoot_pct) if s == "setpoint" else math.nan
            sizes.append((s, f * prob.size(s), ov, ok))
            if not ok:
                bad.append(("settled", f"{s} step {f * prob.size(s):g}: not settled in the "
                                       "last tenth of the horizon"))
        figures = _time_figures(prob, pid, runs, fm)
        for con, limit in prob.spec.constraints.given():
            if con.scope == "frequency" and f != 1.0:
                continue
            value = measure(con.key, figures)
            if value is None:
                continue
            if con.key not in worst or excess(con.key, value, limit) > excess(
                    con.key, worst[con.key], limit):
                worst[con.key] = value
            if excess(con.key, value, limit) > 0.0 and con.key not in failed_at:
                failed_at[con.key] = f       # said once, at the step size it fails first
    for con, limit in prob.spec.constraints.given():
        if con.key in failed_at:
            f = failed_at[con.key]
            where = "" if con.scope == "frequency" else (
                " (the worst over the step sizes checked; the largest failing: "
                f"x{f:g} of the full step"
                + (", between samples included)" if con.key == "max_overshoot_pct" else ")"))
            bad.append((con.key, violation_text(con.key, worst[con.key], limit,
                                                prob.spec.time_unit) + where))
    rho = sampled_loop(prob.plant, pid, impl).spectral_radius
    if not rho < 1.0:
        bad.insert(0, ("stable", f"the linear sampled loop is unstable (spectral radius "
                                 f"{rho:.6g})"))
    mets = {s: r.metrics for s, r in full.items()}
    J = _objective_of(prob, mets)
    if not math.isfinite(J):
        bad.append(("objective", "the objective is not finite"))
    main = mets["setpoint"] if "setpoint" in mets else mets["disturbance"]
    return DeployedCheck(pid=pid, implementation=impl, objective=J, metrics=main,
                         metrics_disturbance=mets.get("disturbance"), frequency=fm,
                         sizes=tuple(sizes), spectral_radius=float(rho),
                         violations=tuple(m for _, m in bad), failed=tuple(k for k, _ in bad),
                         measured=worst)


# ----------------------------------------------------------------------------- variables
@dataclass(frozen=True)
class _Vars:
    """The decision variables: names, the gains' scales, bounds; to and from a PID."""

    prob: _Problem
    names: tuple[str, ...]
    scale: dict[str, float]
    b: float | str
    c: float | str
    tt: float | str                  # a number, "rule" or "tune"

    def lo_hi(self) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = [], []
        for n in self.names:
            if n in ("kp", "ki", "kd"):
                lo.append(0.0)
                hi.append(20.0)
            elif n == "ao":
                lo.append(AO_MIN)
                hi.append(AO_MAX)
            else:
                lo.append(0.0)
                hi.append(1.0)
        return np.array(lo), np.array(hi)

    def x_of(self, pid: PID, Tt: float | None) -> np.ndarray:
        vals = {"kp": pid.kp / self.scale["kp"], "ki": pid.ki / self.scale["ki"],
                "kd": pid.kd / self.scale["kd"], "b": pid.b, "c": pid.c,
                "ao": (self.prob.impl.sample_time or 1.0) / Tt if Tt else 0.1}
        lo, hi = self.lo_hi()
        return np.clip(np.array([vals[n] for n in self.names]), lo, hi)

    def of_x(self, x: Sequence[float] | np.ndarray) -> tuple[PID, Implementation]:
        v = dict(zip(self.names, (float(a) for a in x), strict=True))
        kp = v["kp"] * self.scale["kp"]
        ki = v.get("ki", 0.0) * self.scale["ki"]
        kd = v.get("kd", 0.0) * self.scale["kd"]
        b = v.get("b", self.b if not isinstance(self.b, str) else 1.0)
        c = v.get("c", self.c if not isinstance(self.c, str) else 1.0)
        pid = self.prob.pid(kp, ki, kd, b, c)
        return pid, _implementation(self.prob, pid, self.tt, v.get("ao"))


def _variables(prob: _Problem, ref: PID, T: float) -> tuple[_Vars, bool]:
    """The decision variables about ``ref`` (the gains scaled by its, T the time scale of a
    missing ki or kd), b, c and Ts/Tt where the spec tunes them; and whether Tt is tuned."""
    spec, impl = prob.spec, prob.impl
    T = max(T, 1e-9)
    scale = {"kp": abs(ref.kp) or 1.0, "ki": abs(ref.ki) or abs(ref.kp) / T or 1.0,
             "kd": abs(ref.kd) or 0.1 * abs(ref.kp) * T or 1.0}
    if prob.plant.k < 0:
        scale = {k: -v for k, v in scale.items()}
    st = spec.structure
    tune_tt = (spec.tracking_time == TUNE and impl.limited
               and impl.anti_windup == "back_calculation" and st.has_i)
    names = ("kp",) + (("ki",) if st.has_i else ()) + (("kd",) if st.has_d else ())
    names += (("b",) if spec.b == TUNE else ()) + (("c",) if spec.c == TUNE else ())
    names += ("ao",) if tune_tt else ()
    return _Vars(prob=prob, names=names, scale=scale, b=spec.b, c=spec.c,
                 tt=spec.tracking_time), tune_tt


def _implementation(prob: _Problem, pid: PID, tt: float | str, ao: float | None
                    ) -> Implementation:
    """The problem's implementation with the tracking time resolved to a number."""
    impl = prob.impl
    if impl.anti_windup != "back_calculation" or pid.ki == 0.0:
        return impl
    if ao is not None:
        return replace(impl, tracking_time=float(impl.sample_time) / ao)  # type: ignore[arg-type]
    if tt == "rule" or tt == TUNE:
        return replace(impl, tracking_time=tracking_time_rule(pid))
    return replace(impl, tracking_time=float(tt))


# ----------------------------------------------------------------------------- stages
def _penalised(prob: _Problem, pid: PID, impl: Implementation, J_ref: float,
               fracs: Sequence[float], penalty: float = PENALTY) -> float:
    """J/J_ref + PENALTY (the positive excesses of the given constraints, :func:`excess`:
    the overshoot in points aimed :data:`OVERSHOOT_MARGIN` inside its bound, the others
    relative; the Td bounds of the Padé tuner); unstable or non-finite loops 1e3 + ...
    (the polish's objective)."""
    J, viol = _parts(prob, pid, impl, J_ref, fracs)
    return J + penalty * viol


def _parts(prob: _Problem, pid: PID, impl: Implementation, J_ref: float,
           fracs: Sequence[float]) -> tuple[float, float]:
    """(J/J_ref, the summed excesses) of :func:`_penalised`; a loop that fails outright
    (unstable: 1e3 + its spectral radius; not simulable or not finite: 1e6) as (that, 0)."""
    try:
        rho = sampled_loop(prob.plant, pid, impl).spectral_radius
    except ParameterError:
        return 1e6, 0.0
    if not rho < 1.0:
        return 1e3 + rho, 0.0
    viol = 0.0
    given = prob.spec.constraints.given()
    freq = [(c, lim) for c, lim in given if c.scope == "frequency"]
    timed = [(c, lim) for c, lim in given if c.scope != "frequency"]
    fm: FrequencyMetrics | None = None
    if [c.key for c, _ in freq] == ["max_sensitivity"]:
        ms = sampled_sensitivity(prob.plant, pid, impl, points=400).ms
        viol += max(0.0, ms / float(prob.max_sensitivity) - 1.0 + 1e-6)  # type: ignore[arg-type]
    elif freq:
        fm = sampled_frequency_metrics(prob.plant, pid, impl)
        for c, lim in freq:
            value = measure(c.key, LoopFigures(prob.plant, pid, prob.spec, None, None, fm))
            if value is not None:
                viol += max(0.0, excess(c.key, value, lim) + 1e-6)
    if fm is None and any(c.key != "max_overshoot_pct" for c, _ in timed):
        fm = sampled_frequency_metrics(prob.plant, pid, impl)   # the figures' record
    mets: dict[str, Metrics] = {}
    for f, runs in _runs(prob, pid, impl, fracs):
        if f == 1.0:
            mets = {s: r.metrics for s, r in runs.items()}
        for c, lim in timed:
            if c.key == "max_overshoot_pct":
                if "setpoint" not in runs:
                    continue
                met = runs["setpoint"].metrics
                yf = abs(f * prob.size("setpoint"))
                raw = 100.0 * (met.peak / yf - 1.0) if math.isfinite(met.peak) else math.inf
                viol += max(0.0, raw - (lim - OVERSHOOT_MARGIN))
                continue
            assert fm is not None
            value = measure(c.key, _time_figures(prob, pid, runs, fm))
            if value is not None:
                viol += max(0.0, excess(c.key, value, lim))
    if pid.kd != 0.0:
        td = pid.kd / pid.kp
        viol += max(0.0, td / prob.td_max - 1.0)
        if prob.tf is None:
            viol += max(0.0, 1.0 - td / prob.td_min)
    J = _objective_of(prob, mets)
    if not (math.isfinite(J) and math.isfinite(viol)):
        return 1e6, 0.0
    return J / J_ref, viol


def _polish(prob: _Problem, var: _Vars, x0: np.ndarray, J_ref: float,
            fracs: Sequence[float], evals_per_var: int = NM_EVALS_PER_VAR,
            penalty: float = PENALTY) -> np.ndarray:
    """Nelder-Mead on the penalised exact objective, in the bounded variables."""
    return _nelder_mead(var, x0, lambda pid, impl: _penalised(prob, pid, impl, J_ref, fracs,
                                                              penalty), evals_per_var)


def _nelder_mead(var: _Vars, x0: np.ndarray,
                 fun: Callable[[PID, Implementation], float],
                 evals_per_var: int = NM_EVALS_PER_VAR) -> np.ndarray:
    """Bounded Nelder-Mead on ``fun`` of the controller, in the variables of ``var``."""
    lo, hi = var.lo_hi()

    def f(x: np.ndarray) -> float:
        return fun(*var.of_x(np.clip(x, lo, hi)))

    n = x0.size
    simplex = [x0]
    for i in range(n):
        y = x0.copy()
        step = 0.05 * (abs(y[i]) if y[i] != 0.0 else 0.05 * (hi[i] - lo[i]))
        y[i] = y[i] + step if y[i] + step <= hi[i] else y[i] - step
        simplex.append(y)
    res = minimize(f, x0, method="Nelder-Mead", bounds=list(zip(lo, hi, strict=True)),
                   options={"initial_simplex": np.array(simplex), "xatol": 1e-6,
                            "fatol": 1e-9, "maxfev": evals_per_var * n,
                            "adaptive": n > 3})
    return np.clip(np.asarray(res.x, dtype=float), lo, hi)


def _nlp_solve(prob: _Problem, var: _Vars, built: DeployedBuilt, base: dict[str, float],
               x0: np.ndarray) -> tuple[np.ndarray, str, int]:
    lo, hi = var.lo_hi()
    x = x0
    status, iters = "not_run", 0
    levels = SAT_EPS if prob.impl.limited else (SAT_EPS[-1],)
    umag = _input_scale(prob)
    for eps in levels:
        p = deployed_params(built.key, prob.plant, {**base, "eps": eps * umag})
        try:
            sol = built.solver(x0=x, p=p, lbx=lo, ubx=hi, lbg=built.g_lb, ubg=built.g_ub)
        except RuntimeError as exc:
            raise SolverError(f"IPOPT: the deployed solve failed in CasADi: {exc}",
                              status="casadi_error") from exc
        stats = built.solver.stats()
        status = str(stats.get("return_status", "unknown"))
        iters += int(stats.get("iter_count", 0))
        xn = np.array(sol["x"], dtype=float).ravel()
        if not np.all(np.isfinite(xn)):
            break
        x = np.clip(xn, lo, hi)
    return x, status, iters


def _input_scale(prob: _Problem) -> float:
    lo, hi = prob.impl.output_limits or (-1.0, 1.0)
    span = [abs(v) for v in (lo, hi) if math.isfinite(v) and v != 0.0]
    return min(span) if span else 1.0


def _param_base(prob: _Problem, var: _Vars, J_ref: float) -> dict[str, float]:
    Ts = float(prob.impl.sample_time)  # type: ignore[arg-type]
    _, phi = delay_split(prob.plant.theta, Ts)
    lo, hi = prob.impl.output_limits or (-math.inf, math.inf)
    big = 1e6 * max(1.0, _input_scale(prob))
    tt = var.tt
    ao = Ts / float(tt) if not isinstance(tt, str) else 0.0
    return {"Ts": Ts, "phi": phi,
            "tf": float(prob.tf if prob.tf is not None else (prob.filter_n or 10.0)),
            "b": 1.0 if isinstance(var.b, str) else float(var.b),
            "c": 1.0 if isinstance(var.c, str) else float(var.c),
            "ao": ao, "lo": lo if math.isfinite(lo) else -big,
            "hi": hi if math.isfinite(hi) else big, "eps": 0.0,
            "ov": (prob.max_overshoot_pct or 0.0) / 100.0,
            "ms": float(prob.max_sensitivity or 1.0), "r": prob.setpoint_step,
            "d": prob.load_step, "w_r": prob.weights[0] if prob.scenario == "both" else 1.0,
            "w_d": prob.weights[1] if prob.scenario == "both" else 1.0, "scale": J_ref,
            "k": float(prob.plant.k), "s_kp": var.scale["kp"], "s_ki": var.scale["ki"],
            "s_kd": var.scale["kd"], "tdmax": prob.td_max, "tdmin": prob.td_min}


# ----------------------------------------------------------------------------- the call
def _check_steady_state(prob: _Problem) -> None:
    """Refuse limits the steady state needs more than (with integral action the final u is
    fixed: r/k after a setpoint step on a stable plant, 0 on an integrating one, -d after
    a load step)."""
    if not (prob.impl.limited and prob.structure.has_i):
        return
    lo, hi = prob.impl.output_limits  # type: ignore[misc]
    for s in prob.scenarios:
        if s == "setpoint":
            need = 0.0 if prob.plant.integrating else prob.setpoint_step / prob.plant.k
        else:
            need = -prob.load_step
        if not lo <= need <= hi:
            raise InfeasibleSpecError(
                f"output_limits: [{lo:g}, {hi:g}] cannot hold the steady state of the "
                f"{s} step {prob.size(s):g}: it needs u = {need:.4g}",
                constraint="output_limits")


def deployed_spec(structure: str | Structure = "pid", implementation: Any = None, *,
                  criterion: str = "itae", scenario: str = "setpoint",
                  weights: tuple[float, float] = (1.0, 1.0), horizon: float | None = None,
                  max_overshoot_pct: float | None = None,
                  max_sensitivity: float | None = None, setpoint_step: float = 1.0,
                  load_step: float = 1.0, b: float | str = 1.0, c: float | str = 1.0,
                  tracking_time: float | str | None = None, tf: float | None = None,
                  filter_n: float | None = None) -> TuneSpec:
    """The :class:`~optune.spec.TuneSpec` of a deployed problem given by keywords: a
    sampled ``implementation`` (:class:`~optune.model.discrete.Implementation`; its
    ``tracking_time`` unless one is given) and the spec's fields of the same names (the
    overshoot and M_s limits), e.g. for ``optune.tune(plant, deployed_spec(...))``.

    Raises
    ------
    ParameterError
        ``implementation: ...`` for a continuous one, else what TuneSpec refuses.
    """
    if not isinstance(implementation, Implementation) or not implementation.sampled:
        raise ParameterError("implementation: must be an Implementation with a sample_time")
    impl = implementation
    return TuneSpec(structure=Structure.parse(structure), criterion=criterion,
                    scenario=scenario,
                    weights=weights, horizon=horizon, tf=tf, filter_n=filter_n, b=b, c=c,
                    constraints=Constraints(max_overshoot_pct=max_overshoot_pct,
                                            max_sensitivity=max_sensitivity),
                    sample_time=impl.sample_time, discretisation=impl.discretisation,
                    output_limits=impl.output_limits, anti_windup=impl.anti_windup,
                    tracking_time=impl.tracking_time if tracking_time is None
                    else tracking_time,
                    setpoint_step=setpoint_step, load_step=load_step)


def _problem(plant: Plant, spec: TuneSpec) -> _Problem:
    return _Problem(plant=plant, spec=spec, impl=spec.implementation,
                    horizon=spec.horizon_for(plant))


def verify_deployed(plant: Plant, pid: PID, spec: TuneSpec) -> DeployedCheck:
    """Verify ``pid`` run as ``spec`` deploys it on the exact hybrid loop (module
    docstring): the verification the deployed tuner applies to its result and rows
    (tracking_time "tune" checked as "rule").

    Raises
    ------
    ParameterError
        A spec without a sample time, or what
        :func:`~optune.analysis.deployed.simulate_deployed` refuses.
    """
    if spec.sample_time is None:
        raise ParameterError("sample_time: the controller as deployed needs one (> 0)")
    prob = _problem(plant, spec)
    return _check(prob, pid, _implementation(prob, pid, prob.impl.tracking_time, None))


def check_deployed(plant: Plant, pid: PID, implementation: Implementation, *,
                   criterion: str = "itae", scenario: str = "setpoint",
                   weights: tuple[float, float] = (1.0, 1.0), horizon: float | None = None,
                   max_overshoot_pct: float | None = None,
                   max_sensitivity: float | None = None, setpoint_step: float = 1.0,
                   load_step: float = 1.0) -> DeployedCheck:
    """:func:`verify_deployed` with the problem given by keywords (``pid``'s own filter
    and setpoint weights; the implementation as given, its tracking time included).

    Raises
    ------
    ParameterError
        A continuous implementation, a step size <= 0, or what
        :func:`~optune.analysis.deployed.simulate_deployed` refuses.
    """
    spec = deployed_spec(pid.structure, implementation, criterion=criterion, scenario=scenario,
                    weights=weights, horizon=horizon, max_overshoot_pct=max_overshoot_pct,
                    max_sensitivity=max_sensitivity, setpoint_step=setpoint_step,
                    load_step=load_step, b=pid.b, c=pid.c, tracking_time=None,
                    tf=pid.tf if pid.kd != 0.0 else None, filter_n=None)
    return _check(_problem(plant, spec), pid, implementation)


def _rules(plant: Plant, spec: TuneSpec) -> list[tuple[str, PID]]:
    """The rules of the spec (its ``baselines``, default all) that apply to ``plant``."""
    rules = baselines_for(plant, spec.structure, tf=spec.tf, filter_n=spec.filter_n)
    return [(n, p) for n, p in rules if spec.baselines is None or n in spec.baselines]


def deployed_rows(plant: Plant, spec: TuneSpec, reference: PID | None = None
                  ) -> tuple[list[DeployedRow], list[str]]:
    """The rows of a comparison as deployed: every applicable rule (and, with
    ``reference``, that controller first as "continuous optimum as deployed") run as the
    spec's implementation, each with its own tracking time (``tracking_time: rule`` or
    ``tune``: the rule's), checked on the exact hybrid loop (:func:`check_deployed`'s
    checks).

    Each rule's controller takes the setpoint weights of ``reference``, or without one
    the spec's filter and weights (:meth:`~optune.spec.TuneSpec.pid_from`, b and c
    ``tune`` as 1). The notes say which rules could not run as deployed.

    Raises
    ------
    ParameterError
        Without ``spec.sample_time``.
    InfeasibleSpecError
        Output limits the steady state needs more than (with integral action).
    """
    if spec.sample_time is None:
        raise ParameterError("sample_time: the controller as deployed is sampled "
                             "(give the scan time, > 0)")
    prob = _problem(plant, spec)
    _check_steady_state(prob)
    tt = spec.tracking_time

    def as_deployed(pid: PID) -> tuple[PID, Implementation]:
        return pid, _implementation(prob, pid, "rule" if isinstance(tt, str) else tt, None)

    rows: list[DeployedRow] = []
    notes: list[str] = []
    if reference is not None:
        rows.append(DeployedRow("continuous optimum as deployed",
                                _check(prob, *as_deployed(reference))))
    for name, rp in _rules(plant, spec):
        try:
            rp = (replace(rp, b=reference.b, c=reference.c) if reference is not None
                  else spec.pid_from(rp.kp, rp.ki, rp.kd))
            rows.append(DeployedRow(name, _check(prob, *as_deployed(rp))))
        except ParameterError as exc:       # e.g. a rule without integral action and Tt
            notes.append(f"row {name}: not run as deployed ({exc})")
    return rows, notes


def deploy(plant: Plant, spec: TuneSpec, *, continuous: TuneResult,
           cache: DeployedSolverCache | None = None) -> DeployedResult:
    """Optimal gains of the controller as deployed (module docstring).

    Parameters
    ----------
    plant : FOPTD, SOPTD, IPTD or RationalPlant
    spec : TuneSpec
        With a ``sample_time``: the implementation, its limits and anti-windup, the
        setpoint weights and tracking time (numbers, "rule" or "tune"), the step sizes
        and the constraints (each measured on the exact hybrid loop, the frequency ones
        on the sampled loop's frequency response).
    continuous : TuneResult
        optune.tune's result for the idealised problem (:meth:`TuneSpec.continuous`):
        the first start and the row "continuous optimum as deployed" (``optune.tune``
        with a deployed spec computes it and calls this function).
    cache : DeployedSolverCache, optional
        Built deployed NLPs to reuse (default: a module-level cache).

    Returns
    -------
    DeployedResult
        ``verified`` only if the exact hybrid loop meets every constraint; otherwise the
        least-bad candidate, flagged, with its violations.

    Raises
    ------
    ParameterError
        A spec without a sample time.
    InfeasibleSpecError
        Output limits the steady state needs more than (with integral action).
    SolverError
        If CasADi/IPOPT fail in a way no result can come from.
    """
    t_start = time.perf_counter()
    if spec.sample_time is None:
        raise ParameterError("sample_time: the controller as deployed is tuned sampled "
                             "(give the scan time, > 0)")
    st = spec.structure
    bs, cs, tt = spec.b, spec.c, spec.tracking_time
    prob = _problem(plant, spec)
    base_impl = prob.impl
    max_overshoot_pct, max_sensitivity = prob.max_overshoot_pct, prob.max_sensitivity
    notes: list[str] = list(base_impl.notes)
    if not base_impl.limited and (spec.setpoint_step != 1.0 or spec.load_step != 1.0):
        notes.append("setpoint_step, load_step: without output limits the loop is linear; "
                     "the figures are those of unit steps (they scale with the step)")
    cont = continuous
    ref = cont.pid
    rows, row_notes = deployed_rows(plant, spec, ref)   # refuses limits the steady state exceeds
    notes += row_notes

    # ---------------------------------------------------------------- variables
    var, tune_tt = _variables(prob, ref, plant_horizon(plant) / 10.0)

    J_ref = max(rows[0].check.objective, 1e-12) if math.isfinite(rows[0].check.objective) \
        else 1.0
    # with limits the smallest checked step (as good as unsaturated) too
    fr_polish: tuple[float, ...] = ((1.0, CHECK_FRACTIONS[-1])
                                    if base_impl.limited and max_overshoot_pct is not None
                                    else (1.0,))

    def tt_of(pid: PID) -> float | None:
        if not tune_tt:
            return None
        return tracking_time_rule(pid)

    # ---------------------------------------------------------------- starts
    cands: list[tuple[str, np.ndarray]] = [("continuous optimum", var.x_of(ref, tt_of(ref)))]
    for f in DETUNE_FACTORS:
        p = replace(ref, kp=f * ref.kp, ki=f * ref.ki, kd=f * ref.kd,
                    tf=ref.tf if spec.tf is not None or ref.kd == 0 else ref.tf)
        cands.append((f"continuous optimum x{f:g}", var.x_of(p, tt_of(p))))
    for name, rp in _rules(plant, spec):
        if st.has_i and rp.ki == 0.0:
            continue
        cands.append((name, var.x_of(replace(rp, b=ref.b, c=ref.c), tt_of(rp))))
    scored = sorted(((_penalised(prob, *var.of_x(x), J_ref, fr_polish), i, n, x)
                     for i, (n, x) in enumerate(cands)), key=lambda a: (a[0], a[1]))
    chosen = [cands[0]] + [(n, x) for _, i, n, x in scored if i != 0][:N_NLP_STARTS]

    # ---------------------------------------------------------------- nlp
    key = deployed_key(plant, float(base_impl.sample_time), st, prob.horizon,  # type: ignore[arg-type]
                       discretisation=base_impl.discretisation, limited=base_impl.limited,
                       anti_windup=base_impl.anti_windup,
                       filter_mode="tf" if spec.tf is not None else "n", tune_b=bs == TUNE,
                       tune_c=cs == TUNE, tune_tt=tune_tt, criterion=spec.criterion,
                       scenarios=prob.scenarios, objective_scenarios=prob.objective_scenarios,
                       overshoot=max_overshoot_pct is not None,
                       ms=max_sensitivity is not None,
                       signed_error=(max_overshoot_pct == 0.0 and spec.scenario == "setpoint"
                                     and spec.criterion in ("iae", "itae")),
                       tt_rule=isinstance(tt, str))
    built = (cache or DEFAULT_DEPLOYED_CACHE).get(key)
    base = _param_base(prob, var, J_ref)
    pool: list[tuple[float, str, np.ndarray]] = []
    nlp_rows = []
    for name, x0 in chosen:
        x, status, iters = _nlp_solve(prob, var, built, base, x0)
        F = _penalised(prob, *var.of_x(x), J_ref, fr_polish)
        nlp_rows.append((name, status, iters, F * J_ref))
        pool.append((F, f"nlp from {name}", x))
        pool.append((_penalised(prob, *var.of_x(x0), J_ref, fr_polish), name, x0))
    pool.sort(key=lambda a: a[0])

    # ---------------------------------------------------------------- exact stage
    def verified_best(pool_: list[tuple[float, str, np.ndarray]], fracs: tuple[float, ...]
                      ) -> tuple[DeployedCheck, bool]:
        checks: list[tuple[DeployedCheck, bool]] = [(_check(prob, *var.of_x(x)), False)
                                                    for _, _name, x in pool_]
        # without limits the NLP's loop is the exact one (to the quadrature of the
        # criterion and the overshoot seen at the Gauss points): polish only if its best
        # outcome fails the verification; with limits (a smoothed clip and clamping)
        # always
        polished_x: list[np.ndarray] = []
        if prob.impl.limited or not checks[0][0].verified:
            for _, _name, x in pool_[:N_POLISH]:
                polished_x.append(_polish(prob, var, x, J_ref, fracs))
                checks.append((_check(prob, *var.of_x(polished_x[-1])), True))
        ok = [c for c in checks if c[0].verified]
        if not ok and polished_x:
            # the polish stopped just outside a bound (an l1 penalty below the bound's
            # multiplier at the zero-overshoot corner): again, from there, harder
            xp = _polish(prob, var, polished_x[0], J_ref, fracs, penalty=STRICT_PENALTY)
            checks.append((_check(prob, *var.of_x(xp)), True))
            ok = [c for c in checks if c[0].verified]
        if ok:
            best = min(ok, key=lambda c: c[0].objective)
        else:
            best = min(checks, key=lambda c: (len(c[0].violations), c[0].objective))
        return best[0], best[1]

    best, polished = verified_best(pool, fr_polish)
    if base_impl.limited and not best.verified and prob.max_overshoot_pct is not None:
        # a smaller step overshoots: polish with every checked size
        notes.append("the polish re-run on every checked step size (a smaller step "
                     "overshot)")
        best, polished = verified_best(pool, CHECK_FRACTIONS)
    Tt = best.implementation.tracking_time
    if tune_tt and isinstance(Tt, float) and Tt >= 0.999 * float(base_impl.sample_time) / AO_MIN:  # type: ignore[arg-type]
        notes.append(f"tracking_time: {Tt:.4g} {spec.time_unit}, at the search's upper end "
                     f"Ts/{AO_MIN:g}: "
                     "back-calculation does not pay here (the loop is best without it)")
    if not best.verified:
        notes.append("no candidate verified on the exact hybrid loop: the least-bad one is "
                     "returned, flagged; violations: " + "; ".join(best.violations))
    return DeployedResult(pid=best.pid, implementation=best.implementation,
                          controller=discretise(best.pid, best.implementation), check=best,
                          verified=best.verified, rows=tuple(rows), continuous=cont,
                          nlp=tuple(nlp_rows), polished=polished,
                          wall_time_s=time.perf_counter() - t_start, notes=tuple(notes))


# ----------------------------------------------------------------------------- robust sets
#: Rounds of the deployed design-set loop at most, and the plants added per round.
ROBUST_ROUNDS = 4
ROBUST_CUTS = 3
#: Nelder-Mead evaluations per variable of a design-set polish.
ROBUST_EVALS_PER_VAR = 60
#: The design set's exact l1 penalty (objective units per percentage point of overshoot
#: excess, per unit of relative excess): above the constraints' multipliers at the
#: zero-overshoot corner of the plants of a set, where PENALTY stops short.
ROBUST_PENALTY = STRICT_PENALTY


@dataclass(frozen=True)
class DeployedRobust:
    """What :func:`deploy_robust` found (turned into a TuneResult by the pipeline).

    Attributes
    ----------
    result : DeployedResult
        The answer as deployed on the nominal plant (its rows, its discrete algorithm).
    plants : PlantSet
    verification : RobustVerification
        The answer checked on the set, every plant on the exact hybrid loop.
    design : tuple of (Plant, str)
        The design set of the last polish, each plant with its role.
    rounds : tuple of RobustRound
    horizon : float
    nominal : DeployedResult
        The nominal plant's deployed optimum.
    nominal_on_set : RobustVerification
        That optimum checked on the set.
    baselines : tuple of RobustBaseline
        Every row of ``result`` (the continuous optimum and the rules, each as deployed
        with its own tracking time) checked on the set as the rules of a continuous robust
        run are (:func:`~optune.analysis.robust.screen_set`), on the exact hybrid loop.
    """

    result: DeployedResult
    plants: PlantSet
    verification: RobustVerification
    design: tuple[tuple[Plant, str], ...]
    rounds: tuple[RobustRound, ...]
    horizon: float
    nominal: DeployedResult
    nominal_on_set: RobustVerification
    baselines: tuple[RobustBaseline, ...] = ()


def deployed_checker(implementation: Implementation) -> Checker:
    """The per-plant check of :func:`~optune.analysis.robust.verify_set` for a controller
    run as ``implementation`` (its tracking time as resolved): the exact hybrid loop."""
    def check(plant: Plant, pid: PID, spec: TuneSpec) -> Verification:
        return _check(_problem(plant, spec), pid, implementation).verification()

    return check


def deploy_robust(plant: Plant, spec: TuneSpec, *, continuous: TuneResult,
                  progress: Callable[[str], None] | None = None,
                  cache: DeployedSolverCache | None = None) -> DeployedRobust:
    """The controller as deployed on a set of plants (``spec.is_robust``): a cutting-plane
    loop on the exact hybrid loop.

    1. the nominal plant's deployed optimum (:func:`deploy`, from the nominal plant's
       continuous optimum ``continuous.robust.nominal``) and the robust continuous optimum
       as deployed are the starts;
    2. a design set D: the nominal plant and the extra plants (with ``robust: mean`` the
       objective's plants, the box's centre and vertices, too);
    3. round r: Nelder-Mead on the design set's penalised objective (the robust mode's
       aggregate of each plant's criterion plus every plant's constraint excesses, each
       on the exact hybrid loop) from the best start;
    4. the answer is checked on the set (:func:`~optune.analysis.robust.verify_set` with
       :func:`deployed_checker`: the grid and the local worst-case searches); the worst
       plant of each violated quantity joins D; it stops when the check passes
       (VERIFIED on every plant checked), a round adds no plant, or after
       :data:`ROBUST_ROUNDS` rounds (UNVERIFIED: the least-violating answer).

    Raises
    ------
    ParameterError
        A spec without a sample time.
    InfeasibleSpecError
        Output limits a base plant's steady state needs more than.
    """
    if spec.sample_time is None:
        raise ParameterError("sample_time: the controller as deployed needs one (> 0)")
    t0 = time.perf_counter()
    say = progress if progress is not None else (lambda _msg: None)
    pset = PlantSet.of(plant, spec)
    H = pset.horizon(spec)
    spec_h = replace(spec, horizon=H)
    for q, _role in pset.base_plants():
        _check_steady_state(_problem(q, spec_h.nominal()))
    rob = continuous.robust
    cont_nominal = rob.nominal if rob is not None else continuous
    say("the nominal plant as deployed")
    nom = deploy(plant, spec_h.nominal(), continuous=cont_nominal, cache=cache)
    prob0 = _problem(plant, spec_h.nominal())
    ref = nom.pid
    impl0 = prob0.impl
    var, tune_tt = _variables(prob0, ref, H / 10.0)
    J_ref = max(nom.objective, 1e-12) if math.isfinite(nom.objective) else 1.0
    fracs: tuple[float, ...] = ((1.0, CHECK_FRACTIONS[-1]) if impl0.limited
                                and prob0.max_overshoot_pct is not None else (1.0,))

    def tt_of(pid: PID, impl: Implementation) -> float | None:
        tt = impl.tracking_time
        return float(tt) if tune_tt and not isinstance(tt, str) else (
            tracking_time_rule(pid) if tune_tt else None)

    design: list[tuple[Plant, str]] = [(plant, "nominal")] + [(q, "extra")
                                                               for q in pset.extras]
    if spec.robust == "mean":
        design = list(pset.base_plants())
    objective_plants = (pset.objective_plants() if spec.robust == "mean" else (plant,))

    def merit(pid: PID, impl: Implementation) -> float:
        Js, viol = [], 0.0
        for q, _role in design:
            J, v = _parts(_problem(q, spec_h.nominal()), pid, impl, J_ref, fracs)
            if J >= 1e3:            # unstable or not simulable on a design plant
                return J
            viol += v
            if spec.robust == "worst" or any(q is p for p in objective_plants):
                Js.append(J)
        agg = max(Js) if spec.robust == "worst" else float(np.mean(Js))
        return agg + ROBUST_PENALTY * viol

    cands = [var.x_of(nom.pid, tt_of(nom.pid, nom.implementation))]
    cp = continuous.pid
    cands.append(var.x_of(cp, tt_of(cp, _implementation(prob0, cp, spec.tracking_time, None))))

    def check_on_set(x: np.ndarray) -> tuple[PID, Implementation, RobustVerification]:
        pid, impl = var.of_x(x)
        rv = verify_set(pset, pid, spec_h, design=[q for q, r in design if r == "design"],
                        checker=deployed_checker(impl), progress=say)
        return pid, impl, rv

    rounds: list[RobustRound] = []
    best: tuple[float, np.ndarray, RobustVerification] | None = None
    nominal_on_set = check_on_set(cands[0])[2]
    x = min(cands, key=lambda c: merit(*var.of_x(c)))
    budget = ROBUST_EVALS_PER_VAR
    for r in range(1, ROBUST_ROUNDS + 1):
        t_r = time.perf_counter()
        say(f"round {r}: polishing on {len(design)} design plant(s) as deployed")
        x = _nelder_mead(var, x, merit, budget)
        pid, impl, rv = check_on_set(x)
        worst_excess = max((v for q, (v, _c) in rv.worst.items() if q != "objective"),
                           default=-1.0)
        added: list[tuple[Plant, str]] = []
        for quantity, (v, c) in sorted(rv.worst.items(), key=lambda kv: -kv[1][0]):
            if quantity == "objective" or v <= 0.0 or len(added) >= ROBUST_CUTS:
                continue
            if not any(_same_plant(c.plant, d) for d, _ in design + added):
                added.append((c.plant, quantity))
        rounds.append(RobustRound(index=r, design_size=len(design), pid=pid,
                                  objective=rv.objective, worst_excess=worst_excess,
                                  verified=rv.verified, added=tuple(added),
                                  status="exact polish (Nelder-Mead)", iterations=0,
                                  wall_time_s=time.perf_counter() - t_r))
        key = (0.0 if rv.verified else 1.0) + (worst_excess if not rv.verified else 0.0)
        if best is None or (key, rv.objective) < (best[0], best[2].objective):
            best = (key, x.copy(), rv)
        if rv.verified:
            break
        if not added:     # the failing plants are in D already: polish on, for longer
            budget *= 2
        design += [(q, "design") for q, _ in added]
    assert best is not None
    _, x_best, rv_best = best
    pid, impl = var.of_x(x_best)
    checkN = _check(_problem(plant, spec_h), pid, impl)
    rows = tuple(DeployedRow(row.name, _check(_problem(plant, spec_h), row.check.pid,
                                              row.check.implementation))
                 for row in nom.rows)
    notes = list(nom.notes)
    if not rv_best.verified:
        notes.append("no controller verified on every plant of the set as deployed: the "
                     "least-violating one is returned, flagged; " + "; ".join(
                         rv_best.violations[:3]))
    res = DeployedResult(pid=pid, implementation=impl, controller=discretise(pid, impl),
                         check=checkN, verified=rv_best.verified, rows=rows,
                         continuous=continuous, nlp=nom.nlp, polished=True,
                         wall_time_s=time.perf_counter() - t0, notes=tuple(notes))
    say(f"checking the {len(rows)} rows on the set as deployed")
    baselines = []
    for row in rows:
        try:
            rv_row, full = screen_set(pset, row.check.pid, spec_h,
                                      checker=deployed_checker(row.check.implementation))
        except ParameterError:    # a rule that does not run on some plant of the set
            continue
        baselines.append(RobustBaseline(row.name, row.check.pid, rv_row, full))
    return DeployedRobust(result=res, plants=pset, verification=rv_best,
                          design=tuple(design), rounds=tuple(rounds), horizon=H,
                          nominal=nom, nominal_on_set=nominal_on_set,
                          baselines=tuple(baselines))


def _same_plant(a: Plant, b: Plant) -> bool:
    return a.same_as(b, 1e-12)
