#!/usr/bin/env python
"""Benchmark of ``optune study``: a 200-point θ/τ sweep (configs/study_theta_ratio.yaml).

Prints figures only:

1. the full sweep (``--points`` points, logspace 0.05..10, all cores by default): wall
   time, points per second, CPU time of the workers;
2. the speed-up of the warm-started chain over solving every point from scratch (full
   multi-start), measured in-process on a ``--subset`` of the points both ways with the
   same (pre-built) NLPs, and extrapolated to the full sweep;
3. what building the NLPs for every point would add (``--cold`` points with a fresh
   SolverCache each);
4. peak memory (getrusage maxrss of this process and of the largest worker).

Usage::

    python scripts/bench_study.py [--points 200] [--subset 20] [--cold 3]
                                  [--workers N] [--no-polish] [--set PATH=VALUE ...]
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import optune  # noqa: E402
from optune.io import load_config, parse_config  # noqa: E402
from optune.study import (  # noqa: E402
    SolveOptions,
    baseline_names,
    parse_study,
    plan_points,
    run_chunk,
    run_study,
    worker_cache,
)
from optune.tuning import SolverCache, tune  # noqa: E402

optune.limit_threads()  # the benchmark owns its process, as the command line does


def _sweep(n: int) -> str:
    return ("study.sweep=[{field: plant.delay_ratio, logspace: "
            f"{{start: 0.05, stop: 10, num: {n}}}}}]")


def _cfg(args: argparse.Namespace, n: int, extra: list[str] = ()):  # type: ignore[assignment]
    over = [_sweep(n)] + list(args.set) + list(extra)
    if args.no_polish:
        over.append("study.polish=false")
    return load_config(args.config, over)


def _mb(kb: int) -> float:
    return kb / 1024.0  # Linux: ru_maxrss in KiB


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "study_theta_ratio.yaml"))
    ap.add_argument("--points", type=int, default=200)
    ap.add_argument("--subset", type=int, default=20)
    ap.add_argument("--cold", type=int, default=3)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--no-polish", action="store_true", help="study.polish=false")
    ap.add_argument("--set", action="append", default=[], metavar="PATH=VALUE")
    ap.add_argument("--skip-full", action="store_true")
    args = ap.parse_args()

    cfg = _cfg(args, args.points)
    st = parse_study(cfg.study)
    workers = args.workers or st.workers or os.cpu_count() or 1
    print(f"config: {args.config}  points: {args.points}  workers: {workers}  "
          f"polish: {st.polish}  cpus: {os.cpu_count()}  load avg: "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")

    # 1. the full sweep, as `optune study` runs it (forked workers, fresh NLP caches)
    t_full = None
    if not args.skip_full:
        with tempfile.TemporaryDirectory() as tmp:
            c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            res = run_study(cfg, Path(tmp) / "out", workers=workers)
            t_full = time.perf_counter() - t0
            c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (c1.ru_utime + c1.ru_stime) - (c0.ru_utime + c0.ru_stime)
        me_full = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        kids_full = c1.ru_maxrss
        c = res.counts()
        warm = sum(bool(r.get("warm_started")) for r in res.rows)
        print(f"full sweep: {res.total} points in {t_full:.1f} s wall "
              f"({res.total / t_full:.2f} points/s; issue 22's target <= 12 s on 2 workers), "
              f"worker CPU {cpu:.1f} s ({cpu / res.total:.2f} s/point)")
        print(f"  statuses: {c['verified']} verified, {c['unverified']} unverified, "
              f"{c['infeasible']} infeasible, {c['error']} errors; warm-started "
              f"{warm}/{res.total}; tune calls {res.tune_calls}")

    # 2. warm-started chain vs full multi-start per point, in-process, same NLPs
    sub = _cfg(args, args.subset)
    sst = parse_study(sub.study)
    pts = plan_points(sub, sst)
    opts = SolveOptions(polish=sst.polish, baselines=sst.baselines,
                        baseline_names=baseline_names(pts, sst))
    cache = worker_cache()  # the cache run_chunk uses in this process
    t0 = time.perf_counter()
    for p in (pts[0], pts[len(pts) // 2], pts[-1]):  # build the NLPs the sweep needs
        pc = parse_config(p.raw)
        tune(pc.plant, pc.spec(polish=False), cache=cache)
    t_build = time.perf_counter() - t0

    def timed(fn):
        w0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        return out, time.perf_counter() - w0, time.process_time() - c0

    def scratch():
        rows = []
        for p in pts:
            pc = parse_config(p.raw)
            rows.append(tune(pc.plant, pc.spec(polish=sst.polish), cache=cache))
        return rows

    n_before = len(cache)
    chain_rows, w_chain, c_chain = timed(lambda: run_chunk(pts, opts))
    scratch_res, w_scr, c_scr = timed(scratch)
    n_after = len(cache)
    speed = c_scr / c_chain if c_chain > 0 else float("nan")
    fallback = sum(1 for r in chain_rows if r.get("tune_calls", 0) > 1)
    worse = [r["objective_exact"] / s.objective_exact - 1
             for r, s in zip(chain_rows, scratch_res, strict=True)
             if r.get("objective_exact") and math.isfinite(s.objective_exact)]
    print(f"subset of {len(pts)} points, in-process, NLPs pre-built ({n_before} NLPs, "
          f"{t_build:.1f} s; {n_after - n_before} more built during the runs):")
    print(f"  warm-started chain: {c_chain:.1f} s CPU ({w_chain:.1f} s wall), "
          f"{c_chain / len(pts):.2f} s/point, {fallback} fallbacks to multi-start")
    print(f"  full multi-start per point: {c_scr:.1f} s CPU ({w_scr:.1f} s wall), "
          f"{c_scr / len(pts):.2f} s/point")
    print(f"  speed-up of the chain: {speed:.2f}x (CPU); objective chain/scratch - 1: "
          f"median {sorted(worse)[len(worse) // 2]:+.1e}, max {max(worse):+.1e}")
    if t_full is not None:
        # same NLP builds and overheads as the measured sweep, multi-start instead of chain
        est = cpu + (c_scr - c_chain) / len(pts) * args.points
        print(f"  extrapolated from the {len(pts)}-point subset: the {args.points}-point sweep "
              f"from scratch would need ~{est:.0f} s CPU (~{est / workers:.0f} s wall on "
              f"{workers} idle cores) vs {cpu:.1f} s CPU measured warm-started "
              f"({est / cpu:.2f}x)")
        print(f"  idle-machine estimate of the full sweep: worker CPU / workers = "
              f"{cpu / workers:.0f} s (measured {t_full:.1f} s wall at load "
              f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} cpus)")

    # 3. without NLP reuse: a fresh SolverCache per point (build + multi-start)
    if args.cold > 0:
        idx = [round(i * (len(pts) - 1) / max(args.cold - 1, 1)) for i in range(args.cold)]
        t0 = time.process_time()
        for i in idx:
            pc = parse_config(pts[i].raw)
            tune(pc.plant, pc.spec(polish=sst.polish), cache=SolverCache())
        cold = (time.process_time() - t0) / len(idx)
        print(f"  without NLP reuse (fresh cache per point, {len(idx)} points): "
              f"{cold:.2f} s CPU/point = {cold / (c_chain / len(pts)):.1f}x the warm chain")

    # 4. memory (ru_maxrss: of this process, and of the largest reaped child)
    me = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    if t_full is not None:
        print(f"peak memory, full sweep: parent {_mb(me_full):.0f} MB, largest worker "
              f"{_mb(kids_full):.0f} MB maxrss; total <= "
              f"{_mb(me_full) + workers * _mb(kids_full):.0f} MB for {workers} workers")
    print(f"peak memory, in-process subset (one process, all NLPs): {_mb(me):.0f} MB maxrss")
    return 0


if __name__ == "__main__":
    sys.exit(main())
