"""IPOPT through CasADi: the built solvers (one per NLP graph), a solve, and a solve that
continues with the exact Hessian when the limited-memory one stalls."""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import replace
from typing import Any

import numpy as np

from ..errors import SolverError
from ..spec import TuneSpec
from .nlp import BuiltNLP, NLPKey, build, nlp_constraints

__all__ = ["CONTINUE_STATUSES", "DEFAULT_CACHE", "EXACT_MAX_ITER", "SolverCache", "nlp_key",
           "solve", "solve_start"]


class SolverCache:
    """Built NLPs keyed by :class:`optune.tuning.nlp.NLPKey` (build once, solve many times).

    A built NLP holds its CasADi graphs and IPOPT's workspace, tens of MB for a
    6th-order Padé loop of 300 steps, and a long-lived process (a notebook, a test run)
    that tunes many different problems would keep them all. :meth:`trim` drops all but
    the most recently used, :meth:`clear` drops everything; a dropped NLP is built
    again on its next use, to the same graph (the results do not depend on it).
    """

    def __init__(self) -> None:
        self._built: OrderedDict[NLPKey, BuiltNLP] = OrderedDict()
        self._other: OrderedDict[Hashable, Any] = OrderedDict()

    def other(self, key: Hashable, make: Callable[[], Any]) -> Any:
        """Another built object (a robust NLP over a design set) under ``key``, made by
        ``make()`` on first use."""
        if key not in self._other:
            self._other[key] = make()
        self._other.move_to_end(key)
        return self._other[key]

    def get(self, key: NLPKey) -> BuiltNLP:
        """The built NLP of ``key``, built on first use (:class:`SolverError` if CasADi
        cannot create its solver)."""
        if key not in self._built:
            self._built[key] = build(key)
        self._built.move_to_end(key)
        return self._built[key]

    def trim(self, keep: int) -> int:
        """Drop all but the ``keep`` most recently used NLPs (and other objects); the
        number dropped."""
        if keep < 0:
            raise ValueError(f"keep: a count >= 0, got {keep!r}")
        dropped = 0
        for held in (self._built, self._other):
            while len(held) > keep:
                held.popitem(last=False)
                dropped += 1
        return dropped

    def clear(self) -> int:
        """Drop every built NLP and other object; the number dropped."""
        return self.trim(0)

    def __len__(self) -> int:
        return len(self._built)


DEFAULT_CACHE = SolverCache()


def nlp_key(spec: TuneSpec, order: int, n_steps: int | None = None, tol: float = 1e-6,
            max_iter: int = 300, warm: bool = False, graded: bool = False,
            plant_form: tuple[Any, ...] = ()) -> NLPKey:
    """The NLP graph key of ``spec`` at Padé ``order`` (``graded``: growing coarse steps,
    :func:`optune.tuning.scaling.graded_grid`; ``plant_form``: the plant's
    :attr:`optune.tuning.scaling.Scaling.form`, () for an FOPTD)."""
    scen = tuple(s for s in ("setpoint", "disturbance")
                 if (s == "setpoint" and spec.simulates_setpoint) or s in spec.scenarios)
    return NLPKey(structure=spec.structure, order=order, criterion=spec.criterion,
                  scenarios=scen, objective_scenarios=spec.scenarios,
                  filter_mode="n" if spec.filter_n is not None and spec.tf is None else "tf",
                  constraints=nlp_constraints(spec.constraints), signed_error=spec.signed_error,
                  n_steps=n_steps or spec.n_steps, tol=tol, max_iter=max_iter, warm=warm,
                  graded=graded, plant_form=plant_form)


def solve(built: BuiltNLP, x0: np.ndarray, p: np.ndarray, lo: np.ndarray, hi: np.ndarray
           ) -> tuple[np.ndarray, str, bool, int, float]:
    """One IPOPT run from ``x0``: x, IPOPT's status, its success flag, the iterations and
    the wall time.

    Every IPOPT status is returned as it is (an infeasible or stalled run is the tuner's
    to judge and report).

    Raises
    ------
    SolverError
        If CasADi raises during the solve, or IPOPT ends on a non-finite x (nothing the
        tuner could verify or start from); ``status`` is IPOPT's, or "casadi_error".
    """
    t0 = time.perf_counter()
    try:
        sol = built.solver(x0=x0, p=p, lbx=lo, ubx=hi, lbg=built.g_lb, ubg=built.g_ub)
    except RuntimeError as exc:
        raise SolverError(f"IPOPT: the solve failed in CasADi: {exc}",
                          status="casadi_error") from exc
    st = built.solver.stats()
    status = str(st.get("return_status", "unknown"))
    x = np.array(sol["x"], dtype=float).ravel()
    if not np.all(np.isfinite(x)):
        raise SolverError(f"IPOPT ended on non-finite gains (status {status})", status=status)
    # IPOPT relaxes the bounds by its bound_relax_factor (1e-8): a gain bounded below by 0
    # can end at -1e-9; the bounds are the gains' domain, so back onto them
    x = np.clip(x, lo, hi)
    return (x, status, bool(st.get("success", False)), int(st.get("iter_count", -1)),
            time.perf_counter() - t0)


#: IPOPT statuses after which the run continues with the exact Hessian
CONTINUE_STATUSES = ("Maximum_Iterations_Exceeded",)


#: iteration cap of that continuation
EXACT_MAX_ITER = 100


def solve_start(built: BuiltNLP, cache: SolverCache, x0: np.ndarray, p: np.ndarray,
                 lo: np.ndarray, hi: np.ndarray
                 ) -> tuple[np.ndarray, str, bool, int, float, str | None]:
    """IPOPT from ``x0``; if the limited-memory Hessian stalls (iteration limit), continue
    from where it stopped with the exact Hessian.

    Returns x, the last run's IPOPT status, its success flag, the iterations and wall
    time of both runs, and the first run's status if it was continued (else None).

    On long, curved constraint boundaries (an M_s limit on a lag-dominant plant) the
    L-BFGS approximation ignores the constraints' curvature and crawls (steps of 1e-1
    for objective changes of 1e-6); Newton steps with the exact Hessian of the
    Lagrangian finish there in a few more iterations (7 or 8 measured at theta/tau =
    0.06). Elsewhere L-BFGS is the faster of the two, so it stays the first choice.
    The start's status is the continuation's; :func:`tune` names the stalled starts
    in a note. A continuation that fails (:class:`SolverError`) leaves the first run's
    result.

    Raises
    ------
    SolverError
        From the first run (:func:`solve`).
    """
    x, status, ok, iters, wt = solve(built, x0, p, lo, hi)
    if status in CONTINUE_STATUSES and built.key.hessian != "exact":
        exact = cache.get(replace(built.key, hessian="exact", max_iter=EXACT_MAX_ITER,
                                  warm=True))
        try:
            x2, status2, ok2, iters2, wt2 = solve(exact, x, p, lo, hi)
        except SolverError:
            return x, status, ok, iters, wt, None
        return x2, status2, ok2, iters + iters2, wt + wt2, status
    return x, status, ok, iters, wt, None
