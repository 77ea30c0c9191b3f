"""One rule for the pre-check and the verification of a relative limit (issue 24, item 19).

The case: ``plant: {gain: 1, time_constant: 1, delay: 0.3}``, PI, IAE of a load step,
``max_control: 0.9995``. With integral action u tends to d = 1 after a unit load step
whatever the gains (the DC balance y -> 0: u + d -> 0 at the plant input), so the steady
state alone needs |u| = 1; the verification accepts 1 within its relative tolerance 1e-3
(1 <= 0.9995 (1 + 1e-3)), and accepted PI(0.5, 0.5) (max |u| 0.99693 over the horizon)
while the pre-check refused the spec ("the steady state alone needs |u| = 1").
"""

from __future__ import annotations

import math

import pytest

from optune.analysis.metrics import step_metrics
from optune.analysis.simulation import simulate
from optune.analysis.verification import RELATIVE_TOL, precheck, verify, within_limit
from optune.errors import InfeasibleSpecError
from optune.model.controller import PID, Structure
from optune.model.plants import FOPTD
from optune.spec import Constraints, TuneSpec
from optune.tuning.pipeline import tune

PAPER = FOPTD(1.0, 1.0, 0.3)
SLOW_PI = PID(kp=0.5, ki=0.5)


def _spec(limit: float) -> TuneSpec:
    return TuneSpec(structure=Structure.PI, criterion="iae", scenario="disturbance",
                    constraints=Constraints(max_control=limit))


def test_within_limit_is_the_relative_tolerance() -> None:
    assert RELATIVE_TOL == 1e-3
    assert within_limit(1.0, 0.9995)          # 1 <= 1.0004995
    assert not within_limit(1.0, 0.99)        # 1 > 0.99099
    assert within_limit(1.6016, 1.6) and not within_limit(1.6017, 1.6)
    assert not within_limit(math.nan, 1.0)


def test_the_issues_limit_passes_the_precheck_and_verify_accepts_the_slow_pi() -> None:
    spec = _spec(0.9995)
    precheck(PAPER, spec)                       # not refused
    ver = verify(PAPER, SLOW_PI, spec)
    assert ver.feasible, ver.violations
    # the issue's figure, from this file's own simulation: max |u| 0.99693 < 0.9995
    m = step_metrics(simulate(PAPER, SLOW_PI, spec.horizon_for(PAPER), scenario="disturbance"))
    assert m.max_u == pytest.approx(0.99693, abs=1e-5)


@pytest.mark.parametrize("limit", [0.998, 0.9989, 0.99905, 0.9995, 1.0])
def test_precheck_refuses_exactly_where_verify_refuses_the_steady_state(limit: float) -> None:
    """The pre-check refuses a limit iff the verification refuses every PI's steady
    state: the slow PI stays below every limit here over the horizon, so verify's verdict
    on it is the verdict on |u_final| = 1 alone."""
    spec = _spec(limit)
    ver = verify(PAPER, SLOW_PI, spec)
    assert ver.feasible == (1.0 <= limit * (1 + 1e-3))     # the rule, written out
    if ver.feasible:
        precheck(PAPER, spec)
    else:
        assert "tends to" in ver.violations[0] and ver.failed == ("max_control",)
        with pytest.raises(InfeasibleSpecError, match="needs [|]u[|] = 1"):
            precheck(PAPER, spec)


def test_a_limit_clearly_below_the_need_is_still_refused() -> None:
    with pytest.raises(InfeasibleSpecError, match="max_control: 0.99 cannot be met") as exc:
        precheck(PAPER, _spec(0.99))
    assert exc.value.constraint == "max_control"


def test_the_issues_case_tunes_and_verifies() -> None:
    res = tune(PAPER, _spec(0.9995))
    assert res.verified
    m = step_metrics(simulate(PAPER, res.pid, 10.0, scenario="disturbance"))
    assert m.max_u <= 0.9995 * (1 + RELATIVE_TOL)


def test_failed_names_the_constraint_of_each_violation() -> None:
    spec = TuneSpec(structure=Structure.PI, criterion="iae",
                    constraints=Constraints(max_overshoot_pct=0.0, max_sensitivity=1.2,
                                            max_settling_time=1.0))
    ver = verify(PAPER, PID(kp=3.0, ki=3.0), spec)
    assert ver.failed == ("max_overshoot_pct", "max_sensitivity", "max_settling_time")
    assert [v.split(":")[0] for v in ver.violations] == list(ver.failed)
    ok = verify(PAPER, SLOW_PI, _spec(1.0))
    assert ok.feasible and ok.failed == () and ok.violations == ()
