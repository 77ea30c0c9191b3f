"""An independent global search on the exact-delay simulator (the optimality check).

:func:`global_search` does not use CasADi, IPOPT, the Padé model or the tuner's
polish: it runs scipy's ``differential_evolution`` on the exact-delay objective with
quadratic penalties for the constraints, then refines the winner with Nelder-Mead on the
same penalised function. It is slow (thousands of simulations) and meant to *check*
:func:`optune.tuning.tune`, in a slow test or a benchmark script.

PI/PID gains for a *set* of plants (an uncertainty box, extra plants, ``spec.robust``)
are checked the same way by :func:`global_search_set`: differential evolution and
Nelder-Mead on the penalised robust objective, every candidate evaluated plant by plant
on the exact delay over a grid of the box, then a constrained local polish and a finer
check of the winner. It uses nothing of the robust tuner (:mod:`optune.tuning.robust`)
or of the searches of :func:`optune.analysis.robust.verify_set`, which only reports the
ground truth on its answer.

The controller as deployed (sampled, saturating, with anti-windup; issue 21) is checked by
:func:`global_search_deployed`: differential evolution and Nelder-Mead on a penalised
objective written from the exact hybrid simulation
(:func:`optune.analysis.deployed.simulate_deployed`), the linear sampled loop's poles
(:func:`~optune.analysis.deployed.sampled_loop`) and its M_s on the unit circle
(:func:`~optune.analysis.deployed.sampled_sensitivity`) alone: nothing of the deployed
NLP (:mod:`optune.tuning.deployed_nlp`) or of :func:`optune.tuning.deployed.deploy`.

References
----------
.. [1] R. Storn, K. Price, "Differential evolution - a simple and efficient heuristic for
       global optimization over continuous spaces", J. Global Optim. 11 (1997) 341-359.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import differential_evolution, minimize

from ..analysis.deployed import sampled_loop, sampled_sensitivity, simulate_deployed
from ..analysis.frequency import frequency_metrics
from ..analysis.metrics import step_metrics
from ..analysis.robust import PlantSet, RobustVerification, excesses, verify_set
from ..analysis.simulation import simulate
from ..analysis.verification import (
    OVERSHOOT_TOL_PCT,
    RELATIVE_TOL,
    LoopFigures,
    excess,
    measure,
    objective_of,
    verify,
)
from ..errors import ParameterError
from ..model.controller import PID
from ..model.discrete import Implementation
from ..model.plants import Plant, PlantBox
from ..spec import CONSTRAINTS, CRITERIA, RESPONSES, TuneSpec

__all__ = ["DeployedOptimum", "GlobalOptimum", "RobustOptimum", "global_search",
           "global_search_deployed", "global_search_set"]


@dataclass(frozen=True)
class GlobalOptimum:
    """Result of :func:`global_search` (gains in plant units, objective on the exact delay)."""

    pid: PID
    objective: float
    overshoot_pct: float
    ms: float
    evaluations: int
    feasible: bool = False
    polished: bool = False


def global_search(
    plant: Plant,
    spec: TuneSpec,
    bounds: list[tuple[float, float]],
    *,
    seed: int = 0,
    maxiter: int = 60,
    popsize: int = 15,
    penalty: float = 1e3,
    polish: bool = False,
    polish_iterations: int = 300,
) -> GlobalOptimum:
    """Minimise the exact-delay criterion of ``spec`` over gains within ``bounds``.

    Differential evolution and Nelder-Mead on the penalised objective; with ``polish``
    the winner is then brought inside every constraint: COBYLA on the exact objective
    subject to each normalised excess (:func:`~optune.analysis.verification.excess`, on
    :func:`~optune.analysis.verify`) at most ``_INSIDE`` of the verification tolerance
    inside its edge, and the best point met that does is the answer (``feasible``).

    Parameters
    ----------
    plant : FOPTD, SOPTD, IPTD or RationalPlant
    spec : optune.spec.TuneSpec
        Criterion, scenario, filter, setpoint weights, horizon and every constraint (its
        :func:`~optune.analysis.verification.measure` on the exact delay).
    bounds : list of (lo, hi)
        For (kp[, ki][, kd]) of the spec's structure, in plant units.
    seed, maxiter, popsize : int
        Differential-evolution settings.
    penalty : float
        Weight of the penalty: the sum of (100 e)^2 over each constraint's normalised
        :func:`~optune.analysis.verification.excess` (the verification's) where it is
        above its margin, ``_INSIDE`` of the tolerance inside the edge.
    """
    st = spec.structure
    H = spec.horizon_for(plant)
    count = [0]
    margins = _margins()

    def pid_of(x: np.ndarray) -> PID:
        return spec.pid_from(float(x[0]), float(x[1]) if st.has_i else 0.0,
                             float(x[-1]) if st.has_d else 0.0)

    def fun(x: np.ndarray) -> float:
        count[0] += 1
        try:
            pid = pid_of(x)
            ms_ = md = None
            if spec.simulates_setpoint:
                ms_ = step_metrics(simulate(plant, pid, H, scenario="setpoint"),
                                   integrating=plant.integrating)
            if spec.scenario != "setpoint":
                md = step_metrics(simulate(plant, pid, H, scenario="disturbance"),
                                  integrating=plant.integrating)
            J = objective_of(spec, ms_, md)
            fm = frequency_metrics(plant, pid)
            if not fm.stable or not math.isfinite(J):
                return 1e6
            figures = LoopFigures(plant, pid, spec, ms_, md, fm)
            e = {}
            for con, limit in spec.constraints.given():
                value = measure(con.key, figures)
                if value is not None:
                    # penalised from _INSIDE of the tolerance inside its edge on, as the
                    # polish and the set's search accept (_margins)
                    e[con.key] = excess(con.key, value, limit) - margins[con.key]
            return J * (1.0 + penalty * _penalty(e))
        except (ParameterError, ValueError, FloatingPointError):
            return 1e6

    res = differential_evolution(fun, bounds, seed=seed, maxiter=maxiter, popsize=popsize,
                                 tol=1e-8, polish=False, updating="deferred", workers=1)
    loc = minimize(fun, res.x, method="Nelder-Mead",
                   options={"xatol": 1e-7, "fatol": 1e-10, "maxiter": 2000})
    x = loc.x if loc.fun <= res.fun else res.x
    J = float(min(loc.fun, res.fun))
    if polish:
        x, J = _feasible_polish(plant, spec, pid_of, np.asarray(x, dtype=float), bounds,
                                polish_iterations)
        count[0] += polish_iterations
    pid = pid_of(x)
    ver = verify(plant, pid, spec)
    ms_ = step_metrics(simulate(plant, pid, H, scenario="setpoint"),
                       integrating=plant.integrating)
    return GlobalOptimum(pid=pid, objective=J if not polish else float(ver.objective),
                         overshoot_pct=ms_.overshoot_pct, ms=ver.frequency.ms,
                         evaluations=count[0], feasible=bool(ver.feasible), polished=polish)


def _feasible_polish(plant: Plant, spec: TuneSpec, pid_of, x0: np.ndarray,
                     bounds: Sequence[tuple[float, float]], iterations: int
                     ) -> tuple[np.ndarray, float]:
    """COBYLA from ``x0`` in the unit coordinates of ``bounds``: the exact objective
    subject to every excess within its margin (:func:`_margins`); the best point met that
    meets them, or ``x0`` if none did (then its objective)."""
    lo = np.array([b[0] for b in bounds], dtype=float)
    width = np.array([b[1] - b[0] for b in bounds], dtype=float)
    margins = _margins()
    memo: dict[bytes, tuple[float, dict[str, float]]] = {}

    def ev(x: np.ndarray) -> tuple[float, dict[str, float]]:
        key = np.asarray(x, dtype=float).tobytes()
        if key not in memo:
            pid = pid_of(x)
            try:
                ver = verify(plant, pid, spec)
                memo[key] = (float(ver.objective), excesses(plant, pid, spec, ver))
            except (ParameterError, ValueError, ArithmeticError):
                memo[key] = (math.inf, {"stable": 1.0})
        return memo[key]

    keys = ["stable", *(c.key for c, _ in spec.constraints.given())]
    J0 = ev(x0)[0]
    J0 = J0 if math.isfinite(J0) and J0 > 0 else 1.0
    seen: list[np.ndarray] = [x0]

    def gains(v: np.ndarray) -> np.ndarray:
        return lo + np.clip(v, 0.0, 1.0) * width

    def f(v: np.ndarray) -> float:
        J = ev(gains(v))[0]
        return J / J0 if math.isfinite(J) else _FAILED

    def g(v: np.ndarray) -> np.ndarray:
        x = gains(v)
        seen.append(x)
        e = ev(x)[1]
        return np.array([margins[q] - min(e.get(q, 1.0 if q == "stable" else -1.0), 1e3)
                         for q in keys], dtype=float)

    def inside(x: np.ndarray) -> bool:
        e = ev(x)[1]
        return all(e.get(q, 1.0 if q == "stable" else -1.0) <= margins[q] for q in keys)

    def run(x: np.ndarray) -> None:
        minimize(f, (x - lo) / width, method="COBYLA", bounds=[(0.0, 1.0)] * x0.size,
                 constraints=[{"type": "ineq", "fun": g}],
                 options={"rhobeg": 0.02, "maxiter": iterations, "tol": 1e-9})

    run(x0)
    if not any(inside(x) for x in seen):
        # COBYLA's linear models may stall at the edge: all gains scaled down until
        # inside (a softer loop), and COBYLA again from there
        a = _shrink_factor(lambda a: inside(np.clip(x0 * a, lo, lo + width)))
        if a is not None:
            x1 = np.clip(x0 * a, lo, lo + width)
            seen.append(x1)
            run(x1)
    best, best_J = x0, ev(x0)[0]
    found = False
    for x in seen:
        J = ev(x)[0]
        if inside(x) and (not found or J < best_J):
            best, best_J, found = x, J, True
    return best, best_J


# ============================================================================ a set of plants
#: Penalised value of a candidate that is unstable or cannot be evaluated on a plant.
_FAILED = 1e6
#: The constrained polish keeps each constraint this fraction of its verification
#: tolerance inside the tolerance band (so that the answer does not sit on its edge).
_INSIDE = 0.9
#: A constraint within this normalised margin of its limit on a plant is polished against.
_ACTIVE = 0.02
#: Plants per quantity taken into the polish's active set (the worst first).
_PER_QUANTITY = 3
#: Relative objective gap above which a plant of the finer check joins the evaluation
#: plants for ``robust: worst``.
_WORST_GAP = 1e-4


@dataclass(frozen=True)
class RobustOptimum:
    """Result of :func:`global_search_set` (gains in plant units, exact delay).

    Attributes
    ----------
    pid : PID
        The reference: the best point found that meets every constraint on every
        evaluation plant and on the finer check.
    objective : float
        Its robust objective of ``spec.robust`` (``worst``: the largest over every plant
        of the last checks, evaluation plants and finer check).
    feasible : bool
        ``pid`` meets every constraint within the verification tolerances on every plant
        of its last checks (False only if no point could be brought inside).
    worst : dict
        Quantity (and ``objective``) -> (largest normalised excess or objective, plant)
        over the last checks of ``pid``.
    verification : RobustVerification
        Ground truth, not used for any decision: :func:`optune.analysis.robust.verify_set`
        on ``pid`` (its grid, its local worst-case searches and the evaluation plants).
    search_pid : PID
        The winner of differential evolution + Nelder-Mead on the penalised objective.
    search_objective : float
        Its robust objective over the evaluation plants (unpenalised).
    search_feasible : bool
        Whether it met every constraint on the evaluation plants as it was.
    how : str
        How ``pid`` was found: ``search`` (the search's winner or the best feasible point
        the search met), ``polish`` (the constrained polish) or ``shrink`` (all gains of
        the last point scaled down until feasible).
    plants : tuple of Plant
        The evaluation plants at the end: the set's base plants, the box's grid and the
        plants the finer checks added.
    finer_plants : int
        Plants of the last finer check.
    rounds : int
        Finer checks run.
    evaluations : int
        Plant evaluations (an exact-delay simulation and frequency response each), the
        ground-truth ``verification`` excluded.
    """

    pid: PID
    objective: float
    feasible: bool
    worst: dict[str, tuple[float, Plant]]
    verification: RobustVerification
    search_pid: PID
    search_objective: float
    search_feasible: bool
    how: str
    plants: tuple[Plant, ...]
    finer_plants: int
    rounds: int
    evaluations: int


def _same_plant(a: Plant, b: Plant) -> bool:
    return a.same_as(b)   # every field to 1e-9 relative


def _add_unique(plants: list[Plant], new: Sequence[Plant]) -> list[Plant]:
    """Append the plants of ``new`` not yet in ``plants``; returns those appended."""
    added = []
    for q in new:
        if not any(_same_plant(q, o) for o in plants):
            plants.append(q)
            added.append(q)
    return added


def _margins() -> dict[str, float]:
    """The largest normalised excess (:func:`optune.analysis.verification.excess`) the
    polish accepts per quantity: ``_INSIDE`` of the verification tolerance inside its
    edge."""
    out = {}
    for c in CONSTRAINTS:
        if not c.relative:
            out[c.key] = -_INSIDE * c.tolerance / (100.0 if c.unit == "%" else 1.0)
        elif c.sense == "<=":
            out[c.key] = (1.0 + (1.0 - _INSIDE) * c.tolerance) / (1.0 + c.tolerance) - 1.0
        else:
            out[c.key] = 1.0 - (1.0 - (1.0 - _INSIDE) * c.tolerance) / (1.0 - c.tolerance)
    out["stable"] = -0.5
    return out


def _penalty(e: dict[str, float]) -> float:
    """The sum of (100 e)^2 over the positive constraint excesses (``stable`` aside)."""
    return sum((100.0 * max(0.0, v)) ** 2 for q, v in e.items() if q != "stable")


class _SetEvaluator:
    """Exact-delay evaluations of gains on plants, memoised (one :func:`verify` each)."""

    def __init__(self, spec: TuneSpec, names: tuple[str, ...]) -> None:
        self.spec, self.names = spec, names
        self.count = 0
        self.memo: dict[tuple[bytes, str, tuple[tuple[str, float], ...]],
                        tuple[float, dict[str, float]]] = {}

    def pid(self, x: np.ndarray) -> PID:
        d = dict(zip(self.names, (float(a) for a in x), strict=True))
        return self.spec.pid_from(d["kp"], d.get("ki", 0.0), d.get("kd", 0.0))

    def one(self, x: np.ndarray, q: Plant) -> tuple[float, dict[str, float]]:
        """(objective, normalised excesses) of ``x`` on ``q``; inf and unstable where the
        loop cannot be evaluated."""
        key = (np.asarray(x, dtype=float).tobytes(), q.kind, tuple(q.fields().items()))
        hit = self.memo.get(key)
        if hit is not None:
            return hit
        self.count += 1
        pid = self.pid(x)
        try:
            ver = verify(q, pid, self.spec)
            out = (float(ver.objective), excesses(q, pid, self.spec, ver))
        except (ParameterError, ValueError, ArithmeticError):
            out = (math.inf, {"stable": 1.0})
        if not math.isfinite(out[0]):
            out = (math.inf, out[1])
        self.memo[key] = out
        return out

    def many(self, x: np.ndarray, plants: Sequence[Plant]
             ) -> tuple[np.ndarray, list[dict[str, float]]]:
        rows = [self.one(x, q) for q in plants]
        return np.array([r[0] for r in rows]), [r[1] for r in rows]


def _box_grid(box: PlantBox, n: int) -> list[Plant]:
    """n points per uncertain axis, the box's edges included (numpy's linspace)."""
    ticks = np.linspace(0.0, 1.0, n)
    m = len(box.axes)
    mesh = np.meshgrid(*([ticks] * m), indexing="ij")
    return [box.at(u) for u in np.stack([g.ravel() for g in mesh], axis=1)]


def _local_grid(box: PlantBox, centre: Plant, half: float, n: int) -> list[Plant]:
    """n points per uncertain axis within +-``half`` (unit coordinates) of ``centre``."""
    u0 = np.array(box.unit(centre), dtype=float)
    m = u0.size
    axes = [np.unique(np.clip(u0[i] + np.linspace(-half, half, n), 0.0, 1.0)) for i in range(m)]
    mesh = np.meshgrid(*axes, indexing="ij")
    return [box.at(u) for u in np.stack([g.ravel() for g in mesh], axis=1)]


def global_search_set(
    pset: PlantSet,
    spec: TuneSpec,
    bounds: Sequence[tuple[float, float]],
    *,
    grid: int = 5,
    finer_grid: int = 9,
    seed: int = 0,
    maxiter: int = 40,
    popsize: int = 10,
    nm_evaluations: int = 400,
    penalty: float = 1e3,
    max_rounds: int = 4,
    polish_iterations: int = 200,
) -> RobustOptimum:
    """An independent reference optimum of the robust problem ``spec`` on the set ``pset``.

    Independent of the robust tuner: no CasADi, no Padé model, nothing of
    :mod:`optune.tuning.robust`, the tuner's polish or the searches of
    :func:`optune.analysis.robust.verify_set`. Every decision is taken on exact-delay
    evaluations of single plants (:func:`optune.analysis.verify`, normalised by
    :func:`optune.analysis.robust.excesses`); ``verify_set`` only reports the ground
    truth on the answer.

    Method
    ------
    1. *Evaluation plants* E: the set's base plants (nominal, extras, vertices, centre)
       and a regular grid of the box with ``grid`` (>= 5) points per uncertain axis.
    2. *Global search*: scipy's ``differential_evolution`` (seeded, ``popsize`` x the
       number of gains per generation, ``maxiter`` generations, no polish) over the gains
       within ``bounds``, then bounded Nelder-Mead (``nm_evaluations`` at most) from its
       winner, both on the penalised objective ``J (1 + penalty * P)``: J the robust
       objective (``nominal``: the nominal plant's; ``mean``: the average over
       :meth:`PlantSet.objective_plants`; ``worst``: the largest over E), P the sum of
       (100 e)^2 over each positive normalised excess e of a plant of E; unstable: 1e6.
       A candidate is evaluated plant by plant, the objective's plants first, then the
       plants that failed most recently: it stops at the first failing plant (P so far),
       or as soon as J reaches the best value of a candidate feasible on all of E (the
       candidate cannot win; it scores J (1 + 1e-3)). Every candidate that scores as
       feasible was therefore evaluated on every plant of E.
    3. *Polish*: from the search's winner and from the best feasible candidate it met,
       COBYLA (unit coordinates of ``bounds``, ``polish_iterations`` evaluations) on the
       active plants (the objective's plants and, per quantity, the 3 worst plants within
       0.02 of the limit; ``worst``: also the 3 largest objectives, by an epigraph
       variable) with every constraint held a tenth of its tolerance band inside; the
       best point that meets them is checked on all of E, and the plants it fails there
       join the active ones, until none fails.
    4. *Finer check* of the winner: a grid of ``finer_grid`` points per uncertain axis,
       and 5 points per axis within one cell of E's grid around the worst plant of each
       quantity (and of the objective); plants that fail there (``worst``: or whose
       objective is above E's largest) join E and steps 3-4 repeat, ``max_rounds`` at
       most.
    5. If no point passed, the last one's gains are scaled down by one factor (0.75^j,
       then bisected) until it passes E and the finer check.

    Parameters
    ----------
    pset : PlantSet
    spec : TuneSpec
        The objective, the constraints (every one on every plant) and ``spec.robust``;
        the set's common horizon (:meth:`PlantSet.horizon`) is used for every plant.
    bounds : sequence of (lo, hi)
        For the spec's gains (kp[, ki][, kd]) in plant units.
    grid, finer_grid : int
        Points per uncertain axis of E's grid (>= 5) and of the finer check (> grid).
    seed, maxiter, popsize : int
        Differential-evolution settings.
    nm_evaluations : int
        Nelder-Mead evaluations at most.
    penalty : float
        Weight of the squared constraint excesses.
    max_rounds, polish_iterations : int
        Finer checks at most, and COBYLA evaluations per polish.

    Returns
    -------
    RobustOptimum

    Raises
    ------
    ParameterError
        ``bounds`` not one finite (lo <= hi) per gain of the structure, ``grid`` below 5
        or ``finer_grid`` not above it.
    """
    names = spec.gain_names
    if len(bounds) != len(names):
        raise ParameterError(f"bounds: must have one (lo, hi) per gain {names}, "
                             f"got {len(bounds)}")
    lo = np.array([float(b[0]) for b in bounds])
    hi = np.array([float(b[1]) for b in bounds])
    if not np.all(np.isfinite(lo) & np.isfinite(hi) & (lo <= hi)):
        raise ParameterError(f"bounds: must be finite with lo <= hi, got {list(bounds)}")
    if isinstance(grid, bool) or not isinstance(grid, int) or grid < 5:
        raise ParameterError(f"grid: must be an integer >= 5, got {grid!r}")
    if isinstance(finer_grid, bool) or not isinstance(finer_grid, int) or finer_grid <= grid:
        raise ParameterError(f"finer_grid: must be an integer > grid ({grid}), "
                             f"got {finer_grid!r}")
    spec = replace(spec, horizon=pset.horizon(spec))
    mode = spec.robust
    ev = _SetEvaluator(spec, names)
    box = pset.box
    objective_plants = list(pset.objective_plants())
    plants: list[Plant] = []
    _add_unique(plants, [p for p, _ in pset.base_plants()])
    if box is not None:
        _add_unique(plants, _box_grid(box, grid))
    margins = _margins()
    width = np.where(hi > lo, hi - lo, 1.0)

    objective_of_mode = objective_plants[:1] if mode == "nominal" else objective_plants

    def robust_objective(js: np.ndarray, on: Sequence[Plant]) -> float:
        if mode == "worst":
            J = float(np.max(js))
        else:
            idx = [next(i for i, q in enumerate(on) if _same_plant(q, p))
                   for p in objective_of_mode]
            J = float(np.mean(js[idx]))
        return J if math.isfinite(J) else math.inf

    # ------------------------------------------------------------------ 2. the search
    best: list = [math.inf, None]              # best candidate feasible on all of E
    hot: list[int] = []                        # plants of E that failed, latest first

    first = [] if mode == "worst" else [
        next(i for i, q in enumerate(plants) if _same_plant(q, p)) for p in objective_of_mode]
    n_obj = len(plants) if mode == "worst" else 0

    def penalised(x: np.ndarray) -> float:
        x = np.clip(np.asarray(x, dtype=float), lo, hi)
        js: list[float] = []
        pen = 0.0
        for i in first:
            J_i, e = ev.one(x, plants[i])
            if e["stable"] > 0 or not math.isfinite(J_i):
                return _FAILED
            js.append(J_i)
            pen += _penalty(e)
        J = float(np.mean(js)) if js else -math.inf
        if pen > 0.0:
            return min(J * (1.0 + penalty * pen), _FAILED)
        if J >= best[0]:
            return J * (1.0 + 1e-3)
        rest = [i for i in hot if i not in first] + [
            i for i in range(len(plants)) if i not in first and i not in hot]
        for i in rest:
            J_i, e = ev.one(x, plants[i])
            if e["stable"] > 0 or not math.isfinite(J_i):
                return _FAILED
            if n_obj:
                J = max(J, J_i)
            p_i = _penalty(e)
            if p_i > 0.0:
                if i in hot:
                    hot.remove(i)
                hot.insert(0, i)
                return min(J * (1.0 + penalty * p_i), _FAILED)
            if J >= best[0]:
                return J * (1.0 + 1e-3)
        best[0], best[1] = J, x.copy()
        return J

    box_bounds = list(zip(lo, hi, strict=True))
    de = differential_evolution(penalised, box_bounds, seed=seed, maxiter=maxiter,
                                popsize=popsize, tol=1e-8, polish=False,
                                updating="deferred", workers=1)
    nm = minimize(penalised, de.x, method="Nelder-Mead", bounds=box_bounds,
                  options={"xatol": 1e-7, "fatol": 1e-10, "maxfev": nm_evaluations})
    x_search = np.clip(nm.x if nm.fun <= de.fun else de.x, lo, hi)
    js0, ex0 = ev.many(x_search, plants)
    search_objective = robust_objective(js0, plants)
    search_feasible = all(_penalty(e) == 0.0 and e["stable"] < 0 for e in ex0)

    def failing(x: np.ndarray, on: Sequence[Plant], limit: dict[str, float] | None
                ) -> list[Plant]:
        """Per quantity, the worst plants of ``on`` above ``limit`` (0: the tolerance)."""
        js, ex = ev.many(x, on)
        out: list[Plant] = []
        for q in sorted({k for e in ex for k in e}):
            lim = 0.0 if limit is None else limit.get(q, 0.0)
            rows = sorted((i for i, e in enumerate(ex) if e.get(q, -math.inf) > lim),
                          key=lambda i: -ex[i][q])
            out += [on[i] for i in rows[:_PER_QUANTITY]]
        return out

    def active(x: np.ndarray) -> list[Plant]:
        js, ex = ev.many(x, plants)
        out: list[Plant] = []
        if mode != "worst":
            _add_unique(out, objective_of_mode)
        else:
            _add_unique(out, [plants[i] for i in np.argsort(-js)[:_PER_QUANTITY]])
        _add_unique(out, failing(x, plants, {q: -_ACTIVE for q in margins}))
        return out

    def polish(x0: np.ndarray) -> np.ndarray:
        """Step 3 from ``x0``: a point feasible on E with margins (``x0`` if none)."""
        act = active(x0)
        x = x0
        for _ in range(6):
            x = _cobyla(x, act, ev, robust_objective, mode, lo, width, margins,
                        polish_iterations)
            new = _add_unique(act, failing(x, plants, None))
            if not new:
                break
        return x

    def passes(x: np.ndarray, on: Sequence[Plant]) -> bool:
        _, ex = ev.many(x, on)
        return all(_penalty(e) == 0.0 and e["stable"] < 0 for e in ex)

    def finer(x: np.ndarray) -> list[Plant]:
        """Step 4's plants for ``x``."""
        if box is None:
            return []
        fine = _box_grid(box, finer_grid)
        js, ex = ev.many(x, fine)
        centres: list[Plant] = []
        for q in sorted({k for e in ex for k in e}):
            i = max(range(len(fine)), key=lambda i: ex[i].get(q, -math.inf))
            centres.append(fine[i])
        if mode == "worst":
            centres.append(fine[int(np.argmax(js))])
        half = 1.0 / (grid - 1)
        for c in centres:
            fine += _local_grid(box, c, half, 5)
        return fine

    # ------------------------------------------------------------------ 3.-4. polish, check
    starts = [(x_search, "search")] + ([(best[1], "search")] if best[1] is not None else [])
    feasible_found: list[tuple[float, np.ndarray, str, list[Plant]]] = []
    x = x_search
    rounds = 0
    fine: list[Plant] = []
    for _ in range(max_rounds):
        rounds += 1
        cands = []
        for s, how in starts:
            for c, c_how in ((s, how), (polish(s), "polish")):
                if passes(c, plants):
                    cands.append((robust_objective(ev.many(c, plants)[0], plants), c, c_how))
        if not cands:
            break
        _, x, how = min(cands, key=lambda c: c[0])
        fine = finer(x)
        new = _add_unique(plants, failing(x, fine, None))
        if mode == "worst" and fine:
            js_f, _ = ev.many(x, fine)
            js_e, _ = ev.many(x, plants)
            if float(np.max(js_f)) > float(np.max(js_e)) * (1.0 + _WORST_GAP):
                new += _add_unique(plants, [fine[int(np.argmax(js_f))]])
        if not new:
            feasible_found.append((robust_objective(*_joint(ev, x, plants, fine)), x, how,
                                   fine))
            break
        starts = [(x, how)]

    # ------------------------------------------------------------------ 5. shrink
    if not feasible_found:
        def ok(a: float) -> bool:
            return passes(a * x, plants) and passes(a * x, finer(a * x))

        a = _shrink_factor(ok)
        if a is not None:
            x = a * x
            fine = finer(x)
            feasible_found.append((robust_objective(*_joint(ev, x, plants, fine)), x,
                                   "shrink", fine))
    if feasible_found:
        J, x_ref, how, fine = min(feasible_found, key=lambda f: f[0])
        feasible = True
    else:
        x_ref, how = x, "search"
        fine = finer(x_ref)
        J = robust_objective(*_joint(ev, x_ref, plants, fine))
        feasible = False
    js_all, on_all = _joint(ev, x_ref, plants, fine)
    _, ex_all = ev.many(x_ref, on_all)
    worst: dict[str, tuple[float, Plant]] = {}
    for q in sorted({k for e in ex_all for k in e}):
        i = max(range(len(on_all)), key=lambda i: ex_all[i].get(q, -math.inf))
        worst[q] = (float(ex_all[i][q]), on_all[i])
    i = int(np.argmax(js_all))
    worst["objective"] = (float(js_all[i]), on_all[i])
    pid = ev.pid(x_ref)
    truth = verify_set(pset, pid, spec, design=plants, search=True)
    return RobustOptimum(
        pid=pid, objective=float(J), feasible=feasible, worst=worst, verification=truth,
        search_pid=ev.pid(x_search), search_objective=float(search_objective),
        search_feasible=search_feasible, how=how, plants=tuple(plants),
        finer_plants=len(fine), rounds=rounds, evaluations=ev.count)


def _joint(ev: _SetEvaluator, x: np.ndarray, plants: Sequence[Plant],
           fine: Sequence[Plant]) -> tuple[np.ndarray, list[Plant]]:
    """Objectives of ``x`` on E followed by the finer check's plants (E first, so that the
    nominal plant keeps index 0)."""
    on = list(plants)
    _add_unique(on, fine)
    return ev.many(x, on)[0], on


def _cobyla(x0: np.ndarray, act: Sequence[Plant], ev: _SetEvaluator, robust_objective,
            mode: str, lo: np.ndarray, width: np.ndarray, margins: dict[str, float],
            iterations: int) -> np.ndarray:
    """COBYLA from ``x0`` on the plants ``act``: the robust objective (``worst``: by an
    epigraph variable t >= J_p) subject to every excess <= its margin, in the bounds'
    unit coordinates. Returns the best evaluated point that meets the margins (``x0`` if
    none did)."""
    n = x0.size
    worst = mode == "worst"
    js0, ex0 = ev.many(x0, act)
    J0 = robust_objective(js0, act)
    J0 = J0 if math.isfinite(J0) and J0 > 0 else 1.0
    keys = sorted({k for e in ex0 for k in e} | {"stable"})
    seen: list[np.ndarray] = []

    def gains(v: np.ndarray) -> np.ndarray:
        return lo + np.clip(v[:n], 0.0, 1.0) * width

    def f(v: np.ndarray) -> float:
        if worst:
            return float(v[n])
        J = robust_objective(ev.many(gains(v), act)[0], act)
        return J / J0 if math.isfinite(J) else _FAILED

    def g(v: np.ndarray) -> np.ndarray:
        x = gains(v)
        seen.append(x)
        js, ex = ev.many(x, act)
        out = [margins[q] - min(e.get(q, -1.0), 1e3) for e in ex for q in keys]
        if worst:
            out += [float(v[n]) - (J / J0 if math.isfinite(J) else _FAILED) for J in js]
        return np.array(out, dtype=float)

    v0 = (x0 - lo) / width
    bnds: list[tuple[float | None, float | None]] = [(0.0, 1.0)] * n
    if worst:
        v0 = np.concatenate([v0, [float(np.max(js0)) / J0 if np.all(np.isfinite(js0))
                                  else 1.0]])
        bnds.append((None, None))
    minimize(f, v0, method="COBYLA", bounds=bnds, constraints=[{"type": "ineq", "fun": g}],
             options={"rhobeg": 0.02, "maxiter": iterations, "tol": 1e-9})
    best, best_J = x0, math.inf
    for x in [x0] + seen:
        js, ex = ev.many(x, act)
        if all(e.get(q, -1.0) <= margins[q] for e in ex for q in keys):
            J = robust_objective(js, act)
            if J < best_J:
                best, best_J = x, J
    return best


def _shrink_factor(ok) -> float | None:
    """The largest factor a (0.75^j down to 0.05, then 6 bisections towards the last
    failing factor) with ``ok(a)``; None if there is none."""
    a = 1.0
    while a > 0.05:
        a *= 0.75
        if ok(a):
            break
    else:
        return None
    lo_a, hi_a = a, a / 0.75
    for _ in range(6):
        mid = 0.5 * (lo_a + hi_a)
        if ok(mid):
            lo_a = mid
        else:
            hi_a = mid
    return lo_a


# ============================================================================ as deployed
#: Penalised value of a candidate whose sampled loop is unstable, whose criterion is not
#: finite or that the simulator refuses.
_DEPLOYED_FAILED = 1e3


@dataclass(frozen=True)
class DeployedOptimum:
    """Result of :func:`global_search_deployed`.

    Attributes
    ----------
    x : tuple of float
        The decision vector of the answer (in the coordinates of ``bounds``).
    pid : PID
        Its gains and setpoint weights.
    implementation : Implementation
        Its implementation (e.g. a tuned tracking time).
    objective : float
        Its criterion on the exact hybrid loop at the first step size (unpenalised).
    overshoot_pct : float
        Its largest overshoot over the step sizes (setpoint; nan for a load step).
    ms : float or None
        Its M_s on the unit circle (where ``max_sensitivity`` is given).
    feasible : bool
        True if ``x`` is the best point evaluated that meets every constraint (stable
        sampled loop, finite criterion, the bounds within the verification's tolerances);
        False if no evaluated point did (``x`` is then the search's winner).
    evaluations : int
        Candidates evaluated (each: one linear loop, a simulation per step size, and M_s
        where bounded).
    refused : int
        Of those, candidates that ``candidate`` or the simulator refused (a
        ParameterError: scored as failed).
    """

    x: tuple[float, ...]
    pid: PID
    implementation: Implementation
    objective: float
    overshoot_pct: float
    ms: float | None
    feasible: bool
    evaluations: int
    refused: int


def _count(name: str, value: object, low: int) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral) \
            or value < low:
        raise ParameterError(f"{name}: must be an integer >= {low}, got {value!r}")
    return int(value)


def _at_least(name: str, value: object, low: float) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real) \
            or not (math.isfinite(float(value)) and float(value) >= low):
        raise ParameterError(f"{name}: must be a finite number >= {low:g}, got {value!r}")
    return float(value)


def global_search_deployed(
    plant: Plant,
    candidate: Callable[[np.ndarray], tuple[PID, Implementation]],
    bounds: Sequence[tuple[float, float]],
    *,
    criterion: str = "itae",
    scenario: str = "setpoint",
    sizes: Sequence[float] = (1.0,),
    max_overshoot_pct: float | None = None,
    max_sensitivity: float | None = None,
    horizon: float | None = None,
    seed: int = 1,
    maxiter: int = 60,
    popsize: int = 15,
    penalty: float = 10.0,
    inside: float = 5e-4,
    nm_evaluations: int = 2000,
) -> DeployedOptimum:
    """An independent reference optimum of a sampled, saturating controller on the exact
    hybrid loop.

    Independent of the deployed tuner: every number comes from
    :func:`~optune.analysis.deployed.simulate_deployed` (the exact hybrid simulation,
    between samples too), :func:`~optune.analysis.deployed.sampled_loop` (the linear
    sampled loop's poles) and :func:`~optune.analysis.deployed.sampled_sensitivity`
    (M_s on the unit circle); no CasADi, no Padé model, nothing of
    :mod:`optune.tuning.deployed_nlp` or :mod:`optune.tuning.deployed`.

    Method: scipy's ``differential_evolution`` (seeded, Sobol initialisation, ``popsize``
    x the number of variables per generation, ``maxiter`` generations, no polish) over
    ``bounds``, then bounded Nelder-Mead (``nm_evaluations`` at most) from its winner,
    both on the penalised objective

        J + penalty (max(0, OS - (OS_max - inside)) + max(0, 100 (M_s/M_s,max - 1) + inside))

    J the criterion at the first of ``sizes``, OS the largest overshoot (%) over
    ``sizes`` (the continuous output, between samples), each term only where its bound is
    given: penalised from ``inside`` (percentage points) inside the bound on, so the
    winner lies inside it. A candidate whose linear sampled loop has a pole on or outside
    the unit circle, whose criterion is not finite or which the simulator refuses scores
    1e3. With output limits only the linear loop's poles are checked (a limit cycle shows
    in J over the horizon).

    The answer is the best point evaluated (unpenalised J) that is feasible: stable, J
    finite, OS <= OS_max + :data:`~optune.analysis.verification.OVERSHOOT_TOL_PCT` and
    M_s <= M_s,max (1 + :data:`~optune.analysis.verification.RELATIVE_TOL`), the
    tolerances a tuned result is verified with; so it is a reference for the same problem.

    Parameters
    ----------
    plant : FOPTD, SOPTD, IPTD or RationalPlant
    candidate : callable
        ``candidate(x) -> (pid, implementation)``: the controller of a decision vector x
        (e.g. gains, a setpoint weight, log10 of a tracking time). The implementation must
        be sampled (checked at the centre of the box). A ParameterError it or the
        simulator raises for some x scores that x as failed (counted in ``refused``).
    bounds : sequence of (lo, hi)
        One finite (lo < hi) per variable of x.
    criterion : {"ise", "iae", "itae", "itse"}
    scenario : {"setpoint", "disturbance"}
        A setpoint step, or a load step at the plant input.
    sizes : sequence of float
        Step sizes simulated (the first the criterion's; with output limits the response
        is not proportional to the size, so a bound is checked at each).
    max_overshoot_pct : float, optional
        Overshoot bound in % (>= 0), setpoint scenario only.
    max_sensitivity : float, optional
        Bound on the sampled loop's M_s (>= 1).
    horizon : float, optional
        Simulation horizon in s (default :func:`~optune.model.plants.default_horizon`).
    seed, maxiter, popsize : int
        Differential-evolution settings.
    penalty, inside : float
        Weight of the penalty per percentage point, and how far inside a bound it starts
        (percentage points; both >= 0).
    nm_evaluations : int
        Nelder-Mead evaluations at most.

    Returns
    -------
    DeployedOptimum

    Raises
    ------
    ParameterError
        One line naming the argument: bounds, criterion, scenario, sizes, an overshoot
        bound with a load step, a bound or setting out of its range.
    """
    lo = np.array([float(b[0]) for b in bounds], dtype=float)
    hi = np.array([float(b[1]) for b in bounds], dtype=float)
    if lo.size == 0 or not np.all(np.isfinite(lo) & np.isfinite(hi) & (lo < hi)):
        raise ParameterError(f"bounds: must be one finite (lo, hi) with lo < hi per "
                             f"variable, got {list(bounds)}")
    if criterion not in CRITERIA:
        raise ParameterError(f"criterion: must be one of {', '.join(CRITERIA)}, got "
                             f"{criterion!r}")
    if scenario not in RESPONSES:
        raise ParameterError(f"scenario: must be one of {', '.join(RESPONSES)}, got "
                             f"{scenario!r}")
    steps = [float(a) for a in sizes]
    if not steps or not all(math.isfinite(a) and a != 0.0 for a in steps):
        raise ParameterError(f"sizes: must be one or more finite non-zero step sizes, got "
                             f"{list(sizes)}")
    ov_max = (None if max_overshoot_pct is None
              else _at_least("max_overshoot_pct", max_overshoot_pct, 0.0))
    if ov_max is not None and scenario != "setpoint":
        raise ParameterError("max_overshoot_pct: only for the setpoint scenario (a load "
                             "step has no overshoot)")
    ms_max = (None if max_sensitivity is None
              else _at_least("max_sensitivity", max_sensitivity, 1.0))
    weight = _at_least("penalty", penalty, 0.0)
    margin = _at_least("inside", inside, 0.0)
    seed = _count("seed", seed, 0)
    maxiter = _count("maxiter", maxiter, 1)
    popsize = _count("popsize", popsize, 1)
    nm_evaluations = _count("nm_evaluations", nm_evaluations, 1)
    impl0 = candidate(0.5 * (lo + hi))[1]
    if not isinstance(impl0, Implementation) or not impl0.sampled:
        raise ParameterError("candidate: must return a sampled Implementation "
                             "(sample_time > 0 s) with the PID")
    count = [0, 0]
    # (J, overshoot, M_s, x) of the best feasible point evaluated
    best: list = [math.inf, math.nan, None, None]

    def evaluate(x: np.ndarray) -> tuple[float, float, float | None] | None:
        """(J, largest overshoot, M_s) on the exact loop, J inf if the sampled loop is
        unstable; None if the candidate or the simulator refuses x."""
        try:
            pid, impl = candidate(x)
            if not sampled_loop(plant, pid, impl).stable:
                return math.inf, math.inf, None
            mets = [simulate_deployed(plant, pid, impl, horizon, scenario=scenario,
                                      size=a).metrics for a in steps]
            ms = sampled_sensitivity(plant, pid, impl).ms if ms_max is not None else None
        except ParameterError:
            return None
        J = float(getattr(mets[0], criterion))
        ov = (max(float(m.overshoot_pct) for m in mets) if scenario == "setpoint"
              else math.nan)
        return J, ov, ms

    def fun(x: np.ndarray) -> float:
        count[0] += 1
        x = np.clip(np.asarray(x, dtype=float), lo, hi)
        out = evaluate(x)
        if out is None:
            count[1] += 1
            return _DEPLOYED_FAILED
        J, ov, ms = out
        if not math.isfinite(J):
            return _DEPLOYED_FAILED
        pen = 0.0
        ok = True
        if ov_max is not None:
            pen += max(0.0, ov - (ov_max - margin))
            ok = ov <= ov_max + OVERSHOOT_TOL_PCT
        if ms_max is not None and ms is not None:
            pen += max(0.0, 100.0 * (ms / ms_max - 1.0) + margin)
            ok = ok and ms <= ms_max * (1.0 + RELATIVE_TOL)
        if ok and J < best[0]:
            best[:] = [J, ov, ms, x.copy()]
        return J + weight * pen

    box = list(zip(lo, hi, strict=True))
    de = differential_evolution(fun, box, seed=seed, maxiter=maxiter, popsize=popsize,
                                tol=1e-8, polish=False, init="sobol")
    nm = minimize(fun, de.x, method="Nelder-Mead", bounds=box,
                  options={"xatol": 1e-7, "fatol": 1e-10, "maxfev": nm_evaluations})
    feasible = best[3] is not None
    if feasible:
        J, ov, ms, x = best
    else:
        x = np.clip(np.asarray(nm.x if nm.fun <= de.fun else de.x, dtype=float), lo, hi)
        J, ov, ms = evaluate(x) or (math.inf, math.nan, None)
    pid, impl = candidate(x)
    return DeployedOptimum(x=tuple(float(a) for a in x), pid=pid, implementation=impl,
                           objective=float(J), overshoot_pct=float(ov), ms=ms,
                           feasible=feasible, evaluations=count[0], refused=count[1])
