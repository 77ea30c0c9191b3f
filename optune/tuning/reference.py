"""An independent global search on the exact-delay simulator (the optimality check).

:func:`global_search` does not use CasADi, IPOPT, the Padé model or the tuner's
polish: it runs scipy's ``differential_evolution`` on the exact-delay objective with
quadratic penalties for the constraints, then refines the winner with Nelder-Mead on the
same penalised function. It is slow (thousands of simulations) and meant to *check*
:func:`optune.tuning.tune`, in a slow test or a benchmark script.

References
----------
.. [1] R. Storn, K. Price, "Differential evolution - a simple and efficient heuristic for
       global optimization over continuous spaces", J. Global Optim. 11 (1997) 341-359.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import differential_evolution, minimize

from ..analysis.frequency import frequency_metrics
from ..analysis.metrics import step_metrics
from ..analysis.simulation import simulate
from ..analysis.verification import objective_of
from ..errors import ParameterError
from ..model.controller import PID
from ..model.plant import FOPTD
from ..spec import TuneSpec

__all__ = ["GlobalOptimum", "global_search"]


@dataclass(frozen=True)
class GlobalOptimum:
    """Result of :func:`global_search` (gains in plant units, objective on the exact delay)."""

    pid: PID
    objective: float
    overshoot_pct: float
    ms: float
    evaluations: int


def global_search(
    plant: FOPTD,
    spec: TuneSpec,
    bounds: list[tuple[float, float]],
    *,
    seed: int = 0,
    maxiter: int = 60,
    popsize: int = 15,
    penalty: float = 1e3,
) -> GlobalOptimum:
    """Minimise the exact-delay criterion of ``spec`` over gains within ``bounds``.

    Parameters
    ----------
    plant : FOPTD
    spec : optune.spec.TuneSpec
        Criterion, scenario, filter, setpoint weights, horizon and the overshoot and M_s
        constraints are used (other constraints are ignored here).
    bounds : list of (lo, hi)
        For (kp[, ki][, kd]) of the spec's structure, in plant units.
    seed, maxiter, popsize : int
        Differential-evolution settings.
    penalty : float
        Weight of the squared relative constraint violations.
    """
    st = spec.structure
    H = spec.horizon_for(plant)
    c = spec.constraints
    count = [0]

    def pid_of(x: np.ndarray) -> PID:
        return spec.pid_from(float(x[0]), float(x[1]) if st.has_i else 0.0,
                             float(x[-1]) if st.has_d else 0.0)

    def fun(x: np.ndarray) -> float:
        count[0] += 1
        try:
            pid = pid_of(x)
            ms_ = md = None
            if spec.scenario != "disturbance" or c.max_overshoot_pct is not None:
                ms_ = step_metrics(simulate(plant, pid, H, scenario="setpoint"))
            if spec.scenario != "setpoint":
                md = step_metrics(simulate(plant, pid, H, scenario="disturbance"))
            J = objective_of(spec, ms_, md)
            pen = 0.0
            if c.max_overshoot_pct is not None and ms_ is not None:
                pen += max(0.0, ms_.overshoot_pct - c.max_overshoot_pct) ** 2
            fm = frequency_metrics(plant, pid)
            if not fm.stable:
                return 1e6
            if c.max_sensitivity is not None:
                pen += (100.0 * max(0.0, fm.ms - c.max_sensitivity)) ** 2
            if not math.isfinite(J):
                return 1e6
            return J * (1.0 + penalty * pen)
        except (ParameterError, ValueError, FloatingPointError):
            return 1e6

    res = differential_evolution(fun, bounds, seed=seed, maxiter=maxiter, popsize=popsize,
                                 tol=1e-8, polish=False, updating="deferred", workers=1)
    loc = minimize(fun, res.x, method="Nelder-Mead",
                   options={"xatol": 1e-7, "fatol": 1e-10, "maxiter": 2000})
    x = loc.x if loc.fun <= res.fun else res.x
    pid = pid_of(x)
    ms_ = step_metrics(simulate(plant, pid, H, scenario="setpoint"))
    fm = frequency_metrics(plant, pid)
    return GlobalOptimum(pid=pid, objective=float(min(loc.fun, res.fun)),
                         overshoot_pct=ms_.overshoot_pct, ms=fm.ms, evaluations=count[0])
