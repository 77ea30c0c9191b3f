"""Tests of optune.analysis.robust: the set of plants and the verdict on it.

Oracles: the method-of-steps simulator of ``tests/oracles.py`` (independent of
optune's simulator) for the real plants; a synthetic verifier (monkeypatched) whose
worst plant is known in closed form for the search logic; the definitions of the
nominal, mean and worst objectives recomputed here.
"""

from __future__ import annotations

import itertools
import math
from types import SimpleNamespace

import numpy as np
import pytest
from oracles import mos_overshoot

import optune.analysis.robust as robust
from optune.analysis.robust import NEAR, PlantSet, excesses, screen_set, verify_set
from optune.analysis.verification import OVERSHOOT_TOL_PCT, verify
from optune.errors import ParameterError
from optune.model.controller import PID
from optune.model.plants import FOPTD, PlantBox
from optune.spec import Constraints, TuneSpec, Uncertainty

PAPER = FOPTD(1.0, 1.0, 0.3)
#: The paper's ITAE optimum under 0 % overshoot (the input of these tests, from
#: tests/golden/paper_result.json); its overshoot on the +-10 % box is the brief's 26 %.
OPTIMUM = PID(kp=2.598189089444988, ki=2.3082646235055857, kd=0.28701615042349626, tf=0.01)
BOX10 = Uncertainty(gain=0.1, time_constant=0.1, delay=0.1)


def _spec(**kw) -> TuneSpec:
    base = dict(structure="pid", criterion="itae", scenario="setpoint",
                constraints=Constraints(max_overshoot_pct=0.0), uncertainty=BOX10)
    base.update(kw)
    return TuneSpec(**base)


# --------------------------------------------------------------------------- the set
def test_base_plants_are_nominal_extras_vertices_and_centre() -> None:
    extra = FOPTD(1.3, 1.0, 0.4)
    pset = PlantSet.of(PAPER, _spec(plants=(extra,)))
    roles = [how for _, how in pset.base_plants()]
    # the centre of a relative box is the nominal plant: listed once, as nominal
    assert roles == ["nominal", "extra"] + ["vertex"] * 8
    corners = {(round(p.k, 12), round(p.tau, 12), round(p.theta, 12))
               for p, how in pset.base_plants() if how == "vertex"}
    assert corners == set(itertools.product((0.9, 1.1), (0.9, 1.1), (0.27, 0.33)))
    assert len(pset.grid_plants()) == 5 ** 3


def test_absolute_interval_off_centre_adds_the_centre() -> None:
    spec = _spec(uncertainty=Uncertainty(delay=(0.3, 0.5)))
    pset = PlantSet.of(PAPER, spec)
    assert [how for _, how in pset.base_plants()] == ["nominal", "vertex", "centre"]
    assert pset.base_plants()[-1][0].theta == pytest.approx(0.4)
    # the nominal plant is a vertex here: listed once
    assert [p.theta for p, _ in pset.base_plants()] == pytest.approx([0.3, 0.5, 0.4])


def test_interval_that_leaves_the_plant_class_is_refused() -> None:
    with pytest.raises(ParameterError, match="must not contain 0"):
        PlantSet.of(PAPER, _spec(uncertainty=Uncertainty(gain=(-1.0, 2.0))))


def test_one_horizon_for_every_plant_is_the_longest_automatic_one() -> None:
    spec = _spec(uncertainty=Uncertainty(time_constant=(1.0, 4.0)), horizon=None)
    pset = PlantSet.of(PAPER, spec)
    assert pset.horizon(spec) == max(spec.horizon_for(p) for p, _ in pset.base_plants())
    assert pset.horizon(spec) == spec.horizon_for(FOPTD(1.0, 4.0, 0.3))


# --------------------------------------------------------------------------- real plants
def test_the_paper_optimum_fails_on_the_10_percent_box_as_an_independent_simulator_says(
) -> None:
    spec = _spec()
    rv = verify_set(PlantSet.of(PAPER, spec), OPTIMUM, spec)
    assert not rv.verified
    value, worst = rv.worst["max_overshoot_pct"]
    assert value > 0.2          # the brief's 26 % at k + 10 %, tau - 10 %, theta + 10 %
    ov_worst = worst.verification.metrics.overshoot_pct
    assert ov_worst == pytest.approx(mos_overshoot(worst.plant, OPTIMUM, 10.0), abs=0.05)
    # no plant of an independent random sample of the box overshoots more than reported
    rng = np.random.default_rng(7)
    box = PlantSet.of(PAPER, spec).box
    for u in rng.uniform(size=(6, 3)):
        assert mos_overshoot(box.at(u), OPTIMUM, 10.0) <= ov_worst + 0.05
    # k + 10 %, tau - 10 %, theta + 10 % overshoots by about a quarter
    assert mos_overshoot(FOPTD(1.1, 0.9, 0.33), OPTIMUM, 10.0) == pytest.approx(26.0, abs=1.0)
    # every violation names its plant
    assert all("plant k =" in v for v in rv.violations)


def test_without_a_box_the_extra_plants_are_all_that_is_checked() -> None:
    extra = (FOPTD(1.1, 0.9, 0.33), FOPTD(0.9, 1.0, 0.3))
    spec = _spec(uncertainty=None, plants=extra)
    rv = verify_set(PlantSet.of(PAPER, spec), OPTIMUM, spec)
    assert [c.how for c in rv.checks] == ["nominal", "extra", "extra"]
    assert rv.grid_size == 0 and rv.searches == 0
    feasible = [mos_overshoot(c.plant, OPTIMUM, 10.0) <= OVERSHOOT_TOL_PCT + 0.02
                for c in rv.checks]
    assert [c.feasible for c in rv.checks] == feasible == [True, False, True]
    assert not rv.verified


def test_objectives_follow_their_definitions() -> None:
    extra = (FOPTD(1.05, 1.0, 0.31),)
    pid = PID(1.5, 1.2, 0.1, tf=0.01)     # robustly feasible detuned gains
    for mode in ("nominal", "mean", "worst"):
        spec = _spec(plants=extra, robust=mode)
        pset = PlantSet.of(PAPER, spec)
        rv = verify_set(pset, pid, spec)
        own = [verify(p, pid, spec).objective for p in pset.objective_plants()]
        assert rv.nominal_objective == pytest.approx(own[0], rel=1e-12)
        assert rv.mean_objective == pytest.approx(float(np.mean(own)), rel=1e-12)
        assert rv.worst_objective == max(c.verification.objective for c in rv.checks)
        assert rv.worst_objective >= max(own)
        assert rv.objective == {"nominal": rv.nominal_objective, "mean": rv.mean_objective,
                                "worst": rv.worst_objective}[mode]
        assert rv.verified


def test_excesses_are_normalised_so_that_positive_is_a_violation() -> None:
    spec = _spec(constraints=Constraints(max_overshoot_pct=5.0, max_sensitivity=1.5,
                                         max_control=20.0))
    ver = verify(PAPER, OPTIMUM, spec)
    ex = excesses(PAPER, OPTIMUM, spec, ver)
    assert ex["stable"] == -1.0
    assert ex["max_overshoot_pct"] == pytest.approx(
        (ver.metrics.overshoot_pct - 5.0 - OVERSHOOT_TOL_PCT) / 100.0)
    assert ex["max_sensitivity"] == pytest.approx(ver.frequency.ms / (1.5 * 1.001) - 1.0)
    assert ex["max_control"] > 0 and not ver.feasible      # the kick kp + kd/tf > 20
    assert set(ex) == {"stable", "max_overshoot_pct", "max_sensitivity", "max_control"}


# --------------------------------------------------------------------------- the search
#: The synthetic worst plant: an interior point of the box, between grid points.
PEAK = (0.37, 0.62, 0.13)


def _bump(u: np.ndarray, peak=PEAK, offset: float = -0.03, height: float = 0.08) -> float:
    """A normalised excess: ``offset`` far from ``peak``, ``offset + height`` at it."""
    d2 = float(np.sum((np.asarray(u) - np.asarray(peak)) ** 2))
    return offset + height * math.exp(-d2 / (2 * 0.1 ** 2))


@pytest.fixture
def synthetic(monkeypatch):
    """verify and excesses replaced by a closed-form overshoot excess on the box (set
    ``state.peak``, ``state.offset`` to move it); ``state.calls`` counts the plants."""
    box = PlantBox(PAPER, (0.9, 1.1), (0.9, 1.1), (0.27, 0.33))
    state = SimpleNamespace(box=box, calls=0, peak=PEAK, offset=-0.03)

    def fake_verify(plant, pid, spec):
        state.calls += 1
        e = _bump(box.unit(plant), state.peak, state.offset)
        return SimpleNamespace(feasible=e <= 0, stable=True, objective=1.0 + e,
                               violations=("overshoot",) if e > 0 else ())

    def fake_excesses(plant, pid, spec, ver):
        return {"stable": -1.0, "max_overshoot_pct": ver.objective - 1.0}

    monkeypatch.setattr(robust, "verify", fake_verify)
    monkeypatch.setattr(robust, "excesses", fake_excesses)
    return state


def test_grid_misses_the_synthetic_interior_peak(synthetic) -> None:
    values = [_bump(synthetic.box.unit(p)) for p in synthetic.box.grid(5)]
    assert -NEAR < max(values) < 0       # clean, but near enough to be searched
    assert _bump(PEAK) > 0


def test_local_search_finds_the_interior_violation(synthetic) -> None:
    spec = _spec()
    rv = verify_set(PlantSet.of(PAPER, spec), OPTIMUM, spec)
    assert not rv.verified and rv.searches >= 1
    value, check = rv.worst["max_overshoot_pct"]
    assert check.how == "search" and value > 0
    assert np.linalg.norm(np.array(synthetic.box.unit(check.plant)) - PEAK) < 0.15
    assert any("search" in v for v in rv.violations)
    # every plant evaluated is accounted for: the 125 grid plants (the nominal one and
    # the vertices among them) and the searches' evaluations
    assert synthetic.calls == 125 + rv.search_evaluations
    assert rv.search_evaluations <= robust.SEARCH_STARTS * robust.SEARCH_EVALUATIONS + 4


def test_without_the_search_a_box_is_never_verified(synthetic) -> None:
    spec = _spec()
    rv = verify_set(PlantSet.of(PAPER, spec), OPTIMUM, spec, search=False)
    assert all(c.feasible for c in rv.checks)      # the grid alone sees no violation
    assert rv.searches == 0 and not rv.verified


def test_clean_search_runs_only_on_a_clean_grid(synthetic) -> None:
    spec = _spec()
    rv = verify_set(PlantSet.of(PAPER, spec), OPTIMUM, spec, search="clean")
    assert rv.searches >= 1 and not rv.verified
    synthetic.peak = (0.5, 0.5, 0.5)               # on a grid point (the nominal plant)
    rv = verify_set(PlantSet.of(PAPER, spec), OPTIMUM, spec, search="clean")
    assert rv.searches == 0 and not rv.verified
    assert rv.worst["max_overshoot_pct"][1].how == "nominal"


def test_a_quantity_far_from_its_limit_on_the_grid_is_not_searched(synthetic) -> None:
    synthetic.offset = -3 * NEAR
    spec = _spec()
    rv = verify_set(PlantSet.of(PAPER, spec), OPTIMUM, spec)
    assert rv.searches == 0 and rv.verified


def test_worst_objective_is_searched_even_when_every_constraint_is_far(synthetic) -> None:
    synthetic.offset = -3 * NEAR
    spec = _spec(robust="worst")
    rv = verify_set(PlantSet.of(PAPER, spec), OPTIMUM, spec)
    assert rv.searches == robust.SEARCH_STARTS
    grid_best = max(c.verification.objective for c in rv.checks if c.how != "search")
    assert rv.worst_objective > grid_best          # the search climbs towards PEAK
    assert rv.objective == rv.worst_objective


# ============================================================================ screen_set
SCREEN_EXTRA = FOPTD(k=1.02, tau=1.1, theta=0.3)
SCREEN_SPEC = TuneSpec(structure="pi", criterion="iae", horizon=10.0,
                       constraints=Constraints(max_overshoot_pct=0.0),
                       uncertainty=Uncertainty(gain=0.1, delay=0.1), plants=(SCREEN_EXTRA,),
                       robust="mean")
SCREEN_SET = PlantSet.of(FOPTD(1.0, 1.0, 0.3), SCREEN_SPEC)
#: overshoots on the high-gain plants of the box; the gentle one meets the whole set
AGGRESSIVE = PID(kp=0.9, ki=0.9)
GENTLE = PID(kp=0.4, ki=0.4)


def test_a_controller_failing_a_base_plant_is_checked_there_only() -> None:
    rv, full = screen_set(SCREEN_SET, AGGRESSIVE, SCREEN_SPEC)
    assert not full and not rv.verified and rv.violations
    assert rv.grid_size == 0 and rv.searches == 0
    # every base plant checked, each with its role (not "design")
    roles = {c.how for c in rv.checks}
    assert roles == {"nominal", "extra", "vertex"}, roles
    assert len(rv.checks) == len(SCREEN_SET.base_plants())
    assert all(v.endswith(("vertex)", "extra)", "nominal)")) for v in rv.violations)


def test_the_mean_objective_of_a_base_check_is_over_the_base_plants() -> None:
    rv, _ = screen_set(SCREEN_SET, AGGRESSIVE, SCREEN_SPEC)
    objs = [c.verification.objective for c in rv.checks]
    assert rv.mean_objective == pytest.approx(np.mean(objs), rel=1e-12)
    assert rv.objective == rv.mean_objective            # robust: mean
    assert rv.mean_objective != pytest.approx(rv.nominal_objective, rel=1e-6)
    # each base plant's objective, one plant at a time
    ref = [verify(p, AGGRESSIVE, SCREEN_SPEC).objective for p, _ in SCREEN_SET.base_plants()]
    assert rv.mean_objective == pytest.approx(np.mean(ref), rel=1e-12)


def test_a_controller_passing_the_base_plants_is_checked_on_the_whole_set() -> None:
    rv, full = screen_set(SCREEN_SET, GENTLE, SCREEN_SPEC)
    assert full and rv.verified, rv.violations
    assert rv.grid_size == len(SCREEN_SET.grid_plants()) == 25
    assert {"grid", "nominal", "extra", "vertex"} <= {c.how for c in rv.checks}
