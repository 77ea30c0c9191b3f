"""Benchmark of one exact-delay setpoint-step simulation of the paper case.

Paper plant k = 1, tau = 1, theta = 0.3; Z-N PID kp 3.5341, ki 6.5301, kd 0.4782 with a
derivative filter tf = 0.01 s; horizon 10 s; default step. Prints the median, minimum and
interquartile range of the wall time over N runs, the accuracy (largest relative change
of any step metric when the step is halved once), and the same for ``simulate_pade``.
The exact simulator is timed twice: for the same plant again (the gain-independent
propagators come from a cache, as in the tuner) and for a new plant each time; and
``simulate_sensitivity`` (the response plus its exact gain derivatives). Then one line
per plant class (issue 15: SOPTD with two lags and underdamped, IPTD, IPTD with a lag, a
right-half-plane zero, a biproper transfer function), each with a SIMC-like PID over its
default horizon: samples and the median wall time, propagators cached and not.

Usage:  python scripts/bench_simulate.py [--runs 200] [--order 4]
Prints figures only; asserts nothing.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import optune
from optune import FOPTD, PID, simulate, simulate_pade, step_metrics
from optune.model.plants import IPTD, SOPTD, RationalPlant

optune.limit_threads()  # the benchmark owns its process, as the command line does

PLANT = FOPTD(1.0, 1.0, 0.3)
PID_PAPER = PID(3.5341, 6.5301, 0.4782, tf=0.01)
HORIZON = 10.0

#: One plant of each class and a SIMC-like PID for it (Skogestad 2003, tau_c = theta).
CLASSES = {
    "foptd (paper)": (PLANT, PID_PAPER),
    "soptd lags (10, 2), theta 1": (SOPTD(1.0, (10.0, 2.0), delay=1.0),
                                    PID.from_series(5.0, 8.0, 2.0, tf=0.2)),
    "soptd tau0 4, zeta 0.5, theta 1": (SOPTD(1.0, natural_period=4.0, damping=0.5, delay=1.0),
                                        PID(0.8, 0.2, 1.5, tf=0.3)),
    "iptd k 0.2, theta 2": (IPTD(0.2, 2.0), PID(1.25, 1.25 / 16.0)),
    "iptd + lag 3, theta 2": (IPTD(0.2, 2.0, time_constant=3.0),
                              PID.from_series(1.25, 16.0, 3.0, tf=0.3)),
    "tf rhp zero (-0.5 s + 1)/(2 s^2 + 3 s + 1)": (RationalPlant([-0.5, 1.0], [2.0, 3.0, 1.0],
                                                                 0.5), PID(0.5, 0.3, 0.1, tf=0.05)),
    "tf biproper (0.5 s^2 + 0.8 s + 1)/(2 s^2 + 3 s + 1)": (
        RationalPlant([0.5, 0.8, 1.0], [2.0, 3.0, 1.0], 0.5), PID(0.8, 0.5, 0.2, tf=0.2)),
}


def _timings(fn, runs: int) -> np.ndarray:
    fn()  # warm-up (imports, caches)
    out = np.empty(runs)
    for i in range(runs):
        t0 = time.perf_counter()
        fn()
        out[i] = time.perf_counter() - t0
    return out


def _max_rel_change(r1, r2, skip: tuple[str, ...] = ()) -> tuple[float, str]:
    m1, m2 = step_metrics(r1).as_dict(), step_metrics(r2).as_dict()
    worst, name = 0.0, ""
    for k in m1:
        if k in skip:
            continue
        a, b = m1[k], m2[k]
        if not (math.isfinite(a) and math.isfinite(b)):
            continue
        rel = abs(a - b) / abs(b) if b != 0 else abs(a - b)
        if rel > worst:
            worst, name = rel, k
    return worst, name


def _report(label: str, times: np.ndarray, n_samples: int, r1, r2, step: float) -> None:
    change = _max_rel_change(r1, r2)
    change_y = _max_rel_change(r1, r2, skip=("tv_u", "max_u"))
    q1, med, q3 = np.percentile(times, [25, 50, 75])
    print(f"{label}")
    print(f"  samples per run      : {n_samples}")
    print(f"  default step         : {step:.6g} s")
    print(f"  wall time median     : {med * 1e3:9.3f} ms")
    print(f"  wall time min        : {times.min() * 1e3:9.3f} ms")
    print(f"  wall time IQR        : {(q3 - q1) * 1e3:9.3f} ms"
          f"  (Q1 {q1 * 1e3:.3f}, Q3 {q3 * 1e3:.3f})")
    print(f"  halve step once, max relative metric change: {change[0]:.3e}  ({change[1]})")
    print(f"    excluding the control-effort metrics  : {change_y[0]:.3e}  ({change_y[1]})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--order", type=int, default=4, help="Padé order for simulate_pade")
    args = ap.parse_args()

    step = min(min(PLANT.theta, PLANT.tau) / 30.0, HORIZON / 400.0)  # documented default
    print(f"paper case: k=1 tau=1 theta=0.3, PID kp 3.5341 ki 6.5301 kd 0.4782 tf 0.01, "
          f"horizon {HORIZON} s, {args.runs} runs")

    r1 = simulate(PLANT, PID_PAPER, HORIZON)
    r2 = simulate(PLANT, PID_PAPER, HORIZON, step=step / 2)
    t = _timings(lambda: simulate(PLANT, PID_PAPER, HORIZON), args.runs)
    _report("simulate (exact delay), same plant again (propagators cached)", t, r1.t.size,
            r1, r2, step)
    import importlib

    sim_mod = importlib.import_module("optune.analysis.simulation")  # the module, not the function

    def cold():
        sim_mod._LOOP_CACHE.clear()  # a new plant: the matrix exponentials are recomputed
        return simulate(PLANT, PID_PAPER, HORIZON)

    tc = _timings(cold, args.runs)
    _report("simulate (exact delay), a new plant each time (no cache)", tc, r1.t.size,
            r1, r2, step)
    from optune.analysis.simulation import simulate_sensitivity

    ts = _timings(lambda: simulate_sensitivity(PLANT, PID_PAPER, ("kp", "ki", "kd"), HORIZON),
                  args.runs)
    print(f"simulate_sensitivity (response + exact d/d(kp, ki, kd)): median "
          f"{np.median(ts) * 1e3:.3f} ms, {np.median(ts) / np.median(t):.2f}x one simulation")

    p1 = simulate_pade(PLANT, PID_PAPER, args.order, HORIZON)
    p2 = simulate_pade(PLANT, PID_PAPER, args.order, HORIZON, step=step / 2)
    tp = _timings(lambda: simulate_pade(PLANT, PID_PAPER, args.order, HORIZON), args.runs)
    _report(f"simulate_pade (order {args.order}, a model, not the plant)", tp, p1.t.size,
            p1, p2, step)
    print(f"  ratio of medians exact/pade: {np.median(t) / np.median(tp):.2f}")

    from optune.analysis.deployed import simulate_deployed
    from optune.model.discrete import Implementation

    impl = Implementation(0.05)
    simulate_deployed(PLANT, PID_PAPER, impl, HORIZON)
    td = _timings(lambda: simulate_deployed(PLANT, PID_PAPER, impl, HORIZON), args.runs)
    print(f"simulate_deployed (exact hybrid loop, Ts = 0.05 s, propagators cached): median "
          f"{np.median(td) * 1e3:.3f} ms, {np.median(td) / np.median(t):.2f}x simulate")

    print("simulate (exact delay) per plant class, default horizon, setpoint step:")
    for label, (plant, pid) in CLASSES.items():
        r = simulate(plant, pid)
        warm = _timings(lambda p=plant, c=pid: simulate(p, c), args.runs)

        def fresh(p=plant, c=pid):
            sim_mod._LOOP_CACHE.clear()
            return simulate(p, c)

        cold = _timings(fresh, max(args.runs // 4, 5))
        print(f"  {label:52s} H {r.t[-1]:6.1f} s  {r.t.size:6d} samples  median "
              f"{np.median(warm) * 1e3:7.3f} ms (cached), {np.median(cold) * 1e3:7.3f} ms "
              f"(new plant)")


if __name__ == "__main__":
    main()
