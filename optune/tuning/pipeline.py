"""Optimal PID tuning: CasADi/IPOPT on the Padé loop, verified on the exact delay.

:func:`tune` runs a :class:`Tuner`, one method per stage::

    check          specifications no controller can meet, work beyond the simulator's limits
    prepare        scaling, gain bounds, the starts (warm starts, every rule, a generic one)
    baselines      every applicable rule verified on the exact delay: candidates and rows
    solve_order    for each Padé order: IPOPT from the starts (multi-start, best first,
                   hill-valley skipping: optune.tuning.starts), every outcome verified on
                   the exact delay, the best candidates polished there
                   (optune.tuning.selection); stop when the model's objective is within
                   MODEL_GAP of the exact one at the best verified controller
    rescue         nothing verifies: the rules detuned; then the model's overshoot bound
                   tightened and re-solved
    result         TuneResult: never a silent success (``verified``, ``status``, notes)

A low-order Padé model can be exploited by the optimiser (0 % overshoot on the Padé
loop, much more on the real plant): that is why nothing leaves :func:`tune` without the
exact-delay verification, and why the result says which model each number is from.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from ..analysis.metrics import Metrics
from ..analysis.verification import (
    Verification,
    model_metrics,
    precheck,
    verify,  # noqa: F401  (imported from here by callers)
)
from ..errors import InfeasibleSpecError
from ..model.controller import PID
from ..model.plants import Plant, as_plant
from ..rules.rows import BaselineRow, baseline_row, verified_baselines
from ..spec import AUTO_ORDERS, TuneSpec
from .advice import deployed_warnings, result_warnings
from .deployed import DeployedRobust, deploy, deploy_robust
from .nlp import P, model_values
from .result import (
    DeployedResult,
    DeployedRow,
    RobustResult,
    SkippedStart,
    StartOutcome,
    TuneResult,
)
from .robust import tune_robust
from .scaling import Scaling, criterion_scale, graded_grid, normalised_bounds, param_vector
from .selection import (
    DETUNE_FACTORS,
    POLISH_STARTS,
    Candidate,
    baseline_candidates,
    best_outcome,
    detuned_candidates,
    group,
    select,
    verify_candidate,
)
from .solver import DEFAULT_CACHE, SolverCache, nlp_key, solve
from .starts import rule_starts, run_starts

__all__ = ["MODEL_GAP", "SCREEN_MAX_ITER", "SCREEN_STEP_DIVISOR", "SCREEN_TOL", "Tuner",
           "deployed_baseline_row", "tune"]

#: Auto Padé order: |J_model - J_exact| / J_exact below this at the answer.
MODEL_GAP = 0.01
#: Iteration cap of each multi-start run (its status is reported as it is).
SCREEN_MAX_ITER = 80
#: The multi-start's grid has n_steps / this steps (at least 100).
SCREEN_STEP_DIVISOR = 2
#: IPOPT tol of the multi-start on the coarse Padé(2) model.
SCREEN_TOL = 1e-6

Start = tuple[str, PID, np.ndarray]    # (name, its PID, normalised gains)




class Tuner:
    """One call of :func:`tune`: its stages as methods, the state they share as attributes.

    Parameters are those of :func:`tune` (``spec`` already built). Use :meth:`run`.
    """

    def __init__(self, plant: Plant, spec: TuneSpec, *, cache: SolverCache,
                 progress: Callable[[str], None] | None,
                 warm_starts: Sequence[tuple[str, PID]], baseline_starts: bool,
                 start_order: int | None) -> None:
        self.plant, self.spec, self.cache = plant, spec, cache
        self.say = progress or (lambda msg: None)
        self.warm_starts, self.baseline_starts = tuple(warm_starts), baseline_starts
        self.start_order = start_order
        self.t0 = time.perf_counter()
        self.notes: list[str] = []
        self.outcomes: list[StartOutcome] = []      # every IPOPT run
        self.skipped: list[SkippedStart] = []
        self.continued: list[str] = []              # L-BFGS runs that hit the iteration cap
        self.inc: Candidate | None = None           # the best verified controller so far
        self.model_best: StartOutcome | None = None  # the best IPOPT run of the last order
        self.model_best_ver: Verification | None = None
        self.model_at: tuple[PID, int, float, Metrics] | None = None  # Padé values at inc
        self.polished_from: list[PID] = []          # starts and results of the polishes
        # a warm-started call (a study's chain) polishes only its best candidate
        self.n_polish = POLISH_STARTS if baseline_starts else 1

    # ------------------------------------------------------------------ stages
    def run(self) -> TuneResult:
        """Every stage in order; the result."""
        precheck(self.plant, self.spec)
        self.prepare()
        self.baselines()
        orders = self.orders()
        self.order_used = orders[0]
        for oi, order in enumerate(orders):
            if self.solve_order(oi, order, last=oi + 1 == len(orders)):
                break
        self.note_multistart()
        self.rescue()
        return self.result()

    def prepare(self) -> None:
        """Scaling, bounds and the starts."""
        plant, spec = self.plant, self.spec
        self.sc = sc = Scaling.of(plant)
        self.lo, self.hi = normalised_bounds(plant, spec, sc)
        st = spec.structure
        starts: list[Start] = [
            (name, pid, np.clip(sc.to_x(plant, spec.pid_from(pid.kp, pid.ki, pid.kd), st),
                                self.lo, self.hi))
            for name, pid in self.warm_starts]
        base_starts = rule_starts(plant, spec, sc, self.lo, self.hi)
        if self.baseline_starts:
            starts += base_starts
        elif not starts:
            starts = base_starts[-1:]
        self.starts = starts
        self.s_r, _ = criterion_scale(spec, sc.Ts, sc.gain)

    def baselines(self) -> None:
        """The rules on the exact delay: candidates now, report rows at the end (with the
        model values of the Padé order actually used)."""
        self.say("verifying baselines on the exact delay")
        self.base_vers = verified_baselines(self.plant, self.spec)
        self.base_cands = baseline_candidates(self.plant, self.spec, self.base_vers)

    def orders(self) -> tuple[int, ...]:
        """The Padé orders to try: 0 without a delay, AUTO_ORDERS (from ``start_order``)
        or the spec's."""
        spec = self.spec
        if self.plant.theta == 0.0:
            self.notes.append("theta = 0: no delay, the NLP model is the exact loop "
                              "(Padé order 0)")
            return (0,)
        orders = AUTO_ORDERS if spec.pade_order == "auto" else (int(spec.pade_order),)
        if spec.pade_order == "auto" and self.start_order is not None:
            orders = tuple(o for o in orders if o >= self.start_order) or orders[-1:]
        return orders

    def solve_order(self, oi: int, order: int, *, last: bool) -> bool:
        """IPOPT on the Padé(``order``) model, the candidates verified and the best ones
        polished; True when the model agrees with the exact delay at the answer (no
        higher order needed)."""
        plant, spec, sc = self.plant, self.spec, self.sc
        st = spec.structure
        # the multi-start runs on a coarser grid (half the steps); later orders refine
        # the best controller so far on the full grid
        screening = oi == 0 and not last
        n_steps = max(spec.n_steps // SCREEN_STEP_DIVISOR, 100) if screening else spec.n_steps
        # later orders start from the best controller so far, a chained study point
        # from its neighbour's optimum: both are warm starts (small initial barrier)
        warm = oi > 0 or (bool(self.warm_starts) and not self.baseline_starts)
        key = nlp_key(spec, order, n_steps, tol=SCREEN_TOL if screening else 1e-6,
                      max_iter=SCREEN_MAX_ITER if screening else 300, warm=warm,
                      graded=graded_grid(plant, spec, sc), plant_form=sc.form)
        self.say(f"building/solving Padé({order}) NLP ({n_steps} steps)")
        built = self.cache.get(key)
        if oi == 0:
            starts = self.starts
        else:
            if self.inc is not None:
                src = self.inc
            else:
                assert self.model_best is not None  # the previous order ran
                src = Candidate.of_outcome(self.model_best, None)
            tag = "+polish" if src.polished else ""
            starts = [(f"{src.name}@pade{self.order_used}{tag}", src.pid,
                       sc.to_x(plant, src.pid, st))]
        p = param_vector(plant, spec, sc, n_steps=n_steps)
        runs, skipped, continued = run_starts(
            plant, spec, sc, built, self.cache, p, self.lo, self.hi, starts, self.s_r,
            skip_basins=oi == 0 and len(starts) > 1)
        order_out = [o for o, _ in runs]
        self.outcomes.extend(order_out)
        self.skipped.extend(skipped)
        self.continued.extend(continued)
        if oi == 0 and not any(o.success and o.feasible_exact for o in order_out) \
                and all("Infeasible" in o.status for o in order_out):
            # every start says infeasible: name the worst constraint group
            g, _ = built.cons(sc.to_x(plant, order_out[0].pid, st), p)
            g = np.array(g).ravel()
            viol = np.maximum(np.array(built.g_lb) - g, g - np.array(built.g_ub))
            worst = group(built.g_names[int(np.argmax(viol))])
            raise InfeasibleSpecError(
                f"constraints: no {st.value.upper()} controller found that meets "
                f"them on the Padé({order}) model; the most violated is {worst} "
                f"(IPOPT: {order_out[0].status})", constraint=worst)
        self.model_best = best_outcome(order_out)
        self.model_best_ver = next(v for o, v in runs if o is self.model_best)
        self.order_used = order
        cands = [Candidate.of_outcome(o, v) for o, v in runs]
        cands += self.base_cands if oi == 0 else []
        cands += [self.inc] if self.inc is not None else []
        if spec.polish:
            self.say(f"polishing on the exact delay (Padé({order}) candidates)")
        self.inc = select(plant, spec, cands, self.model_best, n_polish=self.n_polish,
                          first_only=not self.baseline_starts, notes=self.notes,
                          done=self.polished_from)
        if self.inc is None:
            why = "no candidate verifies on the exact delay"
        else:
            j_m, m_m = model_metrics(plant, self.inc.pid, spec, order)
            self.model_at = (self.inc.pid, order, j_m, m_m)
            gap = abs(j_m - self.inc.objective) / max(abs(self.inc.objective), 1e-300)
            if gap < MODEL_GAP:
                return True
            why = (f"at the best verified controller the model's objective differs from the "
                   f"exact one by {100 * gap:.2f} %")
        if not last:
            self.notes.append(f"Padé({order}): {why}; raising the order")
        elif self.inc is not None and spec.pade_order == "auto":
            self.notes.append(
                f"Padé({order}): {why}, above {100 * MODEL_GAP:g} %, and no higher "
                "automatic order; the answer itself is verified on the exact delay")
        return False

    def note_multistart(self) -> None:
        """Notes on the skipped starts and the stalled limited-memory runs."""
        if self.skipped:
            self.notes.append(
                f"{len(self.skipped)} of {len(self.starts)} starts skipped: the hill-valley "
                f"test put each in the basin of an optimum already found on the Padé("
                f"{self.skipped[0].pade_order}) model (listed with the starts)")
        if self.continued:
            c = self.continued
            self.notes.append(
                f"IPOPT with the limited-memory Hessian reached its iteration limit "
                f"from {len(c)} start(s) ({', '.join(c[:4])}{', ...' if len(c) > 4 else ''}); "
                "each continued from there with the exact Hessian (its status is the one "
                "reported)")

    def rescue(self) -> None:
        """Nothing verifies: the rules detuned are candidates; then (or with the polish
        off, when the model's answer fails) the overshoot bound is tightened."""
        plant, spec = self.plant, self.spec
        assert self.model_best is not None
        if self.inc is None and self.base_vers:
            # the rules detuned (all gains by one factor), so that a controller meeting
            # every constraint wins over "UNVERIFIED"
            detuned = detuned_candidates(plant, spec, self.base_vers)
            self.notes.append(
                f"no candidate verifies: {len(detuned)} detuned rule(s) verify "
                f"(gains x {DETUNE_FACTORS[0]:g} .. {DETUNE_FACTORS[-1]:.2g})")
            if detuned:
                self.inc = select(plant, spec, detuned, self.model_best, n_polish=1,
                                  first_only=True, notes=self.notes, done=self.polished_from)
        # the model's answer fails on the exact delay and nothing repaired it (no candidate
        # verifies, or the polish is off): tighten the model's overshoot bound by the
        # observed excess (then twice it) and re-solve from the model's best point; a
        # tightened solution counts only if it verifies and beats the incumbent
        if spec.constraints.max_overshoot_pct is not None and (
                self.inc is None or (not spec.polish and not self.model_best.feasible_exact)):
            tried = self.tighten()
            self.outcomes.extend(o for o, _ in tried)
            if any(o.feasible_exact for o, _ in tried):
                self.inc = select(
                    plant, spec, [Candidate.of_outcome(o, v) for o, v in tried]
                    + ([self.inc] if self.inc is not None else []),
                    best_outcome([o for o, _ in tried]), n_polish=1, first_only=True,
                    notes=self.notes, done=self.polished_from)

    def tighten(self) -> list[tuple[StartOutcome, Verification]]:
        """Re-solve from the model's best run with the model's overshoot bound tightened by
        the excess seen on the exact delay (then twice it), until a solution verifies."""
        plant, spec, sc = self.plant, self.spec, self.sc
        start, order = self.model_best, self.order_used
        limit = spec.constraints.max_overshoot_pct
        assert start is not None and limit is not None  # run() calls it with an OV bound
        built = self.cache.get(nlp_key(spec, order, warm=True,
                                       graded=graded_grid(plant, spec, sc),
                                       plant_form=sc.form))
        ver0 = self.model_best_ver if self.model_best_ver is not None else \
            verify_candidate(plant, start.pid, spec)[0]
        tried: list[tuple[StartOutcome, Verification]] = []
        if ver0 is None:     # the model's best loop cannot be evaluated: no excess to use
            return tried
        excess = ver0.metrics.overshoot_pct - limit
        for factor in (1.0, 2.0):
            if not excess > 0:
                break
            ov_margin = factor * excess / 100.0 + 1e-5
            self.notes.append(
                f"tightening the model's overshoot bound by {100 * ov_margin:.3g} pp")
            p = param_vector(plant, spec, sc, ov_margin=ov_margin)
            p[P["scale"]] = max(start.objective_model / self.s_r, 1e-12)
            x, status, ok, iters, wt = solve(
                built, sc.to_x(plant, start.pid, spec.structure), p, self.lo, self.hi)
            pid = sc.from_x(plant, x, spec)
            ver, why = verify_candidate(plant, pid, spec)
            if ver is None:
                self.notes.append(f"the tightened solution fails: {why}")
                break
            jn = model_values(built, x, p)[0]
            tried.append((StartOutcome(
                name=f"{start.name}+margin", start=start.pid, start_scale=1.0,
                pade_order=order, status=status, success=ok, iterations=iters,
                wall_time_s=wt, pid=pid, objective_model=float(jn) * self.s_r,
                objective_exact=ver.objective, feasible_exact=ver.feasible,
                violations=ver.violations), ver))
            if ver.feasible:
                break
        return tried

    def final(self) -> tuple[Candidate, Verification]:
        """The answer and its verification: the best verified controller, else the
        model's best run (flagged later), else, if that loop cannot be evaluated on the
        exact delay, the best baseline that can.

        Raises
        ------
        InfeasibleSpecError
            If no candidate's loop can be evaluated on the exact delay at all.
        """
        assert self.model_best is not None
        if self.inc is not None:
            final = self.inc
        else:
            final = Candidate.of_outcome(self.model_best, self.model_best_ver)
        if final.verification is not None:
            return final, final.verification
        ver, why = verify_candidate(self.plant, final.pid, self.spec)
        if ver is not None:
            return final, ver
        self.notes.append(f"the model's best controller ({final.name}) fails: {why}")
        others = sorted((c for c in self.base_cands if c.verification is not None),
                        key=lambda c: c.objective)
        if not others:
            raise InfeasibleSpecError(
                f"constraints: no controller found whose loop can be evaluated on the exact "
                f"delay; the model's best: {why}", constraint="stability")
        best = others[0]
        assert best.verification is not None  # filtered above
        return best, best.verification

    def result(self) -> TuneResult:
        """The answer: the best verified candidate (or the model's best, flagged), its
        model values, the baseline rows and the notes."""
        plant, spec, notes = self.plant, self.spec, self.notes
        assert self.model_best is not None
        order_used = self.order_used
        final, ver = self.final()
        x_fin = self.sc.to_x(plant, final.pid, spec.structure)
        at_bound = [n for n, xv, h_ in zip(spec.gain_names, x_fin, self.hi, strict=True)
                    if xv >= 0.99 * h_]
        # warnings (t_s = inf, gains at a bound, the setpoint kick): VERIFIED keeps its
        # meaning, these say what the constraints did not ask about
        notes.extend(result_warnings(plant, spec, final.pid, ver, at_bound))
        m_at = self.model_at
        if m_at is not None and m_at[0] == final.pid and m_at[1] == order_used:
            j_model, m_pade = m_at[2], m_at[3]
        else:
            j_model, m_pade = model_metrics(plant, final.pid, spec, order_used)
        rows = (baseline_row(plant, spec, name, pid, bver, order_used)
                for name, pid, bver in self.base_vers)
        base_rows = [r for r in rows if r is not None]
        ipopt_ok = any(o.success for o in self.outcomes)
        # success: verified on the exact delay, and IPOPT converged on the model at least once
        success = ver.feasible and ipopt_ok
        if not ipopt_ok:
            notes.append("no IPOPT run reported success (see starts)")
        if not ver.feasible:
            notes.append("UNVERIFIED: the best controller found fails on the exact delay: "
                         + "; ".join(ver.violations))
        return TuneResult(
            plant=plant, spec=spec, pid=final.pid, verified=ver.feasible, success=success,
            status=final.status, objective_model=j_model, objective_exact=ver.objective,
            verification=ver, metrics_pade=m_pade, pade_order=order_used,
            warm_start=final.name, iterations=final.iterations,
            wall_time_s=time.perf_counter() - self.t0, starts=tuple(self.outcomes),
            baselines=tuple(base_rows), polished=final.polished, notes=tuple(notes),
            skipped=tuple(self.skipped))


def tune(
    plant: Plant | Any,
    spec: TuneSpec | None = None,
    *,
    delay: float | None = None,
    cache: SolverCache | None = None,
    progress: Callable[[str], None] | None = None,
    warm_starts: Sequence[tuple[str, PID]] = (),
    baseline_starts: bool = True,
    start_order: int | None = None,
    **kwargs: Any,
) -> TuneResult:
    """Optimal PID gains for ``plant`` under ``spec``, verified on the exact delay.

    Parameters
    ----------
    plant : FOPTD, SOPTD, IPTD, RationalPlant or control.TransferFunction
        The process; a python-control system with ``delay`` (a first-order lag
        k/(tau s + 1) becomes an FOPTD, anything else a RationalPlant:
        :func:`optune.model.plants.as_plant`).
    spec : TuneSpec, optional
        The problem; keyword arguments build one if not given (``tune(plant,
        criterion="ise", constraints=Constraints(max_overshoot_pct=5))``).
    delay : float, optional
        The dead time theta in seconds of a python-control ``plant`` (required with
        one, refused with an FOPTD).
    cache : SolverCache, optional
        Built solvers to reuse (default: a module-level cache, so repeated calls and
        studies build each NLP once).
    progress : callable, optional
        Called with a short message at each stage.
    warm_starts : sequence of (name, PID), optional
        Extra starting points (e.g. the solution of a neighbouring study point). With
        the baselines they run best-first (the model's objective at the scaled start).
    baseline_starts : bool
        Start IPOPT from every applicable baseline too (default). With False only
        ``warm_starts`` (or the generic start if there are none) are used; the baselines
        are still evaluated and reported.
    start_order : int, optional
        With ``pade_order: "auto"``: the first Padé order to try, e.g. the order a
        neighbouring study point ended with (its optimum is the warm start; screening
        on a lower order first would only repeat it). Orders below it are skipped.

    Returns
    -------
    TuneResult
        ``verified`` is True only if the returned gains meet every constraint on the
        exact delay; otherwise the result is the least-bad candidate, flagged.

    Raises
    ------
    InfeasibleSpecError
        If the specification provably cannot be met (before solving), or every start
        of IPOPT ends in an infeasibility status.
    ParameterError
        For invalid arguments.
    SolverError
        If CasADi/IPOPT fail in a way no result can come from: a solver cannot be
        created, a solve raises, or IPOPT ends on non-finite gains (IPOPT's statuses
        themselves, infeasible or stalled, are reported in the result instead).

    Notes
    -----
    With ``pade_order: "auto"`` the multi-start runs on Padé(2); starts that the
    hill-valley test places in the basin of an optimum already found are skipped (and
    reported). The best candidates are polished on the exact delay; the order is raised
    (IPOPT on Padé(6) from the best verified controller, then the polish again) unless
    that controller verifies and its Padé-model objective is within 1 % of the exact one.
    """
    if spec is None:
        spec = TuneSpec(**kwargs)
    elif kwargs:
        spec = replace(spec, **kwargs)
    plant = as_plant(plant, delay=delay)
    cache = DEFAULT_CACHE if cache is None else cache
    spec.check_plant(plant)   # extra plants of its class, a box that fits it
    if spec.deployed:
        # the controller as deployed: the idealised problem first (its optimum is the
        # deployed tuner's first start and the row "continuous optimum as deployed")
        if progress is not None:
            progress("the idealised (continuous) problem")
        cont = tune(plant, spec.continuous(), cache=cache, progress=progress,
                    warm_starts=warm_starts, baseline_starts=baseline_starts,
                    start_order=start_order)
        if progress is not None:
            progress("the controller as deployed (exact hybrid loop)")
        if spec.is_robust:
            return robust_deployed_result(plant, spec, deploy_robust(
                plant, spec, continuous=cont, progress=progress))
        return deployed_result(plant, spec, deploy(plant, spec, continuous=cont))
    if spec.is_robust:
        # a set of plants: the cutting-plane tuner, starting from this function's
        # nominal optimum (optune.tuning.robust)
        def nominal(p: Plant, s: TuneSpec, **kw: Any) -> TuneResult:
            return tune(p, s, warm_starts=warm_starts, baseline_starts=baseline_starts,
                        start_order=start_order, **kw)

        return tune_robust(plant, spec, cache=cache, progress=progress, tune_nominal=nominal)
    return Tuner(plant, spec, cache=cache, progress=progress, warm_starts=warm_starts,
                 baseline_starts=baseline_starts, start_order=start_order).run()


#: IPOPT statuses of a converged run.
_CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def robust_deployed_result(plant: Plant, spec: TuneSpec, dr: DeployedRobust) -> TuneResult:
    """The :class:`TuneResult` of the controller as deployed on a set of plants: the
    deployed result (:func:`deployed_result`) with the set's verdict and a
    :class:`RobustResult` (the rows, each as deployed, checked on the set)."""
    nominal = deployed_result(plant, spec.nominal(), dr.nominal)
    one = deployed_result(plant, spec, dr.result)
    rv = dr.verification
    price = (rv.nominal_objective / dr.nominal.objective
             if dr.nominal.objective > 0 and math.isfinite(dr.nominal.objective) else math.nan)
    robust = RobustResult(plants=dr.plants, verification=rv, design=dr.design,
                          rounds=dr.rounds, horizon=dr.horizon, nominal=nominal,
                          nominal_on_set=dr.nominal_on_set, price=price,
                          baselines=dr.baselines)
    return replace(one, verified=rv.verified, success=rv.verified and one.success,
                   objective_exact=rv.objective, robust=robust,
                   wall_time_s=dr.result.wall_time_s + dr.result.continuous.wall_time_s)


def deployed_baseline_row(row: DeployedRow) -> BaselineRow:
    """A row run as deployed as a :class:`~optune.rules.BaselineRow` of the reports (its
    verification on the exact hybrid loop; no Padé model: ``pade_order`` 0)."""
    check = row.check
    return BaselineRow(name=row.name, pid=check.pid, verification=check.verification(),
                       objective_model=math.nan, metrics_pade=check.metrics, pade_order=0)


def deployed_result(plant: Plant, spec: TuneSpec, dep: DeployedResult) -> TuneResult:
    """The :class:`TuneResult` of the controller as deployed: its gains, verdict, objective
    and verification are the deployed tuner's (the exact hybrid loop); the rows are the
    continuous optimum and every rule run as deployed; ``starts`` and ``skipped`` are the
    idealised problem's multi-start (``deployed.continuous``)."""
    cont = dep.continuous
    statuses = [status for _, status, _, _ in dep.nlp]
    won = "exact polish" if dep.polished else "nlp"
    status = (statuses[0] if statuses else "not_run") + (
        "; polished on the exact hybrid loop (Nelder-Mead)" if dep.polished else "")
    return TuneResult(
        plant=plant, spec=spec, pid=dep.pid, verified=dep.verified,
        success=dep.verified and any(s in _CONVERGED for s in statuses), status=status,
        objective_model=math.nan, objective_exact=dep.objective,
        verification=dep.check.verification(), metrics_pade=dep.check.metrics,
        pade_order=0, warm_start=won, iterations=sum(it for _, _, it, _ in dep.nlp),
        wall_time_s=cont.wall_time_s + dep.wall_time_s, starts=cont.starts,
        baselines=tuple(deployed_baseline_row(r) for r in dep.rows), polished=dep.polished,
        notes=tuple(deployed_warnings(plant, spec, dep)) + tuple(dep.notes),
        skipped=cont.skipped, deployed=dep)
