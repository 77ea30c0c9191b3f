"""The multi-start on the Padé model: the starts (every applicable rule and a generic
one), each scaled into the model's feasible set, run best-first with IPOPT; a start the
hill-valley test (:mod:`optune.tuning.multistart`) places in the basin of an optimum
already found is skipped and reported."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from ..analysis.verification import Verification
from ..model.controller import PID
from ..model.plants import Plant
from ..rules.classic import baselines_for
from ..spec import TuneSpec
from .multistart import basin_of
from .nlp import BuiltNLP, P, model_values
from .result import SkippedStart, StartOutcome
from .scaling import Scaling
from .selection import verify_candidate
from .solver import SolverCache, solve_start

__all__ = ["START_BISECTIONS", "MERIT_WEIGHT", "rule_starts", "feasible_start",
    "model_merit", "run_starts"]

#: Bisections of a start's scale factor towards the edge of the model's feasible set.
START_BISECTIONS = 6
#: The hill-valley merit: objective/scale + this x the largest constraint violation.
MERIT_WEIGHT = 100.0


def _integral_time(plant: Plant, sc: Scaling) -> float:
    """A start's integral time in s where its rule has none: tau for an FOPTD, T_ar for
    another stable plant, 8 theta (SIMC's 4 (tau_c + theta) with tau_c = theta; at
    least 0.8 T_s) for an integrating one."""
    if plant.integrating:
        return 8.0 * max(plant.theta, 0.1 * sc.Ts)
    return sc.lag


def rule_starts(plant: Plant, spec: TuneSpec, sc: Scaling, lo: np.ndarray, hi: np.ndarray
                ) -> list[tuple[str, PID, np.ndarray]]:
    """(name, rule PID, normalised start) of every applicable rule, then a generic start.

    A rule's missing actions are filled in so that the start has the spec's structure
    (kd = 0.1 kp theta, ki = kp/T_i, :func:`_integral_time`); starts are clipped into the
    bounds ``lo``, ``hi``.
    """
    rows = baselines_for(plant, spec.structure, spec.baselines,
                         tf=spec.tf, filter_n=spec.filter_n)
    out = []
    for name, pid in rows:
        # fill missing actions so the start has the run's structure
        kp, ki, kd = pid.kp, pid.ki, pid.kd
        if spec.structure.has_d and kd == 0.0:
            kd = 0.1 * kp * plant.theta
        if spec.structure.has_i and ki == 0.0:
            ki = kp / max(_integral_time(plant, sc), 1e-9)
        x = sc.to_x(plant, spec.pid_from(kp, ki, kd), spec.structure)
        out.append((name, pid, np.clip(x, lo, hi)))
    # a generic, rule-free start in the middle of the stable region
    x0 = [0.5 * sc.tau_n / max(sc.theta_n, 0.05) + 0.2]
    if spec.structure.has_i:
        x0.append(x0[0] / (max(sc.tau_n, 0.2) if not plant.integrating
                         else _integral_time(plant, sc) / sc.Ts))
    if spec.structure.has_d:
        x0.append(x0[0] * sc.theta_n / 4)
    x = np.clip(np.array(x0), lo, hi)
    out.append(("generic", sc.from_x(plant, x, spec), x))
    return out


def feasible_start(built: BuiltNLP, x0: np.ndarray, p: np.ndarray, lo: np.ndarray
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


def model_merit(built: BuiltNLP, p: np.ndarray) -> Callable[[np.ndarray], float]:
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


def run_starts(plant: Plant, spec: TuneSpec, sc: Scaling, built: BuiltNLP,
                cache: SolverCache, p: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                starts: Sequence[tuple[str, PID, np.ndarray]], s_r: float, *,
                skip_basins: bool,
                ) -> tuple[list[tuple[StartOutcome, Verification | None]], list[SkippedStart],
                           list[str]]:
    """IPOPT from every start, each verified on the exact delay.

    Each start is first scaled into the model's feasible set. With ``skip_basins``
    the starts run best-first (model objective of the scaled start) and a start that
    the hill-valley test (:mod:`optune.tuning.multistart`) places in the basin of an optimum
    already found is skipped. Returns the outcomes with their verifications, the
    skipped starts and the names of starts whose run was continued with the exact
    Hessian.
    """
    order = built.key.order
    scaled = [(name, pid0, *feasible_start(built, x0, p, lo)) for name, pid0, x0 in starts]
    # objective scale: the best scaled start's objective (an O(1) objective for IPOPT)
    p = p.copy()
    vals = [float(built.cons(xs, p)[1]) for _, _, xs, _ in scaled]
    finite = [v for v in vals if math.isfinite(v) and v > 0]
    p[P["scale"]] = min(finite) if finite else 1.0
    merit = model_merit(built, p)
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
        x, status, ok, iters, wt, stalled = solve_start(built, cache, xs, p, lo, hi)
        if stalled is not None:
            continued.append(f"{name}@pade{order}")
        pid = sc.from_x(plant, x, spec)
        j_model = model_values(built, x, p)[0] * s_r
        ver, why = verify_candidate(plant, pid, spec)
        j_exact, feas, viol = (ver.objective, ver.feasible, ver.violations) if ver is not None \
            else (math.inf, False, (why,))
        outcomes.append((StartOutcome(
            name=name, start=pid0, start_scale=shrink, pade_order=order, status=status,
            success=ok, iterations=iters, wall_time_s=wt, pid=pid, objective_model=j_model,
            objective_exact=j_exact, feasible_exact=feas, violations=viol), ver))
        if ok and skip_basins:
            optima.append((name, x, merit(x)))
    return outcomes, skipped, continued
