#!/usr/bin/env python
"""Benchmark of ``tune()`` on the paper case (configs/paper.yaml). Prints figures only.

1. ``tune_config`` of configs/paper.yaml including the exact-delay verification: the
   first call (NLP builds included) and the median of ``--repeats`` calls with the solver
   cache warm (target <= 0.5 s);
2. a re-solve with built solvers for a new plant (theta 0.3 -> 0.35) warm-started from the
   previous result at its Padé order (``start_order``), no baseline starts, the way a
   study's chain calls it (target <= 0.1 s), a bare IPOPT solve through
   the optimize internals on the same problem (no verification, no polish), and the
   exact-delay stage alone (polish from the previous optimum, then verification);
3. on the same problem, in the same run, a plain scipy tuner on the exact-delay simulator
   (no CasADi): Nelder-Mead on the ITAE with a quadratic overshoot penalty, from the
   improved-SIMC PID start; its time and objective as ratios to tune's;
4. one line per plant class beyond the FOPTD (the shipped configs/soptd.yaml,
   lag_dominant.yaml, iptd_level.yaml, rhp_zero.yaml): first call, warm-cache medians of
   wall and CPU time, and the ratio of the CPU median to the paper config's in the same
   run; for a filter tf = kd/(N kp) also with the exact polish through tf
   (``exact_polish.EXACT_FILTER_N``, off by default) and how far it moves the optimum;
5. the paper config as deployed (issue 21): sampled at 0.05 s, and sampled with the
   output limited to [-2, 2] and back-calculation by rule (target: warm <= 1 s), with
   the ratio to the continuous tune of the same run.

The machine's load average is printed first and last (the figures are wall times).

Usage::

    python scripts/bench_tune.py [--repeats 7] [--config configs/paper.yaml] [--no-scipy]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np
from scipy.optimize import minimize

import optune
from optune.analysis import OVERSHOOT_TOL_PCT, verify
from optune.analysis.metrics import step_metrics
from optune.analysis.simulation import simulate
from optune.io.config import (
    load_config,
    tune_config,
)
from optune.model.plants import FOPTD
from optune.rules.classic import baseline
from optune.spec import AUTO_ORDERS
from optune.tuning import nlp, scaling, solver, starts
from optune.tuning import pipeline as opt
from optune.tuning.pipeline import TuneSpec, tune
from optune.tuning.selection import polish_candidate

optune.limit_threads()  # the benchmark owns its process, as the command line does

TARGET_TUNE_S = 0.5
TARGET_RESOLVE_S = 0.1


def load() -> str:
    a, b, c = os.getloadavg()
    return f"load average {a:.2f} {b:.2f} {c:.2f} ({os.cpu_count()} CPUs)"


def timed(fn, repeats: int) -> tuple[list[float], object]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return times, out


def _polish_kind(status: str) -> str:
    """How a result's polish ran, from its status text."""
    for kind in ("exact gradients", "finite differences"):
        if kind in status:
            return kind
    return "none kept"


def timed_cpu(fn, repeats: int) -> tuple[list[float], list[float], object]:
    """Wall and CPU seconds (this process) of each of ``repeats`` calls, and the last result."""
    walls, cpus, out = [], [], None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return walls, cpus, out


def fmt(times: list[float]) -> str:
    return (f"median {statistics.median(times):.3f} s  (min {min(times):.3f}, "
            f"max {max(times):.3f}, n = {len(times)})")


def bare_ipopt(plant: FOPTD, spec: TuneSpec, pid0, order: int, repeats: int) -> str:
    """One IPOPT solve on the Padé(order) model through optimize internals, with the
    grid, tolerance and scaling tune() uses for a warm start at that order."""
    try:
        auto = spec.pade_order == "auto" and order == AUTO_ORDERS[0]
        n_steps = max(spec.n_steps // opt.SCREEN_STEP_DIVISOR, 100) if auto else spec.n_steps
        key = solver.nlp_key(spec, int(order), n_steps, tol=opt.SCREEN_TOL if auto else 1e-6,
                          max_iter=opt.SCREEN_MAX_ITER if auto else 300, warm=True)
        built = solver.DEFAULT_CACHE.get(key)
        sc = scaling.Scaling.of(plant)
        lo, hi = scaling.normalised_bounds(plant, spec, sc)
        p = scaling.param_vector(plant, spec, sc, n_steps=key.n_steps)
        x0 = np.clip(sc.to_x(plant, pid0, spec.structure), lo, hi)
        x0, _ = starts.feasible_start(built, x0, p, lo)  # as tune() does before IPOPT
        _, obj = built.cons(x0, p)
        p[nlp.P["scale"]] = max(float(obj), 1e-12)
        times, out = timed(lambda: solver.solve(built, x0, p, lo, hi), repeats)
        return (f"{fmt(times)}; Padé({order}), {key.n_steps} steps, status {out[1]}, "
                f"{out[3]} iterations")
    except Exception as exc:  # internals are not an API: report, do not fail
        return f"n/a (optimize internals changed: {type(exc).__name__}: {exc})"


def exact_resolve(plant: FOPTD, spec: TuneSpec, pid0, repeats: int) -> str:
    """The exact-delay stage alone: the polish (SLSQP, exact gradients) from the previous
    optimum on the new plant, then the independent verification. No IPOPT, no baselines."""
    try:
        def run():
            j0 = verify(plant, pid0, spec).objective
            pol = polish_candidate(plant, pid0, spec, j0)
            return pol, verify(plant, pol.pid, spec)

        times, (pol, ver) = timed(run, repeats)
        return (f"{fmt(times)}; {pol.iterations} SLSQP iterations ({pol.gradients}), "
                f"verified {ver.feasible}, ITAE {ver.objective:.6g}")
    except Exception as exc:  # internals are not an API: report, do not fail
        return f"n/a (optimize internals changed: {type(exc).__name__}: {exc})"


def scipy_tuner(plant: FOPTD, spec: TuneSpec) -> tuple[float, float, float, int, str]:
    """Nelder-Mead + quadratic overshoot penalty on the exact simulator, SIMC start.

    Returns (seconds, objective, overshoot %, evaluations, message)."""
    H = spec.horizon_for(plant)
    lim = spec.constraints.max_overshoot_pct
    start = baseline("simc-pid", plant, spec.structure, tf=spec.tf)
    n = [0]

    def pid_of(x):
        x = np.abs(x)
        return spec.pid_from(float(x[0]), float(x[1]), float(x[2]))

    def f(x):
        n[0] += 1
        try:
            m = step_metrics(simulate(plant, pid_of(x), H))
        except (ValueError, ArithmeticError):
            return 1e6
        J = m.criterion(spec.criterion)
        if not math.isfinite(J):
            return 1e6
        pen = max(0.0, m.overshoot_pct - lim) if lim is not None else 0.0
        return J * (1.0 + 1e3 * pen**2)

    t0 = time.perf_counter()
    res = minimize(f, np.array([start.kp, start.ki, start.kd]), method="Nelder-Mead",
                   options={"xatol": 1e-5, "fatol": 1e-8, "maxfev": 3000})
    dt = time.perf_counter() - t0
    m = step_metrics(simulate(plant, pid_of(res.x), H))
    return dt, m.criterion(spec.criterion), m.overshoot_pct, n[0], str(res.message)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--config", default=str(ROOT / "configs" / "paper.yaml"))
    ap.add_argument("--no-scipy", action="store_true", help="skip the scipy comparison")
    ap.add_argument("--no-classes", action="store_true", help="skip the other plant classes")
    ap.add_argument("--no-deployed", action="store_true",
                    help="skip the controller as deployed")
    a = ap.parse_args(argv)
    print(f"bench_tune: {load()}")
    cfg = load_config(a.config)
    spec = cfg.spec()

    # 1. tune() of the paper config, verification included
    t0 = time.perf_counter()
    first = tune_config(cfg)
    t_first = time.perf_counter() - t0
    times, res = timed(lambda: tune_config(cfg), a.repeats)
    med = statistics.median(times)
    print(f"\n1. tune_config({Path(a.config).name}) incl. exact verification")
    print(f"   first call (NLP builds included): {t_first:.3f} s")
    print(f"   warm cache: {fmt(times)}")
    print(f"   target {TARGET_TUNE_S} s: ratio median/target {med / TARGET_TUNE_S:.2f}")
    print(f"   result: verified {res.verified}, ITAE {res.objective_exact:.6g}, "
          f"Padé({res.pade_order}), start {res.warm_start}, {len(res.starts)} IPOPT runs, "
          f"{len(res.skipped)} starts skipped (hill-valley), polished {res.polished}")
    print(f"   status: {res.status}")
    if first.objective_exact != res.objective_exact:
        print(f"   note: first call gave ITAE {first.objective_exact:.9g}, repeats "
              f"{res.objective_exact:.9g}")

    # 2. re-solve on a neighbouring plant, warm-started
    plant2 = FOPTD(cfg.plant.k, cfg.plant.tau, 0.35)
    prev = res

    def resolve():
        return tune(plant2, spec, baseline_starts=False, warm_starts=[("prev", prev.pid)],
                    start_order=prev.pade_order)

    t0 = time.perf_counter()
    r2 = resolve()
    t_r_first = time.perf_counter() - t0
    times2, r2 = timed(resolve, a.repeats)
    med2 = statistics.median(times2)
    print(f"\n2. re-solve theta {cfg.plant.theta:g} -> 0.35 s, warm start = previous result "
          f"at its Padé({prev.pade_order}), no baseline starts")
    print(f"   first call (new NLP builds, if any): {t_r_first:.3f} s")
    print(f"   warm cache: {fmt(times2)}")
    print(f"   target {TARGET_RESOLVE_S} s: ratio median/target {med2 / TARGET_RESOLVE_S:.2f}")
    print(f"   result: verified {r2.verified}, ITAE {r2.objective_exact:.6g}, "
          f"Padé({r2.pade_order}), {len(r2.starts)} IPOPT runs, polished {r2.polished}")
    print(f"   bare IPOPT re-solve (internals, no verification): "
          f"{bare_ipopt(plant2, spec, prev.pid, r2.pade_order, a.repeats)}")
    print(f"   exact-delay stage alone (polish from the previous optimum + verification): "
          f"{exact_resolve(plant2, spec, prev.pid, a.repeats)}")

    # 3. plain scipy tuner on the exact simulator, same problem
    if not a.no_scipy:
        dt, J, ov, nfev, msg = scipy_tuner(cfg.plant, spec)
        print("\n3. plain scipy tuner (Nelder-Mead, quadratic overshoot penalty, exact "
              "simulator, SIMC-PID start, no CasADi)")
        print(f"   time {dt:.2f} s, {nfev} simulations; ITAE {J:.6g}, overshoot {ov:.4g} % "
              f"({msg})")
        print(f"   time ratio scipy/tune {dt / med:.1f}x; objective ratio scipy/tune "
              f"{J / res.objective_exact:.4f}")
        if ov > spec.constraints.max_overshoot_pct + OVERSHOOT_TOL_PCT:
            print("   (the scipy result violates the overshoot limit: its objective ratio "
                  "flatters it)")
    # 4. the other plant classes
    if not a.no_classes:
        print("\n4. other plant classes (shipped configs), incl. exact verification; warm "
              "medians of wall and CPU time, ratios to the paper config's warm tune (CPU)")
        _, cpus_p, _ = timed_cpu(lambda: tune_config(cfg), a.repeats)
        cpu_p = statistics.median(cpus_p)
        print(f"   paper.yaml       warm CPU median {cpu_p:.3f} s (the reference)")
        for name in ("soptd", "lag_dominant", "iptd_level", "rhp_zero"):
            cfg_c = load_config(ROOT / "configs" / f"{name}.yaml")
            t0 = time.perf_counter()
            tune_config(cfg_c)
            t_c = time.perf_counter() - t0
            times_c, cpus_c, res_c = timed_cpu(lambda cfg_c=cfg_c: tune_config(cfg_c), a.repeats)
            med_c = statistics.median(cpus_c)
            print(f"   {name + '.yaml':16s} {cfg_c.plant.describe()}: first {t_c:.2f} s; "
                  f"warm {fmt(times_c)}; CPU median {med_c:.3f} s = {med_c / cpu_p:.1f}x the "
                  f"paper's; verified {res_c.verified}, {res_c.spec.criterion.upper()} "
                  f"{res_c.objective_exact:.9g}, Padé({res_c.pade_order}), polish: "
                  f"{_polish_kind(res_c.status)}")
            if res_c.spec.structure.has_d and res_c.spec.tf is None:
                # tf = kd/(N kp): the exact polish through tf (off by default, issue 22)
                from optune.tuning import exact_polish
                exact_polish.EXACT_FILTER_N = True
                try:
                    tune_config(cfg_c)
                    times_e, cpus_e, res_e = timed_cpu(lambda cfg_c=cfg_c: tune_config(cfg_c),
                                                       a.repeats)
                finally:
                    exact_polish.EXACT_FILTER_N = False
                med_e = statistics.median(cpus_e)
                moved = max(abs(getattr(res_e.pid, g) / getattr(res_c.pid, g) - 1.0)
                            for g in ("kp", "ki", "kd") if getattr(res_c.pid, g) != 0.0)
                print(f"   {'':16s} with EXACT_FILTER_N (chain rule through tf): warm "
                      f"{fmt(times_e)}; CPU median {med_e:.3f} s = {med_e / cpu_p:.1f}x the "
                      f"paper's ({med_c / med_e:.1f}x faster); verified {res_e.verified}, "
                      f"{res_e.spec.criterion.upper()} {res_e.objective_exact:.9g} "
                      f"({res_e.objective_exact / res_c.objective_exact - 1.0:+.1e}), gains "
                      f"moved by {moved:.1e} (relative)")
    # 5. the controller as deployed (issue 21)
    if not a.no_deployed:
        print("\n5. the paper config as deployed (Ts = 0.05 s), incl. the exact hybrid "
              "verification; the continuous tune of the same run for scale")
        cases = {"sampled": ["controller.sample_time=0.05"],
                 "sampled, limits [-2, 2], back-calculation by rule":
                     ["controller.sample_time=0.05", "controller.output_limits=[-2, 2]",
                      "controller.anti_windup=back_calculation"]}
        for label, sets in cases.items():
            cfg_d = load_config(a.config, overrides=sets)
            t0 = time.perf_counter()
            tune_config(cfg_d)
            t_d = time.perf_counter() - t0
            times_d, res_d = timed(lambda cfg_d=cfg_d: tune_config(cfg_d), a.repeats)
            med_d = statistics.median(times_d)
            dep = res_d.deployed
            as_dep = (dep.row("continuous optimum as deployed").check.objective if dep
                      else math.nan)
            print(f"   {label}: first {t_d:.2f} s; warm {fmt(times_d)}; {med_d / med:.1f}x "
                  f"the continuous tune (of which deployed stage "
                  f"{dep.wall_time_s if dep else math.nan:.2f} s); verified {res_d.verified}, "
                  f"ITAE {res_d.objective_exact:.6g} (continuous optimum as deployed "
                  f"{as_dep:.6g})")
    print(f"\nbench_tune: {load()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
