"""The robust tuner against an independent global search on the same set of plants.

:func:`optune.tuning.reference.global_search_set` (differential evolution + Nelder-Mead on
the penalised robust objective, every candidate evaluated plant by plant on the exact
delay over a 5-point grid of the box, a constrained polish and a finer check of the
winner; nothing of the robust tuner or of verify_set's searches) is the reference.

Fast: on a 1-D delay box the reference's own answer is checked here with nothing but the
simulator and the metrics (a finer delay grid than the search used), and no point of a
grid of gains that is feasible there does better.

Slow (``-m slow``; issue #12): tune's VERIFIED (robust) objective within 1 % of the
reference on three problems - ``nominal`` (the paper plant, +-10 % box in k, tau, theta,
PID, ITAE, zero overshoot), ``worst`` (PI, M_s <= 1.6, IAE) and ``mean`` (PI, an extra
plant, 2 % overshoot, ITAE) - not beaten by more than 1 % by it, and the reference's
answer feasible on the set, checked independently; and so on one problem per plant class
(issue 25: an SOPTD's lags with an extra plant and its period and damping, ``worst``; an
IPTD's load step, ``nominal``; a transfer function's coefficient and delay, ``mean``).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from optune import FOPTD, Constraints, TuneSpec, tune
from optune.analysis.frequency import frequency_metrics
from optune.analysis.metrics import step_metrics
from optune.analysis.robust import PlantSet, verify_set
from optune.analysis.simulation import simulate
from optune.analysis.verification import OVERSHOOT_TOL_PCT, RELATIVE_TOL
from optune.model.controller import PID
from optune.model.plants import IPTD, SOPTD, RationalPlant
from optune.spec import Uncertainty
from optune.tuning.reference import global_search_set

PAPER = FOPTD(k=1.0, tau=1.0, theta=0.3)


# --------------------------------------------------------------------------- fast
#: PI on the paper plant, ITAE, zero overshoot, theta within +-20 %.
DELAY_BOX = TuneSpec(structure="pi", criterion="itae", horizon=8.0,
                     constraints=Constraints(max_overshoot_pct=0.0),
                     uncertainty=Uncertainty(delay=0.2))
DELAY_BOUNDS = [(0.05, 3.0), (0.0, 3.0)]
#: The independent check's plants: 13 delays over the box (the search used 5 and 9).
CHECK_DELAYS = np.linspace(0.24, 0.36, 13)


def _own_check(kp: float, ki: float, best: float = math.inf) -> tuple[bool, float]:
    """(zero overshoot within the tolerance and stable on every delay of CHECK_DELAYS,
    the nominal ITAE) from the simulator and the metrics alone; stops early once
    infeasible, or when the nominal ITAE is no better than ``best``."""
    pid = PID(kp=kp, ki=ki)
    J = step_metrics(simulate(PAPER, pid, 8.0)).criterion("itae")
    if not math.isfinite(J) or J >= best:
        return False, J
    for theta in CHECK_DELAYS:
        q = FOPTD(1.0, 1.0, float(theta))
        m = step_metrics(simulate(q, pid, 8.0))
        if not m.overshoot_pct <= OVERSHOOT_TOL_PCT or not frequency_metrics(q, pid).stable:
            return False, J
    return True, J


@pytest.fixture(scope="module")
def delay_box_reference():
    return global_search_set(PlantSet.of(PAPER, DELAY_BOX), DELAY_BOX, DELAY_BOUNDS,
                             maxiter=15, popsize=8, nm_evaluations=150,
                             polish_iterations=100)


def test_global_search_set_meets_the_constraints_and_is_not_beaten_on_a_gain_grid(
        delay_box_reference) -> None:
    ref = delay_box_reference
    assert ref.feasible and ref.verification.verified, ref
    ok, J = _own_check(ref.pid.kp, ref.pid.ki)
    assert ok, f"the reference {ref.pid} fails a delay of the independent check"
    assert J == pytest.approx(ref.objective, rel=1e-9)        # nominal: the nominal ITAE
    # a coarse grid of the bounds and a fine one around the answer: no feasible point
    # does better than the reference by more than 0.1 %
    kps = np.concatenate([np.linspace(0.1, 3.0, 12), ref.pid.kp * np.linspace(0.9, 1.1, 9)])
    kis = np.concatenate([np.linspace(0.1, 3.0, 12), ref.pid.ki * np.linspace(0.9, 1.1, 9)])
    bar = ref.objective * (1.0 - 1e-3)
    better = [(kp, ki, Jc) for kp in kps for ki in kis
              for ok_c, Jc in [_own_check(float(kp), float(ki), bar)] if ok_c]
    assert not better, f"feasible gains beat the reference {ref.objective:.6g}: {better[:3]}"


def test_global_search_set_is_deterministic_with_its_seed() -> None:
    """Two runs of a short search (a quarter of the fixture's cost each) agree exactly."""
    def search():
        return global_search_set(PlantSet.of(PAPER, DELAY_BOX), DELAY_BOX, DELAY_BOUNDS,
                                 maxiter=3, popsize=4, nm_evaluations=40,
                                 polish_iterations=20)

    first, again = search(), search()
    assert again.pid == first.pid
    assert again.evaluations == first.evaluations > 0


@pytest.mark.parametrize("kwargs, match", [
    (dict(bounds=[(0.0, 1.0)]), "bounds: must have one"),
    (dict(bounds=[(1.0, 0.0), (0.0, 1.0)]), "lo <= hi"),
    (dict(grid=4), "grid: must be an integer >= 5"),
    (dict(finer_grid=5), "finer_grid: must be an integer > grid"),
])
def test_global_search_set_rejects_bad_arguments(kwargs, match) -> None:
    from optune.errors import ParameterError

    args = dict(bounds=DELAY_BOUNDS)
    args.update(kwargs)
    bounds = args.pop("bounds")
    with pytest.raises(ParameterError, match=match):
        global_search_set(PlantSet.of(PAPER, DELAY_BOX), DELAY_BOX, bounds, **args)


# --------------------------------------------------------------------------- slow
PROBLEMS = {
    "nominal-paper-box-pid": (PAPER, TuneSpec(
        structure="pid", criterion="itae", horizon=10.0, tf=0.01,
        constraints=Constraints(max_overshoot_pct=0.0),
        uncertainty=Uncertainty(gain=0.1, time_constant=0.1, delay=0.1)),
        [(0.1, 8.0), (0.0, 12.0), (0.0, 1.5)]),
    "worst-ms-pi": (PAPER, TuneSpec(
        structure="pi", criterion="iae", horizon=12.0, robust="worst",
        constraints=Constraints(max_sensitivity=1.6),
        uncertainty=Uncertainty(gain=0.1, delay=0.2)),
        [(0.05, 4.0), (0.0, 4.0)]),
    "mean-extra-plant-pi": (FOPTD(2.0, 5.0, 1.0), TuneSpec(
        structure="pi", criterion="itae", horizon=30.0, robust="mean",
        constraints=Constraints(max_overshoot_pct=2.0),
        uncertainty=Uncertainty(time_constant=0.15, delay=0.15),
        plants=(FOPTD(2.4, 5.0, 1.1),)),
        [(0.01, 3.0), (0.0, 1.0)]),
    # lag-dominant (theta/tau 0.083): the thermal lab's fitted box (optune fit
    # examples/thermal_lab.csv), ITAE, zero overshoot, tf = theta/30; automatic horizon
    "nominal-lag-dominant-thermal-pid": (FOPTD(1.195, 89.61, 7.44), TuneSpec(
        structure="pid", criterion="itae", tf=0.248,
        constraints=Constraints(max_overshoot_pct=0.0),
        uncertainty=Uncertainty(gain=(1.187, 1.2135), time_constant=(88.5, 92.15),
                                delay=(6.68, 8.84))),
        [(0.5, 15.0), (0.0, 0.2), (0.0, 60.0)]),
    # every plant class (issue 25), each mode at least once: PI, IAE, M_s <= 1.6 on a box
    # of the class's own fields
    "worst-soptd-lags-extra-plant-pi": (SOPTD(1.0, (10.0, 2.0), delay=1.0), TuneSpec(
        structure="pi", criterion="iae", robust="worst",
        constraints=Constraints(max_sensitivity=1.6),
        uncertainty=Uncertainty(gain=0.1, **{"time_constants.1": (1.5, 3.0)}),
        plants=(SOPTD(1.3, (12.0, 2.0), delay=1.2),)),
        [(0.05, 6.0), (0.0, 0.6)]),
    "worst-soptd-period-pi": (SOPTD(1.0, natural_period=3.0, damping=0.6, delay=1.0),
                              TuneSpec(structure="pi", criterion="iae", robust="worst",
                                       constraints=Constraints(max_sensitivity=1.6),
                                       uncertainty=Uncertainty(damping=0.2, delay=0.2)),
                              [(0.05, 4.0), (0.0, 1.5)]),
    "nominal-iptd-load-pi": (IPTD(0.5, 2.0), TuneSpec(
        structure="pi", criterion="iae", scenario="disturbance",
        constraints=Constraints(max_sensitivity=1.6),
        uncertainty=Uncertainty(gain=0.2, delay=0.2)),
        [(0.01, 1.5), (0.0, 0.1)]),
    "mean-tf-pi": (RationalPlant([1.0], [2.0, 3.0, 1.0], 0.5), TuneSpec(
        structure="pi", criterion="iae", robust="mean",
        constraints=Constraints(max_sensitivity=1.6),
        uncertainty=Uncertainty(delay=0.2, **{"den.1": 0.2})),
        [(0.05, 4.0), (0.0, 1.5)]),
}


def _on_plants(pid: PID, spec: TuneSpec, plants) -> tuple[bool, list[float]]:
    """Independent check on ``plants``: every constraint of ``spec`` (overshoot, M_s) and
    stability from the simulator, the metrics and the frequency response; the criteria."""
    c = spec.constraints
    ok, js = True, []
    for q in plants:   # the spec's one response (setpoint, or a load step)
        m = step_metrics(simulate(q, pid, spec.horizon, scenario=spec.scenario))
        fm = frequency_metrics(q, pid)
        js.append(m.criterion(spec.criterion))
        ok &= fm.stable
        if c.max_overshoot_pct is not None:
            ok &= m.overshoot_pct <= c.max_overshoot_pct + OVERSHOOT_TOL_PCT
        if c.max_sensitivity is not None:
            ok &= fm.ms <= c.max_sensitivity * (1.0 + RELATIVE_TOL)
    return bool(ok), js


@pytest.fixture(scope="module", params=list(PROBLEMS))
def pair(request):
    plant, spec, bounds = PROBLEMS[request.param]
    res = tune(plant, spec)
    ref = global_search_set(PlantSet.of(plant, spec), spec, bounds)
    return request.param, plant, spec, res, ref


def _common_objective(pid: PID, plant: FOPTD, spec: TuneSpec, ref) -> float:
    """The robust objective of ``pid`` by verify_set, with the reference's evaluation
    plants added (``worst`` then compares both answers on the same plants at least)."""
    pset = PlantSet.of(plant, spec)
    sp = replace(spec, horizon=pset.horizon(spec))
    return verify_set(pset, pid, sp, design=ref.plants, search=True).objective


@pytest.mark.slow
def test_tune_robust_is_within_1pct_of_the_global_search(pair) -> None:
    name, plant, spec, res, ref = pair
    assert res.verified, f"{name}: tune not VERIFIED (robust): {res.notes}"
    assert ref.feasible and ref.verification.verified, f"{name}: the reference {ref.pid}"
    J_tune = _common_objective(res.pid, plant, spec, ref)
    J_ref = _common_objective(ref.pid, plant, spec, ref)
    assert J_tune <= res.objective_exact * (1 + 1e-9) or spec.robust == "worst"
    assert J_tune <= 1.01 * J_ref, (f"{name}: tune {J_tune:.6g} vs global {J_ref:.6g} "
                                    f"(ratio {J_tune / J_ref:.4f}); tune {res.pid}, "
                                    f"global {ref.pid}")
    # and the verified objective tune reports, against the reference's own
    assert res.objective_exact <= 1.01 * ref.objective, (name, res.objective_exact,
                                                          ref.objective)


@pytest.mark.slow
def test_global_search_winner_is_feasible_checked_independently(pair) -> None:
    name, plant, spec, res, ref = pair
    pset = PlantSet.of(plant, spec)
    box = pset.box
    ticks = np.linspace(0.0, 1.0, 7)          # not the search's 5 or 9 points
    grid = [box.at(u) for u in np.array(np.meshgrid(*[ticks] * len(box.axes),
                                                    indexing="ij")).reshape(len(box.axes), -1).T]
    plants = [p for p, _ in pset.base_plants()] + grid
    ok, js = _on_plants(ref.pid, replace(spec, horizon=pset.horizon(spec)), plants)
    assert ok, f"{name}: the reference {ref.pid} fails a plant of the independent check"
    if spec.robust == "nominal":
        assert js[0] == pytest.approx(ref.objective, rel=1e-9)
    elif spec.robust == "mean":
        n = len(pset.objective_plants())
        assert float(np.mean(js[:n])) == pytest.approx(ref.objective, rel=1e-9)
    else:
        assert max(js) <= ref.objective * (1 + 1e-9)


# the thermal lab's fitted box with the derivative filter tied to the gains,
# tf = kd/(10 kp): the design-set NLP holds tf at the nominal optimum's (tuning.robust
# _nlp_spec). With all the rules as starts, or the plant and box rounded to four digits,
# the round's run stops at IPOPT's iteration limit (the answer was 1.2 to 2.4 times the
# reference; without _nlp_spec 12 to 26 times): the nominal optimum's start is run too and
# each stalled run goes on from where it stopped (issue 25), within 0.05 % of the
# reference on all three
THERMAL_FIT = (FOPTD(1.1950061926705213, 89.60936016049594, 7.437455363693688),
               Uncertainty(gain=(1.18693990248438, 1.2134595947738318),
                           time_constant=(88.51832719485516, 92.1537992284328),
                           delay=(6.6839530530180475, 8.839232221674916)))
THERMAL_ROUNDED = (FOPTD(1.195, 89.61, 7.44),
                   Uncertainty(gain=(1.187, 1.2135), time_constant=(88.5, 92.15),
                               delay=(6.68, 8.84)))
PAPER_RULES = ("zn-pade", "zn-exact", "imc", "simc-tight", "simc-smooth", "simc-pid", "amigo")


@pytest.mark.slow
@pytest.mark.parametrize("case, rules", [
    pytest.param(THERMAL_FIT, PAPER_RULES, id="fitted-paper-rules"),
    pytest.param(THERMAL_FIT, None, id="fitted-all-rules"),
    pytest.param(THERMAL_ROUNDED, None, id="rounded-all-rules"),
])
def test_filter_tied_to_the_gains_on_a_lag_dominant_box(case, rules) -> None:
    plant, box = case
    spec = TuneSpec(structure="pid", criterion="itae", filter_n=10.0,
                    constraints=Constraints(max_overshoot_pct=0.0), uncertainty=box,
                    **({} if rules is None else {"baselines": rules}))
    res = tune(plant, spec)
    ref = global_search_set(PlantSet.of(plant, spec), spec,
                            [(0.5, 15.0), (0.0, 0.2), (0.0, 60.0)])
    assert res.verified and ref.verification.verified
    assert res.objective_exact <= 1.01 * ref.objective, (res.objective_exact, ref.objective)
