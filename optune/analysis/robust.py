"""The verdict on a set of plants: a controller checked on every plant of an uncertainty
box, the extra plants and the nominal one, on the exact delay.

A box's interior is not covered by its vertices: overshoot, M_s and the criteria are not
monotone in the plant's fields (k, tau, theta of an FOPTD; the lags, the period and
damping, the coefficients of the other classes). :func:`verify_set` therefore checks a
regular grid of the box (at least 5 points per uncertain parameter), the vertices, the
centre, the extra plants and any design plants, and then maximises each violated or
nearly active quantity locally (bounded Nelder-Mead in the box's unit coordinates, from
the worst grid points).
Every plant it checked is in the result, with how it was found. It never imports CasADi
or the tuner.

Quantities: ``stable`` (1 if unstable on the exact delay, Nyquist, else -1) and each
constraint of the spec, as its :func:`~optune.analysis.verification.excess` over its limit
(> 0 is a violation; ``max_sensitivity``: M_s/(limit (1 + tol)) - 1, ...), in the order of
:data:`~optune.spec.CONSTRAINTS` (:data:`QUANTITIES`).

The robust objective (``spec.robust``): ``nominal`` - the nominal plant's; ``mean`` - the
average over :meth:`PlantSet.objective_plants` (the box's centre and vertices, the extra
plants, the nominal plant: a fixed set, the same one the tuner minimises); ``worst`` - the
largest over every plant checked, the objective being maximised by the local search too.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import minimize

from ..errors import ParameterError
from ..model.controller import PID
from ..model.plants import Plant, PlantBox
from ..spec import CONSTRAINT_KEYS, TuneSpec
from .verification import LoopFigures, Verification, excess, measure, verify

__all__ = ["NEAR", "SEARCH_STARTS", "SEARCH_EVALUATIONS", "Checker", "PlantCheck", "PlantSet",
           "QUANTITIES", "RobustVerification", "excesses", "screen_set", "verify_set"]

#: The constraint quantities, in the order reports list them.
QUANTITIES: tuple[str, ...] = ("stable", *CONSTRAINT_KEYS)
#: A quantity within this normalised margin of its limit on the grid is searched locally.
NEAR = 0.05
#: Local searches per quantity (from its worst grid points) and evaluations per search.
SEARCH_STARTS = 2
SEARCH_EVALUATIONS = 40
#: Plants closer than this (relative, every parameter) count as the same plant.
SAME_PLANT = 1e-9


def _same(a: Plant, b: Plant) -> bool:
    return a.same_as(b, SAME_PLANT)   # every field to SAME_PLANT relative


def _unique(plants: Sequence[tuple[Plant, str]]) -> tuple[tuple[Plant, str], ...]:
    out: list[tuple[Plant, str]] = []
    for p, how in plants:
        if not any(_same(p, q) for q, _ in out):
            out.append((p, how))
    return tuple(out)


@dataclass(frozen=True)
class PlantSet:
    """The plants a robust specification is about.

    Parameters
    ----------
    nominal : Plant
        The model (the objective's plant for ``robust: nominal``): any plant class.
    box : PlantBox or None
        The uncertainty box (None: no uncertain parameter).
    extras : tuple of Plant
        Extra plants (operating points), of the nominal's class.
    grid : int
        Points per uncertain parameter of the search grid.
    """

    nominal: Plant
    box: PlantBox | None
    extras: tuple[Plant, ...]
    grid: int

    @classmethod
    def of(cls, plant: Plant, spec: TuneSpec) -> PlantSet:
        """The set of ``spec`` around ``plant``.

        Raises
        ------
        ParameterError
            An uncertainty interval that does not fit the plant.
        """
        grid = spec.uncertainty.grid if spec.uncertainty is not None else 0
        return cls(nominal=plant, box=spec.plant_box(plant), extras=tuple(spec.plants),
                   grid=grid)

    def base_plants(self) -> tuple[tuple[Plant, str], ...]:
        """(plant, role): the nominal plant, the extra plants, the box's vertices and
        centre - the tuner's first design set."""
        out = [(self.nominal, "nominal")] + [(p, "extra") for p in self.extras]
        if self.box is not None:
            out += [(p, "vertex") for p in self.box.vertices()]
            out.append((self.box.centre(), "centre"))
        return _unique(out)

    def objective_plants(self) -> tuple[Plant, ...]:
        """The plants the ``mean`` objective averages: the base plants."""
        return tuple(p for p, _ in self.base_plants())

    def grid_plants(self) -> tuple[Plant, ...]:
        """The box's search grid (empty without a box)."""
        return () if self.box is None else self.box.grid(self.grid)

    def horizon(self, spec: TuneSpec) -> float:
        """One horizon for every plant: the spec's, or the longest automatic one of the
        base plants (so that the objectives of different plants are comparable)."""
        return max(spec.horizon_for(p) for p, _ in self.base_plants())

    def as_dict(self) -> dict[str, object]:
        """The box (every field's [lo, hi] and the uncertain ones) and the extra plants
        in the YAML names (:meth:`~optune.model.plants.Plant.to_config`)."""
        box = None if self.box is None else self.box.as_dict()
        return {"nominal": self.nominal.to_config(), "box": box,
                "plants": [p.to_config() for p in self.extras], "grid": self.grid}


def excesses(plant: Plant, pid: PID, spec: TuneSpec, ver: Verification) -> dict[str, float]:
    """Each constrained quantity's normalised excess over its limit (> 0: violated)."""
    out = {"stable": -1.0 if ver.stable else 1.0}
    figures = LoopFigures.of(plant, pid, spec, ver)
    for con, limit in spec.constraints.given():
        value = ver.measured.get(con.key)
        if value is None:
            value = measure(con.key, figures)
        if value is not None:
            out[con.key] = excess(con.key, value, limit)
    return out


@dataclass(frozen=True)
class PlantCheck:
    """One plant checked on the exact delay.

    Attributes
    ----------
    plant : Plant
    how : str
        How it was chosen: ``nominal``, ``extra``, ``vertex``, ``centre``, ``design`` (a
        plant the tuner added), ``grid`` or ``search`` (a local maximisation).
    verification : Verification
    excess : dict
        :func:`excesses` of the plant.
    """

    plant: Plant
    how: str
    verification: Verification
    excess: dict[str, float]

    @property
    def feasible(self) -> bool:
        return self.verification.feasible


@dataclass(frozen=True)
class RobustVerification:
    """A controller checked on a set of plants on the exact delay.

    Attributes
    ----------
    verified : bool
        Every plant checked meets every constraint within the verification tolerances.
    objective : float
        The robust objective of ``spec.robust`` (see the module docstring).
    nominal_objective, mean_objective, worst_objective : float
        The nominal plant's objective, the mean over the objective plants, the largest
        over every plant checked.
    checks : tuple of PlantCheck
        Every plant checked (grid, searches, base and design plants).
    worst : dict
        Quantity (and ``objective``) -> (value, the check where it is largest): for a
        constraint its excess, for the objective its value.
    violations : tuple of str
        What failed, each with its plant.
    grid_size, searches, search_evaluations : int
        Grid plants, local searches run and their plant evaluations.
    """

    verified: bool
    objective: float
    nominal_objective: float
    mean_objective: float
    worst_objective: float
    checks: tuple[PlantCheck, ...]
    worst: dict[str, tuple[float, PlantCheck]]
    violations: tuple[str, ...]
    grid_size: int
    searches: int
    search_evaluations: int

    def binding(self) -> PlantCheck | None:
        """The check of the largest constraint excess (None without constraints)."""
        cons = [(v, c) for q, (v, c) in self.worst.items() if q != "objective"]
        return max(cons, key=lambda vc: vc[0])[1] if cons else None


#: How one plant is verified: (plant, pid, spec) -> Verification. The default is
#: :func:`~optune.analysis.verification.verify` (the exact delay); the controller as
#: deployed passes the exact hybrid loop's (:func:`optune.tuning.deployed.verify_deployed`).
Checker = Callable[[Plant, PID, TuneSpec], Verification]


def _check(plant: Plant, how: str, pid: PID, spec: TuneSpec,
           checker: Checker | None = None) -> PlantCheck:
    try:
        ver = (verify if checker is None else checker)(plant, pid, spec)
    except ParameterError as exc:     # e.g. a neutral ideal-derivative loop
        raise ParameterError(f"{exc} (plant {plant.label('g')})") from None
    return PlantCheck(plant, how, ver, excesses(plant, pid, spec, ver))


def verify_set(pset: PlantSet, pid: PID, spec: TuneSpec, *,
               design: Sequence[Plant] = (), grid: bool = True, search: bool | str = True,
               progress: Callable[[str], None] | None = None,
               checker: Checker | None = None) -> RobustVerification:
    """Check ``pid`` on every plant of ``pset`` (and ``design``) on the exact delay.

    Parameters
    ----------
    pset : PlantSet
    pid : PID
    spec : TuneSpec
        The constraints and the objective (its horizon is used for every plant: give the
        set's, :meth:`PlantSet.horizon`).
    design : sequence of Plant
        Plants checked besides the set's base plants and grid (e.g. the tuner's cuts).
    grid : bool
        Check the box's grid; without it only the base plants (and ``design``) are
        checked, each with its role, and the result is never ``verified`` when a box is
        present (``grid_size`` 0).
    search : bool or "clean"
        Run the local maximisations from the worst grid points (of each quantity within
        :data:`NEAR` of its limit, and of the objective for ``robust: worst``); "clean":
        only if no plant of the grid fails (a failing grid already gives the tuner its
        cuts). Without them the result may only be used as an intermediate check: it is
        never ``verified`` when a box is present.
    checker : callable, optional
        How each plant is verified (:data:`Checker`; default the exact delay's
        :func:`~optune.analysis.verification.verify`).

    Returns
    -------
    RobustVerification
    """
    grid_plants = pset.grid_plants() if grid else ()
    plants = list(pset.base_plants()) + [(p, "design") for p in design] + \
        [(p, "grid") for p in grid_plants]
    checks = [_check(p, how, pid, spec, checker) for p, how in _unique(plants)]
    n_searches = n_evals = 0
    box = pset.box
    if not grid:
        search = False
    if search == "clean":
        search = all(c.feasible for c in checks)
    if search and box is not None:
        targets = [q for q in QUANTITIES if any(q in c.excess for c in checks)]
        targets = [q for q in targets
                   if max(c.excess[q] for c in checks if q in c.excess) > -NEAR]
        if spec.robust == "worst":
            targets.append("objective")
        for q in targets:
            def value(c: PlantCheck, q: str = q) -> float:
                return c.verification.objective if q == "objective" else c.excess.get(q, -1e9)

            ranked = sorted((c for c in checks if c.how == "grid" or c.how == "vertex"),
                            key=value, reverse=True)[:SEARCH_STARTS]
            for start in ranked:
                found, evals = _maximise(box, start.plant, pid, spec, value, checker)
                n_searches += 1
                n_evals += evals
                checks += found
    checks_t = tuple(checks)
    worst: dict[str, tuple[float, PlantCheck]] = {}
    for q in QUANTITIES:
        rows = [(c.excess[q], c) for c in checks_t if q in c.excess]
        if rows:
            worst[q] = max(rows, key=lambda vc: vc[0])
    worst["objective"] = max(((c.verification.objective, c) for c in checks_t),
                             key=lambda vc: vc[0])
    nominal = next(c for c in checks_t if c.how == "nominal")
    mean = float(np.mean([next(c for c in checks_t if _same(c.plant, p)).verification.objective
                          for p in pset.objective_plants()]))
    objective = {"nominal": nominal.verification.objective, "mean": mean,
                 "worst": worst["objective"][0]}[spec.robust]
    violations = tuple(f"{v} (plant {c.plant.label()}, {c.how})"
                       for c in checks_t for v in c.verification.violations)
    verified = not violations and ((grid and bool(search)) or box is None)
    if progress is not None:
        progress(f"checked {len(checks_t)} plants on the exact delay "
                 f"({n_searches} local searches)")
    return RobustVerification(
        verified=verified, objective=float(objective),
        nominal_objective=float(nominal.verification.objective), mean_objective=mean,
        worst_objective=float(worst["objective"][0]), checks=checks_t, worst=worst,
        violations=violations, grid_size=len(grid_plants), searches=n_searches,
        search_evaluations=n_evals)


def screen_set(pset: PlantSet, pid: PID, spec: TuneSpec, checker: Checker | None = None
               ) -> tuple[RobustVerification, bool]:
    """``pid`` on the base plants of ``pset``; where it passes there, on the whole set.

    The way robust tuning checks the rules and the nominal optimum: a controller that
    fails a base plant (nominal, extra plants, the box's vertices and centre) is known not
    to be robustly feasible without the grid.

    Parameters
    ----------
    pset : PlantSet
    pid : PID
    spec : TuneSpec
        The constraints and the objective; every plant is simulated over the set's
        horizon (:meth:`PlantSet.horizon`).

    Returns
    -------
    (RobustVerification, bool)
        The checks, and True if the whole set was checked (grid and local searches, or a
        set without a box): only then can the controller be robustly feasible.
    """
    spec = replace(spec, horizon=pset.horizon(spec))
    rv = verify_set(pset, pid, spec, grid=False, search=False, checker=checker)
    if rv.violations or pset.box is None:
        return rv, pset.box is None
    return verify_set(pset, pid, spec, search=True, checker=checker), True


def _maximise(box: PlantBox, start: Plant, pid: PID, spec: TuneSpec,
              value: Callable[[PlantCheck], float], checker: Checker | None = None
              ) -> tuple[list[PlantCheck], int]:
    """Bounded Nelder-Mead on -value over the box's unit cube, from ``start``: the best
    plant found and every failing plant met, as ``search`` checks, and the evaluations."""
    seen: list[PlantCheck] = []

    def f(u: np.ndarray) -> float:
        c = _check(box.at(u.tolist()), "search", pid, spec, checker)
        seen.append(c)
        v = value(c)
        return -v if math.isfinite(v) else -1e12

    u0 = np.array(box.unit(start), dtype=float)
    n = u0.size
    # a simplex of a tenth of the box around the start, kept inside it
    simplex = [u0] + [np.clip(u0 + 0.1 * np.where(np.arange(n) == i, np.where(
        u0[i] > 0.5, -1.0, 1.0), 0.0), 0.0, 1.0) for i in range(n)]
    minimize(f, u0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * n,
             options={"maxfev": SEARCH_EVALUATIONS, "initial_simplex": np.array(simplex),
                      "xatol": 1e-4, "fatol": 1e-9})
    if not seen:
        return [], 0
    best = max(seen, key=value)
    # the best plant of the search, and every plant it met that fails a constraint
    return [best] + [c for c in seen if not c.feasible and c is not best], len(seen)
