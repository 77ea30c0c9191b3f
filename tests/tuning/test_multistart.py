"""Tests of the hill-valley test (optune.tuning.multistart) and of its use in tune().

The decision to skip a start is made without solving from it; the paper-case test
below solves from every skipped start anyway and checks that each run ends where the
run it was said to share a basin with ended.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from optune.io.config import Constraints
from optune.model.plants import FOPTD
from optune.tuning import TuneResult, nlp, scaling, solver, starts
from optune.tuning import pipeline as opt
from optune.tuning.multistart import basin_of, same_basin
from optune.tuning.pipeline import TuneSpec, tune


def double_well(x: np.ndarray) -> float:
    """(x0^2 - 1)^2 + x1^2: minima at (+-1, 0), a hill of height 1 at x0 = 0."""
    return float((x[0] ** 2 - 1.0) ** 2 + x[1] ** 2)


def test_segment_across_the_hill_is_two_basins() -> None:
    a, b = np.array([-1.2, 0.3]), np.array([1.0, 0.0])
    assert not same_basin(double_well, a, double_well(a), b, double_well(b))


def test_segment_inside_one_well_is_one_basin() -> None:
    a, b = np.array([0.4, 0.5]), np.array([1.0, 0.0])
    assert same_basin(double_well, a, double_well(a), b, double_well(b))


def test_an_interior_hill_between_the_test_points_can_be_missed() -> None:
    """The documented limit: the merit is sampled at a few points only."""
    def narrow(x: np.ndarray) -> float:
        return float(abs(x[0] - 1.0) + (5.0 if abs(x[0] - 0.55) < 0.01 else 0.0))

    a, b = np.array([0.0, 0.0]), np.array([1.0, 0.0])
    assert same_basin(narrow, a, narrow(a), b, narrow(b), n_points=7)
    assert not same_basin(narrow, a, narrow(a), b, narrow(b), n_points=19)


def test_infeasible_end_says_nothing() -> None:
    a, b = np.array([0.4, 0.0]), np.array([1.0, 0.0])
    assert not same_basin(double_well, a, math.inf, b, 0.0)
    assert not same_basin(double_well, a, 0.1, b, math.nan)


def test_basin_of_names_the_first_shared_optimum() -> None:
    optima = [("left", np.array([-1.0, 0.0]), 0.0), ("right", np.array([1.0, 0.0]), 0.0)]
    x = np.array([0.5, 0.2])
    assert basin_of(double_well, x, double_well(x), optima) == "right"
    x = np.array([-0.3, 0.0])
    assert basin_of(double_well, x, double_well(x), optima) == "left"
    assert basin_of(double_well, x, double_well(x), optima[1:]) is None


PAPER = FOPTD(1.0, 1.0, 0.3)
PAPER_SPEC = TuneSpec(tf=0.01, horizon=10.0, criterion="itae",
                      constraints=Constraints(max_overshoot_pct=0.0))


@pytest.fixture(scope="module")
def paper_result() -> TuneResult:
    return tune(PAPER, PAPER_SPEC)


def test_paper_case_skips_starts_and_reports_them(paper_result) -> None:
    res = paper_result
    assert res.verified
    assert len(res.skipped) >= 1
    run = {s.name for s in res.starts}
    assert all(s.basin_of in run for s in res.skipped)
    assert any("hill-valley" in n for n in res.notes)


def test_skipped_starts_really_share_the_basin(paper_result) -> None:
    """IPOPT from every skipped start (the same model, scaling and options as tune's
    multi-start) ends at the gains of the run it was said to share a basin with."""
    res = paper_result
    sc = scaling.Scaling.of(PAPER)
    lo, hi = scaling.normalised_bounds(PAPER, PAPER_SPEC, sc)
    n_steps = max(PAPER_SPEC.n_steps // opt.SCREEN_STEP_DIVISOR, 100)
    key = solver.nlp_key(PAPER_SPEC, res.starts[0].pade_order, n_steps, tol=opt.SCREEN_TOL,
                      max_iter=opt.SCREEN_MAX_ITER)
    built = solver.DEFAULT_CACHE.get(key)
    p = scaling.param_vector(PAPER, PAPER_SPEC, sc, n_steps=n_steps)
    rule = starts.rule_starts(PAPER, PAPER_SPEC, sc, lo, hi)
    vals = [float(built.cons(x0, p)[1]) for _, _, x0 in rule]
    p[nlp.P["scale"]] = min(v for v in vals if math.isfinite(v) and v > 0)
    ends = {o.name: sc.to_x(PAPER, o.pid, PAPER_SPEC.structure) for o in res.starts}
    x0s = {name: x0 for name, _, x0 in rule}
    for s in res.skipped:
        xs, _ = starts.feasible_start(built, x0s[s.name], p, lo)
        x, status, ok, _, _ = solver.solve(built, xs, p, lo, hi)
        assert ok, (s.name, status)
        np.testing.assert_allclose(x, ends[s.basin_of], rtol=1e-3, err_msg=s.name)
