"""Robust tuning: the best gains that meet every constraint on every plant of a set.

A set is an uncertainty box around the nominal plant (``TuneSpec.uncertainty``, on the
numeric fields of any plant class), extra plants of its class (``TuneSpec.plants``) and
the nominal plant itself; its interior is not covered by its vertices (overshoot is not
monotone in the fields). Every plant of the set is solved in the nominal's NLP form
(:attr:`~optune.tuning.scaling.Scaling.form`), each with its own parameters. The tuner
solves the semi-infinite problem by cutting planes:

1. the nominal optimum (:func:`optune.tuning.tune` on the nominal plant alone): the
   first start, and the reference of the *price of robustness*;
2. a design set D: the nominal plant, the extra plants, the box's vertices and centre;
3. round r: one IPOPT solve of the Padé NLP over D with shared gains (every plant's NLP
   is the nominal tuner's, evaluated side by side with CasADi's ``map``: the cost grows
   linearly with D), from the previous round's answer (round 1: the nominal optimum
   and every rule, each scaled into the model's feasible set on D; a run that stops at
   IPOPT's iteration limit goes on from where it stopped while it gains,
   :data:`STALL_RESTARTS` times at most: the long valley of a lag-dominant box with the
   filter tied to the gains); the best outcome is polished on the exact delay over D
   (:func:`optune.tuning.exact_polish.polish` with the other plants);
4. the answer is checked on the exact delay on the set's grid and by local worst-case
   searches (:func:`optune.analysis.robust.verify_set`); the worst plant of each
   violated quantity (and, for ``robust: worst``, the plant of the largest objective)
   joins D, and the next round starts from the answer;
5. it stops when the checks meet every constraint (VERIFIED, robust) - for ``worst``
   also when no plant of the searches has an objective above the design set's largest -
   or when a round adds no new plant or :data:`MAX_ROUNDS` are done (UNVERIFIED: the
   least-violating answer, with the binding plant).

The objective of ``robust: nominal`` is the nominal plant's, of ``mean`` the average over
the box's centre and vertices, the extra and the nominal plant (a fixed set, in D from
the start), of ``worst`` the largest over D (an epigraph variable t >= J_p).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from ..analysis.robust import PlantCheck, PlantSet, RobustVerification, screen_set, verify_set
from ..analysis.verification import RELATIVE_TOL, precheck, verify
from ..errors import InfeasibleSpecError, ParameterError, SolverError
from ..model.controller import PID
from ..model.plants import Plant
from ..spec import TuneSpec
from .advice import result_warnings
from .exact_polish import polish
from .nlp import BuiltNLP, P, solver_options
from .result import RobustBaseline, RobustResult, RobustRound, StartOutcome, TuneResult
from .scaling import (
    Scaling,
    criterion_scale,
    derivative_time_max,
    graded_grid,
    normalised_bounds,
    param_vector,
)
from .solver import SolverCache, nlp_key

__all__ = ["CUTS_PER_ROUND", "FALLBACK_STARTS", "FIRST_ROUND_STARTS", "MAX_ROUNDS",
           "MODEL_FEASIBLE", "STALL_RESTARTS", "START_BISECTIONS", "WORST_GAP", "RobustNLP",
           "tune_robust"]

#: Rounds of the cutting-plane loop at most.
MAX_ROUNDS = 8
#: Plants added to the design set per round at most (the worst of each violated quantity).
CUTS_PER_ROUND = 3
#: Starts of the first round's IPOPT runs (the best by the model's merit); more, up to
#: :data:`FALLBACK_STARTS` in all, while none has ended on gains feasible on the model
#: (an iteration limit on a feasible point is left to the exact polish).
FIRST_ROUND_STARTS = 1
FALLBACK_STARTS = 4
#: Largest constraint violation of the model at which a run's gains count as feasible.
MODEL_FEASIBLE = 1e-6
#: ``robust: worst`` has converged when no plant checked has an objective above the
#: design set's largest by more than this (relative).
WORST_GAP = 1e-3
#: Restarts of a run that stopped at IPOPT's iteration limit (from where it stopped).
STALL_RESTARTS = 3
#: IPOPT's status of a run stopped at its iteration limit.
STALLED = "Maximum_Iterations_Exceeded"
#: The name of the nominal optimum among the first round's starts.
NOMINAL_START = "nominal optimum"
#: Bisections scaling a start into the model's feasible set on the design set.
START_BISECTIONS = 6


# ============================================================================ the NLP
class RobustNLP:
    """The Padé NLP of one plant (``base``), evaluated on ``n`` plants with shared gains.

    Unknowns: the gains y normalised by the *nominal* plant (the nominal tuner's x), and
    t for ``worst``. Plant j sees x_j = R_j * y (its own normalisation) and its own
    parameter vector; its objective, in plant units over the scale, is C_j obj_j.

    Parameters
    ----------
    base : BuiltNLP
        The single-plant NLP (its ``cons`` Function, bounds and key).
    n : int
        Plants in the design set.
    worst : bool
        Minimise t subject to C_j obj_j <= t (else the sum of C_j obj_j).
    """

    def __init__(self, base: BuiltNLP, n: int, worst: bool) -> None:
        nx = base.nx
        self.base, self.n, self.worst, self.nx = base, n, worst, nx
        y = ca.SX.sym("y", nx)
        t = ca.SX.sym("t", 1) if worst else ca.SX(0, 1)
        Pm = ca.SX.sym("P", base.cons.size1_in(1), n)   # PARAMS and the plant form's
        R = ca.SX.sym("R", nx, n)
        C = ca.SX.sym("C", 1, n)
        X = R * ca.repmat(y, 1, n)
        G, obj = base.cons.map(n)(X, Pm)
        J = obj * C
        g = [ca.vec(G)]
        lbg = list(base.g_lb) * n
        ubg = list(base.g_ub) * n
        if worst:
            g.append(ca.vec(J - t))
            lbg += [-math.inf] * n
            ubg += [0.0] * n
            f = t
        else:
            f = ca.sum2(J)
        z = ca.vertcat(y, t)
        pvec = ca.vertcat(ca.vec(Pm), ca.vec(R), ca.vec(C))
        gvec = ca.vertcat(*g)
        self.lbg, self.ubg = np.array(lbg), np.array(ubg)
        try:
            self.solver = ca.nlpsol("optune_robust", "ipopt",
                                    {"x": z, "p": pvec, "f": f, "g": gvec},
                                    solver_options(base.key, None))
        except RuntimeError as exc:
            raise SolverError(f"IPOPT: the robust solver could not be created: {exc}",
                              status="nlpsol_failed") from exc
        self.terms = ca.Function("terms", [z, pvec], [gvec, f, J])

    def violation(self, z: np.ndarray, p: np.ndarray) -> float:
        """The largest constraint violation at ``z`` (inf where not finite)."""
        g = np.asarray(self.terms(z, p)[0], dtype=float).ravel()
        if not np.all(np.isfinite(g)):
            return math.inf
        return float(np.max(np.concatenate([[0.0], self.lbg - g, g - self.ubg])))

    def objectives(self, z: np.ndarray, p: np.ndarray) -> np.ndarray:
        """C_j obj_j of every plant at ``z``."""
        return np.asarray(self.terms(z, p)[2], dtype=float).ravel()


@dataclass(frozen=True)
class _Design:
    """The design set's plants and the NLP parameters that describe them."""

    plants: tuple[Plant, ...]
    roles: tuple[str, ...]
    p: np.ndarray          # vec(P), vec(R), vec(C)


def _nlp_spec(spec: TuneSpec, nominal_pid: PID) -> TuneSpec:
    """The spec of the design-set NLP: ``spec``, with a derivative filter of
    tf = kd/(N kp) held at the nominal optimum's tf (the answer is then polished with the
    spec's own rule). With tf tied to the gains the design-set NLP of a lag-dominant
    plant stalls at IPOPT's iteration limit on a long valley (the fitted thermal lab:
    ITAE 1983 instead of 162)."""
    if spec.tf is not None or not spec.structure.has_d or not nominal_pid.tf > 0.0:
        return spec
    return replace(spec, tf=float(nominal_pid.tf))


def _design(nominal: Plant, spec: TuneSpec, plants: Sequence[tuple[Plant, str]],
            weights: Sequence[float], n_steps: int, graded: bool, scale: float) -> _Design:
    """Parameters of the robust NLP for ``plants`` (``weights``: objective weights)."""
    sc0 = Scaling.of(nominal)
    d0 = sc0.to_x(nominal, PID(kp=1.0, ki=1.0, kd=1.0), spec.structure)
    s0 = criterion_scale(spec, sc0.Ts, nominal.k)[0]
    td = derivative_time_max(nominal)
    cols_p, cols_r, cols_c = [], [], []
    for (q, _), w in zip(plants, weights, strict=True):
        sc = Scaling.of(q)
        p = param_vector(q, spec, sc, n_steps=n_steps, graded=graded)
        p[P["tdmax"]] = td / sc.Ts        # one physical Td limit for every plant
        cols_p.append(p)
        cols_r.append(sc.to_x(q, PID(kp=1.0, ki=1.0, kd=1.0), spec.structure) / d0)
        cols_c.append(w * criterion_scale(spec, sc.Ts, q.k)[0] / s0 / scale)
    Pm = np.array(cols_p).T
    R = np.array(cols_r).T
    return _Design(plants=tuple(q for q, _ in plants), roles=tuple(r for _, r in plants),
                   p=np.concatenate([Pm.ravel(order="F"), R.ravel(order="F"),
                                     np.array(cols_c)]))


# ============================================================================ the tuner
def _weights(roles: Sequence[str], mode: str) -> list[float]:
    """Objective weights over the design set: the nominal plant's (``nominal``), the mean
    over the base plants (``mean``, cuts weigh 0), all 1 (``worst``: the epigraph)."""
    if mode == "nominal":
        return [1.0 if r == "nominal" else 0.0 for r in roles]
    if mode == "mean":
        base = [r in ("nominal", "extra", "vertex", "centre") for r in roles]
        return [1.0 / sum(base) if b else 0.0 for b in base]
    return [1.0] * len(roles)


class _RobustTuner:
    """One call of :func:`tune_robust` (see the module docstring for the stages)."""

    def __init__(self, plant: Plant, spec: TuneSpec, cache: SolverCache,
                 progress: Callable[[str], None] | None, tune_nominal: Callable[..., TuneResult]
                 ) -> None:
        self.t0 = time.perf_counter()
        self.plant, self.cache = plant, cache
        self.say = progress or (lambda msg: None)
        self.tune_nominal = tune_nominal
        pset = PlantSet.of(plant, spec)
        # one horizon for every plant, so that their objectives compare
        self.spec = replace(spec, horizon=pset.horizon(spec))
        self.pset = PlantSet.of(plant, self.spec)
        self.notes: list[str] = []
        self.outcomes: list[StartOutcome] = []

    # ------------------------------------------------------------------ stages
    def run(self) -> TuneResult:
        spec, plant = self.spec, self.plant
        base = list(self.pset.base_plants())
        self.say(f"robust tuning over {len(base)} base plants, a grid of "
                 f"{len(self.pset.grid_plants())} and local searches")
        nominal = self.tune_nominal(plant, spec.nominal(), cache=self.cache,
                                    progress=self.say)
        nom_on_set = self._screened(nominal.pid)[0]
        order = nominal.pade_order
        self.nlp_spec = _nlp_spec(spec.nominal(), nominal.pid)
        graded = graded_grid(plant, self.nlp_spec)
        n_steps = max(spec.n_steps // 2, 100)
        self.sc = Scaling.of(plant)
        key = nlp_key(self.nlp_spec, order, n_steps, warm=True, graded=graded,
                      plant_form=self.sc.form)
        self.base_nlp = self.cache.get(key)
        lo, hi = normalised_bounds(plant, spec.nominal(), self.sc)
        self.lo, self.hi = lo, hi
        self.scale = max(abs(nominal.objective_exact), 1e-12)
        design: list[tuple[Plant, str]] = base
        starts = [(NOMINAL_START, nominal.pid)] + [
            (f"rule {row.name}", row.pid) for row in nominal.baselines]
        rounds: list[RobustRound] = []
        best: tuple[PID, RobustVerification] | None = None      # verified
        least: tuple[PID, RobustVerification] | None = None     # least violating
        prev: PID | None = None
        for r in range(1, MAX_ROUNDS + 1):
            t_r = time.perf_counter()
            self.say(f"robust round {r}: IPOPT over {len(design)} plants")
            pid, status, iters = self._solve_round(design, starts if r == 1 else
                                                   [("previous round", prev)], n_steps, graded)
            pid = self._polish(design, pid)
            if self._design_score(design, pid)[0] > 0:
                # the model's answer fails on a design plant and the polish did not
                # repair it (the Padé model misses a delay-dominant loop's instability,
                # say): the answer, the previous round's and the nominal optimum scaled
                # down into the exact feasible set of the design set, then polished
                pid = self._rescue(design, [pid, prev, nominal.pid], pid)
            rv = verify_set(self.pset, pid, spec, design=[q for q, _ in design],
                            search="clean")
            excess = max((v for q, (v, _) in rv.worst.items() if q != "objective"),
                         default=-math.inf)
            cuts = self._cuts(rv, design)
            converged = rv.verified and not any(q == "objective" for _, q in cuts)
            if rv.verified and (best is None or rv.objective < best[1].objective):
                best = (pid, rv)
            if least is None or excess < _excess(least[1]):
                least = (pid, rv)
            rounds.append(RobustRound(
                index=r, design_size=len(design), pid=pid, objective=rv.objective,
                worst_excess=excess, verified=rv.verified, added=tuple(cuts), status=status,
                iterations=iters, wall_time_s=time.perf_counter() - t_r))
            if converged:
                break
            if not cuts:
                self.notes.append(f"robust round {r}: the checks fail only on plants of the "
                                  "design set; no cut can be added")
                break
            design = design + [(q, f"cut {quantity}") for q, quantity in cuts]
            prev = pid
        else:
            self.notes.append(f"robust tuning stopped after {MAX_ROUNDS} rounds")
        final = best if best is not None else least
        assert final is not None
        return self._result(final[0], final[1], nominal, nom_on_set, design, rounds)

    def _solve_round(self, design: Sequence[tuple[Plant, str]],
                     starts: Sequence[tuple[str, PID | None]], n_steps: int, graded: bool
                     ) -> tuple[PID, str, int]:
        """IPOPT on the robust NLP over ``design`` from the best ``starts``."""
        spec = self.spec.nominal()
        nlp_spec = self.nlp_spec
        worst = self.spec.robust == "worst"
        weights = _weights([role for _, role in design], self.spec.robust)
        d = _design(self.plant, nlp_spec, design, weights, n_steps, graded, self.scale)
        nlp = self._nlp(len(design), worst)
        lo = np.concatenate([self.lo, [-math.inf] if worst else []])
        hi = np.concatenate([self.hi, [math.inf] if worst else []])
        prepared = []
        for name, pid in starts:
            if pid is None:
                continue
            y = np.clip(self.sc.to_x(self.plant, pid, spec.structure), self.lo, self.hi)
            y, shrink = self._feasible(nlp, d, y, worst)
            z = self._with_t(nlp, d, y, worst)
            merit = float(np.sum(nlp.objectives(z, d.p)) if not worst
                          else np.max(nlp.objectives(z, d.p)))
            merit += 100.0 * nlp.violation(z, d.p)
            prepared.append((merit, name, pid, z, shrink))
        prepared.sort(key=lambda s: s[0])
        best: tuple[tuple[float, float], PID, str, np.ndarray] | None = None
        iters_total = 0
        feasible = False

        def run(name: str, pid0: PID, z0: np.ndarray, shrink: float
                ) -> tuple[tuple[float, float], PID, str, np.ndarray] | None:
            nonlocal iters_total, feasible
            t1 = time.perf_counter()
            sol = nlp.solver(x0=z0, p=d.p, lbx=lo, ubx=hi, lbg=nlp.lbg, ubg=nlp.ubg)
            st = nlp.solver.stats()
            z = np.array(sol["x"], dtype=float).ravel()
            if not np.all(np.isfinite(z)):
                return None
            run_status = str(st.get("return_status", "unknown"))
            iters = int(st.get("iter_count", -1))
            iters_total += iters
            pid = self.sc.from_x(self.plant, z[:nlp.nx], spec)
            f = float(np.sum(nlp.objectives(z, d.p))) if not worst else \
                float(np.max(nlp.objectives(z, d.p)))
            viol = nlp.violation(z, d.p)
            self.outcomes.append(StartOutcome(
                name=f"{name}@robust{len(design)}", start=pid0, start_scale=shrink,
                pade_order=self.base_nlp.key.order, status=run_status,
                success=bool(st.get("success", False)), iterations=iters,
                wall_time_s=time.perf_counter() - t1, pid=pid,
                objective_model=f * self.scale, objective_exact=math.nan,
                feasible_exact=False, violations=()))
            feasible = feasible or viol <= MODEL_FEASIBLE
            # a run feasible on the model before any that is not: an overshooting
            # iterate's signed-error ITAE (|e| = e on the feasible set) is negative and
            # would otherwise win (issue 25)
            return (0.0 if viol <= MODEL_FEASIBLE else 1.0, f + 100.0 * viol), pid, \
                run_status, z

        ran = set()
        for i, (_, name, pid0, z0, shrink) in enumerate(prepared[:FALLBACK_STARTS]):
            if i >= FIRST_ROUND_STARTS and feasible:
                break
            ran.add(name)
            out = run(name, pid0, z0, shrink)
            if out is not None and (best is None or out[0] < best[0]):
                best = out
        if best is None or best[2] != STALLED:
            if best is None:
                raise SolverError("IPOPT: no robust run ended on finite gains",
                                  status="no_run")
            return best[1], best[2], iters_total
        # a run stopped at IPOPT's iteration limit on a long valley (a lag-dominant
        # box's with the filter tied to the gains): the nominal optimum's start too if it
        # was not the one run (the round's best start by the model's merit may be a rule
        # far off), and each run goes on from where it stopped while it gains
        runs = [best]
        for _, name, pid0, z0, shrink in prepared:
            if name == NOMINAL_START and name not in ran:
                out = run(name, pid0, z0, shrink)
                if out is not None:
                    runs.append(out)
        finished = []
        for out in runs:
            for _ in range(STALL_RESTARTS):
                if out[2] != STALLED:
                    break
                again = run("iteration limit, restarted", out[1], out[3], 1.0)
                if again is None or not again[0] < out[0]:
                    break
                out = again
            finished.append(out)
        pick = min(finished, key=lambda o: o[0])
        return pick[1], pick[2], iters_total

    def _nlp(self, n: int, worst: bool) -> RobustNLP:
        return self.cache.other(("robust", self.base_nlp.key, n, worst),
                                lambda: RobustNLP(self.base_nlp, n, worst))

    def _with_t(self, nlp: RobustNLP, d: _Design, y: np.ndarray, worst: bool) -> np.ndarray:
        if not worst:
            return y
        z = np.concatenate([y, [0.0]])
        js = nlp.objectives(z, d.p)
        return np.concatenate([y, [float(np.max(js)) * (1.0 + 1e-6) if np.all(
            np.isfinite(js)) else 1.0]])

    def _feasible(self, nlp: RobustNLP, d: _Design, y0: np.ndarray, worst: bool
                  ) -> tuple[np.ndarray, float]:
        """``y0`` scaled down (all gains by one factor) into the model's feasible set on
        the design set, then bisected back to its edge."""
        def viol(a: float) -> float:
            y = np.maximum(y0 * a, self.lo)
            return nlp.violation(self._with_t(nlp, d, y, worst), d.p)

        a = _largest_factor(lambda a: viol(a) == 0.0)
        if a is None or a == 1.0:
            return y0, 1.0
        return np.maximum(y0 * a, self.lo), a

    def _polish(self, design: Sequence[tuple[Plant, str]], pid: PID) -> PID:
        """The exact-delay polish over the design set; the start if it does not help
        (judged on the design set's exact objective and constraints)."""
        spec = self.spec
        if not spec.polish:
            return pid
        plants = [q for q, _ in design]
        roles = [r for _, r in design]
        nominal_i = roles.index("nominal")
        order = [nominal_i] + [i for i in range(len(plants)) if i != nominal_i]
        weights = _weights([roles[i] for i in order], spec.robust)
        sc = self.sc
        fac = np.array([1.0] + ([sc.Ts] if spec.structure.has_i else [])
                       + ([1.0 / sc.Ts] if spec.structure.has_d else []))
        k = abs(self.plant.k)
        res = polish(plants[order[0]], pid, spec, self.scale,
                     lower=self.lo / (k * fac), upper=self.hi / (k * fac),
                     td_max=derivative_time_max(self.plant), relative_tol=RELATIVE_TOL,
                     others=[plants[i] for i in order[1:]], weights=weights,
                     worst=spec.robust == "worst")
        if res is None:
            return pid
        before, after = (self._design_score(design, q) for q in (pid, res.pid))
        return res.pid if after < before else pid

    def _rescue(self, design: Sequence[tuple[Plant, str]], candidates: Sequence[PID | None],
                fallback: PID) -> PID:
        """The best of ``candidates`` scaled (all gains by one factor, bisected towards
        1) into the set of gains that verify on every design plant, polished from there;
        ``fallback`` if none can be scaled in."""
        found: list[tuple[tuple[int, float], PID]] = []
        for pid in candidates:
            if pid is None:
                continue
            scaled = self._scale_in(design, pid)
            if scaled is not None:
                found.append((self._design_score(design, scaled), scaled))
        if not found:
            self.notes.append("robust: no answer could be scaled into the design set's "
                              "feasible gains")
            return fallback
        start = min(found, key=lambda f: f[0])[1]
        polished = self._polish(design, start)
        self.notes.append("robust: the round's answer failed on a design plant; scaled down "
                          "into the design set's feasible gains and polished there")
        return polished

    def _scale_in(self, design: Sequence[tuple[Plant, str]], pid: PID) -> PID | None:
        """``pid`` times the largest factor a (0.75^j, then bisected) with which every
        design plant verifies; None below a = 0.05."""
        spec = self.spec

        def at(a: float) -> PID:
            return spec.pid_from(a * pid.kp, a * pid.ki, a * pid.kd)

        def ok(a: float) -> bool:
            return self._design_score(design, at(a))[0] == 0

        a = _largest_factor(ok)
        if a is None:
            return None
        return pid if a == 1.0 else at(a)

    def _design_score(self, design: Sequence[tuple[Plant, str]], pid: PID
                      ) -> tuple[int, float]:
        """(failing design plants, robust objective over the design set) on the exact
        delay: the order in which two answers of a round compare."""
        spec = self.spec
        try:
            vers = [verify(q, pid, spec) for q, _ in design]
        except ParameterError:
            return (len(design) + 1, math.inf)
        fails = sum(not v.feasible for v in vers)
        js = np.array([v.objective for v in vers])
        w = np.array(_weights([r for _, r in design], spec.robust))
        obj = float(np.max(js)) if spec.robust == "worst" else float(w @ js)
        return (fails, obj if math.isfinite(obj) else math.inf)

    def _cuts(self, rv: RobustVerification, design: Sequence[tuple[Plant, str]]
              ) -> list[tuple[Plant, str]]:
        """The plants to add: the worst check of each violated quantity not yet in the
        design set, and for ``worst`` the largest objective if above the design set's."""
        in_design = [q for q, _ in design]
        cuts: list[tuple[float, Plant, str]] = []
        for quantity, (value, check) in rv.worst.items():
            if quantity == "objective" or value <= 0.0:
                continue
            cuts += self._cut_of(check, quantity, value, in_design)
        if self.spec.robust == "worst":
            value, check = rv.worst["objective"]
            design_max = max((c.verification.objective for c in rv.checks
                              if any(_same(c.plant, q) for q in in_design)), default=-math.inf)
            if value > design_max * (1.0 + WORST_GAP):
                cuts += self._cut_of(check, "objective", value, in_design)
        cuts.sort(key=lambda c: -c[0])
        out: list[tuple[Plant, str]] = []
        for _, q, why in cuts:
            if not any(_same(q, o) for o, _ in out):
                out.append((q, why))
        return out[:CUTS_PER_ROUND]

    @staticmethod
    def _cut_of(check: PlantCheck, quantity: str, value: float, in_design: Sequence[Plant]
                ) -> list[tuple[float, Plant, str]]:
        if any(_same(check.plant, q) for q in in_design):
            return []
        return [(value, check.plant, quantity)]

    def _result(self, pid: PID, rv: RobustVerification, nominal: TuneResult,
                nom_on_set: RobustVerification, design: Sequence[tuple[Plant, str]],
                rounds: Sequence[RobustRound]) -> TuneResult:
        spec, plant = self.spec, self.plant
        notes = list(self.notes)
        nom_check = next(c for c in rv.checks if c.how == "nominal")
        price = nom_check.verification.objective / nominal.objective_exact \
            if nominal.objective_exact > 0 else math.nan
        baselines = self._baselines(nominal)
        if not rv.verified:
            binding = rv.binding()
            where = "" if binding is None else (
                f"; binding plant {binding.plant.label()} ({binding.how})")
            # the binding plant's own violations first, then the others (at most 3)
            first = list(binding.verification.violations) if binding is not None else []
            listed = first + [v for v in rv.violations if not any(v.startswith(f) for f in first)]
            notes.append("UNVERIFIED (robust): the best answer found fails on the set"
                         f"{where}: " + "; ".join(listed[:3]))
        robust = RobustResult(
            plants=self.pset, verification=rv, design=tuple(design), rounds=tuple(rounds),
            horizon=spec.horizon_for(plant), nominal=nominal, nominal_on_set=nom_on_set,
            price=float(price), baselines=baselines)
        ver = nom_check.verification
        # the warnings of the answer on the nominal plant (optune.tuning.advice)
        notes.extend(result_warnings(plant, spec, pid, ver))
        j_model = rounds[-1].objective if rounds else math.nan
        ipopt_ok = any(o.success for o in self.outcomes)
        return TuneResult(
            plant=plant, spec=spec, pid=pid, verified=rv.verified,
            success=rv.verified and ipopt_ok,
            status=(rounds[-1].status if rounds else "not solved"),
            objective_model=j_model, objective_exact=rv.objective, verification=ver,
            metrics_pade=nominal.metrics_pade, pade_order=nominal.pade_order,
            warm_start="nominal optimum", iterations=sum(r.iterations for r in rounds),
            wall_time_s=time.perf_counter() - self.t0, starts=tuple(self.outcomes),
            baselines=nominal.baselines, polished=spec.polish, notes=tuple(notes),
            robust=robust)

    def _screened(self, pid: PID) -> tuple[RobustVerification, bool]:
        """``pid`` on the set as the rules are checked (:func:`screen_set`)."""
        return screen_set(self.pset, pid, self.spec)

    def _baselines(self, nominal: TuneResult) -> tuple[RobustBaseline, ...]:
        """Every rule on the set (:meth:`_screened`)."""
        out = []
        for row in nominal.baselines:
            try:
                rv, full = self._screened(row.pid)
            except ParameterError:
                continue
            out.append(RobustBaseline(row.name, row.pid, rv, full))
        return tuple(out)


def _largest_factor(ok: Callable[[float], bool]) -> float | None:
    """The largest factor a with ``ok(a)``: 1 if ``ok(1)``, else the first of 0.75^j
    down to 0.05, bisected :data:`START_BISECTIONS` times towards the last failing one;
    None if none of them is ok."""
    if ok(1.0):
        return 1.0
    a = 1.0
    while a > 0.05:
        a *= 0.75
        if ok(a):
            break
    else:
        return None
    lo_a, hi_a = a, a / 0.75
    for _ in range(START_BISECTIONS):
        mid = 0.5 * (lo_a + hi_a)
        if ok(mid):
            lo_a = mid
        else:
            hi_a = mid
    return lo_a


def _excess(rv: RobustVerification) -> float:
    return max((v for q, (v, _) in rv.worst.items() if q != "objective"), default=-math.inf)


def _same(a: Plant, b: Plant) -> bool:
    return a.same_as(b)   # every field to 1e-9 relative


def tune_robust(plant: Plant, spec: TuneSpec, *, cache: SolverCache,
                progress: Callable[[str], None] | None,
                tune_nominal: Callable[..., TuneResult]) -> TuneResult:
    """Robust tuning of ``spec`` (``spec.is_robust``) around ``plant`` (see the module
    docstring); ``tune_nominal`` is :func:`optune.tuning.tune` for the nominal optimum.

    Raises
    ------
    InfeasibleSpecError
        If a base plant provably cannot meet the specification (the nominal tuner's
        pre-check on every vertex, extra and nominal plant).
    ParameterError
        An uncertainty interval that does not fit the plant.
    """
    for q, role in PlantSet.of(plant, spec).base_plants():
        try:
            precheck(q, spec.nominal())
        except InfeasibleSpecError as exc:
            raise InfeasibleSpecError(
                f"{exc} (on the {role} plant {q.label('g')})",
                constraint=exc.constraint) from None
    return _RobustTuner(plant, spec, cache, progress, tune_nominal).run()
