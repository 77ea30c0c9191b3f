"""The five frequency specifications against the independent global search (issue 20).

One problem per new key (setpoint and load objectives; balanced, lag- and
delay-dominant plants; PI and PID): the tuned controller is verified on the exact delay
and its objective is within 1 % of :func:`optune.tuning.reference.global_search`'s
(differential evolution + Nelder-Mead on the exact-delay simulator with the
verification's excesses as penalty, then a constrained COBYLA polish that brings its
winner inside every constraint: no CasADi, no Padé model, nothing of the tuner), whose
answer is itself feasible on the exact delay. The gain-margin case runs by default (a
smaller search); every case runs with ``-m slow``.
"""

from __future__ import annotations

import pytest

from optune.model.plants import FOPTD
from optune.spec import Constraints, TuneSpec
from optune.tuning.pipeline import tune
from optune.tuning.reference import global_search

PAPER = FOPTD(1.0, 1.0, 0.3)          # balanced, theta/tau = 0.3
LAG = FOPTD(2.0, 10.0, 0.5)           # lag-dominant, theta/tau = 0.05
DELAY = FOPTD(1.0, 1.0, 2.0)          # delay-dominant, theta/tau = 2

#: key -> (plant, spec, search bounds of (kp, ki[, kd]) in plant units)
CASES = {
    "min_phase_margin": (PAPER, TuneSpec(
        structure="pi", criterion="iae", scenario="disturbance", horizon=15.0,
        constraints=Constraints(min_phase_margin=60.0)), [(0.01, 3.0), (0.0, 4.0)]),
    "min_gain_margin": (DELAY, TuneSpec(
        structure="pi", criterion="iae", horizon=30.0,
        constraints=Constraints(min_gain_margin=3.0)), [(0.01, 1.5), (0.0, 1.0)]),
    "min_delay_margin": (LAG, TuneSpec(
        structure="pi", criterion="iae", scenario="disturbance", horizon=20.0,
        constraints=Constraints(min_delay_margin=1.0)), [(0.01, 10.0), (0.0, 3.0)]),
    "max_complementary_sensitivity": (PAPER, TuneSpec(
        structure="pid", criterion="iae", scenario="disturbance", tf=0.01, horizon=15.0,
        constraints=Constraints(max_complementary_sensitivity=1.2)),
        [(0.1, 8.0), (0.0, 12.0), (0.0, 1.5)]),
    "max_control_sensitivity": (LAG, TuneSpec(
        structure="pid", criterion="iae", scenario="disturbance", tf=0.1, horizon=20.0,
        constraints=Constraints(max_control_sensitivity=30.0)),
        [(0.01, 15.0), (0.0, 8.0), (0.0, 8.0)]),
}


def _check(key: str, **search) -> None:
    plant, spec, bounds = CASES[key]
    res = tune(plant, spec)
    assert res.verified, (key, res.verification.violations)
    ref = global_search(plant, spec, bounds, polish=True, **search)
    assert ref.feasible, (key, ref)
    assert res.objective_exact <= 1.01 * ref.objective, (
        f"{key}: tune {res.objective_exact:.6g} {res.pid} vs global {ref.objective:.6g} "
        f"{ref.pid}")
    # the constraint is what shapes both answers: the global optimum sits on it
    limit = getattr(spec.constraints, key)
    value = res.verification.measured[key]
    assert abs(value / limit - 1.0) < 2e-3, (key, value, limit)


def test_gain_margin_is_within_1pct_of_the_global_search() -> None:
    _check("min_gain_margin", maxiter=15, popsize=8, polish_iterations=100)


@pytest.mark.slow
@pytest.mark.parametrize("key", [k for k in CASES if k != "min_gain_margin"])
def test_each_frequency_spec_is_within_1pct_of_the_global_search(key: str) -> None:
    _check(key, maxiter=40, popsize=12)
