#!/usr/bin/env python
"""Is ``tune()`` optimal? Compare it with an independent global search on the exact delay.

The issue: "On the paper plant with ITAE and zero overshoot (PID, tf = 0.01 s, 10 s
horizon) the verified ITAE must be within 1 % of the true optimum on the exact delay.
Find that optimum independently (scipy differential_evolution plus a polish on the exact
simulator) and beat every baseline that meets the same constraints. Do the same for ISE
and for M_s <= 1.6 with 5 % overshoot."

The reference optimum: :func:`optune.tuning.reference.global_search` (differential evolution +
Nelder-Mead on the exact-delay simulator with quadratic penalties; no CasADi, no Padé, no
part of the tuner). Its penalty lets the winner violate a constraint slightly; if the
winner is outside the verification tolerances it is *re-evaluated*: a constrained local
polish here (COBYLA on the same exact simulator, constraints = overshoot of the
Hermite-interpolated peak and M_s on a dense frequency grid, both evaluated in this file)
pulls it back inside, and that feasible point is the reference.

Issue 15 adds two problems per plant class (:data:`PLANT_CASES`: SOPTD with two lags and
underdamped, an integrating level loop under a load step and an integrating plant with a
lag, a right-half-plane zero and a third-order lag), each with its own plant and bounds.

Prints a table: case, tune objective, global objective, ratio, baselines beaten, times.

Usage::

    python scripts/check_optimality.py [--cases itae,ise,ms] [--maxiter 60] [--popsize 15]
    python scripts/check_optimality.py --cases plants      # every case of PLANT_CASES
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scipy.optimize import minimize

import optune
from optune.analysis.metrics import step_metrics
from optune.analysis.simulation import simulate
from optune.analysis.verification import OVERSHOOT_TOL_PCT, RELATIVE_TOL, objective_of
from optune.io.config import Constraints
from optune.model.controller import PID
from optune.model.plants import FOPTD, IPTD, SOPTD, Plant, RationalPlant, time_scales
from optune.rules.classic import baselines_for
from optune.tuning.pipeline import TuneSpec, tune
from optune.tuning.reference import global_search

optune.limit_threads()  # the benchmark owns its process, as the command line does

PAPER = FOPTD(1.0, 1.0, 0.3)
BOUNDS = [(0.1, 8.0), (0.0, 12.0), (0.0, 1.5)]          # kp, ki, kd (plant units)


@dataclass(frozen=True)
class Case:
    name: str
    spec: TuneSpec
    plant: Plant = PAPER
    bounds: tuple[tuple[float, float], ...] = tuple(BOUNDS)


CASES = {
    "itae": Case("ITAE, 0 % overshoot", TuneSpec(
        structure="pid", criterion="itae", horizon=10.0, tf=0.01,
        constraints=Constraints(max_overshoot_pct=0.0))),
    "ise": Case("ISE, 0 % overshoot", TuneSpec(
        structure="pid", criterion="ise", horizon=10.0, tf=0.01,
        constraints=Constraints(max_overshoot_pct=0.0))),
    "ms": Case("ITAE, M_s <= 1.6, 5 % overshoot", TuneSpec(
        structure="pid", criterion="itae", horizon=10.0, tf=0.01,
        constraints=Constraints(max_overshoot_pct=5.0, max_sensitivity=1.6))),
}


#: Issue 15: two problems per plant class, bounds (kp[, ki][, kd]) in plant units around
#: SIMC's gains (the global search's penalty is flat, 1e6, where the loop is unstable: a
#: box mostly unstable stops differential evolution at once, so the boxes are kept to
#: where a fair share of the loops is stable).
PLANT_CASES = {
    "soptd-itae": Case("SOPTD (10, 2) s, PID ITAE, 0 % OS", TuneSpec(
        structure="pid", criterion="itae", tf=0.1,
        constraints=Constraints(max_overshoot_pct=0.0)),
        SOPTD(1.0, (10.0, 2.0), delay=1.0), ((0.1, 25.0), (0.0, 3.0), (0.0, 40.0))),
    "soptd-under": Case("SOPTD tau0 4 s zeta 0.5, PI IAE, M_s 1.6", TuneSpec(
        structure="pi", criterion="iae", constraints=Constraints(max_sensitivity=1.6)),
        SOPTD(1.0, natural_period=4.0, damping=0.5, delay=1.0), ((0.01, 1.0), (0.0, 0.3))),
    "iptd-level": Case("IPTD level loop, PI IAE load, M_s 1.6", TuneSpec(
        structure="pi", criterion="iae", scenario="disturbance",
        constraints=Constraints(max_sensitivity=1.6)),
        IPTD(0.2, 2.0), ((0.05, 4.0), (0.0, 0.5))),
    "iptd-lag": Case("IPTD + lag 2 s, PID IAE load, M_s 1.8", TuneSpec(
        structure="pid", criterion="iae", scenario="disturbance", tf=0.1,
        constraints=Constraints(max_sensitivity=1.8)),
        IPTD(1.0, 1.0, time_constant=2.0), ((0.01, 3.0), (0.0, 0.5), (0.0, 5.0))),
    "rhp-zero": Case("tf RHP zero, PI ITAE, 0 % OS", TuneSpec(
        structure="pi", criterion="itae", constraints=Constraints(max_overshoot_pct=0.0)),
        RationalPlant([-0.5, 1.0], [2.0, 3.0, 1.0], 0.5), ((0.01, 2.0), (0.0, 1.0))),
    "tf-lag3": Case("tf 1/(s+1)^3, PID ITAE, 5 % OS, M_s 1.6", TuneSpec(
        structure="pid", criterion="itae", tf=0.05,
        constraints=Constraints(max_overshoot_pct=5.0, max_sensitivity=1.6)),
        RationalPlant([1.0], [1.0, 3.0, 3.0, 1.0], 0.2), ((0.1, 8.0), (0.0, 3.0), (0.0, 6.0))),
}
ALL_CASES = {**CASES, **PLANT_CASES}


# ----------------------------------------------------------------------------- own checks
def dense_ms(plant: Plant, pid: PID, n: int = 200001) -> float:
    """max |1/(1 + C G)| with the exact e^(-j w theta) on a dense log grid."""
    fast = time_scales(plant)[0]
    w = np.logspace(-3 if not plant.integrating else -5,
                    math.log10(2e3 / min(fast, plant.theta if plant.theta > 0 else fast)), n)
    jw = 1j * w
    G = plant.frequency_response(w)
    C = pid.kp + pid.ki / jw + (pid.kd * jw / (pid.tf * jw + 1.0) if pid.kd else 0.0)
    return float(np.max(np.abs(1.0 / (1.0 + C * G))))


def evaluate(plant: Plant, pid: PID, spec: TuneSpec) -> tuple[float, float, float]:
    """(objective, overshoot % of the setpoint step, M_s) on the exact delay."""
    H = spec.horizon_for(plant)
    integ = plant.integrating
    ms_ = step_metrics(simulate(plant, pid, H, scenario="setpoint"), integrating=integ)
    md = (step_metrics(simulate(plant, pid, H, scenario="disturbance"), integrating=integ)
          if spec.scenario != "setpoint" else None)
    return objective_of(spec, ms_, md), ms_.overshoot_pct, dense_ms(plant, pid)


def feasible(spec: TuneSpec, ov: float, ms: float) -> bool:
    c = spec.constraints
    ok = c.max_overshoot_pct is None or ov <= c.max_overshoot_pct + OVERSHOOT_TOL_PCT
    return ok and (c.max_sensitivity is None or ms <= c.max_sensitivity * (1 + RELATIVE_TOL))


def _gains(spec: TuneSpec, x: np.ndarray) -> tuple[float, float, float]:
    """(kp, ki, kd) of the search vector (kp[, ki][, kd]) of ``spec``'s structure."""
    st = spec.structure
    return (float(x[0]), float(x[1]) if st.has_i else 0.0, float(x[-1]) if st.has_d else 0.0)


def constrained_polish(plant: Plant, pid0: PID, spec: TuneSpec) -> PID:
    """COBYLA on the exact simulator: min J s.t. overshoot and M_s inside with a margin
    of a tenth of the verification tolerance."""
    c = spec.constraints
    x0 = np.array([pid0.kp, pid0.ki, pid0.kd][:len(spec.gain_names)])
    memo: dict[bytes, tuple[float, float, float]] = {}

    def ev(x):
        key = np.asarray(x).tobytes()
        if key not in memo:
            pid = spec.pid_from(*_gains(spec, np.maximum(x, 0.0)))
            try:
                memo[key] = evaluate(plant, pid, spec)
            except (ValueError, ArithmeticError):
                memo[key] = (1e6, 1e3, 1e3)
        return memo[key]

    cons = []
    if c.max_overshoot_pct is not None:
        lim = c.max_overshoot_pct + 0.1 * OVERSHOOT_TOL_PCT
        cons.append({"type": "ineq", "fun": lambda x: lim - ev(x)[1]})
    if c.max_sensitivity is not None:
        lim_ms = c.max_sensitivity * (1 + 0.1 * RELATIVE_TOL)
        cons.append({"type": "ineq", "fun": lambda x: lim_ms - ev(x)[2]})
    cons.append({"type": "ineq", "fun": lambda x: x})
    res = minimize(lambda x: ev(x)[0], x0, method="COBYLA", constraints=cons,
                   options={"rhobeg": 0.02 * max(np.max(np.abs(x0)), 0.1), "maxiter": 400,
                            "tol": 1e-7})
    return spec.pid_from(*_gains(spec, np.maximum(res.x, 0.0)))


# ----------------------------------------------------------------------------- the check
@dataclass
class Row:
    case: str
    tune_obj: float
    tune_verified: bool
    tune_time_s: float
    global_obj: float
    global_raw_obj: float
    global_raw_ov: float
    global_raw_ms: float
    global_reevaluated: bool
    global_time_s: float
    global_evals: int
    baselines: dict
    tune_pid: PID
    global_pid: PID

    @property
    def ratio(self) -> float:
        return self.tune_obj / self.global_obj


def reference_optimum(spec: TuneSpec, *, maxiter: int = 60, popsize: int = 15, seed: int = 0,
                      plant: Plant = PAPER, bounds=tuple(BOUNDS)):
    """(pid, objective, raw GlobalOptimum, re-evaluated?, seconds) of the global search."""
    t0 = time.perf_counter()
    go = global_search(plant, spec, list(bounds), seed=seed, maxiter=maxiter, popsize=popsize)
    J, ov, ms = evaluate(plant, go.pid, spec)
    pid, again = go.pid, False
    if not feasible(spec, ov, ms):
        pid, again = constrained_polish(plant, go.pid, spec), True
        J, ov, ms = evaluate(plant, pid, spec)
        if not feasible(spec, ov, ms):
            raise RuntimeError(f"the reference could not be made feasible: ov {ov}, M_s {ms}")
    return pid, J, go, again, time.perf_counter() - t0


def feasible_baselines(spec: TuneSpec, plant: Plant = PAPER) -> dict[str, float]:
    out = {}
    for name, pid in baselines_for(plant, spec.structure, None, tf=spec.tf,
                                   filter_n=spec.filter_n):
        J, ov, ms = evaluate(plant, pid, spec)
        if feasible(spec, ov, ms) and math.isfinite(J):
            out[name] = J
    return out


def run_case(key: str, *, maxiter: int = 60, popsize: int = 15) -> Row:
    case = ALL_CASES[key]
    spec, plant = case.spec, case.plant
    t0 = time.perf_counter()
    res = tune(plant, spec)
    t_tune = time.perf_counter() - t0
    J_tune, ov, ms = evaluate(plant, res.pid, spec)
    pid_g, J_g, go, again, t_g = reference_optimum(spec, maxiter=maxiter, popsize=popsize,
                                                   plant=plant, bounds=case.bounds)
    return Row(case=case.name, tune_obj=J_tune, tune_verified=res.verified and
               feasible(spec, ov, ms), tune_time_s=t_tune, global_obj=J_g,
               global_raw_obj=go.objective, global_raw_ov=go.overshoot_pct,
               global_raw_ms=go.ms, global_reevaluated=again, global_time_s=t_g,
               global_evals=go.evaluations, baselines=feasible_baselines(spec, plant),
               tune_pid=res.pid, global_pid=pid_g)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--maxiter", type=int, default=60)
    ap.add_argument("--popsize", type=int, default=15)
    a = ap.parse_args(argv)
    rows = []
    keys = list(PLANT_CASES) if a.cases == "plants" else a.cases.split(",")
    for key in keys:
        print(f"running {key} ...", flush=True)
        rows.append(run_case(key, maxiter=a.maxiter, popsize=a.popsize))
    print()
    hdr = (f"{'case':34s} {'tune J':>10s} {'global J':>10s} {'ratio':>7s} {'re-eval':>7s} "
           f"{'best base':>10s} {'t tune':>7s} {'t global':>8s} {'evals':>6s}")
    print(hdr)
    print("-" * len(hdr))
    for r in rows:
        best = min(r.baselines.values()) if r.baselines else math.nan
        print(f"{r.case:34s} {r.tune_obj:10.6g} {r.global_obj:10.6g} {r.ratio:7.4f} "
              f"{'yes' if r.global_reevaluated else 'no':>7s} {best:10.6g} "
              f"{r.tune_time_s:6.1f}s {r.global_time_s:7.1f}s {r.global_evals:6d}")
    print()
    for r in rows:
        print(f"{r.case}: tune {r.tune_pid}  (verified: {r.tune_verified})")
        print(f"{'':{len(r.case)}}  global {r.global_pid}  (raw DE+NM: J {r.global_raw_obj:.6g}, "
              f"overshoot {r.global_raw_ov:.4g} %, M_s {r.global_raw_ms:.4g})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
