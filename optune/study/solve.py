"""Solving a study's points: a warm-started chain of :func:`optune.tuning.tune` calls.

:func:`run_chunk` solves a contiguous chunk of points in order: each point is
warm-started from the previous point's verified gains (``tune(...,
warm_starts=[("neighbour", pid)], baseline_starts=False)``) and falls back to the full
multi-start when that result is not verified or fails. A robust point (an uncertainty
box or extra plants) runs the full robust tuner instead, so that its nominal optimum, the
price of robustness' reference, is the one ``optune tune`` finds. On a resumed study a chunk starts
from the verified gains of the finished point just before it, if any (``seed``). Every
point gives a row (:mod:`optune.study.rows`); statuses are ``verified``,
``unverified``, ``infeasible`` (the :class:`~optune.errors.InfeasibleSpecError` message
in ``message``) and ``error: <type>: <message>``. No point is ever dropped.

Each process keeps its own :class:`optune.tuning.SolverCache` (:func:`worker_cache`: one
built NLP per structure/order/criterion/constraint set, reused with new parameters;
CasADi objects are not shared between processes). The executors of
:mod:`optune.study.execute` run the chunks.
"""

from __future__ import annotations

import math
import os
import socket
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from ..errors import InfeasibleSpecError
from ..io import parse_config
from ..io.config import one_line
from ..io.robust import set_worst
from ..model import PID
from ..rules import HALF_RULE
from ..tuning import SolverCache, TuneResult, tune
from .plan import Point
from .rows import (
    DISTURBANCE_COLUMNS,
    FREQUENCY_COLUMNS,
    METRIC_COLUMNS,
    float_or_none,
    pid_of_row,
    point_row,
)

__all__ = ["SolveOptions", "run_chunk", "worker_cache"]


@dataclass(frozen=True)
class SolveOptions:
    """What a worker needs besides the points (picklable, small).

    Attributes
    ----------
    polish : bool
        ``study.polish``: tune()'s exact-delay polish.
    baselines : bool
        ``study.baselines``: evaluate the baselines at every point.
    baseline_names : tuple of str
        The baselines with columns (:func:`optune.study.plan.baseline_names`).
    robust : bool
        Fill the robust columns (:data:`optune.study.rows.ROBUST_COLUMNS`).
    """

    polish: bool
    baselines: bool
    baseline_names: tuple[str, ...]
    robust: bool = False


_WORKER_CACHE: SolverCache | None = None


def worker_cache() -> SolverCache:
    """This process's SolverCache (one per process; CasADi objects are not shared)."""
    global _WORKER_CACHE
    if _WORKER_CACHE is None:
        _WORKER_CACHE = SolverCache()
    return _WORKER_CACHE


def _solve_point(pt: Point, opts: SolveOptions, prev: PID | None
                 ) -> tuple[dict[str, Any], PID | None]:
    """Tune one point (warm-started from ``prev`` if given); never raises except
    KeyboardInterrupt/SystemExit. Returns the row and the gains to warm-start the next
    point from."""
    t0 = time.perf_counter()
    row = point_row(pt, None)
    row.update(tune_calls=0, warm_started=False, worker=f"{socket.gethostname()}:{os.getpid()}")
    try:
        pc = parse_config(pt.raw)
        row.update(point_row(pt, pc))
        spec = pc.spec(polish=opts.polish)
        if opts.robust:
            row.update(_box_cells(pc))
        cache = worker_cache()
        res = None
        if prev is not None and not spec.is_robust:
            wspec = spec if opts.baselines else replace(spec, baselines=())
            row["tune_calls"] += 1
            try:
                r = tune(pc.plant, wspec, cache=cache, warm_starts=[("neighbour", prev)],
                         baseline_starts=False)
                if r.verified:
                    res = r
                    row["warm_started"] = True
            except Exception:  # noqa: BLE001 - the full multi-start decides
                res = None
        if res is None:
            row["tune_calls"] += 1
            res = tune(pc.plant, spec, cache=cache)
        _result_row(row, res, opts)
        if opts.robust:
            row.update(_robust_cells(res))
        nxt = res.pid if res.verified else prev
    except InfeasibleSpecError as exc:
        row.update(status="infeasible", verified=False, message=one_line(exc))
        nxt = prev
    except Exception as exc:  # noqa: BLE001 - a row with the error, never a lost point
        row.update(status=f"error: {type(exc).__name__}: {one_line(exc)}"[:500], verified=False,
                   message=one_line(traceback.format_exc(limit=3))[-800:])
        nxt = prev
    row["wall_time_s"] = time.perf_counter() - t0
    return row, nxt


def _result_row(row: dict[str, Any], res: TuneResult, opts: SolveOptions) -> None:
    """Fill ``row`` with the cells of a tune result: status, gains, objectives, exact
    metrics and margins, and the baselines of ``opts`` (with their ratio to the optimum)."""
    pid = res.pid
    ver = res.verification
    row.update(status="verified" if res.verified else "unverified", verified=bool(res.verified),
               solver_success=bool(res.success), start=str(res.warm_start),
               pade_order=int(res.pade_order), iterations=int(res.iterations),
               polished=bool(res.polished), kp=pid.kp, ki=pid.ki, kd=pid.kd, tf=pid.tf,
               objective_model=float_or_none(res.objective_model),
               objective_exact=float_or_none(res.objective_exact))
    try:
        row["Kc"], row["Ti"], row["Td"] = pid.ideal()
    except Exception:  # kp = 0: no ideal form
        pass
    md = ver.metrics_disturbance
    ms_ = ver.metrics if ver.metrics is not md else None
    if ms_ is not None:
        for c in METRIC_COLUMNS:
            row[c] = float_or_none(getattr(ms_, c, None))
    if md is not None:
        for c in DISTURBANCE_COLUMNS:
            row[f"dist_{c}"] = float_or_none(getattr(md, c, None))
    fm = ver.frequency
    for c in FREQUENCY_COLUMNS:
        row[c] = float_or_none(getattr(fm, c, None))
    if opts.baselines:
        j_opt = row["objective_exact"]
        for b in res.baselines:
            # a rule run on the plant's half-rule model keeps its column (its plain name)
            name = b.name.removesuffix(HALF_RULE)
            if name not in opts.baseline_names:
                continue
            bv = b.verification
            jb = float_or_none(bv.objective)
            bm = bv.metrics if bv.metrics is not bv.metrics_disturbance else None
            row.update({f"{name}.kp": b.pid.kp, f"{name}.ki": b.pid.ki,
                        f"{name}.kd": b.pid.kd, f"{name}.objective": jb,
                        f"{name}.ms": float_or_none(bv.frequency.ms),
                        f"{name}.overshoot_pct": None if bm is None else
                        float_or_none(bm.overshoot_pct),
                        f"{name}.feasible": bool(bv.feasible)})
            if jb is not None and j_opt is not None and j_opt > 0 and math.isfinite(j_opt):
                row[f"{name}.ratio"] = jb / j_opt
    msg = list(ver.violations) if not res.verified else []
    msg += [n for n in res.notes if not n.startswith("UNVERIFIED")]
    row["message"] = "; ".join(msg)


def _box_cells(pc: Any) -> dict[str, Any]:
    """``uncertain`` and ``box_size`` of a point's config (also on a failed point)."""
    box = pc.spec().plant_box(pc.plant)
    if box is None:
        return {"uncertain": "", "box_size": 0.0}
    size = 0.0
    fields = pc.plant.fields()
    for a in box.uncertain:    # field paths: gain, time_constant, delay, time_constants.0
        x = fields[a]
        lo, hi = box.interval(a)
        half = max(x - lo, hi - x)
        size = max(size, half / abs(x) if x != 0.0 else math.inf)
    return {"uncertain": " ".join(box.uncertain), "box_size": round(size, 12)}


def _robust_cells(res: TuneResult) -> dict[str, Any]:
    """The robust columns of a result; a nominal point's are its own (price 1)."""
    if res.robust is None:
        ver = res.verification
        m = ver.metrics if ver.metrics is not ver.metrics_disturbance else None
        j = float_or_none(res.objective_exact)
        return {"verified_robust": bool(res.verified), "price_of_robustness": 1.0,
                "nominal_objective": j, "nominal_optimum_objective": j,
                "worst_overshoot_pct": None if m is None else float_or_none(m.overshoot_pct),
                "worst_ms": float_or_none(ver.frequency.ms), "worst_objective": j,
                "robust_rounds": 0, "design_size": 1, "grid_size": 0, "plants_checked": 1,
                "nominal_optimum_robust": bool(res.verified),
                "rules_robust": " ".join(b.name for b in res.baselines
                                         if b.verification.feasible)}
    rr = res.robust
    rv = rr.verification
    worst = set_worst(rv, res.pid, res.spec)
    nom_full = rr.plants.box is None or rr.nominal_on_set.grid_size > 0
    return {"verified_robust": bool(rv.verified), "price_of_robustness": float(rr.price),
            "nominal_objective": float(rv.nominal_objective),
            "nominal_optimum_objective": float_or_none(rr.nominal.objective_exact),
            "worst_overshoot_pct": worst["overshoot_pct"]["value"],
            "worst_ms": worst["ms"]["value"], "worst_objective": float(rv.worst_objective),
            "robust_rounds": len(rr.rounds), "design_size": len(rr.design),
            "grid_size": int(rv.grid_size), "plants_checked": len(rv.checks),
            "nominal_optimum_robust": bool(nom_full and rr.nominal_on_set.verified),
            "rules_robust": " ".join(b.name for b in rr.baselines if b.robustly_feasible)}


def run_chunk(points: Sequence[Point], options: SolveOptions,
              seed: Mapping[str, float] | None = None,
              emit: Callable[[dict[str, Any]], None] | None = None,
              queue: str | None = None) -> list[dict[str, Any]]:
    """Solve a contiguous chunk of points in order, warm-starting each from the previous.

    A top-level, picklable function (the task of the process and Dask executors).

    Parameters
    ----------
    points : sequence of Point
    options : SolveOptions
    seed : mapping, optional
        Gains (kp, ki, kd, tf) of a verified point just before the chunk.
    emit : callable, optional
        Called with each row as soon as it is done (in-process / forked workers).
    queue : str, optional
        Name of a ``distributed.Queue`` to stream rows to (Dask workers; best effort).

    Returns
    -------
    list of dict
        One row per point, in order.
    """
    prev = pid_of_row({**seed, "status": "verified"}) if seed else None
    q = None
    if queue is not None:
        try:  # the optional dependency dask[distributed]: imported on Dask workers only
            from distributed import Queue

            q = Queue(queue)
        except Exception:  # noqa: BLE001 - streaming is an optimisation
            q = None
    rows = []
    for pt in points:
        row, prev = _solve_point(pt, options, prev)
        rows.append(row)
        if emit is not None:
            emit(row)
        if q is not None:
            try:
                q.put(row)
            except Exception:  # noqa: BLE001
                q = None
    return rows

