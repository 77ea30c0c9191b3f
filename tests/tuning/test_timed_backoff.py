"""Stepping back from a settling-time discontinuity (issue 24, item 21).

The case: ``plant: {gain: 0.051558, time_constant: 587.58, delay: 176.02}``, PI, ITSE of
both steps, OS <= 5 %, M_s <= 1.6, ``max_control: 194.2``, ``max_settling_time: 669.1``
ended UNVERIFIED with t_s = 798 s (a late peak 3.6e-6 outside the 2 % band) although
kp x 0.9999 verifies with t_s = 632.6 s. Settling times here come from this file's own
simulation and metrics of the returned gains.
"""

from __future__ import annotations

import pytest

from optune.analysis.metrics import step_metrics
from optune.analysis.simulation import simulate
from optune.analysis.verification import RELATIVE_TOL, verify
from optune.model.controller import PID, Structure
from optune.model.plants import FOPTD
from optune.spec import Constraints, TuneSpec
from optune.tuning.pipeline import tune
from optune.tuning.selection import BACKOFF_STEPS, distance, fails_only_timed, timed_backoff

PLANT = FOPTD(0.051558, 587.58, 176.02)
TS_MAX = 669.1
SPEC = TuneSpec(structure=Structure.PI, criterion="itse", scenario="both",
                constraints=Constraints(max_overshoot_pct=5.0, max_sensitivity=1.6,
                                        max_control=194.2, max_settling_time=TS_MAX))
#: the issue's UNVERIFIED answer (t_s = 798 s)
EDGE = PID(kp=33.56511320033075, ki=0.05200351892857433)


def _settling(pid: PID) -> float:
    """t_s of the setpoint step (the main response of scenario both), simulated here."""
    H = SPEC.horizon_for(PLANT)
    return step_metrics(simulate(PLANT, pid, H, scenario="setpoint")).settling_time


def test_the_issues_point_fails_only_its_settling_time_and_a_neighbour_verifies() -> None:
    ver = verify(PLANT, EDGE, SPEC)
    assert not ver.feasible and fails_only_timed(ver)
    assert ver.failed == ("max_settling_time",)
    assert _settling(EDGE) == pytest.approx(798.0, abs=1.0)
    near = PID(kp=0.9999 * EDGE.kp, ki=EDGE.ki)
    assert verify(PLANT, near, SPEC).feasible
    assert _settling(near) == pytest.approx(632.6, abs=0.5)


def test_timed_backoff_finds_a_verified_controller_next_to_the_jump() -> None:
    found = timed_backoff(PLANT, SPEC, EDGE)
    assert found is not None
    pid, ver, how = found
    assert ver.feasible and "gains x" in how
    assert distance(pid, EDGE) <= BACKOFF_STEPS[0] * (1 + 1e-12)   # the smallest step did
    assert _settling(pid) <= TS_MAX * (1 + RELATIVE_TOL)
    # the objective barely moves: the jump was in t_s, not in the criterion
    assert ver.objective == pytest.approx(verify(PLANT, EDGE, SPEC).objective, rel=1e-3)


def test_timed_backoff_gives_up_when_no_short_step_verifies() -> None:
    # an unreachable settling time: every ray fails, None (no fabricated success)
    spec = TuneSpec(structure=Structure.PI, criterion="itse", scenario="both",
                    constraints=Constraints(max_settling_time=250.0))
    ver = verify(PLANT, EDGE, spec)
    assert fails_only_timed(ver)
    assert timed_backoff(PLANT, spec, EDGE) is None


def test_the_issues_case_tunes_verified() -> None:
    res = tune(PLANT, SPEC)
    assert res.verified, res.notes
    assert _settling(res.pid) <= TS_MAX * (1 + RELATIVE_TOL)
    # within 0.2 % of the issue's UNVERIFIED objective (the discontinuity is in t_s)
    assert res.objective_exact == pytest.approx(verify(PLANT, EDGE, SPEC).objective, rel=2e-3)
