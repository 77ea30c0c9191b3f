"""Tests of optune.tuning.robust: the best gains that meet every constraint on a set.

Oracles, independent of the code under test: the method-of-steps simulator of
``tests/oracles.py`` (LSODA, not optune's Hermite recursion) on the box's vertices, on
random interior plants and on the plants the tuner names; the optimality of each robust
mode against the answers of the other modes (an answer of ``worst`` that had a larger
worst-case objective than the ``nominal`` answer, feasible on the same set, would not be
a minimum); the sign symmetry of the problem (k -> -k mirrors the gains). The slow
tests compare with an independent global search
(``tests/tuning/test_reference_robust.py``).
"""

from __future__ import annotations

import numpy as np
import pytest
from oracles import mos_overshoot

import optune.analysis.robust as arobust
from optune import tune
from optune.analysis.robust import PlantSet
from optune.analysis.verification import OVERSHOOT_TOL_PCT
from optune.errors import InfeasibleSpecError, ParameterError
from optune.model.plants import FOPTD
from optune.spec import Constraints, TuneSpec, Uncertainty

PAPER = FOPTD(1.0, 1.0, 0.3)
BOX10 = Uncertainty(gain=0.1, time_constant=0.1, delay=0.1)
#: The independent simulator's overshoot may exceed the tolerance by its own error.
MOS_SLACK_PCT = 0.02


def _spec(**kw) -> TuneSpec:
    base = dict(structure="pid", criterion="itae", scenario="setpoint",
                constraints=Constraints(max_overshoot_pct=0.0), uncertainty=BOX10)
    base.update(kw)
    return TuneSpec(**base)


class _Modes(dict):
    """Each mode's answer, tuned on first use (a test of one mode pays for one tune)."""

    def __missing__(self, mode: str):
        self[mode] = tune(PAPER, _spec(robust=mode))
        return self[mode]


@pytest.fixture(scope="module")
def paper_box() -> dict:
    """The paper's ITAE / 0 % overshoot problem over the +-10 % box, in each mode."""
    return _Modes()


def _independent_overshoots(result, n_random: int = 8, seed: int = 3) -> list[float]:
    """The answer's setpoint overshoot by the method of steps on the vertices, random
    interior plants and the plant the checks found worst."""
    box = result.robust.plants.box
    rng = np.random.default_rng(seed)
    plants = list(box.vertices()) + [box.at(u) for u in rng.uniform(size=(n_random, 3))]
    plants.append(result.robust.verification.worst["max_overshoot_pct"][1].plant)
    return [mos_overshoot(p, result.pid, result.robust.horizon) for p in plants]


# the worst and mean modes (20 s of CPU) in the slow run; nominal stays in the default run
@pytest.mark.parametrize("mode", ["nominal", pytest.param("worst", marks=pytest.mark.slow),
                                  pytest.param("mean", marks=pytest.mark.slow)])
def test_robust_answer_is_verified_on_the_box_by_an_independent_simulator(paper_box,
                                                                          mode) -> None:
    r = paper_box[mode]
    assert r.verified and r.success and r.robust.verification.verified
    rv = r.robust.verification
    assert rv.grid_size == 125 and rv.searches >= 1
    assert len(rv.checks) >= 125
    assert max(_independent_overshoots(r)) <= OVERSHOOT_TOL_PCT + MOS_SLACK_PCT


def test_nominal_optimum_fails_on_the_box_and_robustness_has_a_price(paper_box) -> None:
    r = paper_box["nominal"]
    nominal = r.robust.nominal
    assert nominal.verified                        # on its own plant
    assert not r.robust.nominal_on_set.verified    # but not on the box
    worst_ov = max(mos_overshoot(p, nominal.pid, 10.0) for p in r.robust.plants.box.vertices())
    assert worst_ov > 20.0                         # the brief's 26 % at one corner
    # the robust answer is slower on the nominal plant: J >= the nominal optimum's
    assert r.robust.price > 1.0
    assert r.robust.price == pytest.approx(
        r.robust.verification.nominal_objective / nominal.objective_exact)
    assert r.objective_exact == pytest.approx(r.robust.verification.nominal_objective)


@pytest.mark.slow
def test_each_mode_minimises_its_own_objective(paper_box) -> None:
    """Each answer is feasible on the same set; each mode's answer is (to 0.5 %) the
    best of the three at its own objective."""
    rel = 1.005
    rv = {m: paper_box[m].robust.verification for m in ("nominal", "worst", "mean")}
    assert rv["nominal"].nominal_objective <= rel * min(v.nominal_objective for v in rv.values())
    assert rv["worst"].worst_objective <= rel * min(v.worst_objective for v in rv.values())
    assert rv["mean"].mean_objective <= rel * min(v.mean_objective for v in rv.values())
    assert paper_box["worst"].objective_exact == rv["worst"].worst_objective
    assert paper_box["mean"].objective_exact == rv["mean"].mean_objective


def test_rounds_and_design_set_are_reported(paper_box) -> None:
    rb = paper_box["nominal"].robust
    roles = [role for _, role in rb.design]
    assert roles[:9] == ["nominal"] + ["vertex"] * 8
    assert rb.rounds and rb.rounds[-1].verified
    assert rb.rounds[0].design_size == 9
    assert rb.rounds[-1].worst_excess <= 0


def test_rules_are_checked_on_the_set(paper_box) -> None:
    rb = paper_box["nominal"].robust
    names = [b.name for b in rb.baselines]
    assert "simc-tight" in names and "zn-exact" in names
    zn = next(b for b in rb.baselines if b.name == "zn-exact")
    assert not zn.robustly_feasible      # Z-N overshoots by tens of percent
    for b in rb.baselines:
        if b.robustly_feasible:
            assert b.full and b.verification.verified
            # a robustly feasible rule is no better than the robust optimum
            assert b.verification.nominal_objective >= \
                rb.verification.nominal_objective * (1 - 1e-3)


def test_extra_plants_alone_are_a_set() -> None:
    extra = FOPTD(1.2, 1.0, 0.36)
    spec = _spec(structure="pi", uncertainty=None, plants=(extra,))
    r = tune(PAPER, spec)
    assert r.verified
    rv = r.robust.verification
    assert [c.how for c in rv.checks] == ["nominal", "extra"]
    for p in (PAPER, extra):
        assert mos_overshoot(p, r.pid, r.robust.horizon) <= OVERSHOOT_TOL_PCT + MOS_SLACK_PCT
    # without the extra plant the PI optimum overshoots on it
    assert mos_overshoot(extra, r.robust.nominal.pid, r.robust.horizon) > 1.0


# 38 s of CPU; the default run keeps tests/test_cli_robust.py's infeasible box (exit 1,
# the binding plant named)
@pytest.mark.slow
def test_jointly_infeasible_set_is_unverified_and_names_the_binding_plant() -> None:
    spec = TuneSpec(structure="pi", criterion="iae", scenario="setpoint",
                    constraints=Constraints(max_settling_time=2.0, max_overshoot_pct=0.0),
                    uncertainty=Uncertainty(gain=0.5, delay=0.5))
    r = tune(PAPER, spec)
    assert not r.verified and not r.success
    assert not r.robust.verification.verified and r.robust.verification.violations
    note = next(n for n in r.notes if n.startswith("UNVERIFIED (robust)"))
    assert "binding plant k =" in note
    binding = r.robust.verification.binding()
    assert not binding.feasible
    assert note.split(": ", 2)[-1].startswith(binding.verification.violations[0].split(":")[0])


def test_a_base_plant_that_cannot_meet_the_spec_is_refused_naming_it() -> None:
    # |u| >= 1/k = 2 at steady state on the vertex k = 0.5: no controller meets |u| <= 1.5
    spec = _spec(structure="pi", constraints=Constraints(max_control=1.5),
                 uncertainty=Uncertainty(gain=(0.5, 1.2)))
    with pytest.raises(InfeasibleSpecError, match=r"vertex plant k = 0\.5"):
        tune(PAPER, spec)


def test_an_interval_that_does_not_fit_the_plant_is_refused() -> None:
    with pytest.raises(ParameterError, match="delay|theta"):
        tune(PAPER, _spec(uncertainty=Uncertainty(delay=(0.4, 0.5))))


def test_reverse_acting_box_mirrors_the_direct_one() -> None:
    spec = _spec(structure="pi", uncertainty=Uncertainty(gain=0.2, delay=0.2))
    direct, mirror = tune(PAPER, spec), tune(FOPTD(-1.0, 1.0, 0.3), spec)
    assert direct.verified and mirror.verified
    assert mirror.objective_exact == pytest.approx(direct.objective_exact, rel=1e-3)
    assert mirror.pid.kp == pytest.approx(-direct.pid.kp, rel=1e-2)
    assert mirror.pid.ki == pytest.approx(-direct.pid.ki, rel=1e-2)


def test_cutting_planes_add_the_failing_plants_until_the_box_is_met(monkeypatch) -> None:
    """With a design set of the nominal plant alone, round 1 is the nominal optimum and
    fails on the box: each round must add the plant of the largest violation, and the
    last round's answer must pass every check."""
    only_nominal = PlantSet.base_plants
    monkeypatch.setattr(arobust.PlantSet, "base_plants",
                        lambda self: only_nominal(self)[:1])
    r = tune(PAPER, _spec(structure="pi", uncertainty=Uncertainty(gain=0.1, delay=0.1)))
    rounds = r.robust.rounds
    assert len(rounds) >= 2
    assert rounds[0].design_size == 1 and not rounds[0].verified
    for a, b in zip(rounds, rounds[1:], strict=False):
        assert a.added and b.design_size == a.design_size + len(a.added)
        assert all(q == "max_overshoot_pct" for _, q in a.added)
    assert rounds[-1].verified and r.verified
    # the cut plants are plants where the earlier answers failed: the final answer
    # meets them by an independent simulator
    cut = [p for rr in rounds for p, _ in rr.added]
    for p in cut:
        assert mos_overshoot(p, rounds[0].pid, r.robust.horizon) > OVERSHOOT_TOL_PCT \
            or p in [q for rr in rounds[1:] for q, _ in rr.added]
        assert mos_overshoot(p, r.pid, r.robust.horizon) <= OVERSHOOT_TOL_PCT + MOS_SLACK_PCT


@pytest.mark.slow
def test_a_model_infeasible_run_never_outranks_a_feasible_one():
    """Issue 25: on this box the run that ended at its iteration limit, overshooting on the
    model (a negative signed-error ITAE), was ranked above a model-feasible run and gave a
    verified answer 17.6x worse (worst ITAE 3.94 against 0.224, price of robustness 248).
    The reference: the issue's measurement of the model-feasible run from simc-tight,
    verified at worst ITAE 0.224 on the set."""
    plant = FOPTD(2.0305, 0.61183, 0.048421)
    spec = TuneSpec(structure="pi", criterion="itae", robust="worst",
                    uncertainty=Uncertainty(gain=0.279, time_constant=0.262, delay=0.256),
                    constraints=Constraints(max_overshoot_pct=0.0, max_sensitivity=1.59))
    r = tune(plant, spec)
    assert r.verified
    assert r.robust.verification.worst_objective < 0.25
    assert r.robust.price < 20.0
