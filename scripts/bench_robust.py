#!/usr/bin/env python
"""Benchmark of robust tuning (issue #12) on the +-10 % paper box. Prints figures only.

The problem: configs/paper.yaml (k = 1, tau = 1 s, theta = 0.3 s, PID, tf = 0.01 s,
ITAE, zero overshoot, 10 s horizon) with ``plant.uncertainty = {gain: 0.1,
time_constant: 0.1, delay: 0.1}`` (``robust: nominal``).

1. ``tune_config`` of the robust config: the first call (NLP builds included) and the
   median of ``--repeats`` calls with the solver cache warm (target <= 2 s); in the same
   run, the median of the nominal tune (the same config without the box) and the ratio
   robust / nominal (target <= 10x);
2. the answer: verified, objective, price of robustness, design-set size, rounds, the
   grid and the local worst-case searches of the final check;
3. where the time goes: one more warm robust call with timers wrapped (by this script,
   not the library) around the robust tuner's stages and the public functions they call
   - the nominal tune, the IPOPT solves over the design set, the start scaling, the
   exact polish, the rescue, verify_set (its grid and base plants; the local searches
   apart), the baselines on the set. Times are inclusive; "self" is what is left of a
   stage outside the stages below it. ``--cprofile`` also prints cProfile's top
   functions of that call.

The machine's load average is printed first and last (the figures are wall times).

With ``--boxes``: instead, the three boxes of issue 25 (configs/paper.yaml's problem on the
paper box, and with theta/tau = 0.1 and 2.5 on +-20 % boxes of k, tau and theta), each
robust tune warm (median of ``--repeats``) beside the nominal tune of the same plant in
the same run, and their ratio (targets: <= 1 s warm on the paper box, <= 2 s on the other
two, <= 8x the nominal tune).

Usage::

    python scripts/bench_robust.py [--repeats 5] [--config configs/paper.yaml] [--cprofile]
    python scripts/bench_robust.py --boxes [--repeats 3]
"""

from __future__ import annotations

import argparse
import cProfile
import functools
import io
import os
import pstats
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import optune  # noqa: E402
from optune.analysis import robust as arobust  # noqa: E402
from optune.io.config import load_config, tune_config  # noqa: E402
from optune.tuning import robust as trobust  # noqa: E402

optune.limit_threads()  # the benchmark owns its process, as the command line does

TARGET_S = 2.0
TARGET_RATIO = 10.0
BOX = "plant.uncertainty={gain: 0.1, time_constant: 0.1, delay: 0.1}"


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


def fmt(times: list[float]) -> str:
    return (f"median {statistics.median(times):.3f} s  (min {min(times):.3f}, "
            f"max {max(times):.3f}, n = {len(times)})")


# ----------------------------------------------------------------------------- stage timers
class Stages:
    """Inclusive wall time per call path of wrapped functions (a stack of names)."""

    def __init__(self) -> None:
        self.stack: list[str] = []
        self.time: dict[tuple[str, ...], float] = defaultdict(float)
        self.calls: dict[tuple[str, ...], int] = defaultdict(int)
        self.order: dict[tuple[str, ...], int] = {}     # first entry, for the report

    def wrap(self, name: str, fn):
        @functools.wraps(fn)
        def inner(*args, **kwargs):
            self.stack.append(name)
            path = tuple(self.stack)
            self.order.setdefault(path, len(self.order))
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.time[path] += time.perf_counter() - t0
                self.calls[path] += 1
                self.stack.pop()
        return inner

    def report(self, total: float) -> list[str]:
        out = []
        def key(path: tuple[str, ...]) -> tuple[int, ...]:
            return tuple(self.order[path[:i + 1]] for i in range(len(path)))

        for path in sorted(self.time, key=key):
            t = self.time[path]
            below = sum(v for p, v in self.time.items()
                        if len(p) == len(path) + 1 and p[:len(path)] == path)
            self_t = f", self {t - below:6.3f} s" if below else ""
            out.append(f"   {'  ' * (len(path) - 1)}{path[-1]:<{34 - 2 * len(path)}} "
                       f"{t:6.3f} s  {100 * t / total:5.1f} %  ({self.calls[path]} calls"
                       f"{self_t})")
        return out


def instrument(stages: Stages) -> list[tuple[object, str, object]]:
    """Wrap the stages (module globals and _RobustTuner methods); returns what to undo."""
    undo = []

    def patch(owner, attr: str, label: str) -> None:
        old = getattr(owner, attr)
        undo.append((owner, attr, old))
        setattr(owner, attr, stages.wrap(label, old))

    T = trobust._RobustTuner
    patch(T, "run", "robust tune (total)")
    patch(T, "_solve_round", "IPOPT rounds (_solve_round)")
    patch(T, "_feasible", "start scaling (_feasible)")
    patch(T, "_polish", "exact polish over D (_polish)")
    patch(T, "_rescue", "rescue (_rescue)")
    patch(T, "_design_score", "design-set score (_design_score)")
    patch(T, "_baselines", "baselines on the set")
    patch(T, "_screened", "screen on the set (_screened)")
    patch(trobust, "verify_set", "verify_set (grid, base plants)")
    patch(arobust, "_maximise", "local worst-case searches")

    old_init = T.__init__

    def init(self, *args, **kwargs):
        old_init(self, *args, **kwargs)
        self.tune_nominal = stages.wrap("nominal tune", self.tune_nominal)

    undo.append((T, "__init__", old_init))
    T.__init__ = init

    old_nlp = T._nlp

    class TimedSolver:
        """A CasADi solver whose calls are timed (``stats()`` and the rest forwarded)."""

        def __init__(self, solver) -> None:
            self._solver = solver
            self._call = stages.wrap("IPOPT solve", solver)

        def __call__(self, *args, **kwargs):
            return self._call(*args, **kwargs)

        def __getattr__(self, name: str):
            return getattr(self._solver, name)

    def nlp(self, n, worst):
        built = old_nlp(self, n, worst)
        if not isinstance(built.solver, TimedSolver):
            undo.append((built, "solver", built.solver))     # the cached NLP restored
            built.solver = TimedSolver(built.solver)
        return built

    undo.append((T, "_nlp", old_nlp))
    T._nlp = nlp
    return undo


def uninstrument(undo) -> None:
    for owner, attr, old in reversed(undo):
        setattr(owner, attr, old)


#: The boxes of issue 25: (label, overrides of configs/paper.yaml, the box).
BOXES = (
    ("paper box, +-10 % k, tau, theta", [], BOX),
    ("lag-dominant, theta/tau 0.1, +-20 %",
     ["plant.time_constant=10", "plant.delay=1", "objective.horizon=40"],
     "plant.uncertainty={gain: 0.2, time_constant: 0.2, delay: 0.2}"),
    ("delay-dominant, theta/tau 2.5, +-20 %",
     ["plant.time_constant=1", "plant.delay=2.5", "objective.horizon=30"],
     "plant.uncertainty={gain: 0.2, time_constant: 0.2, delay: 0.2}"),
)


def boxes(repeats: int) -> None:
    """The three boxes: warm robust and nominal tunes, interleaved, and their ratio."""
    path = str(ROOT / "configs" / "paper.yaml")
    print(f"{'box':40s} {'robust warm':>12s} {'nominal warm':>13s} {'ratio':>6s}  answer")
    for label, sets, box in BOXES:
        cfg_nom = load_config(path, sets)
        cfg = load_config(path, [*sets, box])
        tune_config(cfg)             # the NLP builds
        tune_config(cfg_nom)
        times_r, times_n, res = [], [], None
        for _ in range(repeats):
            t, res = timed(lambda c=cfg: tune_config(c), 1)
            times_r += t
            t, _ = timed(lambda c=cfg_nom: tune_config(c), 1)
            times_n += t
        med_r, med_n = statistics.median(times_r), statistics.median(times_n)
        rob = res.robust
        print(f"{label:40s} {med_r:10.3f} s {med_n:11.3f} s {med_r / med_n:5.1f}x  "
              f"{'VERIFIED' if res.verified else 'UNVERIFIED'} on {len(rob.verification.checks)} "
              f"plants, {res.spec.criterion.upper()} {res.objective_exact:.6g}, price "
              f"{rob.price:.4g}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--config", default=str(ROOT / "configs" / "paper.yaml"))
    ap.add_argument("--cprofile", action="store_true", help="print cProfile's top functions")
    ap.add_argument("--boxes", action="store_true", help="the three boxes of issue 25 only")
    a = ap.parse_args(argv)
    print(f"bench_robust: {load()}")
    if a.boxes:
        boxes(a.repeats)
        print(f"bench_robust: {load()}")
        return 0
    cfg_nom = load_config(a.config)
    cfg = load_config(a.config, [BOX])

    # 1. robust and nominal tune, warm, in the same run
    t0 = time.perf_counter()
    tune_config(cfg)
    t_first = time.perf_counter() - t0
    t0 = time.perf_counter()
    tune_config(cfg_nom)
    t_first_nom = time.perf_counter() - t0
    times_r, res = [], None
    times_n, nom = [], None
    for _ in range(a.repeats):         # interleaved, so that a load change hits both
        t, res = timed(lambda: tune_config(cfg), 1)
        times_r += t
        t, nom = timed(lambda: tune_config(cfg_nom), 1)
        times_n += t
    med_r, med_n = statistics.median(times_r), statistics.median(times_n)
    print(f"\n1. tune_config({Path(a.config).name} + {BOX.split('=')[1]}) incl. the set's "
          "exact-delay verification")
    print(f"   first call (robust NLP builds included): {t_first:.3f} s; nominal first "
          f"call after it: {t_first_nom:.3f} s")
    print(f"   robust, warm cache:  {fmt(times_r)}")
    print(f"   nominal, warm cache: {fmt(times_n)}")
    print(f"   ratio robust/nominal (medians, same run): {med_r / med_n:.1f}x "
          f"(target {TARGET_RATIO:g}x)")
    print(f"   target {TARGET_S} s: ratio median/target {med_r / TARGET_S:.2f}")

    # 2. the answer
    rob = res.robust
    rv = rob.verification
    print("\n2. the answer")
    print(f"   verified (robust) {res.verified}; nominal ITAE {res.objective_exact:.6g} "
          f"(nominal optimum {nom.objective_exact:.6g}); price of robustness "
          f"{rob.price:.4f}")
    print(f"   gains kp {res.pid.kp:.4f}, ki {res.pid.ki:.4f}, kd {res.pid.kd:.4f}")
    print(f"   rounds {len(rob.rounds)}; design set {len(rob.design)} plants "
          f"({', '.join(sorted({r for _, r in rob.design}))})")
    for r in rob.rounds:
        print(f"     round {r.index}: {r.design_size} plants, {r.iterations} IPOPT "
              f"iterations, {r.status}, worst excess {r.worst_excess:.3g}, "
              f"verified {r.verified}, added {len(r.added)}, {r.wall_time_s:.3f} s")
    n_search = rv.search_evaluations
    print(f"   final check: {len(rv.checks)} plants checked = grid {rv.grid_size} + "
          f"base/design + {rv.searches} local searches ({n_search} evaluations)")
    w = rv.worst["max_overshoot_pct"][1]
    print(f"   worst overshoot on the set {w.verification.metrics.overshoot_pct:.3g} % "
          f"(plant k {w.plant.k:.4g}, tau {w.plant.tau:.4g}, theta {w.plant.theta:.4g}, "
          f"{w.how}); worst ITAE on the set {rv.worst_objective:.6g}")
    print(f"   baselines on the set: {len(rob.baselines)} "
          f"({sum(b.verification.verified for b in rob.baselines)} robustly feasible)")

    # 3. where the time goes
    stages = Stages()
    undo = instrument(stages)
    prof = cProfile.Profile() if a.cprofile else None
    try:
        t0 = time.perf_counter()
        if prof is not None:
            prof.enable()
        tune_config(cfg)
        if prof is not None:
            prof.disable()
        total = time.perf_counter() - t0
    finally:
        uninstrument(undo)
    print(f"\n3. where the time goes (one warm robust call, {total:.3f} s with the timers"
          f"{' and cProfile' if prof else ''})")
    print("\n".join(stages.report(total)))
    if prof is not None:
        s = io.StringIO()
        pstats.Stats(prof, stream=s).sort_stats("cumulative").print_stats(25)
        print("\n   cProfile, top 25 by cumulative time:")
        print("\n".join("   " + line for line in s.getvalue().splitlines()[:60]))
    print(f"\nbench_robust: {load()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
